"""Run MediaPipe Face Mesh on rendered views: in this process when ``import mediapipe`` works, otherwise in
the Python named by ``MIEN_LANDMARK_PYTHON`` (an environment that has ``mediapipe==0.10.21``), through
:mod:`app.landmarks.worker`.

mediapipe 0.10.21 is the last release that carries its models in the wheel (1.x downloads them at run
time); it pins numpy<2 and brings several hundred MB (TECH_NOTES "Face landmarks offline"), so it is an
optional extra (``pip install 'mien[landmarks]'``) or a separate environment, never a base dependency.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facecore.errors import MienError

F64 = NDArray[np.float64]

ENV_PYTHON = "MIEN_LANDMARK_PYTHON"
MEDIAPIPE = "mediapipe==0.10.21"
INSTALL_HINT = (f"no face landmark detector: install {MEDIAPIPE} into this environment "
                f"(pip install 'mien[landmarks]'), or into another Python and set {ENV_PYTHON} to it "
                f"(python3 -m venv ~/mp && ~/mp/bin/pip install {MEDIAPIPE}; export {ENV_PYTHON}=~/mp/bin/python), "
                f"or give the points with --landmarks")
WORKER = Path(__file__).resolve().parent / "worker.py"
WORKER_TIMEOUT_S = 300


class DetectorMissing(MienError):
    """Neither mediapipe here nor a usable ``MIEN_LANDMARK_PYTHON``: the message says how to get one."""


def backend() -> str:
    """"in-process" when mediapipe imports here, else the interpreter of ``MIEN_LANDMARK_PYTHON``; raises
    :class:`DetectorMissing` when there is neither."""
    try:
        import mediapipe  # noqa: F401
    except Exception:  # ImportError, or a broken install (numpy ABI): try the other environment
        pass
    else:
        return "in-process"
    py = os.environ.get(ENV_PYTHON, "").strip()
    if not py:
        raise DetectorMissing(f"{INSTALL_HINT}")
    py = os.path.expanduser(py)
    if not (os.path.isfile(py) and os.access(py, os.X_OK)):
        raise DetectorMissing(f"{ENV_PYTHON}={py}: not an executable Python; {INSTALL_HINT}")
    return py


def detect(images: list[NDArray[np.uint8]]) -> list[F64 | None]:
    """(H, W, 3) uint8 RGB images -> per image the 478 Face Mesh landmarks (478, 3) (x, y normalised, y
    down) or None where no face was found."""
    where = backend()
    if where == "in-process":
        from .worker import face_mesh

        res: list[Any] = face_mesh(images)
        return [None if r is None else np.asarray(r, dtype=np.float64) for r in res]
    return _detect_subprocess(where, images)


def _detect_subprocess(python: str, images: list[NDArray[np.uint8]]) -> list[F64 | None]:
    from PIL import Image

    with tempfile.TemporaryDirectory(prefix="mien-landmarks-") as tmp:
        paths = []
        for i, img in enumerate(images):
            p = os.path.join(tmp, f"view{i}.png")
            Image.fromarray(img).save(p)
            paths.append(p)
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # the worker must not pick up this environment's numpy
        env.setdefault("GLOG_minloglevel", "2")
        env.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
        try:
            proc = subprocess.run([python, str(WORKER), *paths], capture_output=True, text=True, env=env,
                                  timeout=WORKER_TIMEOUT_S, check=False)
        except (OSError, subprocess.TimeoutExpired) as e:
            raise DetectorMissing(f"{ENV_PYTHON}={python}: the landmark worker did not run ({e}); "
                                  f"{INSTALL_HINT}") from None
    doc: Any = None
    for line in reversed(proc.stdout.strip().splitlines()):
        try:
            doc = json.loads(line)
            break
        except ValueError:
            continue
    if proc.returncode != 0 or not isinstance(doc, dict) or "faces" not in doc:
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1][:200]
        if "No module named 'mediapipe'" in proc.stderr or "No module named 'cv2'" in proc.stderr:
            raise DetectorMissing(f"{ENV_PYTHON}={python} has no mediapipe; {INSTALL_HINT}")
        raise DetectorMissing(f"{ENV_PYTHON}={python}: the landmark worker failed ({last})")
    out: list[F64 | None] = []
    for r in doc["faces"]:
        out.append(None if r is None else np.asarray(r, dtype=np.float64))
    return out
