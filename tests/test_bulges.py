"""The skin's secondary motion as geometry (issue 13 item 2, facecore/bulges.py): zero at rest, the right
way and size (millimetres for a head with a 64 mm eye separation, so the built-in and ICT heads share the
ranges), local, left and right apart, off exactly when the rig or a render turns it off, and the rig file
keeps the setting (rig@2) while rig@1 files still read."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.bulges import BULGES, bulge_rig, region_weights, secondary_fields, with_secondary
from facecore.controls import HI, INDEX, from_mapping
from facecore.deform import evaluate, forward_model, linear_basis
from facecore.errors import FileFormatError
from facecore.rig import Secondary, rig_from_doc, rig_to_doc
from facecore.template.frame import estimate_optional, face_frame


@pytest.fixture(scope="module", params=["built-in", "ict"])
def face(request: pytest.FixtureRequest) -> fc.Face:
    if request.param == "built-in":
        return fc.default_face()
    got: fc.Face = request.getfixturevalue("ict_face")
    return got


def _frame(face: fc.Face):  # type: ignore[no-untyped-def]
    return face_frame(estimate_optional({k: face.rest[v] for k, v in face.landmarks.items()}))


_OFF: dict[int, fc.Face] = {}


def _off(face: fc.Face) -> fc.Face:
    if id(face) not in _OFF:
        _OFF[id(face)] = with_secondary(face, 0.0)
    return _OFF[id(face)]


def _secondary(face: fc.Face, controls: dict[str, float]) -> np.ndarray:
    """(V, 3) what the secondary motion adds to the deformation for ``controls`` at the given values."""
    r = from_mapping(controls)
    out: np.ndarray = fc.deform(face, r) - fc.deform(_off(face), r)
    return out


def _mm(face: fc.Face, d: np.ndarray) -> np.ndarray:
    """Displacements (..., 3) in millimetres in the face frame (x left, y up, z forward), scaled to a 64 mm
    eye separation."""
    fr = _frame(face)
    out: np.ndarray = (d @ fr.rot.T) * 1000.0 * 0.064 / fr.es
    return out


ZYG = {"zygomatic_major_l": 0.3, "zygomatic_major_r": 0.3}


def test_zero_at_rest(face: fc.Face) -> None:
    assert not region_weights(fc.zeros()).any()
    np.testing.assert_array_equal(fc.deform(face, fc.zeros()), face.rest)
    # Every region's field exists on a rigged head (else the rest of this file tests nothing).
    assert all(np.abs(f).max() > 0.0005 * _frame(face).es for f in bulge_rig(face).fields), [b.name for b in BULGES]


def test_cheek_bunches_up_and_forward_and_the_fold_deepens(face: fc.Face) -> None:
    """Zygomatic major at its maximum: the cheek's most moved point goes forward 1.5-4 mm and up 1-3 mm
    beyond what the muscle does; the lip side of the nasolabial fold (the mouth corner 8.3) stays within
    0.3 mm, so the fold between them deepens by the cheek's push; the lower lid is not reached."""
    d = _mm(face, _secondary(face, ZYG))
    fr = _frame(face)
    loc = fr.local(face.rest)
    cheek = (loc[:, 0] > 0.3) & (loc[:, 1] < -0.1) & (loc[:, 1] > -0.5)
    i = np.flatnonzero(cheek)[np.argmax(np.linalg.norm(d[cheek], axis=1))]
    assert 1.5 <= d[i, 2] <= 4.0, f"cheek forward {d[i, 2]:.2f} mm"
    assert 1.0 <= d[i, 1] <= 3.0, f"cheek up {d[i, 1]:.2f} mm"
    assert d[i, 0] > -0.5  # outward or nowhere, never in toward the nose
    assert np.linalg.norm(d[face.landmarks["8.3"]]) < 0.3
    assert np.linalg.norm(d[face.landmarks["3.3"]]) < 0.05


def test_the_cheek_raise_pushes_the_lower_lid_up(face: fc.Face) -> None:
    """Orbicularis oculi at its maximum (AU6): the lower lid margin (3.3) rises 0.3-1.5 mm more than the
    sphincter's own squeeze moves it, and slides forward a little over the eye rather than into it."""
    lid = _mm(face, _secondary(face, {"orbicularis_oculi_l": 1.0}))[face.landmarks["3.3"]]
    assert 0.3 <= lid[1] <= 1.5 and abs(lid[0]) < 0.1 * lid[1] and 0.0 < lid[2] < lid[1], np.round(lid, 2)


def test_chin_boss_raises_and_bulges_with_mentalis(face: fc.Face) -> None:
    """Mentalis at its maximum: the chin's most moved point goes forward 1.2-3.5 mm and up 0.4-2.5 mm."""
    d = _mm(face, _secondary(face, {"mentalis_l": 0.3, "mentalis_r": 0.3}))
    loc = _frame(face).local(face.rest)
    chin = (np.abs(loc[:, 0]) < 0.3) & (loc[:, 1] < -0.7)
    d = d[np.flatnonzero(chin)[np.argmax(np.linalg.norm(d[chin], axis=1))]]
    assert 1.2 <= d[2] <= 3.5 and 0.4 <= d[1] <= 2.5, f"chin boss {np.round(d, 2)} mm"


def test_brow_bunches_forward_with_corrugator(face: fc.Face) -> None:
    d = _mm(face, _secondary(face, {"corrugator_l": 0.3}))
    assert 0.8 <= d[:, 2].max() <= 2.0


def test_local_left_right_apart_and_linear(face: fc.Face) -> None:
    """Each region moves nothing more than 4 cm (at a 64 mm eye separation) from its most moved point; a
    left control moves nothing right of the midline; the field is linear in the contraction."""
    fr = _frame(face)
    loc = fr.local(face.rest)
    for b, f in zip(BULGES, bulge_rig(face).fields, strict=True):
        mag = np.linalg.norm(f, axis=1)
        peak = face.rest[np.argmax(mag)]
        far = np.linalg.norm(face.rest - peak, axis=1) > 0.04 * fr.es / 0.064
        assert not f[far].any(), f"{b.name} moves a point {mag[far].max() * 1000:.2g} mm, 4 cm away"
    for name in ("zygomatic_major_l", "levator_labii_l", "orbicularis_oculi_l", "corrugator_l"):
        field = secondary_fields(face)[name]
        assert not field[loc[:, 0] < 0.0].any(), name
    chin = secondary_fields(face)["mentalis_l"]
    assert not chin[loc[:, 0] < -0.08].any()
    half = _secondary(face, {"zygomatic_major_l": 0.15})
    np.testing.assert_allclose(2.0 * half, _secondary(face, {"zygomatic_major_l": 0.3}), atol=1e-12)


def test_off_reproduces_the_muscles_alone_exactly(face: fc.Face) -> None:
    """Gain 0 (``mien render --no-secondary``, or ``secondary: {gain: 0}`` in the rig) gives back the
    linear basis of the muscles and sphincters alone, bit for bit; per-group scales scale their regions."""
    off = _off(face)
    muscles_only = linear_basis(face.rest, face.rig)
    assert (off.basis != muscles_only).nnz == 0
    r = np.random.default_rng(5).uniform(fc.LO, fc.HI)
    np.testing.assert_array_equal(fc.deform(off, r), evaluate(forward_model(face.rest, face.rig, muscles_only), r))
    assert np.abs(fc.deform(face, r) - fc.deform(off, r)).max() > 0.001 * _frame(face).es  # on, it differs
    assert off.rig.secondary.gain == 0.0 and face.rig.secondary.gain == 1.0  # the original is untouched
    # A group scale: the cheek at half, the lid untouched.
    rig = rig_from_doc(rig_to_doc(face.rig))
    rig.secondary = Secondary(1.0, {"cheek": 0.5})
    half = fc.Face(face.rest, face.faces, rig, dict(face.landmarks), face.labels)
    full = secondary_fields(face)["zygomatic_major_l"]
    cheek = bulge_rig(face).fields[[b.name for b in BULGES].index("cheek_l")] * (1.0 / 0.3)
    np.testing.assert_allclose(secondary_fields(half)["zygomatic_major_l"], full - 0.5 * cheek, atol=1e-15)


def test_the_au_points_the_magnitude_test_pins_move_as_before_where_no_region_reaches() -> None:
    """The secondary motion stays off the points issue 13 item 1 pins for the lip-corner muscles (their
    0.7-1.4x ranges were met without it)."""
    face = fc.default_face()
    for control in ("zygomatic_major_l", "risorius_l", "depressor_anguli_l"):
        assert np.linalg.norm(_secondary(face, {control: HI[INDEX[control]]})[face.landmarks["8.3"]]) < 3e-4


def test_rig_file_keeps_the_setting_and_reads_rig_at_1(tmp_path) -> None:  # type: ignore[no-untyped-def]
    rig = fc.synthetic_face(n_lat=8, n_lon=8).rig
    doc = rig_to_doc(rig)
    assert doc["schema"] == "mien/rig@1" and "secondary" not in doc  # defaults: the file does not change
    rig.secondary = Secondary(0.0, {"chin": 2.0})
    doc = rig_to_doc(rig)
    assert doc["schema"] == "mien/rig@2"
    back = rig_from_doc(doc)
    assert back.secondary == Secondary(0.0, {"chin": 2.0})
    for bad, field in (({"gain": -1.0}, "secondary.gain"), ({"gain": "x"}, "secondary.gain"),
                       ({"regions": {"nose": 1.0}}, "secondary.regions.nose")):
        with pytest.raises(FileFormatError, match=field.replace(".", r"\.")):
            rig_from_doc({**doc, "secondary": bad}, tmp_path / "r.yaml")


@pytest.mark.gl
def test_render_no_secondary_draws_the_muscles_alone(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``mien render --no-secondary``: the happy preset (zygomatic major at its maximum) without the
    cheek's push looks different from it on the built-in head."""
    from PIL import Image

    from app.cli import main

    on, off = tmp_path / "on.png", tmp_path / "off.png"
    for path, extra in ((on, []), (off, ["--no-secondary"])):
        assert main(["render", "happy", "-o", str(path), "--size", "96x96", "--no-wrinkles", *extra]) == 0
    a = np.asarray(Image.open(on)).astype(int)
    b = np.asarray(Image.open(off)).astype(int)
    assert np.abs(a - b).max() > 8 and (np.abs(a - b).max(axis=2) > 4).mean() < 0.2
