"""A small synthetic, exactly left/right symmetric test face: an ellipsoid head with two eyeballs and a
tongue, and a rig placed by hand on it.

It exists so the model (controls, deformation, solvers, files) can be tested and benchmarked on something
tiny and fully known; the built-in head (``facecore.head``) is what users see.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .face import PARTS, Face
from .polar import polar_faces
from .rig import Eye, Head, Hinge, Jaw, Muscle, Rig, Sphincter

F64 = NDArray[np.float64]

# Semi-axes of the head ellipsoid (m): a small adult head, face toward +z.
_AXES = np.array([0.075, 0.11, 0.09])


def uv_sphere(centre: F64, radii: F64, n_lat: int, n_lon: int) -> tuple[F64, NDArray[np.int64]]:
    """A UV ellipsoid whose vertex set is symmetric under x -> -x (longitudes at 2*pi*k/n_lon, n_lon even).

    Returns (vertices (V, 3), faces (F, 3)) with the poles as single vertices, outward winding.
    """
    assert n_lon % 2 == 0
    th = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    ph = 2.0 * np.pi * np.arange(n_lon) / n_lon
    t, p = np.meshgrid(th, ph, indexing="ij")
    ring = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], axis=-1).reshape(-1, 3)
    verts = np.vstack([[0.0, 1.0, 0.0], ring, [0.0, -1.0, 0.0]]) * radii + centre
    return verts, polar_faces(verts, n_lat - 1, n_lon, centre)


def _surface(x: float, y: float, inset: float = 0.0) -> F64:
    """The point of the head ellipsoid's front at (x, y), pushed ``inset`` metres inward along z."""
    s = 1.0 - (x / _AXES[0]) ** 2 - (y / _AXES[1]) ** 2
    return np.array([x, y, _AXES[2] * np.sqrt(max(s, 0.0)) - inset])


def _smoothstep(e0: float, e1: float, x: F64) -> F64:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    out: F64 = t * t * (3.0 - 2.0 * t)
    return out


# Muscles of the subject's left side as (name, origin (x, y), insertion (x, y), zone_deg); the right side
# mirrors them. Origins sit 8 mm under the skin (bone), insertions on it.
_MUSCLES_L = [
    ("frontalis_inner", (0.015, 0.095), (0.015, 0.048), 35.0),
    ("frontalis_outer", (0.042, 0.090), (0.042, 0.046), 35.0),
    ("corrugator", (0.008, 0.034), (0.030, 0.048), 30.0),
    ("nasalis", (0.012, -0.012), (0.013, 0.008), 30.0),
    ("levator_labii_nasi", (0.012, 0.030), (0.016, -0.012), 25.0),
    ("levator_labii", (0.026, 0.012), (0.016, -0.036), 25.0),
    ("zygomatic_major", (0.060, 0.012), (0.026, -0.050), 30.0),
    ("risorius", (0.066, -0.050), (0.028, -0.050), 25.0),
    ("depressor_anguli", (0.042, -0.092), (0.027, -0.056), 25.0),
    ("depressor_labii", (0.021, -0.092), (0.012, -0.063), 25.0),
    ("mentalis", (0.008, -0.090), (0.008, -0.070), 30.0),
]

EYE_CENTRE_L = np.array([0.032, 0.025, 0.070])
EYE_RADIUS = 0.012


def _muscle(name: str, o: tuple[float, float], i: tuple[float, float], zone: float) -> Muscle:
    origin, insertion = _surface(*o, inset=0.008), _surface(*i)
    length = float(np.linalg.norm(insertion - origin))
    return Muscle(name, origin, insertion, zone, length, 1.7 * length)


def synthetic_face(n_lat: int = 48, n_lon: int = 64) -> Face:
    """The synthetic symmetric test face (about n_lat * n_lon + 900 vertices) with a complete rig."""
    head_v, head_f = uv_sphere(np.zeros(3), _AXES, n_lat, n_lon)
    parts_v = [head_v]
    parts_f = [head_f]
    labels = [np.full(len(head_v), PARTS.index("skin"))]
    eye_c = {"l": EYE_CENTRE_L, "r": EYE_CENTRE_L * np.array([-1.0, 1.0, 1.0])}
    for side in ("l", "r"):
        v, f = uv_sphere(eye_c[side], np.full(3, EYE_RADIUS), 12, 16)
        parts_f.append(f + sum(len(x) for x in parts_v))
        parts_v.append(v)
        labels.append(np.full(len(v), PARTS.index(f"eye_{side}")))
    tv, tf = uv_sphere(np.array([0.0, -0.062, 0.055]), np.array([0.016, 0.006, 0.022]), 8, 12)
    parts_f.append(tf + sum(len(x) for x in parts_v))
    parts_v.append(tv)
    labels.append(np.full(len(tv), PARTS.index("tongue")))
    rest = np.vstack(parts_v)
    faces = np.vstack(parts_f)
    lab = np.concatenate(labels).astype(np.int16)
    n = len(rest)
    x, y, z = rest[:, 0], rest[:, 1], rest[:, 2]
    skin = (lab == PARTS.index("skin")).astype(np.float64)

    muscles: dict[str, Muscle] = {}
    for base, o, i, zone in _MUSCLES_L:
        muscles[f"{base}_l"] = _muscle(f"{base}_l", o, i, zone)
        muscles[f"{base}_r"] = _muscle(f"{base}_r", (-o[0], o[1]), (-i[0], i[1]), zone)
    muscles["procerus"] = _muscle("procerus", (0.0, 0.0), (0.0, 0.036), 30.0)

    sphincters = {
        "orbicularis_oris": Sphincter("orbicularis_oris", _surface(0.0, -0.055), np.eye(3),
                                      np.array([0.032, 0.02]), 0.025, 0.3, 0.01),
    }
    for side in ("l", "r"):
        c = eye_c[side]
        sphincters[f"orbicularis_oculi_{side}"] = Sphincter(
            f"orbicularis_oculi_{side}", _surface(c[0], c[1]), np.eye(3), np.array([0.026, 0.022]), 0.03,
            0.25, 0.0)

    front = _smoothstep(0.0, 0.03, z)
    jaw_w = np.maximum(_smoothstep(-0.045, -0.068, y) * front * skin, (lab == PARTS.index("tongue")))
    jaw = Jaw(Hinge(np.array([0.0, -0.02, 0.0]), np.array([1.0, 0.0, 0.0]), jaw_w.astype(np.float64), 20.0),
              np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), 0.05)

    eyelids: dict[str, Hinge] = {}
    eyes: dict[str, Eye] = {}
    for side in ("l", "r"):
        c = eye_c[side]
        near = (_smoothstep(0.02, 0.012, np.abs(x - c[0])) * _smoothstep(c[1] - 0.002, c[1] + 0.004, y)
                * _smoothstep(c[1] + 0.022, c[1] + 0.014, y) * front * skin)
        eyelids[side] = Hinge(c.copy(), np.array([1.0, 0.0, 0.0]), near, 35.0)
        eyes[side] = Eye(c.copy(), np.array([-1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]),
                         (lab == PARTS.index(f"eye_{side}")).astype(np.float64))
    tongue_w = np.where(lab == PARTS.index("tongue"), np.clip((z - 0.035) / 0.04, 0.0, 1.0), 0.0)
    tongue = Hinge(np.array([0.0, -0.062, 0.035]), np.array([-1.0, 0.0, 0.0]), tongue_w, 30.0)
    head = Head(np.array([0.0, -0.08, -0.01]), np.eye(3), _smoothstep(-0.11, -0.07, y))
    rig = Rig(n, muscles, sphincters, jaw, eyelids, eyes, tongue, head, masks={"skin": skin})
    rig.validate()

    def nearest(p: F64, part: str = "skin") -> int:
        cand = np.flatnonzero(lab == PARTS.index(part))
        return int(cand[np.argmin(np.linalg.norm(rest[cand] - p, axis=1))])

    lm = {
        "8.3": nearest(_surface(0.028, -0.055)), "8.4": nearest(_surface(-0.028, -0.055)),
        "2.2": nearest(_surface(0.0, -0.049)), "2.3": nearest(_surface(0.0, -0.061)),
        "2.1": nearest(_surface(0.0, -0.09)),
        "3.1": nearest(_surface(eye_c["l"][0], eye_c["l"][1] + 0.012)),
        "3.2": nearest(_surface(eye_c["r"][0], eye_c["r"][1] + 0.012)),
        "3.5": nearest(eye_c["l"] + np.array([0, 0, EYE_RADIUS]), "eye_l"),
        "3.6": nearest(eye_c["r"] + np.array([0, 0, EYE_RADIUS]), "eye_r"),
        "4.1": nearest(_surface(0.012, 0.05)), "4.2": nearest(_surface(-0.012, 0.05)),
        "4.5": nearest(_surface(0.042, 0.048)), "4.6": nearest(_surface(-0.042, 0.048)),
        "9.3": nearest(_surface(0.0, -0.005)),
    }
    return Face(rest, faces, rig, lm, lab, name="synthetic")
