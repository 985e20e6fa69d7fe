"""What each part of a face is made of, for the shading shader: plain numpy, no GL.

A part (``facecore.face.PARTS``: skin, lids, lips, eyes, teeth, ...) gets a shading model (``KIND_*``, the
branches of ``shade.frag``) and an sRGB albedo; each vertex gets its part and, for eye-shaded vertices, the
eye it belongs to; the eyes' centres, rest gaze and iris / pupil radii and the mouth's front point are
measured on the rest mesh. :func:`material_uniforms` packs all of it as the bytes of ``shade.frag``'s
uniforms, which :class:`~app.render.renderer.FaceRenderer` writes once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from facecore.face import PARTS, Face

from .wrinkles import shape_uniforms

F64 = NDArray[np.float64]

#: Parts the shader distinguishes (the size of its ``u_part_kind`` / ``u_part_color`` arrays).
MAX_PARTS = 32
#: Materials of a source mesh the shader holds (``u_mat_color``); more share the last slot's look.
MAX_MATERIALS = 32
#: Base-colour textures are resampled to one layer size of a texture array (``u_mat_tex``).
TEXTURE_SIZE = 1024
#: Parts never drawn: a production head's helper shells (eye occlusion, tear line, lacrimal fluid, eye
#: blend) are meant for a renderer with screen-space tricks; drawn as plain surfaces they hide the eyes.
HIDDEN_PARTS = ("shell", "cornea")
#: Crease darkening: (strength at the deepest creases, crease value where it is reached).
CREASE_GAIN = (0.38, 0.12)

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
    "brows": (KIND_HAIR, (0.25, 0.17, 0.12)),
    "hair": (KIND_HAIR, (0.24, 0.16, 0.11)),
    "eyelashes": (KIND_HAIR, (0.11, 0.08, 0.06)),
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
    if low == "shell":
        return KIND_WET, (0.9, 0.9, 0.9)
    if low == "cornea":
        return MATERIALS["sclera"]
    if any(k in low for k in ("brow", "hair", "lash")):
        return KIND_HAIR, (0.25, 0.17, 0.12)
    return MATERIALS["skin"]


def part_tables() -> tuple[NDArray[np.int32], NDArray[np.float32]]:
    """``u_part_kind`` (MAX_PARTS,) int32 and ``u_part_color`` (MAX_PARTS, 3) float32, indexed by part
    label; slots past ``PARTS`` are skin."""
    kinds = np.zeros(MAX_PARTS, dtype=np.int32)
    colors = np.tile(np.array(MATERIALS["skin"][1], dtype=np.float32), (MAX_PARTS, 1))
    for i, name in enumerate(PARTS[:MAX_PARTS]):
        kind, col = part_material(name)
        kinds[i], colors[i] = kind, col
    return kinds, colors


def lean_first(groups: list[NDArray[np.int64]], corners: NDArray[np.int64], vertex_kind: NDArray[np.integer]
               ) -> tuple[NDArray[np.int64], tuple[int, ...]]:
    """The draw order of triangle ``groups`` (each a list of triangle ids, drawn one after the other):
    within each group the *lean* triangles first (no corner's kind is an eye or hair: ``shade.frag``'s
    MIEN_LEAN shades them, without the eyes' and the hair's code), then the others, each part in its
    given order. Returns the order and the cuts (0, end of group 0's lean part, end of group 0, ...):
    ``2 * len(groups) + 1`` positions. ``corners`` (F, 3) face-vertex ids per triangle id, ``vertex_kind``
    (V,) the kind per face vertex."""
    kind = vertex_kind[corners] if len(corners) else np.zeros((0, 3), dtype=np.int64)
    rich = ((kind == KIND_EYE) | (kind == KIND_HAIR)).any(axis=1)
    parts: list[NDArray[np.int64]] = []
    cuts = [0]
    for g in groups:
        g = np.asarray(g, dtype=np.int64)
        for part in (g[~rich[g]], g[rich[g]]):
            parts.append(part)
            cuts.append(cuts[-1] + len(part))
    order = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
    return order.astype(np.int64), tuple(cuts)


def vertex_materials(face: Face) -> NDArray[np.int32]:
    """(V, 2) int32 per vertex: part label and eye slot (0, 1 in rig.eyes order) for eye-shaded
    vertices, -1 elsewhere. The slot comes from the rig's eye weights, not the label, so any labelling
    (eye_l / eye_r, or sclera / iris / pupil for both eyes) works."""
    if face.labels is None:
        raise ValueError(f"face {face.name!r} has no part labels; the renderer needs (V,) labels")
    out = np.full((face.n_vertices, 2), -1, dtype=np.int32)
    out[:, 0] = np.clip(face.labels, 0, MAX_PARTS - 1)
    kinds = np.array([part_material(p)[0] for p in PARTS[:MAX_PARTS]] + [KIND_SKIN] * (MAX_PARTS - len(PARTS)))
    is_eye = kinds[out[:, 0]] == KIND_EYE
    for k, e in enumerate(face.rig.eyes.values()):
        out[is_eye & (np.asarray(e.weights) > 0.5), 1] = k
    return out


def eye_geometry(face: Face, materials: NDArray[np.int32] | None = None
                 ) -> tuple[F64, F64, tuple[float, float]]:
    """Eye centres (2, 3), rest gaze directions (2, 3) and the iris / pupil angular radii (rad): measured
    on the mesh when it labels iris and pupil (the head does), else an average human eye.
    ``materials``: :func:`vertex_materials` of the face, if already made."""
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
    mats = vertex_materials(face) if materials is None else materials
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


def mouth_front(face: Face) -> tuple[F64, float]:
    """A rest point between the lips (3,) and the depth (m) over which the mouth interior darkens."""
    lm = face.landmarks
    pts = [face.rest[lm[k]] for k in ("2.2", "2.3", "8.1", "8.2") if k in lm]
    oris = face.rig.sphincters.get("orbicularis_oris")
    if pts:
        front = np.mean(pts, axis=0)
    elif oris is not None:
        front = np.asarray(oris.centre, dtype=np.float64)
    else:
        front = np.array([0.0, 0.0, float(face.rest[:, 2].max())])
    width = face.rig.jaw.mouth_width if face.rig.jaw is not None else 0.05
    return front, 0.35 * width


def material_uniforms(face: Face, materials: NDArray[np.int32] | None = None) -> dict[str, bytes]:
    """``shade.frag``'s material uniforms for ``face``: uniform name -> the bytes to write (float32 and
    int32, in the shader's layout). ``materials``: :func:`vertex_materials` of the face, if already made."""
    kinds, colors = part_tables()
    centres, forward, (iris, pupil) = eye_geometry(face, materials)
    front, depth = mouth_front(face)
    return {
        "u_part_kind": kinds.tobytes(), "u_part_color": colors.tobytes(),
        "u_eye_centre_rest": centres.astype(np.float32).tobytes(),
        "u_eye_forward": forward.astype(np.float32).tobytes(),
        "u_iris_pupil": np.array([iris, pupil], dtype=np.float32).tobytes(),
        "u_mouth_front": front.astype(np.float32).tobytes(), "u_mouth_depth": np.float32(depth).tobytes(),
        "u_crease_gain": np.array(CREASE_GAIN, dtype=np.float32).tobytes(),
        **shape_uniforms(face),
    }


def draw_split(face: Face) -> tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float32], NDArray[np.int32]]:
    """The draw buffers of a face with a :class:`~facecore.face.Surface`: a vertex is split where its
    corners disagree on the UV or the material (a seam), here only, never in the face.

    Returns ``source`` (D,) int32, the face vertex each draw vertex copies (positions and normals are read
    from the deformed buffers by this index), ``triangles`` (F, 3) int32 into the draw vertices (the face's
    triangles in order), ``uv`` (D, 2) float32 and ``material`` (D,) int32 (-1: none).
    """
    s = face.surface
    assert s is not None and s.triangle_material is not None
    n_tri = len(face.faces)
    uv_idx = s.corner_uv if len(s.uv) else np.full((n_tri, 3), -1, dtype=np.int64)
    mat = np.repeat(s.triangle_material[:, None], 3, axis=1)
    key = np.stack([face.faces.ravel(), uv_idx.ravel(), mat.ravel()], axis=1)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    uv = np.zeros((len(uniq), 2), dtype=np.float32)
    has = uniq[:, 1] >= 0
    uv[has] = s.uv[uniq[has, 1]]
    return (uniq[:, 0].astype(np.int32), inverse.reshape(-1, 3).astype(np.int32), uv,
            uniq[:, 2].astype(np.int32))


def material_table(face: Face) -> tuple[NDArray[np.float32], NDArray[np.int32], list[str]]:
    """``u_mat_color`` (MAX_MATERIALS, 4) float32 (linear RGB, opacity), ``u_mat_tex`` (MAX_MATERIALS,)
    int32 (layer of the texture array or -1) and the texture files in layer order, for a face's source
    materials (all slots the built-in skin look when the face has none)."""
    colors = np.tile(np.array([*(c ** 2.2 for c in MATERIALS["skin"][1]), 1.0], dtype=np.float32),
                     (MAX_MATERIALS, 1))
    tex = np.full(MAX_MATERIALS, -1, dtype=np.int32)
    files: list[str] = []
    s = face.surface
    for i, m in enumerate(s.materials if s is not None else []):
        k = min(i, MAX_MATERIALS - 1)
        colors[k] = (*m.color, m.alpha)
        if m.texture:
            if m.texture not in files:
                files.append(m.texture)
            tex[k] = files.index(m.texture)
    return colors, tex, files


def load_textures(files: list[str], size: int = TEXTURE_SIZE) -> NDArray[np.uint8]:
    """(L, size, size, 4) uint8 RGBA layers of the base-colour images (PNG, JPEG, ... through Pillow),
    resampled to one size, rows bottom-up as GL samples them with OBJ / glTF-flipped v. A file that cannot
    be read becomes a mid-grey layer (a warning belongs to whoever reads the face, not to the renderer)."""
    from PIL import Image

    out = np.full((max(len(files), 1), size, size, 4), 128, dtype=np.uint8)
    for i, f in enumerate(files):
        try:
            with Image.open(f) as im:
                rgba = im.convert("RGBA").resize((size, size), Image.Resampling.BILINEAR)
        except (OSError, ValueError):
            continue
        out[i] = np.asarray(rgba, dtype=np.uint8)[::-1]  # image rows top-down; v = 0 is the bottom
    return out


__all__ = ["CREASE_GAIN", "HIDDEN_PARTS", "KIND_CAVITY", "KIND_EYE", "KIND_HAIR", "KIND_SKIN", "KIND_TEETH",
           "KIND_WET", "MATERIALS", "MAX_MATERIALS", "MAX_PARTS", "TEXTURE_SIZE", "draw_split", "eye_geometry",
           "lean_first", "load_textures", "material_table", "material_uniforms", "mouth_front", "part_material",
           "part_tables", "vertex_materials"]
