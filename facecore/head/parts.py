"""The built-in head's separate parts: eyeballs (sclera, iris, pupil), teeth, gums and tongue.

Each part is built for the subject's left side (or symmetric about x = 0 by construction) and mirrored, so
the whole head keeps an exact vertex mirror map. Teeth, gums and tongue are small signed distance fields
polygonised like the skin (half grid, mirror, weld).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..polar import polar_faces
from . import design as D
from .meshing import march_half, mirror_part, taubin

__all__ = ["eyeball", "eyelashes", "gum_mesh", "mirror_part", "teeth_mesh", "tongue_mesh"]
from .sdf import F64, Grid, Shape, axis_samples, capsule, ellipsoid, smin

I64 = NDArray[np.int64]


# ------------------------------------------------------------------------------------------- eyeballs


def eyeball(centre: F64, n_lon: int = 36) -> tuple[F64, I64, NDArray[np.str_]]:
    """A left eyeball looking along +z: positions (V, 3), faces (F, 3) and a part name per vertex
    ("pupil", "iris" or "sclera"). Latitude rings fall on the pupil and iris edges so the colours change
    crisply; the cornea bulges in front of the iris."""
    r = D.EYEBALL_RADIUS
    tp = np.arcsin(D.PUPIL_RADIUS / r)
    ti = np.arcsin(D.IRIS_RADIUS / r)
    eps = 0.004
    # Polar angle of each ring from the front pole: dense over the iris, coarser behind.
    rings = np.concatenate([np.linspace(0.0, tp - eps, 4)[1:], [tp + eps], np.linspace(tp + eps, ti - eps, 5)[1:],
                            [ti + eps], np.linspace(ti + eps, np.pi, 20)[1:-1]])
    lon = 2.0 * np.pi * np.arange(n_lon) / n_lon
    t, p = np.meshgrid(rings, lon, indexing="ij")
    # The cornea: a cap over the iris, blended out to the sclera.
    tc = ti + 0.12
    bulge = D.CORNEA_BULGE * np.clip((np.cos(t) - np.cos(tc)) / (1 - np.cos(tc)), 0.0, 1.0) ** 1.5
    rad = r + bulge
    ring = np.stack([rad * np.sin(t) * np.cos(p), rad * np.sin(t) * np.sin(p), rad * np.cos(t)], axis=-1)
    front = np.array([[0.0, 0.0, r + D.CORNEA_BULGE]])
    back = np.array([[0.0, 0.0, -r]])
    pos = np.vstack([front, ring.reshape(-1, 3), back]) + centre
    faces = polar_faces(pos, len(rings), n_lon, centre)
    polar = np.concatenate([[0.0], t.ravel(), [np.pi]])
    names = np.where(polar < tp, "pupil", np.where(polar < ti, "iris", "sclera"))
    return pos, faces, names


# ---------------------------------------------------------------------------------------------- teeth


def arch_point(arch: tuple[float, float], s: float, z0: float) -> tuple[F64, F64]:
    """The point at arc length ``s`` along a (left) dental arch from the midline, and the unit tangent."""
    a, b = arch
    ts = np.linspace(0.0, 1.7, 2000)
    pts = np.stack([a * np.sin(ts), np.zeros_like(ts), z0 - b * (1 - np.cos(ts))], axis=1)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    t = float(np.interp(s, arc, ts))
    p = np.array([a * np.sin(t), 0.0, z0 - b * (1 - np.cos(t))])
    tan = np.array([a * np.cos(t), 0.0, -b * np.sin(t)])
    return p, tan / np.linalg.norm(tan)


def _tooth(centre: F64, tangent: F64, width: float, height: float, thick: float, up: float) -> Shape:
    """One crown (and a stub of root) as a rounded box in the arch frame; ``up`` +1 grows the tooth up
    from its edge (lower teeth), -1 down (upper teeth). The labial face tapers toward the edge."""
    nrm = np.cross(tangent, np.array([0.0, 1.0, 0.0]))  # outward (labial) for the left arch
    nrm /= np.linalg.norm(nrm)
    root = height + 0.006  # hidden inside the gum
    cy = centre[1] + up * 0.5 * (root - 0.0) * 1.0
    half = np.array([0.5 * width - 0.0004, 0.5 * root, 0.5 * thick])
    rnd = min(0.0012, 0.3 * thick)

    def fn(x: F64, y: F64, z: F64) -> F64:
        dx, dy, dz = x - centre[0], y - cy, z - centre[2]
        lx = dx * tangent[0] + dz * tangent[2]
        lz = dx * nrm[0] + dz * nrm[2]
        ly = dy
        # Thinner toward the biting edge: the half-thickness grows from 35 % at the edge.
        edge_dist = np.clip((ly * up + half[1]) / (2 * half[1]), 0.0, 1.0)
        hz = half[2] * (0.35 + 0.65 * np.sqrt(np.clip(edge_dist * 2.2, 0.0, 1.0)))
        hx = half[0] * (0.85 + 0.15 * np.sqrt(np.clip(edge_dist * 3.0, 0.0, 1.0)))
        qx = np.abs(lx) - hx + rnd
        qy = np.abs(ly) - half[1] + rnd
        qz = np.abs(lz + (half[2] - hz) * 0.6) - hz + rnd
        out: F64 = (np.sqrt(np.maximum(qx, 0) ** 2 + np.maximum(qy, 0) ** 2 + np.maximum(qz, 0) ** 2)
                    + np.minimum(np.maximum(qx, np.maximum(qy, qz)), 0.0) - rnd)
        return out

    ext = np.array([width, root, width]) * 0.75 + thick
    return Shape(fn, centre + np.array([0, up * 0.5 * root, 0]) - ext, centre + np.array([0, up * 0.5 * root, 0]) + ext)


def teeth_shapes(upper: bool) -> list[Shape]:
    """The crowns of one (left) half arch, in rest position for the upper row and in occlusion for the
    lower row (the caller opens the lower row to its rest)."""
    if upper:
        arch, table, y_edge, z0, up = D.UPPER_ARCH, D.UPPER_TEETH, D.UPPER_INCISAL_Y, D.UPPER_INCISOR_Z, 1.0
    else:
        arch, table, up = D.LOWER_ARCH, D.LOWER_TEETH, -1.0
        y_edge = D.UPPER_INCISAL_Y + D.OVERBITE
        z0 = D.UPPER_INCISOR_Z - D.OVERJET
    shapes: list[Shape] = []
    s = 0.0
    for i, (_, w, h, th) in enumerate(table):
        p, tan = arch_point(arch, s + 0.5 * w, z0)
        nrm = np.cross(tan, np.array([0.0, 1.0, 0.0]))
        nrm /= np.linalg.norm(nrm)
        # Back teeth sit a little higher (upper) / lower (lower): the curve of Spee, and the incisors'
        # labial faces are on the arch, so the tooth centre is half a thickness inside it.
        spee = 0.0006 * i
        centre = p - nrm * 0.5 * th + np.array([0.0, y_edge + up * spee, 0.0])
        shapes.append(_tooth(centre, tan, w, h, th, up))
        s += w
    return shapes


def gum_shape(upper: bool) -> Shape:
    """The gum: a tube along the arch over the tooth necks."""
    if upper:
        arch, table, y, z0 = D.UPPER_ARCH, D.UPPER_TEETH, D.UPPER_INCISAL_Y + 0.0105, D.UPPER_INCISOR_Z
    else:
        arch, table = D.LOWER_ARCH, D.LOWER_TEETH
        y, z0 = D.UPPER_INCISAL_Y + D.OVERBITE - 0.0095, D.UPPER_INCISOR_Z - D.OVERJET
    total = sum(t[1] for t in table)
    pts = []
    for s in np.linspace(-0.004, total, 12):
        p, tan = arch_point(arch, max(s, 0.0), z0)
        nrm = np.cross(tan, np.array([0.0, 1.0, 0.0]))
        nrm /= np.linalg.norm(nrm)
        if s < 0:
            p = p + tan * s
        pts.append(p - nrm * 0.0036 + np.array([0.0, y, 0.0]))
    caps = [capsule(pts[i], pts[i + 1], 0.0042) for i in range(len(pts) - 1)]
    lo = np.min([c.lo for c in caps], axis=0)
    hi = np.max([c.hi for c in caps], axis=0)

    def fn(x: F64, yy: F64, z: F64) -> F64:
        d = caps[0](x, yy, z)
        for c in caps[1:]:
            d = smin(d, c(x, yy, z), 0.002)
        return d

    return Shape(fn, lo, hi)


def tongue_shape() -> Shape:
    """The tongue: a flattened body resting on the floor of the mouth inside the lower arch, tip behind the
    lower incisors, with a shallow midline groove."""
    z0 = D.UPPER_INCISOR_Z - D.OVERJET
    body = ellipsoid([0.0, D.UPPER_INCISAL_Y - 0.0085, z0 - 0.030], [0.0185, 0.0080, 0.030])
    tip = ellipsoid([0.0, D.UPPER_INCISAL_Y - 0.0085, z0 - 0.012], [0.0135, 0.0052, 0.010])

    def fn(x: F64, y: F64, z: F64) -> F64:
        d = smin(body(x, y, z), tip(x, y, z), 0.006)
        groove = 0.0012 * np.exp(-(x / 0.003) ** 2)
        out: F64 = d + groove * (y > D.UPPER_INCISAL_Y - 0.0085)
        return out

    return Shape(fn, np.minimum(body.lo, tip.lo) - 0.002, np.maximum(body.hi, tip.hi) + 0.002)


def _march_symmetric(shapes: list[Shape], step: float, k: float = 0.0) -> tuple[F64, I64, I64]:
    lo = np.min([s.lo for s in shapes], axis=0) - 3 * step
    hi = np.max([s.hi for s in shapes], axis=0) + 3 * step
    g = Grid(axis_samples([(0.0, step)], max(hi[0], 3 * step)), axis_samples([(lo[1], step)], hi[1]),
             axis_samples([(lo[2], step)], hi[2]))
    for s in shapes:
        g.add(s, k)
    pos, faces, mirror = march_half(g)
    pos = taubin(pos, faces, mirror, iterations=3)
    return pos, faces, mirror


def teeth_mesh(upper: bool) -> tuple[F64, I64, I64]:
    """Both halves of one tooth row (the lower row in occlusion): positions, faces, mirror map."""
    return _march_symmetric(teeth_shapes(upper), 0.00125)


def gum_mesh(upper: bool) -> tuple[F64, I64, I64]:
    return _march_symmetric([gum_shape(upper)], 0.0019)


def tongue_mesh() -> tuple[F64, I64, I64]:
    return _march_symmetric([tongue_shape()], 0.0021)


def right_eye(pos: F64, faces: I64) -> tuple[F64, I64]:
    return mirror_part(pos, faces)


# ------------------------------------------------------------------------------------------- eyelashes


def eyelashes(centre: F64, upper: bool) -> tuple[F64, I64, F64]:
    """The lashes of one (left) lid margin: positions (V, 3), faces (F, 3) and each vertex's root (V, 3).

    Each clump is a closed, tapered blade with a diamond cross-section (flat along the margin), rooted
    0.3 mm inside the lid at the front edge of its margin and curling away from the eye. The roots overlap,
    so the margin carries one continuous dark lash line; the rig moves every lash vertex as the lid vertex at
    its root moves (``build._attach_lashes``), so the lashes stay on the lid when it closes.
    """
    n_clumps = D.UPPER_LASHES if upper else D.LOWER_LASHES
    short, long_ = D.UPPER_LASH_MM if upper else D.LOWER_LASH_MM
    curl = np.radians(D.UPPER_LASH_CURL_DEG if upper else D.LOWER_LASH_CURL_DEG)
    r_root = D.EYE_RADIUS + D.LID_GAP + 0.80 * D.LID_THICKNESS
    span = D.EYE_OUTER_X - D.EYE_INNER_X

    def root_at(x: float) -> F64:
        dy = float(D.lid_margin_height(np.array([x]), upper)[0]) + (0.0002 if upper else -0.0002)
        dx = x - centre[0]
        dz = np.sqrt(max(r_root ** 2 - dx * dx - dy * dy, 1e-8))
        return np.array([x, centre[1] + dy, centre[2] + dz])

    segs = 4
    pos: list[F64] = []
    roots: list[F64] = []
    faces: list[list[int]] = []
    axes: list[tuple[F64, F64]] = []  # per face, the clump axis segment it lies along (to wind it outward)
    vert_up = np.array([0.0, 1.0 if upper else -1.0, 0.0])
    for k in range(n_clumps):
        u = (k + 0.5) / n_clumps
        u = 0.10 + 0.86 * u if upper else 0.18 + 0.74 * u
        # Deterministic irregularity: lashes differ a little in length and lean (no two neighbours alike).
        jitter = np.sin(12.9898 * (k + 1) + (0.0 if upper else 3.1)) * 43758.5453 % 1.0 - 0.5
        x = D.EYE_INNER_X + u * span
        root = root_at(x)
        tangent = root_at(x + 0.0005) - root_at(x - 0.0005)
        tangent /= np.linalg.norm(tangent)
        normal = (root - centre) / np.linalg.norm(root - centre)
        length = 0.001 * (short + (long_ - short) * np.sin(np.pi * u ** 0.85)) * (1.0 + 0.16 * jitter)
        d0 = normal + (0.15 if upper else 0.25) * vert_up
        d0 = d0 - tangent * (d0 @ tangent) + tangent * (0.35 * (u - 0.5) + 0.12 * jitter)  # fan out at the ends
        d0 /= np.linalg.norm(d0)
        b0 = vert_up - d0 * (vert_up @ d0)
        b0 /= np.linalg.norm(b0)
        start = len(pos)
        p = root - normal * 0.0003
        for i in range(segs + 1):
            t = i / segs
            a = curl * t ** 1.4 * (1.0 + 0.2 * jitter)
            d = np.cos(a) * d0 + np.sin(a) * b0
            m = np.cross(d, tangent)
            m /= np.linalg.norm(m)
            if i > 0:
                p = p + d * (length / segs)
            if i == segs:
                pos.append(p.copy())
                roots.append(root)
                break
            taper = 1.0 - 0.9 * t ** 0.7  # thin soon after the root: the line at the root, fine tips
            scale = 1.0 if upper else 0.7
            w, h = D.LASH_ROOT_HALF_WIDTH * taper * scale, D.LASH_ROOT_HALF_THICK * taper * scale
            for corner in (tangent * w, m * h, -tangent * w, -m * h):
                pos.append(p + corner)
                roots.append(root)
        tip = start + 4 * segs
        centres = [ring.mean(axis=0) for ring in np.split(np.array(pos[start:tip]), segs)] + [pos[tip]]
        for i in range(segs - 1):
            a0, a1 = start + 4 * i, start + 4 * (i + 1)
            for j in range(4):
                j1 = (j + 1) % 4
                faces += [[a0 + j, a0 + j1, a1 + j1], [a0 + j, a1 + j1, a1 + j]]
                axes += [(centres[i], centres[i + 1])] * 2
        last = start + 4 * (segs - 1)
        for j in range(4):
            faces.append([last + j, last + (j + 1) % 4, tip])
            axes.append((centres[segs - 1], centres[segs]))
        faces += [[start, start + 2, start + 1], [start, start + 3, start + 2]]  # the root cap
        axes += [(centres[1], centres[1] + (centres[1] - centres[0]))] * 2  # ahead of it: the cap faces back
    pv = np.array(pos)
    fv = np.array(faces, dtype=np.int64)
    return pv, _outward(pv, fv, np.array([a for a, _ in axes]), np.array([b for _, b in axes])), np.array(roots)


def _outward(pos: F64, faces: I64, a: F64, b: F64) -> I64:
    """Wind each triangle of the closed clumps outward: away from its clump's axis, the segment ``a``-``b``
    (F, 3 each) it lies along (the centroid's nearest point on it)."""
    v0, v1, v2 = pos[faces[:, 0]], pos[faces[:, 1]], pos[faces[:, 2]]
    nrm = np.cross(v1 - v0, v2 - v0)
    centroid = (v0 + v1 + v2) / 3.0
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", centroid - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0, 1)
    axis_pt = a + ab * t[:, None]
    out = faces.copy()
    flip = np.einsum("ij,ij->i", nrm, centroid - axis_pt) < 0.0
    out[flip] = out[flip][:, ::-1]
    return out
