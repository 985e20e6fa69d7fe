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

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from facecore.deform import vertex_normals
from facecore.face import PARTS, Face

from .camera import Camera
from .glsl import load_source
from .packing import DEFORM_ATTRIBUTES, DEFORM_UNIFORMS, PackedRig, controls_uniform, pack_rig

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]

#: Texture rows for vertex data read in shaders (positions, triangle corners); 4096 fits every GL 3.3.
TEXTURE_WIDTH = 4096
MAX_PARTS = 16
#: Crease darkening: (strength at the deepest creases, crease value where it is reached).
CREASE_GAIN = (0.38, 0.12)

#: Overlay layers :meth:`FaceRenderer.draw` accepts.
OVERLAYS: tuple[str, ...] = ("muscles", "zones", "sphincters", "points")

KIND_SKIN, KIND_EYE, KIND_TEETH, KIND_CAVITY, KIND_WET, KIND_HAIR = range(6)

#: Part name -> (shading model, albedo in sRGB). A part the head adds that is not listed is matched by
#: :func:`part_material` on its name.
MATERIALS: dict[str, tuple[int, tuple[float, float, float]]] = {
    "skin": (KIND_SKIN, (0.84, 0.60, 0.49)),
    "lids": (KIND_SKIN, (0.80, 0.56, 0.47)),
    "lips": (KIND_SKIN, (0.74, 0.42, 0.40)),
    "eye_l": (KIND_EYE, (0.93, 0.91, 0.88)),
    "eye_r": (KIND_EYE, (0.93, 0.91, 0.88)),
    "sclera": (KIND_EYE, (0.93, 0.91, 0.88)),
    "iris": (KIND_EYE, (0.30, 0.40, 0.45)),
    "pupil": (KIND_EYE, (0.02, 0.02, 0.02)),
    "upper_teeth": (KIND_TEETH, (0.93, 0.90, 0.82)),
    "lower_teeth": (KIND_TEETH, (0.92, 0.89, 0.80)),
    "gums": (KIND_WET, (0.80, 0.42, 0.42)),
    "mouth": (KIND_CAVITY, (0.42, 0.16, 0.16)),
    "tongue": (KIND_WET, (0.80, 0.40, 0.40)),
}


def part_material(name: str) -> tuple[int, tuple[float, float, float]]:
    """Shading model and sRGB albedo for a part name (``PARTS`` may grow with the head)."""
    if name in MATERIALS:
        return MATERIALS[name]
    low = name.lower()
    for key, mat in (("teeth", MATERIALS["upper_teeth"]), ("tooth", MATERIALS["upper_teeth"]),
                     ("eye", MATERIALS["eye_l"]), ("sclera", MATERIALS["sclera"]), ("iris", MATERIALS["iris"]),
                     ("pupil", MATERIALS["pupil"]), ("tongue", MATERIALS["tongue"]), ("gum", MATERIALS["gums"]),
                     ("mouth", MATERIALS["mouth"]), ("lip", MATERIALS["lips"]), ("lid", MATERIALS["lids"])):
        if key in low:
            return mat
    if any(k in low for k in ("brow", "hair", "lash")):
        return KIND_HAIR, (0.25, 0.17, 0.12)
    return MATERIALS["skin"]


@dataclass
class Pick:
    """What lies under a pixel: the triangle, its vertex nearest the hit, and the hit point (deformed)."""

    triangle: int
    vertex: int
    position: F64
    part: str


@dataclass
class _Target:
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


def fan_lists(faces: NDArray[np.integer], n_vertices: int) -> tuple[NDArray[np.int32], NDArray[np.int32]]:
    """Each vertex's triangles as fans, for the normal pass.

    Returns ``adjacency`` (V, 2) int32 = (first entry, number of entries) per vertex and ``ring`` (E,)
    int32: for each vertex, its one-ring in winding order, fan after fan. Consecutive entries (a, b) of a
    fan are the other two corners of one triangle, so ``cross(p[a] - p[v], p[b] - p[v])`` is that
    triangle's area-weighted normal; -1 separates fans. A closed fan of k triangles takes k + 1 entries
    (its first vertex again at the end), so every neighbour is read about once, not twice as a list of
    triangles would. Vertices where the mesh is not a manifold (an edge used twice in the same direction,
    degenerate triangles) get one two-entry fan per triangle, which is always right.
    """
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n = int(n_vertices)
    owner = f.reshape(-1)
    nb = np.roll(f, -1, axis=1).reshape(-1)  # the corner after the owner in winding order
    pc = np.roll(f, -2, axis=1).reshape(-1)  # and the one after that
    n_corners = len(owner)
    # 1. The triangle after corner i around its owner is the one whose `nb` is i's `pc`.
    key = owner * n + nb
    order = np.argsort(key, kind="stable")
    skey = key[order]
    bad = np.zeros(n, dtype=bool)
    same = np.flatnonzero(skey[1:] == skey[:-1])
    bad[owner[order[same]]] = True
    bad[owner[(owner == nb) | (owner == pc) | (nb == pc)]] = True
    qkey = owner * n + pc
    pos = np.clip(np.searchsorted(skey, qkey), 0, max(n_corners - 1, 0))
    found = skey[pos] == qkey if n_corners else np.zeros(0, dtype=bool)
    nxt = np.where(found, order[pos], -1)
    good = ~bad[owner]
    nxt[~good | (nxt >= 0) & ~good[np.maximum(nxt, 0)]] = -1
    # 2. Walk the fans: first the open ones (a corner nothing leads to), then what is left are closed fans.
    has_pred = np.zeros(n_corners, dtype=bool)
    has_pred[nxt[nxt >= 0]] = True
    fan_of = np.full(n_corners, -1, dtype=np.int64)
    rank = np.zeros(n_corners, dtype=np.int64)
    fan_start: list[NDArray[np.int64]] = []
    fan_len: list[NDArray[np.int64]] = []
    n_fans = 0

    def walk(starts: NDArray[np.int64]) -> None:
        nonlocal n_fans
        ids = np.arange(n_fans, n_fans + len(starts))
        n_fans += len(starts)
        length = np.zeros(len(starts), dtype=np.int64)
        cur, live = starts.copy(), np.arange(len(starts))
        step = 0
        while live.size:
            fan_of[cur] = ids[live]
            rank[cur] = step
            length[live] += 1
            step += 1
            cur = nxt[cur]
            keep = (cur >= 0) & (cur != starts[live])
            keep[keep] &= fan_of[cur[keep]] < 0
            cur, live = cur[keep], live[keep]
        fan_start.append(starts)
        fan_len.append(length)

    open_starts = np.flatnonzero(good & ~has_pred)
    if open_starts.size:
        walk(open_starts)
    while True:
        left = np.flatnonzero(good & (fan_of < 0))
        if left.size == 0:
            break
        # One start per vertex per round (a manifold vertex has one closed fan; more rounds otherwise).
        _, first = np.unique(owner[left], return_index=True)
        walk(left[first])
    # Non-manifold vertices: every triangle its own fan of one.
    lone = np.flatnonzero(~good)
    if lone.size:
        ids = np.arange(n_fans, n_fans + lone.size)
        n_fans += lone.size
        fan_of[lone] = ids
        fan_start.append(lone)
        fan_len.append(np.ones(lone.size, dtype=np.int64))
    starts = np.concatenate(fan_start) if fan_start else np.zeros(0, dtype=np.int64)
    lengths = np.concatenate(fan_len) if fan_len else np.zeros(0, dtype=np.int64)
    # 3. Lay the fans out vertex by vertex: [-1 before every fan but a vertex's first] b0, c0, c1, ...
    fan_owner = owner[starts]
    by_vertex = np.argsort(fan_owner, kind="stable")
    new_id = np.empty(n_fans, dtype=np.int64)
    new_id[by_vertex] = np.arange(n_fans)
    fo = fan_owner[by_vertex]
    fl = lengths[by_vertex]
    lead = np.ones(n_fans, dtype=np.int64)
    if n_fans:
        lead[0] = 0
        lead[1:] = fo[1:] == fo[:-1]
        lead[np.r_[True, fo[1:] != fo[:-1]]] = 0
    size = lead + fl + 1
    offset = np.concatenate([[0], np.cumsum(size)[:-1]]) if n_fans else np.zeros(0, dtype=np.int64)
    ring = np.full(int(size.sum()), -1, dtype=np.int64)
    ring[offset + lead] = nb[starts[by_vertex]]
    at = offset[new_id[fan_of]] + lead[new_id[fan_of]] + 1 + rank
    ring[at] = pc
    count = np.bincount(fo, weights=size, minlength=n).astype(np.int64)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    adjacency = np.stack([first, count], axis=1).astype(np.int32)
    return adjacency, ring.astype(np.int32)


def rig_format(used: Iterable[str]) -> tuple[str, list[str]]:
    """moderngl buffer format for the interleaved rig buffer when a program reads only the attributes
    ``used``: the others become padding. Returns (format, attribute names in order)."""
    used = set(used)
    parts, names = [], []
    for name, fmt in DEFORM_ATTRIBUTES.items():
        if name in used:
            parts.append(fmt)
            names.append(name)
        else:
            parts.append(f"{4 * int(fmt[0])}x")
    return " ".join(parts), names


def uniform(prog: moderngl.Program, name: str) -> moderngl.Uniform:
    """The uniform ``name`` of ``prog`` (a program also holds attributes and blocks under the same
    subscript, hence the check); a name the program does not declare raises KeyError."""
    u = prog[name]
    assert isinstance(u, moderngl.Uniform), f"{name} is a {type(u).__name__}, not a uniform"
    return u


def _restore(fbo: moderngl.Framebuffer | None) -> None:
    """Re-bind the caller's framebuffer, unless it has been released meanwhile."""
    if fbo is not None and type(fbo.mglo).__name__ != "InvalidObject":
        fbo.use()


def _texture_rows(n: int) -> int:
    return max(1, math.ceil(n / TEXTURE_WIDTH))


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
        self._defines: dict[str, object] = {"MIEN_FP64": 1} if self.fp64 else {}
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
        self._target: _Target | None = None
        self._program_rev: dict[int, int] = {}
        self._heavy: dict[str, Any] | None = None
        #: Cull back faces in the mesh pass: half the rasterisation on a closed, outward-wound head.
        self.cull = True

        # 1. Programs: deformation and normal passes (transform feedback), drawing, overlays, backdrop.
        d = self._defines
        self.deform_program = ctx.program(vertex_shader=load_source("deform.vert", d),
                                          varyings=("v_position", "v_position_lo"))
        self.normals_program = ctx.program(vertex_shader=load_source("normals.vert",
                                                                     {"MIEN_SSBO": 1} if self.ssbo else {}),
                                           varyings=("v_normal", "v_crease"))
        self.shade_program = ctx.program(vertex_shader=load_source("shade.vert"),
                                         fragment_shader=load_source("shade.frag"))
        self.overlay_program = ctx.program(vertex_shader=load_source("overlay.vert", d),
                                           fragment_shader=load_source("overlay.frag"))
        self.background_program = ctx.program(vertex_shader=load_source("background.vert"),
                                              fragment_shader=load_source("background.frag"))
        self._write_rig(self.deform_program)

        # 2. Buffers. The position buffer holds (hi, lo) float triples per vertex (24 bytes), padded to
        # whole texture rows so it can be copied into the position texture the normal pass reads.
        rig_rows = self.packed.interleaved()
        self.rig_buffer = ctx.buffer(rig_rows.tobytes())
        self.position_buffer = ctx.buffer(reserve=self._rows * TEXTURE_WIDTH * 12)  # = 24 bytes per vertex
        self.normal_buffer = ctx.buffer(reserve=max(n, 1) * 16)  # normal (3) + crease (1) per vertex
        assert face.labels is not None
        self.material_buffer = ctx.buffer(self._materials().tobytes())
        self.index_buffer = ctx.buffer(np.ascontiguousarray(face.faces, dtype=np.int32).tobytes())
        adjacency, ring = fan_lists(face.faces, n)
        self.adjacency_buffer = ctx.buffer(adjacency.tobytes())
        self.ring_buffer = ctx.buffer(ring.tobytes() if len(ring) else b"\xff\xff\xff\xff")
        self.corner_texture: moderngl.Texture | None = None
        self.position_texture: moderngl.Texture | None = None
        if not self.ssbo:
            # Without storage buffers: the ring two entries per RG32I texel, positions copied into a texture.
            c_rows = _texture_rows((len(ring) + 1) // 2 + 1)
            padded = np.full(c_rows * TEXTURE_WIDTH * 2, -1, dtype=np.int32)
            padded[: len(ring)] = ring
            self.corner_texture = ctx.texture((TEXTURE_WIDTH, c_rows), 2, padded.tobytes(), dtype="i4")
            self.position_texture = ctx.texture((TEXTURE_WIDTH, self._rows), 3, dtype="f4")
            for tex in (self.corner_texture, self.position_texture):
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)

        # 3. Vertex arrays.
        fmt = " ".join(DEFORM_ATTRIBUTES.values())
        self.deform_vao = ctx.vertex_array(self.deform_program, [(self.rig_buffer, fmt, *DEFORM_ATTRIBUTES)])
        self.normals_vao = ctx.vertex_array(self.normals_program, [
            (self.adjacency_buffer, "2i", "in_adjacency"),
            (self.position_buffer, "3f 3f", "in_hi", "in_lo")])
        stride_rest = 4 * (sum(int(f[0]) for f in DEFORM_ATTRIBUTES.values()) - 3)  # after in_rest
        self.draw_vao = ctx.vertex_array(
            self.shade_program,
            [(self.position_buffer, "3f 12x", "in_position"), (self.normal_buffer, "3f 1f", "in_normal", "in_crease"),
             (self.rig_buffer, f"3f {stride_rest}x", "in_rest"), (self.material_buffer, "2i", "in_material")],
            index_buffer=self.index_buffer, index_element_size=4)
        self._tiny = ctx.simple_framebuffer((1, 1))
        self._background_vao = ctx.vertex_array(self.background_program, [])

        # 4. Materials and overlay geometry (rest data; they deform in the overlay shader).
        self._write_materials(self.shade_program)
        self._overlay_vao, self._overlay_ranges = self._build_overlays()

    # ------------------------------------------------------------------------------------ uniforms

    def _write_rig(self, prog: moderngl.Program) -> None:
        for name in DEFORM_UNIFORMS:
            if name in prog:  # the compiler may drop a uniform a variant does not use
                prog[name].write(self.packed.uniforms[name].tobytes())  # type: ignore[union-attr]
        if self._controls is not None and "u_controls" in prog:
            prog["u_controls"].write(self._controls.tobytes())  # type: ignore[union-attr]
        self._program_rev[id(prog)] = self.revision

    def _sync_controls(self, prog: moderngl.Program) -> None:
        """Bring a program's u_controls up to date (a uniform write only when the state changed)."""
        if self._program_rev.get(id(prog), -1) != self.revision and self._controls is not None:
            if "u_controls" in prog:
                prog["u_controls"].write(self._controls.tobytes())  # type: ignore[union-attr]
            self._program_rev[id(prog)] = self.revision

    def _materials(self) -> NDArray[np.int32]:
        """(V, 2) int32 per vertex: part label and eye slot (0, 1 in rig.eyes order) for eye-shaded
        vertices, -1 elsewhere. The slot comes from the rig's eye weights, not the label, so any labelling
        (eye_l / eye_r, or sclera / iris / pupil for both eyes) works."""
        face = self.face
        assert face.labels is not None
        out = np.full((face.n_vertices, 2), -1, dtype=np.int32)
        out[:, 0] = np.clip(face.labels, 0, MAX_PARTS - 1)
        kinds = np.array([part_material(p)[0] for p in PARTS[:MAX_PARTS]] + [KIND_SKIN] * (MAX_PARTS - len(PARTS)))
        is_eye = kinds[out[:, 0]] == KIND_EYE
        for k, e in enumerate(face.rig.eyes.values()):
            out[is_eye & (np.asarray(e.weights) > 0.5), 1] = k
        return out

    def _eye_geometry(self) -> tuple[F64, F64, tuple[float, float]]:
        """Eye centres (2, 3), rest gaze directions (2, 3) and the iris / pupil angular radii: measured on
        the mesh when it labels iris and pupil (the head does), else an average human eye."""
        face = self.face
        centres = np.zeros((2, 3))
        forward = np.tile([0.0, 0.0, 1.0], (2, 1))
        for k, e in enumerate(face.rig.eyes.values()):
            centres[k] = e.centre
            # +pitch looks up and +yaw to the subject's left (right-handed about the stored axes), so the
            # rest gaze is yaw_axis x pitch_axis (+z on a face looking down +z).
            fwd = np.cross(e.yaw_axis, e.pitch_axis)
            if np.linalg.norm(fwd) > 1e-9:
                forward[k] = fwd / np.linalg.norm(fwd)
        iris, pupil = 0.543, 0.173  # asin(6 / 11.6), asin(2 / 11.6): 12 mm iris, 4 mm pupil
        mats = self._materials()
        if face.rig.eyes and "iris" in PARTS and "sclera" in PARTS:
            polar = np.full(face.n_vertices, np.nan)
            for k in range(len(face.rig.eyes)):
                sel = mats[:, 1] == k
                d = face.rest[sel] - centres[k]
                polar[sel] = np.arccos(np.clip((d @ forward[k]) / np.linalg.norm(d, axis=1), -1, 1))
            lab = face.labels
            edges = []
            for inner, outer in (("iris", "sclera"), ("pupil", "iris")):
                a = polar[(lab == PARTS.index(inner)) & np.isfinite(polar)]
                b = polar[(lab == PARTS.index(outer)) & np.isfinite(polar)]
                edges.append(0.5 * (a.max() + b.min()) if a.size and b.size else None)
            iris = edges[0] if edges[0] is not None else iris
            pupil = edges[1] if edges[1] is not None else pupil
        return centres, forward, (float(iris), float(pupil))

    def _write_materials(self, prog: moderngl.Program) -> None:
        kinds = np.zeros(MAX_PARTS, dtype=np.int32)
        colors = np.tile(np.array(MATERIALS["skin"][1], dtype=np.float32), (MAX_PARTS, 1))
        for i, name in enumerate(PARTS[:MAX_PARTS]):
            kind, col = part_material(name)
            kinds[i], colors[i] = kind, col
        centres, forward, (iris, pupil) = self._eye_geometry()
        front, depth = self._mouth_front()
        values: dict[str, bytes] = {
            "u_part_kind": kinds.tobytes(), "u_part_color": colors.tobytes(),
            "u_eye_centre_rest": centres.astype(np.float32).tobytes(),
            "u_eye_forward": forward.astype(np.float32).tobytes(),
            "u_iris_pupil": np.array([iris, pupil], dtype=np.float32).tobytes(),
            "u_mouth_front": front.astype(np.float32).tobytes(), "u_mouth_depth": np.float32(depth).tobytes(),
            "u_crease_gain": np.array(CREASE_GAIN, dtype=np.float32).tobytes(),
        }
        for k, v in values.items():
            if k in prog:
                prog[k].write(v)  # type: ignore[union-attr]

    def _mouth_front(self) -> tuple[F64, float]:
        """A rest point between the lips and the depth over which the mouth interior darkens."""
        lm = self.face.landmarks
        pts = [self.face.rest[lm[k]] for k in ("2.2", "2.3", "8.1", "8.2") if k in lm]
        oris = self.face.rig.sphincters.get("orbicularis_oris")
        if pts:
            front = np.mean(pts, axis=0)
        elif oris is not None:
            front = np.asarray(oris.centre, dtype=np.float64)
        else:
            front = np.array([0.0, 0.0, float(self.face.rest[:, 2].max())])
        width = self.face.rig.jaw.mouth_width if self.face.rig.jaw is not None else 0.05
        return front, 0.35 * width

    # ------------------------------------------------------------------------------------ deformation

    def update(self, r: object) -> bool:
        """Set the face state (39,). Returns True if it differs from the last one (the deformation will run
        before the next draw or read-back), False if nothing changed (nothing is uploaded). Out-of-range
        values are clamped by the shader as facecore.deform clamps them; non-finite raises ControlError."""
        c = controls_uniform(r, fp64=self.fp64)
        if self._controls is not None and np.array_equal(c, self._controls):
            return False
        self._controls = c
        self._dirty = True
        return True

    def ensure_deformed(self) -> bool:
        """Run the deformation and normal passes if the state changed since the last run."""
        if not self._dirty:
            return False
        if self._controls is None:
            self._controls = controls_uniform(np.zeros(39), fp64=self.fp64)
        self.revision += 1
        self.deform_pass()
        self.normal_pass()
        self._dirty = False
        return True

    def deform_pass(self) -> None:
        """Transform feedback of ``deform.vert``: the current state's positions into the position buffer."""
        assert self._controls is not None
        self.deform_program["u_controls"].write(self._controls.tobytes())  # type: ignore[union-attr]
        self._program_rev[id(self.deform_program)] = self.revision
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
            self.normals_program["u_positions"].value = 0  # type: ignore[union-attr]
            self.normals_program["u_corners"].value = 1  # type: ignore[union-attr]
        self.normals_vao.transform(self.normal_buffer, mode=moderngl.POINTS, vertices=self.n_vertices)
        _restore(prev)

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

    def _ensure_target(self, size: tuple[int, int]) -> _Target:
        if self._target is not None and self._target.size == size:
            return self._target
        if self._target is not None:
            self._target.release()
        ctx = self.ctx
        color = ctx.texture(size, 4)
        ids = ctx.texture(size, 1, dtype="i4")
        world = ctx.texture(size, 4, dtype="f4")
        for t in (ids, world):
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        depth = ctx.depth_renderbuffer(size)
        self._target = _Target(size, color, ids, world, depth,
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
        target = None if framebuffer is not None else self._ensure_target((w, h))
        color_fbo = framebuffer if framebuffer is not None else target.fbo_color  # type: ignore[union-attr]
        mesh_fbo = target.fbo_pick if (target is not None and pick) else color_fbo
        self._picked = target is not None and pick
        aspect = w / h
        mvp = camera.view_projection(aspect)

        # 1. Clear; backdrop.
        color_fbo.use()
        ctx.viewport = (0, 0, w, h)
        if target is not None and pick:
            # Zero ids (0 = background) and world positions; a float clear of 0 is integer 0 as well.
            target.fbo_pick.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        if background is not None:
            bottom = [float(x) for x in background[1]]
            color_fbo.clear(bottom[0], bottom[1], bottom[2], 1.0, depth=1.0)
            ctx.disable(moderngl.DEPTH_TEST)
            self.background_program["u_top"].value = tuple(background[0])  # type: ignore[union-attr]
            self.background_program["u_bottom"].value = tuple(background[1])  # type: ignore[union-attr]
            self._background_vao.render(moderngl.TRIANGLES, vertices=3)
        else:
            color_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)

        # 2. The mesh, shaded (and its ids when picking).
        mesh_fbo.use()
        ctx.viewport = (0, 0, w, h)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.BLEND)
        if self.cull:
            ctx.enable(moderngl.CULL_FACE)
            ctx.front_face = "ccw"
            ctx.cull_face = "back"
        else:
            ctx.disable(moderngl.CULL_FACE)
        prog = self.shade_program
        prog["u_mvp"].write(Camera.gl_bytes(mvp))  # type: ignore[union-attr]
        prog["u_view"].write(Camera.gl_bytes(camera.view()))  # type: ignore[union-attr]
        prog["u_mode"].value = 0  # type: ignore[union-attr]
        if wireframe:
            ctx.polygon_offset = (1.0, 1.0)
        self.draw_vao.render(moderngl.TRIANGLES)
        ctx.polygon_offset = (0.0, 0.0)

        # 3. Wireframe on top of the surface it belongs to.
        if wireframe:
            color_fbo.use()
            ctx.wireframe = True
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
            prog["u_mode"].value = 1  # type: ignore[union-attr]
            prog["u_wire_color"].value = (0.05, 0.08, 0.12, 0.45)  # type: ignore[union-attr]
            self.draw_vao.render(moderngl.TRIANGLES)
            ctx.wireframe = False
            prog["u_mode"].value = 0  # type: ignore[union-attr]

        # 4. Overlays, always visible (origins lie under the skin).
        if overlays:
            color_fbo.use()
            self._draw_overlays(mvp, overlays, highlight, h)

        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.enable(moderngl.DEPTH_TEST)
        _restore(prev)
        return None if target is None else target.color

    def read_image(self) -> NDArray[np.uint8]:
        """The last :meth:`draw` into the renderer's own texture as (H, W, 3) uint8, top row first."""
        if self._target is None:
            raise RuntimeError("nothing drawn yet")
        w, h = self._target.size
        raw = self._target.color.read()
        img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 4)[::-1, :, :3]
        return np.ascontiguousarray(img)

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
        if tri < 0 or tri >= self.n_triangles:
            return None
        raw = t.fbo_pick.read(vp, components=4, attachment=2, dtype="f4")
        hit = np.frombuffer(raw, dtype=np.float32)[:3].astype(np.float64)
        corners = self.face.faces[tri]
        pts = np.stack([self.vertex_position(int(v)) for v in corners])
        vi = int(corners[int(np.argmin(np.linalg.norm(pts - hit, axis=1)))])
        assert self.face.labels is not None
        label = int(self.face.labels[vi])
        return Pick(tri, vi, hit, PARTS[label] if 0 <= label < len(PARTS) else "skin")

    # ------------------------------------------------------------------------------------ overlays

    def _build_overlays(self) -> tuple[moderngl.VertexArray | None, dict[str, tuple[int, int, int]]]:
        """One buffer of overlay vertices; ranges[layer] = (mode, first, count). Each vertex is
        (point (3), the 24 other deformation inputs, rgba (4)) = 31 four-byte values."""
        face = self.face
        rig = face.rig
        # Overlay points carry the same inputs as mesh vertices (without rest_lo: their precision does not
        # matter): rest 3, bits 2, masks 8, hinge weights 4 + 4, rigid weights 3 + 3 = 27 columns.
        names = [n for n in DEFORM_ATTRIBUTES if n != "in_rest_lo"]
        cols: list[NDArray[np.float32]] = []
        for name in names:
            a = self.packed.attributes[name]
            cols.append(a.view(np.float32) if a.dtype == np.uint32 else a.astype(np.float32))
        att = np.ascontiguousarray(np.hstack(cols))
        starts = np.cumsum([0] + [c.shape[1] for c in cols])
        where = {n: int(starts[i]) for i, n in enumerate(names)}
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
        self._muscle_ranges: dict[str, tuple[int, int]] = {}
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
            self._muscle_ranges[name] = (first, len(z) - first)
        for name, s in rig.sphincters.items():
            fr = np.asarray(s.frame)
            vc = nearest(s.centre)
            ring = [s.centre + s.semi_axes[0] * math.cos(t) * fr[0] + s.semi_axes[1] * math.sin(t) * fr[1]
                    for t in np.linspace(0.0, 2.0 * math.pi, 49)]
            first = len(layers["sphincters"])
            for p0, p1 in zip(ring[:-1], ring[1:], strict=True):
                layers["sphincters"] += [bone_point(p0, vc, sph_col), bone_point(p1, vc, sph_col)]
            self._muscle_ranges[name] = (first, len(layers["sphincters"]) - first)
        for _fdp, vi in sorted(face.landmarks.items()):
            layers["points"].append(skin_point(face.rest[vi], vi, pt_col))

        rows: list[F32] = []
        ranges: dict[str, tuple[int, int, int]] = {}
        for layer in OVERLAYS:
            mode = moderngl.POINTS if layer == "points" else moderngl.LINES
            ranges[layer] = (mode, len(rows), len(layers[layer]))
            rows += layers[layer]
        self._layer_first = {k: v[1] for k, v in ranges.items()}
        if not rows:
            return None, ranges
        data = np.ascontiguousarray(np.stack(rows))
        self.overlay_buffer = self.ctx.buffer(data.tobytes())
        self._write_rig(self.overlay_program)
        vao = self.ctx.vertex_array(
            self.overlay_program,
            [(self.overlay_buffer, " ".join(DEFORM_ATTRIBUTES[n] for n in names) + " 4f",
              "in_point", *names[1:], "in_color")])
        return vao, ranges

    def _draw_overlays(self, mvp: F64, overlays: tuple[str, ...], highlight: str | None, h: int) -> None:
        if self._overlay_vao is None:
            return
        ctx = self.ctx
        prog = self.overlay_program
        self._sync_controls(prog)
        prog["u_mvp"].write(Camera.gl_bytes(mvp))  # type: ignore[union-attr]
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND | moderngl.PROGRAM_POINT_SIZE)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        prog["u_point_size"].value = max(4.0, h / 110.0)  # type: ignore[union-attr]
        line_w = max(1.0, h / 320.0)
        for layer in OVERLAYS:
            if layer not in overlays:
                continue
            mode, first, count = self._overlay_ranges[layer]
            if count == 0:
                continue
            prog["u_round"].value = int(mode == moderngl.POINTS)  # type: ignore[union-attr]
            ctx.line_width = line_w
            self._overlay_vao.render(mode, vertices=count, first=first)
        if highlight is not None and highlight in self._muscle_ranges:
            layer = "sphincters" if highlight in self.face.rig.sphincters else "zones"
            first, count = self._muscle_ranges[highlight]
            ctx.line_width = line_w * 2.0
            prog["u_round"].value = 0  # type: ignore[union-attr]
            self._overlay_vao.render(moderngl.LINES, vertices=count, first=self._layer_first[layer] + first)
            if layer == "zones":
                i = list(self.face.rig.muscles).index(highlight)
                self._overlay_vao.render(moderngl.LINES, vertices=2, first=self._layer_first["muscles"] + 2 * i)
        ctx.line_width = 1.0
        ctx.disable(moderngl.PROGRAM_POINT_SIZE)

    # ------------------------------------------------------------------------------------ benchmark

    def draw_deform_in_shader(self, camera: Camera, size: tuple[int, int]) -> None:
        """Draw with the whole muscle loop in the drawing vertex shader (rest normals), no buffers: the
        benchmark's comparison for deform-once-then-draw. Same target and state as :meth:`draw`."""
        ctx = self.ctx
        if self._heavy is None:
            prog = ctx.program(vertex_shader=load_source("shade.vert", {**self._defines, "DEFORM_IN_DRAW": 1}),
                               fragment_shader=load_source("shade.frag"))
            self._write_rig(prog)
            self._write_materials(prog)
            rest_normals = vertex_normals(self.face.rest, self.face.faces).astype(np.float32)
            nbuf = ctx.buffer(rest_normals.tobytes())
            fmt, names = rig_format(n for n in DEFORM_ATTRIBUTES if n in prog)
            vao = ctx.vertex_array(prog, [(self.rig_buffer, fmt, *names), (nbuf, "3f", "in_normal"),
                                          (self.material_buffer, "2i", "in_material")],
                                   index_buffer=self.index_buffer, index_element_size=4)
            self._heavy = {"prog": prog, "vao": vao, "nbuf": nbuf}
        prog = self._heavy["prog"]
        if self._controls is not None:
            prog["u_controls"].write(self._controls.tobytes())
        w, h = size
        target = self._ensure_target((w, h))
        prev = ctx.fbo
        target.fbo_color.use()
        ctx.viewport = (0, 0, w, h)
        target.fbo_color.clear(0.16, 0.17, 0.19, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        if self.cull:  # the same raster work as draw(), so the comparison is only the vertex stage
            ctx.enable(moderngl.CULL_FACE)
        mvp = camera.view_projection(w / h)
        prog["u_mvp"].write(Camera.gl_bytes(mvp))
        prog["u_view"].write(Camera.gl_bytes(camera.view()))
        prog["u_mode"].value = 0
        self._heavy["vao"].render(moderngl.TRIANGLES)
        ctx.disable(moderngl.CULL_FACE)
        _restore(prev)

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
                           self.background_program]
        objs += [t for t in (self.corner_texture, self.position_texture) if t is not None]
        if self._overlay_vao is not None:
            objs += [self._overlay_vao, self.overlay_buffer]
        if self._heavy is not None:
            objs += [self._heavy["vao"], self._heavy["nbuf"], self._heavy["prog"]]
        for o in objs:
            o.release()
