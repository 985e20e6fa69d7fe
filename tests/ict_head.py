"""ICT-FaceKit's neutral head (``../shared/meshes/ict_facekit/``, not shipped) rigged by ``mien rig`` from
its hand-placed feature points, once per test process, for test files that run without the session
fixture ``ict_face`` (what :func:`ict_or_skip` falls back to)."""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import pytest

import facecore as fc


@functools.cache
def _rigged() -> fc.Face:
    from test_au_magnitudes import ICT_LANDMARKS, _ict_ply

    from app.cli import main

    d = Path(tempfile.mkdtemp(prefix="mien_ict_"))
    _ict_ply(d / "ict.ply")
    assert main(["rig", str(d / "ict.ply"), "--landmarks", str(ICT_LANDMARKS), "-o", str(d / "ict.face.yaml")]) == 0
    return fc.load_face(d / "ict.face.yaml")


def ict_or_skip(request: pytest.FixtureRequest) -> fc.Face:
    """The session's ``ict_face`` where conftest has it, else the head rigged here once; skips the test when
    the mesh is not on this machine."""
    try:
        face: fc.Face = request.getfixturevalue("ict_face")
        return face
    except pytest.FixtureLookupError:
        from test_au_magnitudes import ICT_OBJ

        if not ICT_OBJ.is_file():
            pytest.skip(f"{ICT_OBJ} is not here")
        return _rigged()
