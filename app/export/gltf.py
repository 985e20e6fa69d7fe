"""glTF 2.0 export of an animated face: morph targets plus a ``weights`` animation, and a reader.

What goes in the file
---------------------
* One mesh, one primitive per part label present (skin, eyes, teeth, tongue, ...) with a plain material
  each; all primitives share one POSITION (and NORMAL) accessor, so every morph target is stored once.
* 26 **muscle targets**, one per linear muscle and sphincter (``facecore.deform.LINEAR_NAMES``): target j
  is the displacement field of that muscle at its *full* contraction (control value = its range's upper
  end), so the animated weight is ``value / hi`` in [0, 1] and an animator's slider at 1 means "full".
  The muscle part of the model is linear in the contractions (SPEC.md section 2, step 1-2), so
  ``rest + sum_j w_j T_j`` is exactly ``rest + B @ c``.
* **Rigid residual targets** for the rotations (jaw, lids, eyes, tongue, head). Why not a skinned rig:
  facecore's hinges turn each vertex by ``weight * angle`` (the angle is scaled per vertex, SPEC.md
  section 2 steps 3-7), which linear blend skinning (a weighted average of two rigidly transformed
  copies) does not reproduce: a half-weighted cheek vertex ends up off the arc, short of it by
  ``1 - cos`` terms, and the rotations compound (the jaw carries the tongue, the head carries everything).
  So each key k whose rigid controls are not all zero gets a target ``R_k = deform(r_k) - (rest + B c_k)``
  and weight 1 at its own key, 0 elsewhere. At every key the morph sum is then ``deform(r_k)`` exactly
  (to float32); between keys the residual cross-fades linearly, which for a sampled motion is a small
  chord error. Keys whose residual is within ``tol`` of the linear cross-fade of their neighbours' are
  dropped (``tol`` is a fraction of the head height, default 1e-5), which collapses holds and slow
  rotations to a few targets.
* One animation, a single LINEAR sampler on the node's ``weights``; ``mesh.weights`` is the first key, so
  a viewer that ignores animation still shows the expression. ``mesh.extras.targetNames`` names the
  targets (Blender and three.js read it).
* Morph targets are sparse accessors where that is smaller (a muscle moves ~5 % of the vertices).

Coordinates need no conversion: glTF is metres, +Y up, +Z the asset's front, +X its left (SPEC.md
section 1 is the same frame).
"""

from __future__ import annotations

import base64
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib  # type: ignore[import-untyped]
from numpy.typing import NDArray

from facecore.controls import HI, LO, N_CONTROLS, check_state
from facecore.deform import LINEAR_INDEX, LINEAR_NAMES, face_fields, rigid_parts, vertex_normals
from facecore.errors import FileFormatError, MienError
from facecore.face import PARTS, Face
from facecore.yamlio import atomic_write_bytes, atomic_write_text

F64 = NDArray[np.float64]

# Plain base colours per part (linear RGB); the renderer's look is not the point of the export.
_PART_COLOURS: dict[str, tuple[float, float, float]] = {
    "skin": (0.80, 0.60, 0.50), "eye_l": (0.92, 0.92, 0.90), "eye_r": (0.92, 0.92, 0.90),
    "upper_teeth": (0.93, 0.91, 0.84), "lower_teeth": (0.93, 0.91, 0.84), "gums": (0.70, 0.32, 0.35),
    "mouth": (0.40, 0.13, 0.15), "tongue": (0.75, 0.36, 0.38), "lids": (0.80, 0.60, 0.50),
    "lips": (0.70, 0.40, 0.40),
}
_RIGID = np.ones(N_CONTROLS, dtype=bool)
_RIGID[LINEAR_INDEX] = False  # controls that are not one of the 26 linear ones: jaw, lids, eyes, tongue, head

DEFAULT_TOL = 1e-5


# --------------------------------------------------------------------------------------------- baking


@dataclass
class SparseField:
    """A per-vertex (V, 3) field stored as the rows that are not zero: ``rows (n,) int64``, ``values (n, 3)``."""

    rows: NDArray[np.int64]
    values: F64

    @classmethod
    def from_dense(cls, a: F64, eps: float = 0.0) -> SparseField:
        keep = np.flatnonzero(np.max(np.abs(a), axis=1) > eps)
        return cls(keep.astype(np.int64), np.ascontiguousarray(a[keep]))

    def dense(self, n: int) -> F64:
        out = np.zeros((n, 3))
        out[self.rows] = self.values
        return out


@dataclass
class Baked:
    """A motion baked onto a face as morph targets.

    Attributes
    ----------
    names : (T,) target names: the 26 ``LINEAR_NAMES`` then ``rigid@<time>`` residuals
    positions : T position displacement fields
    normals : T normal displacement fields (approximate: see :func:`bake`), or empty
    times : (K,) float64 key times, seconds, strictly increasing
    weights : (K, T) float64 morph weights per key
    max_error : the largest distance (m) between the baked shape and ``facecore.deform`` at any key before
        float32 rounding: the cost of the dropped residual keys
    """

    names: list[str]
    positions: list[SparseField]
    normals: list[SparseField]
    times: F64
    weights: F64
    max_error: float = 0.0
    kept_keys: list[int] = field(default_factory=list)


def _residual(face: Face, r: F64) -> tuple[F64, F64]:
    """(linear-only positions, rigid residual) of one clamped state, both (V, 3); residual rows of vertices
    no rigid part moves are exactly 0 (the chain leaves them bit-identical)."""
    lin = r[LINEAR_INDEX]
    p_lin = face.rest + (face.basis @ lin).reshape(-1, 3) if np.any(lin) else face.rest.copy()
    if not np.any(r[_RIGID]):
        return p_lin, np.zeros_like(p_lin)
    return p_lin, rigid_parts(p_lin, face.chain, r) - p_lin  # the face's chain: index sets built once


def motion_arrays(times: object, values: object, what: str) -> tuple[F64, F64]:
    """(times (K,), clamped states (K, 39)) of a motion to export, checked: as many times as states, at
    least one, finite, >= 0 and strictly increasing."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    vals = np.clip(check_state(values, what="motion values"), LO, HI)
    if vals.ndim == 1:
        vals = vals[None]
    if len(t) != len(vals) or len(t) == 0:
        raise MienError(f"{what}: {len(t)} times for {len(vals)} frames")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0) or t[0] < 0:
        raise MienError(f"{what}: times must be finite, >= 0 and strictly increasing")
    return t, vals


def bake(face: Face, times: object, values: object, *, tol: float = DEFAULT_TOL, normals: bool = True,
         window: int = 64, rigid: bool = True) -> Baked:
    """Bake a motion ``(times (K,), values (K, 39))`` on ``face`` into morph targets and per-key weights.

    Steps: 1. the 26 muscle targets at full contraction; 2. the rigid residual of every key; 3. drop the
    residual keys that the linear cross-fade of the kept neighbours reproduces within ``tol * face.height``
    (greedy, at most ``window`` keys per span); 4. weights per key. Normal targets are the change of the
    area-weighted vertex normals of each target's own shape: exact at a key for a pure residual, a linear
    approximation when several targets mix (viewers renormalise). ``rigid=False`` stops after step 1 and
    4: the muscle targets and their weights only, for a skinned export whose joints carry the rotations.
    """
    t, vals = motion_arrays(times, values, "bake")
    hi = HI[LINEAR_INDEX]
    names = list(LINEAR_NAMES)

    # 1. muscle targets: the per-unit fields times the upper end of each control's range.
    fields = face_fields(face)
    pos_targets = [SparseField.from_dense(f * h) for f, h in zip(fields, hi, strict=True)]
    base_n = vertex_normals(face.rest, face.faces) if normals else None
    nrm_targets: list[SparseField] = []
    if base_n is not None:
        for f, h in zip(fields, hi, strict=True):
            nrm_targets.append(SparseField.from_dense(vertex_normals(face.rest + f * h, face.faces) - base_n,
                                                      1e-7))

    if not rigid:
        w0 = np.zeros((len(t), len(names)))
        w0[:] = vals[:, LINEAR_INDEX] / hi
        return Baked(names, pos_targets, nrm_targets, t, w0, 0.0, list(range(len(t))))

    # 2.-3. residuals, greedily thinned: from anchor a, extend b while every key strictly between is within
    # tol of the cross-fade R_a -> R_b at its time.
    limit = tol * face.height
    cache: dict[int, tuple[F64, F64]] = {}

    def res(k: int) -> tuple[F64, F64]:
        if k not in cache:
            cache[k] = _residual(face, vals[k])
        return cache[k]

    def fits(a: int, b: int) -> float:
        """Largest cross-fade error (m) over the keys strictly between a and b, inf if over the limit."""
        ra, rb = res(a)[1], res(b)[1]
        worst = 0.0
        for k in range(a + 1, b):
            s = (t[k] - t[a]) / (t[b] - t[a])
            err = float(np.max(np.linalg.norm(res(k)[1] - ((1 - s) * ra + s * rb), axis=1)))
            if err > limit:
                return float("inf")
            worst = max(worst, err)
        return worst

    kept = [0]
    max_err = 0.0
    a = 0
    while a < len(t) - 1:
        b = a + 1
        best_err = 0.0
        while b + 1 < len(t) and b + 1 - a <= window:
            e = fits(a, b + 1)
            if e == float("inf"):
                break
            b, best_err = b + 1, e
        kept.append(b)
        max_err = max(max_err, best_err)
        for k in [k for k in cache if k < b]:  # keys before the new anchor are never needed again
            del cache[k]
        a = b

    # Residual targets for the kept keys whose residual is not zero.
    target_of: dict[int, int] = {}
    for k in kept:
        p_lin, r_k = _residual(face, vals[k])
        sf = SparseField.from_dense(r_k)
        if sf.rows.size == 0:
            continue
        target_of[k] = len(names)
        names.append(f"rigid@{t[k]:.4f}s")
        pos_targets.append(sf)
        if base_n is not None:
            full = p_lin + r_k
            nrm_targets.append(SparseField.from_dense(
                vertex_normals(full, face.faces) - vertex_normals(p_lin, face.faces), 1e-7))

    # 4. weights: muscles value / hi; a kept key's residual 1; a dropped key cross-fades its kept neighbours.
    w = np.zeros((len(t), len(names)))
    w[:, :len(LINEAR_NAMES)] = vals[:, LINEAR_INDEX] / hi
    for i in range(len(kept) - 1):
        a, b = kept[i], kept[i + 1]
        for k in range(a, b + 1):
            s = (t[k] - t[a]) / (t[b] - t[a])
            if a in target_of:
                w[k, target_of[a]] = 1.0 - s
            if b in target_of:
                w[k, target_of[b]] = s
    if len(t) == 1 and 0 in target_of:
        w[0, target_of[0]] = 1.0
    return Baked(names, pos_targets, nrm_targets, t, w, max_err, kept)


# --------------------------------------------------------------------------------------------- writing


class _Blob:
    """The one binary buffer, built as 4-byte aligned buffer views."""

    def __init__(self, gltf: pygltflib.GLTF2) -> None:
        self.gltf = gltf
        self.chunks: list[bytes] = []
        self.size = 0

    def view(self, data: bytes, target: int | None = None) -> int:
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\0" * pad)
            self.size += pad
        self.gltf.bufferViews.append(pygltflib.BufferView(buffer=0, byteOffset=self.size, byteLength=len(data),
                                                          target=target))
        self.chunks.append(data)
        self.size += len(data)
        return len(self.gltf.bufferViews) - 1

    def accessor(self, a: NDArray[Any], kind: str, *, target: int | None = None, bounds: bool = False) -> int:
        a = np.ascontiguousarray(a)
        ctype = {np.dtype(np.float32): pygltflib.FLOAT, np.dtype(np.uint32): pygltflib.UNSIGNED_INT,
                 np.dtype(np.uint16): pygltflib.UNSIGNED_SHORT, np.dtype(np.uint8): pygltflib.UNSIGNED_BYTE}[a.dtype]
        flat = a.reshape(len(a), -1)
        acc = pygltflib.Accessor(bufferView=self.view(a.tobytes(), target), componentType=ctype, count=len(a),
                                 type=kind)
        if bounds:
            acc.min = [float(x) for x in flat.min(axis=0)]
            acc.max = [float(x) for x in flat.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def vec3_target(self, f: SparseField, n: int) -> int:
        """A VEC3 float accessor of n elements holding ``f``: sparse when that is smaller, no data when 0."""
        vals = f.values.astype(np.float32)
        lo, hi = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        if f.rows.size:
            mn, mx = vals.min(axis=0), vals.max(axis=0)
            if f.rows.size < n:  # the rows not stored are zeros, and min/max cover every element
                mn, mx = np.minimum(mn, 0.0), np.maximum(mx, 0.0)
            lo, hi = [float(x) for x in mn], [float(x) for x in mx]
        if f.rows.size == 0:
            # No bufferView and no sparse: the accessor is all zeros (glTF 2.0, accessor.bufferView).
            acc = pygltflib.Accessor(componentType=pygltflib.FLOAT, count=n, type="VEC3", min=lo, max=hi,
                                     byteOffset=None)
        elif f.rows.size * 16 < n * 12:
            idx = self.view(f.rows.astype(np.uint32).tobytes())
            val = self.view(vals.tobytes())
            acc = pygltflib.Accessor(
                componentType=pygltflib.FLOAT, count=n, type="VEC3", min=lo, max=hi, byteOffset=None,
                sparse=pygltflib.Sparse(count=int(f.rows.size),
                                        indices=pygltflib.AccessorSparseIndices(
                                            bufferView=idx, componentType=pygltflib.UNSIGNED_INT),
                                        values=pygltflib.AccessorSparseValues(bufferView=val)))
        else:
            dense = f.dense(n).astype(np.float32)
            return self.accessor(dense, "VEC3", target=pygltflib.ARRAY_BUFFER, bounds=True)
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def data(self) -> bytes:
        return b"".join(self.chunks)


def build_gltf(face: Face, baked: Baked, name: str = "unit", skin: Any = None) -> tuple[pygltflib.GLTF2, bytes]:
    """The glTF document and its binary buffer for ``baked`` on ``face`` (buffer 0's uri left unset).

    ``skin``, an :class:`app.export.skinned.SkinAnimation`, adds its joints, the skin (JOINTS_0 /
    WEIGHTS_0 on every primitive) and the joints' channels to the animation."""
    from facecore import __version__

    gltf = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator=f"Mien {__version__}"))
    blob = _Blob(gltf)
    # A face with UVs is split where a vertex's corners disagree on the UV (a seam): copy i of the file's
    # vertex source[i] shares its position and every target row, and the map is written in mesh.extras.
    split = seam_split(face)
    source = split[0] if split is not None else np.arange(face.n_vertices)
    faces = split[1] if split is not None else face.faces
    n = len(source)
    pos = blob.accessor(face.rest[source].astype(np.float32), "VEC3", target=pygltflib.ARRAY_BUFFER, bounds=True)
    attrs: dict[str, int] = {"POSITION": pos}
    if baked.normals:
        nrm = vertex_normals(face.rest, face.faces)
        bad = np.linalg.norm(nrm, axis=1) < 0.5  # isolated vertices: any unit vector keeps the validator happy
        nrm[bad] = (0.0, 0.0, 1.0)
        attrs["NORMAL"] = blob.accessor(nrm[source].astype(np.float32), "VEC3", target=pygltflib.ARRAY_BUFFER)
    if split is not None:
        uv = split[2].astype(np.float32).copy()
        uv[:, 1] = 1.0 - uv[:, 1]  # glTF's v runs down the image, OBJ's up
        attrs["TEXCOORD_0"] = blob.accessor(uv, "VEC2", target=pygltflib.ARRAY_BUFFER)
    if skin is not None:
        jt = np.uint8 if skin.skeleton.n_joints <= 256 else np.uint16
        attrs["JOINTS_0"] = blob.accessor(skin.skeleton.joints[source].astype(jt), "VEC4",
                                          target=pygltflib.ARRAY_BUFFER)
        attrs["WEIGHTS_0"] = blob.accessor(skin.weights32()[source], "VEC4", target=pygltflib.ARRAY_BUFFER)

    def remap(f: SparseField) -> SparseField:
        if split is None:
            return f
        return SparseField.from_dense(f.dense(face.n_vertices)[source])

    targets: list[pygltflib.Attributes] = []
    for j, pf in enumerate(baked.positions):
        ta = pygltflib.Attributes(POSITION=blob.vec3_target(remap(pf), n))
        if baked.normals:
            ta.NORMAL = blob.vec3_target(remap(baked.normals[j]), n)
        targets.append(ta)

    assert face.labels is not None
    index_type = np.uint16 if n <= 65535 else np.uint32
    prims: list[pygltflib.Primitive] = []

    def primitive(tris: NDArray[np.int64], material: int) -> None:
        ind = blob.accessor(tris.reshape(-1).astype(index_type), "SCALAR",
                            target=pygltflib.ELEMENT_ARRAY_BUFFER, bounds=True)
        prims.append(pygltflib.Primitive(attributes=pygltflib.Attributes(**attrs), indices=ind,
                                         material=material, targets=targets))

    surf = face.surface
    if surf is not None and surf.materials and surf.triangle_material is not None:
        # One primitive per source material, with its colour, opacity and base-colour texture.
        for mi, m in enumerate(surf.materials):
            tris = faces[surf.triangle_material == mi]
            if len(tris) == 0:
                continue
            pbr = pygltflib.PbrMetallicRoughness(baseColorFactor=[*m.color, m.alpha], metallicFactor=0.0,
                                                 roughnessFactor=0.6)
            if m.texture and split is not None and os.path.isfile(m.texture):
                pbr.baseColorTexture = pygltflib.TextureInfo(index=_texture(gltf, blob, m.texture))
            gltf.materials.append(pygltflib.Material(name=m.name, pbrMetallicRoughness=pbr,
                                                     alphaMode="BLEND" if m.alpha < 1 else "OPAQUE"))
            primitive(tris, len(gltf.materials) - 1)
        rest_tris = faces[surf.triangle_material < 0]
        if len(rest_tris):
            gltf.materials.append(pygltflib.Material(name="default"))
            primitive(rest_tris, len(gltf.materials) - 1)
    else:
        # One primitive per part, each with its own indices and material, all sharing the attributes.
        tri_part = face.labels[face.faces[:, 0]]
        for pi, part in enumerate(PARTS):
            tris = faces[tri_part == pi]
            if len(tris) == 0:
                continue
            gltf.materials.append(pygltflib.Material(
                name=part, doubleSided=part in ("mouth", "tongue"),
                pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                    baseColorFactor=[*_PART_COLOURS.get(part, (0.8, 0.8, 0.8)), 1.0], metallicFactor=0.0,
                    roughnessFactor=0.6)))
            primitive(tris, len(gltf.materials) - 1)
    first = [float(x) for x in baked.weights[0]]
    extras: dict[str, Any] = {"targetNames": baked.names}
    if surf is not None:
        # How to lay the animation back onto the source file: vertex i of every primitive is the file's
        # vertex sourceVertex[i] (seam copies repeat it), and toFile (row-major 4x4) takes these metres
        # back to the file's own units and axes.
        extras["sourceVertex"] = [int(x) for x in source]
        extras["sourceVertexCount"] = face.n_vertices
        extras["toFile"] = [float(x) for x in surf.to_file.ravel()]
    gltf.meshes.append(pygltflib.Mesh(name=face.name, primitives=prims, weights=first, extras=extras))
    gltf.nodes.append(pygltflib.Node(name=face.name, mesh=0))
    gltf.scenes.append(pygltflib.Scene(name=name, nodes=[0]))
    gltf.scene = 0

    inp = blob.accessor(baked.times.astype(np.float32), "SCALAR", bounds=True)
    out = blob.accessor(baked.weights.astype(np.float32).reshape(-1), "SCALAR")
    anim = pygltflib.Animation(
        name=name,
        samplers=[pygltflib.AnimationSampler(input=inp, output=out, interpolation=pygltflib.ANIM_LINEAR)],
        channels=[pygltflib.AnimationChannel(sampler=0, target=pygltflib.AnimationChannelTarget(
            node=0, path="weights"))])
    if skin is not None:
        skin.add_to(gltf, blob, anim, inp)
    gltf.animations.append(anim)
    data = blob.data()
    gltf.buffers.append(pygltflib.Buffer(byteLength=len(data)))
    return gltf, data


def seam_split(face: Face) -> tuple[NDArray[np.int64], NDArray[np.int64], F64] | None:
    """For a face with UVs: (source (D,) file vertex of each glTF vertex, triangles (F, 3) into them, uv
    (D, 2)); a vertex is copied once per distinct UV of its corners. None for a face without UVs."""
    s = face.surface
    if s is None or not s.has_uv:
        return None
    key = np.stack([face.faces.ravel(), s.corner_uv.ravel()], axis=1)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    uv = np.zeros((len(uniq), 2))
    has = uniq[:, 1] >= 0
    uv[has] = s.uv[uniq[has, 1]]
    return uniq[:, 0].astype(np.int64), inverse.reshape(-1, 3).astype(np.int64), uv


def _texture(gltf: pygltflib.GLTF2, blob: _Blob, path: str) -> int:
    """A base-colour image embedded in the buffer (PNG or JPEG as is, anything else re-encoded as PNG)."""
    data = Path(path).read_bytes()
    mime = "image/png" if data[:8] == b"\x89PNG\r\n\x1a\n" else "image/jpeg" if data[:2] == b"\xff\xd8" else ""
    if not mime:
        import io

        from PIL import Image

        buf = io.BytesIO()
        with Image.open(path) as im:
            im.save(buf, format="PNG")
        data, mime = buf.getvalue(), "image/png"
    gltf.images.append(pygltflib.Image(bufferView=blob.view(data), mimeType=mime, name=Path(path).name))
    if not gltf.samplers:
        gltf.samplers.append(pygltflib.Sampler(magFilter=9729, minFilter=9987))
    gltf.textures.append(pygltflib.Texture(source=len(gltf.images) - 1, sampler=0))
    return len(gltf.textures) - 1


def write_gltf(path: str | os.PathLike[str], face: Face, times: object, values: object, *, name: str = "unit",
               tol: float = DEFAULT_TOL, normals: bool = True) -> Baked:
    """Write the motion as ``.glb`` (binary) or ``.gltf`` (JSON with the buffer embedded as a data URI),
    atomically; returns what was baked (its ``max_error`` is the baking error in metres)."""
    baked = bake(face, times, values, tol=tol, normals=normals)
    gltf, data = build_gltf(face, baked, name)
    save_gltf(path, gltf, data)
    return baked


def save_gltf(path: str | os.PathLike[str], gltf: pygltflib.GLTF2, data: bytes) -> None:
    """Write a built document and its binary buffer as ``.glb`` (the buffer as the GLB's blob) or ``.gltf``
    (JSON with the buffer embedded as a data URI), atomically."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".glb":
        gltf.set_binary_blob(data)
        atomic_write_bytes(p, b"".join(gltf.save_to_bytes()))
    elif suffix == ".gltf":
        gltf.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(data).decode("ascii")
        atomic_write_text(p, gltf.gltf_to_json(separators=(",", ":"), indent=None) + "\n")
    else:
        raise MienError(f"{p}: glTF export writes .glb or .gltf, not {suffix or 'no suffix'!r}")


# --------------------------------------------------------------------------------------------- reading


@dataclass
class MorphAnimation:
    """What :func:`read_gltf` finds: rest (V, 3), targets (T, V, 3), names, times (K,), weights (K, T)."""

    rest: F64
    targets: F64
    names: list[str]
    times: F64
    weights: F64
    mesh_weights: F64

    def positions_at_keys(self) -> F64:
        """(K, V, 3): base + sum(weights * targets) at every animation key."""
        out: F64 = self.rest[None] + np.einsum("kt,tvc->kvc", self.weights, self.targets)
        return out

    def positions(self, t: float) -> F64:
        """(V, 3) at time ``t`` with LINEAR interpolation of the weights (clamped at the ends)."""
        w = np.array([np.interp(t, self.times, self.weights[:, j]) for j in range(self.weights.shape[1])])
        out: F64 = self.rest + np.einsum("t,tvc->vc", w, self.targets)
        return out


_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_DTYPE = {pygltflib.FLOAT: np.float32, pygltflib.UNSIGNED_INT: np.uint32, pygltflib.UNSIGNED_SHORT: np.uint16,
          pygltflib.UNSIGNED_BYTE: np.uint8, pygltflib.SHORT: np.int16, pygltflib.BYTE: np.int8}


def _read_view(gltf: pygltflib.GLTF2, blob: bytes, view: int, offset: int, dtype: Any, count: int,
               ncomp: int) -> NDArray[Any]:
    bv = gltf.bufferViews[view]
    item = np.dtype(dtype).itemsize * ncomp
    stride = bv.byteStride or item
    start = (bv.byteOffset or 0) + (offset or 0)
    if count and start + stride * (count - 1) + item > (bv.byteOffset or 0) + bv.byteLength:
        raise ValueError(f"bufferView {view} is too short for {count} elements")
    raw = np.frombuffer(blob, dtype=np.uint8, count=stride * (count - 1) + item if count else 0, offset=start)
    if stride == item:
        return np.frombuffer(raw.tobytes(), dtype=dtype).reshape(count, ncomp)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(count, item), strides=(stride, 1))
    return np.frombuffer(rows.copy().tobytes(), dtype=dtype).reshape(count, ncomp)


def read_accessor(gltf: pygltflib.GLTF2, blob: bytes, index: int) -> F64:
    """An accessor's elements as float64 ``(count, ncomp)``, sparse substitution applied."""
    acc = gltf.accessors[index]
    ncomp = _NCOMP[acc.type]
    dtype = _DTYPE[acc.componentType]
    if acc.bufferView is None:
        out = np.zeros((acc.count, ncomp))
    else:
        out = _read_view(gltf, blob, acc.bufferView, acc.byteOffset or 0, dtype, acc.count, ncomp).astype(
            np.float64)
    if acc.sparse is not None and acc.sparse.count:
        sp = acc.sparse
        idx = _read_view(gltf, blob, sp.indices.bufferView, sp.indices.byteOffset or 0,
                         _DTYPE[sp.indices.componentType], sp.count, 1)[:, 0].astype(np.int64)
        vals = _read_view(gltf, blob, sp.values.bufferView, sp.values.byteOffset or 0, dtype, sp.count, ncomp)
        out[idx] = vals
    return out


def load_gltf(path: str | os.PathLike[str]) -> tuple[pygltflib.GLTF2, bytes]:
    """A ``.glb`` / ``.gltf`` file's document and its buffer 0 (the GLB blob or the embedded data URI);
    an unreadable file is one :class:`FileFormatError` line."""
    p = Path(path)
    try:
        gltf = pygltflib.GLTF2().load(str(p))
    except FileNotFoundError:
        raise FileFormatError(p, "", "no such file") from None
    except Exception as e:  # pygltflib raises many kinds for a broken file
        raise FileFormatError(p, "", f"not a readable glTF file ({e.__class__.__name__}: {e})") from None
    if gltf is None:
        raise FileFormatError(p, "", "not a readable glTF file")
    try:
        if gltf.buffers and gltf.buffers[0].uri and gltf.buffers[0].uri.startswith("data:"):
            blob = gltf.decode_data_uri(gltf.buffers[0].uri)
        else:
            blob = gltf.binary_blob() or b""
    except (IndexError, TypeError, ValueError, KeyError, AttributeError) as e:
        raise FileFormatError(p, "buffers[0]", f"{e.__class__.__name__}: {e}") from None
    return gltf, blob


def read_gltf(path: str | os.PathLike[str]) -> MorphAnimation:
    """Read back a ``.glb``/``.gltf`` written by :func:`write_gltf` (mesh 0, primitive 0, animation 0).

    Any problem is one :class:`FileFormatError` line naming the file, the place and the reason.
    """
    p = Path(path)
    gltf, blob = load_gltf(p)
    try:
        where = "meshes[0].primitives[0]"
        prim = gltf.meshes[0].primitives[0]
        rest = read_accessor(gltf, blob, prim.attributes.POSITION)
        where += ".targets"
        # pygltflib gives targets as dicts when it loads a file, as Attributes when it built them.
        tpos = [ta["POSITION"] if isinstance(ta, dict) else ta.POSITION for ta in prim.targets or []]
        targets = np.stack([read_accessor(gltf, blob, i) for i in tpos]) if tpos else np.zeros((0, len(rest), 3))
        names = list((gltf.meshes[0].extras or {}).get("targetNames", [f"target{j}" for j in range(len(targets))]))
        mesh_w = np.array(gltf.meshes[0].weights or np.zeros(len(targets)), dtype=np.float64)
        if gltf.animations:
            where = "animations[0].samplers[0]"
            smp = gltf.animations[0].samplers[0]
            times = read_accessor(gltf, blob, smp.input)[:, 0]
            weights = read_accessor(gltf, blob, smp.output)[:, 0].reshape(len(times), len(targets))
        else:
            times, weights = np.zeros(1), mesh_w[None]
    except (IndexError, TypeError, ValueError, KeyError, AttributeError) as e:
        raise FileFormatError(p, where, f"{e.__class__.__name__}: {e}") from None
    return MorphAnimation(rest, targets, names, times, weights, mesh_w)


# ------------------------------------------------------------------------------------------- validator


def tools_dir() -> Path:
    """``tools/`` at the repository root, where ``npm ci`` installs the Khronos validator."""
    return Path(__file__).resolve().parents[2] / "tools"


def validate(path: str | os.PathLike[str], timeout: float = 120.0) -> dict[str, Any]:
    """Run the Khronos glTF validator (``node tools/validate_gltf.js``) on ``path``; its JSON report.

    Raises ``FileNotFoundError`` when node or the npm package is missing (``cd tools && npm ci``).
    """
    import json
    import shutil
    import subprocess

    node = shutil.which("node")
    script = tools_dir() / "validate_gltf.js"
    if node is None:
        raise FileNotFoundError("node is not on PATH")
    if not (tools_dir() / "node_modules" / "gltf-validator").is_dir():
        raise FileNotFoundError(f"gltf-validator is not installed: run 'npm ci' in {tools_dir()}")
    proc = subprocess.run([node, str(script), str(path)], capture_output=True, text=True, timeout=timeout,
                          check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"gltf validator failed: {proc.stderr.strip()}")
    report: dict[str, Any] = json.loads(proc.stdout)
    return report
