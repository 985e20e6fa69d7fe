"""Overlays drawn over the face: muscles (origin to insertion), their zones, the sphincters' ellipses and
the feature points.

The geometry is made once per face in plain numpy (:func:`overlay_geometry`): each overlay vertex carries
the same deformation inputs as a mesh vertex, so ``overlay.vert`` moves it with the face (a point on the
skin rides the skin; a muscle origin or a zone's edge rides the skull). :class:`OverlayPass` uploads it
and draws the layers asked for, with one muscle highlighted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import moderngl
import numpy as np
from numpy.typing import NDArray

from facecore.deform import vertex_normals
from facecore.face import PARTS, Face

from .camera import Camera
from .glutil import uniform
from .packing import DEFORM_ATTRIBUTES, PackedRig

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]

#: Overlay layers :meth:`FaceRenderer.draw` accepts, in drawing order.
OVERLAYS: tuple[str, ...] = ("muscles", "zones", "sphincters", "points")
#: The deformation inputs an overlay vertex carries: a mesh vertex's, without rest_lo (their precision
#: does not matter): rest 3, bits 2, masks 4 x 4, hinge weights 4 + 4, rigid weights 3 + 3, secondary-motion
#: region ids 2 and displacements 3 + 3 = 43 columns.
OVERLAY_ATTRIBUTES: tuple[str, ...] = tuple(n for n in DEFORM_ATTRIBUTES if n != "in_rest_lo")


@dataclass
class OverlayGeometry:
    """Every overlay vertex of one face, layer after layer.

    data : (N, A + 4) float32, per vertex the :data:`OVERLAY_ATTRIBUTES` (A = 43 columns: the point,
        then the other deformation inputs; uint32 bit fields stored bit for bit) and rgba (4)
    ranges : layer -> (GL primitive, first vertex, vertex count); points are POINTS, the rest LINES
    muscle_ranges : muscle or sphincter name -> (first, count) within its layer (``zones`` for muscles)
    muscles : the rig's linear muscles in order (muscle i's line is vertices 2i, 2i + 1 of ``muscles``)
    """

    data: F32
    ranges: dict[str, tuple[int, int, int]]
    muscle_ranges: dict[str, tuple[int, int]]
    muscles: tuple[str, ...] = ()

    def first(self, layer: str) -> int:
        return self.ranges[layer][1]


def overlay_geometry(face: Face, packed: PackedRig) -> OverlayGeometry:
    """The overlays of ``face`` from its packed rig (:func:`app.render.packing.pack_rig`)."""
    rig = face.rig
    cols: list[F32] = []
    for name in OVERLAY_ATTRIBUTES:
        a = packed.attributes[name]
        cols.append(a.view(np.float32) if a.dtype == np.uint32 else a.astype(np.float32))
    att = np.ascontiguousarray(np.hstack(cols))
    starts = np.cumsum([0] + [c.shape[1] for c in cols])
    where = {n: int(starts[i]) for i, n in enumerate(OVERLAY_ATTRIBUTES)}
    head_hi, head_lo = where["in_rigid_w"] + 2, where["in_rigid_w_lo"] + 2
    skin = np.flatnonzero(face.labels == PARTS.index("skin")) if face.labels is not None else np.arange(0)
    if skin.size == 0:
        skin = np.arange(face.n_vertices)
    tree = None
    try:
        from scipy.spatial import cKDTree

        tree = cKDTree(face.rest[skin])
    except ImportError:  # pragma: no cover - scipy is a dependency
        pass
    rest_n = vertex_normals(face.rest, face.faces)

    def nearest(p: F64) -> int:
        if tree is None:
            return int(skin[np.argmin(np.linalg.norm(face.rest[skin] - p, axis=1))])
        return int(skin[tree.query(p)[1]])

    all_bits = np.array([(1 << 23) - 1, (1 << 3) - 1], dtype=np.uint32).view(np.float32)
    b0 = where["in_bits"]

    def skin_point(p: F64, vi: int, rgba: Sequence[float]) -> F32:
        # Rides the skin: the vertex's masks and weights; every muscle is tested (a handful of points).
        row = att[vi].copy()
        row[:3] = p
        row[b0:b0 + 2] = all_bits
        return np.concatenate([row, np.asarray(rgba, dtype=np.float32)])

    def bone_point(p: F64, vi: int, rgba: Sequence[float]) -> F32:
        # Rides the skull: no muscle, no jaw or lid, only the head (neck) weight.
        row = np.zeros(att.shape[1], dtype=np.float32)
        row[:3] = p
        row[head_hi], row[head_lo] = att[vi, head_hi], att[vi, head_lo]
        return np.concatenate([row, np.asarray(rgba, dtype=np.float32)])

    layers: dict[str, list[F32]] = {k: [] for k in OVERLAYS}
    muscle_ranges: dict[str, tuple[int, int]] = {}
    red, red_origin = (1.0, 0.30, 0.22, 1.0), (0.45, 0.02, 0.02, 1.0)
    zone_col, sph_col, pt_col = (1.0, 0.75, 0.3, 0.55), (1.0, 0.85, 0.2, 0.9), (0.2, 0.9, 1.0, 1.0)
    for name, m in rig.muscles.items():
        vo, vi = nearest(m.origin), nearest(m.insertion)
        # Dark at the bone origin, bright at the skin insertion: the pull points toward the dark end.
        layers["muscles"] += [bone_point(m.origin, vo, red_origin), skin_point(m.insertion, vi, red)]
        # The zone: its two edge rays at +-zone in the plane of the axis and the skin tangent, and arcs
        # at the falloff start (Rs) and end (Rf).
        axis = (m.insertion - m.origin) / m.length
        side = np.cross(rest_n[vi], axis)
        if np.linalg.norm(side) < 1e-9:
            side = np.cross([0.0, 0.0, 1.0], axis)
        side /= np.linalg.norm(side)
        zone_rad = math.radians(m.zone_deg)
        z = layers["zones"]
        first = len(z)
        for edge_ang in (-zone_rad, zone_rad):
            d = axis * math.cos(edge_ang) + side * math.sin(edge_ang)
            z += [bone_point(m.origin, vo, zone_col), bone_point(m.origin + d * m.falloff_end, vo, zone_col)]
        for radius in (m.falloff_start, m.falloff_end):
            angles = np.linspace(-zone_rad, zone_rad, 17)
            arc = [m.origin + radius * (axis * math.cos(t) + side * math.sin(t)) for t in angles]
            for p0, p1 in zip(arc[:-1], arc[1:], strict=True):
                z += [bone_point(p0, vo, zone_col), bone_point(p1, vo, zone_col)]
        muscle_ranges[name] = (first, len(z) - first)
    for name, s in rig.sphincters.items():
        fr = np.asarray(s.frame)
        vc = nearest(s.centre)
        ring = [s.centre + s.semi_axes[0] * math.cos(t) * fr[0] + s.semi_axes[1] * math.sin(t) * fr[1]
                for t in np.linspace(0.0, 2.0 * math.pi, 49)]
        first = len(layers["sphincters"])
        for p0, p1 in zip(ring[:-1], ring[1:], strict=True):
            layers["sphincters"] += [bone_point(p0, vc, sph_col), bone_point(p1, vc, sph_col)]
        muscle_ranges[name] = (first, len(layers["sphincters"]) - first)
    for _fdp, vi in sorted(face.landmarks.items()):
        layers["points"].append(skin_point(face.rest[vi], vi, pt_col))

    rows: list[F32] = []
    ranges: dict[str, tuple[int, int, int]] = {}
    for layer in OVERLAYS:
        mode = moderngl.POINTS if layer == "points" else moderngl.LINES
        ranges[layer] = (mode, len(rows), len(layers[layer]))
        rows += layers[layer]
    width = att.shape[1] + 4
    data = np.ascontiguousarray(np.stack(rows)) if rows else np.zeros((0, width), dtype=np.float32)
    return OverlayGeometry(data, ranges, muscle_ranges, tuple(rig.muscles))


class OverlayPass:
    """The overlay geometry of one face on the GPU, drawn by ``program`` (``overlay.vert`` /
    ``overlay.frag``, whose rig and control uniforms the renderer keeps up to date)."""

    def __init__(self, ctx: moderngl.Context, program: moderngl.Program, geometry: OverlayGeometry) -> None:
        self.ctx = ctx
        self.program = program
        self.geometry = geometry
        self.buffer: moderngl.Buffer | None = None
        self.vao: moderngl.VertexArray | None = None
        if len(geometry.data):
            self.buffer = ctx.buffer(geometry.data.tobytes())
            self.vao = ctx.vertex_array(
                program,
                [(self.buffer, " ".join(DEFORM_ATTRIBUTES[n] for n in OVERLAY_ATTRIBUTES) + " 4f",
                  "in_point", *OVERLAY_ATTRIBUTES[1:], "in_color")])

    def draw(self, mvp: F64, overlays: tuple[str, ...], highlight: str | None, h: int) -> None:
        """Draw ``overlays`` (any of :data:`OVERLAYS`) into the bound framebuffer of height ``h`` px,
        always visible (origins lie under the skin); ``highlight``: a muscle (its zone and line) or a
        sphincter (its ellipse) drawn again, wider; ``mvp`` (4, 4) the camera's view-projection."""
        vao = self.vao
        if vao is None:
            return
        ctx, prog, geo = self.ctx, self.program, self.geometry
        uniform(prog, "u_mvp").write(Camera.gl_bytes(mvp))
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND | moderngl.PROGRAM_POINT_SIZE)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        uniform(prog, "u_point_size").value = max(4.0, h / 110.0)
        line_w = max(1.0, h / 320.0)
        for layer in OVERLAYS:
            if layer not in overlays:
                continue
            mode, first, count = geo.ranges[layer]
            if count == 0:
                continue
            uniform(prog, "u_round").value = int(mode == moderngl.POINTS)
            ctx.line_width = line_w
            vao.render(mode, vertices=count, first=first)
        if highlight is not None and highlight in geo.muscle_ranges:
            layer = "zones" if highlight in geo.muscles else "sphincters"
            first, count = geo.muscle_ranges[highlight]
            ctx.line_width = line_w * 2.0
            uniform(prog, "u_round").value = 0
            vao.render(moderngl.LINES, vertices=count, first=geo.first(layer) + first)
            if layer == "zones":
                i = geo.muscles.index(highlight)
                vao.render(moderngl.LINES, vertices=2, first=geo.first("muscles") + 2 * i)
        ctx.line_width = 1.0
        ctx.disable(moderngl.PROGRAM_POINT_SIZE)

    def release(self) -> None:
        for o in (self.vao, self.buffer):
            if o is not None:
                o.release()


__all__ = ["OVERLAYS", "OVERLAY_ATTRIBUTES", "OverlayGeometry", "OverlayPass", "overlay_geometry"]
