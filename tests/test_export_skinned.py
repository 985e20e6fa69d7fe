"""Skinned glTF: the skeleton stands in for the rig's rigid parts within 0.5 mm at every exported frame, the
file validates, plays back (read with nothing but the file) as facecore.deform, and stays the size of the
character whatever the clip's length."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from app.export.gltf import tools_dir, validate
from app.export.skinned import (
    MAX_ERROR,
    SkinAnimation,
    animate,
    quaternions,
    read_skinned,
    rotation_of,
    skeleton_for,
    write_skinned,
)
from facecore.deform import LINEAR_NAMES
from facecore.skinning import MAX_INFLUENCES, build_skeleton, joint_maps, skin


def _motion(head: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Every kind of part at once, near the ends of their ranges: muscles, jaw (all three axes), lids past
    closed, eyes, tongue and a head turning in three axes (the neck's band carries the jaw and tongue)."""
    t = np.linspace(0.0, 1.2, 13)
    v = np.zeros((len(t), fc.N_CONTROLS))
    ramp = np.sin(np.linspace(0, np.pi, len(t)))
    peaks = [("zygomatic_major_l", 0.3), ("orbicularis_oris", 1.0), ("jaw_open", 1.0), ("jaw_thrust", 0.1),
             ("jaw_slide", -0.3), ("eyelid_l", 1.0), ("eyelid_r", 0.6), ("eye_pitch_l", 30.0),
             ("eye_yaw_r", -40.0), ("tongue_raise", 1.0)]
    if head:
        peaks += [("head_pitch", 30.0), ("head_yaw", -60.0), ("head_roll", 20.0)]
    for name, peak in peaks:
        v[:, fc.INDEX[name]] = peak * ramp
    return t, v


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


@pytest.fixture(scope="module")
def exported(head: fc.Face, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, np.ndarray, np.ndarray]:
    p = tmp_path_factory.mktemp("skinned") / "motion.glb"
    t, v = _motion()
    return p, write_skinned(p, head, t, v, name="motion"), t, v


# ------------------------------------------------------------------------------------------- skeleton


def test_skin_weights_are_four_normalised_influences_on_a_tree(head: fc.Face) -> None:
    sk = skeleton_for(head)
    assert sk.joints.shape == sk.weights.shape == (head.n_vertices, MAX_INFLUENCES)
    assert np.allclose(sk.weights.sum(axis=1), 1.0) and sk.weights.min() >= 0.0
    assert sk.clipped == 0
    # parents come before their children, one root, names unique, the plain part names are there
    assert sk.parents[0] == -1 and np.all(sk.parents[1:] < np.arange(1, sk.n_joints))
    assert np.all(sk.parents[1:] >= 0)
    assert len(set(sk.names)) == sk.n_joints
    for part in ("head", "jaw", "tongue@head_11of16" if "tongue@head_11of16" in sk.names else "tongue",
                 "eye_l", "eye_r", "eyelid_l", "eyelid_r"):
        assert any(n == part or n.startswith(part) for n in sk.names), part
    # a vertex no part moves is on the root alone; an eyeball vertex on its eye alone
    unmoved = np.flatnonzero(~np.any([head.chain.weights(st) > 0 for st in head.chain.stages], axis=0))
    assert np.all(sk.joints[unmoved, 0] == 0) and np.allclose(sk.weights[unmoved, 0], 1.0)
    eye = head.chain.stages[[st.name for st in head.chain.stages].index("eye_l")].full[0]
    assert sk.names[sk.joints[eye, 0]] == "eye_l" and sk.weights[eye, 0] == pytest.approx(1.0)


def test_skeleton_maps_are_the_rigs_own_at_the_nodes(head: fc.Face) -> None:
    """A vertex whose weights sit exactly on split nodes is moved by one joint, exactly as the rig moves it."""
    sk = skeleton_for(head)
    t, v = _motion()
    maps = joint_maps(head.chain, sk, v[6:7])
    single = np.flatnonzero(sk.weights[:, 0] == 1.0)
    got = skin(sk, maps, head.rest)[0][single]
    want = fc.kinematics.apply(head.chain, head.rest, v[6:7])[0][single]
    assert np.abs(got - want).max() < 1e-12


def test_split_keeps_the_chord_error_down_and_handles_weights_past_one(synth: fc.Face) -> None:
    """One joint per part would miss by millimetres on the neck; the split skeleton stays within its
    tolerance on a face whose lid weights overshoot 1 (the lid margin)."""
    tol = 0.1e-3
    sk = build_skeleton(synth.chain, synth.rest, tol)
    assert max(sk.splits) > 1
    corners = np.zeros((2, fc.N_CONTROLS))
    corners[0, [fc.INDEX["head_yaw"], fc.INDEX["jaw_open"], fc.INDEX["eyelid_l"]]] = (90.0, 1.0, 1.0)
    corners[1, [fc.INDEX["head_pitch"], fc.INDEX["jaw_open"], fc.INDEX["tongue_raise"]]] = (-45.0, -0.3, 1.0)
    maps = joint_maps(synth.chain, sk, corners)
    got = skin(sk, maps, synth.rest)
    want = fc.kinematics.apply(synth.chain, synth.rest, corners)
    assert np.linalg.norm(got - want, axis=2).max() < 4 * tol  # parts mix: a few times one part's bound
    one = build_skeleton(synth.chain, synth.rest, 1.0)  # one joint per part
    assert max(one.splits) == 1
    worse = skin(one, joint_maps(synth.chain, one, corners), synth.rest)
    assert np.linalg.norm(worse - want, axis=2).max() > 10 * np.linalg.norm(got - want, axis=2).max()


def test_quaternions_round_trip_rotations() -> None:
    rng = np.random.default_rng(3)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    back = quaternions(rotation_of(q))
    assert np.allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)
    # the four branches of Shepperd's method: near identity and near half turns about each axis
    for m in (np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])):
        assert np.allclose(rotation_of(quaternions(m)), m, atol=1e-12)


# --------------------------------------------------------------------------------------------- export


def test_skinned_export_follows_deform_within_half_a_millimetre(exported, head: fc.Face) -> None:
    path, res, t, v = exported
    assert res.max_error <= MAX_ERROR * head.height  # measured by the exporter at every frame
    assert res.max_error * 1e3 <= 0.5 * head.height / 0.3023 + 1e-9
    player = read_skinned(path)  # the file alone, as a viewer plays it
    assert player.names == list(LINEAR_NAMES)
    assert player.joint_names == list(res.skeleton.names)
    for k in range(len(t)):
        want = fc.deform(head, v[k])[player.source]
        err = np.linalg.norm(player.positions(float(t[k])) - want, axis=1).max()
        assert err <= MAX_ERROR * head.height + 2e-5, (k, err)  # + float32 storage


def test_skinned_export_validates(exported) -> None:
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the Khronos glTF validator (npm gltf-validator) runs on node")
    assert (tools_dir() / "node_modules" / "gltf-validator").is_dir(), \
        f"gltf-validator missing: run 'npm ci' in {tools_dir()}"
    issues = validate(exported[0])["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, json.dumps(issues["messages"][:5], indent=1)


def test_only_moving_joints_are_animated_and_the_rest_pose_is_the_bind_pose(head: fc.Face) -> None:
    sk = skeleton_for(head)
    t = np.array([0.0, 0.5, 1.0])
    v = np.zeros((3, fc.N_CONTROLS))
    v[:, fc.INDEX["eye_yaw_l"]] = (0.0, 20.0, 0.0)
    anim, _ = animate(head, sk, t, v)
    assert isinstance(anim, SkinAnimation)
    dt, dq = anim.moving()
    assert [sk.names[j] for j in np.flatnonzero(dq)] == ["eye_l"] and not dt.any()
    # at rest every local transform is the bind translation with no rotation
    assert np.allclose(anim.local_t[0], anim.rest_t, atol=1e-12)
    assert np.allclose(anim.local_q[0], (0, 0, 0, 1), atol=1e-12)


def test_file_size_does_not_grow_with_the_clip(head: fc.Face, tmp_path: Path) -> None:
    """The character alone and a clip four times longer than the yawn: the clip adds joint channels only."""
    face_glb, long_glb = tmp_path / "face.glb", tmp_path / "long.glb"
    assert main(["export", "-o", str(face_glb)]) == 0
    t = np.linspace(0.0, 10.0, 301)  # 10 s at 30 fps
    v = np.zeros((len(t), fc.N_CONTROLS))
    v[:, fc.INDEX["jaw_open"]] = 0.5 + 0.5 * np.sin(t * 3)
    v[:, fc.INDEX["head_yaw"]] = 20 * np.sin(t)
    v[:, fc.INDEX["zygomatic_major_l"]] = 0.2 * (1 + np.sin(t * 2))
    write_skinned(long_glb, head, t, v, check=False)
    assert long_glb.stat().st_size <= 1.3 * face_glb.stat().st_size


def test_uv_face_keeps_its_vertex_order_through_the_skin(tmp_path: Path) -> None:
    """A face from a file with UVs: glTF vertex i is the file's vertex sourceVertex[i] (seam copies repeat
    it) and plays the same motion."""
    from tests.test_export_mesh import _face

    face = _face()
    t = np.array([0.0, 1.0])
    v = np.zeros((2, fc.N_CONTROLS))
    v[1, [fc.INDEX["jaw_open"], fc.INDEX["head_yaw"], fc.INDEX["zygomatic_major_l"]]] = (0.8, 30.0, 0.25)
    res = write_skinned(tmp_path / "a.glb", face, t, v, normals=False)
    player = read_skinned(tmp_path / "a.glb")
    assert len(player.source) > face.n_vertices and set(player.source.tolist()) == set(range(face.n_vertices))
    assert np.allclose(player.rest, face.rest[player.source], atol=1e-6)
    err = np.linalg.norm(player.positions(1.0) - fc.deform(face, v[1])[player.source], axis=1).max()
    assert err <= res.max_error + 2e-5 * face.height


# ------------------------------------------------------------------------------------------------ CLI


def test_cli_export_prints_the_skinning_error_and_keeps_the_bake(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from app.export.gltf import read_gltf
    from app.export.skinned import MAX_ERROR

    assert main(["export", "blink", "-o", str(tmp_path / "b.glb")]) == 0
    line = capsys.readouterr().out
    # The limit is a fraction of the head's height (0.49 mm on the built-in head with its hair).
    limit = f"limit {MAX_ERROR * fc.default_face().height * 1e3:.2f} mm"
    assert "joints" in line and "skinning error" in line and limit in line
    assert main(["export", "blink", "-o", str(tmp_path / "baked.glb"), "--baked"]) == 0
    assert "rotation targets" in capsys.readouterr().out
    anim = read_gltf(tmp_path / "baked.glb")
    assert len(anim.names) > 26  # the lids baked as morph targets
    assert main(["export", "blink", "-o", str(tmp_path / "c.glb"), "--tol", "1e-4"]) == 2
    assert "--baked" in capsys.readouterr().err
    assert main(["export", "-o", str(tmp_path / "x.csv")]) == 2  # no unit: only glTF has a face alone
    assert not (tmp_path / "x.csv").exists()


def test_a_face_without_rigid_parts_gets_a_root_joint_only(synth: fc.Face, tmp_path: Path) -> None:
    """A mesh rigged with muscles only (no jaw, lids, eyes, tongue or head found): one joint, every vertex
    on it, and the muscles still animate."""
    import dataclasses

    rig = dataclasses.replace(synth.rig, jaw=None, eyelids={}, eyes={}, tongue=None, head=None)
    face = fc.Face(synth.rest, synth.faces, rig, dict(synth.landmarks), synth.labels, "muscles only")
    t = np.array([0.0, 1.0])
    v = np.zeros((2, fc.N_CONTROLS))
    v[1, [fc.INDEX["zygomatic_major_l"], fc.INDEX["jaw_open"]]] = (0.3, 1.0)  # the jaw moves nothing here
    res = write_skinned(tmp_path / "m.glb", face, t, v)
    assert res.skeleton.names == ("root",) and res.n_channels == 0 and res.max_error < 1e-9
    player = read_skinned(tmp_path / "m.glb")
    assert np.abs(player.positions(1.0) - fc.deform(face, v[1])[player.source]).max() < 2e-5 * face.height
