"""The ARKit-52 table (facecore/arkit.py) and its glTF pack (mien export --arkit).

Names and order are Apple's; every shape moves the part of the built-in head its name says, on the side
its name says (the subject's own left is +x); the pairs are mirror images; the bounded solve inverts the
table; the GLB validates and carries deform(state_k) - rest as target k.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.cli import main
from app.export.arkit import bake_arkit, preview, write_arkit
from app.export.gltf import read_gltf
from facecore.arkit import (
    ARKIT_INDEX,
    ARKIT_NAMES,
    SHAPES,
    TABLE,
    arkit_states,
    from_controls,
    mirror_name,
    shape_state,
    table_markdown,
    table_rows,
    to_controls,
)
from facecore.errors import MienError

# Apple's ARFaceAnchor.BlendShapeLocation, in ARKit's own enumeration order (the order Unreal's
# EARFaceBlendShape and the Live Link protocol use).
APPLE = ("eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft",
    "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
    "eyeSquintRight", "eyeWideRight", "jawForward", "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel",
    "mouthPucker", "mouthLeft", "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft",
    "mouthFrownRight", "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft", "mouthPressRight",
    "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft", "mouthUpperUpRight", "browDownLeft",
    "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "cheekPuff", "cheekSquintLeft",
    "cheekSquintRight", "noseSneerLeft", "noseSneerRight", "tongueOut")


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


@pytest.fixture(scope="module")
def moved(head: fc.Face) -> np.ndarray:
    """(52, V, 3) displacement of every shape on the built-in head, metres."""
    return fc.deform(head, TABLE) - head.rest


def test_names_are_apples_52_in_order() -> None:
    assert tuple(APPLE) == ARKIT_NAMES
    assert len(ARKIT_NAMES) == 52 == len(set(ARKIT_NAMES))
    assert arkit_states().shape == (52, 39)


def test_table_is_facs_where_an_au_exists() -> None:
    """A shape with a FACS code is that code's AUs (facecore.facs): the smile is AU12 on one side."""
    r = TABLE[ARKIT_INDEX["mouthSmileLeft"]]
    assert r[fc.INDEX["zygomatic_major_l"]] == pytest.approx(fc.ACTION_UNITS[12].controls["zygomatic_major_l"])
    assert r[fc.INDEX["zygomatic_major_r"]] == 0.0
    # Left + Right of a one-sided AU with a midline muscle is exactly the bilateral AU.
    both = TABLE[ARKIT_INDEX["browDownLeft"]] + TABLE[ARKIT_INDEX["browDownRight"]]
    np.testing.assert_allclose(both, fc.au_state(4), atol=1e-12)
    # Every shape that does not map fully says so, and what it stands for.
    for s in SHAPES:
        assert s.facs or s.extra, s.name
        np.testing.assert_array_equal(shape_state(s), TABLE[ARKIT_INDEX[s.name]])
    for name in ("cheekPuff", "mouthRollLower", "mouthRollUpper", "tongueOut", "mouthDimpleLeft", "eyeWideLeft"):
        assert SHAPES[ARKIT_INDEX[name]].missing, name


def _d(moved: np.ndarray, head: fc.Face, shape: str, point: str) -> np.ndarray:
    """Displacement (mm) of one feature point under one shape."""
    return moved[ARKIT_INDEX[shape], head.landmarks[point]] * 1000.0


# (shape, feature point, axis, sign, the same point on the other side or None): the point moves along the
# axis in that direction by at least 1.5 mm, and the other side's point moves less than a fifth of that
# (browDown: the midline procerus, half of it in each side's shape, pulls both inner brows; less than 0.6).
# x + is the subject's left, y + up, z + forward.
REGION = [
    ("eyeBlinkLeft", "3.1", 1, -1, "3.2"),
    ("eyeLookDownLeft", "3.5", 1, -1, "3.6"),
    ("eyeLookUpLeft", "3.5", 1, +1, "3.6"),
    ("eyeLookInLeft", "3.5", 0, -1, "3.6"),  # toward the nose
    ("eyeLookOutLeft", "3.5", 0, +1, "3.6"),
    ("eyeSquintLeft", "3.1", 1, -1, "3.2"),
    ("eyeWideLeft", "4.5", 1, +1, "4.6"),
    ("eyeBlinkRight", "3.2", 1, -1, "3.1"),
    ("eyeLookInRight", "3.6", 0, +1, "3.5"),
    ("eyeLookOutRight", "3.6", 0, -1, "3.5"),
    ("jawForward", "2.1", 2, +1, None),
    ("jawLeft", "2.1", 0, +1, None),
    ("jawRight", "2.1", 0, -1, None),
    ("jawOpen", "2.1", 1, -1, None),
    ("mouthFunnel", "8.1", 2, +1, None),
    ("mouthPucker", "8.1", 2, +1, None),
    ("mouthLeft", "8.3", 0, +1, None),
    ("mouthRight", "8.4", 0, -1, None),
    ("mouthSmileLeft", "8.3", 1, +1, "8.4"),
    ("mouthSmileRight", "8.4", 1, +1, "8.3"),
    ("mouthFrownLeft", "8.3", 1, -1, "8.4"),
    ("mouthDimpleLeft", "8.3", 0, +1, "8.4"),
    ("mouthStretchLeft", "8.3", 0, +1, "8.4"),
    ("mouthShrugUpper", "8.5", 1, +1, None),
    ("mouthLowerDownLeft", "8.7", 1, -1, "8.8"),
    ("mouthUpperUpLeft", "8.5", 1, +1, "8.6"),
    ("browDownLeft", "4.1", 1, -1, "4.2"),
    ("browInnerUp", "4.1", 1, +1, None),
    ("browOuterUpLeft", "4.5", 1, +1, "4.6"),
    ("noseSneerLeft", "9.1", 1, +1, "9.2"),
]


@pytest.mark.parametrize(("shape", "point", "axis", "sign", "other"), REGION, ids=[r[0] for r in REGION])
def test_each_shape_moves_its_region(head: fc.Face, moved: np.ndarray, shape: str, point: str, axis: int,
                                     sign: int, other: str | None) -> None:
    d = _d(moved, head, shape, point)
    assert sign * d[axis] > 1.5, (shape, point, d)
    if other is not None:
        ratio = 0.6 if shape.startswith("browDown") else 0.2
        assert np.linalg.norm(_d(moved, head, shape, other)) < ratio * abs(d[axis]), (shape, other)


def test_shapes_without_a_point_still_do_what_they_can(head: fc.Face, moved: np.ndarray) -> None:
    """The approximations: the lip shapes narrow the mouth, the press and shrug lift the chin, tongueOut
    moves the tongue, the cheek squint lifts the lower lid of its own side."""
    width = lambda k: _d(moved, head, k, "8.3")[0] - _d(moved, head, k, "8.4")[0]  # noqa: E731
    for k in ("mouthClose", "mouthRollLower", "mouthRollUpper", "cheekPuff", "mouthPressLeft"):
        assert width(k) < -1.5, (k, width(k))
    for k in ("mouthShrugLower", "mouthPressLeft", "mouthClose"):
        assert _d(moved, head, k, "2.1")[1] > 0.3, k
    tongue = head.part_mask("tongue")
    assert np.abs(moved[ARKIT_INDEX["tongueOut"]][tongue]).max() > 5e-3
    assert _d(moved, head, "cheekSquintLeft", "3.3")[1] > 0.5
    assert np.linalg.norm(_d(moved, head, "cheekSquintLeft", "3.4")) < 0.1


def test_pairs_are_mirror_images(head: fc.Face, moved: np.ndarray) -> None:
    """On the symmetric built-in head a Right shape is its Left twin reflected, state and geometry."""
    mm = fc.default_mirror_map()
    assert mm is not None
    flip = np.array([-1.0, 1.0, 1.0])
    for i, name in enumerate(ARKIT_NAMES):
        j = ARKIT_INDEX[mirror_name(name)]
        np.testing.assert_allclose(fc.mirror(TABLE[i]), TABLE[j], atol=1e-12, err_msg=name)
        err = np.abs(moved[j] - moved[i][mm] * flip).max()
        assert err < 1e-6 * head.height, (name, err)


def test_to_controls_sums_then_clamps() -> None:
    w = np.zeros(52)
    w[ARKIT_INDEX["mouthPucker"]] = w[ARKIT_INDEX["mouthFunnel"]] = 1.0  # 0.9 + 0.7 of the one sphincter
    c = to_controls(w)
    assert c[fc.INDEX["orbicularis_oris"]] == 1.0  # clamped to its range
    assert c[fc.INDEX["jaw_open"]] == pytest.approx(0.1)
    np.testing.assert_allclose(to_controls(np.eye(52)), TABLE)
    with pytest.raises(MienError, match=r"\(52,\) or \(K, 52\)"):
        to_controls(np.zeros(51))
    with pytest.raises(MienError, match="finite"):
        to_controls(np.full(52, np.nan))


def test_bounded_solve_recovers_weights() -> None:
    """Random ARKit weights on shapes that are the solve's own choice (one of each opposed pair, no trio
    that makes the same face two ways) come back from their controls; for any weights the solve's weights
    reproduce the controls and stay in [0, 1]."""
    rng = np.random.default_rng(3)
    chosen = ["eyeBlinkLeft", "eyeBlinkRight", "eyeLookUpLeft", "eyeLookOutRight", "eyeLookInLeft", "jawOpen",
              "jawLeft", "jawForward", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
              "mouthUpperUpLeft", "mouthUpperUpRight", "mouthLowerDownLeft", "mouthLowerDownRight", "browDownLeft",
              "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "noseSneerLeft",
              "noseSneerRight", "mouthStretchRight", "mouthShrugLower", "mouthPucker", "cheekSquintLeft"]
    idx = [ARKIT_INDEX[n] for n in chosen]
    w = np.zeros((60, 52))
    # Up to 0.8: no sum leaves a control's range (a clamped sum is a different face, not these weights).
    w[:, idx] = rng.uniform(0, 0.8, (60, len(idx))) * (rng.uniform(size=(60, len(idx))) < 0.5)
    assert np.all((w @ TABLE >= fc.LO) & (w @ TABLE <= fc.HI))
    got, res = from_controls(to_controls(w))
    np.testing.assert_allclose(got, w, atol=1e-4)
    assert np.abs(res / fc.SPAN).max() < 1e-5

    # eyeSquint is cheekSquint and a little blink (the same two controls): the solve takes the latter.
    sq = np.zeros(52)
    sq[ARKIT_INDEX["eyeSquintLeft"]] = 0.9
    got1, res1 = from_controls(to_controls(sq))
    assert got1[ARKIT_INDEX["eyeSquintLeft"]] < 1e-6 and got1[ARKIT_INDEX["cheekSquintLeft"]] > 0.5
    assert np.abs(res1 / fc.SPAN).max() < 1e-5

    w_any = rng.uniform(0, 1, (30, 52)) * (rng.uniform(size=(30, 52)) < 0.25)
    c = to_controls(w_any)
    got, res = from_controls(c)
    assert got.min() >= 0.0 and got.max() <= 1.0
    np.testing.assert_allclose(got @ TABLE - c, res, atol=1e-12)
    # Random sums can leave a range (clamped, so no weights make them): those rows may miss, the rest not.
    inside = np.all((w_any @ TABLE >= fc.LO) & (w_any @ TABLE <= fc.HI), axis=1)
    assert inside.sum() > 5 and np.abs(res[inside] / fc.SPAN).max() < 1e-3  # the sparsity cost's bias
    # Solving the solve's own face again gives the same face (the weights may differ where two sets of
    # shapes make it at nearly the same cost).
    again, _ = from_controls(to_controls(got))
    np.testing.assert_allclose(to_controls(again), to_controls(got), atol=1e-3 * fc.SPAN.max())
    assert np.abs((to_controls(again) - to_controls(got)) / fc.SPAN).max() < 1e-3


def test_solve_reports_what_arkit_cannot_carry() -> None:
    c = fc.from_mapping({"head_yaw": 30.0, "frontalis_inner_l": 0.25})
    w, res = from_controls(c)
    assert res[fc.INDEX["head_yaw"]] == pytest.approx(-30.0)  # no ARKit shape turns the head
    assert abs(res[fc.INDEX["frontalis_inner_l"]]) > 0.05  # no one-sided inner brow raise either
    with pytest.raises(MienError, match="shape"):
        from_controls(np.zeros(40))


def test_doc_table_is_the_code_table() -> None:
    """docs/arkit.md carries the table made from the code (its gen:arkit region, scripts/make_doc_reference.py)."""
    doc = (Path(__file__).resolve().parents[1] / "docs" / "arkit.md").read_text()
    assert f"<!-- gen:arkit -->\n{table_markdown()}<!-- /gen:arkit -->" in doc, \
        "docs/arkit.md's table is out of date: run .venv/bin/python scripts/make_doc_reference.py"
    assert len(table_rows()) == 52 and all(r[2] for r in table_rows())


# ----------------------------------------------------------------------------------------- the glTF pack


def test_preview_plays_each_shape_in_turn() -> None:
    t, w = preview(3, 0.5)
    np.testing.assert_allclose(t, [0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5])
    np.testing.assert_array_equal(w.argmax(axis=1)[1::2], [0, 1, 2])
    assert w[0].max() == 0 and w[-1].max() == 0 and (w.sum(axis=1) <= 1).all()


@pytest.fixture(scope="module")
def pack(synth: fc.Face, tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("arkit") / "pack.glb"
    write_arkit(p, synth)
    return p


def test_glb_validates_and_reads_back_as_deform(pack: Path, synth: fc.Face) -> None:
    from tests.test_export_gltf import _check_validator

    issues = _check_validator(pack)
    assert issues["numWarnings"] == 0, json.dumps(issues["messages"][:5], indent=1)
    anim = read_gltf(pack)
    assert anim.names == list(ARKIT_NAMES)
    np.testing.assert_allclose(anim.rest, synth.rest, atol=1e-6)
    want = fc.deform(synth, TABLE) - synth.rest
    err = np.abs(anim.targets - want).max()
    assert err < 1e-6 * max(synth.height, 1.0), err  # float32 rounding only
    assert np.abs(want[ARKIT_INDEX["jawOpen"]]).max() > 0.01 * synth.height  # the jaw really opens
    np.testing.assert_array_equal(anim.mesh_weights, np.zeros(52))
    assert len(anim.times) == 2 * 52 + 1


def test_targets_are_sparse_where_smaller(synth: fc.Face) -> None:
    baked = bake_arkit(synth, normals=False)
    blink = baked.positions[ARKIT_INDEX["eyeBlinkLeft"]]
    assert 0 < blink.rows.size < 0.2 * synth.n_vertices  # a lid is a small part of the head


def test_cli_export_arkit(synth: fc.Face, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    face_file = tmp_path / "face.yaml"
    fc.save_face(synth, face_file)
    out = tmp_path / "character.gltf"
    assert main(["export", "--arkit", "--face", str(face_file), "-o", str(out), "--no-normals"]) == 0
    assert "52 ARKit blendshapes" in capsys.readouterr().out
    anim = read_gltf(out)
    assert anim.names == list(ARKIT_NAMES)
    doc = json.loads(out.read_text())
    assert "NORMAL" not in doc["meshes"][0]["primitives"][0]["attributes"]


@pytest.mark.parametrize(("argv", "reason"), [
    (["export", "happy", "--arkit", "-o", "{d}/x.glb"], "leave out 'happy'"),
    (["export", "--arkit", "-o", "{d}/x.csv"], "name the output .glb or .gltf"),
    (["export", "--arkit", "--fps", "30", "-o", "{d}/x.glb"], "--fps do(es) not apply to --arkit"),
    (["export", "-o", "{d}/x.csv"], "a UNIT is needed"),
    (["export", "--arkit", "-o", "{d}/nofolder/x.glb"], "nofolder"),
])
def test_cli_export_arkit_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str],
                                    reason: str) -> None:
    assert main([a.replace("{d}", str(tmp_path)) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert reason in err and len(err.splitlines()) == 1, err
    assert not list(tmp_path.iterdir())


def test_a_rigged_mesh_keeps_its_vertex_order_and_uvs(tmp_path: Path) -> None:
    """A face from a file with UVs and materials (as mien rig makes): every glTF vertex maps back to the
    file's vertex (mesh.extras.sourceVertex, seam copies repeated), and its targets are the file vertex's."""
    import pygltflib

    from tests.test_export_mesh import _face

    face = _face()
    write_arkit(tmp_path / "rigged.glb", face, normals=False)
    anim = read_gltf(tmp_path / "rigged.glb")
    g = pygltflib.GLTF2().load(str(tmp_path / "rigged.glb"))
    src = np.array(g.meshes[0].extras["sourceVertex"])
    assert len(src) > face.n_vertices and set(src.tolist()) == set(range(face.n_vertices))
    assert "TEXCOORD_0" in str(g.meshes[0].primitives[0].attributes)
    want = (fc.deform(face, TABLE) - face.rest)[:, src]
    assert np.abs(anim.targets - want).max() < 1e-6 * max(face.height, 1.0)
    assert anim.names == list(ARKIT_NAMES)
