"""GPU rows: what deforming once per change (transform feedback) buys, and how the deformation scales.

1. At 1280x720 on the built-in head, in one run: a frame that draws an unchanged face (no deformation),
   a frame whose controls changed (deformation + normal passes, then the draw), and a frame with the
   whole muscle loop in the drawing vertex shader (what a single-pass renderer does every frame); the
   ratios between them.
2. The deformation pass alone at about 10k, 100k and 1M vertices (the head, midpoint-subdivided up to
   the size; the synthetic face where the head is larger than the size) against the CPU reference
   ``facecore.deform`` on the same mesh.

Frame times end with ``ctx.finish()`` so the GPU's work is inside the measurement. The single-pass
comparison (:class:`DeformInDraw`) lives here, not in the renderer: nothing but this benchmark draws that
way.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

import facecore as fc
from facecore.face import Face
from facecore.rig import Rig

from . import BenchContext, Row

if TYPE_CHECKING:
    import moderngl

    from app.render.camera import Camera
    from app.render.renderer import FaceRenderer


def interleaved_ms(fns: list[Callable[[], object]], repeats: int, warmup: int = 2) -> list[float]:
    """Median milliseconds of each of ``fns``, timed round-robin so that load changes on a shared
    machine hit all of them alike (what the ratios between them need)."""
    for _ in range(warmup):
        for fn in fns:
            fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for k, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            times[k].append((time.perf_counter() - t0) * 1e3)
    return [statistics.median(t) for t in times]

F64 = NDArray[np.float64]


def rig_format(used: Iterable[str]) -> tuple[str, list[str]]:
    """moderngl buffer format for the renderer's interleaved rig buffer when a program reads only the
    attributes ``used``: the others become padding. Returns (format, attribute names in order)."""
    from app.render.packing import DEFORM_ATTRIBUTES

    used = set(used)
    parts, names = [], []
    for name, fmt in DEFORM_ATTRIBUTES.items():
        if name in used:
            parts.append(fmt)
            names.append(name)
        else:
            parts.append(f"{4 * int(fmt[0])}x")
    return " ".join(parts), names


class DeformInDraw:
    """Draws a renderer's face with the whole muscle loop in the drawing vertex shader (rest normals), no
    buffers written: the comparison for deform-once-then-draw. It reads the renderer's rig, material and
    index buffers and draws into the renderer's own target, in the renderer's current state."""

    def __init__(self, fr: FaceRenderer) -> None:
        from app.render.glsl import load_source
        from app.render.packing import DEFORM_ATTRIBUTES
        from facecore.deform import vertex_normals

        self.fr = fr
        ctx = fr.ctx
        self.prog: moderngl.Program = ctx.program(
            vertex_shader=load_source("shade.vert", {**fr.defines, "DEFORM_IN_DRAW": 1}),
            fragment_shader=load_source("shade.frag"))
        fr.write_rig(self.prog)
        fr.write_materials(self.prog)
        rest_normals = vertex_normals(fr.face.rest, fr.face.faces).astype(np.float32)
        self.normal_buffer = ctx.buffer(rest_normals.tobytes())
        fmt, names = rig_format(n for n in DEFORM_ATTRIBUTES if n in self.prog)
        self.vao = ctx.vertex_array(self.prog, [(fr.rig_buffer, fmt, *names), (self.normal_buffer, "3f", "in_normal"),
                                                (fr.material_buffer, "2i", "in_material")],
                                    index_buffer=fr.index_buffer, index_element_size=4)

    def draw(self, camera: Camera, size: tuple[int, int]) -> None:
        """The renderer's current state seen by ``camera`` at ``size`` (w, h), into its own texture (read
        it with ``fr.read_image()``); the caller's framebuffer binding is restored."""
        import moderngl

        from app.render.camera import Camera
        from app.render.glutil import restore, uniform

        fr, prog = self.fr, self.prog
        ctx = fr.ctx
        if fr.controls is not None:
            uniform(prog, "u_controls").write(fr.controls.tobytes())
        w, h = size
        target = fr.render_target((w, h))
        prev = ctx.fbo
        target.fbo_color.use()
        ctx.viewport = (0, 0, w, h)
        target.fbo_color.clear(0.16, 0.17, 0.19, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        if fr.cull:  # the same raster work as FaceRenderer.draw, so the comparison is only the vertex stage
            ctx.enable(moderngl.CULL_FACE)
        mvp = camera.view_projection(w / h)
        uniform(prog, "u_mvp").write(Camera.gl_bytes(mvp))
        uniform(prog, "u_view").write(Camera.gl_bytes(camera.view()))
        uniform(prog, "u_mode").value = 0
        self.vao.render(moderngl.TRIANGLES)
        ctx.disable(moderngl.CULL_FACE)
        fr.invalidate()  # the renderer's own target holds a picture it did not draw
        restore(prev)

    def release(self) -> None:
        for o in (self.vao, self.normal_buffer, self.prog):
            o.release()


def subdivide(face: Face) -> Face:
    """One midpoint subdivision: every triangle becomes four, per-vertex rig arrays are averaged along
    each split edge (so the rig stays the same function of position up to the linear blend), muscles and
    ellipses are unchanged, old vertices keep their indices (and so the feature points)."""
    f = face.faces
    n = face.n_vertices
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, inv = np.unique(edges, axis=0, return_inverse=True)
    inv = inv.reshape(3, -1)
    mid = n + inv  # (3, F): new vertex of edge ab, bc, ca of each triangle
    ab, bc, ca = mid
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    faces = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1),
                            np.stack([ab, bc, ca], 1)])

    def grow(w: F64) -> F64:
        w = np.asarray(w, dtype=np.float64)
        out: F64 = np.concatenate([w, 0.5 * (w[uniq[:, 0]] + w[uniq[:, 1]])])
        return out

    rest = np.vstack([face.rest, 0.5 * (face.rest[uniq[:, 0]] + face.rest[uniq[:, 1]])])
    rig = face.rig
    new = Rig(
        n_vertices=len(rest),
        muscles=dict(rig.muscles),
        sphincters=dict(rig.sphincters),
        jaw=None if rig.jaw is None else replace(
            rig.jaw, hinge=replace(rig.jaw.hinge, weights=grow(rig.jaw.hinge.weights))),
        eyelids={k: replace(h, weights=grow(h.weights)) for k, h in rig.eyelids.items()},
        eyes={k: replace(e, weights=grow(e.weights)) for k, e in rig.eyes.items()},
        tongue=None if rig.tongue is None else replace(rig.tongue, weights=grow(rig.tongue.weights)),
        head=None if rig.head is None else replace(rig.head, weights=grow(rig.head.weights)),
        masks={k: grow(v) for k, v in rig.masks.items()},
    )
    assert face.labels is not None
    labels = np.concatenate([face.labels, face.labels[uniq[:, 0]]])
    return Face(rest, faces, new, dict(face.landmarks), labels, f"{face.name} x4")


def builtin_head() -> tuple[str, Face]:
    from facecore.head import default_face

    head: Face = default_face()
    return "built-in head", head


def sized_faces(head: Face, targets: list[int]) -> list[tuple[str, Face]]:
    """A face of about each target vertex count: the head subdivided until within a factor 2 of it, or
    the synthetic face when even the head is far larger."""
    out: list[tuple[str, Face]] = []
    for target in targets:
        if head.n_vertices > 2 * target:
            side = int(np.sqrt(target))
            out.append(("synthetic", fc.synthetic_face(n_lat=side, n_lon=side + side % 2)))
            continue
        f = head
        label = "head"
        while f.n_vertices * 4 <= 2 * target:
            f = subdivide(f)
            label += " x4"
        out.append((label, f))
    return out


def _frame_rows(ctx: BenchContext, gl: moderngl.Context, label: str, face: Face) -> list[Row]:
    from app.render.camera import Camera
    from app.render.renderer import FaceRenderer

    size = (1280, 720)
    fr = FaceRenderer(gl, face)
    heavy = DeformInDraw(fr)
    cam = Camera.framed(face, "three_quarter", aspect=size[0] / size[1])
    rng = np.random.default_rng(5)
    states = [rng.uniform(fc.LO, fc.HI) for _ in range(2)]
    n = ctx.repeat(15, 4)
    finish = gl.finish

    def unchanged() -> None:
        fr.update(states[0])
        fr.draw(cam, size, background=None)
        finish()

    flip = [0]

    def changed() -> None:
        flip[0] ^= 1
        fr.update(states[flip[0]])
        fr.draw(cam, size, background=None)
        finish()

    def in_shader() -> None:
        fr.update(states[0])
        heavy.draw(cam, size)
        finish()

    t_same, t_changed, t_heavy = interleaved_ms([unchanged, changed, in_shader], n)
    heavy.release()
    fr.release()
    v = f"{face.n_vertices} vertices, 1280x720, {label}"
    return [
        Row("gpu frame, unchanged face (draw only)", t_same, "ms", v),
        Row("gpu frame, controls changed (deform + normals + draw)", t_changed, "ms", v),
        Row("gpu frame, muscle loop in the drawing vertex shader", t_heavy, "ms", v),
        Row("gpu ratio changed / unchanged frame", t_changed / t_same, "x", "same run"),
        Row("gpu ratio muscle-loop-in-draw / unchanged frame", t_heavy / t_same, "x", "same run"),
        Row("gpu ratio muscle-loop-in-draw / changed frame", t_heavy / t_changed, "x", "same run; > 1: buffer wins"),
    ]


def _scaling_rows(ctx: BenchContext, gl: moderngl.Context, head: Face) -> list[Row]:
    from app.render.renderer import FaceRenderer

    targets = [10_000, 100_000] if ctx.quick else [10_000, 100_000, 1_000_000]
    rng = np.random.default_rng(9)
    states = [rng.uniform(fc.LO, fc.HI) for _ in range(2)]
    rows: list[Row] = []
    finish = gl.finish
    for label, face in sized_faces(head, targets):
        fr = FaceRenderer(gl, face)
        n_rep = ctx.repeat(10 if face.n_vertices < 500_000 else 5, 3)
        flip = [0]

        def deform_only(fr: FaceRenderer = fr, flip: list[int] = flip) -> None:
            flip[0] ^= 1
            fr.update(states[flip[0]])
            fr.deform_pass()
            finish()

        def deform_and_normals(fr: FaceRenderer = fr, flip: list[int] = flip) -> None:
            flip[0] ^= 1
            fr.update(states[flip[0]])
            fr.ensure_deformed()
            finish()

        _ = face.basis  # built once per rig; not part of a frame

        def cpu(f: Face = face) -> None:
            fc.deform(f, states[0])

        t_gpu, t_gpu_n, t_cpu = interleaved_ms([deform_only, deform_and_normals, cpu], n_rep, warmup=1)
        fr.release()
        v = f"{face.n_vertices} vertices ({label})"
        k = f"{face.n_vertices / 1000:.0f}k"
        rows += [
            Row(f"gpu deform pass alone, {k} vertices", t_gpu, "ms", v),
            Row(f"gpu deform + normal passes, {k} vertices", t_gpu_n, "ms", v),
            Row(f"cpu facecore.deform, {k} vertices", t_cpu, "ms", v),
            Row(f"gpu deform pass speed-up vs cpu, {k} vertices", t_cpu / t_gpu, "x", "same run"),
        ]
    return rows


def rows(ctx: BenchContext) -> list[Row]:
    from app.render.context import headless_context

    gl = headless_context()
    renderer = gl.info.get("GL_RENDERER", "?")
    label, head = builtin_head()
    out = [Row("gpu renderer: " + str(renderer), 0.0, "", "the GL implementation these rows ran on")]
    out += _frame_rows(ctx, gl, label, head)
    out += _scaling_rows(ctx, gl, head)
    return out
