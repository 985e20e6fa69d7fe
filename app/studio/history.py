"""A generic undo history: named commands with apply and revert, undo and redo stacks, gestures.

Nothing here knows what a document is: a :class:`Command` changes some target ``T`` (the studio's
:class:`~app.studio.document.Document`) and :class:`History` keeps the stacks for one target.

One gesture is one undo step: the panels open a gesture when a widget is activated and close it when it is
deactivated (``History.begin`` / ``History.end`` or ``with history.gesture(label)``); every command issued
in between lands in one undo entry, and consecutive commands of the same kind on the same targets merge
so a long drag does not pile up thousands of commands.

Pure Python: no GL, no GUI.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


class Command(Generic[T]):
    """A small named change with ``apply`` and ``revert``; both leave the target exactly as it was
    before the other ran."""

    name: str = "command"

    def apply(self, doc: T) -> None:
        raise NotImplementedError

    def revert(self, doc: T) -> None:
        raise NotImplementedError

    def merge(self, other: Command[T]) -> bool:
        """Fold ``other`` (issued right after this one, in the same gesture) into this command."""
        return False

    def is_noop(self) -> bool:
        return False


@dataclass
class Entry(Generic[T]):
    """One undo step: the commands of one gesture, applied in order, reverted in reverse."""

    label: str
    commands: list[Command[T]]
    serial: int


class History(Generic[T]):
    """The undo and redo stacks of one target, and gesture grouping.

    ``serial`` numbers every entry; the target is clean when the entry on top of the undo stack is the
    one that was on top when it was last saved (so undoing back to the saved state is clean again).
    """

    def __init__(self, doc: T, limit: int = 500) -> None:
        self._doc = doc
        self.undo_stack: list[Entry[T]] = []
        self.redo_stack: list[Entry[T]] = []
        self.limit = limit
        self._serial = 0
        self._clean_serial = 0
        self._gesture: Entry[T] | None = None
        self._gesture_pushed = False
        self._depth = 0

    # 1. Running commands.
    def push(self, cmd: Command[T]) -> Command[T] | None:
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

    def _push_entry(self, entry: Entry[T]) -> None:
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

    def mark_dirty(self) -> None:
        """Unsaved without any change (a recovered autosave): no state of the stacks counts as saved, so
        it stays dirty until the next :meth:`mark_clean`, whatever is undone or redone meanwhile."""
        self._serial += 1
        self._clean_serial = -1  # serials start at 0 (empty stack) and only grow

    @property
    def dirty(self) -> bool:
        return self._top() != self._clean_serial

    def undo_label(self) -> str | None:
        return self.undo_stack[-1].label if self.undo_stack else None

    def redo_label(self) -> str | None:
        return self.redo_stack[-1].label if self.redo_stack else None


__all__ = ["Command", "Entry", "History"]
