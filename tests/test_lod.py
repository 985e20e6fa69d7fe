"""The interactive level of detail (facecore.lod): a proxy that is a subset of the face's own vertices.

The proxy must deform exactly like the same vertices of the full mesh (it is the full rig restricted to
them), be a clean mesh (triangles on kept vertices only, none degenerate or repeated), keep every part
and feature point, be deterministic and quick to build, and read as the same face: the lid still closes,
the mouth still parts, and what a ray from the viewer meets first is the same part on both meshes.
"""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore import lod
from facecore.face import PARTS, Face


@pytest.fixture(scope="module")
def synth() -> Face:
    return fc.synthetic_face()


@pytest.fixture(scope="module")
def synth_proxy(synth: Face) -> lod.Proxy:
    return lod.build_proxy(synth, 1000)


@pytest.fixture(scope="module")
def head() -> Face:
    return fc.default_face()


@pytest.fixture(scope="module")
def head_proxy(head: Face) -> lod.Proxy:
    return lod.proxy_for(head, 20000)


def random_states(n: int, seed: int) -> np.ndarray:
    """(n, 39): in range, at the range ends, and beyond them (deform clamps)."""
    rng = np.random.default_rng(seed)
    out = rng.uniform(fc.LO, fc.HI, size=(n, fc.N_CONTROLS)) * (rng.uniform(size=(n, fc.N_CONTROLS)) < 0.5)
    out[0] = fc.HI
    out[1] = fc.LO
    out[2] = fc.HI + 0.5 * fc.SPAN
    return out


def check_mesh(p: lod.Proxy, face: Face) -> None:
    k = p.n_vertices
    tris = p.face.faces
    # Triangles only on kept vertices, three distinct corners, non-zero area, no repeats.
    assert tris.min() >= 0 and tris.max() < k
    assert np.all((tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2]))
    q = p.face.rest
    area = 0.5 * np.linalg.norm(np.cross(q[tris[:, 1]] - q[tris[:, 0]], q[tris[:, 2]] - q[tris[:, 0]]), axis=1)
    assert area.min() > 0.0
    rot = np.argmin(tris, axis=1)
    canon = np.stack([tris[np.arange(len(tris)), (rot + j) % 3] for j in range(3)], axis=1)
    assert len(np.unique(canon, axis=0)) == len(tris)
    # A subset: ascending original indices, the same rest positions, labels and per-vertex rig data.
    assert np.all(np.diff(p.vertices) > 0) and p.vertices.max() < face.n_vertices
    np.testing.assert_array_equal(p.face.rest, face.rest[p.vertices])
    assert face.labels is not None and p.face.labels is not None
    np.testing.assert_array_equal(p.face.labels, face.labels[p.vertices])
    for name, m in face.rig.masks.items():
        np.testing.assert_array_equal(p.face.rig.masks[name], np.asarray(m)[p.vertices])
    # Every full vertex is stood for by a proxy vertex of its own part; each kept vertex by itself.
    assert p.cluster.shape == (face.n_vertices,)
    np.testing.assert_array_equal(p.face.labels[p.cluster], face.labels)
    np.testing.assert_array_equal(p.cluster[p.vertices], np.arange(k))
    # Every feature point is kept exactly.
    assert set(p.face.landmarks) == set(face.landmarks)
    for fdp, vi in face.landmarks.items():
        assert p.vertices[p.face.landmarks[fdp]] == vi
    # No vertex left without a triangle, and every part that had triangles still has some.
    assert len(np.unique(tris)) == k
    for i in np.unique(face.labels):
        assert np.any(p.face.labels[tris] == i), PARTS[i]


def test_synthetic_proxy_is_a_clean_subset_that_deforms_identically(synth: Face,
                                                                    synth_proxy: lod.Proxy) -> None:
    p = synth_proxy
    assert 0.8 * 1000 <= p.n_vertices <= 1.2 * 1000
    check_mesh(p, synth)
    for r in random_states(8, seed=3):
        np.testing.assert_array_equal(fc.deform(p.face, r), fc.deform(synth, r)[p.vertices])


def test_build_is_deterministic_and_cached(synth: Face, synth_proxy: lod.Proxy) -> None:
    again = lod.build_proxy(synth, 1000)
    np.testing.assert_array_equal(again.vertices, synth_proxy.vertices)
    np.testing.assert_array_equal(again.face.faces, synth_proxy.face.faces)
    np.testing.assert_array_equal(again.cluster, synth_proxy.cluster)
    assert lod.proxy_for(synth, 1000) is lod.proxy_for(synth, 1000)
    assert lod.proxy_for(synth, 800) is not lod.proxy_for(synth, 1000)


def test_target_at_or_above_the_mesh_keeps_everything(synth: Face) -> None:
    p = lod.build_proxy(synth, synth.n_vertices + 5)
    np.testing.assert_array_equal(p.vertices, np.arange(synth.n_vertices))
    assert len(p.face.faces) == len(np.unique(np.sort(synth.faces, axis=1), axis=0))
    with pytest.raises(ValueError, match="positive"):
        lod.build_proxy(synth, 0)


def test_cells_never_mix_parts_normal_sides_or_motions(synth: Face) -> None:
    ids = lod.cell_keys(synth, 0.02)
    groups = lod.group_keys(synth)
    assert synth.labels is not None
    for c in np.unique(ids)[:: max(1, len(np.unique(ids)) // 200)]:
        members = ids == c
        assert len(np.unique(synth.labels[members])) == 1
        assert len(np.unique(groups[members])) == 1
    # Vertices whose jaw weights differ by a whole bin never share a group (the upper and lower lip).
    w = lod.motion_weights(synth.rig)
    assert w.shape == (synth.n_vertices, 7)  # jaw, two lids, two eyes, tongue, head
    b = np.floor(w / lod.WEIGHT_BIN + 0.5)
    same = groups[:, None] == groups[None, :200]
    assert np.all(np.abs(b[:, None, 0] - b[None, :200, 0])[same] == 0)


def test_head_proxy_deforms_identically(head: Face) -> None:
    # How long the build takes is a `mien bench` row (head_build), not an assertion: no stopwatch in tests.
    p = lod.build_proxy(head, 20000)
    assert 0.9 * 20000 <= p.n_vertices <= 1.1 * 20000
    assert len(p.face.faces) < 0.4 * len(head.faces)
    check_mesh(p, head)
    for r in random_states(4, seed=11):
        # The same model on a subset, to rounding: the compiled loops walk the proxy's vertex lists by
        # index where the full mesh's are long runs, and fused multiply-adds may round the two a last bit
        # apart (1e-17 m); numpy alone (MIEN_NO_JIT) gives the same bits.
        np.testing.assert_allclose(fc.deform(p.face, r), fc.deform(head, r)[p.vertices], rtol=0, atol=1e-15)
    # A curvature measured per unit edge grows with the edge: the proxy says by how much.
    assert 1.3 < p.edge_scale < 3.0


def test_no_triangle_bridges_parts_that_move_apart(head: Face, head_proxy: lod.Proxy) -> None:
    """A proxy triangle whose corners have very different jaw, lid, eye, tongue or head weights would
    stretch across the mouth or the lid opening as it moves (the upper and lower lip glued together).
    The proxy has no more of them than the full mesh, for every rigid motion."""
    full_w = lod.motion_weights(head.rig)
    mine_w = lod.motion_weights(head_proxy.face.rig)
    np.testing.assert_array_equal(mine_w, full_w[head_proxy.vertices])
    for k in range(full_w.shape[1]):
        def jumps(w: np.ndarray, tris: np.ndarray) -> int:
            return int(np.sum(w[tris].max(axis=1) - w[tris].min(axis=1) > 0.6))

        assert jumps(mine_w[:, k], head_proxy.face.faces) <= jumps(full_w[:, k], head.faces), k


def _boundary_fraction(face: Face, part: int) -> tuple[float, int]:
    assert face.labels is not None
    t = face.faces[np.all(face.labels[face.faces] == part, axis=1)]
    if len(t) == 0:
        return 0.0, 0
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    return float(np.mean(count == 1)), len(t)


def test_each_part_stays_about_as_closed(head: Face, head_proxy: lod.Proxy) -> None:
    """Open edges (used by one triangle) within a part: about as rare on the proxy as on the full mesh,
    for every part big enough to say (a pupil of 17 triangles is mostly rim)."""
    assert head.labels is not None
    for i in np.unique(head.labels):
        full, n_full = _boundary_fraction(head, int(i))
        mine, n_mine = _boundary_fraction(head_proxy.face, int(i))
        if n_full < 1000:
            continue
        assert n_mine > 0, PARTS[i]
        assert mine <= full + 0.06, f"{PARTS[i]}: {mine:.3f} open edges on the proxy, {full:.3f} on the mesh"


# --------------------------------------------------------------------------------------- what one sees


def first_hit(positions: np.ndarray, faces: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> int:
    """Index of the first triangle a ray meets (Moller-Trumbore, every triangle), -1 for none."""
    v0, v1, v2 = (positions[faces[:, k]] for k in range(3))
    e1, e2 = v1 - v0, v2 - v0
    pv = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = origin - v0
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    v = (qv @ direction) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    if not hit.any():
        return -1
    return int(np.flatnonzero(hit)[np.argmin(t[hit])])


def seen_part(face: Face, r: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> str:
    """The part a viewer at ``origin`` looking along ``direction`` sees first on ``face`` in state r."""
    pos = fc.deform(face, r)
    tri = first_hit(pos, face.faces, origin, direction)
    if tri < 0:
        return "nothing"
    assert face.labels is not None
    labels = face.labels[face.faces[tri]]
    return PARTS[int(np.bincount(labels).argmax())]


def state(**values: float) -> np.ndarray:
    r = fc.zeros()
    for k, v in values.items():
        r[fc.INDEX[k]] = v
    return r


EYE_PARTS = {"iris", "pupil", "sclera", "eye_l", "eye_r"}
LID_PARTS = {"lids", "skin"}
MOUTH_INSIDE = {"mouth", "tongue", "upper_teeth", "lower_teeth", "gums"}


def test_lids_still_close_and_the_mouth_still_parts(head: Face, head_proxy: lod.Proxy) -> None:
    """Rays at the pupils and at the lower lip (where it is at rest): on the full mesh and the proxy
    alike the eye is seen when open and the lid when shut; the lip when the mouth is closed and the
    inside of the mouth when the jaw drops."""
    proxy = head_proxy.face
    lm = head.landmarks
    rays = []
    for side, fdp in (("l", "3.5"), ("r", "3.6")):
        centre = head.rig.eyes[side].centre
        pupil = head.rest[lm[fdp]]
        fwd = (pupil - centre) / np.linalg.norm(pupil - centre)
        rays.append((f"eye_{side}", pupil + 0.1 * fwd, -fwd))
    for fdp in ("2.3", "8.2"):  # the lower lip's inner and outer midpoints
        rays.append((f"lip_{fdp}", head.rest[lm[fdp]] + np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, -1.0])))
    cases = {
        "rest": state(),
        "blink": state(eyelid_l=1.0, eyelid_r=1.0),
        "open": state(jaw_open=0.7),
        "smile": state(zygomatic_major_l=0.8, zygomatic_major_r=0.8, jaw_open=0.2),
    }
    seen: dict[tuple[str, str], tuple[str, str]] = {}
    for case, r in cases.items():
        for name, o, d in rays:
            seen[case, name] = (seen_part(head, r, o, d), seen_part(proxy, r, o, d))
    for (case, name), (full, mine) in seen.items():
        assert full == mine, f"{case}, ray at {name}: the mesh shows {full}, the proxy {mine}"
    for side in ("l", "r"):
        assert seen["rest", f"eye_{side}"][1] in EYE_PARTS
        assert seen["blink", f"eye_{side}"][1] in LID_PARTS
    for fdp in ("2.3", "8.2"):
        assert seen["rest", f"lip_{fdp}"][1] == "lips"
        assert seen["open", f"lip_{fdp}"][1] in MOUTH_INSIDE
