"""The rig template on other meshes, mesh/landmark files, and ``mien rig``."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import facecore as fc
from facecore.controls import from_mapping
from facecore.errors import MienError
from facecore.face import PARTS
from facecore.head import design as D
from facecore.head.generate import build_skin
from facecore.head.parts import eyeball, mirror_part
from facecore.meshio import load_mesh, read_landmarks, rig_arrays
from facecore.template import REQUIRED

# Anisotropic proportions for the second head: wider, shorter, deeper.
S = np.array([1.10, 0.92, 1.05])


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


@pytest.fixture(scope="module")
def other(head: fc.Face) -> tuple[np.ndarray, np.ndarray, dict[str, list[float]]]:
    """A differently proportioned, differently meshed head in millimetres: the generator's skin on a grid
    1.8x coarser (a different triangulation), with eyeballs, scaled by S; its feature points as [x, y, z]
    (the built-in head's, scaled), for meshio to snap."""
    skin, f, _ = build_skin(1.8)
    ev, ef, _ = eyeball(D.EYE_CENTRE)
    rv, rf = mirror_part(ev, ef)
    verts = np.vstack([skin, ev, rv]) * S * 1000.0
    faces = np.vstack([f, ef + len(skin), rf + len(skin) + len(ev)])
    points = {k: (head.rest[v] * S * 1000.0).tolist() for k, v in head.landmarks.items()}
    return verts, faces, points


@pytest.fixture(scope="module")
def other_face(other) -> fc.Face:  # type: ignore[no-untyped-def]
    verts, faces, points = other
    return rig_arrays(verts, faces, points)


def test_second_mesh_is_rigged_in_metres_with_its_eyes(other_face: fc.Face) -> None:
    f = other_face
    assert f.n_vertices < 40_000
    es = np.linalg.norm(f.rest[f.landmarks["3.5"]] - f.rest[f.landmarks["3.6"]])
    assert es == pytest.approx(0.064 * S[0], rel=0.03)  # mm detected, scaled to metres
    assert set(f.rig.eyes) == {"l", "r"}  # eyeballs found as separate components
    assert PARTS[f.labels[f.landmarks["3.5"]]] == "eye_l"
    assert f.rig.tongue is None and f.rig.jaw is not None  # absent parts are simply absent


CASES = [
    ("zygomatic_major_l", 0.3, ["8.3", "8.5"]),
    ("risorius_l", 0.3, ["8.3"]),
    ("depressor_anguli_l", 0.3, ["8.3"]),
    ("levator_labii_l", 0.3, ["8.5"]),
    ("depressor_labii_l", 0.3, ["8.7"]),
    ("frontalis_inner_l", 0.3, ["4.1"]),
    ("frontalis_outer_l", 0.3, ["4.5", "4.3"]),
    ("corrugator_l", 0.3, ["4.1", "4.3"]),
    ("procerus", 0.3, []),
    ("orbicularis_oris", 1.0, ["8.3", "8.4", "8.1", "8.2"]),
    ("jaw_open", 1.0, ["2.1", "2.3", "8.2", "2.10"]),
    ("eyelid_l", 1.0, ["3.1"]),
    ("head_yaw", 30.0, ["9.3", "2.1"]),
]


@pytest.mark.parametrize("name,value,points", CASES, ids=[c[0] for c in CASES])
def test_same_template_moves_the_same_points_the_same_way(head: fc.Face, other_face: fc.Face, name: str,
                                                          value: float, points: list[str]) -> None:
    """On both heads the control moves its feature points in matching directions (the second head's
    displacement compared with the first's mapped through the same anisotropic scaling)."""
    r = from_mapping({name: value})
    da = fc.deform(head, r) - head.rest
    db = fc.deform(other_face, r) - other_face.rest
    moved_any = False
    for k in points or [k for k in head.landmarks if np.linalg.norm(da[head.landmarks[k]]) > 5e-4]:
        a = da[head.landmarks[k]] * S
        b = db[other_face.landmarks[k]]
        na, nb = np.linalg.norm(a), np.linalg.norm(b)
        assert na > 2e-4, f"{name} does not move {k} on the built-in head"
        assert nb > 0.3 * na, f"{name} barely moves {k} on the second head ({nb:.5f} vs {na:.5f})"
        cos = float(a @ b / (na * nb))
        assert cos > 0.8, f"{name} moves {k} another way on the second head (cos {cos:.2f})"
        moved_any = True
    assert moved_any


def test_second_mesh_eyelid_closes(other_face: fc.Face) -> None:
    f = other_face
    gap0 = np.linalg.norm(f.rest[f.landmarks["3.1"]] - f.rest[f.landmarks["3.3"]])
    p = fc.deform(f, from_mapping({"eyelid_l": 1.0}))
    gap = np.linalg.norm(p[f.landmarks["3.1"]] - p[f.landmarks["3.3"]])
    assert gap < 0.15 * gap0


def test_frame_comes_from_the_landmarks(other) -> None:  # type: ignore[no-untyped-def]
    """A mesh turned 90 degrees (facing +x, up along z) and in centimetres comes out in SPEC axes."""
    verts, faces, points = other
    rot = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # SPEC x,y,z -> file y,z,x
    v2 = verts @ rot.T / 10.0
    p2 = {k: (np.array(v) @ rot.T / 10.0).tolist() for k, v in points.items()}
    f = rig_arrays(v2, faces, p2, units="cm")
    assert f.rest[f.landmarks["9.3"], 2] > f.rest[f.landmarks["3.5"], 2]  # nose forward (+z)
    assert f.rest[f.landmarks["11.4"], 1] > f.rest[f.landmarks["2.1"], 1]  # up is +y
    assert f.rest[f.landmarks["3.5"], 0] > 0  # left eye at +x
    assert 0.2 < f.height < 0.36


def test_bad_landmarks_are_one_clear_error(other) -> None:  # type: ignore[no-untyped-def]
    verts, faces, points = other
    partial = {k: v for k, v in points.items() if k not in ("2.1", "8.3", "3.5")}
    with pytest.raises(MienError, match=r"missing required feature points: 2\.1, 3\.5, 8\.3"):
        rig_arrays(verts, faces, partial)
    with pytest.raises(MienError, match="wrong units"):
        rig_arrays(verts, faces, points, units="m")
    swapped = dict(points)
    swapped["3.5"], swapped["3.6"] = points["3.6"], points["3.5"]
    with pytest.raises(MienError, match="swapped"):
        rig_arrays(verts, faces, swapped)
    with pytest.raises(MienError, match="outside the mesh"):
        rig_arrays(verts, faces, {**points, "2.1": len(verts) + 5})


# ------------------------------------------------------------------------------------- files and CLI


@pytest.fixture(scope="module")
def small(tmp_path_factory, head: fc.Face):  # type: ignore[no-untyped-def]
    """A small skin-only head (coarse remesh, ~8k vertices) as files, with its landmarks as points."""
    skin, f, _ = build_skin(2.6)
    d = tmp_path_factory.mktemp("rig")
    import trimesh

    mesh = trimesh.Trimesh(skin * 1000.0, f, process=False)
    paths = {}
    for ext in ("obj", "ply", "off", "stl", "glb"):
        paths[ext] = d / f"head.{ext}"
        mesh.export(paths[ext])
    pts = {k: [round(float(c), 4) for c in head.rest[v] * 1000.0] for k, v in head.landmarks.items()}
    lm = d / "landmarks.yaml"
    lm.write_text(yaml.safe_dump({"schema": "mien/landmarks@1", "units": "mm", "points": pts}))
    return d, paths, lm, len(skin)


def test_load_mesh_formats(small) -> None:  # type: ignore[no-untyped-def]
    _, paths, _, n = small
    for ext, p in paths.items():
        v, f = load_mesh(p)
        assert len(v) == n, ext
        assert f.shape[1] == 3 and len(f) > n
    with pytest.raises(fc.FileFormatError, match="no such file"):
        load_mesh(paths["obj"].with_name("nope.obj"))


def test_read_landmarks_errors(tmp_path) -> None:
    p = tmp_path / "lm.yaml"
    p.write_text("schema: mien/landmarks@1\npoints: {'8.3': [1, 2]}\n")
    with pytest.raises(fc.FileFormatError, match=r"points\.8\.3"):
        read_landmarks(p)
    p.write_text("schema: mien/landmarks@1\nunits: furlong\npoints: {'8.3': 4}\n")
    with pytest.raises(fc.FileFormatError, match="units"):
        read_landmarks(p)
    p.write_text("'8.3': 4\n'2.1': [0.0, 0.1, 0.2]\n")  # a bare mapping is fine
    pts, units, parts = read_landmarks(p)
    assert pts["8.3"] == 4 and units is None and not parts


def test_mien_rig_cli(small, capsys) -> None:  # type: ignore[no-untyped-def]
    from app.cli import main

    d, paths, lm, n = small
    out = d / "face.yaml"
    assert main(["rig", str(paths["ply"]), "--landmarks", str(lm), "-o", str(out)]) == 0
    face = fc.load_face(out)
    assert face.n_vertices == n and face.rig.jaw is not None and not face.rig.eyes
    p = fc.deform(face, from_mapping({"jaw_open": 1.0, "zygomatic_major_l": 0.3}))
    assert np.abs(p - face.rest).max() > 0.005
    from app.faces import resolve_face

    assert resolve_face(out).n_vertices == n
    assert resolve_face(None) is fc.default_face()
    # Errors: one line on stderr, exit 2.
    doc = yaml.safe_load(lm.read_text())
    for k in ("2.1", "4.5", "9.15"):
        doc["points"].pop(k)
    bad = d / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    capsys.readouterr()
    assert main(["rig", str(paths["ply"]), "--landmarks", str(bad), "-o", str(d / "x.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "2.1, 4.5, 9.15" in err, err
    assert main(["rig", str(d / "missing.obj"), "--landmarks", str(lm), "-o", str(d / "x.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (d / "x.yaml").exists()


def test_required_points_are_in_spec(head: fc.Face) -> None:
    assert set(REQUIRED) <= set(head.landmarks)
