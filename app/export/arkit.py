"""The ARKit-52 blendshape pack: a character as glTF with Apple's 52 face shapes as morph targets.

Target k, named exactly as ARKit names it (``eyeBlinkLeft`` ... ``tongueOut``, :data:`facecore.arkit.ARKIT_NAMES`
in Apple's order), is the displacement ``deform(face, state_k) - rest`` of that shape's full-weight face
state (:data:`facecore.arkit.TABLE`): the rigid parts are included, so ``jawOpen`` opens the jaw (teeth,
tongue and all) and ``eyeLookUpLeft`` turns the left eyeball. Engines that drive ARKit rigs (Unity and
Unreal face capture, Live Link Face, three.js) then play it by name.

The file is written by :func:`app.export.gltf.build_gltf` (the same mesh, primitives, materials, UV seams
and source vertex order as a unit's export), with one short preview animation: each shape in turn rises to
1 and falls back over :data:`PREVIEW_STEP` seconds, in ARKit order, so a viewer's play button shows all 52.
``mesh.weights`` is all zeros, so a viewer that ignores animation shows the face at rest.
"""

from __future__ import annotations

import os

import numpy as np

from app.export.gltf import Baked, SparseField, build_gltf, save_gltf
from facecore.arkit import ARKIT_NAMES, N_ARKIT, TABLE
from facecore.deform import deform, vertex_normals
from facecore.face import Face

PREVIEW_STEP = 0.5  # seconds per shape in the preview: up over half of it, down over the other half


def preview(n: int = N_ARKIT, step: float = PREVIEW_STEP) -> tuple[np.ndarray, np.ndarray]:
    """(times (2n+1,), weights (2n+1, n)): rest, then each target up to 1 and back to rest in turn."""
    times = np.arange(2 * n + 1) * (step / 2)
    w = np.zeros((2 * n + 1, n))
    w[2 * np.arange(n) + 1, np.arange(n)] = 1.0
    return times, w


def bake_arkit(face: Face, *, normals: bool = True) -> Baked:
    """The 52 targets of ``face`` (sparse: only the vertices a shape moves are stored) and the preview."""
    rest = face.rest
    positions = deform(face, TABLE)  # (52, V, 3): one batched evaluation
    base_n = vertex_normals(rest, face.faces) if normals else None
    pos_targets: list[SparseField] = []
    nrm_targets: list[SparseField] = []
    for k in range(N_ARKIT):
        p = np.ascontiguousarray(positions[k])
        pos_targets.append(SparseField.from_dense(p - rest))
        if base_n is not None:
            # The normal change of the shape's own surface; 1e-7 drops the rounding noise of vertices the
            # shape does not move (their normals move only where a neighbour moved).
            nrm_targets.append(SparseField.from_dense(vertex_normals(p, face.faces) - base_n, 1e-7))
    times, weights = preview()
    return Baked(list(ARKIT_NAMES), pos_targets, nrm_targets, times, weights)


def write_arkit(path: str | os.PathLike[str], face: Face, *, normals: bool = True) -> Baked:
    """Write the pack as ``.glb`` or ``.gltf``, atomically; returns what was baked."""
    baked = bake_arkit(face, normals=normals)
    gltf, data = build_gltf(face, baked, name="arkit52")
    save_gltf(path, gltf, data)
    return baked
