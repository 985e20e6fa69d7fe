"""MediaPipe Face Mesh on images: in-process, or as a script run by another Python that has mediapipe.

Run as ``PYTHON worker.py IMAGE.png ...`` it prints one JSON object, ``{"faces": [LANDMARKS or null, ...]}``,
one entry per image: 478 ``[x, y, z]`` (x, y normalised to the image, x right, y down; z MediaPipe's
relative depth) or null where no face was found.

Run as ``PYTHON worker.py --record CAMERA OUT.mp4 --seconds S`` it records S seconds of camera number
CAMERA (OpenCV's ``VideoCapture``) to OUT.mp4 and prints one JSON line (:func:`record`): live capture
is a recording tracked like any video.

Run as ``PYTHON worker.py --stream SOURCE [--fps N] [--start S] [--end S]`` (SOURCE a video file or a folder
of images) it tracks one face through the frames in one long-lived Face Mesh (``static_image_mode=False``:
after the first frame it follows the face instead of detecting it anew, several times faster) and streams
binary records to stdout as it goes (see :func:`stream`), so the caller solves while this decodes.

It imports only numpy, mediapipe and OpenCV (which mediapipe brings), never Mien, so it runs in an
environment that has nothing else (``MIEN_LANDMARK_PYTHON``, see :mod:`app.landmarks.detect`): mediapipe
0.10.21 pins numpy<2, which Mien's own environment need not.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any

import numpy as np

#: Face Mesh with refined eyes and lips: 468 mesh points and 10 iris points (centres 468 and 473).
N_LANDMARKS = 478


def face_mesh(images: list[Any]) -> list[Any]:
    """(H, W, 3) uint8 RGB images -> for each, a (478, 3) float64 array or None (no face)."""
    import mediapipe as mp

    out: list[Any] = []
    with mp.solutions.face_mesh.FaceMesh(static_image_mode=True, max_num_faces=1, refine_landmarks=True,
                                         min_detection_confidence=0.3) as fm:
        for img in images:
            res = fm.process(np.ascontiguousarray(img, dtype=np.uint8))
            faces = res.multi_face_landmarks
            if not faces:
                out.append(None)
                continue
            lm = faces[0].landmark
            out.append(np.array([[p.x, p.y, p.z] for p in lm], dtype=np.float64))
    return out


#: One streamed record: frame index, time (s), 1 if a face was found else 0, then 478 x (x, y, z) (NaN
#: without a face); float32. The header before the records is one JSON line; a record with index -1 ends.
RECORD_FLOATS = 3 + 3 * N_LANDMARKS
#: Extra passes over the first frame (measured on a still render: the landmarks move 0.9 px on the second
#: pass, 0.2 px on the fifth, then about 0.1 px a pass, the tracker's own jitter).
PRIME_PASSES = 5
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def _frames(source: str, fps: float | None, start: float, end: float | None) -> tuple[dict[str, Any], Any]:
    """(header, iterator of (index, time, RGB image)) for a video file or a folder of images."""
    import os

    import cv2

    if os.path.isdir(source):
        files = sorted(f for f in os.listdir(source) if f.lower().endswith(IMAGE_SUFFIXES))
        if not files:
            return {"error": f"no images ({', '.join(IMAGE_SUFFIXES)}) in the folder"}, iter(())
        rate = float(fps or 25.0)
        first = cv2.imread(os.path.join(source, files[0]), cv2.IMREAD_COLOR)
        if first is None:
            return {"error": f"cannot read image {files[0]}"}, iter(())

        def images() -> Any:
            for k, name in enumerate(files):
                t = k / rate
                if t < start - 1e-9 or (end is not None and t > end + 1e-9):
                    continue
                bgr = cv2.imread(os.path.join(source, name), cv2.IMREAD_COLOR)
                if bgr is None:
                    continue
                yield k, t, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

        head = {"width": int(first.shape[1]), "height": int(first.shape[0]), "fps": rate, "frames": len(files)}
        return head, images()
    cap = cv2.VideoCapture(source)
    if not cap.isOpened():
        return {"error": "not a video OpenCV can read"}, iter(())
    rate_in = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
    if not (rate_in > 0 and rate_in < 1000):
        rate_in = 25.0
    ok, bgr = cap.read()
    if not ok or bgr is None:
        cap.release()
        return {"error": "the video has no frames that can be decoded"}, iter(())
    step = 1.0 / fps if fps else 0.0

    def video() -> Any:
        k, frame, next_t = 0, bgr, start
        try:
            while frame is not None:
                t = k / rate_in
                if end is not None and t > end + 1e-9:
                    break
                if t >= next_t - 0.25 / rate_in:
                    next_t = (next_t + step) if step else t
                    yield k, t, cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
                k += 1
                ok, frame = cap.read()
                if not ok:
                    frame = None
        finally:
            cap.release()

    head = {"width": int(bgr.shape[1]), "height": int(bgr.shape[0]), "fps": float(fps or rate_in),
            "video_fps": rate_in, "frames": int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)}
    return head, video()


def stream(source: str, fps: float | None = None, start: float = 0.0, end: float | None = None) -> int:
    """Track ``source`` and write the header line and the records to the original stdout, which this
    takes over (anything else that prints goes to stderr instead, so it cannot corrupt the records)."""
    import os

    out = os.fdopen(os.dup(1), "wb", buffering=0)
    os.dup2(2, 1)
    head, frames = _frames(source, fps, start, end)
    out.write((json.dumps(head) + "\n").encode())
    if "error" in head:
        return 2
    import mediapipe as mp

    rec = np.empty(RECORD_FLOATS, dtype=np.float32)
    with mp.solutions.face_mesh.FaceMesh(static_image_mode=False, max_num_faces=1, refine_landmarks=True,
                                         min_detection_confidence=0.3, min_tracking_confidence=0.3) as fm:
        first = True
        for k, t, rgb in frames:
            res = fm.process(rgb)
            if first:
                # The first frame is found by the detector, the next ones tracked from the last landmarks,
                # and the two differ by a few pixels, settling over several frames: the first frame is
                # tracked a few more times from its own landmarks, so a still face starts still.
                for _ in range(PRIME_PASSES):
                    res = fm.process(rgb)
                first = False
            rec[0], rec[1] = k, t
            faces = res.multi_face_landmarks
            if faces:
                rec[2] = 1.0
                rec[3:] = np.array([[p.x, p.y, p.z] for p in faces[0].landmark], dtype=np.float32).ravel()
            else:
                rec[2] = 0.0
                rec[3:] = np.nan
            out.write(rec.tobytes())
    rec[:] = 0.0
    rec[0] = -1.0
    out.write(rec.tobytes())
    out.close()
    return 0


#: A camera that reports no frame rate (or a silly one) is taken to run at this.
CAMERA_FPS = 30.0


def record(source: str, out_path: str, seconds: float) -> int:
    """Record ``seconds`` of camera ``source`` (a device number; a video file stands in for one in the
    tests) to the MP4 ``out_path``, then print one JSON line, ``{"frames", "fps", "width", "height"}``, or
    ``{"error": REASON}`` (exit 2). A camera is recorded for ``seconds`` of wall time and the file gets the
    rate it really delivered (a webcam that reports 30 fps may give 15 in low light: counting frames at
    the reported rate would make a short take that plays too fast); a video file standing in for one is
    read frame by frame at its own rate."""
    import time

    import cv2

    dev: int | str = int(source) if source.isdigit() else source
    cap = cv2.VideoCapture(dev)
    if not cap.isOpened():
        print(json.dumps({"error": "the camera cannot be opened (in use by another program, or no access)"}))
        return 2
    try:
        rate = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not (0 < rate < 1000):
            rate = CAMERA_FPS
        ok, bgr = cap.read()
        if not ok or bgr is None:
            print(json.dumps({"error": "the camera opened but gave no picture"}))
            return 2
        h, w = bgr.shape[:2]
        writer = cv2.VideoWriter(out_path, cv2.VideoWriter_fourcc(*"mp4v"), rate, (w, h))
        if not writer.isOpened():
            print(json.dumps({"error": f"cannot write {out_path}"}))
            return 2
        live = isinstance(dev, int)
        n, want = 0, max(1, int(round(seconds * rate)))
        t0 = time.monotonic()
        try:
            while bgr is not None and (time.monotonic() - t0 < seconds if live else n < want):
                writer.write(bgr)
                n += 1
                ok, bgr = cap.read()
                if not ok:
                    bgr = None
        finally:
            writer.release()
        if live and n > 1:
            real = n / max(time.monotonic() - t0, 1e-3)
            if abs(real - rate) > 0.05 * rate:  # the camera's own rate was wrong: give the file the real one
                _retime(out_path, real, (w, h))
                rate = real
    finally:
        cap.release()
    print(json.dumps({"frames": n, "fps": rate, "width": int(w), "height": int(h)}))
    return 0


def _retime(path: str, fps: float, size: tuple[int, int]) -> None:
    """Rewrite the MP4 ``path`` at ``fps`` (same frames), through a file beside it and an atomic rename."""
    import cv2

    tmp = path + ".retime.mp4"
    src = cv2.VideoCapture(path)
    dst = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    try:
        ok, frame = src.read()
        while ok:
            dst.write(frame)
            ok, frame = src.read()
    finally:
        src.release()
        dst.release()
    os.replace(tmp, path)


def main(argv: list[str]) -> int:
    import cv2

    if argv and argv[0] == "--record":
        import argparse

        p = argparse.ArgumentParser(prog="worker.py --record")
        p.add_argument("source")
        p.add_argument("out")
        p.add_argument("--seconds", type=float, default=10.0)
        a = p.parse_args(argv[1:])
        return record(a.source, a.out, a.seconds)
    if argv and argv[0] == "--stream":
        import argparse

        p = argparse.ArgumentParser(prog="worker.py --stream")
        p.add_argument("source")
        p.add_argument("--fps", type=float, default=None)
        p.add_argument("--start", type=float, default=0.0)
        p.add_argument("--end", type=float, default=None)
        a = p.parse_args(argv[1:])
        return stream(a.source, a.fps, a.start, a.end)

    images = []
    for path in argv:
        bgr = cv2.imread(path, cv2.IMREAD_COLOR)
        if bgr is None:
            print(json.dumps({"error": f"cannot read {path}"}))
            return 2
        images.append(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    res = face_mesh(images)
    print(json.dumps({"faces": [None if r is None else np.round(r, 6).tolist() for r in res]}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
