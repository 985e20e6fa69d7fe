"""glTF export: the Khronos validator accepts it, and reading it back reproduces facecore.deform."""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from app.export.gltf import MorphAnimation, bake, read_gltf, tools_dir, validate, write_gltf
from facecore.deform import LINEAR_NAMES

TOL = 1e-4  # the requirement: positions within 1e-4 of the head height at every key


def _motion() -> tuple[np.ndarray, np.ndarray]:
    """A hand-made motion that moves every kind of part: muscles, sphincters, jaw, lids, eyes, tongue, head."""
    t = np.array([0.0, 0.2, 0.5, 0.9, 1.2, 1.6])
    v = np.zeros((len(t), fc.N_CONTROLS))
    ramp = np.array([0.0, 0.3, 0.7, 1.0, 0.6, 0.0])
    for name, peak in [("zygomatic_major_l", 0.3), ("zygomatic_major_r", 0.2), ("frontalis_inner_l", 0.25),
                       ("corrugator_r", 0.3), ("orbicularis_oris", 1.0), ("orbicularis_oculi_l", 0.8),
                       ("jaw_open", 1.0), ("jaw_thrust", 0.05), ("jaw_slide", -0.2), ("eyelid_l", 1.0),
                       ("eyelid_r", 0.5), ("eye_pitch_l", 20.0), ("eye_yaw_r", -30.0), ("tongue_raise", 1.0),
                       ("head_pitch", 25.0), ("head_yaw", -40.0), ("head_roll", 10.0)]:
        v[:, fc.INDEX[name]] = peak * ramp
    return t, v


def _check_validator(path: Path) -> dict:
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the Khronos glTF validator (npm gltf-validator) runs on node")
    assert (tools_dir() / "node_modules" / "gltf-validator").is_dir(), \
        f"gltf-validator missing: run 'npm ci' in {tools_dir()}"
    report = validate(path)
    issues = report["issues"]
    assert issues["numErrors"] == 0, json.dumps(issues["messages"][:5], indent=1)
    return issues


@pytest.fixture(scope="module")
def exported(synth: fc.Face, tmp_path_factory: pytest.TempPathFactory) -> dict:
    d = tmp_path_factory.mktemp("gltf")
    t, v = _motion()
    out = {"t": t, "v": v}
    for suffix in (".glb", ".gltf"):
        p = d / f"motion{suffix}"
        out[suffix] = (p, write_gltf(p, synth, t, v, name="motion"))
    return out


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_validator_reports_no_errors_or_warnings(exported: dict, suffix: str) -> None:
    issues = _check_validator(exported[suffix][0])
    assert issues["numWarnings"] == 0, json.dumps(issues["messages"][:5], indent=1)


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_read_back_matches_deform_at_every_key(exported: dict, synth: fc.Face, suffix: str) -> None:
    anim = read_gltf(exported[suffix][0])
    np.testing.assert_allclose(anim.times, exported["t"], atol=1e-6)
    pos = anim.positions_at_keys()
    for k, r in enumerate(exported["v"]):
        err = np.abs(pos[k] - fc.deform(synth, r)).max() / synth.height
        assert err < TOL, (k, err)
        assert err < 1e-6  # no key was dropped here: only float32 rounding is left


def test_file_layout(exported: dict, synth: fc.Face) -> None:
    path, baked = exported[".glb"]
    anim = read_gltf(path)
    # 26 muscle targets named after the controls, then one rotation residual per moving key.
    assert anim.names[:26] == list(LINEAR_NAMES)
    assert len(anim.names) == 26 + 4  # keys 1-4 rotate; keys 0 and 5 are at rest
    assert all(n.startswith("rigid@") for n in anim.names[26:])
    assert anim.weights.shape == (6, 30)
    # A muscle target is its field at full contraction, so its weight is value / hi, in [0, 1].
    zl = fc.INDEX["zygomatic_major_l"]
    np.testing.assert_allclose(anim.weights[:, LINEAR_NAMES.index("zygomatic_major_l")],
                               exported["v"][:, zl] / fc.HI[zl], atol=1e-6)
    assert anim.weights.min() >= 0 and anim.weights.max() <= 1 + 1e-6
    np.testing.assert_allclose(anim.mesh_weights, anim.weights[0], atol=1e-7)
    doc = json.loads(_glb_json(path))
    sparse = [a for a in doc["accessors"] if "sparse" in a]
    assert sparse, "muscle targets move a few vertices: they should be sparse accessors"
    assert doc["animations"][0]["samplers"][0]["interpolation"] == "LINEAR"
    assert doc["animations"][0]["channels"][0]["target"]["path"] == "weights"
    pos_acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
    np.testing.assert_allclose(pos_acc["min"], synth.rest.min(axis=0), atol=1e-6)
    np.testing.assert_allclose(pos_acc["max"], synth.rest.max(axis=0), atol=1e-6)
    assert len(doc["meshes"][0]["primitives"]) == 4  # skin, two eyes, tongue: one material each
    gltf_doc = json.loads(exported[".gltf"][0].read_text())
    assert gltf_doc["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")


def _glb_json(path: Path) -> str:
    data = path.read_bytes()
    assert data[:4] == b"glTF"
    (n,) = struct.unpack("<I", data[12:16])
    return data[20:20 + n].decode()


def test_between_keys_the_residual_crossfades(exported: dict, synth: fc.Face) -> None:
    """Between keys the muscles interpolate exactly and the rotations cross-fade: a chord error, small."""
    anim = read_gltf(exported[".glb"][0])
    t, v = exported["t"], exported["v"]
    for a in range(len(t) - 1):
        tm = 0.5 * (t[a] + t[a + 1])
        err = np.abs(anim.positions(tm) - fc.deform(synth, 0.5 * (v[a] + v[a + 1]))).max() / synth.height
        assert err < 0.03, (a, err)  # 40 degrees of head yaw between keys a and a+1 at most


def test_tolerance_drops_keys_and_keeps_the_bound(synth: fc.Face, tmp_path: Path) -> None:
    """A densely sampled yawn: thinning the rotation targets keeps every key within the tolerance."""
    kt, jaw, lid = [0, 0.75, 1.25, 1.5, 2.25, 2.5], [0, 0.4, 0.8, 0.95, 1, 0], [0, 0, 1, 1, 1, 0]
    t = np.arange(76) / 30.0
    v = np.zeros((len(t), fc.N_CONTROLS))
    v[:, fc.INDEX["jaw_open"]] = np.interp(t, kt, jaw)
    v[:, fc.INDEX["eyelid_l"]] = v[:, fc.INDEX["eyelid_r"]] = np.interp(t, kt, lid)
    counts = []
    for tol in (0.0, 1e-5, TOL):
        p = tmp_path / f"yawn_{tol}.glb"
        baked = write_gltf(p, synth, t, v, tol=tol, normals=False)
        assert baked.max_error <= tol * synth.height + 1e-15
        pos = read_gltf(p).positions_at_keys()
        worst = max(np.abs(pos[k] - fc.deform(synth, v[k])).max() for k in range(len(t))) / synth.height
        assert worst <= max(tol, 1e-7) * 1.01, (tol, worst)
        counts.append(len(baked.names) - 26)
    assert counts[0] >= 70 and counts[1] < 0.7 * counts[0] and counts[2] < counts[1], counts
    _check_validator(tmp_path / f"yawn_{TOL}.glb")


def test_one_frame_and_rest_only(synth: fc.Face, tmp_path: Path) -> None:
    r = fc.from_mapping({"zygomatic_major_l": 0.3, "jaw_open": 0.5})
    p = tmp_path / "one.glb"
    baked = write_gltf(p, synth, [0.0], r[None])
    assert len(baked.names) == 27 and baked.weights[0, 26] == 1.0
    anim = read_gltf(p)
    assert np.abs(anim.positions_at_keys()[0] - fc.deform(synth, r)).max() < 1e-6 * synth.height
    _check_validator(p)
    rest_only = write_gltf(tmp_path / "rest.glb", synth, [0.0, 1.0], np.zeros((2, 39)))
    assert len(rest_only.names) == 26


def test_bake_rejects_bad_motion(synth: fc.Face) -> None:
    with pytest.raises(fc.MienError, match="strictly increasing"):
        bake(synth, [0.0, 0.0], np.zeros((2, 39)))
    with pytest.raises(fc.MienError, match="2 times for 3 frames"):
        bake(synth, [0.0, 1.0], np.zeros((3, 39)))
    with pytest.raises(fc.MienError, match=r"\.obj"):
        write_gltf("x.obj", synth, [0.0], np.zeros((1, 39)))


@pytest.mark.parametrize("content", [b"", b"glTF\x02\x00\x00\x00garbage", b"\x00\x01\x02not json",
                                     b'{"asset": {"version": "2.0"}}', b'{"asset": {"version": "2.0"}, "meshes": []}'])
def test_reader_rejects_malformed_files_in_one_line(tmp_path: Path, content: bytes) -> None:
    p = tmp_path / ("bad.glb" if content.startswith(b"glTF") or content.startswith(b"\x00") else "bad.gltf")
    p.write_bytes(content)
    with pytest.raises(fc.FileFormatError) as e:
        read_gltf(p)
    msg = str(e.value)
    assert str(p) in msg and "\n" not in msg


def test_reader_rejects_truncated_glb(exported: dict, tmp_path: Path) -> None:
    data = exported[".glb"][0].read_bytes()
    p = tmp_path / "cut.glb"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(fc.FileFormatError) as e:
        read_gltf(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_cli_exports_a_preset_on_a_face_file(synth: fc.Face, tmp_path: Path, capsys: pytest.CaptureFixture[str]) \
        -> None:
    from facecore.units import load_unit

    face_file = tmp_path / "face.yaml"
    fc.save_face(synth, face_file)
    out = tmp_path / "yawn.glb"
    assert main(["export", "yawn", "-o", str(out), "--face", str(face_file), "--fps", "10", "--baked"]) == 0
    assert "rotation targets" in capsys.readouterr().out
    anim: MorphAnimation = read_gltf(out)
    unit = load_unit(Path(__file__).parents[1] / "presets" / "yawn.yaml")
    for k in unit.times:  # the unit's own keys are among the samples
        assert np.min(np.abs(anim.times - k)) < 1e-6
    pos = anim.positions_at_keys()
    for k, t in enumerate(anim.times):
        err = np.abs(pos[k] - fc.deform(synth, unit.sample(float(t)))).max() / synth.height
        assert err < TOL, (t, err)
    _check_validator(out)
    assert main(["export", "yawn", "-o", str(tmp_path / "x.stl"), "--face", str(face_file)]) == 2
    assert "unknown export type" in capsys.readouterr().err


def test_builtin_head(tmp_path: Path) -> None:
    """The built-in head (~76k vertices): valid, and the read-back matches deform at every key."""
    face = fc.default_face()
    t = np.array([0.0, 0.4, 1.0])
    v = np.zeros((3, fc.N_CONTROLS))
    v[1] = fc.from_mapping({"jaw_open": 0.8, "eyelid_l": 1.0, "zygomatic_major_r": 0.3, "tongue_raise": 0.5,
                            "eye_yaw_l": 15.0, "head_yaw": 20.0})
    v[2] = fc.from_mapping({"orbicularis_oris": 1.0, "head_pitch": -10.0, "eyelid_r": 0.5})
    p = tmp_path / "head.glb"
    write_gltf(p, face, t, v)
    _check_validator(p)
    pos = read_gltf(p).positions_at_keys()
    for k in range(3):
        assert np.abs(pos[k] - fc.deform(face, v[k])).max() / face.height < 1e-6


def test_cli_no_normals(synth: fc.Face, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    face_file = tmp_path / "face.yaml"
    fc.save_face(synth, face_file)
    a, b = tmp_path / "a.glb", tmp_path / "b.glb"
    assert main(["export", "happy", "-o", str(a), "--face", str(face_file)]) == 0
    assert main(["export", "happy", "-o", str(b), "--face", str(face_file), "--no-normals"]) == 0
    assert "NORMAL" in _glb_json(a) and "NORMAL" not in _glb_json(b)
    assert b.stat().st_size < 0.7 * a.stat().st_size
    capsys.readouterr()
    assert main(["export", "happy", "-o", str(tmp_path / "h.csv"), "--no-normals"]) == 2
    assert "apply to glTF export only" in capsys.readouterr().err
