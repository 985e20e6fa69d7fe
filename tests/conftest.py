"""Shared fixtures. Faces are built once per session: they are immutable (rest is read-only)."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

import facecore as fc

# Property tests draw the same cases on every run of `make test` (a CI that fails at random is a broken CI);
# MIEN_HYPOTHESIS=explore draws new ones, for hunting bugs on purpose.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("MIEN_HYPOTHESIS", "ci"))


@pytest.fixture
def user_dirs(tmp_path, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    """Keep the studio's config and data folders (layout, recent files, autosave, units) in tmp, and let a
    GUI test see the studio's exceptions (MIEN_STUDIO_RAISE). The GUI test files use it for every test."""
    monkeypatch.setenv("MIEN_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("MIEN_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("MIEN_STUDIO_RAISE", "1")
    return tmp_path


@pytest.fixture(scope="session")
def synth() -> fc.Face:
    return fc.synthetic_face()


@pytest.fixture(scope="module", params=["synthetic", "head"])
def synth_or_head(request: pytest.FixtureRequest, synth: fc.Face) -> fc.Face:
    """The synthetic face, then the built-in head: what the forward model's tests run on."""
    if request.param == "synthetic":
        return synth
    from facecore.head import default_face

    return default_face()


ICT_OBJ = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "meshes", "ict_facekit",
                       "generic_neutral_mesh.obj")
ICT_LANDMARKS = os.path.join(os.path.dirname(__file__), "data", "ict_facekit.landmarks.yaml")
#: The ICT head's own parts (face, head, mouth, eye sockets, gums, tongue, teeth, eyeballs: its README's
#: vertex ranges); from here on its transparent helper shells and lashes, which drawn opaque would hide the
#: eyes (TECH_NOTES "Real meshes").
ICT_KEPT = 24591


@pytest.fixture(scope="session")
def ict_face(tmp_path_factory: pytest.TempPathFactory) -> fc.Face:
    """ICT-FaceKit's neutral head (``../shared/meshes/ict_facekit/``, not shipped) rigged once per session
    by ``mien rig`` from its hand-placed feature points, without its helper shells."""
    if not os.path.isfile(ICT_OBJ):
        pytest.skip(f"{ICT_OBJ} is not here")
    from app.cli import main
    from app.track.loop import write_head_ply

    d = tmp_path_factory.mktemp("ict_face")
    write_head_ply(ICT_OBJ, d / "ict.ply", ICT_KEPT)
    assert main(["rig", str(d / "ict.ply"), "--landmarks", ICT_LANDMARKS, "-o", str(d / "ict.face.yaml")]) == 0
    return fc.load_face(d / "ict.face.yaml")


@pytest.fixture(scope="session")
def ict_obj_face(tmp_path_factory: pytest.TempPathFactory) -> fc.Face:
    """ICT-FaceKit's head rigged straight from its OBJ, with its own materials and its helper shells: a
    face drawn through the renderer's gather path, with transparent triangles."""
    if not os.path.isfile(ICT_OBJ):
        pytest.skip(f"{ICT_OBJ} is not here")
    from app.cli import main

    d = tmp_path_factory.mktemp("ict_obj_face")
    assert main(["rig", ICT_OBJ, "--landmarks", ICT_LANDMARKS, "-o", str(d / "ict.face.yaml")]) == 0
    face = fc.load_face(d / "ict.face.yaml")
    assert face.surface is not None
    return face
