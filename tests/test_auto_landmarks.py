"""Automatic feature points (``mien rig`` without --landmarks, app/landmarks): accuracy against hand-placed
points on the built-in head, a rescaled, a remeshed and a tilted copy of it and ICT-FaceKit's neutral head,
and the command line around it. Needs the detector (mediapipe 0.10.21 here or in ``MIEN_LANDMARK_PYTHON``; ``make
test`` makes ``.venv-landmarks``); skipped with the reason otherwise.

Distances are in millimetres scaled to a 64 mm eye separation (the head's own 3.5-3.6).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import facecore as fc

pytestmark = [pytest.mark.gl, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
ICT = ROOT.parent / "shared" / "meshes" / "ict_facekit" / "generic_neutral_mesh.obj"
ICT_FDP = ROOT / "tests" / "data" / "ict_fdp.yaml"
# Targets (issue 12 item 4).
TARGET_MEDIAN_MM, TARGET_WORST_MM = 3.0, 8.0


def _detector() -> None:
    from app.landmarks.detect import DetectorMissing, backend

    try:
        backend()
    except DetectorMissing as e:
        pytest.skip(f"no landmark detector: {e}")


def _errors(det, ref: dict[str, np.ndarray]) -> dict[str, float]:  # type: ignore[no-untyped-def]
    es = float(np.linalg.norm(ref["3.5"] - ref["3.6"]))
    return {k: float(np.linalg.norm(det.positions[k] - p)) / es * 64.0 for k, p in ref.items() if k in det.positions}


def _builtin() -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    face = fc.default_face()
    return face.rest, face.faces, face.labels, {k: face.rest[v] for k, v in face.landmarks.items()}


def _scaled() -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    v, f, lab, ref = _builtin()
    s = np.array([1.10, 0.92, 1.05])
    return v * s, f, lab, {k: p * s for k, p in ref.items()}


def _remeshed() -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The built-in head with its vertex order reversed and every triangle split in four (new vertices
    at edge midpoints): other vertex numbers, another triangulation, the same surface."""
    v, f, lab, ref = _builtin()
    n = len(v)
    perm = np.arange(n)[::-1]
    inv = np.empty(n, dtype=np.int64)
    inv[perm] = np.arange(n)
    v, f, lab = v[perm], inv[f], lab[perm]
    e = np.sort(np.vstack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, idx = np.unique(e, axis=0, return_inverse=True)
    mid = n + idx.reshape(3, -1).T  # (F, 3): midpoints of edges 01, 12, 20
    v2 = np.vstack([v, 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])])
    lab2 = np.concatenate([lab, lab[uniq[:, 0]]])
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
    f2 = np.vstack([np.c_[a, m01, m20], np.c_[m01, b, m12], np.c_[m20, m12, c], np.c_[m01, m12, m20]])
    return v2, f2, lab2, ref


def _tilted() -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The built-in head turned 8 degrees to its left, tipped 6 degrees back and rolled 3: a mesh that does
    not face the camera squarely (the face frame, not the camera, says which way is down)."""
    v, f, lab, ref = _builtin()
    a, b, c = np.radians([8.0, 6.0, 3.0])
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    rot = ry @ rx @ rz
    centre = v.mean(axis=0)
    return (v - centre) @ rot.T + centre, f, lab, {k: (p - centre) @ rot.T + centre for k, p in ref.items()}


def _ict() -> tuple[np.ndarray, np.ndarray, np.ndarray | None, dict[str, np.ndarray]]:
    if not ICT.exists():
        pytest.skip(f"ICT-FaceKit head not found at {ICT} (../shared/meshes/ict_facekit/)")
    from app.landmarks.rigging import HIDDEN_PARTS, _load
    from facecore.face import PARTS

    v, f, _, lab, _ = _load(str(ICT))
    # The reference positions straight from the file's `v` lines: the fixture's indices are the file's.
    raw = np.array([[float(t) for t in line.split()[1:4]] for line in ICT.read_text().splitlines()
                    if line.startswith("v ")])
    assert len(v) == len(raw) and np.allclose(v, raw), "the mesh reader does not keep the OBJ's v order"
    if lab is not None:
        hidden = np.isin(lab, [PARTS.index(p) for p in HIDDEN_PARTS if p in PARTS])
        f = f[~hidden[f].all(axis=1)]
    pts = yaml.safe_load(ICT_FDP.read_text())["points"]
    return v, f, lab, {k: raw[i] for k, i in pts.items()}


HEADS = {"builtin": _builtin, "scaled": _scaled, "remeshed": _remeshed, "tilted": _tilted, "ict": _ict}
_cache: dict[str, object] = {}


def _detect(name: str):  # type: ignore[no-untyped-def]
    _detector()
    if name not in _cache:
        from app.landmarks.auto import find_landmarks

        v, f, lab, ref = HEADS[name]()
        _cache[name] = (find_landmarks(v, f, labels=lab, mesh=name), ref)
    return _cache[name]


@pytest.mark.parametrize("name", list(HEADS))
def test_detected_points_land_near_the_hand_placed_ones(name: str) -> None:
    """Issue 12 item 4: within 3 mm median and 8 mm worst of the hand-placed points. Measured (44 points):
    ICT median 1.8, worst 7.7 mm (the brow top 4.3 / 4.4: its hand-placed brows sit about 7 mm above where
    Face Mesh reads a brow on a head drawn without brow hair); the built-in head and its copies median
    2.2-2.4, worst 5.3-7.3 mm (the nostril borders 9.1 / 9.2, the lower lip 8.7 / 8.8; tilted 2.4 / 6.5)."""
    det, ref = _detect(name)
    err = _errors(det, ref)
    from facecore.template import REQUIRED

    assert set(REQUIRED) <= set(det.points), sorted(set(REQUIRED) - set(det.points))
    e = np.array(list(err.values()))
    worst = max(err, key=lambda k: err[k])
    msg = f"{name}: {len(e)} points, median {np.median(e):.2f} mm, worst {e.max():.2f} mm ({worst})"
    assert np.median(e) <= TARGET_MEDIAN_MM and e.max() <= TARGET_WORST_MM, msg


def _run(*argv: str) -> tuple[int, str]:
    import contextlib
    import io

    from app.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main(list(argv))
        except SystemExit as e:
            rc = int(e.code or 0)
    return rc, err.getvalue()


@pytest.fixture(scope="module")
def head_obj(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The built-in head's skin as an OBJ (a mesh a user brings, without its landmarks)."""
    import trimesh

    v, f, lab, _ = _builtin()
    path = tmp_path_factory.mktemp("mesh") / "head.obj"
    trimesh.Trimesh(v * 100.0, f, process=False).export(path)  # in centimetres
    return path


def test_mien_rig_without_landmarks_writes_points_a_user_can_correct(head_obj: Path, tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    _detector()
    lm = tmp_path / "head.landmarks.yaml"
    rc, err = _run("rig", str(head_obj), "-o", str(tmp_path / "a.face.yaml"), "--save-landmarks", str(lm))
    assert rc == 0, err
    assert (tmp_path / "a.face.yaml").exists()
    from facecore.meshio import read_landmarks

    pts, _, _ = read_landmarks(lm)
    assert "3.5" in pts and "8.3" in pts
    # A file with one point overrides just that one; the rest are the detector's. (The detector is the one
    # the run above used, replayed, so this half costs a rig and not a second detection and face file.)
    from app.landmarks import auto
    from app.landmarks.rigging import rig_detected

    replay = auto.Detection(dict(pts), {}, {k: "replayed" for k in pts}, "replayed")
    monkeypatch.setattr(auto, "find_landmarks", lambda *a, **k: replay)
    one = tmp_path / "one.yaml"
    moved = int(pts["8.1"]) if isinstance(pts["8.1"], int) else 0
    one.write_text(f'schema: mien/landmarks@1\npoints:\n  "9.3": {moved}\n')
    b = rig_detected(str(head_obj), str(one))
    assert b.landmarks["9.3"] == moved
    for k, v in pts.items():
        if k != "9.3" and isinstance(v, int):
            assert b.landmarks[k] == v, k


def test_no_face_found_is_one_line_and_exit_2(tmp_path: Path) -> None:
    _detector()
    import trimesh

    path = tmp_path / "ball.obj"
    trimesh.creation.icosphere(subdivisions=3, radius=10.0).export(path)
    rc, err = _run("rig", str(path), "-o", str(tmp_path / "f.yaml"))
    assert rc == 2 and err.count("\n") == 1, err
    assert "ball.obj" in err and "no face found" in err and "--landmarks" in err
    assert not (tmp_path / "f.yaml").exists()


def test_without_a_detector_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                   head_obj: Path) -> None:
    import builtins

    real = builtins.__import__

    def no_mediapipe(name: str, *a, **k):  # type: ignore[no-untyped-def]
        if name == "mediapipe":
            raise ImportError("no mediapipe")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_mediapipe)
    monkeypatch.delenv("MIEN_LANDMARK_PYTHON", raising=False)
    rc, err = _run("rig", str(head_obj), "-o", str(tmp_path / "f.yaml"))
    assert rc == 2 and err.count("\n") == 1, err
    assert "mediapipe==0.10.21" in err and "MIEN_LANDMARK_PYTHON" in err and "--landmarks" in err


def _rigs(name: str):  # type: ignore[no-untyped-def]
    """(hand rig, automatic rig) of one mesh: the same mesh, parts and units, rigged once from the
    hand-placed feature points and once from the detected ones."""
    from facecore.meshio import rig_arrays

    det, ref = _detect(name)
    if name == "ict":
        from app.landmarks.rigging import _load

        v, f, surface, _, _ = _load(str(ICT))
        kw = {"surface": surface}
    else:
        v, f, _, _ = HEADS[name]()
        kw = {}
    hand = rig_arrays(v, f, {k: np.asarray(p).tolist() for k, p in ref.items()}, mesh=name, **kw)
    auto = rig_arrays(v, f, det.points, mesh=name, **kw)
    return hand, auto


@pytest.mark.parametrize("name", ["builtin", "ict"])
def test_the_automatic_rig_moves_the_points_as_the_hand_rig_does(name: str) -> None:
    """Issue 12 item 4: each of the retarget test's 13 controls (tests/test_template.py) moves the same
    feature points the same way on the automatic rig as on the hand rig of the same mesh. Measured: the
    distances are 0.45-1.43x the hand rig's on the built-in head (depressor_labii_l at 8.7 0.45x,
    levator_labii_l at 8.5 0.51x, frontalis_inner_l at 4.1 0.67x; before the lip points were read on the
    lip contours, 8.7 0.25x and 8.5 0.42x), 0.63-1.46x on ICT (corrugator_l at 4.1); the directions
    agree (cos >= 0.92 on the built-in head, >= 0.98 on ICT). frontalis_inner_l at 4.1 on the built-in head
    is the fragile one: moving the detected 4.1 by a vertex (1 mm) gave 0.21-0.71x, not in order of the
    distance (at 0.21x the template had put the muscle in mask window_7 instead of window_6)."""
    from facecore.controls import from_mapping
    from tests.test_template import CASES

    hand, auto = _rigs(name)
    for control, value, points in CASES:
        r = from_mapping({control: value})
        da = fc.deform(hand, r) - hand.rest
        db = fc.deform(auto, r) - auto.rest
        pts = points or [k for k in hand.landmarks if np.linalg.norm(da[hand.landmarks[k]]) > 5e-4]
        assert pts, f"{name}: {control} moves no feature point on the hand rig"
        for k in pts:
            a, b = da[hand.landmarks[k]], db[hand.landmarks[k]]  # the same vertex of the same mesh
            na, nb = np.linalg.norm(a), np.linalg.norm(b)
            assert na > 2e-4, f"{name}: {control} does not move {k} on the hand rig"
            # the retarget test's criteria (tests/test_template.py): at least 0.3x as far, within 37 degrees
            assert nb > 0.3 * na, f"{name}: {control} moves {k} {nb * 1e3:.2f} mm, hand rig {na * 1e3:.2f}"
            cos = float(a @ b / (na * nb))
            assert cos > 0.8, f"{name}: {control} moves {k} another way on the automatic rig (cos {cos:.2f})"
