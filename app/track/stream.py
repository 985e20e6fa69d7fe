"""The landmark worker as a stream: one process tracks the whole video (:func:`app.landmarks.worker.stream`)
and this reads its records as they arrive, so decoding and detection (there) overlap the solving (here).

The worker runs in the Python that has mediapipe (this one, or ``MIEN_LANDMARK_PYTHON``:
:func:`app.landmarks.detect.backend`). Its stderr goes to a temporary file, so a chatty detector cannot
fill a pipe and stall it; the last line of it explains a failure.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from app.landmarks.detect import ENV_PYTHON, INSTALL_HINT, WORKER, DetectorMissing, backend
from facecore.errors import MienError

F64 = NDArray[np.float64]
N_LANDMARKS = 478
RECORD_FLOATS = 3 + 3 * N_LANDMARKS


class VideoError(MienError):
    """A video (or image folder) that cannot be tracked: the message names the file and the reason."""


#: The longest live take (seconds): a recording, tracked when it ends, so it is held in memory then.
MAX_CAMERA_SECONDS = 600.0
CAMERA_TIMEOUT_S = 30.0  # beyond the take itself: opening the camera and writing the file


def camera_reason(index: int = 0) -> str | None:
    """None where camera ``index`` may exist, else why it cannot be used, in one line. On Linux a camera
    is a ``/dev/videoN`` device; elsewhere only opening it tells (:func:`record_camera`)."""
    if index < 0:
        return f"camera {index}: a camera number is 0 or more"
    if sys.platform.startswith("linux") and not os.path.exists(f"/dev/video{index}"):
        found = sorted(n for n in os.listdir("/dev") if n.startswith("video")) if os.path.isdir("/dev") else []
        where = f"this machine has {', '.join('/dev/' + n for n in found)}" if found else "this machine has none"
        return f"camera {index}: no such camera (no /dev/video{index}; {where})"
    return None


def record_camera(index: int, path: str | os.PathLike[str], seconds: float) -> dict[str, Any]:
    """Record ``seconds`` of camera ``index`` to the MP4 ``path`` in the landmark worker (which has OpenCV):
    {"frames", "fps", "width", "height"}. A missing or busy camera is a :class:`VideoError` (one line)."""
    reason = camera_reason(index)
    if reason is not None:
        raise VideoError(reason)
    return record_source(str(index), path, seconds, f"camera {index}")


def record_source(source: str, path: str | os.PathLike[str], seconds: float, name: str) -> dict[str, Any]:
    """:func:`record_camera` for any source OpenCV opens (a device number, or a video file standing in
    for a camera in the tests); ``name`` is what messages call it."""
    if not (0 < seconds <= MAX_CAMERA_SECONDS):
        raise VideoError(f"{name}: a take is more than 0 and at most {MAX_CAMERA_SECONDS:g} seconds, got {seconds:g}")
    where = backend()
    python = sys.executable if where == "in-process" else where
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    try:
        res = subprocess.run([python, str(WORKER), "--record", source, os.fspath(path), "--seconds", repr(seconds)],
                             capture_output=True, stdin=subprocess.DEVNULL, env=env,
                             timeout=2 * seconds + CAMERA_TIMEOUT_S)  # the take, a possible re-timing, start-up
    except subprocess.TimeoutExpired:
        raise VideoError(f"{name}: no picture within {2 * seconds + CAMERA_TIMEOUT_S:g} s") from None
    except OSError as e:
        raise DetectorMissing(f"{ENV_PYTHON}={python}: the landmark worker did not start ({e}); "
                              f"{INSTALL_HINT}") from None
    lines = [ln for ln in res.stdout.decode("utf-8", "replace").splitlines() if ln.strip()]
    try:
        head = json.loads(lines[-1]) if lines else None
    except ValueError:
        head = None
    if not isinstance(head, dict):
        err = [ln for ln in res.stderr.decode("utf-8", "replace").splitlines() if ln.strip()]
        if err and ("No module named 'cv2'" in err[-1] or "No module named 'mediapipe'" in err[-1]):
            raise DetectorMissing(f"{ENV_PYTHON} has no OpenCV; {INSTALL_HINT}")
        raise VideoError(f"{name}: the recorder stopped ({(err[-1][:200] if err else 'no output')})")
    if "error" in head:
        raise VideoError(f"{name}: {head['error']}")
    return head


@dataclass
class Frame:
    index: int  # frame number in the source
    time: float  # seconds from the source's start
    landmarks: F64 | None  # (478, 3) x, y normalised (y down), z relative depth; None: no face


class LandmarkStream:
    """``with LandmarkStream(path, fps=, start=, end=) as s:`` ``s.width``, ``s.height``, ``s.fps``, and
    iterating gives :class:`Frame` s in order."""

    def __init__(self, source: str | os.PathLike[str], *, fps: float | None = None, start: float = 0.0,
                 end: float | None = None) -> None:
        self.source = str(source)
        self.args = ["--stream", self.source, "--start", repr(float(start))]
        if fps:
            self.args += ["--fps", repr(float(fps))]
        if end is not None:
            self.args += ["--end", repr(float(end))]
        self.proc: subprocess.Popen[bytes] | None = None
        self.err: IO[bytes] | None = None
        self.header: dict[str, Any] = {}

    def __enter__(self) -> LandmarkStream:
        where = backend()
        python = sys.executable if where == "in-process" else where
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # the worker must not pick up this environment's numpy
        env.setdefault("GLOG_minloglevel", "2")
        env.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
        self.err = tempfile.TemporaryFile(prefix="mien-track-")
        try:
            self.proc = subprocess.Popen([python, str(WORKER), *self.args], stdout=subprocess.PIPE,
                                         stderr=self.err, stdin=subprocess.DEVNULL, env=env)
        except OSError as e:
            raise DetectorMissing(f"{ENV_PYTHON}={python}: the landmark worker did not start ({e}); "
                                  f"{INSTALL_HINT}") from None
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        try:
            head = json.loads(line.decode("utf-8", "replace")) if line else None
        except ValueError:
            head = None
        if not isinstance(head, dict):
            self._fail()
        assert isinstance(head, dict)
        if "error" in head:
            self.close()
            raise VideoError(f"{self.source}: {head['error']}")
        self.header = head
        return self

    @property
    def width(self) -> int:
        return int(self.header["width"])

    @property
    def height(self) -> int:
        return int(self.header["height"])

    @property
    def fps(self) -> float:
        return float(self.header["fps"])

    @property
    def source_fps(self) -> float:
        """The source's own frame rate (frame k is at k / this)."""
        return float(self.header.get("video_fps", self.header.get("fps", 0.0)))

    @property
    def frame_count(self) -> int:
        return int(self.header.get("frames", 0))

    def __iter__(self) -> Iterator[Frame]:
        assert self.proc is not None and self.proc.stdout is not None
        size = 4 * RECORD_FLOATS
        while True:
            buf = self.proc.stdout.read(size)
            if len(buf) < size:
                self._fail()
            rec = np.frombuffer(buf, dtype=np.float32)
            if rec[0] < 0:
                return
            lm = None if rec[2] < 0.5 else rec[3:].astype(np.float64).reshape(N_LANDMARKS, 3)
            # The time from the frame number in float64 (the record's float32 time rounds 1.15 to 1.1500001).
            k = int(rec[0])
            yield Frame(k, round(k / self.source_fps, 9) if self.source_fps > 0 else float(rec[1]), lm)

    def _stderr_tail(self) -> str:
        if self.err is None:
            return ""
        self.err.seek(0)
        lines = [ln for ln in self.err.read().decode("utf-8", "replace").splitlines() if ln.strip()]
        return lines[-1][:200] if lines else ""

    def _fail(self) -> None:
        assert self.proc is not None
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        tail = self._stderr_tail()
        self.close()
        if "No module named 'mediapipe'" in tail or "No module named 'cv2'" in tail:
            raise DetectorMissing(f"{ENV_PYTHON} has no mediapipe; {INSTALL_HINT}")
        raise VideoError(f"{self.source}: the landmark worker stopped ({tail or 'no output'})")

    def close(self) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            if self.proc.stdout is not None:
                self.proc.stdout.close()
            self.proc = None
        if self.err is not None:
            self.err.close()
            self.err = None

    def __exit__(self, *exc: object) -> None:
        self.close()
