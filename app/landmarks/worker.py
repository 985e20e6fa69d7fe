"""MediaPipe Face Mesh on images: in-process, or as a script run by another Python that has mediapipe.

Run as ``PYTHON worker.py IMAGE.png ...`` it prints one JSON object, ``{"faces": [LANDMARKS or null, ...]}``,
one entry per image: 478 ``[x, y, z]`` (x, y normalised to the image, x right, y down; z MediaPipe's
relative depth) or null where no face was found. It imports only numpy, mediapipe and OpenCV (which
mediapipe brings), never Mien, so it runs in an environment that has nothing else (``MIEN_LANDMARK_PYTHON``,
see :mod:`app.landmarks.detect`): mediapipe 0.10.21 pins numpy<2, which Mien's own environment need not.
"""

from __future__ import annotations

import json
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


def main(argv: list[str]) -> int:
    import cv2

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
