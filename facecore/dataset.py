"""Labelled synthetic faces: the dataset spec (``mien/dataset@1``) and what each image is, drawn from it.

A spec says which faces, how face states are drawn (random FACS prototype combinations, presets, units
sampled over time), mirrored copies, head pose, camera and lighting ranges, the image size, the count and
the seed. :func:`draw` turns image number ``i`` into an :class:`Item` with its own random generator seeded
by ``(seed, i)``: an image's content depends on its number only, never on which worker renders it or in what
order, so any sharding over any number of workers gives the same dataset.

The spec, with defaults (every range is ``[lo, hi]``, drawn uniformly; degrees for angles)::

    schema: mien/dataset@1
    seed: 0
    count: 100                       # images
    shard_size: 32                   # images per shard (the unit of work, retry and resume)
    image: {size: [256, 256], supersample: 2}
    faces: [builtin]                 # 'builtin' or face files from mien rig, chosen uniformly
    states:                          # one source per image, chosen by weight
      - {kind: facs, weight: 1, prototypes: [happiness, ...], mix: [1, 2], intensity: [0.3, 1.0],
         extra_aus: [0, 2]}          # 1-2 prototypes blended, each scaled, plus 0-2 single random AUs
      - {kind: preset, weight: 1, names: [happy, yawn], time: end}      # 'end' or 'random' (sampled)
      - {kind: unit, weight: 1, files: [my.yaml], time: random}
    mirror: 0.5                      # probability of the left/right mirror of the drawn state
    head_pose: {yaw: [0, 0], pitch: [0, 0], roll: [0, 0]}               # added to the head controls
    camera: {yaw: [0, 0], pitch: [0, 0], fov: [25, 25], distance: [1, 1], region: face}
    lighting: {yaw: [0, 0], pitch: [0, 0], intensity: [1, 1]}         # the key light's offset

Anything wrong is one :class:`FileFormatError` naming the spec file, the field and the reason.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .controls import HI, INDEX, LO, N_CONTROLS, mirror
from .errors import FileFormatError
from .facs import ACTION_UNITS, EMOTIONS, au_state, parse_facs

F64 = NDArray[np.float64]

SCHEMA = "mien/dataset@1"
MAX_COUNT = 100_000_000
MAX_SIDE = 4096
#: The AU columns of the label table: every AU facecore maps, in number order.
AU_NUMBERS = tuple(sorted(ACTION_UNITS))

__all__ = ["AU_NUMBERS", "Item", "Source", "Spec", "draw", "parse_spec", "read_spec", "shard_items"]


@dataclass(frozen=True)
class Source:
    """One way of drawing a face state: ``kind`` facs / preset / unit, its ``weight`` and settings."""

    kind: str
    weight: float
    prototypes: tuple[str, ...] = ()
    mix: tuple[int, int] = (1, 1)
    intensity: tuple[float, float] = (1.0, 1.0)
    extra_aus: tuple[int, int] = (0, 0)
    names: tuple[str, ...] = ()  # presets, or unit files
    time: str = "end"


@dataclass(frozen=True)
class Spec:
    """A parsed ``mien/dataset@1`` spec (see the module docstring); ``path`` is where it came from and
    ``doc`` the document as read (recorded in ``dataset.yaml``)."""

    path: str
    doc: dict[str, Any]
    seed: int
    count: int
    shard_size: int
    size: tuple[int, int]
    supersample: int
    faces: tuple[str, ...]
    sources: tuple[Source, ...]
    mirror: float
    head_pose: dict[str, tuple[float, float]]
    camera: dict[str, Any]
    lighting: dict[str, tuple[float, float]]

    @property
    def n_shards(self) -> int:
        return -(-self.count // self.shard_size)


@dataclass(frozen=True)
class Item:
    """Image ``index``: face ``face`` (index into ``Spec.faces``), ``state`` (39,) clamped, the AU
    intensities that made it (``au`` (len(AU_NUMBERS),), NaN where the state came from a preset or unit:
    no AU is known there), its source (``facs:happiness+fear+AU9``, ``preset:yawn``, ``unit:FILE``),
    whether it is mirrored, the time sampled (units), the camera (yaw, pitch, fov degrees, distance
    scale, region) and the key light (yaw, pitch degrees, intensity)."""

    index: int
    face: int
    state: F64
    au: F64
    source: str
    mirrored: bool
    time: float
    camera: tuple[float, float, float, float, str]
    light: tuple[float, float, float]
    extra: dict[str, Any] = field(default_factory=dict)


# ------------------------------------------------------------------------------------------ parsing


class _Reader:
    def __init__(self, path: object) -> None:
        self.path = path

    def fail(self, where: str, reason: str) -> FileFormatError:
        return FileFormatError(self.path, where, reason)

    def mapping(self, x: Any, where: str) -> dict[str, Any]:
        if x is None:
            return {}
        if not isinstance(x, dict):
            raise self.fail(where, f"expected a mapping, got {type(x).__name__}")
        return x

    def known(self, d: dict[str, Any], keys: tuple[str, ...], where: str) -> None:
        for k in d:
            if k not in keys:
                raise self.fail(f"{where}.{k}" if where else str(k),
                                f"unknown field (expected one of {', '.join(keys)})")

    def number(self, x: Any, where: str, lo: float, hi: float) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
            raise self.fail(where, f"expected a number, got {x!r}")
        if not lo <= x <= hi:
            raise self.fail(where, f"{x!r} is outside [{lo:g}, {hi:g}]")
        return float(x)

    def integer(self, x: Any, where: str, lo: int, hi: int) -> int:
        if isinstance(x, bool) or not isinstance(x, int):
            raise self.fail(where, f"expected a whole number, got {x!r}")
        if not lo <= x <= hi:
            raise self.fail(where, f"{x!r} is outside [{lo}, {hi}]")
        return int(x)

    def range(self, x: Any, where: str, lo: float, hi: float, default: tuple[float, float]) -> tuple[float, float]:
        if x is None:
            return default
        if isinstance(x, (int, float)) and not isinstance(x, bool):
            v = self.number(x, where, lo, hi)
            return v, v
        if not isinstance(x, list) or len(x) != 2:
            raise self.fail(where, f"expected [lo, hi] or one number, got {x!r}")
        a, b = self.number(x[0], f"{where}[0]", lo, hi), self.number(x[1], f"{where}[1]", lo, hi)
        if a > b:
            raise self.fail(where, f"lo {a:g} is above hi {b:g}")
        return a, b

    def names(self, x: Any, where: str) -> tuple[str, ...]:
        if isinstance(x, str):
            x = [x]
        if not isinstance(x, list) or not x or not all(isinstance(s, str) and s for s in x):
            raise self.fail(where, f"expected a list of names, got {x!r}")
        return tuple(x)


def _source(r: _Reader, d: Any, where: str) -> Source:
    d = r.mapping(d, where)
    kind = d.get("kind")
    if kind not in ("facs", "preset", "unit"):
        raise r.fail(f"{where}.kind", f"expected facs, preset or unit, got {kind!r}")
    weight = r.number(d.get("weight", 1.0), f"{where}.weight", 0.0, 1e9)
    if kind == "facs":
        r.known(d, ("kind", "weight", "prototypes", "mix", "intensity", "extra_aus"), where)
        protos = r.names(d.get("prototypes", list(EMOTIONS)), f"{where}.prototypes")
        for i, p in enumerate(protos):
            if p not in EMOTIONS:
                try:  # a prototype may also be a FACS code of its own ("1+2+5B")
                    parse_facs(p)
                except Exception as e:
                    raise r.fail(f"{where}.prototypes[{i}]", f"{p!r} is neither one of {', '.join(EMOTIONS)} "
                                 f"nor a FACS code ({e})") from None
        mix = r.range(d.get("mix"), f"{where}.mix", 1, len(protos), (1.0, 1.0))
        if mix[0] != int(mix[0]) or mix[1] != int(mix[1]):
            raise r.fail(f"{where}.mix", f"expected whole numbers of prototypes, got {d.get('mix')!r}")
        extra = r.range(d.get("extra_aus"), f"{where}.extra_aus", 0, 10, (0.0, 0.0))
        if extra[0] != int(extra[0]) or extra[1] != int(extra[1]):
            raise r.fail(f"{where}.extra_aus", f"expected whole numbers, got {d.get('extra_aus')!r}")
        return Source("facs", weight, protos, (int(mix[0]), int(mix[1])),
                      r.range(d.get("intensity"), f"{where}.intensity", 0.0, 1.0, (0.3, 1.0)),
                      (int(extra[0]), int(extra[1])))
    r.known(d, ("kind", "weight", "names" if kind == "preset" else "files", "time"), where)
    key = "names" if kind == "preset" else "files"
    if key not in d:
        raise r.fail(f"{where}.{key}", "missing")
    time = d.get("time", "end" if kind == "preset" else "random")
    if time not in ("end", "random"):
        raise r.fail(f"{where}.time", f"expected end or random, got {time!r}")
    return Source(kind, weight, names=r.names(d[key], f"{where}.{key}"), time=str(time))


def parse_spec(doc: Any, path: object = "<spec>") -> Spec:
    """A spec document (already loaded YAML) -> :class:`Spec`; one :class:`FileFormatError` if wrong."""
    r = _Reader(path)
    if not isinstance(doc, dict):
        raise r.fail("", f"expected a mapping with schema: {SCHEMA}")
    if doc.get("schema") != SCHEMA:
        raise r.fail("schema", f"expected {SCHEMA!r}, got {doc.get('schema')!r}")
    r.known(doc, ("schema", "seed", "count", "shard_size", "image", "faces", "states", "mirror", "head_pose",
                  "camera", "lighting"), "")
    seed = r.integer(doc.get("seed", 0), "seed", 0, 2**63 - 1)
    count = r.integer(doc.get("count", 100), "count", 1, MAX_COUNT)
    shard = r.integer(doc.get("shard_size", 32), "shard_size", 1, 100_000)
    img = r.mapping(doc.get("image"), "image")
    r.known(img, ("size", "supersample"), "image")
    size = img.get("size", [256, 256])
    if not isinstance(size, list) or len(size) != 2:
        raise r.fail("image.size", f"expected [width, height], got {size!r}")
    wh = (r.integer(size[0], "image.size[0]", 16, MAX_SIDE), r.integer(size[1], "image.size[1]", 16, MAX_SIDE))
    ss = r.integer(img.get("supersample", 2), "image.supersample", 1, 4)
    faces = r.names(doc.get("faces", ["builtin"]), "faces")
    states = doc.get("states", [{"kind": "facs"}])
    if not isinstance(states, list) or not states:
        raise r.fail("states", f"expected a list of sources, got {states!r}")
    sources = tuple(_source(r, s, f"states[{i}]") for i, s in enumerate(states))
    if sum(s.weight for s in sources) <= 0:
        raise r.fail("states", "every source has weight 0")
    mir = r.number(doc.get("mirror", 0.0), "mirror", 0.0, 1.0)
    hp = r.mapping(doc.get("head_pose"), "head_pose")
    r.known(hp, ("yaw", "pitch", "roll"), "head_pose")
    head_pose = {k: r.range(hp.get(k), f"head_pose.{k}", -90.0, 90.0, (0.0, 0.0)) for k in ("yaw", "pitch", "roll")}
    cam = r.mapping(doc.get("camera"), "camera")
    r.known(cam, ("yaw", "pitch", "fov", "distance", "region"), "camera")
    region = cam.get("region", "face")
    if region not in ("face", "head"):
        raise r.fail("camera.region", f"expected face or head, got {region!r}")
    camera: dict[str, Any] = {
        "yaw": r.range(cam.get("yaw"), "camera.yaw", -180.0, 180.0, (0.0, 0.0)),
        "pitch": r.range(cam.get("pitch"), "camera.pitch", -80.0, 80.0, (0.0, 0.0)),
        "fov": r.range(cam.get("fov"), "camera.fov", 5.0, 90.0, (25.0, 25.0)),
        "distance": r.range(cam.get("distance"), "camera.distance", 0.5, 4.0, (1.0, 1.0)),
        "region": region,
    }
    li = r.mapping(doc.get("lighting"), "lighting")
    r.known(li, ("yaw", "pitch", "intensity"), "lighting")
    lighting = {"yaw": r.range(li.get("yaw"), "lighting.yaw", -90.0, 90.0, (0.0, 0.0)),
                "pitch": r.range(li.get("pitch"), "lighting.pitch", -60.0, 60.0, (0.0, 0.0)),
                "intensity": r.range(li.get("intensity"), "lighting.intensity", 0.2, 3.0, (1.0, 1.0))}
    return Spec(str(path), doc, seed, count, shard, wh, ss, faces, sources, mir, head_pose, camera, lighting)


def read_spec(path: str | os.PathLike[str]) -> Spec:
    """Read and check a spec file (one line naming the file, the field and the reason if anything is wrong)."""
    from .yamlio import load_yaml_text, read_file_bytes

    return parse_spec(load_yaml_text(read_file_bytes(path), path), path)


# ------------------------------------------------------------------------------------------ drawing


def _uniform(rng: np.random.Generator, lohi: tuple[float, float]) -> float:
    lo, hi = lohi
    return lo if lo == hi else float(rng.uniform(lo, hi))


def _facs(rng: np.random.Generator, s: Source) -> tuple[F64, F64, list[str]]:
    """A random blend of prototypes plus single AUs: (state (39,) unclamped, AU intensities, what was
    drawn: the prototypes' names and ``AU<n>`` for each extra)."""
    what: list[str] = []
    au = np.zeros(len(AU_NUMBERS))
    total = np.zeros(N_CONTROLS)
    k = int(rng.integers(s.mix[0], s.mix[1] + 1))
    chosen = rng.choice(len(s.prototypes), size=min(k, len(s.prototypes)), replace=False)
    for c in sorted(int(x) for x in chosen):
        code = EMOTIONS[s.prototypes[c]][0] if s.prototypes[c] in EMOTIONS else s.prototypes[c]
        scale = _uniform(rng, s.intensity)
        what.append(s.prototypes[c])
        for num, inten, side in parse_facs(code):
            total += au_state(num, inten * scale, side)
            au[AU_NUMBERS.index(num)] += inten * scale
    # expression AUs only for the extras: head and eye AUs come from head_pose, camera and the sources
    pool = [n for n in AU_NUMBERS if n < 50]
    for _ in range(int(rng.integers(s.extra_aus[0], s.extra_aus[1] + 1))):
        num = pool[int(rng.integers(len(pool)))]
        inten = _uniform(rng, s.intensity)
        total += au_state(num, inten)
        au[AU_NUMBERS.index(num)] += inten
        what.append(f"AU{num}")
    return total, np.minimum(au, 1.0), what


def draw(spec: Spec, index: int, sample_unit: Any = None) -> Item:
    """Image ``index`` of the dataset: a pure function of the spec and the index.

    ``sample_unit(kind, name, rng_time) -> (state (39,), time)`` loads a preset or unit and samples it
    (at its end for ``time: end``, at ``rng_time`` in [0, 1) of its length for ``random``); facecore reads
    no preset folders itself, so the caller passes it (the dataset runner does)."""
    if not 0 <= index < spec.count:
        raise IndexError(f"image {index} is outside the dataset's {spec.count}")
    rng = np.random.default_rng([spec.seed, index])
    face = int(rng.integers(len(spec.faces)))
    w = np.array([s.weight for s in spec.sources])
    src = spec.sources[int(rng.choice(len(w), p=w / w.sum()))]
    t = float("nan")
    if src.kind == "facs":
        state, au, what = _facs(rng, src)
        label = "facs:" + "+".join(what)
    else:
        name = src.names[int(rng.integers(len(src.names)))]
        u = float(rng.random())
        if sample_unit is None:
            raise ValueError("draw: a preset or unit source needs sample_unit")
        state, t = sample_unit(src.kind, name, None if src.time == "end" else u)
        state = np.asarray(state, dtype=np.float64).copy()
        au = np.full(len(AU_NUMBERS), np.nan)
        label = f"{src.kind}:{name}"
    mirrored = bool(rng.random() < spec.mirror)
    for k, ctrl in (("yaw", "head_yaw"), ("pitch", "head_pitch"), ("roll", "head_roll")):
        state[INDEX[ctrl]] += _uniform(rng, spec.head_pose[k])
    state = np.clip(state, LO, HI)
    if mirrored:
        state = np.clip(mirror(state), LO, HI)
    cam = spec.camera
    camera = (_uniform(rng, cam["yaw"]), _uniform(rng, cam["pitch"]), _uniform(rng, cam["fov"]),
              _uniform(rng, cam["distance"]), str(cam["region"]))
    li = spec.lighting
    light = (_uniform(rng, li["yaw"]), _uniform(rng, li["pitch"]), _uniform(rng, li["intensity"]))
    return Item(index, face, np.round(state, 9), au, label, mirrored, t, camera, light)


def shard_items(spec: Spec, shard: int) -> range:
    """The image numbers of shard ``shard``."""
    if not 0 <= shard < spec.n_shards:
        raise IndexError(f"shard {shard} is outside the dataset's {spec.n_shards}")
    return range(shard * spec.shard_size, min(spec.count, (shard + 1) * spec.shard_size))
