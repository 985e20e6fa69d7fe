"""The studio's one document: what an animator saves, read through properties, changed by named commands.

The document is the current pose (39 controls), the keys of each animated control (each key carries the
interpolation of the segment that starts at it: ``linear`` or ``muscle``), the muscle velocity profile used
by ``muscle`` segments, the clips of saved units placed on tracks, the face it is made for, a name, and
where it lives on disk.

Every change is a small named command (``"controls.set"``, ``"key.add"``, ``"clip.add"``, ...: see
:mod:`app.studio.commands`) built by :meth:`Document.run` and applied by the document's
:class:`~app.studio.history.History`, which keeps the undo and redo stacks and groups a gesture into one
step. Menus, shortcuts, panels, teach mode and tests all go through :meth:`Document.run`. Only the
commands' apply and revert call the ``_set_*`` methods; the file reader builds a document with
:meth:`Document.restore`; :meth:`Document.attach_face` gives a document the face object its
``face_path`` names (the face is not saved, and attaching it is not an edit).

The other jobs live beside it: keys and clips in :mod:`app.studio.model`, the generic undo engine in
:mod:`app.studio.history`, the command builders in :mod:`app.studio.commands`, the ``mien/studio@1`` file
and unit conversion in :mod:`app.studio.files` (its names are re-exported here for older callers).

Pure Python and numpy: no GL, no GUI. Shapes: a face state is ``(39,) float64``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

import facecore as fc
from facecore.motion import MuscleProfile

from .commands import COMMANDS, DocCommand, EditClips, EditKeys, SetControls, SetFace, SetField
from .files import (
    DEFAULT_FPS,
    STUDIO_SCHEMA,
    document_from_doc,
    document_motion,
    document_to_doc,
    from_unit,
    load_studio,
    sample_times,
    save_document,
    to_unit,
)
from .history import Command, Entry, History
from .model import INTERPOLATIONS, KEY_EPS, Clip, DocumentError, Key, evaluate_keys

if TYPE_CHECKING:
    from facecore.compose import Timeline
    from facecore.face import Face

F64 = NDArray[np.float64]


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
    face : the loaded face (not saved; the app loads it from ``face_path`` and attaches it), None until then
    name, path, revision (bumped on every change), dirty (unsaved changes)
    """

    def __init__(self, face: Face | None = None, face_path: str | None = None, name: str = "untitled") -> None:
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
        self.history: History[Document] = History(self)
        self._timeline_cache: tuple[tuple[Clip, ...], Timeline] | None = None
        self._clips_at_cache: tuple[tuple[Clip, ...], float, F64] | None = None

    @classmethod
    def restore(cls, face: Face | None = None, face_path: str | None = None, *, name: str = "untitled",
                pose: F64 | None = None, keys: Mapping[str, tuple[Key, ...]] | None = None,
                clips: Sequence[Clip] = (), profile: MuscleProfile | None = None) -> Document:
        """A document holding saved state (opening a file or a unit): clean, nothing to undo, revision 0.

        ``pose`` (39,) the static values; ``keys`` control name -> keys sorted by time; ``clips`` are
        numbered afresh in order (their ``uid`` is ignored). With keys, the animated controls of the pose
        start on their curves at t = 0, as scrubbing there would put them.
        """
        doc = cls(face, face_path, name)
        if pose is not None:
            doc._pose = np.array(pose, dtype=np.float64).reshape(fc.N_CONTROLS)
        if profile is not None:
            doc._profile = profile
        doc._keys = dict(keys or {})
        doc._clips = tuple(replace(c, uid=doc._new_uid()) for c in clips)
        if doc._keys:
            doc._pose = doc.base_at(0.0)
        doc.history.clear()
        return doc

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
    def face(self) -> Face | None:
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

    def timeline(self) -> Timeline:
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

    def curve(self, control: str, ts: F64 | float) -> F64:
        """The keyed layer of one control at times ``ts`` (scalar or (n,)), for plotting."""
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

    # 3. The face.
    def attach_face(self, face: Face, face_path: str | None) -> None:
        """Give the document the face object loaded from ``face_path`` (and record that path: a face named
        relative to the document is resolved to where it was found).

        Not an edit: the face is not saved and ``face_path`` names the same file, so nothing is undoable,
        the document stays as clean or dirty as it was and the revision does not move. Switching to
        another face is the undoable ``face.set`` command."""
        self._face, self._face_path = face, face_path

    # 4. Commands.
    def run(self, name: str, /, **kwargs: Any) -> DocCommand | None:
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

    # 5. Internals, called by the commands' apply and revert only.
    def _touch(self) -> None:
        self.revision += 1

    def _set_pose(self, indices: Sequence[int], values: F64) -> None:
        self._pose[list(indices)] = values
        self._touch()

    def _set_keys(self, keys: Mapping[str, tuple[Key, ...]]) -> None:
        for name, ks in keys.items():
            if ks:
                self._keys[name] = ks
            else:
                self._keys.pop(name, None)
        self._touch()

    def _set_clips(self, clips: tuple[Clip, ...]) -> None:
        self._clips = clips
        self._touch()

    def _set_field(self, field_name: str, value: Any) -> None:
        assert field_name in ("profile", "name"), field_name
        setattr(self, "_" + field_name, value)
        self._touch()

    def _set_face(self, face: Face | None, face_path: str | None) -> None:
        self._face_path, self._face = face_path, face
        self._touch()

    def _new_uid(self) -> int:
        uid = self._next_uid
        self._next_uid += 1
        return uid


__all__ = [
    "COMMANDS", "DEFAULT_FPS", "Clip", "Command", "Document", "DocumentError", "EditClips", "EditKeys", "Entry",
    "History", "INTERPOLATIONS", "KEY_EPS", "Key", "MuscleProfile", "STUDIO_SCHEMA", "SetControls", "SetField",
    "SetFace", "document_from_doc", "document_motion", "document_to_doc", "evaluate_keys", "from_unit",
    "load_studio", "sample_times", "save_document", "to_unit",
]
