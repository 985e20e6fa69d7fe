"""CSV export and import of a motion: one row per frame, one column per control.

The header is ``frame,time,<the 39 control names in control order>``; every number is written with
``repr`` so reading it back is exact. The reader takes any subset of the control columns in any order
(a missing control is 0), with or without ``frame``, and rejects anything else in one line naming the
file, the line and the column.
"""

from __future__ import annotations

import csv
import io
import math
import os

import numpy as np
from numpy.typing import NDArray

from facecore.controls import INDEX, N_CONTROLS, NAMES, _suggest
from facecore.errors import FileFormatError, MienError
from facecore.motion import MAX_TIME
from facecore.yamlio import atomic_write_text, decode_text, parse_decimal, read_file_bytes

F64 = NDArray[np.float64]


def format_csv(times: object, values: object) -> str:
    """CSV text for ``times (n,)`` and ``values (n, 39)``."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    v = np.asarray(values, dtype=np.float64).reshape(len(t), N_CONTROLS)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["frame", "time", *NAMES])
    for i, (ti, row) in enumerate(zip(t, v, strict=True)):
        w.writerow([i, repr(float(ti)), *(repr(float(x)) for x in row)])
    return out.getvalue()


def write_csv(path: str | os.PathLike[str], times: object, values: object) -> None:
    """Write the CSV atomically. What the reader would refuse (no rows, times that do not increase or lie
    beyond +-MAX_TIME, a value that is not finite) is refused here instead, before anything is written."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    v = np.asarray(values, dtype=np.float64)
    why = ("no rows" if len(t) == 0 else "times that are not finite or beyond the +-MAX_TIME a unit may span"
           if not (np.isfinite(t).all() and np.abs(t).max() <= MAX_TIME) else "times that do not increase"
           if not (np.diff(t) > 0).all() else "values that are not finite" if not np.isfinite(v).all() else "")
    if why:
        raise MienError(f"{path}: a motion CSV with {why} would not read back; nothing written")
    atomic_write_text(path, format_csv(times, values))


def numbered_rows(text: str | bytes, path: object, header: str) -> list[tuple[int, list[str]]]:
    """The CSV's non-blank rows with their 1-based line numbers; an undecodable, malformed or empty file is
    one :class:`FileFormatError` line (``header`` says what the first row should be)."""
    text = decode_text(text, path, "CSV text")
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as e:
        raise FileFormatError(path, "", f"not valid CSV ({e})") from None
    numbered = [(i + 1, r) for i, r in enumerate(rows) if any(c.strip() for c in r)]
    if not numbered:
        raise FileFormatError(path, "line 1", f"empty: expected a header {header}")
    return numbered


def parse_csv(text: str | bytes, path: object = "<csv>") -> tuple[F64, F64]:
    """(times (n,), values (n, 39)) from CSV text; one :class:`FileFormatError` line for anything wrong.

    Values are not clamped here: the unit they become clamps (and warns) like any unit file.
    """
    numbered = numbered_rows(text, path, "'frame,time,<control names>'")
    hl, header = numbered[0]
    cols = [c.strip() for c in header]
    if "time" not in cols:
        raise FileFormatError(path, f"line {hl}", "header has no 'time' column")
    seen: set[str] = set()
    targets: list[int | None] = []  # control index per column; None for frame / time
    for j, c in enumerate(cols):
        if c in seen:
            raise FileFormatError(path, f"line {hl}, column {j + 1}", f"{c!r} appears twice")
        seen.add(c)
        if c in ("frame", "time"):
            targets.append(None)
        elif c in INDEX:
            targets.append(INDEX[c])
        else:
            raise FileFormatError(path, f"line {hl}, column {j + 1}", f"unknown control {c!r}{_suggest(c)}")
    t_col = cols.index("time")
    body = numbered[1:]
    if not body:
        raise FileFormatError(path, f"line {hl}", "no rows after the header (a motion needs at least one)")
    times = np.zeros(len(body))
    values = np.zeros((len(body), N_CONTROLS))
    for k, (ln, row) in enumerate(body):
        if len(row) != len(cols):
            raise FileFormatError(path, f"line {ln}", f"{len(row)} fields, the header has {len(cols)}")
        for j, cell in enumerate(row):
            if cols[j] == "frame":
                continue
            try:
                x = parse_decimal(cell)
            except ValueError as e:
                if "underscore" in str(e):
                    raise FileFormatError(path, f"line {ln}, column {j + 1} ({cols[j]})", str(e)) from None
                x = math.nan
            if not math.isfinite(x):
                raise FileFormatError(path, f"line {ln}, column {j + 1} ({cols[j]})",
                                      f"{cell.strip()[:30]!r} is not a finite number")
            if j == t_col:
                if abs(x) > MAX_TIME:
                    raise FileFormatError(path, f"line {ln}, column {j + 1} (time)",
                                          f"{x:g} s is beyond the +-{MAX_TIME:g} s a unit may span")
                times[k] = x
            else:
                idx = targets[j]
                assert idx is not None
                values[k, idx] = x
        if k and not times[k] > times[k - 1]:
            raise FileFormatError(path, f"line {ln}, column {t_col + 1} (time)",
                                  f"{float(times[k])!r} does not increase on {float(times[k - 1])!r}")
    return times, values


def read_csv(path: str | os.PathLike[str]) -> tuple[F64, F64]:
    """Read a motion CSV file: (times (n,), values (n, 39))."""
    return parse_csv(read_file_bytes(path), path)
