"""The built-in head: size, parts, symmetry, topology, feature points, proportions, determinism, cache."""

from __future__ import annotations

import numpy as np
import pytest

import facecore as fc
from facecore.face import PARTS, mirror_map
from facecore.head import cache, default_mirror_map
from facecore.head.meshing import components, genus

FLIP = np.array([-1.0, 1.0, 1.0])
SKIN = ("skin", "lids", "lips", "mouth", "brows", "hair")  # the hair cap is the scalp, shaded as hair

# Every feature point SPEC.md section 3 lists.
SPEC_FDPS = ([f"2.{i}" for i in range(1, 11)] + [f"3.{i}" for i in range(1, 13)] + [f"4.{i}" for i in range(1, 7)]
             + [f"5.{i}" for i in range(1, 5)] + ["7.1"] + [f"8.{i}" for i in range(1, 9)]
             + ["9.1", "9.2", "9.3", "9.15"] + [f"10.{i}" for i in range(1, 11)] + [f"11.{i}" for i in range(1, 7)])


@pytest.fixture(scope="module")
def head() -> fc.Face:
    return fc.default_face()


def _pos(face: fc.Face, k: str) -> np.ndarray:
    return face.rest[face.landmarks[k]]


def _dist(face: fc.Face, a: str, b: str) -> float:
    return float(np.linalg.norm(_pos(face, a) - _pos(face, b)))


def test_size_and_parts(head: fc.Face) -> None:
    assert 20_000 <= head.n_vertices <= 80_000
    present = {PARTS[i] for i in np.unique(head.labels)}
    for part in ("skin", "lids", "lips", "mouth", "sclera", "iris", "pupil", "upper_teeth", "lower_teeth", "gums",
                 "tongue", "brows", "hair", "eyelashes"):
        assert part in present, part
    assert head.faces.min() >= 0 and head.faces.max() < head.n_vertices
    # Every vertex is used by some face (no strays for the renderer to draw as points).
    assert np.bincount(head.faces.ravel(), minlength=head.n_vertices).min() > 0


def test_metres_and_spec_axes(head: fc.Face) -> None:
    # An adult head with a short neck: 25-35 cm tall, 14-17 cm wide at the ears' level without the ears.
    assert 0.25 < head.height < 0.36
    assert _pos(head, "11.4")[1] > _pos(head, "3.5")[1] > _pos(head, "2.1")[1]  # +y up
    assert _pos(head, "9.3")[2] == head.rest[:, 2].max()  # the nose tip is the front-most point: +z forward
    assert _pos(head, "3.5")[0] > 0 > _pos(head, "3.6")[0]  # 3.5 is the subject's left: +x


def test_exactly_symmetric_with_a_mirror_map(head: fc.Face) -> None:
    m = default_mirror_map()
    assert np.array_equal(m[m], np.arange(head.n_vertices))
    np.testing.assert_array_equal(head.rest[m] * FLIP, head.rest)
    assert np.array_equal(head.labels[m], head.labels)
    # facecore.face.mirror_map finds a mirror for every vertex too (what other modules use).
    mm = mirror_map(head.rest)
    assert mm is not None
    np.testing.assert_allclose(head.rest[mm] * FLIP, head.rest, atol=1e-9)
    # Feature points: every left point's mirror is its right point; midline points sit on x = 0.
    from facecore.template import mirror_fdp as _mirror

    for k, v in head.landmarks.items():
        other = _mirror(k)
        assert head.landmarks[other] == m[v] or (other == k and head.rest[v][0] == 0.0), k


def test_skin_is_one_closed_genus_zero_surface(head: fc.Face) -> None:
    skin = np.isin(head.labels, [PARTS.index(p) for p in SKIN])
    f = head.faces[skin[head.faces].all(axis=1)]
    # No face mixes skin and another part: the skin is its own surface.
    assert not (skin[head.faces].any(axis=1) & ~skin[head.faces].all(axis=1)).any()
    used = np.unique(f)
    assert len(used) == skin.sum()
    remap = np.full(head.n_vertices, -1)
    remap[used] = np.arange(len(used))
    f = remap[f]
    assert components(len(used), f).max() == 0, "skin is more than one piece"
    g, closed = genus(len(used), f)
    assert closed, "skin has holes or non-manifold edges"
    assert g == 0, f"skin has genus {g} (a hidden tunnel)"


def test_feature_points_cover_spec(head: fc.Face) -> None:
    missing = [k for k in SPEC_FDPS if k not in head.landmarks]
    assert not missing, missing
    # Points on their parts: pupils on the eyeballs, lid points on the lids, lip points on the lips.
    assert PARTS[head.labels[head.landmarks["3.5"]]] == "pupil"
    for k in ("3.1", "3.2", "3.3", "3.4"):
        assert PARTS[head.labels[head.landmarks[k]]] == "lids", k
    for k in ("2.2", "2.3", "8.3", "8.4"):
        assert PARTS[head.labels[head.landmarks[k]]] in ("lips", "mouth"), k


def test_adult_proportions(head: fc.Face) -> None:
    """Ranges: Farkas, Anthropometry of the Head and Face (1994), North American white adults, about the
    female mean - 2 SD to the male mean + 2 SD; interpupillary distance: Dodgson (2004)."""
    assert 0.083 <= _dist(head, "3.7", "3.8") <= 0.098  # biocular width ex-ex (88 / 91 mm)
    assert 0.026 <= _dist(head, "3.11", "3.12") <= 0.038  # intercanthal width en-en (32 / 33 mm)
    assert 0.055 <= _dist(head, "3.5", "3.6") <= 0.072  # interpupillary distance (~64 mm)
    assert 0.044 <= _dist(head, "8.3", "8.4") <= 0.060  # mouth width ch-ch (50 / 54 mm)
    assert 0.058 <= _pos(head, "9.15")[1] - _pos(head, "2.1")[1] <= 0.082  # lower face height sn-gn (64 / 72)
    assert 0.016 <= _pos(head, "9.15")[1] - _pos(head, "2.2")[1] <= 0.026  # upper lip height sn-sto (20 / 22)
    assert 0.205 <= _pos(head, "11.4")[1] - _pos(head, "2.1")[1] <= 0.245  # head height v-gn (217 / 232)
    assert 0.052 <= _dist(head, "10.1", "10.5") <= 0.072  # ear length (59 / 63 mm)
    skin = head.labels == PARTS.index("skin")
    ears = np.zeros(head.n_vertices, bool)
    for k in ("10.1", "10.2"):
        ears |= np.linalg.norm(head.rest - _pos(head, k) + np.array([0, 0.03, 0]), axis=1) < 0.04
    width = float(np.ptp(head.rest[skin & ~ears & (head.rest[:, 1] > 0.02), 0]))
    assert 0.135 <= width <= 0.165  # head width eu-eu (144 / 152 mm)


def test_generator_is_deterministic(head: fc.Face) -> None:
    from facecore.head.build import build_head

    again, mirror = build_head()
    np.testing.assert_array_equal(again.rest, head.rest)
    np.testing.assert_array_equal(again.faces, head.faces)
    np.testing.assert_array_equal(again.labels, head.labels)
    assert again.landmarks == head.landmarks
    np.testing.assert_array_equal(again.rig.jaw.hinge.weights, head.rig.jaw.hinge.weights)
    np.testing.assert_array_equal(mirror, default_mirror_map())


def test_disk_cache_loads_and_rebuilds_when_corrupt(tmp_path, monkeypatch, head: fc.Face) -> None:
    """How fast the cache loads is a ``mien bench`` row, not a test: here, that it is read back instead of
    rebuilt, and rebuilt silently when corrupt."""
    monkeypatch.setenv("MIEN_CACHE_DIR", str(tmp_path))
    saved = (cache._face, cache._mirror)
    try:
        cache.clear_memory()
        path = cache.cache_path()
        assert path.parent == tmp_path and path.name.startswith("head-v")
        # 1. corrupt file: rebuilt silently, and written back whole
        path.write_bytes(b"not an npz")
        face = fc.default_face()
        np.testing.assert_array_equal(face.rest, head.rest)
        assert path.stat().st_size > 1_000_000
        assert not list(tmp_path.glob("*.tmp*")), "atomic write left a temporary file"
        # 2. a fresh process state loads from disk, without building
        cache.clear_memory()
        from facecore.head import build

        def no_build():  # type: ignore[no-untyped-def]
            raise AssertionError("the head was rebuilt instead of loaded from the cache")

        monkeypatch.setattr(build, "build_head", no_build)
        face = fc.default_face()
        assert face.landmarks == head.landmarks
        np.testing.assert_array_equal(face.rig.eyelids["l"].weights, head.rig.eyelids["l"].weights)
        # 3. in memory: the same object
        assert fc.default_face() is face
    finally:
        cache._face, cache._mirror = saved


def test_eyebrows_lie_over_the_brow_ridge(head: fc.Face) -> None:
    """The brows are a band of skin labelled "brows" over each brow ridge, through the brow points 4.1-4.5,
    so a brow raise or frown reads from the front."""
    brows = head.rest[head.labels == PARTS.index("brows")]
    left = brows[brows[:, 0] > 0]
    assert len(left) > 50
    for k in ("4.1", "4.3", "4.5"):
        d = np.linalg.norm(left - _pos(head, k), axis=1).min()
        assert d < 0.004, (k, d)
    assert left[:, 1].min() > _pos(head, "3.1")[1] + 0.008  # above the upper lid
    assert 0.030 < np.ptp(left[:, 0]) < 0.045  # a brow is about 4 cm long
