"""Option types shared by the commands: every value is checked when the command line is parsed, and a bad
one is one line naming the option (``mien render: error: argument --fps: ...``), before any file is read.

Also :func:`about`, which names the input a problem came from when the model's message cannot (``1e+06 s
at 25 fps would be ... samples`` says neither which unit nor which option).
"""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Callable, Iterator

from facecore.errors import FileFormatError, MienError, OutputError
from facecore.motion import MAX_TIME

# The shortest duration an option may give (a ramp, a hold, a transition): a key this close to another is
# still a distinct time anywhere in the +-MAX_TIME range (float64 resolves about 1e-10 s at 1e6 s), and no
# facial motion is shorter.
MIN_SECONDS = 1e-3


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def number(lo: float, hi: float, *, low_open: bool = False, what: str = "a number") -> Callable[[str], float]:
    """A float in [lo, hi] (or (lo, hi] with ``low_open``)."""

    def parse(text: str) -> float:
        v = _float(text)
        if not ((lo < v) if low_open else (lo <= v)) or not v <= hi:
            left = "(" if low_open else "["
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what} in {left}{lo:g}, {hi:g}]")
        return v

    parse.__name__ = "number"
    return parse


def fps(hi: float, lo: float = 0.0) -> Callable[[str], float]:
    """Frames (or samples) per second: > ``lo`` (or >= it when it is not 0) and at most ``hi``."""

    def parse(text: str) -> float:
        v = _float(text)
        if not (v > 0 and v >= lo and v <= hi):
            low = f"at least {lo:g}" if lo > 0 else "above 0"
            raise argparse.ArgumentTypeError(f"{text!r}: fps must be a positive number of frames per second, "
                                             f"{low} and at most {hi:g}")
        return v

    parse.__name__ = "fps"
    return parse


def seconds(*, zero: bool = False, hi: float = MAX_TIME / 2) -> Callable[[str], float]:
    """A duration in seconds: at least :data:`MIN_SECONDS` (or exactly 0 when ``zero``), at most ``hi``."""

    def parse(text: str) -> float:
        v = _float(text)
        if zero and v == 0:
            return 0.0
        if not MIN_SECONDS <= v <= hi:
            zero_ok = "0 or " if zero else ""
            raise argparse.ArgumentTypeError(f"{text!r}: expected {zero_ok}seconds from {MIN_SECONDS:g} to {hi:g}")
        return v

    parse.__name__ = "seconds"
    return parse


def instant(text: str) -> float:
    """A point in time in seconds, within the +-MAX_TIME a unit may span."""
    v = _float(text)
    if abs(v) > MAX_TIME:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a time within +-{MAX_TIME:g} s")
    return v


def count(lo: int, hi: int) -> Callable[[str], int]:
    """A whole number in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number from {lo} to {hi}")
        return v

    parse.__name__ = "count"
    return parse


@contextlib.contextmanager
def about(arg: str) -> Iterator[None]:
    """Prefix ``arg`` (the input file) to a model error that names no file."""
    try:
        yield
    except (FileFormatError, OutputError):
        raise
    except MienError as e:
        text = str(e)
        if text.startswith(f"{arg}:"):
            raise
        raise MienError(f"{arg}: {text}") from None
