"""OBJ / PLY / glTF export of a face with a surface: the file's vertex count and order, UVs and materials
kept; glTF seam copies share position and motion and map back through mesh.extras.sourceVertex."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.export.mesh import write_mtl, write_obj, write_ply
from facecore.face import Material, Surface
from facecore.meshio import load_mesh_data, read_obj


def _face() -> fc.Face:
    face = fc.synthetic_face()
    n_tri = len(face.faces)
    rng = np.random.default_rng(1)
    # UVs per corner with seams: each vertex's UV, except a band of triangles that get their own copies
    uv = np.vstack([rng.random((face.n_vertices, 2)), rng.random((30, 2))])
    corner = face.faces.copy()
    corner[:10] = face.n_vertices + np.arange(30).reshape(10, 3)
    mats = np.where(np.arange(n_tri) % 2 == 0, 0, 1)
    to_file = np.diag([100.0, 100.0, 100.0, 1.0])
    to_file[:3, 3] = (1.0, 2.0, 3.0)
    face.surface = Surface(uv, corner, np.zeros((0, 3)), np.full((n_tri, 3), -1), [Material("skin", (0.6, 0.5, 0.4)),
                           Material("M_EyeOcclusion", alpha=0.5)], mats, [], None, to_file, "x.obj")
    face.surface.check(n_tri)
    return face


def test_obj_export_keeps_count_order_uvs_and_materials(tmp_path: Path) -> None:
    face = _face()
    r = np.zeros(39)
    r[fc.controls.INDEX["zygomatic_major_l"]] = 0.2
    pos = fc.deform(face, r)
    write_mtl(tmp_path / "a.mtl", face)
    write_obj(tmp_path / "a.obj", face, pos, mtl="a.mtl")
    back = read_obj(tmp_path / "a.obj")
    s = face.surface
    assert s is not None and back.surface is not None
    assert np.allclose(back.positions, s.file_positions(pos), atol=1e-6)
    assert np.array_equal(back.triangles, face.faces)
    assert np.allclose(back.surface.uv, s.uv) and np.array_equal(back.surface.corner_uv, s.corner_uv)
    assert [m.name for m in back.surface.materials] == ["skin", "M_EyeOcclusion"]
    assert np.array_equal(back.surface.triangle_material, s.triangle_material)
    assert back.surface.materials[1].alpha == 0.5
    write_ply(tmp_path / "a.ply", face, pos)
    ply = load_mesh_data(tmp_path / "a.ply")
    assert np.allclose(ply.positions, s.file_positions(pos), atol=1e-3) and np.array_equal(ply.triangles, face.faces)


def test_gltf_seam_copies_share_position_and_motion(tmp_path: Path) -> None:
    import pygltflib

    from app.export.gltf import read_gltf, write_gltf

    face = _face()
    times = np.array([0.0, 1.0])
    vals = np.zeros((2, 39))
    vals[1, fc.controls.INDEX["zygomatic_major_l"]] = 0.25
    vals[1, fc.controls.INDEX["jaw_open"]] = 0.5
    write_gltf(tmp_path / "a.glb", face, times, vals, normals=False)
    anim = read_gltf(tmp_path / "a.glb")
    g = pygltflib.GLTF2().load(str(tmp_path / "a.glb"))
    extras = g.meshes[0].extras
    src = np.array(extras["sourceVertex"])
    assert extras["sourceVertexCount"] == face.n_vertices and len(src) == len(anim.rest) > face.n_vertices
    assert set(src.tolist()) == set(range(face.n_vertices))
    for k, t in enumerate(times):
        ref = fc.deform(face, vals[k])
        assert np.abs(anim.positions(float(t)) - ref[src]).max() < 1e-6 * face.height
    to_file = np.array(extras["toFile"]).reshape(4, 4)
    assert np.allclose(to_file, face.surface.to_file)  # type: ignore[union-attr]
    assert "TEXCOORD_0" in str(g.meshes[0].primitives[0].attributes)
    try:
        from app.export.gltf import validate

        report = validate(tmp_path / "a.glb")
    except FileNotFoundError as e:
        pytest.skip(f"the Khronos validator is not available: {e}")
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, report["issues"]
