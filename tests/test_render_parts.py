"""The renderer's plain-numpy parts, without a GL context: materials (app/render/materials.py), topology
fans (app/render/topology.py) and the overlay geometry (app/render/overlays.py)."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.render.glsl import declared
from app.render.materials import (
    KIND_EYE,
    MAX_PARTS,
    eye_geometry,
    material_uniforms,
    mouth_front,
    part_material,
    vertex_materials,
)
from app.render.overlays import OVERLAY_ATTRIBUTES, OVERLAYS, overlay_geometry
from app.render.packing import DEFORM_ATTRIBUTES, pack_rig
from app.render.topology import TEXTURE_WIDTH, fan_lists, texture_rows


@pytest.fixture(scope="module")
def face():
    return fc.synthetic_face()


# ------------------------------------------------------------------------------------------- topology


def fan_normals(p, adjacency, ring):
    idx = np.repeat(np.arange(len(p)), adjacency[:, 1])
    a, b, va, vb = ring[:-1], ring[1:], idx[:-1], idx[1:]
    ok = (a >= 0) & (b >= 0) & (va == vb)
    cr = np.cross(p[a[ok]] - p[va[ok]], p[b[ok]] - p[va[ok]])
    n = np.stack([np.bincount(va[ok], weights=cr[:, k], minlength=len(p)) for k in range(3)], axis=1)
    return n, int(ok.sum())


def test_fan_lists_reproduce_vertex_normals(face):
    adjacency, ring = fan_lists(face.faces, face.n_vertices)
    n, used = fan_normals(face.rest, adjacency, ring)
    assert used == 3 * len(face.faces), "every triangle counted once at each of its corners"
    # Fans: one entry per corner plus about one per vertex, not two per corner as a triangle list would be.
    assert len(ring) <= 3 * len(face.faces) + 2 * face.n_vertices
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(n, fc.vertex_normals(face.rest, face.faces), atol=1e-12)


def test_fan_lists_survive_open_and_non_manifold_meshes():
    # A fan around vertex 0 that is open (a boundary), a bowtie at vertex 5 (two fans meeting at a
    # point), a triangle repeated with the same winding (an edge used twice) and a degenerate triangle.
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [5, 6, 7], [5, 8, 9], [0, 1, 2], [3, 3, 4]])
    rng = np.random.default_rng(0)
    p = rng.normal(size=(10, 3))
    adjacency, ring = fan_lists(faces, 10)
    n, used = fan_normals(p, adjacency, ring)
    assert used == 3 * len(faces)
    v0, v1, v2 = (p[faces[:, k]] for k in range(3))
    fn = np.cross(v1 - v0, v2 - v0)
    want = np.stack([sum(np.bincount(faces[:, k], weights=fn[:, a], minlength=10) for k in range(3))
                     for a in range(3)], axis=1)
    np.testing.assert_allclose(n, want, atol=1e-12)


def test_texture_rows_hold_every_texel():
    assert texture_rows(0) == 1 and texture_rows(1) == 1
    assert texture_rows(TEXTURE_WIDTH) == 1 and texture_rows(TEXTURE_WIDTH + 1) == 2


# ------------------------------------------------------------------------------------------ materials


def test_materials_cover_every_part_name():
    assert part_material("upper_teeth")[0] == part_material("molar_teeth")[0]
    assert part_material("mouth")[1][0] < 0.5, "the mouth cavity is dark"
    assert part_material("brows")[1][0] < 0.4
    assert part_material("something_new") == part_material("skin")


def test_vertex_materials_label_parts_and_eye_slots(face):
    mats = vertex_materials(face)
    assert mats.shape == (face.n_vertices, 2) and mats.dtype == np.int32
    np.testing.assert_array_equal(mats[:, 0], np.clip(face.labels, 0, MAX_PARTS - 1))
    eye = np.array([part_material(fc.face.PARTS[p])[0] == KIND_EYE for p in mats[:, 0]])
    assert (mats[~eye, 1] == -1).all(), "only eye-shaded vertices get an eye slot"
    assert set(np.unique(mats[eye, 1])) <= {0, 1} and (mats[eye, 1] >= 0).any()
    # Each slot is the eye whose rotation moves the vertex.
    for k, e in enumerate(face.rig.eyes.values()):
        assert (np.asarray(e.weights)[mats[:, 1] == k] > 0.5).all()


def test_eye_and_mouth_geometry_are_on_the_rest_face(face):
    centres, forward, (iris, pupil) = eye_geometry(face)
    assert centres.shape == (2, 3) and forward.shape == (2, 3)
    np.testing.assert_allclose(np.linalg.norm(forward, axis=1), 1.0)
    assert forward[:, 2].min() > 0.9, "a face looking down +z gazes along +z at rest"
    assert 0.0 < pupil < iris < np.pi / 2
    front, depth = mouth_front(face)
    assert front.shape == (3,) and depth > 0
    lo, hi = face.rest.min(axis=0), face.rest.max(axis=0)
    assert (lo <= front).all() and (front <= hi).all()


def test_material_uniforms_are_shade_uniforms_in_their_layout(face):
    values = material_uniforms(face)
    declared_names = set(declared("shade.frag", "uniform")) | set(declared("shade.vert", "uniform"))
    assert set(values) <= declared_names
    assert len(values["u_part_kind"]) == 4 * MAX_PARTS and len(values["u_part_color"]) == 12 * MAX_PARTS
    assert len(values["u_eye_centre_rest"]) == len(values["u_eye_forward"]) == 2 * 3 * 4
    assert len(values["u_iris_pupil"]) == 8 and len(values["u_mouth_depth"]) == 4


# ------------------------------------------------------------------------------------ overlay geometry


def test_overlay_geometry_lays_out_every_layer(face):
    geo = overlay_geometry(face, pack_rig(face, fp64=False))
    rig = face.rig
    width = sum(int(DEFORM_ATTRIBUTES[n][0]) for n in OVERLAY_ATTRIBUTES) + 4  # inputs, then rgba
    assert OVERLAY_ATTRIBUTES[0] == "in_rest" and "in_rest_lo" not in OVERLAY_ATTRIBUTES
    assert geo.data.dtype == np.float32 and geo.data.ndim == 2 and geo.data.shape[1] == width
    # The layers follow each other in OVERLAYS order and cover every row once.
    at = 0
    for layer in OVERLAYS:
        _mode, first, count = geo.ranges[layer]
        assert first == at
        at += count
    assert at == len(geo.data)
    assert geo.ranges["muscles"][2] == 2 * len(rig.muscles), "one line (origin, insertion) per muscle"
    assert geo.ranges["points"][2] == len(face.landmarks)
    assert set(geo.muscle_ranges) == set(rig.muscles) | set(rig.sphincters)
    for name, (first, count) in geo.muscle_ranges.items():
        layer = "zones" if name in rig.muscles else "sphincters"
        assert count > 0 and first + count <= geo.ranges[layer][2]
    # A muscle line starts at the muscle's origin and ends at its insertion; colours are the last 4 columns.
    m0 = next(iter(rig.muscles.values()))
    line = geo.data[geo.first("muscles"):geo.first("muscles") + 2]
    np.testing.assert_allclose(line[0, :3], m0.origin, atol=1e-6)
    np.testing.assert_allclose(line[1, :3], m0.insertion, atol=1e-6)
    assert (geo.data[:, -1] > 0).all(), "every overlay vertex is visible"
