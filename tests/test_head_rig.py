"""The built-in head's rig (from the template): lids, jaw, teeth, every control, left/right, mirror."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.controls import CONTROLS, HI, INDEX, LO, NAMES, from_mapping, mirror
from facecore.face import PARTS, mirror_map

FLIP = np.array([-1.0, 1.0, 1.0])


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


def _lm(face: fc.Face, pos: np.ndarray, k: str) -> np.ndarray:
    return pos[face.landmarks[k]]


def _part(face: fc.Face, *names: str) -> np.ndarray:
    return np.isin(face.labels, [PARTS.index(n) for n in names])


@pytest.mark.parametrize("side,up,lo", [("l", "3.1", "3.3"), ("r", "3.2", "3.4")])
def test_eyelid_closes_onto_the_lower_lid_without_entering_the_eye(head: fc.Face, side: str, up: str,
                                                                    lo: str) -> None:
    rest_gap = np.linalg.norm(_lm(head, head.rest, up) - _lm(head, head.rest, lo))
    p = fc.deform(head, from_mapping({f"eyelid_{side}": 1.0}))
    gap = np.linalg.norm(_lm(head, p, up) - _lm(head, p, lo))
    assert gap <= 0.05 * rest_gap, (gap, rest_gap)
    # No lid vertex inside the eyeball, at any closure on the way.
    eye = head.rig.eyes[side]
    ball = eye.weights > 0
    r_ball = np.linalg.norm(head.rest[ball] - eye.centre, axis=1).max()
    lid = head.rig.eyelids[side].weights > 0
    for c in (0.25, 0.5, 0.75, 1.0):
        q = fc.deform(head, from_mapping({f"eyelid_{side}": c}))
        r = np.linalg.norm(q[lid] - eye.centre, axis=1)
        assert r.min() > r_ball, (c, r.min(), r_ball)


def _front_labels(face: fc.Face, p: np.ndarray, centre: np.ndarray, half: float, px: float) -> np.ndarray:
    """An orthographic view along -z: per pixel the label of the front-most vertex or triangle centroid
    (pixels larger than the skin's vertex spacing, so the skin leaves no holes)."""
    cen = p[face.faces].mean(axis=1)
    pts = np.vstack([p, cen])
    lab = np.concatenate([face.labels, face.labels[face.faces[:, 0]]])
    n = int(round(2 * half / px))
    ij = np.floor((pts[:, :2] - (centre[:2] - half)) / px).astype(int)
    ok = (ij >= 0).all(axis=1) & (ij < n).all(axis=1)
    ij, z, lab = ij[ok], pts[ok, 2], lab[ok]
    flat = ij[:, 1] * n + ij[:, 0]
    order = np.lexsort((z, flat))  # per pixel, the last one is the front-most
    last = np.r_[flat[order][1:] != flat[order][:-1], True]
    img = np.full(n * n, -1)
    img[flat[order][last]] = lab[order][last]
    return img.reshape(n, n)


def test_jaw_open_parts_the_lips_and_shows_the_teeth(head: fc.Face) -> None:
    mw = np.linalg.norm(_lm(head, head.rest, "8.3") - _lm(head, head.rest, "8.4"))
    p = fc.deform(head, from_mapping({"jaw_open": 1.0}))
    parted = np.linalg.norm(_lm(head, p, "2.2") - _lm(head, p, "2.3"))
    assert parted >= 0.25 * mw, (parted, mw)
    mouth = 0.5 * (_lm(head, head.rest, "8.3") + _lm(head, head.rest, "8.4"))
    teeth = [PARTS.index("upper_teeth"), PARTS.index("lower_teeth")]
    closed = _front_labels(head, head.rest, mouth, 0.04, 0.002)
    assert not np.isin(closed, teeth).any(), "teeth show through closed lips"
    img = _front_labels(head, p, mouth, 0.04, 0.002)
    assert (img == teeth[0]).sum() >= 5, "upper teeth hidden with the jaw open"
    assert (img == teeth[1]).sum() >= 5, "lower teeth hidden with the jaw open"


def test_lower_teeth_never_pass_through_the_upper(head: fc.Face) -> None:
    """Inside test against the nearest upper-tooth vertex and its normal (both surfaces are dense)."""
    from scipy.spatial import cKDTree

    upper = _part(head, "upper_teeth")
    lower = _part(head, "lower_teeth")
    up_p = head.rest[upper]
    up_n = fc.vertex_normals(head.rest, head.faces)[upper]
    tree = cKDTree(up_p)
    lo_b, hi_b = up_p.min(axis=0) - 0.002, up_p.max(axis=0) + 0.002
    closest = np.inf
    for j in np.linspace(LO[INDEX["jaw_open"]], HI[INDEX["jaw_open"]], 14):
        q = fc.deform(head, from_mapping({"jaw_open": j}))[lower]
        q = q[((q > lo_b) & (q < hi_b)).all(axis=1)]
        if not len(q):
            continue
        d, i = tree.query(q)
        signed = np.einsum("ij,ij->i", q - up_p[i], up_n[i])
        near = d < 0.0015
        assert not (near & (signed < -0.0002)).any(), f"jaw_open {j:.2f}: a lower tooth inside an upper one"
        closest = min(closest, float(d.min()))
    assert closest < 0.002, "at the clench the teeth should meet"


def _probe_value(spec) -> float:  # type: ignore[no-untyped-def]
    return spec.hi if spec.hi > 0 else spec.lo


def test_every_control_moves_something_visible(head: fc.Face) -> None:
    visible = ~_part(head, "mouth")  # the inside of the mouth aside, everything can be seen
    for spec in CONTROLS:
        p = fc.deform(head, from_mapping({spec.name: _probe_value(spec)}, clamp_range=False))
        d = np.linalg.norm(p - head.rest, axis=1)[visible]
        assert d.max() > 0.001, f"{spec.name} moves nothing by more than 1 mm ({d.max():.5f})"


def test_left_controls_move_the_left_side(head: fc.Face) -> None:
    x = head.rest[:, 0]
    for name in NAMES:
        if not name.endswith("_l"):
            continue
        p = fc.deform(head, from_mapping({name: _probe_value(CONTROLS[INDEX[name]])}))
        d = np.linalg.norm(p - head.rest, axis=1)
        left, right = d[x > 0].sum(), d[x < 0].sum()
        assert left > 8.0 * right, f"{name}: left {left:.4f} vs right {right:.4f}"


def test_mirror_property(head: fc.Face) -> None:
    """deform(mirror(c)) == mirror(deform(c)) with the vertex mirror map (Foundation issue)."""
    mm = mirror_map(head.rest)
    assert mm is not None
    rng = np.random.default_rng(7)
    for _ in range(3):
        c = LO + rng.random(len(LO)) * (HI - LO)
        c[INDEX["head_pitch"]] *= 0.3
        a = fc.deform(head, mirror(c))
        b = fc.deform(head, c)[mm] * FLIP
        np.testing.assert_allclose(a, b, atol=1e-9)


def test_upper_lip_muscles_leave_the_lower_lip_alone(head: fc.Face) -> None:
    for name in ("levator_labii_l", "levator_labii_nasi_l", "nasalis_l"):
        p = fc.deform(head, from_mapping({name: 0.3}))
        up = np.linalg.norm(_lm(head, p, "8.5") - _lm(head, head.rest, "8.5"))
        lo = np.linalg.norm(_lm(head, p, "8.7") - _lm(head, head.rest, "8.7"))
        assert lo <= 0.1 * max(up, 1e-6) or lo < 1e-5, (name, up, lo)
    p = fc.deform(head, from_mapping({"depressor_labii_l": 0.3}))
    assert np.linalg.norm(_lm(head, p, "8.5") - _lm(head, head.rest, "8.5")) < 1e-4


def test_named_controls_move_feature_points_the_anatomical_way(head: fc.Face) -> None:
    def move(name: str, k: str, v: float = 0.3) -> np.ndarray:
        p = fc.deform(head, from_mapping({name: v}))
        return _lm(head, p, k) - _lm(head, head.rest, k)

    assert move("zygomatic_major_l", "8.3")[1] > 0.002 and move("zygomatic_major_l", "8.3")[0] > 0  # up, out
    assert move("depressor_anguli_l", "8.3")[1] < -0.001  # corner down
    assert move("frontalis_inner_l", "4.1")[1] > 0.002  # inner brow up
    assert move("frontalis_outer_l", "4.5")[1] > 0.002  # outer brow up
    c = move("corrugator_l", "4.1")
    assert c[0] < 0  # brow drawn toward the midline
    assert move("levator_labii_l", "8.5")[1] > 0.001  # upper lip up
    assert move("depressor_labii_l", "8.7")[1] < -0.001  # lower lip down
    assert move("mentalis_l", "2.10")[1] > 0.0005  # chin skin up
    assert move("jaw_open", "2.1", 1.0)[1] < -0.01  # chin down
    assert move("orbicularis_oris", "8.3", 1.0)[0] < -0.002  # mouth corner toward the middle
    assert move("orbicularis_oris", "8.1", 1.0)[2] > 0.002  # lips forward (pucker)


# ------------------------------------------------------------------------------ how expressions deform


def _moved(face: fc.Face, controls: dict[str, float], k: str) -> np.ndarray:
    p = fc.deform(face, from_mapping(controls))
    return _lm(face, p, k) - _lm(face, face.rest, k)


def _crease(face: fc.Face, controls: dict[str, float]) -> float:
    """The 99.9th percentile over plain-skin edges of the change of the dihedral angle (degrees): a hard
    crease (a field whose slope jumps) shows as a line of edges that fold by tens of degrees."""
    skin = face.labels == PARTS.index("skin")
    f = face.faces[skin[face.faces].all(axis=1)]
    e = np.sort(np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    fid = np.tile(np.arange(len(f)), 3)
    o = np.lexsort((e[:, 1], e[:, 0]))
    e, fid = e[o], fid[o]
    i = np.flatnonzero((e[1:] == e[:-1]).all(axis=1))
    a, b = fid[i], fid[i + 1]

    def dihedral(p: np.ndarray) -> np.ndarray:
        n = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return np.degrees(np.arccos(np.clip((n[a] * n[b]).sum(axis=1), -1.0, 1.0)))

    d = np.abs(dihedral(fc.deform(face, from_mapping(controls))) - dihedral(face.rest))
    return float(np.percentile(d, 99.9))


def _both(stem: str, v: float) -> dict[str, float]:
    return {f"{stem}_l": v, f"{stem}_r": v}


@pytest.mark.parametrize("controls", [
    _both("zygomatic_major", 0.3),  # AU12 at E: the smile that used to crease the cheek
    {**_both("frontalis_inner", 0.2), **_both("frontalis_outer", 0.2)},  # the forehead's wavy ridge
    _both("depressor_anguli", 0.3), _both("risorius", 0.3), {"orbicularis_oris": 1.0},
], ids=["smile", "brows_up", "corners_down", "stretch", "purse"])
def test_expressions_bend_the_skin_without_creases(head: fc.Face, controls: dict[str, float]) -> None:
    """Waters' cosines reach zero at the zone edge and the falloff end with a corner; the template's
    windows make every field C1 (measured before them: 22 degrees for the smile, 12 for the brows)."""
    assert _crease(head, controls) < 8.0


def test_muscle_windows_fit_the_shader_mask_slots(head: fc.Face) -> None:
    from facecore.template import MASK_SLOTS

    used = {m.mask for m in head.rig.muscles.values()} | {s.mask for s in head.rig.sphincters.values()}
    assert len(used) <= MASK_SLOTS
    for name in used:
        w = head.rig.masks[name]
        assert w.min() >= 0.0 and w.max() <= 1.0, name


def test_smile_lifts_the_corners_up_and_out(head: fc.Face) -> None:
    corner = _moved(head, _both("zygomatic_major", 0.3), "8.3")
    assert corner[1] > 0.005 and corner[0] > 0.003, corner  # up and toward the ear
    mid = _moved(head, _both("zygomatic_major", 0.3), "8.1")
    assert np.linalg.norm(mid) < 0.35 * np.linalg.norm(corner)  # the middle of the lips stays


def test_purse_narrows_the_mouth_by_a_quarter_and_pushes_it_forward(head: fc.Face) -> None:
    p = fc.deform(head, from_mapping({"orbicularis_oris": 1.0}))
    w0 = np.linalg.norm(_lm(head, head.rest, "8.3") - _lm(head, head.rest, "8.4"))
    w1 = np.linalg.norm(_lm(head, p, "8.3") - _lm(head, p, "8.4"))
    assert w1 < 0.75 * w0, (w1, w0)
    assert _moved(head, {"orbicularis_oris": 1.0}, "8.1")[2] > 0.005


def test_jaw_hinges_just_in_front_of_the_ear(head: fc.Face) -> None:
    """The condyle sits in front of the tragus at its height: the hinge is behind the cheek, level with the
    ear's front attachment, and the lower lip drops mostly downward as the mouth opens."""
    hinge = head.rig.jaw.hinge.pivot
    ear_lo, ear_hi = _lm(head, head.rest, "10.9"), _lm(head, head.rest, "10.7")
    assert ear_lo[1] < hinge[1] < ear_hi[1]
    assert 0.0 < hinge[2] - min(ear_lo[2], ear_hi[2]) < 0.012
    lip = _moved(head, {"jaw_open": 0.1}, "2.3")
    assert -lip[1] > 1.4 * abs(lip[2]), lip


def test_cheek_raiser_chin_raiser_and_nostrils_reach_their_points(head: fc.Face) -> None:
    cheek = _moved(head, {"orbicularis_oculi_l": 1.0}, "5.3")
    assert cheek[1] > 0.002, cheek  # AU6: the cheek rises
    assert _moved(head, {"orbicularis_oculi_l": 1.0}, "4.3")[1] < -0.002  # and the brow comes down
    assert _moved(head, {"orbicularis_oculi_l": 1.0}, "3.9")[1] > 0.001  # the lower lid bunches up
    assert _moved(head, _both("mentalis", 0.3), "2.10")[1] > 0.003  # AU17: the chin boss up
    assert np.linalg.norm(_moved(head, {"nasalis_l": 0.3}, "9.1")) > 0.0015  # the ala moves
    assert _moved(head, {"levator_labii_nasi_l": 0.3}, "9.1")[1] > 0.002  # AU9 lifts the ala


def test_open_mouth_corners_stay_pinched(head: fc.Face) -> None:
    """With the jaw open the corners part far less than the middle: an oval opening, not a box."""
    p = fc.deform(head, from_mapping({"jaw_open": 0.6}))
    mid = np.linalg.norm(_lm(head, p, "2.2") - _lm(head, p, "2.3"))
    upper, lower = head.rig.jaw.hinge.weights[head.landmarks["8.5"]], head.rig.jaw.hinge.weights[head.landmarks["8.7"]]
    assert upper < 0.2 and lower > 0.8  # the lips themselves: upper still, lower with the jaw
    c = head.landmarks["8.3"]
    assert 0.2 < head.rig.jaw.hinge.weights[c] < 0.8  # the corner rides half way
    assert mid > 0.012


@pytest.mark.parametrize("lid", [0.0, 0.5, 1.0])
def test_squint_keeps_the_lids_off_the_eyeball(head: fc.Face, lid: float) -> None:
    """Orbicularis oculi at full strength, with the lid open, half or fully closed: no skin vertex ends up
    inside the eyeball (inside test against the nearest eyeball vertex and its normal)."""
    from scipy.spatial import cKDTree

    eye = head.rig.eyes["l"]
    ball = eye.weights > 0
    normals = fc.vertex_normals(head.rest, head.faces)[ball]
    tree = cKDTree(head.rest[ball])
    skin = np.isin(head.labels, [PARTS.index(p) for p in ("skin", "lids", "lips", "mouth", "brows")])
    near = skin & (np.linalg.norm(head.rest - eye.centre, axis=1) < 0.02)
    p = fc.deform(head, from_mapping({"orbicularis_oculi_l": 1.0, "eyelid_l": lid}))[near]
    d, i = tree.query(p)
    signed = np.einsum("ij,ij->i", p - head.rest[ball][i], normals[i])
    assert not ((d < 0.002) & (signed < -0.0001)).any()


def test_every_muscle_sees_its_own_window_in_its_shared_mask(head: fc.Face, monkeypatch: pytest.MonkeyPatch) -> None:
    """The windows packed into one mask slot stay out of each other's fields on this head: each muscle sees
    its own window, give or take a trace (no fallback merge), in no more slots than the shader has."""
    from facecore import template
    from facecore.template import fit as template_fit

    seen: dict[str, float] = {}
    pack = template.pack_windows

    def checked(windows, strength):  # type: ignore[no-untyped-def]
        masks, slot_of = pack(windows, strength)
        for name, w in windows.items():
            # Where the muscle's own field acts, its mask adds at most a trace to its own window.
            stray = strength[name] * (masks[slot_of[name]] - w)
            seen[name] = float(stray.max() / (strength[name] * w).max())
        assert len(masks) <= template.MASK_SLOTS
        return masks, slot_of

    monkeypatch.setattr(template_fit, "pack_windows", checked)
    template.fit_rig(head.rest, head.faces, head.landmarks, head.labels)
    assert len(seen) == 26
    print("stray window per muscle:", {k: round(v, 3) for k, v in seen.items() if v > 0})
    assert max(seen.values()) <= 0.25, seen
