"""Named exceptions raised at user and file boundaries.

Internal invariants use ``assert``; anything a user can cause (a bad file, an unknown control name, a value
that is not a number) raises one of these with a message that names the file, the field and the reason in
one line. The CLI catches :class:`MienError` once at the top and exits with code 2.
"""

from __future__ import annotations


class MienError(Exception):
    """Base of every error a user can cause; ``str(err)`` is one line a user can act on.

    One line even when the message quotes the user's text: a field name or a FACS code with a line break
    in it is shown with the break escaped (``\\n``), not broken over two lines.
    """

    def __str__(self) -> str:
        return super().__str__().translate(_ESCAPES)


# The characters str.splitlines() breaks on, each shown as its escape so that an error stays on one line.
_ESCAPES = {ord(c): c.encode("unicode_escape").decode("ascii") for c in "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"}


class ControlError(MienError, ValueError):
    """An unknown control name, a wrong-shaped face state or a non-finite value."""


class FileFormatError(MienError, ValueError):
    """A file that cannot be read as what it claims to be.

    Parameters
    ----------
    path : the file (or ``"<string>"``)
    field : the place inside the file, e.g. ``"channels.jaw_open[3]"`` (empty for the whole file)
    reason : why it is wrong
    """

    def __init__(self, path: object, field: str, reason: str) -> None:
        self.path = str(path)
        self.field = field
        self.reason = reason
        where = f"{self.path}: {field}: " if field else f"{self.path}: "
        super().__init__(where + reason)


class OutputError(MienError, OSError):
    """A file that cannot be written where the user asked (a missing or read-only folder, a folder in the
    file's place, a full disk). Also an :class:`OSError`, so code that guards saves with ``except OSError``
    keeps working; the old file at ``path``, if any, is left as it was.

    Parameters
    ----------
    path : the file that was to be written
    reason : why it cannot be, e.g. ``"folder out/ does not exist"``
    """

    def __init__(self, path: object, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")
