"""MPEG-4 facial animation parameters (FAPs): the text file format and the mapping to and from our controls.

The mapping (docs/interop.md has the full table)
-------------------------------------------------
FAP values are integers in FAP units (FAPU) measured on the face's own neutral feature points
(ISO/IEC 14496-2 Annex C): IRISD0 = 3.1.y - 3.3.y, ES0 = 3.5.x - 3.6.x, ENS0 = 3.5.y - 9.15.y,
MNS0 = 9.15.y - 2.2.y, MW0 = 8.3.x - 8.4.x, each divided by 1024; the angle unit AU is 1e-5 rad.

*Direct* FAPs come from one control each, through that part's own forward equation (SPEC.md section 2):

=========================  =======================================================================
FAP                        from
=========================  =======================================================================
3 open_jaw (MNS, U)        the drop of FDP 2.1 when the jaw hinge alone turns by ``jaw_open``
14 thrust_jaw (MNS, U)     ``jaw_thrust`` x mouth width (the rig's), forward
15 shift_jaw (MW)          ``-jaw_slide`` x mouth width (FAP 15 is positive to the subject's right)
19 / 20 close_t_l/r_eyelid ``eyelid_l/r`` x 1024: closure 1 moves the upper lid down by IRISD0, the
                           neutral upper-to-lower lid distance, which is what closure 1 means
23 / 24 yaw_l/r_eyeball    ``eye_yaw_l/r`` in AU (both positive to the subject's left)
25 / 26 pitch_l/r_eyeball  ``-eye_pitch_l/r`` in AU (FAP positive looks down, ours up)
44 raise_tongue_tip (MNS)  the rise of the tongue tip (FDP 6.1, else the tongue's most weighted
                           vertex) when the tongue hinge alone turns by ``tongue_raise``
48 / 49 / 50 head          ``head_pitch`` (+ down), ``head_yaw`` (+ left), ``head_roll`` (+ top of the
                           head to the subject's right, FAP 50's "right") in AU
=========================  =======================================================================

*Measured* FAPs are the displacement, along the FAP's axis and in its unit, of its feature point by the
muscles and sphincters alone: the linear part of the model, ``B @ c`` at the FDP's vertex, in the face's
own frame (so relative to the jaw and the head, the way FAP players add lip FAPs on top of open_jaw and
head rotation). They are linear in the 26 contractions. Unidirectional FAPs (3, 14, 41, 42) are clamped at
0 on export: a jaw clench or a jaw pulled back has no FAP.

Import inverts the direct FAPs exactly (bisection on the monotonic part equations) and solves the 26
contractions from the measured FAPs as one box-constrained least-squares problem
(:func:`facecore.solve.box_qp`), pulled gently toward the previous frame's solution, so contractions no
feature point sees stay where they were (at rest from frame 0). FAPs never transmitted in a stream are no
constraint at all; FAPs with no counterpart here (viseme, expression, eyeball thrust, pupils, tongue
shape, ears) are read and reported as ignored.

The file format (``.fap``, text)
--------------------------------
``2.1 NAME FPS NFRAMES`` then per frame a mask line of 68 flags (0/1) and a line ``FRAME v v ...``
with one value per set flag (the viseme, FAP 1, takes 4 values and the expression, FAP 2, 6). Lines
starting with ``#`` and blank lines are skipped. A FAP whose flag is 0 in a frame keeps its previous value
(0 before it is first sent), as MPEG-4 decoders do.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .controls import HI, INDEX, LO, N_CONTROLS
from .deform import LINEAR_INDEX, LINEAR_NAMES, rotate
from .errors import FileFormatError, MienError
from .motion import MAX_TIME
from .yamlio import atomic_write_text, decode_text, parse_decimal, read_file_bytes

# Below this visibility (the share of a muscle's largest skin displacement that lies along some FAP axis)
# a FAP stream carries a muscle poorly, and exporting a unit that moves it warns. On the built-in head the
# nasalis (0.13) is below it and everything else is 0.43 or more (docs/_generated/measured.json has the
# measured values).
POOR_VISIBILITY = 0.25

if TYPE_CHECKING:
    from .face import Face
    from .units import Unit

F64 = NDArray[np.float64]

__all__ = [
    "AU_RAD", "DEFAULT_FAP_FPS", "FAPS", "FAP_BY_NAME", "N_FAPS", "FapImport", "FapMapping", "FapSpec",
    "FapStream", "Fapu", "fap_source", "fap_to_unit", "fapu", "format_fap", "parse_fap", "read_fap", "unit_to_fap",
    "write_fap",
]

N_FAPS = 68
AU_RAD = 1e-5  # the FAP angle unit, radians
DEFAULT_FAP_FPS = 25.0  # MPEG-4 FAP streams commonly run at 25 fps
_FAPU_FDPS = ("3.1", "3.3", "3.5", "3.6", "9.15", "2.2", "8.3", "8.4")
# Number of values FAP 1 (viseme) and FAP 2 (expression) take on a values line.
_HIGH_LEVEL_WIDTH = {1: 4, 2: 6}


@dataclass(frozen=True)
class FapSpec:
    """One FAP of ISO/IEC 14496-2 Annex C: number, name, unit, positive direction and feature point.

    ``axis`` is 0/1/2 for x/y/z and ``sign`` the sign of the positive direction along it in our frame
    (+x the subject's left, +y up, +z forward); both are -1 for the angle, high-level and pupil FAPs.
    ``unidirectional`` FAPs take values >= 0 only.
    """

    number: int
    name: str
    unit: str  # IRISD, ES, ENS, MNS, MW, AU or "" (high level)
    direction: str
    fdp: str
    axis: int
    sign: int
    unidirectional: bool = False


_DIR = {"up": (1, 1), "down": (1, -1), "left": (0, 1), "right": (0, -1), "forward": (2, 1)}


def _spec(number: int, name: str, unit: str, direction: str, fdp: str, uni: bool = False) -> FapSpec:
    axis, sign = _DIR.get(direction, (-1, -1))
    if unit in ("AU", ""):
        axis, sign = -1, -1
    return FapSpec(number, name, unit, direction, fdp, axis, sign, uni)


FAPS: tuple[FapSpec, ...] = (
    _spec(1, "viseme", "", "", ""),
    _spec(2, "expression", "", "", ""),
    _spec(3, "open_jaw", "MNS", "down", "2.1", True),
    _spec(4, "lower_t_midlip", "MNS", "down", "2.2"),
    _spec(5, "raise_b_midlip", "MNS", "up", "2.3"),
    _spec(6, "stretch_l_cornerlip", "MW", "left", "2.4"),
    _spec(7, "stretch_r_cornerlip", "MW", "right", "2.5"),
    _spec(8, "lower_t_lip_lm", "MNS", "down", "2.6"),
    _spec(9, "lower_t_lip_rm", "MNS", "down", "2.7"),
    _spec(10, "raise_b_lip_lm", "MNS", "up", "2.8"),
    _spec(11, "raise_b_lip_rm", "MNS", "up", "2.9"),
    _spec(12, "raise_l_cornerlip", "MNS", "up", "2.4"),
    _spec(13, "raise_r_cornerlip", "MNS", "up", "2.5"),
    _spec(14, "thrust_jaw", "MNS", "forward", "2.1", True),
    _spec(15, "shift_jaw", "MW", "right", "2.1"),
    _spec(16, "push_b_lip", "MNS", "forward", "2.3"),
    _spec(17, "push_t_lip", "MNS", "forward", "2.2"),
    _spec(18, "depress_chin", "MNS", "up", "2.10"),
    _spec(19, "close_t_l_eyelid", "IRISD", "down", "3.1"),
    _spec(20, "close_t_r_eyelid", "IRISD", "down", "3.2"),
    _spec(21, "close_b_l_eyelid", "IRISD", "up", "3.3"),
    _spec(22, "close_b_r_eyelid", "IRISD", "up", "3.4"),
    _spec(23, "yaw_l_eyeball", "AU", "left", ""),
    _spec(24, "yaw_r_eyeball", "AU", "left", ""),
    _spec(25, "pitch_l_eyeball", "AU", "down", ""),
    _spec(26, "pitch_r_eyeball", "AU", "down", ""),
    _spec(27, "thrust_l_eyeball", "ES", "forward", "3.5"),
    _spec(28, "thrust_r_eyeball", "ES", "forward", "3.6"),
    _spec(29, "dilate_l_pupil", "IRISD", "growing", "3.5"),
    _spec(30, "dilate_r_pupil", "IRISD", "growing", "3.6"),
    _spec(31, "raise_l_i_eyebrow", "ENS", "up", "4.1"),
    _spec(32, "raise_r_i_eyebrow", "ENS", "up", "4.2"),
    _spec(33, "raise_l_m_eyebrow", "ENS", "up", "4.3"),
    _spec(34, "raise_r_m_eyebrow", "ENS", "up", "4.4"),
    _spec(35, "raise_l_o_eyebrow", "ENS", "up", "4.5"),
    _spec(36, "raise_r_o_eyebrow", "ENS", "up", "4.6"),
    _spec(37, "squeeze_l_eyebrow", "ES", "right", "4.1"),
    _spec(38, "squeeze_r_eyebrow", "ES", "left", "4.2"),
    _spec(39, "puff_l_cheek", "ES", "left", "5.1"),
    _spec(40, "puff_r_cheek", "ES", "right", "5.2"),
    _spec(41, "lift_l_cheek", "ENS", "up", "5.3", True),
    _spec(42, "lift_r_cheek", "ENS", "up", "5.4", True),
    _spec(43, "shift_tongue_tip", "MW", "right", "6.1"),
    _spec(44, "raise_tongue_tip", "MNS", "up", "6.1"),
    _spec(45, "thrust_tongue_tip", "MW", "forward", "6.1"),
    _spec(46, "raise_tongue", "MNS", "up", "6.2"),
    _spec(47, "tongue_roll", "AU", "concave upward", "6.3", True),
    _spec(48, "head_pitch", "AU", "down", ""),
    _spec(49, "head_yaw", "AU", "left", ""),
    _spec(50, "head_roll", "AU", "right", ""),
    _spec(51, "lower_t_midlip_o", "MNS", "down", "8.1"),
    _spec(52, "raise_b_midlip_o", "MNS", "up", "8.2"),
    _spec(53, "stretch_l_cornerlip_o", "MW", "left", "8.3"),
    _spec(54, "stretch_r_cornerlip_o", "MW", "right", "8.4"),
    _spec(55, "lower_t_lip_lm_o", "MNS", "down", "8.5"),
    _spec(56, "lower_t_lip_rm_o", "MNS", "down", "8.6"),
    _spec(57, "raise_b_lip_lm_o", "MNS", "up", "8.7"),
    _spec(58, "raise_b_lip_rm_o", "MNS", "up", "8.8"),
    _spec(59, "raise_l_cornerlip_o", "MNS", "up", "8.3"),
    _spec(60, "raise_r_cornerlip_o", "MNS", "up", "8.4"),
    _spec(61, "stretch_l_nose", "ENS", "left", "9.1"),
    _spec(62, "stretch_r_nose", "ENS", "right", "9.2"),
    _spec(63, "raise_nose", "ENS", "up", "9.3"),
    _spec(64, "bend_nose", "ENS", "right", "9.3"),
    _spec(65, "raise_l_ear", "ENS", "up", "10.1"),
    _spec(66, "raise_r_ear", "ENS", "up", "10.2"),
    _spec(67, "pull_l_ear", "ENS", "left", "10.3"),
    _spec(68, "pull_r_ear", "ENS", "right", "10.4"),
)
assert len(FAPS) == N_FAPS and all(s.number == i + 1 for i, s in enumerate(FAPS))
FAP_BY_NAME: dict[str, FapSpec] = {s.name: s for s in FAPS}

# The direct FAPs and the control each comes from; every other low-level FAP with a feature point and a
# linear axis is measured (see the module docstring).
_DIRECT: dict[int, str] = {3: "jaw_open", 14: "jaw_thrust", 15: "jaw_slide", 19: "eyelid_l", 20: "eyelid_r",
                           23: "eye_yaw_l", 24: "eye_yaw_r", 25: "eye_pitch_l", 26: "eye_pitch_r",
                           44: "tongue_raise", 48: "head_pitch", 49: "head_yaw", 50: "head_roll"}
# FAPs with no counterpart in this model: read, reported, not used.
_UNSUPPORTED = frozenset({1, 2, 27, 28, 29, 30, 43, 45, 46, 47})


def fap_source(number: int) -> str:
    """How FAP ``number`` relates to our controls, in words: ``"direct: jaw_open"``, ``"measured: +y of
    2.3"`` or ``"not used"`` (the table in docs/interop.md is made of these)."""
    s = FAPS[number - 1]
    if number in _DIRECT:
        return f"direct: {_DIRECT[number]}"
    if number in _UNSUPPORTED or s.axis < 0:
        return "not used"
    return f"measured: {'+' if s.sign > 0 else '-'}{'xyz'[s.axis]} of {s.fdp}"


# ------------------------------------------------------------------------------------------ FAP units


@dataclass(frozen=True)
class Fapu:
    """The face's FAP units in metres (each neutral distance / 1024) and the angle unit in radians."""

    irisd: float
    es: float
    ens: float
    mns: float
    mw: float
    au: float = AU_RAD

    def metres(self, unit: str) -> float:
        """Metres (or radians, for "AU") per FAP unit ``unit``."""
        return float({"IRISD": self.irisd, "ES": self.es, "ENS": self.ens, "MNS": self.mns, "MW": self.mw,
                      "AU": self.au}[unit])


def fapu(face: Face) -> Fapu:
    """The FAP units of ``face`` from its neutral feature points (ISO/IEC 14496-2 Annex C).

    Needs FDPs 3.1 and 3.3 (or 3.2 and 3.4), 3.5, 3.6, 9.15, 2.2, 8.3 and 8.4; a missing one or a
    non-positive distance is a :class:`MienError` naming it.
    """
    lm = face.landmarks
    need = [k for k in _FAPU_FDPS[2:] if k not in lm]
    if not ({"3.1", "3.3"} <= lm.keys() or {"3.2", "3.4"} <= lm.keys()):
        need = [k for k in ("3.1", "3.3") if k not in lm] + need  # either eye's lids serve
    if need:
        raise MienError(f"face {face.name!r} lacks feature point(s) {', '.join(need)} needed for the FAP units")
    p = {k: face.rest[v] for k, v in lm.items()}
    top, bottom = ("3.1", "3.3") if "3.1" in lm and "3.3" in lm else ("3.2", "3.4")
    dist = {
        "IRISD0": p[top][1] - p[bottom][1], "ES0": p["3.5"][0] - p["3.6"][0],
        "ENS0": p["3.5"][1] - p["9.15"][1], "MNS0": p["9.15"][1] - p["2.2"][1],
        "MW0": p["8.3"][0] - p["8.4"][0],
    }
    for k, v in dist.items():
        if not v > 0:
            raise MienError(f"face {face.name!r}: FAP unit {k} is {v:.4g} m, expected a positive distance "
                            f"(check its feature points)")
    return Fapu(dist["IRISD0"] / 1024, dist["ES0"] / 1024, dist["ENS0"] / 1024, dist["MNS0"] / 1024,
                dist["MW0"] / 1024)


# ------------------------------------------------------------------------------------------ the stream


@dataclass
class FapStream:
    """A FAP stream as in a ``.fap`` file.

    Attributes
    ----------
    name : one word (the header's NAME)
    fps : frames per second
    mask : (n, 68) bool, which FAPs each frame transmits (column i is FAP i + 1)
    values : (n, 68) float64, the transmitted values (0 where not transmitted; columns 0-1 unused)
    visemes : (n, 4) int64, FAP 1's values where transmitted
    expressions : (n, 6) int64, FAP 2's values where transmitted
    first_frame : the frame number of the first frame in the file
    """

    name: str
    fps: float
    mask: NDArray[np.bool_]
    values: F64
    visemes: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))
    expressions: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 6), dtype=np.int64))
    first_frame: int = 0

    def __post_init__(self) -> None:
        self.mask = np.asarray(self.mask, dtype=bool)
        self.values = np.asarray(self.values, dtype=np.float64)
        n = len(self.mask)
        if self.mask.shape != (n, N_FAPS) or self.values.shape != (n, N_FAPS):
            raise MienError(f"FAP stream: mask and values must be (n, 68), got {self.mask.shape}, "
                            f"{self.values.shape}")
        if len(self.visemes) != n:
            self.visemes = np.zeros((n, 4), dtype=np.int64)
        if len(self.expressions) != n:
            self.expressions = np.zeros((n, 6), dtype=np.int64)

    @property
    def n_frames(self) -> int:
        return len(self.mask)

    @property
    def times(self) -> F64:
        """(n,) seconds from the first frame."""
        out: F64 = np.arange(self.n_frames, dtype=np.float64) / self.fps
        return out

    def held(self) -> F64:
        """(n, 68) the value of every FAP at every frame, an untransmitted FAP keeping its last value (0
        before it is first sent): what an MPEG-4 decoder plays."""
        out = np.zeros_like(self.values)
        last = np.zeros(N_FAPS)
        for i in range(self.n_frames):
            last = np.where(self.mask[i], self.values[i], last)
            out[i] = last
        return out


def _fmt_number(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(float(v))


def format_fap(stream: FapStream) -> str:
    """The ``.fap`` text of ``stream``: low-level values written as integers (rounded half away from 0)."""
    name = "_".join(stream.name.split()) or "mien"
    lines = [f"2.1 {name} {_fmt_number(stream.fps)} {stream.n_frames}"]
    for i in range(stream.n_frames):
        m = stream.mask[i]
        lines.append(" ".join("1" if f else "0" for f in m))
        vals: list[str] = [str(stream.first_frame + i)]
        if m[0]:
            vals += [str(int(x)) for x in stream.visemes[i]]
        if m[1]:
            vals += [str(int(x)) for x in stream.expressions[i]]
        for j in np.flatnonzero(m[2:]) + 2:
            v = float(stream.values[i, j])
            vals.append(str(int(math.copysign(math.floor(abs(v) + 0.5), v))))
        lines.append(" ".join(vals))
    return "\n".join(lines) + "\n"


def write_fap(stream: FapStream, path: str | os.PathLike[str]) -> None:
    """Write a ``.fap`` file atomically. The text is read back first: a stream the reader would refuse
    (no frames, a frame rate or a value out of the reader's range) is refused here, nothing written."""
    text = format_fap(stream)
    try:
        parse_fap(text, path)
    except FileFormatError as e:
        raise MienError(f"{path}: this FAP stream would not read back ({e.field}: {e.reason}); nothing "
                        f"written") from None
    atomic_write_text(path, text)


def _int_token(tok: str) -> int | None:
    try:
        return int(tok, 10)
    except ValueError:
        return None


def parse_fap(text: str | bytes, path: object = "<fap>") -> FapStream:
    """Parse ``.fap`` text. Anything malformed is one :class:`FileFormatError` naming the file, the line
    and the reason."""
    text = decode_text(text, path, "FAP text")
    lines = [(i + 1, ln.split()) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise FileFormatError(path, "line 1", "empty: expected the header '2.1 NAME FPS NFRAMES'")
    # 1. Header.
    hl, head = lines[0]
    where = f"line {hl}"
    if len(head) != 4:
        raise FileFormatError(path, where, f"header has {len(head)} fields, expected '2.1 NAME FPS NFRAMES'")
    if head[0] != "2.1":
        raise FileFormatError(path, where, f"version {head[0]!r} is not supported (this reader reads 2.1)")
    try:
        fps = parse_decimal(head[2])
    except ValueError as e:
        raise FileFormatError(path, where, f"frame rate {e}") from None
    if not (math.isfinite(fps) and 0 < fps <= 1e4):
        raise FileFormatError(path, where, f"frame rate {head[2]!r} must be a positive number (at most 10000)")
    n = _int_token(head[3])
    if n is None or n < 1:
        raise FileFormatError(path, where, f"frame count {head[3]!r} must be a whole number >= 1")
    if (n - 1) / fps > MAX_TIME:
        raise FileFormatError(path, where, f"{n} frames at {fps:g} fps last {(n - 1) / fps:g} s, beyond the "
                              f"+-{MAX_TIME:g} s a unit may span")
    body = lines[1:]
    if len(body) > 2 * n:
        raise FileFormatError(path, f"line {body[2 * n][0]}", f"more than the {n} frames the header declares")
    if len(body) < 2 * n:
        last = body[-1][0] if body else hl
        raise FileFormatError(path, f"line {last}", f"file ends after {len(body) // 2} of {n} frames")
    mask = np.zeros((n, N_FAPS), dtype=bool)
    values = np.zeros((n, N_FAPS))
    visemes = np.zeros((n, 4), dtype=np.int64)
    expressions = np.zeros((n, 6), dtype=np.int64)
    first = 0
    for i in range(n):
        # 2. Mask line: 68 flags.
        ml, flags = body[2 * i]
        where = f"line {ml}"
        if len(flags) != N_FAPS:
            raise FileFormatError(path, where, f"mask of frame {i} has {len(flags)} flags, expected 68")
        for j, f in enumerate(flags):
            if f not in ("0", "1"):
                raise FileFormatError(path, where, f"mask flag {j + 1} is {f[:20]!r}, expected 0 or 1")
            mask[i, j] = f == "1"
        # 3. Values line: the frame number, then the set FAPs' values in FAP order.
        vl, toks = body[2 * i + 1]
        where = f"line {vl}"
        frame = _int_token(toks[0])
        if frame is None or frame < 0:
            raise FileFormatError(path, where, f"frame number {toks[0][:20]!r} is not a whole number >= 0")
        if i == 0:
            first = frame
        elif frame != first + i:
            raise FileFormatError(path, where, f"frame number {frame}, expected {first + i}")
        want = int(mask[i, 2:].sum()) + sum(w for k, w in _HIGH_LEVEL_WIDTH.items() if mask[i, k - 1])
        if len(toks) - 1 != want:
            raise FileFormatError(path, where, f"frame {frame} has {len(toks) - 1} values, its mask sets {want}")
        pos = 1
        for k, width, out in ((1, 4, visemes), (2, 6, expressions)):
            if mask[i, k - 1]:
                for c in range(width):
                    iv = _int_token(toks[pos])
                    if iv is None:
                        raise FileFormatError(path, where, f"{FAPS[k - 1].name} value {c + 1} "
                                                           f"({toks[pos][:20]!r}) is not a whole number")
                    out[i, c] = iv
                    pos += 1
        for j in (np.flatnonzero(mask[i, 2:]) + 2).tolist():
            tok = toks[pos]
            try:
                v = parse_decimal(tok)
            except ValueError as e:
                if "underscore" in str(e):
                    raise FileFormatError(path, where, f"FAP {j + 1} ({FAPS[j].name}) value {e}") from None
                v = math.nan
            if not math.isfinite(v):
                raise FileFormatError(path, where, f"FAP {j + 1} ({FAPS[j].name}) value {tok[:20]!r} is not a "
                                                   f"finite number")
            if abs(v) > 1e9:
                raise FileFormatError(path, where, f"FAP {j + 1} ({FAPS[j].name}) value {tok[:20]!r} is out of "
                                                   f"range (at most 1e9 FAP units)")
            values[i, j] = v
            pos += 1
    name = head[1]
    return FapStream(name, fps, mask, values, visemes, expressions, first)


def read_fap(path: str | os.PathLike[str]) -> FapStream:
    """Read a ``.fap`` file; every problem is one :class:`FileFormatError` line (file, line, reason)."""
    return parse_fap(read_file_bytes(path), path)


# ------------------------------------------------------------------------------------------ the mapping


def _bisect(f: F64, lo: float, hi: float, fn: object, iters: int = 60) -> F64:
    """Solve fn(x) = f for each entry of f (n,) by bisection on [lo, hi], fn vectorised and increasing."""
    assert callable(fn)
    if float(np.asarray(fn(np.array([hi])))[0]) < float(np.asarray(fn(np.array([lo])))[0]):
        return _bisect(-f, lo, hi, lambda x: -np.asarray(fn(x)), iters)  # decreasing: flip it
    a = np.full(f.shape, lo)
    b = np.full(f.shape, hi)
    for _ in range(iters):
        m = 0.5 * (a + b)
        up = np.asarray(fn(m)) < f
        a = np.where(up, m, a)
        b = np.where(up, b, m)
    out: F64 = np.clip(0.5 * (a + b), lo, hi)
    return out


@dataclass
class FapImport:
    """What :meth:`FapMapping.decode` found: the states, and what it could not use.

    ``residual`` (n,) is the largest |measured FAP - reproduced FAP| per frame, in FAP units; ``ignored``
    the FAP numbers the stream transmits that this face or model has no counterpart for.
    """

    states: F64
    residual: F64
    ignored: list[int]


class FapMapping:
    """The control <-> FAP mapping for one face (see the module docstring); everything per face is
    precomputed here.

    Attributes
    ----------
    fapu : the face's FAP units
    direct : FAP numbers mapped from one control each (those the rig has the part for)
    measured : FAP numbers measured on the feature points (those the face has)
    matrix : (len(measured), 26) FAP units per unit contraction of each linear control
    """

    def __init__(self, face: Face, *, smooth: float = 0.5) -> None:
        self.face = face
        self.fapu = fapu(face)
        self.smooth = float(smooth)
        rig = face.rig
        lm = face.landmarks
        have_eye = {side: side in rig.eyes for side in ("l", "r")}
        have_lid = {side: side in rig.eyelids for side in ("l", "r")}
        direct: list[int] = []
        if rig.jaw is not None:
            direct += [14, 15] + ([3] if "2.1" in lm else [])
        direct += [n for n, s in ((19, "l"), (20, "r")) if have_lid[s]]
        direct += [n for n, s in ((23, "l"), (24, "r"), (25, "l"), (26, "r")) if have_eye[s]]
        self._tip: int | None = None
        if rig.tongue is not None and np.any(rig.tongue.weights > 0):
            self._tip = lm.get("6.1", int(np.argmax(rig.tongue.weights + 1e-9 * face.rest[:, 2])))
            direct.append(44)
        if rig.head is not None:
            direct += [48, 49, 50]
        self.direct: list[int] = sorted(direct)
        self.measured: list[int] = [s.number for s in FAPS if s.number not in _DIRECT
                                    and s.number not in _UNSUPPORTED and s.fdp in lm and s.axis >= 0]
        rows = []
        for num in self.measured:
            s = FAPS[num - 1]
            v = lm[s.fdp]
            rows.append(s.sign * face.basis[3 * v + s.axis].toarray().ravel() / self.fapu.metres(s.unit))
        self.matrix: F64 = np.array(rows, dtype=np.float64).reshape(len(self.measured), len(LINEAR_INDEX))

    def visibility(self) -> F64:
        """(26,) for each linear control (``LINEAR_NAMES`` order), its largest displacement along a measured
        FAP's axis as a fraction of its largest skin displacement: near 0 means no FAP can carry it."""
        units = np.array([self.fapu.metres(FAPS[n - 1].unit) for n in self.measured])
        along = np.abs(self.matrix * units[:, None]).max(axis=0) if self.measured else np.zeros(len(LINEAR_INDEX))
        skin = np.abs(self.face.basis).max(axis=0).toarray().ravel()
        out: F64 = np.divide(along, skin, out=np.zeros_like(along), where=skin > 0)
        return out

    def poorly_carried(self, values: object) -> list[tuple[str, float]]:
        """The linear controls that move in ``values`` ((n, 39) face states) and that FAPs carry poorly on
        this face (:meth:`visibility` below :data:`POOR_VISIBILITY`), with their visibility, in control
        order: what an exporter warns about."""
        v = np.asarray(values, dtype=np.float64).reshape(-1, N_CONTROLS)
        used = np.abs(v[:, LINEAR_INDEX]).max(axis=0) > 0 if len(v) else np.zeros(len(LINEAR_INDEX), dtype=bool)
        vis = self.visibility()
        return [(n, float(x)) for n, u, x in zip(LINEAR_NAMES, used, vis, strict=True) if u and x < POOR_VISIBILITY]

    @property
    def transmitted(self) -> list[int]:
        """The FAP numbers :meth:`encode` writes for this face, in order."""
        return sorted(self.direct + self.measured)

    # -- direct parts -------------------------------------------------------------------------------

    def _jaw_drop(self, j: F64) -> F64:
        """Drop of FDP 2.1 (metres, + down) when the jaw hinge alone turns by ``j`` (n,) openings."""
        jaw = self.face.rig.jaw
        assert jaw is not None
        v = self.face.landmarks["2.1"]
        p = self.face.rest[v]
        ang = jaw.hinge.weights[v] * np.radians(jaw.hinge.angle_deg) * np.asarray(j, dtype=np.float64)
        q = rotate(np.broadcast_to(p, (len(ang), 3)).copy(), jaw.hinge.pivot, jaw.hinge.axis, ang)
        out: F64 = p[1] - q[:, 1]
        return out

    def _tongue_rise(self, t: F64) -> F64:
        """Rise (metres) of the tongue tip when the tongue hinge alone turns by ``t`` (n,)."""
        tg = self.face.rig.tongue
        assert tg is not None and self._tip is not None
        p = self.face.rest[self._tip]
        ang = tg.weights[self._tip] * np.radians(tg.angle_deg) * np.asarray(t, dtype=np.float64)
        q = rotate(np.broadcast_to(p, (len(ang), 3)).copy(), tg.pivot, tg.axis, ang)
        out: F64 = q[:, 1] - p[1]
        return out

    # -- encode -------------------------------------------------------------------------------------

    def encode(self, states: object) -> F64:
        """(n, 68) FAP values (not rounded) of face states (n, 39); columns of FAPs not transmitted are 0."""
        r = np.clip(np.asarray(states, dtype=np.float64).reshape(-1, N_CONTROLS), LO, HI)
        out = np.zeros((len(r), N_FAPS))
        u = self.fapu
        c = {name: r[:, INDEX[name]] for name in _DIRECT.values()}
        ang = {k: np.radians(v) / u.au for k, v in c.items() if k.startswith(("eye_", "head_"))}
        jaw = self.face.rig.jaw
        for num in self.direct:
            if num == 3:
                v = np.maximum(self._jaw_drop(c["jaw_open"]) / u.mns, 0.0)
            elif num == 14:
                assert jaw is not None
                v = np.maximum(c["jaw_thrust"] * jaw.mouth_width / u.mns, 0.0)
            elif num == 15:
                assert jaw is not None
                v = -c["jaw_slide"] * jaw.mouth_width / u.mw
            elif num in (19, 20):
                v = c[_DIRECT[num]] * 1024.0
            elif num in (25, 26):
                v = -ang[_DIRECT[num]]
            elif num == 44:
                v = self._tongue_rise(c["tongue_raise"]) / u.mns
            else:  # 23, 24 eye yaw; 48, 49, 50 head
                v = ang[_DIRECT[num]]
            out[:, num - 1] = v
        if self.measured:
            meas = r[:, LINEAR_INDEX] @ self.matrix.T
            for k, num in enumerate(self.measured):
                col = meas[:, k]
                out[:, num - 1] = np.maximum(col, 0.0) if FAPS[num - 1].unidirectional else col
        return out

    # -- decode -------------------------------------------------------------------------------------

    def decode(self, stream: FapStream) -> FapImport:
        """Face states (n, 39) from a stream: direct FAPs inverted, measured ones solved (module docstring)."""
        from .solve import box_qp

        held = stream.held()
        sent: NDArray[np.bool_] = np.asarray(stream.mask.any(axis=0), dtype=bool)
        n = stream.n_frames
        r = np.zeros((n, N_CONTROLS))
        u = self.fapu
        jaw = self.face.rig.jaw
        for num in self.direct:
            if not sent[num - 1]:
                continue
            f = held[:, num - 1]
            name = _DIRECT[num]
            if num == 3:
                lo, hi = float(LO[INDEX[name]]), float(HI[INDEX[name]])
                val = _bisect(f * u.mns, lo, hi, self._jaw_drop)
            elif num == 14:
                assert jaw is not None
                val = f * u.mns / jaw.mouth_width
            elif num == 15:
                assert jaw is not None
                val = -f * u.mw / jaw.mouth_width
            elif num in (19, 20):
                val = f / 1024.0
            elif num in (25, 26):
                val = -np.degrees(f * u.au)
            elif num == 44:
                val = _bisect(f * u.mns, 0.0, 1.0, self._tongue_rise)
            else:
                val = np.degrees(f * u.au)
            r[:, INDEX[name]] = val
        # Measured FAPs: min |A x - f|^2 + smooth^2 |x - x_prev|^2 over x = c / hi in [0, 1], frame by frame.
        use = [k for k, num in enumerate(self.measured) if sent[num - 1]]
        residual = np.zeros(n)
        if use:
            hi_lin = HI[LINEAR_INDEX]
            a = self.matrix[use] * hi_lin[None, :]
            f_all = held[:, [self.measured[k] - 1 for k in use]]
            h = a.T @ a + self.smooth ** 2 * np.eye(a.shape[1])
            lo_x, hi_x = np.zeros(a.shape[1]), np.ones(a.shape[1])
            x = np.zeros(a.shape[1])
            for i in range(n):
                g = a.T @ f_all[i] + self.smooth ** 2 * x
                x, _ = box_qp(h, g, lo_x, hi_x, x)
                r[i, LINEAR_INDEX] = x * hi_lin
                unidir = np.array([FAPS[self.measured[k] - 1].unidirectional for k in use])
                rep = a @ x
                rep = np.where(unidir, np.maximum(rep, 0.0), rep)
                residual[i] = float(np.max(np.abs(rep - f_all[i])))
        ignored = sorted(int(j + 1) for j in np.flatnonzero(sent)
                         if j + 1 not in self.direct and j + 1 not in self.measured)
        return FapImport(np.clip(r, LO, HI), residual, ignored)


# --------------------------------------------------------------------------------------- unit <-> file


def unit_to_fap(face: Face, unit: Unit, fps: float = DEFAULT_FAP_FPS, *,
                mapping: FapMapping | None = None) -> FapStream:
    """Sample ``unit`` at ``fps`` from its first key through its last (the last frame holds the end state
    when the duration is not a whole number of frames) and map every frame to FAPs."""
    if not (math.isfinite(fps) and fps > 0):
        raise MienError(f"fps must be a positive number, got {fps!r}")
    m = mapping or FapMapping(face)
    n = int(math.ceil(unit.duration * fps - 1e-9)) + 1
    t = unit.start + np.arange(n) / fps
    vals = m.encode(unit.sample(t))
    mask = np.zeros((n, N_FAPS), dtype=bool)
    mask[:, [k - 1 for k in m.transmitted]] = True
    return FapStream(unit.name, fps, mask, np.where(mask, vals, 0.0))


def fap_to_unit(face: Face, stream: FapStream, *, name: str | None = None,
                mapping: FapMapping | None = None) -> tuple[Unit, FapImport]:
    """A linear unit with one key per frame (at frame / fps seconds) from a FAP stream, and the import
    report."""
    from .units import Unit

    m = mapping or FapMapping(face)
    got = m.decode(stream)
    unit = Unit(stream.times, got.states, "linear", name=name or stream.name,
                description=f"imported from MPEG-4 FAPs ({stream.n_frames} frames at {stream.fps:g} fps)")
    return unit, got
