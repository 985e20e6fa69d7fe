"""Live Link Face CSV (Epic's iPhone capture app): read a take into face states, write a unit as a take.

The format
----------
One header line, then one line per captured frame::

    Timecode,BlendShapeCount,EyeBlinkLeft,EyeLookDownLeft,...,TongueOut,HeadYaw,HeadPitch,HeadRoll,
    LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll
    14:03:21:07.314,61,0.0731,0.1012,...

* ``Timecode`` is ``HH:MM:SS:FF.fff``: hours, minutes, seconds, the frame within the second at the take's
  frame rate (60 or 30 in the app), and a fraction of a frame. The file does not state the rate: it is
  the ``--fps`` given, else the smallest common rate above the largest frame number the take reaches
  (60 for a take that never crosses a second boundary: its frame numbers cannot tell).
* ``BlendShapeCount`` is the number of curves that follow (61: the 52 shapes and 9 rotations).
* The 52 ARKit shapes, each in [0, 1], named as ARKit names them with the first letter capitalised, in
  the app's order, which is Apple's except that ``JawRight`` comes before ``JawLeft`` and ``MouthRight``
  before ``MouthLeft``. Columns are matched by name (any case), never by position.
* The head and the eyes as angles (yaw, pitch, roll), the sign conventions taken to be Mien's (SPEC.md
  section 1: yaw + to the subject's left, pitch + nodding down / eyes up as the controls say). Radians, as
  Mien writes them; importers disagree on whether some versions of the app wrote degrees, so reading takes
  the unit given (``angle_unit``), or by default degrees when some angle is beyond pi (no head turns more
  than 180 degrees) and radians otherwise.

Reading maps the shapes through the ARKit table (:func:`facecore.arkit.to_controls`), the head angles to
``head_yaw/pitch/roll`` and, when the take has eye angles (any not 0), those to ``eye_yaw/pitch`` in place
of what the eyeLook shapes say (the angles are ARKit's measurement, the shapes its summary of it). Writing
solves the 52 weights that best reproduce the unit's controls (:func:`facecore.arkit.from_controls`) and
writes the head and eye controls as angles.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.export.csv import numbered_rows
from facecore.arkit import ARKIT_INDEX, ARKIT_NAMES, N_ARKIT, from_controls, to_controls
from facecore.controls import HI, INDEX, LO, N_CONTROLS
from facecore.errors import FileFormatError, MienError
from facecore.yamlio import atomic_write_text, parse_decimal, read_file_bytes

F64 = NDArray[np.float64]


def _live(name: str) -> str:
    return name[0].upper() + name[1:]


# The app's column order (Apple's, with the two sideways pairs swapped as the app writes them).
_ORDER = list(ARKIT_NAMES)
for _a, _b in (("jawLeft", "jawRight"), ("mouthLeft", "mouthRight")):
    _i, _j = _ORDER.index(_a), _ORDER.index(_b)
    _ORDER[_i], _ORDER[_j] = _ORDER[_j], _ORDER[_i]
SHAPE_COLUMNS: tuple[str, ...] = tuple(_live(n) for n in _ORDER)
# The rotations after the shapes: (column, control it carries or None for the eye rolls Mien has no control for).
ROTATION_COLUMNS: tuple[tuple[str, str | None], ...] = (
    ("HeadYaw", "head_yaw"), ("HeadPitch", "head_pitch"), ("HeadRoll", "head_roll"),
    ("LeftEyeYaw", "eye_yaw_l"), ("LeftEyePitch", "eye_pitch_l"), ("LeftEyeRoll", None),
    ("RightEyeYaw", "eye_yaw_r"), ("RightEyePitch", "eye_pitch_r"), ("RightEyeRoll", None),
)
HEADER: tuple[str, ...] = ("Timecode", "BlendShapeCount", *SHAPE_COLUMNS, *(c for c, _ in ROTATION_COLUMNS))
BLENDSHAPE_COUNT = len(SHAPE_COLUMNS) + len(ROTATION_COLUMNS)  # 61, what the app writes
_EYE_COLUMNS = ("LeftEyeYaw", "LeftEyePitch", "RightEyeYaw", "RightEyePitch")
_COLUMN_BY_LOWER = {c.lower(): c for c in HEADER}
_SHAPE_OF = {_live(n): i for n, i in ARKIT_INDEX.items()}

DEFAULT_LIVELINK_FPS = 60.0  # the app's capture rate unless set to 30
# Rates a take's frame numbers are checked against when the file does not say which it is.
COMMON_RATES = (24, 25, 30, 48, 50, 60, 100, 120)
_TIMECODE = re.compile(r"^(\d{1,3}):(\d{2}):(\d{2})[:;](\d{1,3})(?:\.(\d+))?$")


def looks_like_livelink(text: str | bytes) -> bool:
    """Whether CSV text starts with Live Link's header (its first non-blank line begins ``Timecode,``)."""
    if isinstance(text, bytes):
        text = text[:4096].decode("utf-8-sig", errors="replace")
    for line in text.splitlines():
        if line.strip():
            return line.lstrip("\ufeff").split(",", 1)[0].strip().lower() == "timecode"
    return False


@dataclass
class LiveLinkTake:
    """A take read from a Live Link Face CSV.

    times : (K,) seconds from the first frame; weights : (K, 52) ARKit order; angles : (K, 9) radians in
    :data:`ROTATION_COLUMNS` order (converted when the file had degrees); angle_unit : what the file's
    angles were read as, "radians" or "degrees"; angle_unit_inferred : whether that was decided from the
    values; fps : the frame rate the timecodes were read at; fps_inferred : whether
    it came from the frame numbers; fps_guessed : whether those could not tell (a take within one second,
    read at the app's default 60); clamped : how many shape values were outside [0, 1] and clamped;
    columns : the shape and rotation columns the file has.
    """

    times: F64
    weights: F64
    angles: F64
    fps: float
    fps_inferred: bool
    fps_guessed: bool
    clamped: int
    columns: list[str]
    angle_unit: str = "radians"
    angle_unit_inferred: bool = False

    @property
    def n_shapes(self) -> int:
        """How many of the 52 shapes the file has a column for (the others read as 0)."""
        return sum(1 for c in self.columns if c in _SHAPE_OF)

    @property
    def has_eye_angles(self) -> bool:
        idx = [i for i, (c, _) in enumerate(ROTATION_COLUMNS) if c in _EYE_COLUMNS]
        return bool(np.any(self.angles[:, idx] != 0.0))

    def controls(self) -> F64:
        """(K, 39) face states: the shapes through the ARKit table, the head (and eye) angles in degrees."""
        c = to_controls(self.weights) if len(self.weights) else np.zeros((0, N_CONTROLS))
        eyes = self.has_eye_angles
        for j, (col, ctl) in enumerate(ROTATION_COLUMNS):
            if ctl is None or (col in _EYE_COLUMNS and not eyes):
                continue
            c[:, INDEX[ctl]] = np.degrees(self.angles[:, j])
        out: F64 = np.clip(c, LO, HI)
        return out


def _timecode(cell: str) -> tuple[int, float] | None:
    """(whole seconds, frame number + fraction) of ``HH:MM:SS:FF[.fff]``; None if it is not one."""
    m = _TIMECODE.match(cell.strip())
    if not m:
        return None
    h, mi, s, ff = (int(m.group(i)) for i in range(1, 5))
    if mi >= 60 or s >= 60:
        return None
    frac = float("0." + m.group(5)) if m.group(5) else 0.0
    return h * 3600 + mi * 60 + s, ff + frac


ANGLE_UNITS = ("auto", "radians", "degrees")


def parse_livelink(text: str | bytes, path: object = "<csv>", fps: float | None = None,
                   angle_unit: str = "auto") -> LiveLinkTake:
    """A :class:`LiveLinkTake` from Live Link Face CSV text; anything wrong is one :class:`FileFormatError`
    line naming the file, the line (and column) and the reason. ``fps``: the take's frame rate (None: from
    its timecodes); ``angle_unit``: "radians", "degrees" or "auto" (degrees when an angle is beyond pi)."""
    if angle_unit not in ANGLE_UNITS:
        raise MienError(f"angle unit {angle_unit!r}: expected one of {', '.join(ANGLE_UNITS)}")
    numbered = numbered_rows(text, path, "'Timecode,BlendShapeCount,...' (a Live Link Face take)")
    hl, header = numbered[0]
    cols: list[str] = []
    for j, raw in enumerate(header):
        c = raw.strip().lstrip("\ufeff")
        name = _COLUMN_BY_LOWER.get(c.lower())
        if name is None:
            import difflib

            close = difflib.get_close_matches(c, HEADER, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise FileFormatError(path, f"line {hl}, column {j + 1}", f"{c!r} is not a Live Link Face column{hint}")
        if name in cols:
            raise FileFormatError(path, f"line {hl}, column {j + 1}", f"{name!r} appears twice")
        cols.append(name)
    if cols[:1] != ["Timecode"]:
        raise FileFormatError(path, f"line {hl}", "the first column must be 'Timecode'")
    body = numbered[1:]
    if not body:
        raise FileFormatError(path, f"line {hl}", "no frames after the header (a take needs at least one)")
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise MienError(f"--fps {fps!r}: expected a positive frame rate")
    rot_index = {c: i for i, (c, _) in enumerate(ROTATION_COLUMNS)}
    stamps: list[tuple[int, float]] = []
    weights = np.zeros((len(body), N_ARKIT))
    angles = np.zeros((len(body), len(ROTATION_COLUMNS)))
    clamped = 0
    for k, (ln, row) in enumerate(body):
        if len(row) != len(cols):
            raise FileFormatError(path, f"line {ln}", f"{len(row)} fields, the header has {len(cols)}")
        tc = _timecode(row[0])
        if tc is None:
            raise FileFormatError(path, f"line {ln}, column 1 (Timecode)",
                                  f"{row[0].strip()[:30]!r} is not a timecode HH:MM:SS:FF.fff")
        if fps is not None and tc[1] >= fps:
            raise FileFormatError(path, f"line {ln}, column 1 (Timecode)",
                                  f"frame {tc[1]:g} does not exist at {fps:g} fps (frames 0 to {math.ceil(fps) - 1})")
        stamps.append(tc)
        for j in range(1, len(cols)):
            cell, name = row[j], cols[j]
            where = f"line {ln}, column {j + 1} ({name})"
            try:
                x = parse_decimal(cell)
            except ValueError as e:
                raise FileFormatError(path, where, str(e)) from None
            if not math.isfinite(x):
                raise FileFormatError(path, where, f"{cell.strip()[:30]!r} is not a finite number")
            if name == "BlendShapeCount":
                if x != int(x) or x < 0:
                    raise FileFormatError(path, where, f"{cell.strip()[:30]!r} is not a count of curves")
            elif name in _SHAPE_OF:
                if not 0.0 <= x <= 1.0:
                    clamped += 1
                weights[k, _SHAPE_OF[name]] = min(max(x, 0.0), 1.0)
            else:
                angles[k, rot_index[name]] = x
    inferred = fps is None
    guessed = False
    if fps is None:
        top = max(f for _, f in stamps)
        if len({s for s, _ in stamps}) == 1 and top < DEFAULT_LIVELINK_FPS:
            # The take never crosses a second boundary, so its frame numbers cannot tell 30 from 60: the
            # app's default it is, and the command says it guessed.
            fps, guessed = DEFAULT_LIVELINK_FPS, True
        else:
            fps = float(next((r for r in COMMON_RATES if r > top), math.floor(top) + 1))
    t0 = stamps[0][0] + stamps[0][1] / fps
    times = np.array([s + f / fps - t0 for s, f in stamps])
    for k in range(1, len(times)):
        if not times[k] > times[k - 1]:
            raise FileFormatError(path, f"line {body[k][0]}, column 1 (Timecode)",
                                  f"{body[k][1][0].strip()!r} does not come after {body[k - 1][1][0].strip()!r} "
                                  f"at {fps:g} fps")
    unit = angle_unit
    if unit == "auto":
        unit = "degrees" if angles.size and float(np.abs(angles).max()) > math.pi else "radians"
    if unit == "degrees":
        angles = np.radians(angles)
    return LiveLinkTake(times, weights, angles, fps, inferred, guessed, clamped, [c for c in cols[2:]], unit,
                        angle_unit == "auto")


def read_livelink(path: str | os.PathLike[str], fps: float | None = None, angle_unit: str = "auto") -> LiveLinkTake:
    """Read a Live Link Face CSV file (:func:`parse_livelink`)."""
    return parse_livelink(read_file_bytes(path), path, fps, angle_unit)


def format_timecode(seconds: float, fps: int) -> str:
    """``HH:MM:SS:FF.000`` of a time on the frame grid of ``fps`` (a whole number of frames per second)."""
    n = int(round(seconds * fps))
    s, ff = divmod(n, fps)
    return f"{s // 3600:02d}:{s // 60 % 60:02d}:{s % 60:02d}:{ff:02d}.000"


def take_from_controls(times: object, values: object) -> tuple[F64, F64, F64]:
    """(weights (K, 52), angles (K, 9) radians, residual (K, 39)) of face states: the bounded solve of
    :func:`facecore.arkit.from_controls` plus the head and eye controls as angles. The residual leaves out
    the controls the angle columns carry."""
    v = np.asarray(values, dtype=np.float64).reshape(-1, N_CONTROLS)
    w, res = from_controls(v)
    angles = np.zeros((len(v), len(ROTATION_COLUMNS)))
    for j, (_, ctl) in enumerate(ROTATION_COLUMNS):
        if ctl is not None:
            angles[:, j] = np.radians(v[:, INDEX[ctl]])
            res[:, INDEX[ctl]] = 0.0
    return w, angles, res


def _num(x: float) -> str:
    # Nine significant digits: the weights and angles read back to 1e-9, and a solve's 1e-17 noise is 0.
    return "0" if abs(x) < 1e-12 else f"{x:.9g}"


def format_livelink(times: object, weights: object, angles: object, fps: int) -> str:
    """Live Link Face CSV text: times (K,) seconds (on the ``fps`` grid), weights (K, 52), angles (K, 9)."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    w = np.asarray(weights, dtype=np.float64).reshape(len(t), N_ARKIT)
    a = np.asarray(angles, dtype=np.float64).reshape(len(t), len(ROTATION_COLUMNS))
    order = [ARKIT_INDEX[n[0].lower() + n[1:]] for n in SHAPE_COLUMNS]
    out = io.StringIO()
    wr = csv.writer(out, lineterminator="\n")
    wr.writerow(HEADER)
    t0 = float(t[0]) if len(t) else 0.0
    for k in range(len(t)):
        wr.writerow([format_timecode(t[k] - t0, fps), BLENDSHAPE_COUNT, *(_num(x) for x in w[k, order]),
                     *(_num(x) for x in a[k])])
    return out.getvalue()


def write_livelink(path: str | os.PathLike[str], times: object, values: object, fps: int) -> F64:
    """Write face states (times (K,), values (K, 39)) as a Live Link Face take, atomically; returns the
    residual (K, 39) of the weights' fit (what the 52 shapes could not carry, in control units)."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    if len(t) == 0:
        raise MienError(f"{path}: a take with no frames would not read back; nothing written")
    w, a, res = take_from_controls(t, values)
    atomic_write_text(path, format_livelink(t, w, a, fps))
    return res
