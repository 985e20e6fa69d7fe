"""The uniforms and vertex attributes the deformation shader declares are exactly what the packing
writes (STYLE.md rule 6), with matching types and sizes; the compiled program agrees."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from app.render.context import headless_context
from app.render.glsl import declared, load_source
from app.render.packing import (
    DEFORM_ATTRIBUTES,
    DEFORM_UNIFORMS,
    MAX_MASKS,
    REAL_UNIFORMS,
    RigPackingError,
    controls_uniform,
    pack_rig,
)

# GLSL type -> (components per element, numpy dtype kind) for the types the deformation uses.
GLSL_TYPES = {"float": (1, "f"), "int": (1, "i"), "vec2": (2, "f"), "vec3": (3, "f"), "vec4": (4, "f"),
              "mat3": (9, "f"), "uvec2": (2, "u"), "real": (1, "f"), "real3": (3, "f")}


@pytest.fixture(scope="module")
def packed():
    return pack_rig(fc.synthetic_face())


def _array_len(decl: str) -> int:
    if "[" not in decl:
        return 1
    n = decl.split("[")[1].rstrip("]")
    consts = {"N_CONTROLS": 39, "N_MUSCLES": 23, "N_SPHINCTERS": 3, "N_BULGE_TABLE": 32}
    return consts[n] if n in consts else int(n)


def test_declared_uniforms_are_exactly_the_packed_ones(packed):
    decl = declared("deform.glsl", "uniform")
    assert set(decl) == set(DEFORM_UNIFORMS)
    assert set(packed.uniforms) == set(DEFORM_UNIFORMS)
    assert list(decl) == list(DEFORM_UNIFORMS), "keep DEFORM_UNIFORMS in declaration order"
    for name, typ in decl.items():
        base = typ.split("[")[0]
        comps, kind = GLSL_TYPES[base]
        arr = packed.uniforms[name]
        real = base.startswith("real")
        size = 8 if real else 4  # pack_rig defaults to the fp64 variant: the state and positions in double
        assert arr.dtype.kind == kind and arr.dtype.itemsize == size, (name, arr.dtype)
        assert real == (name in REAL_UNIFORMS), name
        assert arr.size == comps * _array_len(typ), (name, arr.size, typ)


def test_declared_attributes_are_exactly_the_packed_ones(packed):
    decl = declared("deform.vert", "in")
    assert list(decl) == list(DEFORM_ATTRIBUTES)
    assert list(packed.attributes) == list(DEFORM_ATTRIBUTES)
    n = packed.n_vertices
    for name, typ in decl.items():
        comps, kind = GLSL_TYPES[typ]
        assert DEFORM_ATTRIBUTES[name] == f"{comps}{kind}"
        a = packed.attributes[name]
        assert a.shape == (n, comps) and a.dtype.kind == kind and a.dtype.itemsize == 4 and a.flags.c_contiguous
    assert packed.interleaved().shape == (n, sum(GLSL_TYPES[t][0] for t in decl.values()))


@pytest.mark.gl
@pytest.mark.parametrize("fp64", [True, False])
def test_compiled_program_uses_only_packed_inputs(fp64):
    ctx = headless_context()
    packed = pack_rig(fc.synthetic_face(), fp64=fp64)
    defines = {"MIEN_FP64": 1} if fp64 else {}
    prog = ctx.program(vertex_shader=load_source("deform.vert", defines), varyings=["v_position", "v_position_lo"])
    uniforms = {}
    attributes = {}
    for name in prog:
        member = prog[name]
        kind = type(member).__name__
        if kind == "Uniform":
            uniforms[name] = member
        elif kind == "Attribute":
            attributes[name] = member
    assert set(uniforms) <= set(DEFORM_UNIFORMS)
    assert set(attributes) == set(DEFORM_ATTRIBUTES)
    for name, u in uniforms.items():
        assert u.array_length * u.dimension == packed.uniforms[name].size, name
        double = u.gl_type in (0x140A, 0x8FFC, 0x8FFD, 0x8FFE)  # GL_DOUBLE, GL_DOUBLE_VEC2/3/4
        assert double == (packed.uniforms[name].dtype == np.float64), name
    prog.release()


def test_packing_follows_the_rig(packed):
    face = fc.synthetic_face()
    rig = face.rig
    u = packed.uniforms
    m = fc.MUSCLE_NAMES.index("zygomatic_major_l")
    np.testing.assert_allclose(u["u_origin"].reshape(23, 3)[m], rig.muscles["zygomatic_major_l"].origin, rtol=1e-6)
    assert u["u_zone_rad"][m] == pytest.approx(np.radians(rig.muscles["zygomatic_major_l"].zone_deg))
    assert list(u["u_muscle_control"]) == [fc.INDEX[n] for n in fc.MUSCLE_NAMES]
    # Rigid weights as float pairs that sum back to the float64 weights.
    a = packed.attributes
    hinge = a["in_hinge_w"].astype(np.float64) + a["in_hinge_w_lo"]
    rigid = a["in_rigid_w"].astype(np.float64) + a["in_rigid_w_lo"]
    np.testing.assert_allclose(hinge[:, 0], rig.jaw.hinge.weights, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rigid[:, 2], rig.head.weights, rtol=0, atol=1e-14)
    # Rest positions as a float pair that sums back to float64 exactly enough.
    pair = packed.attributes["in_rest"].astype(np.float64) + packed.attributes["in_rest_lo"]
    np.testing.assert_allclose(pair, face.rest, rtol=0, atol=1e-14)
    assert u["u_origin"].dtype == np.float64 and pack_rig(face, fp64=False).uniforms["u_origin"].dtype == np.float32
    assert u["u_has_jaw"][0] == 1 and u["u_has_tongue"][0] == 1 and u["u_has_head"][0] == 1
    # The head frame goes up column-major: GLSL's column j is the frame's column j.
    np.testing.assert_allclose(u["u_head_frame"].reshape(3, 3).T, rig.head.frame)


def test_absent_parts_are_switched_off():
    face = fc.synthetic_face(n_lat=8, n_lon=8)
    rig = face.rig
    rig.muscles.pop("procerus")
    rig.sphincters.pop("orbicularis_oris")
    rig.eyelids.pop("r")
    rig.jaw = None
    p = pack_rig(face)
    assert p.uniforms["u_muscle_mask"][fc.MUSCLE_NAMES.index("procerus")] == -1
    assert p.uniforms["u_sph_mask"][0] == -1
    assert list(p.uniforms["u_lid_control"]) == [fc.INDEX["eyelid_l"], -1]
    assert p.uniforms["u_has_jaw"][0] == 0
    assert not p.attributes["in_hinge_w"][:, 0].any()


def test_too_many_masks_is_one_clear_error():
    face = fc.synthetic_face(n_lat=8, n_lon=8)
    rig = face.rig
    for k, m in enumerate(list(rig.muscles.values())[: MAX_MASKS + 1]):
        m.mask = f"mask{k}"
        rig.masks[m.mask] = np.ones(face.n_vertices)
    with pytest.raises(RigPackingError, match="mask slots"):
        pack_rig(face)


def test_controls_are_not_clamped_by_the_packing():
    r = fc.HI + 1.0
    np.testing.assert_array_equal(controls_uniform(r), r)
    np.testing.assert_array_equal(controls_uniform(r, fp64=False), r.astype(np.float32))
    with pytest.raises(fc.ControlError):
        controls_uniform(np.full(39, np.inf))


def test_linear_bits_cover_every_vertex_a_field_moves():
    """A vertex whose bit is clear must have exactly zero field on the CPU: the shader skips it."""
    from facecore.deform import linear_fields

    face = fc.synthetic_face()
    p = pack_rig(face)
    bits = p.attributes["in_bits"]
    fields = linear_fields(face.rest, face.rig)
    for j, f in enumerate(fields):
        col, bit = (0, j) if j < 23 else (1, j - 23)
        on = (bits[:, col] >> np.uint32(bit)) & np.uint32(1)
        moved = np.abs(f).max(axis=1) > 0
        assert not np.any(moved & (on == 0)), f"field {j} moves vertices its bit skips"
        assert on.sum() < 0.6 * face.n_vertices, "the reach should be local"
    # And the interleaved rig buffer keeps the bits exactly.
    inter = p.interleaved()
    np.testing.assert_array_equal(inter[:, 6:8].view(np.uint32), bits)


def test_mask_slots_are_the_shaders_mat4_columns():
    """The template packs windows into MASK_SLOTS slots; the shader reads them as one mat4 of in_mask_a..d.
    One constant (facecore.template.MASK_SLOTS), and the shader's layout holds exactly that many."""
    import re

    from app.render.packing import DEFORM_ATTRIBUTES
    from app.resources import shader_path
    from facecore.template import MASK_SLOTS

    assert MAX_MASKS == MASK_SLOTS
    mask_columns = [a for a in DEFORM_ATTRIBUTES if a.startswith("in_mask_")]
    vert = shader_path("deform.vert").read_text()
    declared = re.findall(r"in vec4 (in_mask_\w+);", vert)
    assert declared == mask_columns
    assert 4 * len(declared) == MASK_SLOTS  # four components a column
    assert "mat4 masks" in shader_path("deform.glsl").read_text()
