"""The renderer's three per-change passes (deformation, normals, wrinkle amplitudes) computed on the CPU,
in the layouts the transform-feedback passes write, for contexts where the "GPU" is itself the CPU.

Why: on a software rasteriser (Mesa's llvmpipe, the only OpenGL of a machine without a GPU) the vertex
shaders run emulated: the built-in head's three passes take about 90-110 ms there, the same work here
about 10-15 ms (:func:`facecore.deform.evaluate`'s compiled loops about 1 ms of it, the compiled fan walk
for the normals about 5). On a real GPU the shader passes are the
fast path and stay the default (:class:`~app.render.renderer.FaceRenderer` ``passes="gpu"``); the studio
picks ``"cpu"`` where :func:`software_renderer` says the context is software.

The outputs are the same quantities as the shaders' (tests/test_cpu_passes.py holds them together on the
same face): positions as (hi, lo) float32 pairs (hi + lo is the float64 position to ~1e-12 m, as the fp64
deformation pass writes them), the normal pass's area-weighted unit normal and crease measure
(``shaders/normals.vert``) from the same fans (:func:`~app.render.topology.fan_lists`), and the wrinkle
pass's amplitudes (:func:`facecore.wrinkles.vertex_weights`, the pass's own reference). Plain numpy, no GL.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from .jit import kernels

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Substrings of GL_RENDERER that name a rasteriser running on the CPU (Mesa's llvmpipe and softpipe,
#: Mesa's older swrast, Google's SwiftShader, Microsoft's WARP behind Mesa's d3d12 driver).
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "software rasterizer", "swrast", "swiftshader", "microsoft basic render")


def software_renderer(gl_renderer: str) -> bool:
    """Whether a context's GL_RENDERER string names a software rasteriser (:data:`SOFTWARE_RENDERERS`)."""
    name = gl_renderer.lower()
    return any(s in name for s in SOFTWARE_RENDERERS)


def auto_passes(gl_renderer: str) -> str:
    """The passes a renderer on a context with this GL_RENDERER should run: ``MIEN_PASSES`` if it says
    "gpu" or "cpu"; else "cpu" on a software rasteriser when the compiled fan walk is there (without numba
    the numpy normals cost about what llvmpipe's pass does), else "gpu"."""
    forced = os.environ.get("MIEN_PASSES", "").strip().lower()
    if forced in ("gpu", "cpu"):
        return forced
    return "cpu" if software_renderer(gl_renderer) and _kernel() is not None else "gpu"


def position_pairs(p: F64) -> F32:
    """(V, 2, 3) float32: each position as hi = float32(p) and lo = float32(p - hi), the deformation
    pass's (v_position, v_position_lo) per vertex, 24 bytes."""
    p = np.asarray(p, dtype=np.float64)
    out = np.empty((len(p), 2, 3), dtype=np.float32)
    out[:, 0] = p
    out[:, 1] = p - out[:, 0]
    return out


@dataclass(frozen=True)
class RingNormals:
    """The normal pass over a mesh's fans, prepared once per mesh.

    In ``normals.vert`` each vertex walks its ring: every entry after the first of its fan is one
    triangle, (previous edge) x (edge) its normal at twice its area, and that entry's edge counts towards
    the umbrella sum and the ring length of the crease measure. Here those entries are flat arrays:
    ``owner`` (the vertex), ``a`` (the previous neighbour) and ``b`` (this one) per triangle entry."""

    n: int
    owner: I64
    a: I64
    b: I64
    fans: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None  # (adjacency, ring) for the kernel

    @classmethod
    def of(cls, adjacency: NDArray[np.integer], ring: NDArray[np.integer]) -> RingNormals:
        """From :func:`~app.render.topology.fan_lists`' (adjacency (V, 2), ring (E,))."""
        adj = np.asarray(adjacency, dtype=np.int64).reshape(-1, 2)
        rg = np.asarray(ring, dtype=np.int64)
        n = len(adj)
        owner = np.repeat(np.arange(n, dtype=np.int64), adj[:, 1])
        at = _entries(adj)
        ids = rg[at]
        first = np.zeros(len(at), dtype=bool)  # the first entry of each vertex's walk has no predecessor
        starts = np.cumsum(adj[:, 1]) - adj[:, 1]
        first[starts[adj[:, 1] > 0]] = True
        prev = np.concatenate([np.full(1, -1, dtype=np.int64), ids[:-1]])[: len(ids)]
        keep = (ids >= 0) & (prev >= 0) & ~first
        return cls(n, owner[keep], prev[keep], ids[keep], (np.ascontiguousarray(adj), np.ascontiguousarray(rg)))

    def __call__(self, p: F64) -> F32:
        """(V, 4) float32: unit normal and crease per vertex of positions ``p`` (V, 3), the normal pass's
        (v_normal, v_crease), by the compiled walk over the fans where numba is there (:func:`_kernel`),
        else by :meth:`numpy`, its reference."""
        k = _kernel()
        if k is None:
            return self.numpy(p)
        assert self.fans is not None
        out = np.empty((self.n, 4), dtype=np.float32)
        k(np.ascontiguousarray(p, dtype=np.float64), self.fans[0], self.fans[1], out)
        return out

    def update(self, p: F64, previous: F32, moved: NDArray[np.bool_], corners: NDArray[np.integer]) -> F32:
        """:meth:`__call__` of ``p`` from ``previous``, the normals of positions that differ from ``p`` only
        at the ``moved`` vertices: only the vertices sharing a triangle of ``corners`` (the faces the fans
        were made of) with a moved one are walked again, the others copied; bit for bit the whole walk
        (a vertex's normal and crease read its fan's positions alone). A teach drag moves a few percent of
        the head. Without the compiled walks: :meth:`__call__`."""
        mod = _walks()
        if mod is None or self.fans is None or _kernel() is None:
            return self(p)
        need = np.zeros(self.n, dtype=np.bool_)
        mod.one_ring(np.asarray(corners, dtype=np.int64), np.asarray(moved, dtype=np.bool_), need)
        out = previous.copy()
        mod.walk_some(np.ascontiguousarray(p, dtype=np.float64), self.fans[0], self.fans[1], out,
                      np.flatnonzero(need).astype(np.int64))
        return out

    def numpy(self, p: F64) -> F32:
        """:meth:`__call__` in numpy (the reference of the compiled walk): a vertex without triangles, or
        whose triangles cancel, gets zeros."""
        p = np.asarray(p, dtype=np.float64)
        ea = p[self.a] - p[self.owner]
        eb = p[self.b] - p[self.owner]
        tri = np.cross(ea, eb)
        length_b = np.sqrt(np.einsum("ij,ij->i", eb, eb))
        out = np.zeros((self.n, 4), dtype=np.float64)
        for k in range(3):
            out[:, k] = np.bincount(self.owner, weights=tri[:, k], minlength=self.n)
        to_ring = np.stack([np.bincount(self.owner, weights=eb[:, k], minlength=self.n) for k in range(3)], axis=1)
        ring_len = np.bincount(self.owner, weights=length_b, minlength=self.n)
        norm = np.sqrt(np.einsum("ij,ij->i", out[:, :3], out[:, :3]))
        # Where a vertex's triangles cancel (a fin: a triangle and its reverse, which a simplified mesh
        # can hold) the sum is rounding noise in any direction: no normal, as for a vertex without any.
        area = np.bincount(self.owner, weights=np.sqrt(np.einsum("ij,ij->i", tri, tri)), minlength=self.n)
        ok = norm > 1e-9 * area
        out[ok, :3] /= norm[ok, None]
        out[~ok, :3] = 0.0
        lit = ok & (ring_len > 0.0)
        out[lit, 3] = np.einsum("ij,ij->i", to_ring[lit], out[lit, :3]) / ring_len[lit]
        return out.astype(np.float32)


def _walks() -> ModuleType | None:
    """The fan walks compiled with numba (:mod:`app.render._normals_kernel`: numpy's gathers and bincounts
    took 30 ms for the 20k-vertex proxy on this project's machine, the walk well under 1 ms), or None."""
    return kernels("_normals_kernel")


def _kernel() -> Callable[..., None] | None:
    """The whole walk of :func:`_walks`, or None."""
    mod = _walks()
    walk: Callable[..., None] | None = None if mod is None else mod.walk
    return walk


def warm() -> bool:
    """Compile the fan walk and the partial redraw's walks now (or load them from numba's cache) on a small
    mesh, so the first frame that runs the CPU passes does not pay for it: ``make`` runs this once after
    installing, the studio off its GUI thread at start. Returns whether the compiled walk is there."""
    if _kernel() is None:
        return False
    from .topology import fan_lists

    faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    RingNormals.of(*fan_lists(faces, 4))(p)
    # and the partial redraw's walks, which run beside these passes (app/render/partial.py)
    from .partial import Screen, dirty_rect, triangles_in

    s = Screen(p[:, :2] * 10.0, np.ones(4, dtype=bool))
    dirty_rect(faces, np.array([True, False, False, False]), s, s, (20, 20))
    triangles_in(faces, s, (0, 0, 5, 5), cull_back=True)
    return True


def _entries(adj: I64) -> I64:
    """The ring positions each vertex reads, vertex after vertex: adj[v, 0] .. adj[v, 0] + adj[v, 1] - 1."""
    counts = adj[:, 1]
    total = int(counts.sum())
    starts = np.cumsum(counts) - counts
    return np.repeat(adj[:, 0] - starts, counts) + np.arange(total, dtype=np.int64)


__all__ = ["SOFTWARE_RENDERERS", "RingNormals", "auto_passes", "position_pairs", "software_renderer", "warm"]
