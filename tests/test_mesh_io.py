"""Faithful mesh I/O (issue 12 item 1): the OBJ reader keeps the file's own vertex list, UVs, normals,
materials and names; PLY / GLB keep their stored order; the face file carries the surface (face@2) and
still reads face@1; parts come from names; the ICT-FaceKit head rigs with all 26,719 of its vertices."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from facecore.errors import FileFormatError
from facecore.face import PARTS, Material, Surface, load_face, save_face
from facecore.meshio import load_mesh_data, read_obj
from facecore.partnames import part_for_name

ROOT = Path(__file__).resolve().parents[1]
ICT_DIR = ROOT.parent / "shared" / "meshes" / "ict_facekit"
ICT_OBJ = ICT_DIR / "generic_neutral_mesh.obj"
ICT_LANDMARKS = ROOT / "tests" / "data" / "ict_landmarks.yaml"

OBJ = """# a comment
mtllib m.mtl
o head
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0 0.5 0.5 0.5
v 2 1 \\
  0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
g front
usemtl skin
f 1/1/1 2/2/1 3/3/1 4/4/1
usemtl M_EyeOcclusion
f -4//1 5//1 6//1 -3//1

s off
f 2 5 6
"""

MTL = """newmtl skin
Kd 0.8 0.5 0.4
map_Kd tex.png
newmtl M_EyeOcclusion
Kd 0.5 0.5 0.5
d 0.25
"""


@pytest.fixture
def small(tmp_path: Path) -> Path:
    (tmp_path / "m.obj").write_text(OBJ)
    (tmp_path / "m.mtl").write_text(MTL)
    from PIL import Image

    Image.new("RGB", (4, 4), (200, 100, 50)).save(tmp_path / "tex.png")
    return tmp_path / "m.obj"


def test_obj_keeps_vertices_uvs_normals_materials_and_names(small: Path) -> None:
    m = read_obj(small)
    assert m.positions.shape == (6, 3)
    assert m.positions[5].tolist() == [2.0, 1.0, 0.0], "a continued line is one statement"
    assert m.positions[4].tolist() == [2.0, 0.0, 0.0], "vertex colours after x y z are read past"
    # quad -> 2, quad with negative indices -> 2, triangle -> 1; fans from the first corner, winding kept
    assert m.triangles.tolist() == [[0, 1, 2], [0, 2, 3], [2, 4, 5], [2, 5, 3], [1, 4, 5]]
    s = m.surface
    assert s is not None
    assert s.corner_uv.tolist()[:2] == [[0, 1, 2], [0, 2, 3]]
    assert (s.corner_uv[2:] == -1).all(), "v//vn and bare v corners have no UV"
    assert (s.corner_normal[:4] == 0).all() and (s.corner_normal[4] == -1).all()
    assert [x.name for x in s.materials] == ["skin", "M_EyeOcclusion"]
    assert s.triangle_material.tolist() == [0, 0, 1, 1, 1]
    assert s.materials[0].color == (0.8, 0.5, 0.4) and s.materials[0].texture is not None
    assert Path(s.materials[0].texture).name == "tex.png"
    assert s.materials[1].alpha == 0.25
    assert s.groups == ["head", "head/front"] and s.triangle_group.tolist() == [1] * 5
    assert m.warnings == []


@pytest.mark.parametrize(("text", "where", "what"), [
    ("v 0 0 0\nv 1 0 0\nv 0 x 0\nf 1 2 3\n", "line 3", "not a number"),
    ("v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n", "line 3", "needs 3 numbers"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4", "does not exist"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "line 4", "does not exist"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", "line 4", "does not exist"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4", "needs 3"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n", "line 4", "vt 1 does not exist"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n", "line 4", "not a vertex index"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nbanana 3\nf 1 2 3\n", "line 4", "not an OBJ statement"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", "line 4", "is not v, v/vt"),
    ("# c\nv 0 0 \\\n0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n", "line 6", "does not exist"),
    ("v 0 0 0\n", "", "no faces"),
])
def test_obj_errors_name_the_file_and_line(tmp_path: Path, text: str, where: str, what: str) -> None:
    p = tmp_path / "bad.obj"
    p.write_text(text)
    with pytest.raises(FileFormatError) as e:
        read_obj(p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg and what in msg, msg
    assert e.value.field == where, msg


def test_obj_missing_mtl_is_a_warning(tmp_path: Path) -> None:
    p = tmp_path / "a.obj"
    p.write_text("mtllib nope.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n")
    m = read_obj(p)
    assert m.surface is not None and m.surface.materials[0].name == "x"
    assert any("nope.mtl" in w for w in m.warnings)


def test_ply_and_glb_keep_their_stored_order(tmp_path: Path) -> None:
    """trimesh with process=False: duplicate and unreferenced vertices stay where the file has them."""
    import trimesh

    rng = np.random.default_rng(3)
    v = rng.normal(size=(9, 3))
    v[7] = v[2]  # a duplicate position that merging would fold
    f = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6], [6, 7, 0]])  # vertex 8 unreferenced
    for ext in ("ply", "glb"):
        path = tmp_path / f"m.{ext}"
        trimesh.Trimesh(v, f, process=False).export(path)
        m = load_mesh_data(path)
        assert np.allclose(m.positions, v, atol=1e-6), ext
        assert (m.triangles == f).all(), ext


def test_part_names() -> None:
    table = {"M_ScleraLeft": "sclera", "M_IrisRight": "iris", "M_EyeOcclusion": "shell", "TearLine": "shell",
             "M_LacrimalFluid": "shell", "M_EyeBlend": "shell", "M_EyeLashes": "eyelashes", "brows": "brows",
             "M_Teeth": "teeth", "lower_teeth": "lower_teeth", "Tongue": "tongue", "M_GumsTongue": "gums",
             "Cornea_L": "cornea", "M_Face": None, "argument": None}
    for name, part in table.items():
        assert part_for_name(name) == part, name


def _surface_face() -> fc.Face:
    face = fc.synthetic_face()
    n_tri = len(face.faces)
    rng = np.random.default_rng(0)
    surf = Surface(rng.random((40, 2)), rng.integers(-1, 40, (n_tri, 3)), rng.normal(size=(5, 3)),
                   rng.integers(-1, 5, (n_tri, 3)), [Material("a", (0.1, 0.2, 0.3), 0.5, "/tmp/t.png"),
                                                     Material("b")],
                   rng.integers(-1, 2, n_tri), ["g1"], np.zeros(n_tri, dtype=np.int64), np.diag([100.0] * 3 + [1]),
                   "x.obj")
    face.surface = surf
    surf.check(n_tri)
    return face


def test_face_file_round_trips_the_surface(tmp_path: Path) -> None:
    face = _surface_face()
    save_face(face, tmp_path / "f.yaml")
    assert (tmp_path / "f.yaml").read_text().startswith("schema: mien/face@2")
    back = load_face(tmp_path / "f.yaml")
    a, b = face.surface, back.surface
    assert a is not None and b is not None
    for name in ("uv", "corner_uv", "normals", "corner_normal", "triangle_material", "triangle_group", "to_file"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert b.materials == a.materials and b.groups == a.groups and b.source == "x.obj"
    # a face without a surface is still face@1, and face@1 files read
    plain = fc.synthetic_face()
    save_face(plain, tmp_path / "p.yaml")
    assert (tmp_path / "p.yaml").read_text().startswith("schema: mien/face@1")
    assert load_face(tmp_path / "p.yaml").surface is None


def test_face_file_refuses_a_bad_surface(tmp_path: Path) -> None:
    import yaml

    face = _surface_face()
    save_face(face, tmp_path / "f.yaml")
    doc = yaml.safe_load((tmp_path / "f.yaml").read_text())
    doc["surface"]["corner_uv"] = doc["surface"]["corner_uv"][:-3]
    (tmp_path / "g.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(FileFormatError, match="surface.corner_uv"):
        load_face(tmp_path / "g.yaml")
    doc = yaml.safe_load((tmp_path / "f.yaml").read_text())
    doc["schema"] = "mien/face@1"
    (tmp_path / "h.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(FileFormatError, match="needs schema mien/face@2"):
        load_face(tmp_path / "h.yaml")


# ------------------------------------------------------------------------------------------ ICT head


@pytest.fixture(scope="module")
def ict_face(tmp_path_factory: pytest.TempPathFactory) -> fc.Face:
    if not ICT_OBJ.is_file():
        pytest.skip(f"{ICT_OBJ} is not here (the ICT-FaceKit test mesh lives in ../shared/meshes/)")
    from facecore.meshio import rig_mesh

    return rig_mesh(ICT_OBJ, ICT_LANDMARKS)


def test_ict_obj_reads_as_the_file_has_it() -> None:
    if not ICT_OBJ.is_file():
        pytest.skip(f"{ICT_OBJ} is not here")
    m = read_obj(ICT_OBJ)
    lines = ICT_OBJ.read_text().splitlines()
    v = np.array([[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")])
    assert m.positions.shape == (26719, 3) and np.array_equal(m.positions, v)
    assert m.surface is not None and m.surface.uv.shape == (28911, 2)
    assert (m.surface.corner_uv >= 0).all() and len(m.surface.materials) == 12
    assert m.triangles.shape == (52220, 3)  # 548 triangles + 25 836 quads x 2


def test_ict_rig_keeps_every_vertex_and_names_its_parts(ict_face: fc.Face, tmp_path: Path) -> None:
    face = ict_face
    assert face.n_vertices == 26719
    lab = face.labels
    assert lab is not None

    def part(p: str) -> set[int]:
        return set(np.flatnonzero(lab == PARTS.index(p)).tolist())

    # the sclera's front, over the recessed iris, is the cornea (hidden when drawn, turning with the eye)
    assert part("sclera") | part("cornea") == set(range(21451, 22221)) | set(range(23021, 23791))
    assert 0 < len(part("cornea")) < len(part("sclera"))
    assert face.rig.eyes["l"].weights[sorted(part("cornea"))].min() in (0.0, 1.0)
    assert part("iris") == set(range(22221, 23021)) | set(range(23791, 24591))
    assert part("shell") == set(range(24591, 25351))
    assert part("eyelashes") == set(range(25351, 26719))
    assert part("upper_teeth") | part("lower_teeth") == set(range(17039, 21451))
    assert part("upper_teeth") and part("lower_teeth")
    assert set(face.rig.eyes) == {"l", "r"} and face.rig.jaw is not None
    # lower teeth ride the jaw, upper ones do not
    w = face.rig.jaw.hinge.weights
    assert w[sorted(part("lower_teeth"))].min() == 1.0 and w[sorted(part("upper_teeth"))].max() == 0.0
    # the way back to the file's coordinates
    s = face.surface
    assert s is not None
    assert np.allclose(s.file_positions(face.rest), read_obj(ICT_OBJ).positions, atol=1e-9)
    save_face(face, tmp_path / "ict.face.yaml")
    back = load_face(tmp_path / "ict.face.yaml")
    assert back.surface is not None and np.array_equal(back.surface.corner_uv, s.corner_uv)


def test_ict_lashes_close_with_the_lid(ict_face: fc.Face) -> None:
    """Eyelashes and helper shells take the rig weights of the skin under them (meshio.attach_to_skin)."""
    from facecore.deform import deform

    face = ict_face
    r = np.zeros(39)
    r[fc.controls.INDEX["eyelid_l"]] = 1.0
    moved = np.linalg.norm(deform(face, r) - face.rest, axis=1)
    lab = face.labels
    assert lab is not None
    lashes_l = (lab == PARTS.index("eyelashes")) & (face.rest[:, 0] > 0)
    # the upper lashes (about half of them) close with the lid, the lower ones stay with the lower lid
    assert 0.2 < np.mean(moved[lashes_l] > 0.005) < 0.7, "the left upper lashes follow the closing lid"
