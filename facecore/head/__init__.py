"""The built-in head: a generated adult human head with eyes, lids, teeth, gums and tongue, its MPEG-4
feature points, and its rig from the template (:mod:`facecore.template`).

``default_face()`` is what the studio and every command use when no ``--face`` is given. It is built by our
own code (signed distance field + symmetric marching cubes, about a second) and cached in memory and in the
user's cache folder, so later calls and later runs load it in a fraction of a second.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from ..face import Face

__all__ = ["default_face", "default_mirror_map", "build_default_face"]


def default_face() -> Face:
    """The built-in rigged head (shared, treat as read-only: ``copy.deepcopy`` it to edit its rig).

    Metres, SPEC.md axes (+y up, +z out of the face, +x to the subject's left); exactly left/right
    symmetric; ``landmarks`` covers every FDP of SPEC.md section 3.
    """
    from .cache import load_or_build

    return load_or_build()[0]


def default_mirror_map() -> NDArray[np.int64]:
    """(V,) for each vertex of ``default_face()``, the index of its mirror image (x -> -x)."""
    from .cache import load_or_build

    return load_or_build()[1]


def build_default_face() -> Face:
    """Build the head from scratch, bypassing every cache (for tests and benchmarks)."""
    from .build import build_head

    return build_head()[0]
