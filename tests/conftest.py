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
