"""Shared fixtures. Faces are built once per session: they are immutable (rest is read-only)."""

from __future__ import annotations

import pytest

import facecore as fc


@pytest.fixture(scope="session")
def synth() -> fc.Face:
    return fc.synthetic_face()
