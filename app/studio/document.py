"""The studio's one document and the named commands that change it, with undo and redo.

The document is everything an animator saves: the current pose (39 controls), the keys of each animated
control (each key carries the interpolation of the segment that starts at it: ``linear`` or ``muscle``),
the muscle velocity profile used by ``muscle`` segments, the clips of saved units placed on tracks, the
face it is made for, a name, and where it lives on disk.

Nothing outside this module assigns to a document field. Every change is a small named command
(``"controls.set"``, ``"key.add"``, ``"key.delete"``, ``"key.move"``, ``"key.set"``, ``"clip.add"``, ...)
built by :meth:`Document.run` and applied by :class:`History`, which keeps the undo and redo stacks. A
command stores its before and after values, so ``revert`` restores the exact previous state. Menus,
shortcuts, panels, teach mode and tests all go through :meth:`Document.run`.

One gesture is one undo step: the panels open a gesture when a widget is activated and close it when it is
deactivated (``History.begin`` / ``History.end`` or ``with doc.history.gesture(label)``); every command
issued in between lands in one undo entry, and consecutive commands of the same kind on the same targets
merge so a long drag does not pile up thousands of commands.

Pure Python and numpy: no GL, no GUI. Shapes: a face state is ``(39,) float64``.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import facecore as fc
from facecore.errors import FileFormatError, MienError
from facecore.motion import MuscleProfile, interpolate
from facecore.yamlio import atomic_write_text, dump_yaml, load_document

F64 = NDArray[np.float64]

STUDIO_SCHEMA = "mien/studio@1"
INTERPOLATIONS: tuple[str, ...] = ("linear", "muscle")
# Two keys of one control closer than this (seconds) are the same key: keying at the current time again
# replaces the key instead of adding a second one a rounding error away.
KEY_EPS = 1e-6
# Sample rate used when the document is flattened into a unit and some segment is not linear.
DEFAULT_FPS = 30.0


class DocumentError(MienError):
    """A command that cannot apply: an unknown control, a key that does not exist, a bad value."""


# ------------------------------------------------------------------------------------------- data types


@dataclass(frozen=True)
class Key:
    """One key of one control: time (s), value (control units) and the interpolation of the segment
    that starts at this key (``linear``: SPEC.md eq. 2 / eq. 5; ``muscle``: the eq. 1 velocity profile)."""

    t: float
    value: float
    interp: str = "linear"


@dataclass(frozen=True, eq=False)
class Clip:
    """A saved unit placed on the timeline: it plays from ``start`` (s) on ``track``, scaled by
    ``intensity`` (MUL, SPEC.md section 4); clips are summed and clamped (ADD).

    ``unit`` is a facecore motion unit (``times`` (n,), ``values`` (n, 39), ``sample(t)``, ``name``); the
    document never mutates it, so clips can share one.
    """

    uid: int
    unit: Any
    start: float = 0.0
    intensity: float = 1.0
    track: int = 0
    hold: float = 0.0

    @property
    def name(self) -> str:
        return str(getattr(self.unit, "name", "unit"))

    @property
    def duration(self) -> float:
        times = np.asarray(self.unit.times, dtype=np.float64)
        return float(times[-1] - times[0]) if len(times) else 0.0

    @property
    def end(self) -> float:
        return self.start + self.duration + self.hold

    def to_compose(self) -> Any:
        """The :class:`facecore.compose.Clip` that evaluates it (the Motion issue's timeline rules)."""
        from facecore.compose import Clip as ComposeClip

        return ComposeClip(self.unit, start=self.start, intensity=self.intensity, track=self.track,
                           hold=self.hold)

    def key(self) -> tuple[Any, ...]:
        """What makes two clips equal: placement plus the unit's samples (not the unit object)."""
        times = np.asarray(self.unit.times, dtype=np.float64)
        values = np.asarray(self.unit.values, dtype=np.float64)
        return (self.uid, self.name, self.start, self.intensity, self.track, self.hold, times.tobytes(),
                values.tobytes(), tuple(getattr(self.unit, "interpolation", ())))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Clip) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())


# ------------------------------------------------------------------------------------ key interpolation


def evaluate_keys(keys: Sequence[Key], t: F64 | float, profile: MuscleProfile) -> F64:
    """Value of one control's key curve at times ``t`` (scalar or (m,)): the first value before the first
    key, the last after the last, each segment linear or eased by the muscle profile.

    Uses :func:`facecore.motion.interpolate` (relaxation toward rest mirrors the contraction ease), so the
    studio plays a segment exactly as a saved unit with the same keys does.
    """
    ts = np.asarray(t, dtype=np.float64)
    if not keys:
        return np.zeros_like(ts)
    kt = np.array([k.t for k in keys])
    kv = np.array([[k.value] for k in keys])
    out = interpolate(kt, kv, [k.interp for k in keys[:-1]], ts.ravel(), profile)
    result: F64 = np.asarray(out, dtype=np.float64)[..., 0].reshape(ts.shape)
    return result


# --------------------------------------------------------------------------------------------- commands


class Command:
    """A small named change with ``apply`` and ``revert``; both leave the document exactly as it was
    before the other ran."""

    name: str = "command"

    def apply(self, doc: Document) -> None:
        raise NotImplementedError

    def revert(self, doc: Document) -> None:
        raise NotImplementedError

    def merge(self, other: Command) -> bool:
        """Fold ``other`` (issued right after this one, in the same gesture) into this command."""
        return False

    def is_noop(self) -> bool:
        return False


@dataclass
class SetControls(Command):
    """``controls.set``: the pose's values at ``indices`` go from ``before`` to ``after``."""

    indices: tuple[int, ...]
    before: F64
    after: F64
    name: str = "controls.set"

    def apply(self, doc: Document) -> None:
        doc._pose[list(self.indices)] = self.after
        doc._touch()

    def revert(self, doc: Document) -> None:
        doc._pose[list(self.indices)] = self.before
        doc._touch()

    def merge(self, other: Command) -> bool:
        if isinstance(other, SetControls) and other.name == self.name and other.indices == self.indices:
            self.after = other.after.copy()
            return True
        return False

    def is_noop(self) -> bool:
        return bool(np.array_equal(self.before, self.after))


@dataclass
class EditKeys(Command):
    """``key.*``: the key lists of some controls go from ``before`` to ``after`` (empty = no keys)."""

    before: dict[str, tuple[Key, ...]]
    after: dict[str, tuple[Key, ...]]
    name: str = "key.edit"

    def apply(self, doc: Document) -> None:
        doc._set_keys(self.after)

    def revert(self, doc: Document) -> None:
        doc._set_keys(self.before)

    def merge(self, other: Command) -> bool:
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
class EditClips(Command):
    """``clip.*``: the clip list goes from ``before`` to ``after``."""

    before: tuple[Clip, ...]
    after: tuple[Clip, ...]
    name: str = "clip.edit"

    def apply(self, doc: Document) -> None:
        doc._clips = self.after
        doc._touch()

    def revert(self, doc: Document) -> None:
        doc._clips = self.before
        doc._touch()

    def merge(self, other: Command) -> bool:
        if isinstance(other, EditClips) and other.name == self.name and other.before == self.after:
            self.after = other.after
            return True
        return False

    def is_noop(self) -> bool:
        return self.before == self.after


@dataclass
class SetField(Command):
    """``profile.set``, ``doc.rename``, ``face.set``: one plain field goes from ``before`` to ``after``."""

    field_name: str
    before: Any
    after: Any
    name: str = "field.set"

    def apply(self, doc: Document) -> None:
        setattr(doc, "_" + self.field_name, self.after)
        doc._touch()

    def revert(self, doc: Document) -> None:
        setattr(doc, "_" + self.field_name, self.before)
        doc._touch()

    def merge(self, other: Command) -> bool:
        if isinstance(other, SetField) and other.name == self.name and other.field_name == self.field_name:
            self.after = other.after
            return True
        return False

    def is_noop(self) -> bool:
        return bool(self.before is self.after or self.before == self.after)


@dataclass
class Entry:
    """One undo step: the commands of one gesture, applied in order, reverted in reverse."""

    label: str
    commands: list[Command]
    serial: int


class History:
    """The undo and redo stacks of one document, and gesture grouping.

    ``serial`` numbers every entry; the document is clean when the entry on top of the undo stack is the
    one that was on top when it was last saved (so undoing back to the saved state is clean again).
    """

    def __init__(self, doc: Document, limit: int = 500) -> None:
        self._doc = doc
        self.undo_stack: list[Entry] = []
        self.redo_stack: list[Entry] = []
        self.limit = limit
        self._serial = 0
        self._clean_serial = 0
        self._gesture: Entry | None = None
        self._gesture_pushed = False
        self._depth = 0

    # 1. Running commands.
    def push(self, cmd: Command) -> Command | None:
        """Apply ``cmd`` and record it; a no-op command is dropped (returns None)."""
        if cmd.is_noop():
            return None
        cmd.apply(self._doc)
        self.redo_stack.clear()
        if self._gesture is not None:
            if not self._gesture.commands or not self._gesture.commands[-1].merge(cmd):
                self._gesture.commands.append(cmd)
            if not self._gesture_pushed:
                # The entry goes on the stack with its first real change, so an empty gesture (a click
                # that changed nothing) leaves no undo step behind.
                self._push_entry(self._gesture)
                self._gesture_pushed = True
        else:
            self._serial += 1
            self._push_entry(Entry(cmd.name, [cmd], self._serial))
        return cmd

    def _push_entry(self, entry: Entry) -> None:
        self.undo_stack.append(entry)
        if len(self.undo_stack) > self.limit:
            del self.undo_stack[0]

    # 2. Gestures: everything between begin and end is one undo step.
    def begin(self, label: str) -> None:
        if self._depth == 0:
            self._serial += 1
            self._gesture = Entry(label, [], self._serial)
            self._gesture_pushed = False
        self._depth += 1

    def end(self) -> None:
        if self._depth == 0:
            return
        self._depth -= 1
        if self._depth == 0:
            self._gesture = None

    @property
    def in_gesture(self) -> bool:
        return self._depth > 0

    @contextlib.contextmanager
    def gesture(self, label: str) -> Iterator[None]:
        self.begin(label)
        try:
            yield
        finally:
            self.end()

    # 3. Undo and redo.
    def can_undo(self) -> bool:
        return bool(self.undo_stack)

    def can_redo(self) -> bool:
        return bool(self.redo_stack)

    def undo(self) -> str | None:
        """Revert the last step; returns its label (None when there is nothing to undo)."""
        self._close_gesture()
        if not self.undo_stack:
            return None
        entry = self.undo_stack.pop()
        for cmd in reversed(entry.commands):
            cmd.revert(self._doc)
        self.redo_stack.append(entry)
        return entry.label

    def redo(self) -> str | None:
        self._close_gesture()
        if not self.redo_stack:
            return None
        entry = self.redo_stack.pop()
        for cmd in entry.commands:
            cmd.apply(self._doc)
        self.undo_stack.append(entry)
        return entry.label

    def _close_gesture(self) -> None:
        self._depth = 0
        self._gesture = None

    def clear(self) -> None:
        self.undo_stack.clear()
        self.redo_stack.clear()
        self._close_gesture()
        self.mark_clean()

    # 4. Dirty tracking.
    def _top(self) -> int:
        return self.undo_stack[-1].serial if self.undo_stack else 0

    def mark_clean(self) -> None:
        self._clean_serial = self._top()

    @property
    def dirty(self) -> bool:
        return self._top() != self._clean_serial

    def undo_label(self) -> str | None:
        return self.undo_stack[-1].label if self.undo_stack else None

    def redo_label(self) -> str | None:
        return self.redo_stack[-1].label if self.redo_stack else None


# --------------------------------------------------------------------------------------------- document


class Document:
    """The studio's document. Read its fields through the properties; change them with :meth:`run`.

    Attributes (read-only views)
    ----------------------------
    pose : (39,) float64, the current value of every control (what the sliders show). For an animated
        control it is the key curve at the current time until the animator edits it; :meth:`sync_to_time`
        puts it back on the curve.
    keys : control name -> keys sorted by time (only animated controls appear)
    clips : placed units, evaluated by summing and clamping
    profile : the muscle velocity profile of ``muscle`` segments
    face_path : the face file the document is made for (None: the built-in head)
    face : the loaded face (not saved; the app loads it from ``face_path``)
    name, path, revision (bumped on every change), dirty (unsaved changes)
    """

    def __init__(self, face: Any = None, face_path: str | None = None, name: str = "untitled") -> None:
        self._pose: F64 = fc.zeros()
        self._keys: dict[str, tuple[Key, ...]] = {}
        self._clips: tuple[Clip, ...] = ()
        self._profile = MuscleProfile()
        self._face_path = face_path
        self._face = face
        self._name = name
        self.path: Path | None = None
        self.revision = 0
        self._next_uid = 1
        self.history = History(self)
        self._timeline_cache: tuple[tuple[Clip, ...], Any] | None = None
        self._clips_at_cache: tuple[tuple[Clip, ...], float, F64] | None = None

    # 1. Read access.
    @property
    def pose(self) -> F64:
        view = self._pose.view()
        view.setflags(write=False)
        return view

    @property
    def keys(self) -> Mapping[str, tuple[Key, ...]]:
        return dict(self._keys)

    @property
    def clips(self) -> tuple[Clip, ...]:
        return self._clips

    @property
    def profile(self) -> MuscleProfile:
        return self._profile

    @property
    def face_path(self) -> str | None:
        return self._face_path

    @property
    def face(self) -> Any:
        return self._face

    @property
    def name(self) -> str:
        return self._name

    @property
    def dirty(self) -> bool:
        return self.history.dirty

    def value(self, control: str) -> float:
        return float(self._pose[fc.INDEX[control]])

    def keys_of(self, control: str) -> tuple[Key, ...]:
        return self._keys.get(control, ())

    def animated(self) -> list[str]:
        """Names of the controls with keys, in control order."""
        return [n for n in fc.NAMES if n in self._keys]

    def clip(self, uid: int) -> Clip:
        for c in self._clips:
            if c.uid == uid:
                return c
        raise DocumentError(f"no clip {uid}")

    @property
    def duration(self) -> float:
        """End of the last key or clip (s); at least 1 s so an empty document has a timeline to scrub."""
        end = 1.0
        for ks in self._keys.values():
            end = max(end, ks[-1].t)
        for c in self._clips:
            end = max(end, c.end)
        return end

    def snapshot(self) -> dict[str, Any]:
        """Everything that is saved, as plain comparable values: equal snapshots are equal documents."""
        return {
            "pose": tuple(float(x) for x in self._pose),
            "keys": {k: self._keys[k] for k in sorted(self._keys)},
            "clips": tuple(c.key() for c in self._clips),
            "profile": self._profile,
            "face_path": self._face_path,
            "name": self._name,
        }

    # 2. Evaluation.
    def base_at(self, t: float) -> F64:
        """The keyed layer at time t (39,): key curves for animated controls, the pose for the others."""
        r = self._pose.copy()
        for name, ks in self._keys.items():
            r[fc.INDEX[name]] = float(evaluate_keys(ks, t, self._profile))
        return r

    def timeline(self) -> Any:
        """The clips as a :class:`facecore.compose.Timeline` (summed, clamped). Made once per set of clips
        (the tuple is replaced, never changed in place, and clips are frozen)."""
        from facecore.compose import Timeline

        cached = self._timeline_cache
        if cached is None or cached[0] is not self._clips:
            cached = (self._clips, Timeline([c.to_compose() for c in self._clips]))
            self._timeline_cache = cached
        return cached[1]

    def clips_at(self, t: float) -> F64:
        """The clips' contribution at t (39,): the active clips scaled by their intensities, summed and
        clamped (``facecore.compose.Timeline.evaluate``); zeros without clips. The last answer is kept:
        every panel asks for the same instant several times a frame, and an idle playhead for the same
        one frame after frame."""
        if not self._clips:
            return fc.zeros()
        last = self._clips_at_cache
        if last is not None and last[0] is self._clips and last[1] == t:
            return last[2].copy()
        out: F64 = np.asarray(self.timeline().evaluate(t), dtype=np.float64)
        self._clips_at_cache = (self._clips, float(t), out.copy())
        return out

    def evaluate(self, t: float) -> F64:
        """The face state at time t (39,): keyed layer plus clips, clamped to each control's range."""
        return fc.clamp(self.base_at(t) + self.clips_at(t))

    def shown(self, t: float) -> F64:
        """What the viewport shows at time t: the pose (with its live edits) plus the clips, clamped."""
        if not self._clips:
            return fc.clamp(self._pose)
        return fc.clamp(self._pose + self.clips_at(t))

    def curve(self, control: str, ts: F64) -> F64:
        """The keyed layer of one control at times ``ts`` (n,), for plotting."""
        ks = self._keys.get(control)
        if not ks:
            return np.full(np.shape(ts), self.value(control))
        return evaluate_keys(ks, ts, self._profile)

    def sync_to_time(self, t: float) -> bool:
        """Put every animated control of the pose back on its key curve at t (scrubbing and playback).

        Not an undoable edit (the keys do not change, and a scrub is not a change to the file); it bumps
        the revision when a value moves. Returns whether anything moved.
        """
        if not self._keys:
            return False
        new = self.base_at(t)
        if np.array_equal(new, self._pose):
            return False
        self._pose = new
        self._touch()
        return True

    # 3. Commands.
    def run(self, name: str, /, **kwargs: Any) -> Command | None:
        """Build the named command from the current state and apply it through the history.

        Returns the command, or None when it changed nothing. Raises :class:`DocumentError` for a command
        that cannot apply (unknown control, missing key, bad value).
        """
        builder = COMMANDS.get(name)
        if builder is None:
            raise DocumentError(f"unknown command {name!r}")
        cmd = builder(self, **kwargs)
        if cmd is None:
            return None
        cmd.name = name
        return self.history.push(cmd)

    def undo(self) -> str | None:
        return self.history.undo()

    def redo(self) -> str | None:
        return self.history.redo()

    # 4. Internals used by the commands only.
    def _touch(self) -> None:
        self.revision += 1

    def _set_keys(self, keys: Mapping[str, tuple[Key, ...]]) -> None:
        for name, ks in keys.items():
            if ks:
                self._keys[name] = ks
            else:
                self._keys.pop(name, None)
        self._touch()

    def _new_uid(self) -> int:
        uid = self._next_uid
        self._next_uid += 1
        return uid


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


def _controls_set(doc: Document, values: Mapping[str | int, float]) -> Command | None:
    """``values``: control name or index -> new value (clamped to the control's range)."""
    if not values:
        return None
    idx = tuple(_control_index(c) for c in values)
    if len(set(idx)) != len(idx):
        raise DocumentError("controls.set names a control twice")
    after = np.array([_finite(v, f"controls.set {fc.NAMES[i]}") for i, v in zip(idx, values.values(),
                                                                                   strict=True)])
    after = np.clip(after, fc.LO[list(idx)], fc.HI[list(idx)])
    return SetControls(idx, doc._pose[list(idx)].copy(), after)


def _controls_reset(doc: Document, names: Iterable[str] | None = None) -> Command | None:
    """Back to rest (0) for ``names`` (default: every control)."""
    chosen = list(fc.NAMES) if names is None else list(names)
    return _controls_set(doc, {n: 0.0 for n in chosen})


def _with_key(keys: tuple[Key, ...], key: Key) -> tuple[Key, ...]:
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
             interp: str | None = None) -> Command | None:
    """Key ``controls`` at time ``t`` with their pose values (or ``values``). A key already at t is
    replaced; a new key takes the interpolation of the key before it (default linear)."""
    t = _finite(t, "key.add time")
    if t < 0.0:
        raise DocumentError(f"key.add: time {t:g} s is before 0")
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for c in controls:
        i = _control_index(c)
        name = fc.NAMES[i]
        v = doc._pose[i] if values is None or name not in values else values[name]
        v = float(np.clip(_finite(v, f"key.add {name}"), fc.LO[i], fc.HI[i]))
        old = doc._keys.get(name, ())
        mode = interp
        if mode is None:
            prior = [k for k in old if k.t < t - KEY_EPS]
            same = [k for k in old if abs(k.t - t) <= KEY_EPS]
            mode = same[0].interp if same else (prior[-1].interp if prior else "linear")
        before[name] = old
        after[name] = _with_key(old, Key(t, v, _check_interp(mode)))
    return EditKeys(before, after) if before else None


KeyRef = tuple[str, float]  # (control name, key time)


def _group_refs(refs: Iterable[KeyRef]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for control, t in refs:
        name = fc.NAMES[_control_index(control)]
        out.setdefault(name, []).append(float(t))
    return out


def _key_delete(doc: Document, refs: Iterable[KeyRef]) -> Command | None:
    """Delete the keys ``[(control, t), ...]``; a control left with no keys keeps its current value."""
    before: dict[str, tuple[Key, ...]] = {}
    after: dict[str, tuple[Key, ...]] = {}
    for name, times in _group_refs(refs).items():
        old = doc._keys.get(name, ())
        drop = {_find_key(old, t, name) for t in times}
        before[name] = old
        after[name] = tuple(k for i, k in enumerate(old) if i not in drop)
    return EditKeys(before, after) if before else None


def _key_move(doc: Document, refs: Iterable[KeyRef], dt: float = 0.0, dvalue: float = 0.0) -> Command | None:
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
        old = doc._keys.get(name, ())
        moving = {_find_key(old, t, name) for t in times}
        moved = [Key(old[j].t + dt, float(np.clip(old[j].value + dvalue, fc.LO[i], fc.HI[i])), old[j].interp)
                 for j in sorted(moving)]
        stay = [k for j, k in enumerate(old) if j not in moving
                and all(abs(k.t - m.t) > KEY_EPS for m in moved)]
        before[name] = old
        after[name] = tuple(sorted(stay + moved, key=lambda k: k.t))
    return EditKeys(before, after)


def _key_set(doc: Document, refs: Iterable[KeyRef], value: float | None = None, interp: str | None = None,
             t: float | None = None) -> Command | None:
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
        old = doc._keys.get(name, ())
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
            new = list(_with_key(tuple(rest), moved))
        before[name] = old
        after[name] = tuple(new)
    return EditKeys(before, after) if before else None


def _keys_replace(doc: Document, keys: Mapping[str, Sequence[Key]]) -> Command | None:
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
            merged = _with_key(merged, k)
        before[name] = doc._keys.get(name, ())
        after[name] = merged
    return EditKeys(before, after) if before else None


def _clip_add(doc: Document, unit: Any, start: float = 0.0, intensity: float = 1.0, track: int = 0
              ) -> Command | None:
    """Place ``unit`` at ``start`` seconds on ``track`` with ``intensity`` (> 0)."""
    for attr in ("times", "values", "sample"):
        if not hasattr(unit, attr):
            raise DocumentError(f"clip.add: {type(unit).__name__} is not a motion unit (no {attr})")
    clip = Clip(doc._new_uid(), unit, max(0.0, _finite(start, "clip start")),
                _check_intensity(intensity), _check_track(track))
    return EditClips(doc._clips, doc._clips + (clip,))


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


def _clip_delete(doc: Document, uids: Iterable[int]) -> Command | None:
    drop = set(uids)
    for u in drop:
        doc.clip(u)
    return EditClips(doc._clips, tuple(c for c in doc._clips if c.uid not in drop)) if drop else None


def _clip_set(doc: Document, uid: int, start: float | None = None, intensity: float | None = None,
              track: int | None = None, hold: float | None = None) -> Command | None:
    """Move a clip (``start``, ``track``), change its ``intensity`` or how long it holds its end state."""
    old = doc.clip(uid)
    new = replace(old,
                  start=old.start if start is None else max(0.0, _finite(start, "clip start")),
                  intensity=old.intensity if intensity is None else _check_intensity(intensity),
                  track=old.track if track is None else _check_track(track),
                  hold=old.hold if hold is None else max(0.0, _finite(hold, "clip hold")))
    return EditClips(doc._clips, tuple(new if c.uid == uid else c for c in doc._clips))


def _profile_set(doc: Document, epsilon: float | None = None, sigma1: float | None = None,
                 sigma2: float | None = None) -> Command | None:
    """Change the eq. 1 parameters of every ``muscle`` segment (epsilon in (0, 1), sigmas in (0, 10])."""
    p = doc._profile
    try:
        new = MuscleProfile(
            p.epsilon if epsilon is None else _finite(epsilon, "profile epsilon"),
            p.sigma1 if sigma1 is None else _finite(sigma1, "profile sigma1"),
            p.sigma2 if sigma2 is None else _finite(sigma2, "profile sigma2"),
        )
    except MienError as e:
        raise DocumentError(str(e)) from None
    return SetField("profile", p, new)


def _doc_rename(doc: Document, name: str) -> Command | None:
    name = str(name).strip()
    if not name:
        raise DocumentError("a document needs a name")
    return SetField("name", doc._name, name)


def _face_set(doc: Document, face: Any, face_path: str | None) -> Command | None:
    """Switch the document to another face (the face object and where it was loaded from)."""
    return SetFace(doc._face_path, doc._face, face_path, face)


@dataclass
class SetFace(Command):
    before_path: str | None
    before_face: Any
    after_path: str | None
    after_face: Any
    name: str = "face.set"

    def apply(self, doc: Document) -> None:
        doc._face_path, doc._face = self.after_path, self.after_face
        doc._touch()

    def revert(self, doc: Document) -> None:
        doc._face_path, doc._face = self.before_path, self.before_face
        doc._touch()

    def is_noop(self) -> bool:
        return self.before_path == self.after_path and self.before_face is self.after_face


COMMANDS: dict[str, Callable[..., Command | None]] = {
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
}


# ------------------------------------------------------------------------------------- units and files


def sample_times(doc: Document, fps: float = DEFAULT_FPS) -> F64:
    """Times at which the document is sampled to become a unit: the union of its key times when every
    segment is linear and there are no clips (exact), else equal steps of 1/fps over [0, duration]."""
    exact = not doc._clips and all(k.interp == "linear" for ks in doc._keys.values() for k in ks[:-1])
    if exact:
        ts = sorted({k.t for ks in doc._keys.values() for k in ks} | {0.0})
        return np.array(ts, dtype=np.float64)
    n = max(2, int(math.ceil(doc.duration * fps - 1e-9)) + 1)
    out: F64 = np.linspace(0.0, doc.duration, n)
    return out


def document_motion(doc: Document, fps: float = DEFAULT_FPS) -> tuple[F64, F64]:
    """The document flattened: times (n,) and face states (n, 39), keys plus clips, clamped."""
    ts = sample_times(doc, fps)
    values = np.stack([doc.evaluate(float(t)) for t in ts])
    return ts, values


def to_unit(doc: Document, name: str | None = None, fps: float = DEFAULT_FPS) -> Any:
    """The current motion as a facecore motion unit (``facecore.Unit``), for the library and export."""
    from facecore.units import Unit

    ts, values = document_motion(doc, fps)
    return Unit(name=name or doc.name, times=ts, values=values)


def from_unit(unit: Any, face: Any = None, face_path: str | None = None) -> Document:
    """A new document whose keys are the unit's frames for every control it moves (opening a unit)."""
    doc = Document(face, face_path, name=str(getattr(unit, "name", "unit")))
    prof = getattr(unit, "profile", None)
    if isinstance(prof, MuscleProfile):
        doc._profile = prof
    times = np.asarray(unit.times, dtype=np.float64)
    values = np.asarray(unit.values, dtype=np.float64)
    t0 = float(times[0]) if len(times) else 0.0
    interp = _unit_interp(unit, len(times))
    keys: dict[str, tuple[Key, ...]] = {}
    for j, name in enumerate(fc.NAMES):
        col = values[:, j]
        if not np.any(col != 0.0):
            continue
        if np.all(col == col[0]):  # a control that holds one value is a pose value, not a curve
            doc._pose[j] = col[0]
            continue
        keys[name] = tuple(Key(float(t - t0), float(v), interp[i]) for i, (t, v) in enumerate(zip(times, col,
                                                                                              strict=True)))
    doc._keys = keys
    if keys:
        doc._pose = doc.base_at(0.0)
    doc.history.clear()
    return doc


def _unit_interp(unit: Any, n: int) -> list[str]:
    mode = getattr(unit, "interpolation", "linear")
    if isinstance(mode, str):
        return [mode if mode in INTERPOLATIONS else "linear"] * n
    modes = [m if m in INTERPOLATIONS else "linear" for m in list(mode)]
    return (modes + ["linear"] * n)[:n]


def document_to_doc(doc: Document) -> dict[str, Any]:
    """The ``mien/studio@1`` mapping: stable order, only non-zero static pose values."""
    from facecore.units import unit_to_doc

    animated = set(doc._keys)
    return {
        "schema": STUDIO_SCHEMA,
        "name": doc._name,
        "face": doc._face_path,
        "pose": {n: float(v) for n, v in zip(fc.NAMES, doc._pose, strict=True) if v != 0.0 and n not in animated},
        "profile": {"epsilon": doc._profile.epsilon, "sigma1": doc._profile.sigma1,
                    "sigma2": doc._profile.sigma2},
        "keys": {n: [[k.t, k.value, k.interp] for k in doc._keys[n]] for n in fc.NAMES if n in doc._keys},
        "clips": [{"start": c.start, "intensity": c.intensity, "track": c.track, "hold": c.hold,
                   "unit": unit_to_doc(c.unit)} for c in doc._clips],
    }


def save_document(doc: Document, path: str | os.PathLike[str]) -> None:
    """Write the document atomically (temp file, fsync, rename), then record the path and mark it clean."""
    atomic_write_text(path, dump_yaml(document_to_doc(doc)))
    doc.path = Path(path)
    doc.history.mark_clean()


def load_studio(path: str | os.PathLike[str], face: Any = None) -> Document:
    """Read a ``mien/studio@1`` file; every problem is one :class:`FileFormatError` line."""
    raw, _ = load_document(path, "studio")
    return document_from_doc(raw, path, face)


def document_from_doc(raw: Mapping[str, Any], path: object, face: Any = None) -> Document:
    from facecore.units import unit_from_doc

    face_path = raw.get("face")
    if face_path is not None and not isinstance(face_path, str):
        raise FileFormatError(path, "face", "expected a file path or null")
    name = raw.get("name", "untitled")
    doc = Document(face, face_path, name=str(name))
    pose = raw.get("pose") or {}
    if not isinstance(pose, dict):
        raise FileFormatError(path, "pose", "expected a mapping of control name to value")
    for n, v in pose.items():
        j = fc.INDEX.get(str(n))
        if j is None:
            raise FileFormatError(path, f"pose.{n}", "unknown control")
        doc._pose[j] = _file_number(v, path, f"pose.{n}")
    prof = raw.get("profile") or {}
    if not isinstance(prof, dict):
        raise FileFormatError(path, "profile", "expected a mapping with epsilon, sigma1, sigma2")
    try:
        d = MuscleProfile()
        doc._profile = MuscleProfile(*(_file_number(prof.get(f, getattr(d, f)), path, f"profile.{f}")
                                       for f in ("epsilon", "sigma1", "sigma2")))
    except MienError as e:
        raise FileFormatError(path, "profile", str(e)) from None
    keys = raw.get("keys") or {}
    if not isinstance(keys, dict):
        raise FileFormatError(path, "keys", "expected a mapping of control name to a list of [t, value, interp]")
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
            ks.append(Key(t, float(np.clip(v, fc.LO[j], fc.HI[j])), str(mode)))
        doc._keys[str(n)] = tuple(ks)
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
        placed.append(Clip(doc._new_uid(), unit, start, intensity, track, hold))
    doc._clips = tuple(placed)
    if doc._keys:
        doc._pose = doc.base_at(0.0)
    doc.history.clear()
    return doc


def _file_number(x: Any, path: object, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
        raise FileFormatError(path, where, f"{x!r} is not a finite number")
    return float(x)


__all__ = [
    "COMMANDS", "Clip", "Command", "Document", "DocumentError", "EditClips", "EditKeys", "Entry", "History",
    "INTERPOLATIONS", "KEY_EPS", "Key", "MuscleProfile", "STUDIO_SCHEMA", "SetControls", "SetField", "SetFace",
    "document_from_doc", "document_motion", "document_to_doc", "evaluate_keys", "from_unit", "load_studio",
    "sample_times", "save_document", "to_unit",
]
