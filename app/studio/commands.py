"""The document's named commands: what each one changes, and the builders that make one from a request.

A builder (``_key_add`` for ``"key.add"``, ...) checks the request against the document as it is now and
returns a command holding the before and after values, or None when there is nothing to do; it raises
:class:`~app.studio.model.DocumentError` for a request that cannot apply. :data:`COMMANDS` maps each name
to its builder; :meth:`Document.run` looks it up and pushes the command through the document's history.

Commands change the document only through its ``_set_*`` methods (apply and revert are the only callers).
Pure Python and numpy: no GL, no GUI. Shapes: a face state is ``(39,) float64``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

import facecore as fc
from facecore.errors import MienError
from facecore.motion import MuscleProfile

from .history import Command
from .model import INTERPOLATIONS, KEY_EPS, Clip, DocumentError, Key

if TYPE_CHECKING:
    from facecore.face import Face
    from facecore.motion import Motion

    from .document import Document

F64 = NDArray[np.float64]
DocCommand = Command["Document"]


# --------------------------------------------------------------------------------------------- commands


@dataclass
class SetControls(DocCommand):
    """``controls.set``: the pose's values at ``indices`` go from ``before`` to ``after``."""

    indices: tuple[int, ...]
    before: F64
    after: F64
    name: str = "controls.set"

    def apply(self, doc: Document) -> None:
        doc._set_pose(self.indices, self.after)

    def revert(self, doc: Document) -> None:
        doc._set_pose(self.indices, self.before)

    def merge(self, other: DocCommand) -> bool:
        if isinstance(other, SetControls) and other.name == self.name and other.indices == self.indices:
            self.after = other.after.copy()
            return True
        return False

    def is_noop(self) -> bool:
        return bool(np.array_equal(self.before, self.after))


@dataclass
class EditKeys(DocCommand):
    """``key.*``: the key lists of some controls go from ``before`` to ``after`` (empty = no keys)."""

    before: dict[str, tuple[Key, ...]]
    after: dict[str, tuple[Key, ...]]
    name: str = "key.edit"

    def apply(self, doc: Document) -> None:
        doc._set_keys(self.after)

    def revert(self, doc: Document) -> None:
        doc._set_keys(self.before)

    def merge(self, other: DocCommand) -> bool:
        # Only an edit that starts where this one ends can fold into it (a drag's steps do).
        if isinstance(other, EditKeys) and other.name == self.name and set(other.before) <= set(self.after) \
                and all(other.before[k] == self.after[k] for k in other.before):
            for k, v in other.after.items():
                self.after[k] = v
            return True
        return False

    def is_noop(self) -> bool:
        return self.before == self.after


@dataclass
class EditClips(DocCommand):
    """``clip.*``: the clip list goes from ``before`` to ``after``."""

    before: tuple[Clip, ...]
    after: tuple[Clip, ...]
    name: str = "clip.edit"

    def apply(self, doc: Document) -> None:
        doc._set_clips(self.after)

    def revert(self, doc: Document) -> None:
        doc._set_clips(self.before)

    def merge(self, other: DocCommand) -> bool:
        if isinstance(other, EditClips) and other.name == self.name and other.before == self.after:
            self.after = other.after
            return True
        return False

    def is_noop(self) -> bool:
        return self.before == self.after


@dataclass
class SetField(DocCommand):
    """``profile.set``, ``doc.rename``: one plain field goes from ``before`` to ``after``."""

    field_name: str
    before: Any
    after: Any
    name: str = "field.set"

    def apply(self, doc: Document) -> None:
        doc._set_field(self.field_name, self.after)

    def revert(self, doc: Document) -> None:
        doc._set_field(self.field_name, self.before)

    def merge(self, other: DocCommand) -> bool:
        if isinstance(other, SetField) and other.name == self.name and other.field_name == self.field_name:
            self.after = other.after
            return True
        return False

    def is_noop(self) -> bool:
        return bool(self.before is self.after or self.before == self.after)


@dataclass
class SetFace(DocCommand):
    """``face.set``: the face object and where it was loaded from go from ``before_*`` to ``after_*``."""

    before_path: str | None
    before_face: Face | None
    after_path: str | None
    after_face: Face | None
    name: str = "face.set"

    def apply(self, doc: Document) -> None:
        doc._set_face(self.after_face, self.after_path)

    def revert(self, doc: Document) -> None:
        doc._set_face(self.before_face, self.before_path)

    def is_noop(self) -> bool:
        return self.before_path == self.after_path and self.before_face is self.after_face


@dataclass
class SetRigPoint(DocCommand):
    """``rig.point``: feature point ``fdp`` goes from vertex ``before_vertex`` to ``after_vertex``, and with
    it the face: ``after_face`` is the mesh refitted on the moved point (the points are the face's
    ``landmarks``, so swapping the face is the whole change). The face file path stays as it is."""

    fdp: str
    before_vertex: int
    after_vertex: int
    before_face: Face
    after_face: Face
    name: str = "rig.point"

    def apply(self, doc: Document) -> None:
        doc._set_face(self.after_face, doc.face_path)

    def revert(self, doc: Document) -> None:
        doc._set_face(self.before_face, doc.face_path)

    def is_noop(self) -> bool:
        return self.before_vertex == self.after_vertex


# ----------------------------------------------------------------------------------- command builders


def _control_index(control: str | int) -> int:
    if isinstance(control, (int, np.integer)):
        if not 0 <= int(control) < fc.N_CONTROLS:
            raise DocumentError(f"control index {control} outside 0..{fc.N_CONTROLS - 1}")
        return int(control)
    i = fc.INDEX.get(control)
    if i is None:
        raise DocumentError(f"unknown control {control!r}")
    return i


def _finite(x: Any, what: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise DocumentError(f"{what}: {x!r} is not a number") from None
    if not math.isfinite(v):
        raise DocumentError(f"{what}: {x!r} is not a finite number")
    return v


def _check_interp(interp: str) -> str:
    if interp not in INTERPOLATIONS:
        raise DocumentError(f"interpolation {interp!r} is not one of {', '.join(INTERPOLATIONS)}")
    return interp


def _controls_set(doc: Document, values: Mapping[str | int, float]) -> DocCommand | None:
    """``values``: control name or index -> new value (clamped to the control's range)."""
    if not values:
        return None
    idx = tuple(_control_index(c) for c in values)
    if len(set(idx)) != len(idx):
        raise DocumentError("controls.set names a control twice")
    after = np.array([_finite(v, f"controls.set {fc.NAMES[i]}") for i, v in zip(idx, values.values(),
                                                                                   strict=True)])
    after = np.clip(after, fc.LO[list(idx)], fc.HI[list(idx)])
    return SetControls(idx, doc.pose[list(idx)].copy(), after)


def _controls_reset(doc: Document, names: Iterable[str] | None = None) -> DocCommand | None:
    """Back to rest (0) for ``names`` (default: every control)."""
    chosen = list(fc.NAMES) if names is None else list(names)
    return _controls_set(doc, {n: 0.0 for n in chosen})


def with_key(keys: tuple[Key, ...], key: Key) -> tuple[Key, ...]:
    """``keys`` with ``key`` inserted in time order, replacing a key at the same time."""
    kept = [k for k in keys if abs(k.t - key.t) > KEY_EPS]
    kept.append(key)
    return tuple(sorted(kept, key=lambda k: k.t))


def _find_key(keys: tuple[Key, ...], t: float, control: str) -> int:
    for i, k in enumerate(keys):
        if abs(k.t - t) <= KEY_EPS:
            return i
    raise DocumentError(f"{control} has no key at t = {t:g} s")


def _key_add(doc: Document, controls: Iterable[str], t: float, values: Mapping[str, float] | None = None,
             interp: str | None = None) -> DocCommand | None:
    """Key ``controls`` at time ``t`` with their pose values (or ``values``). A key already at t is
    replaced; a new key takes the interpolation of the key before it (default linear)."""
    t = _finite(t, "key.add time")
    if t < 0.0:
        raise DocumentError(f"key.add: time {t:g} s is before 0")
    pose = doc.pose
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for c in controls:
        i = _control_index(c)
        name = fc.NAMES[i]
        v = pose[i] if values is None or name not in values else values[name]
        v = float(np.clip(_finite(v, f"key.add {name}"), fc.LO[i], fc.HI[i]))
        old = doc.keys_of(name)
        mode = interp
        if mode is None:
            prior = [k for k in old if k.t < t - KEY_EPS]
            same = [k for k in old if abs(k.t - t) <= KEY_EPS]
            mode = same[0].interp if same else (prior[-1].interp if prior else "linear")
        before[name] = old
        after[name] = with_key(old, Key(t, v, _check_interp(mode)))
    return EditKeys(before, after) if before else None


KeyRef = tuple[str, float]  # (control name, key time)


def _group_refs(refs: Iterable[KeyRef]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for control, t in refs:
        name = fc.NAMES[_control_index(control)]
        out.setdefault(name, []).append(float(t))
    return out


def _key_delete(doc: Document, refs: Iterable[KeyRef]) -> DocCommand | None:
    """Delete the keys ``[(control, t), ...]``; a control left with no keys keeps its current value."""
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for name, times in _group_refs(refs).items():
        old = doc.keys_of(name)
        drop = {_find_key(old, t, name) for t in times}
        before[name] = old
        after[name] = tuple(k for i, k in enumerate(old) if i not in drop)
    return EditKeys(before, after) if before else None


def _key_move(doc: Document, refs: Iterable[KeyRef], dt: float = 0.0, dvalue: float = 0.0) -> DocCommand | None:
    """Move the keys ``[(control, t), ...]`` by ``dt`` seconds (and ``dvalue`` in value, clamped).

    Times stay >= 0 (the whole selection stops at 0 together, so keys keep their spacing). A moved key
    that lands on an unmoved key of the same control replaces it.
    """
    dt = _finite(dt, "key.move dt")
    dvalue = _finite(dvalue, "key.move dvalue")
    groups = _group_refs(refs)
    if not groups:
        return None
    earliest = min(min(ts) for ts in groups.values())
    dt = max(dt, -earliest)
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for name, times in groups.items():
        i = fc.INDEX[name]
        old = doc.keys_of(name)
        moving = {_find_key(old, t, name) for t in times}
        moved = [Key(old[j].t + dt, float(np.clip(old[j].value + dvalue, fc.LO[i], fc.HI[i])), old[j].interp)
                 for j in sorted(moving)]
        stay = [k for j, k in enumerate(old) if j not in moving
                and all(abs(k.t - m.t) > KEY_EPS for m in moved)]
        before[name] = old
        after[name] = tuple(sorted(stay + moved, key=lambda k: k.t))
    return EditKeys(before, after)


def _key_set(doc: Document, refs: Iterable[KeyRef], value: float | None = None, interp: str | None = None,
             t: float | None = None) -> DocCommand | None:
    """Set the value and/or interpolation of the keys ``refs`` (and, for a single key, its time ``t``)."""
    groups = _group_refs(refs)
    if t is not None and sum(len(v) for v in groups.values()) != 1:
        raise DocumentError("key.set: a new time needs exactly one key")
    if interp is not None:
        _check_interp(interp)
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for name, times in groups.items():
        i = fc.INDEX[name]
        old = doc.keys_of(name)
        new = list(old)
        for kt in times:
            j = _find_key(old, kt, name)
            k = new[j]
            if value is not None:
                k = replace(k, value=float(np.clip(_finite(value, f"key.set {name}"), fc.LO[i], fc.HI[i])))
            if interp is not None:
                k = replace(k, interp=interp)
            new[j] = k
        if t is not None:
            j = _find_key(old, times[0], name)
            nt = max(0.0, _finite(t, "key.set time"))
            moved = replace(new[j], t=nt)
            rest = [k for m, k in enumerate(new) if m != j]
            new = list(with_key(tuple(rest), moved))
        before[name] = old
        after[name] = tuple(new)
    return EditKeys(before, after) if before else None


def _keys_replace(doc: Document, keys: Mapping[str, Sequence[Key]]) -> DocCommand | None:
    """Replace the whole key list of each named control (``[]`` removes its animation)."""
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for c, ks in keys.items():
        name = fc.NAMES[_control_index(c)]
        i = fc.INDEX[name]
        clean = []
        for k in ks:
            kt = _finite(k.t, f"keys.replace {name} time")
            if kt < 0:
                raise DocumentError(f"keys.replace {name}: time {kt:g} s is before 0")
            v = float(np.clip(_finite(k.value, f"keys.replace {name}"), fc.LO[i], fc.HI[i]))
            clean.append(Key(kt, v, _check_interp(k.interp)))
        merged: tuple[Key, ...] = ()
        for k in clean:
            merged = with_key(merged, k)
        before[name] = doc.keys_of(name)
        after[name] = merged
    return EditKeys(before, after) if before else None


def _clip_add(doc: Document, unit: Motion, start: float = 0.0, intensity: float = 1.0, track: int = 0
              ) -> DocCommand | None:
    """Place ``unit`` at ``start`` seconds on ``track`` with ``intensity`` (> 0)."""
    for attr in ("times", "values", "sample"):
        if not hasattr(unit, attr):
            raise DocumentError(f"clip.add: {type(unit).__name__} is not a motion unit (no {attr})")
    clip = Clip(doc._new_uid(), unit, max(0.0, _finite(start, "clip start")),
                _check_intensity(intensity), _check_track(track))
    return EditClips(doc.clips, doc.clips + (clip,))


def _check_intensity(x: Any) -> float:
    v = _finite(x, "clip intensity")
    if v <= 0.0:
        raise DocumentError(f"clip intensity must be > 0 (MUL, SPEC.md section 4), got {v:g}")
    return v


def _check_track(x: Any) -> int:
    try:
        v = int(x)
    except (TypeError, ValueError):
        raise DocumentError(f"clip track {x!r} is not a whole number") from None
    if v < 0:
        raise DocumentError(f"clip track must be >= 0, got {v}")
    return v


def _clip_delete(doc: Document, uids: Iterable[int]) -> DocCommand | None:
    drop = set(uids)
    for u in drop:
        doc.clip(u)
    return EditClips(doc.clips, tuple(c for c in doc.clips if c.uid not in drop)) if drop else None


def _clip_set(doc: Document, uid: int, start: float | None = None, intensity: float | None = None,
              track: int | None = None, hold: float | None = None) -> DocCommand | None:
    """Move a clip (``start``, ``track``), change its ``intensity`` or how long it holds its end state."""
    old = doc.clip(uid)
    new = replace(old,
                  start=old.start if start is None else max(0.0, _finite(start, "clip start")),
                  intensity=old.intensity if intensity is None else _check_intensity(intensity),
                  track=old.track if track is None else _check_track(track),
                  hold=old.hold if hold is None else max(0.0, _finite(hold, "clip hold")))
    return EditClips(doc.clips, tuple(new if c.uid == uid else c for c in doc.clips))


def _profile_set(doc: Document, epsilon: float | None = None, sigma1: float | None = None,
                 sigma2: float | None = None) -> DocCommand | None:
    """Change the eq. 1 parameters of every ``muscle`` segment (epsilon in [0.01, 0.99], sigmas in
    [0.01, 10]: the range facecore.motion.MuscleProfile accepts)."""
    p = doc.profile
    try:
        new = MuscleProfile(
            p.epsilon if epsilon is None else _finite(epsilon, "profile epsilon"),
            p.sigma1 if sigma1 is None else _finite(sigma1, "profile sigma1"),
            p.sigma2 if sigma2 is None else _finite(sigma2, "profile sigma2"),
        )
    except MienError as e:
        raise DocumentError(str(e)) from None
    return SetField("profile", p, new)


def _doc_rename(doc: Document, name: str) -> DocCommand | None:
    name = str(name).strip()
    if not name:
        raise DocumentError("a document needs a name")
    return SetField("name", doc.name, name)


def _face_set(doc: Document, face: Face | None, face_path: str | None) -> DocCommand | None:
    """Switch the document to another face (the face object and where it was loaded from)."""
    return SetFace(doc.face_path, doc.face, face_path, face)


def _rig_point(doc: Document, fdp: str, vertex: int, refit: Callable[[dict[str, int]], Face]
               ) -> DocCommand | None:
    """Move feature point ``fdp`` of the document's face to mesh vertex ``vertex``; ``refit`` rigs the mesh
    on the new points (FDP -> vertex) and returns the fresh face (Rig mode's session does: it has the mesh
    file's own positions). A point the template cannot fit is a :class:`DocumentError`, nothing changes."""
    face = doc.face
    if face is None:
        raise DocumentError("rig.point: the document has no face")
    if fdp not in face.landmarks:
        raise DocumentError(f"rig.point: the face has no feature point {fdp}")
    v = int(vertex)
    if not 0 <= v < face.n_vertices:
        raise DocumentError(f"rig.point {fdp}: vertex {v} outside 0..{face.n_vertices - 1}")
    before = int(face.landmarks[fdp])
    if v == before:
        return None
    try:
        fresh = refit({**face.landmarks, fdp: v})
    except MienError as e:
        raise DocumentError(f"rig.point {fdp}: {e}") from None
    return SetRigPoint(fdp, before, v, face, fresh)


COMMANDS: dict[str, Callable[..., DocCommand | None]] = {
    "controls.set": _controls_set,
    "controls.reset": _controls_reset,
    "key.add": _key_add,
    "key.delete": _key_delete,
    "key.move": _key_move,
    "key.set": _key_set,
    "keys.replace": _keys_replace,
    "clip.add": _clip_add,
    "clip.delete": _clip_delete,
    "clip.set": _clip_set,
    "profile.set": _profile_set,
    "doc.rename": _doc_rename,
    "face.set": _face_set,
    "rig.point": _rig_point,
}

__all__ = ["COMMANDS", "DocCommand", "EditClips", "EditKeys", "KeyRef", "SetControls", "SetFace", "SetField",
           "SetRigPoint", "with_key"]
