"""Which face a command or the studio works on: ``--face FACE.yaml`` or the built-in head."""

from __future__ import annotations

import os

import facecore
from facecore.face import Face


def resolve_face(path: str | os.PathLike[str] | None) -> Face:
    """``None`` -> the built-in head (:func:`facecore.default_face`); otherwise the ``mien/face@1`` file at
    ``path`` (a missing or malformed file raises :class:`facecore.FileFormatError`, one line)."""
    if path is None or str(path) == "":
        face: Face = facecore.default_face()  # type: ignore[attr-defined]
        return face
    from facecore.errors import FileFormatError
    from facecore.yamlio import check_file_name

    check_file_name(path)
    if os.path.isdir(path):
        raise FileFormatError(path, "", "is a folder, not a mien/face@1 file")
    if not os.path.isfile(path):
        raise FileFormatError(path, "", "no such file")
    return facecore.load_face(path)
