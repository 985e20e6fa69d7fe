"""Skinned glTF: the jaw, lids, eyes, tongue and head as joints of a skin, the muscles as morph targets.

Why: a baked export (:func:`app.export.gltf.write_gltf`) adds a morph target for the rotations of every
kept key, so its size grows with the clip (the yawn: 50 MB). Engines, Blender and three.js expect the
rigid parts as joints, the animation as joint rotations plus morph weights: the file is the character
plus a few numbers per joint and frame.

What goes in the file (on top of :func:`app.export.gltf.build_gltf`'s mesh and its 26 muscle targets):

* the skeleton of :func:`facecore.skinning.build_skeleton`: each part's weight range split over a few
  joints so that linear blend skinning follows the rig's angle-scaled hinges (its docstring says why),
  joints named after their part (``head``, ``jaw``, ``eye_l``, ``jaw_1of3``, ``jaw@head_5of16``) in a
  hierarchy (the neck chain carries the jaw, the jaw the tongue); every joint's bind pose is its pivot
  with no rotation, so its inverse bind matrix is a translation;
* JOINTS_0 / WEIGHTS_0 on every primitive: at most four influences a vertex (glTF's core limit);
* one animation: the muscle weights (as in the baked export) plus, for each joint that moves in the clip,
  its local rotation and translation at every sample (LINEAR: slerp between samples).

Skinning is exact at the split nodes and close between them; :func:`write_skinned` measures the
difference against ``facecore.deform`` at every exported frame and returns it (``max_error``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib  # type: ignore[import-untyped]
from numpy.typing import NDArray

from facecore.deform import LINEAR_INDEX, deform
from facecore.errors import FileFormatError
from facecore.face import Face
from facecore.skinning import Skeleton, build_skeleton, joint_maps

F64 = NDArray[np.float64]

#: The skinning error allowed at every exported frame, as a fraction of the head height: 0.5 mm on the
#: built-in head (0.302 m tall). The skeleton is split for half of it, leaving room for parts that mix.
MAX_ERROR = 0.5e-3 / 0.3023
SPLIT_TOL = 0.5 * MAX_ERROR


def skeleton_for(face: Face) -> Skeleton:
    """The face's skeleton, split for :data:`SPLIT_TOL` of its height (cached on the face: a few seconds
    on a large head)."""
    cached = getattr(face, "_skeleton", None)
    if isinstance(cached, Skeleton):
        return cached
    sk = build_skeleton(face.chain, face.rest, SPLIT_TOL * face.height)
    object.__setattr__(face, "_skeleton", sk)
    return sk


# ------------------------------------------------------------------------------------ joint transforms


def quaternions(m: F64) -> F64:
    """(..., 4) unit quaternions (x, y, z, w) of rotation matrices (..., 3, 3) (Shepperd's method: the
    largest of the four candidates, so no division by a small number)."""
    m = np.asarray(m, dtype=np.float64)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)
    k = np.argmax(cand, axis=-1)
    q = np.empty((*m.shape[:-2], 4))
    # w largest
    s = np.sqrt(np.maximum(1.0 + tr, 1e-300)) * 2
    qw = np.stack([(m[..., 2, 1] - m[..., 1, 2]) / s, (m[..., 0, 2] - m[..., 2, 0]) / s,
                   (m[..., 1, 0] - m[..., 0, 1]) / s, 0.25 * s], axis=-1)
    sx = np.sqrt(np.maximum(1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2], 1e-300)) * 2
    qx = np.stack([0.25 * sx, (m[..., 0, 1] + m[..., 1, 0]) / sx, (m[..., 0, 2] + m[..., 2, 0]) / sx,
                   (m[..., 2, 1] - m[..., 1, 2]) / sx], axis=-1)
    sy = np.sqrt(np.maximum(1.0 + m[..., 1, 1] - m[..., 0, 0] - m[..., 2, 2], 1e-300)) * 2
    qy = np.stack([(m[..., 0, 1] + m[..., 1, 0]) / sy, 0.25 * sy, (m[..., 1, 2] + m[..., 2, 1]) / sy,
                   (m[..., 0, 2] - m[..., 2, 0]) / sy], axis=-1)
    sz = np.sqrt(np.maximum(1.0 + m[..., 2, 2] - m[..., 0, 0] - m[..., 1, 1], 1e-300)) * 2
    qz = np.stack([(m[..., 0, 2] + m[..., 2, 0]) / sz, (m[..., 1, 2] + m[..., 2, 1]) / sz, 0.25 * sz,
                   (m[..., 1, 0] - m[..., 0, 1]) / sz], axis=-1)
    for i, qi in enumerate((qw, qx, qy, qz)):
        q[k == i] = qi[k == i]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return q


def rotation_of(q: F64) -> F64:
    """(..., 3, 3) from unit quaternions (..., 4) (x, y, z, w)."""
    x, y, z, w = (q[..., i] for i in range(4))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1)], axis=-2)


@dataclass
class SkinAnimation:
    """A skeleton and its joints' local transforms at every sample.

    ``rest_t`` (J, 3): each joint's bind translation relative to its parent (pivot minus the parent's
    pivot); ``times`` (K,); ``local_t`` (K, J, 3) and ``local_q`` (K, J, 4) (x, y, z, w), sign-continuous
    over time so LINEAR slerp takes the short way.
    """

    skeleton: Skeleton
    times: F64
    local_t: F64
    local_q: F64

    @property
    def rest_t(self) -> F64:
        sk = self.skeleton
        par = np.where(sk.parents < 0, 0, sk.parents)
        out: F64 = sk.pivots - np.where(sk.parents[:, None] < 0, 0.0, sk.pivots[par])
        return out

    def weights32(self) -> NDArray[np.float32]:
        """The skin weights as float32 rows that sum to 1 in float32 (the validator's rule)."""
        w = self.skeleton.weights.astype(np.float32)
        big = np.argmax(w, axis=1)
        rows = np.arange(len(w))
        w[rows, big] += np.float32(1.0) - w.sum(axis=1, dtype=np.float32)
        return w

    def moving(self, eps: float = 1e-9) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """(J,) which joints' translation and rotation change over the samples (the rest are constant)."""
        dt = np.max(np.abs(self.local_t - self.local_t[:1]), axis=(0, 2)) > eps
        dq = np.max(np.abs(self.local_q - self.local_q[:1]), axis=(0, 2)) > eps
        return dt, dq

    def add_to(self, gltf: pygltflib.GLTF2, blob: Any, anim: pygltflib.Animation, times_accessor: int) -> None:
        """Append the joint nodes, the skin (on node 0, the mesh) and the joints' channels to ``anim``."""
        sk = self.skeleton
        base = len(gltf.nodes)
        dt, dq = self.moving()
        rest_t = self.rest_t
        for j in range(sk.n_joints):
            node = pygltflib.Node(name=sk.names[j])
            t0 = self.local_t[0, j] if not dt[j] else rest_t[j]
            if np.any(np.abs(t0) > 0):
                node.translation = [float(x) for x in t0]
            q0 = self.local_q[0, j]
            if not dq[j] and np.max(np.abs(q0 - (0, 0, 0, 1))) > 1e-12:
                node.rotation = [float(x) for x in q0]
            node.children = [base + int(c) for c in np.flatnonzero(sk.parents == j)]
            gltf.nodes.append(node)
        ibm = np.zeros((sk.n_joints, 4, 4), dtype=np.float32)
        ibm[:] = np.eye(4, dtype=np.float32)
        ibm[:, :3, 3] = -sk.pivots
        # glTF matrices are column-major: the transpose's rows are the columns.
        acc = blob.accessor(np.ascontiguousarray(np.transpose(ibm, (0, 2, 1))).reshape(sk.n_joints, 16), "MAT4")
        gltf.skins.append(pygltflib.Skin(name="face", inverseBindMatrices=acc, skeleton=base,
                                         joints=[base + j for j in range(sk.n_joints)]))
        gltf.nodes[0].skin = len(gltf.skins) - 1
        gltf.scenes[0].nodes.append(base)
        for j in range(sk.n_joints):
            for moving, path, data, kind in ((dt[j], "translation", self.local_t[:, j], "VEC3"),
                                             (dq[j], "rotation", self.local_q[:, j], "VEC4")):
                if not moving:
                    continue
                out = blob.accessor(data.astype(np.float32), kind)
                anim.samplers.append(pygltflib.AnimationSampler(input=times_accessor, output=out,
                                                                interpolation=pygltflib.ANIM_LINEAR))
                anim.channels.append(pygltflib.AnimationChannel(
                    sampler=len(anim.samplers) - 1,
                    target=pygltflib.AnimationChannelTarget(node=base + j, path=path)))


def animate(face: Face, sk: Skeleton, times: F64, values: F64) -> tuple[SkinAnimation, F64]:
    """The joints' local transforms at each sample, and their world maps (K, J, 3, 4)."""
    maps = joint_maps(face.chain, sk, values)
    k, j = maps.shape[:2]
    world = np.zeros((k, j, 4, 4))
    world[:, :, :3, :] = maps
    world[:, :, 3, 3] = 1.0
    world[:, :, :3, 3] += np.einsum("kjab,jb->kja", maps[:, :, :, :3], sk.pivots)  # W = A T(pivot)
    par = np.where(sk.parents < 0, 0, sk.parents)
    wp = world[:, par]
    wp[:, sk.parents < 0] = np.eye(4)
    # rigid inverse of the parent's world map: [R^T, -R^T t]
    rpt = np.swapaxes(wp[:, :, :3, :3], 2, 3)
    local_r = rpt @ world[:, :, :3, :3]
    local_t = np.einsum("kjab,kjb->kja", rpt, world[:, :, :3, 3] - wp[:, :, :3, 3])
    q = quaternions(local_r)
    for i in range(1, len(q)):  # the short way round between samples
        flip = np.sum(q[i] * q[i - 1], axis=-1) < 0
        q[i, flip] *= -1.0
    return SkinAnimation(sk, np.asarray(times, dtype=np.float64), local_t, q), maps


def skinning_error(face: Face, anim: SkinAnimation, maps: F64, values: F64) -> tuple[float, int]:
    """(largest distance in metres, frame) between the skinned mesh (float32 skin weights, as written)
    and ``facecore.deform`` over every sample; only vertices that some joint moves are compared (the
    others are bit-identical in both)."""
    sk = anim.skeleton
    w32 = anim.weights32().astype(np.float64)
    moved = np.flatnonzero(np.any((sk.joints != 0) & (w32 > 0), axis=1))
    if moved.size == 0:
        return 0.0, 0
    lin = values.copy()
    rigid = np.ones(values.shape[1], dtype=bool)
    rigid[LINEAR_INDEX] = False
    lin[:, rigid] = 0.0
    worst, at = 0.0, 0
    jm, wm = sk.joints[moved], w32[moved]
    for k in range(len(values)):
        p = deform(face, lin[k])[moved]
        blend = np.einsum("vi,viab->vab", wm, maps[k][jm])
        got = np.einsum("vab,vb->va", blend[:, :, :3], p) + blend[:, :, 3]
        err = float(np.max(np.linalg.norm(got - deform(face, values[k])[moved], axis=1)))
        if err > worst:
            worst, at = err, k
    return worst, at


@dataclass
class SkinnedExport:
    """What :func:`write_skinned` wrote: the skeleton, the number of samples, and the largest skinning
    error (m) against ``facecore.deform`` at any sample (``error_frame``)."""

    skeleton: Skeleton
    n_frames: int
    n_channels: int
    max_error: float
    error_frame: int


def write_skinned(path: str | os.PathLike[str], face: Face, times: object, values: object, *,
                  name: str = "unit", normals: bool = True, check: bool = True) -> SkinnedExport:
    """Write the motion ``(times (K,), values (K, 39))`` on ``face`` as a skinned ``.glb`` / ``.gltf``,
    atomically; ``check`` measures the skinning error at every sample (see :func:`skinning_error`)."""
    from app.export.gltf import bake, build_gltf, motion_arrays, save_gltf

    t, vals = motion_arrays(times, values, "skinned export")
    baked = bake(face, t, vals, normals=normals, rigid=False)
    sk = skeleton_for(face)
    anim, maps = animate(face, sk, t, vals)
    gltf, data = build_gltf(face, baked, name, skin=anim)
    save_gltf(path, gltf, data)
    err, at = skinning_error(face, anim, maps, vals) if check else (float("nan"), 0)
    n_channels = len(gltf.animations[0].channels) - 1 if gltf.animations else 0
    return SkinnedExport(sk, len(t), n_channels, err, at)


# --------------------------------------------------------------------------------------------- reading


@dataclass
class SkinnedPlayer:
    """A glTF file's first skinned mesh as a viewer plays it, read with nothing but the file.

    ``positions(t)`` (D, 3): glTF vertices (a UV seam's copies included; ``source`` (D,) maps each to the
    face's vertex) at time t: morph weights, joint TRS sampled LINEAR (slerp), world matrices down the
    hierarchy, skinning matrices ``world @ inverseBind``, linear blend skinning.
    """

    rest: F64
    targets: F64
    names: list[str]
    joint_names: list[str]
    source: NDArray[np.int64]
    joints: NDArray[np.int64]
    weights: F64
    ibm: F64
    node_parent: NDArray[np.int64]
    node_t: F64
    node_q: F64
    joint_nodes: list[int]
    mesh_node: int
    channels: list[tuple[int, str, F64, F64]]
    end: float

    def _sample(self, times: F64, values: F64, t: float, path: str) -> F64:
        if t <= times[0] or t >= times[-1]:
            end: F64 = np.asarray(values[0] if t <= times[0] else values[-1], dtype=np.float64)
            return end
        i = int(np.searchsorted(times, t, side="right")) - 1
        s = (t - times[i]) / (times[i + 1] - times[i])
        a, b = values[i], values[i + 1]
        if path != "rotation":
            out: F64 = (1 - s) * a + s * b
            return out
        d = float(np.dot(a, b))
        if d < 0:
            b, d = -b, -d
        if d > 0.9995:
            q = (1 - s) * a + s * b
        else:
            th = np.arccos(d)
            q = (np.sin((1 - s) * th) * a + np.sin(s * th) * b) / np.sin(th)
        res: F64 = q / np.linalg.norm(q)
        return res

    def world(self, t: float) -> tuple[F64, F64]:
        """(node world matrices (N, 4, 4), morph weights (T,)) at time t."""
        tr, qr = self.node_t.copy(), self.node_q.copy()
        mw = np.zeros(len(self.targets))
        for node, path, times, vals in self.channels:
            v = self._sample(times, vals, t, path)
            if path == "translation":
                tr[node] = v
            elif path == "rotation":
                qr[node] = v
            elif path == "weights":
                mw = v
        n = len(tr)
        local = np.zeros((n, 4, 4))
        local[:, :3, :3] = rotation_of(qr)
        local[:, :3, 3] = tr
        local[:, 3, 3] = 1.0
        world = np.zeros_like(local)
        done = np.zeros(n, dtype=bool)

        def solve(i: int) -> F64:
            if not done[i]:
                p = self.node_parent[i]
                world[i] = local[i] if p < 0 else solve(int(p)) @ local[i]
                done[i] = True
            out: F64 = world[i]
            return out

        for i in range(n):
            solve(i)
        return world, mw

    def positions(self, t: float) -> F64:
        world, mw = self.world(t)
        p = self.rest + np.einsum("t,tvc->vc", mw, self.targets)
        mats = world[self.joint_nodes] @ self.ibm  # (J, 4, 4)
        blend = np.einsum("vi,viab->vab", self.weights, mats[self.joints])
        out: F64 = np.einsum("vab,vb->va", blend[:, :3, :3], p) + blend[:, :3, 3]
        return out


def read_skinned(path: str | os.PathLike[str]) -> SkinnedPlayer:
    """Read a skinned ``.glb`` / ``.gltf`` (mesh 0's first primitive, skin 0, animation 0); any problem is
    one :class:`FileFormatError` naming the file and the place."""
    from app.export.gltf import load_gltf, read_accessor

    p = Path(path)
    gltf, blob = load_gltf(p)
    where = "skins[0]"
    try:
        sk = gltf.skins[0]
        mesh_node = next(i for i, nd in enumerate(gltf.nodes) if nd.mesh == 0)
        prim = gltf.meshes[0].primitives[0]

        def attr(a: Any, key: str) -> Any:
            return a[key] if isinstance(a, dict) else getattr(a, key)

        rest = read_accessor(gltf, blob, attr(prim.attributes, "POSITION"))
        tpos = [attr(ta, "POSITION") for ta in prim.targets or []]
        targets = np.stack([read_accessor(gltf, blob, i) for i in tpos]) if tpos else np.zeros((0, len(rest), 3))
        joints = read_accessor(gltf, blob, attr(prim.attributes, "JOINTS_0")).astype(np.int64)
        weights = read_accessor(gltf, blob, attr(prim.attributes, "WEIGHTS_0"))
        ibm = read_accessor(gltf, blob, sk.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        n = len(gltf.nodes)
        parent = -np.ones(n, dtype=np.int64)
        for i, nd in enumerate(gltf.nodes):
            for c in nd.children or []:
                parent[c] = i
        node_t = np.array([nd.translation or [0.0, 0.0, 0.0] for nd in gltf.nodes], dtype=np.float64)
        node_q = np.array([nd.rotation or [0.0, 0.0, 0.0, 1.0] for nd in gltf.nodes], dtype=np.float64)
        channels: list[tuple[int, str, F64, F64]] = []
        end = 0.0
        if gltf.animations:
            a = gltf.animations[0]
            for ch in a.channels:
                where = f"animations[0].channels[{a.channels.index(ch)}]"
                smp = a.samplers[ch.sampler]
                times = read_accessor(gltf, blob, smp.input)[:, 0]
                vals = read_accessor(gltf, blob, smp.output)
                if ch.target.path == "weights":
                    vals = vals[:, 0].reshape(len(times), -1)
                channels.append((ch.target.node, ch.target.path, times, vals))
                end = max(end, float(times[-1]))
        extras = gltf.meshes[0].extras or {}
        source = np.asarray(extras.get("sourceVertex", np.arange(len(rest))), dtype=np.int64)
    except (IndexError, TypeError, ValueError, KeyError, AttributeError, StopIteration) as e:
        raise FileFormatError(p, where, f"{e.__class__.__name__}: {e}") from None
    return SkinnedPlayer(rest, targets, list(extras.get("targetNames", [])),
                         [gltf.nodes[j].name or "" for j in sk.joints], source, joints, weights, ibm, parent,
                         node_t, node_q, list(sk.joints), mesh_node, channels, end)
