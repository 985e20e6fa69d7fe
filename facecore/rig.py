"""The rig: everything SPEC.md section 2 needs to deform one mesh, as plain arrays.

A rig is data only: muscle lines, sphincter ellipses, hinge axes and per-vertex weights. The deformation
functions in :mod:`facecore.deform` read it; nothing here computes positions. Saved as versioned YAML
(``schema: mien/rig@1``, or ``mien/rig@2`` when it carries non-default :class:`Secondary` settings);
per-vertex arrays are stored sparse (the indices and values of their non-zero entries) so a 50k-vertex rig
stays a few hundred kB.

Conventions (SPEC.md section 1): metres, +y up, +z out of the face, +x to the subject's left. Every axis
is stored explicitly, so a rig fitted to a mesh in another frame needs no hidden convention; a rotation by a
positive angle about a stored axis follows the right-hand rule.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .controls import MUSCLE_NAMES, SPHINCTER_NAMES
from .errors import FileFormatError
from .yamlio import check_schema

F64 = NDArray[np.float64]

RIG_SCHEMA = "mien/rig@1"
#: Written when the rig's :class:`Secondary` settings are not the defaults: a rig@1 reader would silently
#: drop them (and draw the secondary motion the user turned off). Both versions are read; a rig@1 file
#: means the defaults.
RIG_SCHEMA_SECONDARY = "mien/rig@2"
RIG_VERSIONS = (1, 2)
#: The groups of the skin's secondary motion (facecore.bulges) a rig can scale, each covering both sides.
SECONDARY_GROUPS: tuple[str, ...] = ("cheek", "lower_lid", "chin", "brow")
#: A scale beyond this is a typing mistake, not a character (10x the modelled bulge is a tumour).
MAX_SECONDARY = 10.0
# Far beyond any head a studio animates (the 1M-vertex benchmark head included), and small enough that a
# corrupt count cannot make the reader allocate gigabytes.
MAX_VERTICES = 20_000_000
# A rig is in metres; anything beyond a kilometre is a unit mistake (and would overflow when deformed). The
# face reader holds its mesh to the same limit.
MAX_COORDINATE = 1e3


@dataclass
class Muscle:
    """A linear (Waters) muscle: bone ``origin`` V1, skin ``insertion`` V2, zone angle and radial falloff.

    ``falloff_start`` (Rs) and ``falloff_end`` (Rf) are distances from the origin in metres; ``mask`` names
    the vertex mask of the rig the muscle acts on (e.g. upper-lip muscles leave the lower lip alone).
    """

    name: str
    origin: F64
    insertion: F64
    zone_deg: float
    falloff_start: float
    falloff_end: float
    mask: str = "skin"

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.insertion - self.origin))


@dataclass
class Sphincter:
    """An elliptical sphincter (orbicularis oris / oculi) in its own frame.

    ``frame`` (3, 3): rows are the ellipse's x (semi-axis a), y (semi-axis b) and z (depth, out of the face)
    directions in mesh coordinates. ``squeeze``: the in-plane pull toward the centre at c = 1, f = 1 as a
    fraction of the vertex's offset; ``pucker``: the forward push in metres at c = 1, f = 1 (mouth only).
    """

    name: str
    centre: F64
    frame: F64
    semi_axes: F64  # (a, b)
    depth: float
    squeeze: float
    pucker: float
    mask: str = "skin"


@dataclass
class Hinge:
    """A weighted rotation about a ``pivot`` and ``axis``; the weight scales the angle per vertex."""

    pivot: F64
    axis: F64
    weights: F64
    angle_deg: float  # the angle at control value 1 (jaw: full opening; lid: the rest opening; tongue)


@dataclass
class Jaw:
    hinge: Hinge
    thrust_axis: F64  # forward, unit
    slide_axis: F64  # to the subject's left, unit
    mouth_width: float  # metres: J2 and J3 are in mouth widths (SPEC.md section 1)


@dataclass
class Eye:
    centre: F64
    pitch_axis: F64  # a positive pitch (looking up) is a right-handed rotation about this axis
    yaw_axis: F64  # a positive yaw (to the subject's left) likewise
    weights: F64  # 1 on the eyeball


@dataclass
class Head:
    pivot: F64  # FDP 7.1, the top of the spine
    frame: F64  # (3, 3), columns: the pitch (x), yaw (y) and roll (z) axes
    weights: F64  # 1 on the head, 0 at the base of the neck


@dataclass
class Secondary:
    """How much of the skin's secondary motion (:mod:`facecore.bulges`: cheek bunching, the lower lid
    pushed up, the chin boss, the brow) the rig applies. The motion itself is derived from the mesh and its
    feature points when the face loads; the rig stores only these scales. ``gain`` scales all of it (1 as
    modelled, 0 off); ``regions`` scales a group of :data:`SECONDARY_GROUPS` on top (missing: 1)."""

    gain: float = 1.0
    regions: dict[str, float] = field(default_factory=dict)

    @property
    def is_default(self) -> bool:
        return self.gain == 1.0 and all(v == 1.0 for v in self.regions.values())


@dataclass
class Rig:
    """Everything section 2 of SPEC.md needs; ``n_vertices`` fixes the length of every per-vertex array.

    Missing parts (a mesh without eyeballs or a tongue) are ``None``: their controls do nothing.
    ``muscles`` and ``sphincters`` are keyed by control name.
    """

    n_vertices: int
    muscles: dict[str, Muscle]
    sphincters: dict[str, Sphincter]
    jaw: Jaw | None
    eyelids: dict[str, Hinge]  # "l", "r"
    eyes: dict[str, Eye]  # "l", "r"
    tongue: Hinge | None
    head: Head | None
    masks: dict[str, F64] = field(default_factory=dict)
    secondary: Secondary = field(default_factory=Secondary)

    def mask(self, name: str) -> F64:
        m = self.masks.get(name)
        return np.ones(self.n_vertices) if m is None else m

    def validate(self) -> None:
        """Check every array's shape and every muscle's geometry; raise ``ValueError`` with the field."""
        n = self.n_vertices
        for name, m in self.muscles.items():
            if name not in MUSCLE_NAMES:
                raise ValueError(f"muscles.{name}: not one of the 23 linear muscles")
            _vec(m.origin, f"muscles.{name}.origin")
            _vec(m.insertion, f"muscles.{name}.insertion")
            if m.length <= 0:
                raise ValueError(f"muscles.{name}: origin and insertion coincide")
            if not 0 < m.zone_deg <= 180:
                raise ValueError(f"muscles.{name}.zone_deg: {m.zone_deg} is not in (0, 180]")
            if not 0 < m.falloff_start < m.falloff_end:
                raise ValueError(f"muscles.{name}: need 0 < falloff_start < falloff_end")
        for name, s in self.sphincters.items():
            if name not in SPHINCTER_NAMES:
                raise ValueError(f"sphincters.{name}: not a sphincter control")
            if np.asarray(s.frame).shape != (3, 3) or np.asarray(s.semi_axes).shape != (2,):
                raise ValueError(f"sphincters.{name}: frame must be 3x3 and semi_axes two numbers")
            if min(s.semi_axes) <= 0 or s.depth <= 0:
                raise ValueError(f"sphincters.{name}: semi_axes and depth must be positive")
            _frame(s.frame, f"sphincters.{name}.frame", rows=True)
            _vec(s.centre, f"sphincters.{name}.centre")
        # Axes and frames: a zero axis or a collapsed frame validates as numbers but turns every vertex it
        # moves into NaN or nothing (a render of the background only, an export without the jaw).
        hinges: list[tuple[str, Hinge]] = [(f"eyelids.{k}", h) for k, h in self.eyelids.items()]
        if self.jaw is not None:
            hinges.append(("jaw", self.jaw.hinge))
            _axis(self.jaw.thrust_axis, "jaw.thrust_axis")
            _axis(self.jaw.slide_axis, "jaw.slide_axis")
            if not (np.isfinite(self.jaw.mouth_width) and 0 < self.jaw.mouth_width <= MAX_COORDINATE):
                raise ValueError(f"jaw.mouth_width: {self.jaw.mouth_width!r} is not a width in metres (> 0)")
        if self.tongue is not None:
            hinges.append(("tongue", self.tongue))
        for where, h in hinges:
            _vec(h.pivot, f"{where}.pivot")
            _axis(h.axis, f"{where}.axis")
            if not abs(h.angle_deg) <= 360:
                raise ValueError(f"{where}.angle_deg: {h.angle_deg!r} is not an angle within +-360 degrees")
        for k, e in self.eyes.items():
            _vec(e.centre, f"eyes.{k}.centre")
            _axis(e.pitch_axis, f"eyes.{k}.pitch_axis")
            _axis(e.yaw_axis, f"eyes.{k}.yaw_axis")
        if self.head is not None:
            _vec(self.head.pivot, "head.pivot")
            _frame(self.head.frame, "head.frame", rows=False)
        sec = self.secondary
        scales = [("secondary.gain", sec.gain), *((f"secondary.regions.{k}", v) for k, v in sec.regions.items())]
        for where, g in scales:
            if not (isinstance(g, (int, float)) and 0.0 <= g <= MAX_SECONDARY):
                raise ValueError(f"{where}: {g!r} is not a scale in [0, {MAX_SECONDARY:g}] (1 as modelled, 0 off)")
        for k in sec.regions:
            if k not in SECONDARY_GROUPS:
                raise ValueError(f"secondary.regions.{k}: not one of {', '.join(SECONDARY_GROUPS)}")
        weights: list[tuple[str, F64]] = [(f"masks.{k}", v) for k, v in self.masks.items()]
        if self.jaw is not None:
            weights.append(("jaw.weights", self.jaw.hinge.weights))
        weights += [(f"eyelids.{k}.weights", h.weights) for k, h in self.eyelids.items()]
        weights += [(f"eyes.{k}.weights", e.weights) for k, e in self.eyes.items()]
        if self.tongue is not None:
            weights.append(("tongue.weights", self.tongue.weights))
        if self.head is not None:
            weights.append(("head.weights", self.head.weights))
        for where, w in weights:
            if np.asarray(w).shape != (n,):
                raise ValueError(f"{where}: expected {n} per-vertex values, got shape {np.shape(w)}")
            if not np.isfinite(w).all():
                raise ValueError(f"{where}: not all finite")


def _vec(a: object, where: str) -> None:
    v = np.asarray(a, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{where}: expected three finite numbers, got {a!r}")
    if float(np.abs(v).max()) > MAX_COORDINATE:
        raise ValueError(f"{where}: a coordinate beyond {MAX_COORDINATE:g} m (rigs are in metres)")


def _axis(a: object, where: str) -> None:
    """A unit direction (the reader normalises what a file gives; a zero vector has no direction)."""
    v = np.asarray(a, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{where}: expected three finite numbers, got {a!r}")
    if abs(float(np.linalg.norm(v)) - 1.0) > 1e-6:
        raise ValueError(f"{where}: {_show(v)} is not a direction (a zero or degenerate axis)")


def _frame(a: object, where: str, *, rows: bool) -> None:
    """A right-handed orthonormal frame (its rows or its columns are the axes) within 1e-6."""
    m = np.asarray(a, dtype=np.float64)
    if m.shape != (3, 3) or not np.isfinite(m).all():
        raise ValueError(f"{where}: expected three rows of three finite numbers")
    axes = m if rows else m.T
    if float(np.abs(axes @ axes.T - np.eye(3)).max()) > 1e-6 or np.linalg.det(axes) < 0:
        raise ValueError(f"{where}: not a frame (three perpendicular unit axes, right-handed): degenerate, "
                         f"scaled or mirrored")


def _show(v: F64) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"


# ---------------------------------------------------------------------------------------------- YAML


def _l3(a: F64) -> list[float]:
    return [float(x) for x in np.asarray(a, dtype=np.float64).ravel()]


def _sparse(w: F64) -> dict[str, list[Any]]:
    w = np.asarray(w, dtype=np.float64)
    idx = np.flatnonzero(w)
    return {"index": [int(i) for i in idx], "value": [float(x) for x in w[idx]]}


def _hinge_doc(h: Hinge) -> dict[str, Any]:
    return {"pivot": _l3(h.pivot), "axis": _l3(h.axis), "angle_deg": float(h.angle_deg),
            "weights": _sparse(h.weights)}


def rig_to_doc(rig: Rig) -> dict[str, Any]:
    """The rig as a plain mapping for YAML, keys in a stable order."""
    doc: dict[str, Any] = {"schema": RIG_SCHEMA, "n_vertices": rig.n_vertices}
    doc["muscles"] = {
        n: {"origin": _l3(m.origin), "insertion": _l3(m.insertion), "zone_deg": float(m.zone_deg),
            "falloff_start": float(m.falloff_start), "falloff_end": float(m.falloff_end), "mask": m.mask}
        for n, m in rig.muscles.items()
    }
    doc["sphincters"] = {
        n: {"centre": _l3(s.centre), "frame": [_l3(row) for row in np.asarray(s.frame)],
            "semi_axes": _l3(s.semi_axes), "depth": float(s.depth), "squeeze": float(s.squeeze),
            "pucker": float(s.pucker), "mask": s.mask}
        for n, s in rig.sphincters.items()
    }
    if rig.jaw is not None:
        doc["jaw"] = {**_hinge_doc(rig.jaw.hinge), "thrust_axis": _l3(rig.jaw.thrust_axis),
                      "slide_axis": _l3(rig.jaw.slide_axis), "mouth_width": float(rig.jaw.mouth_width)}
    doc["eyelids"] = {k: _hinge_doc(h) for k, h in rig.eyelids.items()}
    doc["eyes"] = {k: {"centre": _l3(e.centre), "pitch_axis": _l3(e.pitch_axis), "yaw_axis": _l3(e.yaw_axis),
                       "weights": _sparse(e.weights)} for k, e in rig.eyes.items()}
    if rig.tongue is not None:
        doc["tongue"] = _hinge_doc(rig.tongue)
    if rig.head is not None:
        doc["head"] = {"pivot": _l3(rig.head.pivot), "frame": [_l3(r) for r in np.asarray(rig.head.frame)],
                       "weights": _sparse(rig.head.weights)}
    doc["masks"] = {k: _sparse(v) for k, v in rig.masks.items()}
    if not rig.secondary.is_default:
        doc["schema"] = RIG_SCHEMA_SECONDARY
        doc["secondary"] = {"gain": float(rig.secondary.gain),
                            "regions": {k: float(v) for k, v in rig.secondary.regions.items()}}
    return doc


class _Reader:
    """Typed access into a loaded document that names the field on every error."""

    def __init__(self, path: object, n: int) -> None:
        self.path = path
        self.n = n

    def fail(self, where: str, reason: str) -> FileFormatError:
        return FileFormatError(self.path, where, reason)

    def map(self, d: Any, where: str) -> dict[str, Any]:
        if not isinstance(d, dict):
            raise self.fail(where, f"expected a mapping, got {type(d).__name__}")
        return d

    def get(self, d: dict[str, Any], key: str, where: str) -> Any:
        if key not in d:
            raise self.fail(f"{where}.{key}" if where else key, "missing")
        return d[key]

    def num(self, d: dict[str, Any], key: str, where: str) -> float:
        v = self.get(d, key, where)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise self.fail(f"{where}.{key}", f"{v!r} is not a finite number")
        return float(v)

    def vec(self, d: dict[str, Any], key: str, where: str, n: int = 3) -> F64:
        v = self.get(d, key, where)
        if (not isinstance(v, list) or len(v) != n
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            raise self.fail(f"{where}.{key}", f"expected a list of {n} numbers, got {v!r}"[:200])
        a = np.array(v, dtype=np.float64)
        if not np.isfinite(a).all():
            raise self.fail(f"{where}.{key}", "not all finite")
        return a

    def mat3(self, d: dict[str, Any], key: str, where: str) -> F64:
        v = self.get(d, key, where)
        if not isinstance(v, list) or len(v) != 3:
            raise self.fail(f"{where}.{key}", "expected three rows of three numbers")
        return np.stack([self.vec({"r": row}, "r", f"{where}.{key}[{i}]") for i, row in enumerate(v)])

    def weights(self, d: dict[str, Any], key: str, where: str) -> F64:
        w = self.map(self.get(d, key, where), f"{where}.{key}")
        idx, val = w.get("index"), w.get("value")
        if not isinstance(idx, list) or not isinstance(val, list) or len(idx) != len(val):
            raise self.fail(f"{where}.{key}", "expected 'index' and 'value' lists of equal length")
        try:
            fa = np.array(idx, dtype=np.float64)
            va = np.array(val, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise self.fail(f"{where}.{key}", "index must be integers and value numbers") from None
        if fa.ndim != 1 or va.ndim != 1 or not np.isfinite(fa).all() or (fa != np.round(fa)).any():
            raise self.fail(f"{where}.{key}.index", "expected a list of whole vertex numbers")
        if fa.size and (fa.min() < 0 or fa.max() >= self.n):
            raise self.fail(f"{where}.{key}.index", f"vertex index out of range 0..{self.n - 1}")
        ia = fa.astype(np.int64)
        if ia.size and (ia.min() < 0 or ia.max() >= self.n):
            raise self.fail(f"{where}.{key}.index", f"vertex index out of range 0..{self.n - 1}")
        if not np.isfinite(va).all():
            raise self.fail(f"{where}.{key}.value", "not all finite")
        out = np.zeros(self.n)
        out[ia] = va
        return out

    def hinge(self, d: dict[str, Any], where: str) -> Hinge:
        return Hinge(self.vec(d, "pivot", where), _unit(self.vec(d, "axis", where)),
                     self.weights(d, "weights", where), self.num(d, "angle_deg", where))


def _unit(v: F64) -> F64:
    """``v`` scaled to length 1; a (near) zero vector is left as it is, for :meth:`Rig.validate` to name."""
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def rig_from_doc(doc: Any, path: object = "<rig>") -> Rig:
    """Build a :class:`Rig` from a loaded ``mien/rig@1`` or ``@2`` mapping; errors name the field. A rig@1
    file without secondary-motion settings gets the defaults (the motion as modelled); a ``secondary``
    block is read the same way in either version (the writer marks a file @2 only when it needs one)."""
    doc = check_schema(doc, path, "rig", RIG_VERSIONS)
    n = doc.get("n_vertices")
    if not isinstance(n, int) or isinstance(n, bool) or n <= 0:
        raise FileFormatError(path, "n_vertices", f"{n!r} is not a positive integer")
    if n > MAX_VERTICES:
        raise FileFormatError(path, "n_vertices", f"{n} is more than the {MAX_VERTICES:,} vertices a rig may have")
    r = _Reader(path, n)
    muscles: dict[str, Muscle] = {}
    for name, m in r.map(doc.get("muscles", {}), "muscles").items():
        w = f"muscles.{name}"
        if name not in MUSCLE_NAMES:
            raise r.fail(w, "not one of the 23 linear muscles")
        m = r.map(m, w)
        muscles[name] = Muscle(name, r.vec(m, "origin", w), r.vec(m, "insertion", w), r.num(m, "zone_deg", w),
                               r.num(m, "falloff_start", w), r.num(m, "falloff_end", w),
                               str(m.get("mask", "skin")))
    sphincters: dict[str, Sphincter] = {}
    for name, s in r.map(doc.get("sphincters", {}), "sphincters").items():
        w = f"sphincters.{name}"
        if name not in SPHINCTER_NAMES:
            raise r.fail(w, "not a sphincter control")
        s = r.map(s, w)
        sphincters[name] = Sphincter(name, r.vec(s, "centre", w), r.mat3(s, "frame", w),
                                     r.vec(s, "semi_axes", w, 2), r.num(s, "depth", w), r.num(s, "squeeze", w),
                                     r.num(s, "pucker", w), str(s.get("mask", "skin")))
    jaw = None
    if doc.get("jaw") is not None:
        j = r.map(doc["jaw"], "jaw")
        jaw = Jaw(r.hinge(j, "jaw"), _unit(r.vec(j, "thrust_axis", "jaw")), _unit(r.vec(j, "slide_axis", "jaw")),
                  r.num(j, "mouth_width", "jaw"))
    eyelids = {}
    for k, h in r.map(doc.get("eyelids", {}), "eyelids").items():
        if k not in ("l", "r"):
            raise r.fail(f"eyelids.{k}", "expected 'l' or 'r'")
        eyelids[k] = r.hinge(r.map(h, f"eyelids.{k}"), f"eyelids.{k}")
    eyes = {}
    for k, e in r.map(doc.get("eyes", {}), "eyes").items():
        w = f"eyes.{k}"
        if k not in ("l", "r"):
            raise r.fail(w, "expected 'l' or 'r'")
        e = r.map(e, w)
        eyes[k] = Eye(r.vec(e, "centre", w), _unit(r.vec(e, "pitch_axis", w)), _unit(r.vec(e, "yaw_axis", w)),
                      r.weights(e, "weights", w))
    tongue = r.hinge(r.map(doc["tongue"], "tongue"), "tongue") if doc.get("tongue") is not None else None
    head = None
    if doc.get("head") is not None:
        h = r.map(doc["head"], "head")
        head = Head(r.vec(h, "pivot", "head"), r.mat3(h, "frame", "head"), r.weights(h, "weights", "head"))
    masks = {k: r.weights({"m": v}, "m", f"masks.{k}") for k, v in r.map(doc.get("masks", {}), "masks").items()}
    secondary = Secondary()
    if doc.get("secondary") is not None:
        s = r.map(doc["secondary"], "secondary")
        regions = r.map(s.get("regions", {}), "secondary.regions")
        secondary = Secondary(r.num(s, "gain", "secondary") if "gain" in s else 1.0,
                              {str(k): r.num(regions, k, "secondary.regions") for k in regions})
    rig = Rig(n, muscles, sphincters, jaw, eyelids, eyes, tongue, head, masks, secondary)
    for m in muscles.values():
        if m.mask != "skin" and m.mask not in masks:
            raise FileFormatError(path, f"muscles.{m.name}.mask", f"no mask named {m.mask!r}")
    try:
        rig.validate()
    except ValueError as e:
        field_, _, reason = str(e).partition(": ")
        raise FileFormatError(path, field_, reason) from None
    return rig


def save_rig(rig: Rig, path: str) -> None:
    """Write ``rig`` as ``mien/rig@1`` YAML (``@2`` with non-default secondary-motion settings), atomically."""
    from .yamlio import atomic_write_text, dump_yaml

    atomic_write_text(path, dump_yaml(rig_to_doc(rig)))


def load_rig(path: str) -> Rig:
    from .yamlio import load_document

    doc, _ = load_document(path, "rig")
    return rig_from_doc(doc, path)
