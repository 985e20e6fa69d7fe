"""Teach and playback (the paper's section 2.3, SPEC.md section 5): a motion from feature point keys.

The animator marks feature points and teaches their positions at key times (step 1); each key is solved
for the 39 controls by inverse kinematics (step 2, :mod:`facecore.solve`); each control's curve is fitted
through its key values piecewise linearly (step 3, eq. 5) and sampled at equal time steps (step 4): the
result is a motion unit that plays back with forward kinematics (step 5).

A teach file looks like::

    schema: mien/teach@1
    name: yawn                 # optional: the unit's name (default: the file's stem)
    description: ...           # optional
    face: faces/alice.yaml     # optional: a mien/face file, relative to this file (default: built-in head)
    mode: position             # or displacement (from the face's rest position); default position
    keyframes:
      - t: 0.75                # seconds, strictly increasing
        points: {"2.1": [0.0, -0.081, 0.072], "3.1": [0.031, 0.036, 0.079]}
      - t: 1.25
        points: {...}

Every problem with the file is one :class:`~facecore.errors.FileFormatError` line naming the file, the
field and the reason (an unknown FDP id, times that do not increase, a point that is not three numbers).
Targets the face cannot reach are not errors: each key is solved as closely as the control ranges allow
and the report says how close.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .controls import N_CONTROLS, SPAN, clamp
from .errors import FileFormatError, MienError
from .face import fdp_sort_key
from .motion import MAX_TIME
from .solve import METHODS, Solver, solver_for
from .yamlio import atomic_write_text, dump_yaml, load_document

if TYPE_CHECKING:
    from .face import Face
    from .units import Unit

F64 = NDArray[np.float64]

# ``teach`` itself is left out: ``facecore.teach`` is this module, so the lazy package export would
# shadow it; ``facecore.teach_motion`` is the same function.
__all__ = ["FDP_IDS", "TEACH_SCHEMA", "KeyReport", "TeachKey", "TeachResult", "TeachSpec", "load_teach",
           "save_teach", "spec_from_states", "teach_face", "teach_file", "teach_from_doc", "teach_motion",
           "teach_to_doc"]

TEACH_SCHEMA = "mien/teach@1"
_FIELDS = ("schema", "name", "description", "face", "mode", "keyframes")

# The MPEG-4 facial definition points (ISO/IEC 14496-2 Annex C): group -> how many points it has.
_FDP_GROUPS = {2: 14, 3: 14, 4: 6, 5: 4, 6: 4, 7: 1, 8: 10, 9: 15, 10: 10, 11: 6}
FDP_IDS: frozenset[str] = frozenset(f"{g}.{i}" for g, n in _FDP_GROUPS.items() for i in range(1, n + 1))


@dataclass
class TeachKey:
    """One key: a time (seconds) and target positions (or displacements) of some feature points."""

    t: float
    points: dict[str, F64]


@dataclass
class TeachSpec:
    """A loaded teach file.

    Attributes
    ----------
    keys : the keyframes, times strictly increasing
    mode : "position" (targets in the face's coordinates, metres) or "displacement" (from rest)
    face : the face file named by ``face:``, resolved against the teach file's folder; None for the
        built-in head
    name, description : for the unit that teaching makes
    source : the file it came from (for messages), or "<teach>"
    """

    keys: list[TeachKey]
    mode: str = "position"
    face: Path | None = None
    name: str = "taught"
    description: str = ""
    source: str = "<teach>"


@dataclass
class KeyReport:
    """How closely one key was reached: the worst point, in metres and in mouth widths."""

    t: float
    worst: float
    worst_id: str | None
    relative: float
    residual: dict[str, float] = field(default_factory=dict)

    def line(self) -> str:
        where = f" at {self.worst_id}" if self.worst_id else ""
        return (f"t = {self.t:7.3f} s  worst residual {self.worst * 1e3:8.3f} mm "
                f"({self.relative * 100:6.2f} % of mouth width){where}")


@dataclass
class TeachResult:
    """What :func:`teach` made: the sampled unit, the solved key states and the per-key report."""

    unit: Unit  # sampled at equal steps (step 4)
    keyed: Unit  # the solved keys, linear between them (eq. 5): what the samples are taken from
    key_times: F64  # (n,)
    key_states: F64  # (n, 39)
    report: list[KeyReport]
    solver: str

    @property
    def worst(self) -> float:
        """The worst residual over all keys (metres)."""
        return max((k.worst for k in self.report), default=0.0)


# ----------------------------------------------------------------------------------------------- files


# Targets farther than this (metres) from the origin are a units mistake, not a far target; they are
# refused before the solver squares them (1e300 would overflow).
MAX_COORD = 1000.0
# Frame rates above this are a typo (the unit would hold a million samples per thousand seconds).
MAX_FPS = 1000.0


def _fail(path: object, where: str, reason: str) -> FileFormatError:
    return FileFormatError(path, where, reason)


def _point(value: Any, path: object, where: str) -> F64:
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        raise _fail(path, where, f"expected a list of three numbers (metres), got {value!r}"[:200])
    try:
        a = np.array(value, dtype=np.float64)
    except OverflowError:  # an integer beyond float range
        raise _fail(path, where, "a coordinate is too large") from None
    if not np.isfinite(a).all():
        raise _fail(path, where, "not all finite")
    if np.abs(a).max() > MAX_COORD:
        raise _fail(path, where, f"{np.abs(a).max():g} m from the origin: points are in metres, near the face")
    return a


def teach_from_doc(doc: Any, path: object = "<teach>", base_dir: str | os.PathLike[str] | None = None) -> TeachSpec:
    """Build a :class:`TeachSpec` from a loaded ``mien/teach@1`` mapping; errors name the field.

    ``base_dir`` is the folder a relative ``face:`` path is resolved against (default: the current one).
    """
    from .yamlio import check_schema

    doc = check_schema(doc, path, "teach")
    for key in doc:
        if key not in _FIELDS:
            raise _fail(path, str(key), f"unknown field (expected one of {', '.join(_FIELDS)})")
    mode = doc.get("mode", "position")
    if mode not in ("position", "displacement"):
        raise _fail(path, "mode", f"{mode!r} is not 'position' or 'displacement'")
    face: Path | None = None
    if doc.get("face") is not None:
        if not isinstance(doc["face"], str) or not doc["face"].strip():
            raise _fail(path, "face", "expected the path of a mien/face file")
        face = Path(doc["face"])
        if not face.is_absolute():
            face = Path(base_dir or ".") / face
    frames = doc.get("keyframes")
    if not isinstance(frames, list) or not frames:
        raise _fail(path, "keyframes", "missing or not a non-empty list of {t, points}")
    keys: list[TeachKey] = []
    for i, fr in enumerate(frames):
        where = f"keyframes[{i}]"
        if not isinstance(fr, dict):
            raise _fail(path, where, "expected a mapping with 't' and 'points'")
        for k in fr:
            if k not in ("t", "points"):
                raise _fail(path, f"{where}.{k}", "unknown field (expected 't' and 'points')")
        t = fr.get("t")
        if isinstance(t, bool) or not isinstance(t, (int, float)) or (isinstance(t, float) and not math.isfinite(t)):
            raise _fail(path, f"{where}.t", f"{t!r}"[:40] + " is not a finite number of seconds")
        if abs(t) > MAX_TIME:  # (compared before any float(): a huge YAML integer does not fit a float)
            raise _fail(path, f"{where}.t", f"{float(min(abs(t), 1e308)):g} s is beyond the +-{MAX_TIME:g} s a "
                        f"motion may span")
        if keys and not t > keys[-1].t:
            raise _fail(path, f"{where}.t", f"times must increase: {t!r} after {keys[-1].t!r}")
        pts = fr.get("points")
        if not isinstance(pts, dict) or not pts:
            raise _fail(path, f"{where}.points", "missing or not a non-empty mapping of FDP id -> [x, y, z]")
        points: dict[str, F64] = {}
        for fdp, v in pts.items():
            fid = str(fdp)
            if fid not in FDP_IDS:
                raise _fail(path, f"{where}.points.{fid}", "not an MPEG-4 feature point id (like '8.3')")
            points[fid] = _point(v, path, f"{where}.points.{fid}")
        keys.append(TeachKey(float(t), points))
    name = doc.get("name")
    if name is None:
        name = Path(str(path)).stem.removesuffix(".teach") if path != "<teach>" else "taught"
    if not isinstance(name, str) or not name:
        raise _fail(path, "name", f"{name!r} is not a non-empty string")
    desc = doc.get("description", "")
    if not isinstance(desc, str):
        raise _fail(path, "description", "expected a string")
    return TeachSpec(keys, str(mode), face, name, desc, str(path))


def load_teach(path: str | os.PathLike[str]) -> TeachSpec:
    """Read a ``mien/teach@1`` file; every problem is one :class:`FileFormatError` line."""
    doc, _ = load_document(path, "teach")
    return teach_from_doc(doc, path, Path(path).parent)


def teach_to_doc(spec: TeachSpec, relative_to: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The ``mien/teach@1`` mapping of ``spec``; a face path is written relative to ``relative_to``."""
    doc: dict[str, Any] = {"schema": TEACH_SCHEMA, "name": spec.name}
    if spec.description:
        doc["description"] = spec.description
    if spec.face is not None:
        face = spec.face
        if relative_to is not None:
            face = Path(os.path.relpath(Path(face).resolve(), Path(relative_to).resolve()))
        doc["face"] = face.as_posix()
    doc["mode"] = spec.mode
    doc["keyframes"] = [
        {"t": float(k.t),
         "points": {fdp: [float(x) for x in k.points[fdp]] for fdp in sorted(k.points, key=fdp_sort_key)}}
        for k in spec.keys
    ]
    return doc


def save_teach(spec: TeachSpec, path: str | os.PathLike[str]) -> None:
    """Write ``spec`` as ``mien/teach@1`` YAML atomically; the face path relative to the file's folder.

    The document is read back first: a spec the reader would refuse (times that do not increase, points
    far from any face, an unknown feature point) is refused here, nothing written."""
    from .yamlio import load_yaml_text

    text = dump_yaml(teach_to_doc(spec, Path(path).parent))
    try:
        teach_from_doc(load_yaml_text(text, path), path, Path(path).parent)
    except FileFormatError as e:
        raise MienError(f"{path}: this teach file would not read back ({e.field}: {e.reason}); nothing "
                        f"written") from None
    atomic_write_text(path, text)


def teach_face(spec: TeachSpec) -> Face:
    """The face a teach file names (loaded), or the built-in head when it names none."""
    if spec.face is not None:
        from .face import load_face

        if not spec.face.exists():
            raise FileFormatError(spec.source, "face", f"{spec.face}: no such file")
        if spec.face.is_dir():
            raise FileFormatError(spec.source, "face", f"{spec.face}: is a folder, not a mien/face file")
        return load_face(spec.face)
    import importlib

    # The built-in head's module is imported only when a teach file does not name a face.
    face: Face = importlib.import_module(".head", __package__).default_face()
    return face


# -------------------------------------------------------------------------------------------- teaching


def spec_from_states(face: Face, times: ArrayLike, states: ArrayLike, *, ids: Sequence[str] | None = None,
                     mode: str = "position", name: str = "taught", description: str = "") -> TeachSpec:
    """The teach keys that face states put on ``face``: forward kinematics to the feature points.

    This is how a known motion (the paper's yawn) becomes a teaching exercise; ``ids`` picks the points
    (default all of the face's).
    """
    ts = np.asarray(times, dtype=np.float64).reshape(-1)
    rs = clamp(states)
    if rs.ndim != 2 or len(rs) != len(ts):
        raise MienError(f"need one face state per time: {len(ts)} times, states of shape {rs.shape}")
    s = solver_for(face)
    use = list(s.ids) if ids is None else [str(i) for i in ids]
    for i in use:
        if i not in s.index:
            raise MienError(f"feature point {i!r} is not on face {face.name!r}")
    keys = []
    for t, r in zip(ts, rs, strict=True):
        pts = s.points(r)
        keys.append(TeachKey(float(t), {i: pts[s.index[i]] - (s.rest[s.index[i]] if mode == "displacement" else 0.0)
                                        for i in use}))
    return TeachSpec(keys, mode, None, name, description)


def teach(face: Face, spec: TeachSpec, solver: str = "lsq", fps: float = 30.0, *,
          solver_obj: Solver | None = None) -> TeachResult:
    """Teach a motion: solve each key, fit each control through the key values (eq. 5), sample at ``fps``.

    Parameters
    ----------
    face : the face the points were taught on
    spec : the keys (:func:`load_teach`)
    solver : "lsq" (bounded least squares) or "paper" (the paper's rules), :mod:`facecore.solve`
    fps : samples per second of the result (step 4)

    Returns
    -------
    :class:`TeachResult`: ``unit`` keyed at ``times = first key .. last key`` in steps of 1 / fps (the last
    key kept exactly), linear between samples; ``key_states`` (n, 39) the solved keys; ``report`` the
    worst residual of each key. Each key is regularised toward rest and started from the key before, so a
    control no point determines stays at rest.
    """
    from .units import Unit

    if solver not in METHODS:
        raise MienError(f"unknown solver {solver!r} (expected one of {', '.join(METHODS)})")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise MienError(f"fps must be a number of samples per second in (0, {MAX_FPS:g}], got {fps!r}")
    if not spec.keys:
        raise MienError(f"{spec.source}: no keyframes to teach")
    s = solver_obj or solver_for(face)
    for i, key in enumerate(spec.keys):
        for fdp in key.points:
            if fdp not in s.index:
                raise FileFormatError(spec.source, f"keyframes[{i}].points.{fdp}",
                                      f"face {face.name!r} has no feature point {fdp}")
    # Step 2: inverse kinematics at each key.
    states = np.zeros((len(spec.keys), N_CONTROLS))
    report: list[KeyReport] = []
    last = np.zeros(N_CONTROLS)
    for i, key in enumerate(spec.keys):
        sol = s.solve(key.points, method=solver, mode=spec.mode, start=last)
        # Snap solver round-off (1e-6 of a range) to exactly 0, so untouched channels stay out of the file.
        state = np.where(np.abs(sol.state) < 1e-6 * SPAN, 0.0, sol.state)
        states[i] = last = state
        report.append(KeyReport(key.t, sol.worst, sol.worst_id, sol.worst / s.mouth_width, sol.residual_map()))
    times = np.array([k.t for k in spec.keys])
    # Steps 3 and 4: each control piecewise linear through its key values (eq. 5), sampled at equal steps.
    keyed = Unit(times, states, "linear", name=spec.name, description=f"the {len(times)} taught keys")
    sampled = keyed.resample(fps) if len(times) > 1 else keyed
    desc = spec.description or f"taught from {len(times)} keys of feature points ({solver} solver)"
    unit = Unit(sampled.times, sampled.values, "linear", name=spec.name, description=desc,
                provenance={"teach": {"file": Path(spec.source).name, "solver": solver, "fps": float(fps),
                                      "keys": [float(t) for t in times]}})
    return TeachResult(unit, keyed, times, states, report, solver)


def teach_file(path: str | os.PathLike[str], *, solver: str = "lsq", fps: float = 30.0,
               face: Face | None = None) -> TeachResult:
    """Load a teach file and teach it on ``face`` (default: the face the file names)."""
    spec = load_teach(path)
    return teach(face if face is not None else teach_face(spec), spec, solver, fps)


teach_motion = teach
