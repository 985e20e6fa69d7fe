"""Issue 13 item 2: the skin's wrinkle shading. facecore.wrinkles places the regions from the feature points
on any rigged head (the built-in head and ICT-FaceKit's), weighs them from the face state (0 at rest), and
the GPU's wrinkle pass computes the same per-vertex amplitudes (read back by transform feedback); the
drawn face changes where, and only where, a region is wrinkled; a neutral face is drawn unchanged."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import facecore as fc
from app.render.glsl import declared
from app.render.wrinkles import WRINKLE_ATTRIBUTES, WRINKLE_UNIFORMS, pack_wrinkles
from facecore.controls import HI, INDEX, from_mapping
from facecore.face import PARTS
from facecore.template.frame import face_frame
from facecore.wrinkles import N_SLOTS, REGIONS, region_weights, vertex_weights, wrinkle_rig

ROOT = Path(__file__).resolve().parent.parent
ICT_OBJ = ROOT.parent / "shared" / "meshes" / "ict_facekit" / "generic_neutral_mesh.obj"
ICT_LANDMARKS = ROOT / "tests" / "data" / "ict_landmarks.yaml"
AMP_TOL = 1e-5  # amplitudes are in [0, 1]; the GPU sums in float32

COL = {r.name: i for i, r in enumerate(REGIONS)}


@pytest.fixture(scope="module")
def builtin() -> fc.Face:
    return fc.default_face()


@pytest.fixture(scope="module")
def ict() -> fc.Face:
    if not ICT_OBJ.is_file():
        pytest.skip(f"{ICT_OBJ} is not here (the ICT-FaceKit test mesh lives in ../shared/meshes/)")
    from facecore.meshio import rig_mesh

    return rig_mesh(ICT_OBJ, ICT_LANDMARKS)


@pytest.fixture(scope="module", params=["builtin", "ict"])
def face(request: pytest.FixtureRequest) -> fc.Face:
    f: fc.Face = request.getfixturevalue(request.param)
    return f


@pytest.fixture(scope="module", params=["wide", "tall"])
def variant(request: pytest.FixtureRequest, builtin: fc.Face) -> fc.Face:
    """The built-in head's skin on another grid, scaled anisotropically and rigged from its feature points
    (tests/test_au_magnitudes.py's variants): the regions must transfer to other proportions and meshes."""
    from facecore.head import design as D
    from facecore.head.generate import build_skin
    from facecore.head.parts import eyeball, mirror_part
    from facecore.meshio import rig_arrays

    grid, scale = {"wide": (1.8, (1.10, 0.92, 1.05)), "tall": (1.4, (0.94, 1.06, 0.97))}[request.param]
    s = np.array(scale)
    skin, f, _ = build_skin(grid)
    ev, ef, _ = eyeball(D.EYE_CENTRE)
    rv, rf = mirror_part(ev, ef)
    verts = np.vstack([skin, ev, rv]) * s * 1000.0
    faces = np.vstack([f, ef + len(skin), rf + len(skin) + len(ev)])
    points = {k: (builtin.rest[v] * s * 1000.0).tolist() for k, v in builtin.landmarks.items()}
    return rig_arrays(verts, faces, points)


def at_max(*names: str) -> np.ndarray:
    return from_mapping({n: HI[INDEX[n]] for n in names})


# ------------------------------------------------------------------------------------ CPU reference


def test_weights_are_zero_at_rest_full_at_the_drivers_maximum_and_clamped():
    assert not region_weights(fc.zeros()).any()
    for i, reg in enumerate(REGIONS):
        name, _ = reg.drive[0]
        assert region_weights(at_max(name))[i] == pytest.approx(1.0), reg.name
    w_all = region_weights(fc.HI)
    assert (w_all == 1.0).all()
    assert np.array_equal(region_weights(fc.HI + 5 * fc.SPAN), w_all), "out of range clamps like the deformation"
    assert not region_weights(fc.LO).any(), "no control at its low end wrinkles the skin"
    # A side's muscle wrinkles its own side only.
    w = region_weights(at_max("frontalis_inner_l"))
    assert w[COL["forehead_inner_l"]] == 1.0 and w[COL["forehead_inner_r"]] == 0.0


def test_every_region_lies_where_its_lines_belong(face: fc.Face):
    assert_regions_in_place(face)


def test_every_region_lies_where_its_lines_belong_on_a_variant(variant: fc.Face):
    assert_regions_in_place(variant)


def assert_regions_in_place(face: fc.Face) -> None:
    """Mask-weighted centres in the face frame (x in eye separations, + the subject's left; y in eye-chin
    heights) against the feature points they are placed from."""
    wr = wrinkle_rig(face)
    fr = face_frame({k: face.rest[v] for k, v in face.landmarks.items()})
    loc = fr.local(face.rest)

    def P(k: str) -> np.ndarray:  # noqa: N802 - FDP ids read as names
        return fr.local(face.rest[face.landmarks[k]])

    def centre(name: str) -> np.ndarray:
        m = wr.masks[:, COL[name]]
        assert m.sum() > 0, f"{name}: empty on {face.name}"
        return (loc * m[:, None]).sum(axis=0) / m.sum()

    brow_top = max(P(k)[1] for k in ("4.1", "4.3", "4.5"))
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        fi, fo = centre(f"forehead_inner_{side}"), centre(f"forehead_outer_{side}")
        assert fi[1] > brow_top and fo[1] > brow_top, "forehead lines above the brows"
        assert 0 < sgn * fi[0] < sgn * fo[0] < 1.0, "inner medial of outer, on its own side"
        g = centre(f"glabella_{side}")
        assert 0 < sgn * g[0] < abs(P("4.1")[0]), "glabellar lines between the inner brow heads"
        cf = centre(f"crows_feet_{side}")
        outer = max(abs(P("3.7")[0]), abs(P("3.8")[0]))
        assert sgn * cf[0] > outer and abs(cf[1]) < 0.2, "crow's feet beside the outer eye corner"
        nl = centre(f"nasolabial_{side}")
        assert sgn * nl[0] > abs(P("9.1")[0]) and P("8.3")[1] - 0.15 < nl[1] < P("9.1")[1] + 0.05, (
            "the nasolabial fold runs from beside the nose wing past the mouth corner")
        ll = centre(f"lower_lid_{side}")
        assert abs(P("3.11")[0]) < sgn * ll[0] < outer + 0.1 and ll[1] < P("3.3")[1], "below the lower lid"
        c = centre(f"chin_{side}")
        assert c[1] < P("8.2")[1] and sgn * c[0] > 0, "the chin boss, below the lower lip"
    pr = centre("procerus")
    assert abs(pr[0]) < 0.05 and P("3.11")[1] - 0.05 < pr[1] < P("4.1")[1], "procerus at the root of the nose"


def test_masks_stay_off_eyes_lips_teeth_and_the_back_of_the_head(face: fc.Face):
    wr = wrinkle_rig(face)
    assert face.labels is not None
    allowed = np.isin(face.labels, [PARTS.index("skin"), PARTS.index("lids")])
    any_mask = wr.masks.max(axis=1)
    assert (any_mask[~allowed] == 0).all()
    fr = face_frame({k: face.rest[v] for k, v in face.landmarks.items()})
    behind = fr.local(face.rest)[:, 2] < -1.5  # well behind the ears' front
    assert (any_mask[behind] == 0).all()
    assert wr.masks.min() >= 0.0
    assert (wr.masks.max(axis=0) <= [r.strength for r in REGIONS]).all()


def test_masks_mirror_on_the_symmetric_built_in_head(builtin: fc.Face):
    mirror = fc.default_mirror_map()
    wr = wrinkle_rig(builtin)
    for reg in REGIONS:
        if reg.name.endswith("_l"):
            left, right = wr.masks[:, COL[reg.name]], wr.masks[:, COL[reg.name[:-2] + "_r"]]
            np.testing.assert_allclose(left[mirror], right, atol=1e-9, err_msg=reg.name)


def test_a_face_without_feature_points_has_no_wrinkles():
    face = fc.synthetic_face()
    bare = fc.Face(face.rest, face.faces, face.rig, landmarks={}, labels=face.labels, name="bare")
    assert not vertex_weights(bare, fc.HI).any()


# ------------------------------------------------------------------------------------ GPU


def test_the_wrinkle_pass_declares_what_the_packing_writes(builtin: fc.Face):
    assert set(declared("wrinkles.vert", "uniform")) == set(WRINKLE_UNIFORMS)
    assert set(declared("wrinkles.vert", "in")) == set(WRINKLE_ATTRIBUTES)
    pack = pack_wrinkles(builtin)
    assert set(pack.uniforms) == set(WRINKLE_UNIFORMS) and pack.active
    assert pack.phase.shape == (builtin.n_vertices, 2 * N_SLOTS)
    shade_in = declared("shade.vert", "in")
    assert {"in_wphase_a", "in_wphase_b", "in_wrinkle"} <= set(shade_in)
    assert "u_wrinkle_shape" in declared("shade.frag", "uniform")


def _states() -> list[tuple[str, np.ndarray]]:
    rng = np.random.default_rng(13)
    out = [("rest", fc.zeros()), ("all hi", fc.HI.copy()), ("all lo", fc.LO.copy())]
    out += [(f"random {k}", rng.uniform(fc.LO, fc.HI)) for k in range(3)]
    out.append(("out of range", rng.uniform(fc.LO - fc.SPAN, fc.HI + fc.SPAN)))
    out.append(("half contractions", 0.5 * fc.HI))
    for reg in REGIONS:
        out.append((reg.name, 0.6 * at_max(*(n for n, _ in reg.drive))))
    return out


@pytest.fixture(scope="module")
def ctx():
    from app.render.context import headless_context

    return headless_context()


@pytest.mark.gl
def test_gpu_wrinkle_amplitudes_equal_the_cpu_reference(face: fc.Face, ctx):
    from app.render.renderer import FaceRenderer

    fr = FaceRenderer(ctx, face)
    try:
        worst = 0.0
        for label, r in _states():
            fr.update(r)
            got = fr.wrinkle_amplitudes()
            want = vertex_weights(face, r)
            err = float(np.abs(got - want).max())
            assert err <= AMP_TOL, f"{face.name} {label}: amplitude off by {err:.3g}"
            worst = max(worst, err)
        # Not vacuous: every slot is wrinkled somewhere at full contraction, on both sides.
        fr.update(fc.HI)
        amp = fr.wrinkle_amplitudes()
        assert (amp.max(axis=0) > 0.9).all()
        # And the wrinkle program draws (the ICT head through its UV-split draw vertices).
        from app.render.camera import Camera

        cam = Camera.framed(face, "front", aspect=1.0, region="face")
        pictures = []
        fr.update(at_max(*(n for reg in REGIONS for n, _ in reg.drive)))  # the head still, facing the camera
        for on in (False, True):
            fr.wrinkles = on
            fr.draw(cam, (128, 128))
            pictures.append(fr.read_image().astype(int))
        assert np.abs(pictures[1] - pictures[0]).max() > 12, f"{face.name}: wrinkles show"
    finally:
        fr.release()


@pytest.mark.gl
def test_wrinkles_change_the_picture_only_where_and_when_they_should(builtin: fc.Face):
    from app.render.image import render_image, renderer_for

    size = (160, 160)
    r = at_max("frontalis_inner_l", "frontalis_inner_r", "frontalis_outer_l", "frontalis_outer_r")
    rest_off = render_image(builtin, fc.zeros(), size, region="face", wrinkles=False)
    brows_off = render_image(builtin, r, size, region="face", wrinkles=False)
    assert renderer_for(builtin).wrinkles is False
    rest_on = render_image(builtin, fc.zeros(), size, region="face")
    brows_on = render_image(builtin, r, size, region="face")
    fr = renderer_for(builtin)
    assert fr.wrinkles is True and fr.wrinkled(), "raised brows draw with the wrinkle program"
    fr.update(fc.zeros())
    assert not fr.wrinkled(), "a neutral face draws with the plain program, as it always did"
    assert np.array_equal(rest_on, rest_off), "a neutral face is drawn exactly as without wrinkles"
    diff = np.abs(brows_on.astype(int) - brows_off.astype(int)).max(axis=2)
    rows = np.flatnonzero(diff.max(axis=1) > 12)
    assert len(rows) > 5, "forehead lines show"
    assert rows.max() < size[1] * 0.45, "and only on the forehead (the upper part of the face frame)"


@pytest.mark.gl
def test_mien_render_and_sheet_take_no_wrinkles(tmp_path: Path, builtin: fc.Face):
    from PIL import Image

    from app.cli import main

    out = {}
    for flag in ([], ["--no-wrinkles"]):
        path = tmp_path / f"surprise{len(flag)}.png"
        assert main(["render", "surprise", "-o", str(path), "--size", "128x128", *flag]) == 0
        out[len(flag)] = np.asarray(Image.open(path)).astype(int)
        sheet = tmp_path / f"sheet{len(flag)}.png"
        assert main(["sheet", "surprise", "-o", str(sheet), "--size", "96x96", *flag]) == 0
        out[10 + len(flag)] = np.asarray(Image.open(sheet)).astype(int)
    assert np.abs(out[0] - out[1]).max() > 12, "surprise raises the brows: forehead lines unless told not to"
    assert np.abs(out[10] - out[11]).max() > 12
