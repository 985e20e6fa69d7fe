"""The document on disk and as motion: the ``mien/studio@1`` file, and conversion to and from units.

``document_to_doc`` / ``save_document`` write a document (atomically); ``load_studio`` /
``document_from_doc`` read one back, every problem one :class:`~facecore.errors.FileFormatError` line;
``to_unit`` flattens the document into a ``mien/unit@1`` motion unit and ``from_unit`` opens a unit as a
new document. Shapes: times ``(n,) float64``, face states ``(n, 39) float64``.

Pure Python and numpy: no GL, no GUI.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

import facecore as fc
from facecore.errors import FileFormatError, MienError
from facecore.motion import MAX_TIME, MuscleProfile
from facecore.yamlio import atomic_write_text, dump_yaml, load_document

from .model import INTERPOLATIONS, KEY_EPS, Clip, Key

if TYPE_CHECKING:
    from facecore.face import Face
    from facecore.motion import Motion
    from facecore.units import Unit

    from .document import Document

F64 = NDArray[np.float64]

STUDIO_SCHEMA = "mien/studio@1"
# Sample rate used when the document is flattened into a unit and some segment is not linear.
DEFAULT_FPS = 30.0


# ----------------------------------------------------------------------------------- units and motion


def sample_times(doc: Document, fps: float = DEFAULT_FPS) -> F64:
    """Times at which the document is sampled to become a unit: the union of its key times when every
    segment is linear and there are no clips (exact), else equal steps of 1/fps over [0, duration]."""
    keys = doc.keys
    exact = not doc.clips and all(k.interp == "linear" for ks in keys.values() for k in ks[:-1])
    if exact:
        ts = sorted({k.t for ks in keys.values() for k in ks} | {0.0})
        return np.array(ts, dtype=np.float64)
    n = max(2, int(math.ceil(doc.duration * fps - 1e-9)) + 1)
    out: F64 = np.linspace(0.0, doc.duration, n)
    return out


def document_motion(doc: Document, fps: float = DEFAULT_FPS) -> tuple[F64, F64]:
    """The document flattened: times (n,) and face states (n, 39), keys plus clips, clamped."""
    ts = sample_times(doc, fps)
    values = np.stack([doc.evaluate(float(t)) for t in ts])
    return ts, values


def to_unit(doc: Document, name: str | None = None, fps: float = DEFAULT_FPS) -> Unit:
    """The current motion as a facecore motion unit (``facecore.Unit``), for the library and export."""
    from facecore.units import Unit

    ts, values = document_motion(doc, fps)
    return Unit(name=name or doc.name, times=ts, values=values)


def from_unit(unit: Motion, face: Face | None = None, face_path: str | None = None) -> Document:
    """A new document whose keys are the unit's frames for every control it moves (opening a unit)."""
    # Imported here, not at the top: document.py re-exports this module's names for its older callers.
    from .document import Document

    prof = getattr(unit, "profile", None)
    times = np.asarray(unit.times, dtype=np.float64)
    values = np.asarray(unit.values, dtype=np.float64)
    t0 = float(times[0]) if len(times) else 0.0
    interp = _unit_interp(unit, len(times))
    pose = fc.zeros()
    keys: dict[str, tuple[Key, ...]] = {}
    for j, name in enumerate(fc.NAMES):
        col = values[:, j]
        if not np.any(col != 0.0):
            continue
        if np.all(col == col[0]):  # a control that holds one value is a pose value, not a curve
            pose[j] = col[0]
            continue
        keys[name] = tuple(Key(float(t - t0), float(v), interp[i]) for i, (t, v) in enumerate(zip(times, col,
                                                                                              strict=True)))
    return Document.restore(face, face_path, name=str(getattr(unit, "name", "unit")), pose=pose, keys=keys,
                            profile=prof if isinstance(prof, MuscleProfile) else None)


def _unit_interp(unit: Motion, n: int) -> list[str]:
    mode = getattr(unit, "interpolation", "linear")
    if isinstance(mode, str):
        return [mode if mode in INTERPOLATIONS else "linear"] * n
    modes = [m if m in INTERPOLATIONS else "linear" for m in list(mode)]
    return (modes + ["linear"] * n)[:n]


# ------------------------------------------------------------------------------- the mien/studio@1 file


def document_to_doc(doc: Document) -> dict[str, Any]:
    """The ``mien/studio@1`` mapping: stable order, only non-zero static pose values."""
    from facecore.units import unit_to_doc

    keys = doc.keys
    profile = doc.profile
    return {
        "schema": STUDIO_SCHEMA,
        "name": doc.name,
        "face": doc.face_path,
        "pose": {n: float(v) for n, v in zip(fc.NAMES, doc.pose, strict=True) if v != 0.0 and n not in keys},
        "profile": {"epsilon": profile.epsilon, "sigma1": profile.sigma1, "sigma2": profile.sigma2},
        "keys": {n: [[k.t, k.value, k.interp] for k in keys[n]] for n in fc.NAMES if n in keys},
        "clips": [{"start": c.start, "intensity": c.intensity, "track": c.track, "hold": c.hold,
                   "unit": unit_to_doc(c.unit)} for c in doc.clips],
    }


def save_document(doc: Document, path: str | os.PathLike[str]) -> None:
    """Write the document atomically (temp file, fsync, rename), then record the path and mark it clean."""
    atomic_write_text(path, dump_yaml(document_to_doc(doc)))
    doc.path = Path(path)
    doc.history.mark_clean()


def load_studio(path: str | os.PathLike[str], face: Face | None = None) -> Document:
    """Read a ``mien/studio@1`` file; every problem is one :class:`FileFormatError` line."""
    raw, _ = load_document(path, "studio")
    return document_from_doc(raw, path, face)


def document_from_doc(raw: Mapping[str, Any], path: object, face: Face | None = None) -> Document:
    """The document a ``mien/studio@1`` mapping describes (clean: nothing to undo, nothing unsaved)."""
    from facecore.units import unit_from_doc

    from .document import Document  # see from_unit

    face_path = raw.get("face")
    if face_path is not None and not isinstance(face_path, str):
        raise FileFormatError(path, "face", "expected a file path or null")
    name = raw.get("name", "untitled")
    state = fc.zeros()
    pose = raw.get("pose") or {}
    if not isinstance(pose, dict):
        raise FileFormatError(path, "pose", "expected a mapping of control name to value")
    for n, v in pose.items():
        j = fc.INDEX.get(str(n))
        if j is None:
            raise FileFormatError(path, f"pose.{n}", "unknown control")
        state[j] = _file_number(v, path, f"pose.{n}")
    prof = raw.get("profile") or {}
    if not isinstance(prof, dict):
        raise FileFormatError(path, "profile", "expected a mapping with epsilon, sigma1, sigma2")
    try:
        d = MuscleProfile()
        profile = MuscleProfile(*(_file_number(prof.get(f, getattr(d, f)), path, f"profile.{f}")
                                  for f in ("epsilon", "sigma1", "sigma2")))
    except MienError as e:
        raise FileFormatError(path, "profile", str(e)) from None
    keys = raw.get("keys") or {}
    if not isinstance(keys, dict):
        raise FileFormatError(path, "keys", "expected a mapping of control name to a list of [t, value, interp]")
    read_keys: dict[str, tuple[Key, ...]] = {}
    for n, rows in keys.items():
        j = fc.INDEX.get(str(n))
        if j is None:
            raise FileFormatError(path, f"keys.{n}", "unknown control")
        if not isinstance(rows, list) or not rows:
            raise FileFormatError(path, f"keys.{n}", "expected a non-empty list of [t, value, interp]")
        ks: list[Key] = []
        for i, row in enumerate(rows):
            where = f"keys.{n}[{i}]"
            if not isinstance(row, list) or len(row) not in (2, 3):
                raise FileFormatError(path, where, "expected [t, value] or [t, value, interp]")
            t = _file_number(row[0], path, where + ".t")
            v = _file_number(row[1], path, where + ".value")
            mode = row[2] if len(row) == 3 else "linear"
            if mode not in INTERPOLATIONS:
                raise FileFormatError(path, where, f"interpolation {mode!r} is not linear or muscle")
            if t < 0 or (ks and t <= ks[-1].t + KEY_EPS):
                raise FileFormatError(path, where, "key times must be >= 0 and increasing")
            if t > MAX_TIME:  # a key at 1e308 s would make the timeline sample forever
                raise FileFormatError(path, where + ".t", f"{t:g} s is beyond the {MAX_TIME:g} s a motion may span")
            ks.append(Key(t, float(np.clip(v, fc.LO[j], fc.HI[j])), str(mode)))
        read_keys[str(n)] = tuple(ks)
    clips = raw.get("clips") or []
    if not isinstance(clips, list):
        raise FileFormatError(path, "clips", "expected a list")
    placed: list[Clip] = []
    for i, c in enumerate(clips):
        where = f"clips[{i}]"
        if not isinstance(c, dict):
            raise FileFormatError(path, where, "expected a mapping with start, intensity, track, unit")
        unit = unit_from_doc(c.get("unit"), f"{path}: {where}.unit")
        start = _file_number(c.get("start", 0.0), path, where + ".start")
        intensity = _file_number(c.get("intensity", 1.0), path, where + ".intensity")
        hold = _file_number(c.get("hold", 0.0), path, where + ".hold")
        track = c.get("track", 0)
        if start < 0 or intensity <= 0 or hold < 0 or isinstance(track, bool) or not isinstance(track, int) \
                or track < 0:
            raise FileFormatError(path, where, "start and hold must be >= 0, intensity > 0 and track a whole "
                                  "number >= 0")
        if start + unit.duration + hold > MAX_TIME or track > 1000:
            raise FileFormatError(path, where, f"a clip must end within {MAX_TIME:g} s and sit on a track "
                                  "up to 1000")
        placed.append(Clip(0, unit, start, intensity, track, hold))  # the document numbers its clips
    return Document.restore(face, face_path, name=str(name), pose=state, keys=read_keys, clips=placed,
                            profile=profile)


def _file_number(x: Any, path: object, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
        raise FileFormatError(path, where, f"{x!r} is not a finite number")
    return float(x)


__all__ = ["DEFAULT_FPS", "STUDIO_SCHEMA", "document_from_doc", "document_motion", "document_to_doc",
           "from_unit", "load_studio", "sample_times", "save_document", "to_unit"]
