"""FaceRenderer: deform a face on the GPU when its controls change, and draw it from the deformed buffer.

Per change of the face state (:meth:`FaceRenderer.update`), and only then, two transform-feedback passes
run: ``deform.vert`` writes the deformed positions into :attr:`FaceRenderer.position_buffer`, then
``normals.vert`` sums area-weighted triangle normals of the DEFORMED surface into
:attr:`FaceRenderer.normal_buffer` (reading positions from a texture copied from that buffer on the GPU,
and a CSR list of each vertex's triangles). Drawing, picking and export all read those two buffers
(TECH_NOTES: deforming once per change and drawing from the buffer was 2.2x faster on llvmpipe than
deforming in the drawing shader, and an idle viewport need not redraw at all).

The renderer takes an EXISTING moderngl context: the studio passes the one it makes from its window,
``mien render`` and the tests one from :func:`app.render.context.headless_context`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from facecore.deform import deform
from facecore.face import PARTS, Face
from facecore.wrinkles import region_weights, vertex_weights

from .camera import Camera
from .cpu_passes import RingNormals, position_pairs
from .glsl import load_source
from .glutil import restore as _restore
from .glutil import uniform
from .materials import (
    CREASE_GAIN,
    HIDDEN_PARTS,
    MATERIALS,
    TEXTURE_SIZE,
    draw_split,
    lean_first,
    load_textures,
    material_table,
    material_uniforms,
    part_material,
    part_tables,
    vertex_materials,
)
from .overlays import OVERLAYS, OverlayPass, overlay_geometry
from .packing import DEFORM_ATTRIBUTES, DEFORM_UNIFORMS, PackedRig, controls_uniform, pack_rig
from .partial import Screen, changed_vertices, dirty_rect, project, triangles_in
from .topology import TEXTURE_WIDTH, fan_lists
from .topology import texture_rows as _texture_rows
from .wrinkles import WRINKLE_ATTRIBUTES, WRINKLE_UNIFORMS, pack_wrinkles, wrinkle_controls

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]

#: The texture unit of the partial redraw's triangle ids (shade.frag's u_prim_ids; the gather path uses 2-5).
PRIM_ID_UNIT = 6

#: The studio's key light in view space: above and to the camera's left (shaders/shade.frag).
KEY_LIGHT = np.array([-0.62, 0.50, 0.60])


def key_light_direction(yaw_deg: float = 0.0, pitch_deg: float = 0.0) -> F64:
    """The key light's view-space direction turned by ``yaw_deg`` about the view's up axis and then
    ``pitch_deg`` about its right axis (positive: from further right / from higher)."""
    d = KEY_LIGHT / np.linalg.norm(KEY_LIGHT)
    y, p = np.radians(yaw_deg), np.radians(pitch_deg)
    ry = np.array([[np.cos(y), 0.0, np.sin(y)], [0.0, 1.0, 0.0], [-np.sin(y), 0.0, np.cos(y)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(p), -np.sin(p)], [0.0, np.sin(p), np.cos(p)]])
    out: F64 = rx @ ry @ d
    return out


@dataclass
class Pick:
    """What lies under a pixel: the triangle, its vertex nearest the hit, and the hit point (deformed)."""

    triangle: int
    vertex: int
    position: F64
    part: str


@dataclass
class RenderTarget:
    """The renderer's own framebuffers at one size: colour, triangle ids and world positions (for
    picking), depth."""


    size: tuple[int, int]
    color: moderngl.Texture
    ids: moderngl.Texture
    world: moderngl.Texture
    depth: moderngl.Renderbuffer
    fbo_color: moderngl.Framebuffer
    fbo_pick: moderngl.Framebuffer

    def release(self) -> None:
        for o in (self.fbo_pick, self.fbo_color, self.color, self.ids, self.world, self.depth):
            o.release()


class FaceRenderer:
    """Deforms and draws one :class:`facecore.face.Face` on an existing moderngl context.

    Typical use (the studio, once per frame)::

        fr = FaceRenderer(ctx, face)           # builds buffers and programs once
        fr.update(r)                           # cheap if r did not change; marks the face dirty if it did
        tex = fr.draw(camera, (w, h), overlays=("muscles",))   # renders into fr's own texture
        hit = fr.pick(mx, my)                  # after a draw(..., pick=True): triangle/vertex/point

    Deformation happens lazily on the next draw / read-back after a change, never per frame.
    """

    def __init__(self, ctx: moderngl.Context, face: Face, *, fp64: bool | None = None,
                 ssbo: bool | None = None) -> None:
        if ctx.version_code < 330:
            raise RuntimeError(f"FaceRenderer needs OpenGL 3.3, the context has {ctx.version_code}")
        self.ctx = ctx
        self.face = face
        # Double-precision positions in the deformation wherever the context has GL 4.0 (deform.glsl).
        self.fp64 = ctx.version_code >= 400 if fp64 is None else bool(fp64)
        #: Preprocessor defines of the deformation-reading shaders (deform.vert, overlay.vert, variants).
        self.defines: dict[str, object] = {"MIEN_FP64": 1} if self.fp64 else {}
        # The normal pass reads the position buffer directly as a storage buffer where GL 4.3 allows it.
        self.ssbo = ctx.version_code >= 430 if ssbo is None else bool(ssbo)
        self.packed: PackedRig = pack_rig(face, fp64=self.fp64)
        n = face.n_vertices
        self.n_vertices = n
        self.n_triangles = len(face.faces)
        self._rows = _texture_rows(2 * n)  # two texels (hi, lo) per vertex
        self._controls: NDArray[np.floating] | None = None
        self._dirty = True
        self.revision = 0  # bumps every time the deformation actually runs
        self._target: RenderTarget | None = None
        self._program_rev: dict[int, int] = {}
        #: Cull back faces in the mesh pass: half the rasterisation on a closed, outward-wound head.
        self.cull = True
        #: The key light: (yaw, pitch) degrees turned from the studio's key (above, to the camera's left)
        #: and its strength; datasets vary it, the studio and `mien render` keep (0, 0, 1).
        self.key_light: tuple[float, float, float] = (0.0, 0.0, 1.0)
        #: Draw the wrinkle shading (forehead lines, crow's feet, folds: facecore.wrinkles). It is 0 at
        #: rest, so a neutral face looks the same either way; the studio's viewport and `mien render
        #: --no-wrinkles` turn it off.
        self.wrinkles = True
        #: Where the per-change passes run: "gpu", transform feedback of the shaders (the design's path), or
        #: "cpu", facecore's compiled forward model with the normals and wrinkle amplitudes on the CPU,
        #: uploaded into the same buffers (app/render/cpu_passes.py: on a software rasteriser that is about
        #: 8x faster than the emulated shaders; the studio and render_image pick it there).
        self._passes = "gpu"
        self._state: F64 | None = None  # the state of the last update, for the CPU passes
        self._ring_normals: RingNormals | None = None
        #: Redraw only what changed (app/render/partial.py) when the CPU passes ran and nothing but the
        #: face's vertices differs from the last draw: a rectangle of the picture instead of all of it.
        self.partial = True
        #: How the last draw went: "full", "partial" (with :attr:`last_rect`) or "kept" (nothing changed).
        self.last_draw = "full"
        self.last_rect: tuple[int, int, int, int] | None = None
        #: Draws by kind since the renderer was made, and the pixels and triangles the partial ones drew
        #: (the benchmark reports them).
        self.draw_counts = {"full": 0, "partial": 0, "kept": 0, "partial_pixels": 0, "partial_triangles": 0}
        self._cpu_frame: tuple[F32, F32, F32] | None = None  # what the CPU passes last uploaded
        self._p64: F64 | None = None  # and the positions they came from (the projection of a partial draw)
        self._changed: NDArray[np.bool_] | None = None  # vertices changed since the last draw (None: unknown)
        self._drawn: tuple[tuple[Any, ...], Screen | None] | None = None  # the last draw's key and projection
        self._subset: tuple[moderngl.Buffer, moderngl.Texture] | None = None
        #: The drawing pass's vertex attributes (plain, wrinkled), for the vertex arrays of _variant.
        self._draw_attrs: tuple[list[Any], list[Any]] = ([], [])
        # (wrinkled, lean, subset) -> program and vertex array beyond draw_vao / wrinkle_draw_vao (see _variant)
        self._variants: dict[tuple[bool, bool, bool], tuple[moderngl.Program, moderngl.VertexArray]] = {}

        # 1. Programs: deformation and normal passes (transform feedback), drawing, overlays, backdrop.
        d = self.defines
        self.deform_program = ctx.program(vertex_shader=load_source("deform.vert", d),
                                          varyings=("v_position", "v_position_lo"))
        self.normals_program = ctx.program(vertex_shader=load_source("normals.vert",
                                                                     {"MIEN_SSBO": 1} if self.ssbo else {}),
                                           varyings=("v_normal", "v_crease"))
        #: A face with a surface (UVs, materials) is drawn from split draw vertices (materials.draw_split)
        #: that fetch their deformed position and normal by face-vertex index.
        self.gather = face.surface is not None
        gd = {"MIEN_GATHER": 1} if self.gather else {}
        self.wrinkle_program = ctx.program(vertex_shader=load_source("wrinkles.vert"), varyings=("v_wrinkle",))
        self.shade_program = ctx.program(vertex_shader=load_source("shade.vert", gd),
                                         fragment_shader=load_source("shade.frag"))
        #: The same shading with the wrinkles (MIEN_WRINKLES), drawn only while a wrinkle region is active:
        #: its code costs llvmpipe ~40 % of a frame even where no pixel is wrinkled, and a neutral face
        #: drawn with the plain program is the face as it always was.
        wd = {**gd, "MIEN_WRINKLES": 1}
        self.wrinkle_shade_program = ctx.program(vertex_shader=load_source("shade.vert", wd),
                                                 fragment_shader=load_source("shade.frag", wd))
        #: Both again without the eyes' and the hair's shading (MIEN_LEAN), for the triangles that have
        #: neither (materials.lean_first): llvmpipe runs a fragment shader's every branch masked, and that
        #: code was about 40 % of each skin fragment's time.
        self.lean_shade_program = ctx.program(vertex_shader=load_source("shade.vert", gd),
                                              fragment_shader=load_source("shade.frag", {**gd, "MIEN_LEAN": 1}))
        self.lean_wrinkle_shade_program = ctx.program(vertex_shader=load_source("shade.vert", wd),
                                                      fragment_shader=load_source("shade.frag",
                                                                                  {**wd, "MIEN_LEAN": 1}))
        self.overlay_program = ctx.program(vertex_shader=load_source("overlay.vert", d),
                                           fragment_shader=load_source("overlay.frag"))
        self.background_program = ctx.program(vertex_shader=load_source("background.vert"),
                                              fragment_shader=load_source("background.frag"))
        self.write_rig(self.deform_program)
        self.wrinkle_pack = pack_wrinkles(face)
        for name in WRINKLE_UNIFORMS:
            if name in self.wrinkle_program:
                uniform(self.wrinkle_program, name).write(self.wrinkle_pack.uniforms[name].tobytes())

        # 2. Buffers. The position buffer holds (hi, lo) float triples per vertex (24 bytes), padded to
        # whole texture rows so it can be copied into the position texture the normal pass reads.
        rig_rows = self.packed.interleaved()
        self.rig_buffer = ctx.buffer(rig_rows.tobytes())
        self.position_buffer = ctx.buffer(reserve=self._rows * TEXTURE_WIDTH * 12)  # = 24 bytes per vertex
        # normal (3) + crease (1) per vertex; whole texture rows when the draw pass reads it as a texture
        self._n_rows = _texture_rows(n)
        self.normal_buffer = ctx.buffer(reserve=(self._n_rows * TEXTURE_WIDTH if self.gather else max(n, 1)) * 16)
        # Wrinkle amplitudes (4 floats per vertex), whole texture rows when the draw pass reads a texture.
        self.wrinkle_mask_buffer = ctx.buffer(self.wrinkle_pack.masks.tobytes())
        self.wrinkle_buffer = ctx.buffer(reserve=(self._n_rows * TEXTURE_WIDTH if self.gather else max(n, 1)) * 16)
        self.wrinkle_phase_buffer = ctx.buffer(self.wrinkle_pack.phase.tobytes() if n else b"\0" * 32)
        self.wrinkle_texture: moderngl.Texture | None = None
        assert face.labels is not None
        materials = vertex_materials(face)
        self.material_buffer = ctx.buffer(materials.tobytes())
        self.index_buffer = ctx.buffer(np.ascontiguousarray(face.faces, dtype=np.int32).tobytes())
        adjacency, ring = fan_lists(face.faces, n)
        self._fans = (adjacency, ring)  # the normal pass's fans, for the CPU passes too
        self.adjacency_buffer = ctx.buffer(adjacency.tobytes())
        self.ring_buffer = ctx.buffer(ring.tobytes() if len(ring) else b"\xff\xff\xff\xff")
        self.corner_texture: moderngl.Texture | None = None
        self.position_texture: moderngl.Texture | None = None
        self.normal_texture: moderngl.Texture | None = None
        if self.gather:
            self.position_texture = ctx.texture((TEXTURE_WIDTH, self._rows), 3, dtype="f4")
            self.normal_texture = ctx.texture((TEXTURE_WIDTH, self._n_rows), 4, dtype="f4")
            self.wrinkle_texture = ctx.texture((TEXTURE_WIDTH, self._n_rows), 4, dtype="f4")
            for tex in (self.position_texture, self.normal_texture, self.wrinkle_texture):
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        if not self.ssbo:
            # Without storage buffers: the ring two entries per RG32I texel, positions copied into a texture.
            c_rows = _texture_rows((len(ring) + 1) // 2 + 1)
            padded = np.full(c_rows * TEXTURE_WIDTH * 2, -1, dtype=np.int32)
            padded[: len(ring)] = ring
            self.corner_texture = ctx.texture((TEXTURE_WIDTH, c_rows), 2, padded.tobytes(), dtype="i4")
            if self.position_texture is None:
                self.position_texture = ctx.texture((TEXTURE_WIDTH, self._rows), 3, dtype="f4")
            for tex in (self.corner_texture, self.position_texture):
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)

        # 3. Vertex arrays.
        fmt = " ".join(DEFORM_ATTRIBUTES.values())
        self.deform_vao = ctx.vertex_array(self.deform_program, [(self.rig_buffer, fmt, *DEFORM_ATTRIBUTES)])
        self.normals_vao = ctx.vertex_array(self.normals_program, [
            (self.adjacency_buffer, "2i", "in_adjacency"),
            (self.position_buffer, "3f 3f", "in_hi", "in_lo")])
        self.wrinkle_vao = ctx.vertex_array(self.wrinkle_program, [
            (self.wrinkle_mask_buffer, " ".join(WRINKLE_ATTRIBUTES.values()), *WRINKLE_ATTRIBUTES)])
        stride_rest = 4 * (sum(int(f[0]) for f in DEFORM_ATTRIBUTES.values()) - 3)  # after in_rest
        self.draw_buffers: list[moderngl.Buffer] = []
        self.texture_array: moderngl.TextureArray | None = None
        if self.gather:
            self._draw_vao_gather(face, materials)
        else:
            # Triangles of hidden parts are left out of the index buffer (drawn: `_draw_triangles`).
            keep = self._visible(face.faces)
            wrinkly = self._wrinkly(face.faces)
            order, self._cuts = lean_first([np.flatnonzero(keep & ~wrinkly), np.flatnonzero(keep & wrinkly),
                                            np.zeros(0, dtype=np.int64)], face.faces, self._vertex_kind(materials))
            self._draw_triangles = order
            self._n_plain, self._n_opaque = self._cuts[2], self._cuts[4]
            self._draw_index = np.ascontiguousarray(face.faces[order], dtype=np.int32)  # the index buffer's rows
            self._draw_corners = self._draw_index.astype(np.int64)  # ... as face vertices
            if not np.array_equal(order, np.arange(len(face.faces))):
                self.index_buffer.release()
                self.index_buffer = ctx.buffer(self._draw_index.tobytes())
            common = [(self.position_buffer, "3f 12x", "in_position"),
                      (self.normal_buffer, "3f 1f", "in_normal", "in_crease"),
                      (self.rig_buffer, f"3f {stride_rest}x", "in_rest"),
                      (self.material_buffer, "2i", "in_material")]
            self._draw_attrs = (common, [*common, (self.wrinkle_buffer, "4f", "in_wrinkle"),
                                         (self.wrinkle_phase_buffer, "4f 4f", "in_wphase_a", "in_wphase_b")])
            self.draw_vao = ctx.vertex_array(self.shade_program, self._draw_attrs[0], index_buffer=self.index_buffer,
                                             index_element_size=4)
            self.wrinkle_draw_vao = ctx.vertex_array(self.wrinkle_shade_program, self._draw_attrs[1],
                                                     index_buffer=self.index_buffer, index_element_size=4)
        self._tiny = ctx.simple_framebuffer((1, 1))
        self._background_vao = ctx.vertex_array(self.background_program, [])

        # 4. Materials and overlay geometry (rest data; they deform in the overlay shader).
        self._material_uniforms = material_uniforms(face, materials)
        for prog in self.shade_programs:
            self.write_materials(prog)
            if "u_prim_ids" in prog:  # a unit of its own: two sampler types on one unit fail every draw
                uniform(prog, "u_prim_ids").value = PRIM_ID_UNIT
        geometry = overlay_geometry(face, self.packed)
        if len(geometry.data):
            self.write_rig(self.overlay_program)
        self.overlays = OverlayPass(ctx, self.overlay_program, geometry)

    @staticmethod
    def _vertex_kind(materials: NDArray[np.int32]) -> NDArray[np.int32]:
        """(V,) each face vertex's material kind (materials.KIND_*), from :func:`vertex_materials`."""
        out: NDArray[np.int32] = part_tables()[0][materials[:, 0]]
        return out

    def _visible(self, faces: NDArray[np.int64]) -> NDArray[np.bool_]:
        """(F,) the triangles drawn: all but those of :data:`~app.render.materials.HIDDEN_PARTS`."""
        assert self.face.labels is not None
        hidden = [PARTS.index(p) for p in HIDDEN_PARTS if p in PARTS]
        keep: NDArray[np.bool_] = ~np.isin(self.face.labels[faces], hidden).all(axis=1)
        return keep

    def _wrinkly(self, corners: NDArray[np.integer]) -> NDArray[np.bool_]:
        """(F,) the triangles (face-vertex corners (F, 3)) a wrinkle region can reach: any corner with a
        region mask. The others are drawn with the plain program even while wrinkles show: their wrinkle
        amplitude is 0 at every pixel, where the wrinkle program shades exactly as the plain one, and
        llvmpipe pays for the wrinkle code at every pixel it shades (about 40 % of a frame)."""
        masked = (self.wrinkle_pack.masks != 0.0).any(axis=1)
        out: NDArray[np.bool_] = masked[np.asarray(corners, dtype=np.int64)].any(axis=1) if len(corners) else \
            np.zeros(0, dtype=bool)
        return out

    def _draw_vao_gather(self, face: Face, materials: NDArray[np.int32]) -> None:
        """Draw buffers split at UV seams and material borders; opaque triangles first, then those of
        transparent materials (drawn blended, after everything opaque)."""
        ctx = self.ctx
        source, tris, uv, mat = draw_split(face)
        colors, tex_layer, files = material_table(face)
        keep = self._visible(face.faces)
        tri_mat = np.asarray(face.surface.triangle_material if face.surface is not None else [])
        clear = np.zeros(len(tris), dtype=bool)
        ok = tri_mat >= 0
        clear[ok] = colors[np.minimum(tri_mat[ok], len(colors) - 1), 3] < 0.999
        wrinkly = self._wrinkly(source[tris]) if len(tris) else np.zeros(0, dtype=bool)
        order, self._cuts = lean_first([np.flatnonzero(keep & ~clear & ~wrinkly),
                                        np.flatnonzero(keep & ~clear & wrinkly), np.flatnonzero(keep & clear)],
                                       (source[tris] if len(tris) else np.zeros((0, 3))).astype(np.int64),
                                       self._vertex_kind(materials))
        self._draw_triangles = order
        self._n_plain, self._n_opaque = self._cuts[2], self._cuts[4]
        self._draw_index = np.ascontiguousarray(tris[order], dtype=np.int32)  # draw vertices
        self._draw_corners = source[tris[order]].astype(np.int64)  # the same corners as face vertices
        self.index_buffer.release()
        self.index_buffer = ctx.buffer(self._draw_index.tobytes())
        rest = np.ascontiguousarray(face.rest[source], dtype=np.float32)
        per = [ctx.buffer(source.astype(np.int32).tobytes()), ctx.buffer(uv.astype(np.float32).tobytes()),
               ctx.buffer(mat.astype(np.int32).tobytes()), ctx.buffer(rest.tobytes()),
               ctx.buffer(np.ascontiguousarray(materials[source]).tobytes()),
               ctx.buffer(np.ascontiguousarray(self.wrinkle_pack.phase[source]).tobytes())]
        self.draw_buffers = per
        common = [(per[0], "i", "in_source"), (per[1], "2f", "in_uv"), (per[2], "i", "in_mat"),
                  (per[3], "3f", "in_rest"), (per[4], "2i", "in_material")]
        self._draw_attrs = (common, [*common, (per[5], "4f 4f", "in_wphase_a", "in_wphase_b")])
        self.draw_vao = ctx.vertex_array(self.shade_program, self._draw_attrs[0], index_buffer=self.index_buffer,
                                         index_element_size=4)
        self.wrinkle_draw_vao = ctx.vertex_array(self.wrinkle_shade_program, self._draw_attrs[1],
                                                 index_buffer=self.index_buffer, index_element_size=4)
        self.n_draw_vertices = len(source)
        for prog in self.shade_programs:
            uniform(prog, "u_mat_color").write(colors.astype(np.float32).tobytes())
            uniform(prog, "u_mat_tex").write(tex_layer.astype(np.int32).tobytes())
        if files:
            layers = load_textures(files, TEXTURE_SIZE)
            self.texture_array = ctx.texture_array((TEXTURE_SIZE, TEXTURE_SIZE, len(layers)), 4, layers.tobytes())
            self.texture_array.build_mipmaps()
            self.texture_array.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)

    # ------------------------------------------------------------------------------------ uniforms

    def write_rig(self, prog: moderngl.Program) -> None:
        """Write the packed rig (and the current controls) into a program that reads the deformation."""
        for name in DEFORM_UNIFORMS:
            if name in prog:  # the compiler may drop a uniform a variant does not use
                uniform(prog, name).write(self.packed.uniforms[name].tobytes())
        if self._controls is not None and "u_controls" in prog:
            uniform(prog, "u_controls").write(self._controls.tobytes())
        self._program_rev[id(prog)] = self.revision

    def _sync_controls(self, prog: moderngl.Program) -> None:
        """Bring a program's u_controls up to date (a uniform write only when the state changed)."""
        if self._program_rev.get(id(prog), -1) != self.revision and self._controls is not None:
            if "u_controls" in prog:
                uniform(prog, "u_controls").write(self._controls.tobytes())
            self._program_rev[id(prog)] = self.revision

    @property
    def shade_programs(self) -> tuple[moderngl.Program, moderngl.Program, moderngl.Program, moderngl.Program]:
        """The shading programs: plain, with the wrinkles, and both lean (a face draw uses some of them)."""
        return self.shade_program, self.wrinkle_shade_program, self.lean_shade_program, self.lean_wrinkle_shade_program

    def wrinkled(self) -> bool:
        """Whether the next draw shades wrinkles: :attr:`wrinkles` is on, the face has wrinkle regions and
        the current state drives one of them (facecore.wrinkles.region_weights, on the CPU: 15 sums)."""
        return (self.wrinkles and self.wrinkle_pack.active and self._controls is not None
                and bool(region_weights(self._controls).any()))

    def write_materials(self, prog: moderngl.Program) -> None:
        """Write the face's material uniforms (:func:`app.render.materials.material_uniforms`) into a
        program that shades it."""
        for k, v in self._material_uniforms.items():
            if k in prog:
                uniform(prog, k).write(v)
        self.invalidate()

    def invalidate(self) -> None:
        """The next draw draws the whole picture: call after writing a shading uniform from outside (the
        renderer cannot see that change; a partial redraw would keep the old look outside its rectangle)."""
        self._drawn = None

    @property
    def passes(self) -> str:
        """Where the per-change passes run: "gpu" (transform feedback) or "cpu" (app/render/cpu_passes.py).
        Changing it deforms again on the next draw."""
        return self._passes

    @passes.setter
    def passes(self, mode: str) -> None:
        if mode not in ("gpu", "cpu"):
            raise ValueError(f"FaceRenderer.passes must be 'gpu' or 'cpu', not {mode!r}")
        if mode != self._passes:
            self._passes = mode
            self._dirty = True
            self._cpu_frame, self._p64, self._changed = None, None, None

    @property
    def controls(self) -> NDArray[np.floating] | None:
        """The ``u_controls`` array of the last :meth:`update` (None before the first)."""
        return self._controls

    # ------------------------------------------------------------------------------------ deformation

    def update(self, r: object) -> bool:
        """Set the face state (39,). Returns True if it differs from the last one (the deformation will run
        before the next draw or read-back), False if nothing changed (nothing is uploaded). Out-of-range
        values are clamped by the shader as facecore.deform clamps them; non-finite raises ControlError."""
        c = controls_uniform(r, fp64=self.fp64)
        if self._controls is not None and np.array_equal(c, self._controls):
            return False
        self._controls = c
        self._state = np.array(r, dtype=np.float64).reshape(-1)
        self._dirty = True
        return True

    def ensure_deformed(self) -> bool:
        """Run the deformation and normal passes if the state changed since the last run."""
        if not self._dirty:
            return False
        if self._controls is None:
            self._controls = controls_uniform(np.zeros(39), fp64=self.fp64)
            self._state = np.zeros(39)
        self.revision += 1
        if self._passes == "cpu":
            self.cpu_passes()
        else:
            self.deform_pass()
            self.normal_pass()
            self.wrinkle_pass()
        if self.gather:
            assert self.position_texture is not None and self.normal_texture is not None
            assert self.wrinkle_texture is not None
            self.position_texture.write(self.position_buffer)  # GPU-side copies (pixel unpack buffer)
            self.normal_texture.write(self.normal_buffer)
            self.wrinkle_texture.write(self.wrinkle_buffer)
        self._dirty = False
        return True

    def cpu_passes(self) -> None:
        """The deformation, normal and wrinkle passes on the CPU (app/render/cpu_passes.py), written into
        the buffers the shader passes fill: the same positions (hi, lo), normals with creases and
        amplitudes."""
        assert self._state is not None
        r = self._state
        p = deform(self.face, r)
        pairs = position_pairs(p)
        self.position_buffer.write(pairs.tobytes())
        if self._ring_normals is None:
            self._ring_normals = RingNormals.of(*self._fans)
        before = self._cpu_frame
        moved = None if before is None else changed_vertices(before[0], pairs)
        # A gesture moves a few percent of the face: only the fans around what moved are walked again.
        normals = self._ring_normals(p) if moved is None or before is None or moved.mean() > 0.5 else \
            self._ring_normals.update(p, before[1], moved, self.face.faces)
        self.normal_buffer.write(normals.tobytes())
        amps = vertex_weights(self.face, r).astype(np.float32)
        self.wrinkle_buffer.write(amps.tobytes())
        # Which vertices the drawing pass now reads differently, since the last draw (partial redraw).
        frame = (pairs, normals, amps)
        if self._changed is not None:
            diffs = [None] if before is None else [moved, changed_vertices(before[1], normals),
                                                   changed_vertices(before[2], amps)]
            for d in diffs:
                if d is None:
                    self._changed = None
                    break
                self._changed |= d
        self._cpu_frame, self._p64 = frame, p

    def deform_pass(self) -> None:
        """Transform feedback of ``deform.vert``: the current state's positions into the position buffer."""
        assert self._controls is not None
        uniform(self.deform_program, "u_controls").write(self._controls.tobytes())
        self._program_rev[id(self.deform_program)] = self.revision
        self._cpu_frame, self._p64, self._changed = None, None, None  # the buffers' contents are not on the CPU
        prev = self.ctx.fbo
        # A complete framebuffer must be bound or transform feedback writes zeros on surfaceless EGL.
        self._tiny.use()
        self.deform_vao.transform(self.position_buffer, mode=moderngl.POINTS, vertices=self.n_vertices)
        _restore(prev)

    def normal_pass(self) -> None:
        """Transform feedback of ``normals.vert``: normals of the positions now in the position buffer."""
        prev = self.ctx.fbo
        self._tiny.use()
        if self.ssbo:
            self.position_buffer.bind_to_storage_buffer(0)
            self.ring_buffer.bind_to_storage_buffer(1)
        else:
            assert self.position_texture is not None and self.corner_texture is not None
            self.position_texture.write(self.position_buffer)  # GPU-side copy (pixel unpack buffer)
            self.position_texture.use(0)
            self.corner_texture.use(1)
            uniform(self.normals_program, "u_positions").value = 0
            uniform(self.normals_program, "u_corners").value = 1
        self.normals_vao.transform(self.normal_buffer, mode=moderngl.POINTS, vertices=self.n_vertices)
        _restore(prev)

    def wrinkle_pass(self) -> None:
        """Transform feedback of ``wrinkles.vert``: each vertex's wrinkle amplitude per slot for the current
        state into the wrinkle buffer (facecore.wrinkles.vertex_weights is its reference)."""
        assert self._controls is not None
        uniform(self.wrinkle_program, "u_wcontrols").write(wrinkle_controls(self._controls).tobytes())
        prev = self.ctx.fbo
        self._tiny.use()
        self.wrinkle_vao.transform(self.wrinkle_buffer, mode=moderngl.POINTS, vertices=self.n_vertices)
        _restore(prev)

    def wrinkle_amplitudes(self) -> F64:
        """(V, 4) the wrinkle amplitude per slot, read back from the wrinkle buffer."""
        self.ensure_deformed()
        raw = self.wrinkle_buffer.read(size=self.n_vertices * 16)
        out: F64 = np.frombuffer(raw, dtype=np.float32).reshape(-1, 4).astype(np.float64)
        return out

    def positions(self) -> F64:
        """Deformed positions (V, 3) float64, read back from the position buffer (hi + lo: with fp64 they
        match facecore.deform to ~1e-12 m)."""
        self.ensure_deformed()
        raw = self.position_buffer.read(size=self.n_vertices * 24)
        pair = np.frombuffer(raw, dtype=np.float32).reshape(-1, 2, 3).astype(np.float64)
        out: F64 = pair[:, 0] + pair[:, 1]
        return out

    def normals(self) -> F64:
        """Unit normals (V, 3) of the deformed surface, read back from the normal buffer."""
        self.ensure_deformed()
        raw = self.normal_buffer.read(size=self.n_vertices * 16)
        out: F64 = np.frombuffer(raw, dtype=np.float32).reshape(-1, 4)[:, :3].astype(np.float64)
        return out

    def vertex_position(self, i: int) -> F64:
        """One deformed vertex, read without copying the whole buffer."""
        self.ensure_deformed()
        raw = self.position_buffer.read(size=24, offset=24 * int(i))
        pair = np.frombuffer(raw, dtype=np.float32).reshape(2, 3).astype(np.float64)
        out: F64 = pair[0] + pair[1]
        return out

    # ------------------------------------------------------------------------------------ drawing

    def render_target(self, size: tuple[int, int]) -> RenderTarget:
        """The renderer's own framebuffers at ``size`` (w, h), made again when the size changes. Code that
        draws into them itself (not through :meth:`draw`) must call :meth:`invalidate` after, or the next
        draw may repaint only part of its picture."""
        if self._target is not None and self._target.size == size:
            return self._target
        self._drawn = None  # a new target holds no picture
        if self._target is not None:
            self._target.release()
        ctx = self.ctx
        color = ctx.texture(size, 4)
        ids = ctx.texture(size, 1, dtype="i4")
        world = ctx.texture(size, 4, dtype="f4")
        for t in (ids, world):
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        depth = ctx.depth_renderbuffer(size)
        self._target = RenderTarget(size, color, ids, world, depth,
                               ctx.framebuffer([color], depth), ctx.framebuffer([color, ids, world], depth))
        return self._target

    @property
    def color_texture(self) -> moderngl.Texture | None:
        """The RGBA8 texture the last :meth:`draw` rendered into (GL bottom-up rows)."""
        return None if self._target is None else self._target.color

    def draw(self, camera: Camera, size: tuple[int, int], *, overlays: Iterable[str] = (),
             wireframe: bool = False, pick: bool = False, highlight: str | None = None,
             background: tuple[Sequence[float], Sequence[float]] | None = ((0.36, 0.38, 0.42), (0.16, 0.17, 0.19)),
             framebuffer: moderngl.Framebuffer | None = None) -> moderngl.Texture | None:
        """Draw the current state seen by ``camera`` at ``size`` (w, h) pixels.

        Renders into the renderer's own texture (returned; show it in the studio with
        ``imgui.image(ImTextureRef(tex.glo), size, uv0=(0, 1), uv1=(1, 0))``), or into ``framebuffer`` if
        given (then None is returned and picking is unavailable). ``overlays``: any of :data:`OVERLAYS`;
        ``highlight``: a muscle or sphincter name drawn brighter; ``pick``: also write triangle ids and
        world positions for :meth:`pick`; ``background``: (top, bottom) linear RGB or None to keep the
        transparent black.
        The caller's framebuffer binding is restored afterwards.
        """
        w, h = int(size[0]), int(size[1])
        if w <= 0 or h <= 0:
            raise ValueError(f"draw size must be positive, got {size}")
        self.ensure_deformed()
        ctx = self.ctx
        prev = ctx.fbo
        overlays = tuple(overlays)
        for o in overlays:
            if o not in OVERLAYS:
                raise ValueError(f"unknown overlay {o!r}; expected any of {', '.join(OVERLAYS)}")
        target = None if framebuffer is not None else self.render_target((w, h))
        color_fbo = framebuffer if framebuffer is not None else target.fbo_color if target is not None else None
        assert color_fbo is not None
        mesh_fbo = target.fbo_pick if (target is not None and pick) else color_fbo
        self._picked = target is not None and pick
        aspect = w / h
        view = camera.view()
        mvp = camera.projection(aspect) @ view  # camera.view_projection, the view made once
        wrinkled = self.wrinkled()
        progs = self.shade_programs

        # 0. Everything but the vertices the same as at the last draw into this target: repaint only the
        # rectangle the changed vertices touch (app/render/partial.py), or nothing at all.
        key = (Camera.gl_bytes(mvp), Camera.gl_bytes(view), (w, h), pick, wrinkled, self.cull,
               tuple(self.key_light), None if background is None else tuple(tuple(map(float, c)) for c in background),
               overlays, highlight, wireframe)
        can = self.partial and target is not None and not wireframe and not overlays
        screen = project(self._p64, mvp, (w, h)) if can and self._p64 is not None else None
        rect: tuple[int, int, int, int] | None | str = "all"
        if (screen is not None and self._drawn is not None and self._drawn[0] == key and self._drawn[1] is not None
                and self._changed is not None):
            rect = dirty_rect(self._draw_corners, self._changed, self._drawn[1], screen, (w, h))
        # What this draw leaves in the target is known once it is done (an exception in between leaves none).
        self._drawn = None
        self._changed = None if screen is None else np.zeros(self.n_vertices, dtype=bool)
        done = None if target is None or screen is None else (key, screen)
        if rect is None:
            self.last_draw, self.last_rect = "kept", None
            self.draw_counts["kept"] += 1
            self._drawn = done
            _restore(prev)
            return None if target is None else target.color
        if not isinstance(rect, str):
            self.last_draw, self.last_rect = "partial", rect
            self.draw_counts["partial"] += 1
            self.draw_counts["partial_pixels"] += rect[2] * rect[3]
            assert target is not None and screen is not None
            self._draw_partial(target, rect, screen, mvp, view, wrinkled, pick, background)
            self._drawn = done
            _restore(prev)
            return target.color
        self.last_draw, self.last_rect = "full", None
        self.draw_counts["full"] += 1

        # 1. Clear; backdrop.
        self._clear(color_fbo, (w, h), target.fbo_pick if target is not None and pick else None, background, None)

        # 2. The mesh, shaded (and its ids when picking).
        mesh_fbo.use()
        ctx.viewport = (0, 0, w, h)
        self._mesh_state(progs, mvp, view)
        if wireframe:
            ctx.polygon_offset = (1.0, 1.0)
        self._render_mesh(wrinkled, blend_clear=True)
        ctx.polygon_offset = (0.0, 0.0)

        # 3. Wireframe on top of the surface it belongs to.
        if wireframe:
            color_fbo.use()
            ctx.wireframe = True
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            for prog in progs:
                uniform(prog, "u_mode").value = 1
                uniform(prog, "u_wire_color").value = (0.05, 0.08, 0.12, 0.45)
            self._render_mesh(wrinkled, blend_clear=False)
            ctx.wireframe = False
            for prog in progs:
                uniform(prog, "u_mode").value = 0

        # 4. Overlays, always visible (origins lie under the skin).
        if overlays:
            color_fbo.use()
            if self.overlays.vao is not None:
                self._sync_controls(self.overlay_program)
                self.overlays.draw(mvp, overlays, highlight, h)

        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.enable(moderngl.DEPTH_TEST)
        self._drawn = done
        _restore(prev)
        return None if target is None else target.color

    def _mesh_state(self, progs: Iterable[moderngl.Program], mvp: F64, view: F64) -> None:
        """Depth test, culling and the shading programs' per-draw uniforms for the mesh pass (the
        view-projection and view matrices (4, 4))."""
        ctx = self.ctx
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.BLEND)
        if self.cull:
            ctx.enable(moderngl.CULL_FACE)
            ctx.front_face = "ccw"
            ctx.cull_face = "back"
        else:
            ctx.disable(moderngl.CULL_FACE)
        mvp_b, view_b = Camera.gl_bytes(mvp), Camera.gl_bytes(view)
        key_dir = tuple(key_light_direction(*self.key_light[:2]))
        for prog in progs:
            uniform(prog, "u_mvp").write(mvp_b)
            uniform(prog, "u_view").write(view_b)
            uniform(prog, "u_mode").value = 0
            uniform(prog, "u_key_dir").value = key_dir
            uniform(prog, "u_key_gain").value = float(self.key_light[2])

    def _render_mesh(self, wrinkled: bool, *, blend_clear: bool,
                     subset: tuple[NDArray[np.int64], F64, F64] | None = None) -> None:
        """The drawn triangles in their three ranges of the index buffer: the opaque ones no wrinkle region
        reaches (always the plain program), the opaque ones one can reach (the wrinkle program while
        ``wrinkled``), then, blended and without depth writes, the transparent ones. ``subset``: a
        partial redraw's triangles (their places in the whole order, sorted; already in the subset index
        buffer) with the view and view-projection matrices; a range of them without eye or hair triangles is
        drawn with the lean shading (shade.frag's MIEN_LEAN), and their ids come from the id texture
        (u_prim_lookup)."""
        cuts = self._cuts  # per range (plain, wrinkled, transparent): its lean triangles, then the rest
        if subset is not None:
            cuts = tuple(int(v) for v in np.searchsorted(subset[0], cuts))
        plan = []
        for k in range(6):
            a, b = cuts[k], cuts[k + 1]
            if b <= a:
                continue
            prog, vao = self._variant(wrinkled and k >= 2, k % 2 == 0, subset is not None)
            plan.append((k >= 4, a, b, prog, vao))
        progs = {id(p): p for _, _, _, p, _ in plan}.values()
        if subset is not None:
            self._mesh_state(progs, subset[2], subset[1])  # (mvp, view)
        for prog in progs:
            self._bind_surface(prog)
            if "u_prim_lookup" in prog:
                uniform(prog, "u_prim_lookup").value = 0 if subset is None else 1
        for clear, a, b, prog, vao in plan:
            if clear and blend_clear:
                self.ctx.enable(moderngl.BLEND)
                self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
                self.ctx.depth_mask = False
            if "u_prim_offset" in prog:
                uniform(prog, "u_prim_offset").value = a  # gl_PrimitiveID restarts at every draw call
            vao.render(moderngl.TRIANGLES, vertices=3 * (b - a), first=3 * a)
            if clear and blend_clear:
                self.ctx.depth_mask = True
                self.ctx.disable(moderngl.BLEND)

    def _variant(self, wrinkled: bool, lean: bool, subset: bool) -> tuple[moderngl.Program, moderngl.VertexArray]:
        """The program and vertex array of one draw call: with the wrinkles or not, the lean shading or
        the whole, over the index buffer or the partial redraw's (those vertex arrays made on first use)."""
        if not lean and not subset:
            return (self.wrinkle_shade_program, self.wrinkle_draw_vao) if wrinkled else (self.shade_program,
                                                                                      self.draw_vao)
        key = (wrinkled, lean, subset)
        got = self._variants.get(key)
        if got is not None:
            return got
        prog = ((self.lean_wrinkle_shade_program if lean else self.wrinkle_shade_program) if wrinkled
                else (self.lean_shade_program if lean else self.shade_program))
        index = self._subset_objects()[0] if subset else self.index_buffer
        vao = self.ctx.vertex_array(prog, self._draw_attrs[1 if wrinkled else 0], index_buffer=index,
                                    index_element_size=4)
        self._variants[key] = (prog, vao)
        return prog, vao

    def _draw_partial(self, target: RenderTarget, rect: tuple[int, int, int, int], screen: Screen, mvp: F64,
                      view: F64, wrinkled: bool, pick: bool,
                      background: tuple[Sequence[float], Sequence[float]] | None) -> None:
        """Repaint ``rect`` (x, y, w, h, GL pixels) of the last picture: cleared as :meth:`draw` clears
        the whole, the backdrop, then every drawn triangle that reaches into it, in the index buffer's
        order, all clipped to it by the scissor."""
        ctx = self.ctx
        sel = triangles_in(self._draw_corners, screen, rect, cull_back=self.cull)  # positions in the draw order, sorted
        self.draw_counts["partial_triangles"] += len(sel)
        buf, ids = self._subset_objects()
        if len(sel):
            buf.write(self._draw_index[sel].tobytes())
        if pick and len(sel):
            rows = -(-len(sel) // TEXTURE_WIDTH)
            padded = np.zeros(rows * TEXTURE_WIDTH, dtype=np.int32)
            padded[: len(sel)] = sel
            ids.write(padded.tobytes(), viewport=(0, 0, TEXTURE_WIDTH, rows))
            ids.use(PRIM_ID_UNIT)
        fbos = (target.fbo_color, target.fbo_pick)
        try:
            for f in fbos:
                f.scissor = rect
            self._clear(target.fbo_color, target.size, target.fbo_pick if pick else None, background, rect)
            mesh_fbo = target.fbo_pick if pick else target.fbo_color
            mesh_fbo.use()
            ctx.viewport = (0, 0, *target.size)
            if len(sel):
                self._render_mesh(wrinkled, blend_clear=True, subset=(sel, view, mvp))
        finally:
            for f in fbos:
                f.scissor = None  # type: ignore[assignment]  # moderngl's stub says a tuple; None is the whole
            ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
            ctx.enable(moderngl.DEPTH_TEST)

    def _clear(self, color_fbo: moderngl.Framebuffer, size: tuple[int, int], pick_fbo: moderngl.Framebuffer | None,
               background: tuple[Sequence[float], Sequence[float]] | None,
               rect: tuple[int, int, int, int] | None) -> None:
        """Clear the picture (only ``rect`` of it, when given: the scissor of the partial redraw) and draw
        the backdrop; ``pick_fbo``: zero its ids (0 = background) and world positions too (a float clear
        of 0 is integer 0 as well). Leaves ``color_fbo`` bound with the viewport ``size`` (w, h)."""
        ctx = self.ctx
        if pick_fbo is not None:
            pick_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0, viewport=rect)
        color_fbo.use()
        ctx.viewport = (0, 0, *size)
        if background is not None:
            bottom = [float(x) for x in background[1]]
            color_fbo.clear(bottom[0], bottom[1], bottom[2], 1.0, depth=1.0, viewport=rect)
            ctx.disable(moderngl.DEPTH_TEST)
            uniform(self.background_program, "u_top").value = tuple(background[0])
            uniform(self.background_program, "u_bottom").value = tuple(background[1])
            self._background_vao.render(moderngl.TRIANGLES, vertices=3)
        else:
            color_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0, viewport=rect)

    def _subset_objects(self) -> tuple[moderngl.Buffer, moderngl.Texture]:
        """The partial redraw's index buffer (room for every drawn triangle) and its id texture, made on
        the first partial redraw."""
        if self._subset is None:
            n = max(len(self._draw_index), 1)
            ids = self.ctx.texture((TEXTURE_WIDTH, _texture_rows(n)), 1, dtype="i4")
            ids.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._subset = (self.ctx.buffer(reserve=n * 12), ids)
        return self._subset

    def _bind_surface(self, prog: moderngl.Program) -> None:
        """The gather path's textures (deformed positions, normals, wrinkle amplitudes, the face's own
        textures) on their units, for ``prog``."""
        if not self.gather:
            return
        assert self.position_texture is not None and self.normal_texture is not None
        self.position_texture.use(2)
        self.normal_texture.use(3)
        uniform(prog, "u_positions").value = 2
        uniform(prog, "u_normals").value = 3
        if self.wrinkle_texture is not None and "u_wrinkle_amp" in prog:
            self.wrinkle_texture.use(5)
            uniform(prog, "u_wrinkle_amp").value = 5
        if self.texture_array is not None:
            self.texture_array.use(4)
        if "u_textures" in prog:
            uniform(prog, "u_textures").value = 4

    def read_image(self) -> NDArray[np.uint8]:
        """The last :meth:`draw` into the renderer's own texture as (H, W, 3) uint8, top row first."""
        if self._target is None:
            raise RuntimeError("nothing drawn yet")
        w, h = self._target.size
        raw = self._target.color.read()
        img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 4)[::-1, :, :3]
        return np.ascontiguousarray(img)

    def pick_images(self) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
        """What the last ``draw(..., pick=True)`` wrote at every pixel, top row first: the face's triangle
        (H, W) (-1 over the background; the buffer itself holds places in the draw order) and the
        deformed world position (H, W, 3)."""
        t = self._target
        if t is None or not getattr(self, "_picked", False):
            raise RuntimeError("pick_images() needs a previous draw(..., pick=True) into the renderer's texture")
        w, h = t.size
        raw = np.frombuffer(t.fbo_pick.read(components=1, attachment=1, dtype="i4"), dtype=np.int32)
        place = raw.reshape(h, w)[::-1].astype(np.int64) - 1
        tri = np.full(place.shape, -1, dtype=np.int64)
        hit = (place >= 0) & (place < len(self._draw_triangles))
        tri[hit] = self._draw_triangles[place[hit]]
        world = np.frombuffer(t.fbo_pick.read(components=4, attachment=2, dtype="f4"), dtype=np.float32)
        return tri, np.ascontiguousarray(world.reshape(h, w, 4)[::-1, :, :3])

    def pick(self, x_px: float, y_px: float) -> Pick | None:
        """What the last ``draw(..., pick=True)`` showed under pixel (x, y), y from the top (mouse
        coordinates): the triangle, its nearest vertex and the deformed hit point; None over background."""
        t = self._target
        if t is None or not getattr(self, "_picked", False):
            raise RuntimeError("pick() needs a previous draw(..., pick=True) into the renderer's texture")
        w, h = t.size
        x, y = int(x_px), int(y_px)
        if not (0 <= x < w and 0 <= y < h):
            return None
        gy = h - 1 - y  # GL rows run bottom-up
        vp = (x, gy, 1, 1)
        tri = int(np.frombuffer(t.fbo_pick.read(vp, components=1, attachment=1, dtype="i4"), dtype=np.int32)[0]) - 1
        if tri < 0 or tri >= len(self._draw_triangles):
            return None
        tri = int(self._draw_triangles[tri])  # the draw order back to the face's triangle
        raw = t.fbo_pick.read(vp, components=4, attachment=2, dtype="f4")
        hit = np.frombuffer(raw, dtype=np.float32)[:3].astype(np.float64)
        corners = self.face.faces[tri]
        pts = np.stack([self.vertex_position(int(v)) for v in corners])
        vi = int(corners[int(np.argmin(np.linalg.norm(pts - hit, axis=1)))])
        assert self.face.labels is not None
        label = int(self.face.labels[vi])
        return Pick(tri, vi, hit, PARTS[label] if 0 <= label < len(PARTS) else "skin")

    # ------------------------------------------------------------------------------------ lifetime

    def release(self) -> None:
        """Free every GL object this renderer made (the context stays)."""
        if self._target is not None:
            self._target.release()
            self._target = None
        objs: list[Any] = [self.deform_vao, self.normals_vao, self.draw_vao, self._background_vao,
                           self.rig_buffer, self.position_buffer, self.normal_buffer, self.material_buffer,
                           self.index_buffer, self.adjacency_buffer, self.ring_buffer, self._tiny,
                           self.deform_program, self.normals_program, self.shade_program, self.overlay_program,
                           self.background_program, self.wrinkle_vao, self.wrinkle_program,
                           self.wrinkle_draw_vao, self.wrinkle_shade_program, self.wrinkle_mask_buffer,
                           self.wrinkle_buffer, self.wrinkle_phase_buffer]
        objs += [t for t in (self.corner_texture, self.position_texture, self.normal_texture, self.texture_array,
                             self.wrinkle_texture)
                 if t is not None]
        objs += self.draw_buffers
        objs += [vao for _, vao in self._variants.values()]
        objs += [self.lean_shade_program, self.lean_wrinkle_shade_program]
        self._variants = {}
        if self._subset is not None:
            objs += list(self._subset)
            self._subset = None
        for o in objs:
            o.release()
        self.overlays.release()


# CREASE_GAIN, MATERIALS, part_material, fan_lists, OVERLAYS and uniform lived here before the split into
# materials / topology / overlays / glutil; callers that import them from here keep working.
__all__ = ["CREASE_GAIN", "MATERIALS", "OVERLAYS", "TEXTURE_WIDTH", "FaceRenderer", "Pick", "RenderTarget",
           "fan_lists", "part_material", "uniform"]
