"""The built-in head, built once and cached: in this process, and on disk in the user's cache folder.

The disk cache is one ``.npz`` keyed by ``GENERATOR_VERSION`` and a hash of the generator's own source
files (design numbers, primitives, meshing, parts, landmarks, the rig template and the face/rig model), so
any change to how the head is made makes a new key and the old file is simply not used again. It is written
atomically (temporary file + rename); a file that cannot be read back for any reason is rebuilt silently.

Where: ``$MIEN_CACHE_DIR`` if set, else the platform's user cache folder (``$XDG_CACHE_HOME/mien`` or
``~/.cache/mien`` on Linux, ``~/Library/Caches/mien`` on macOS, ``%LOCALAPPDATA%\\mien\\cache`` on Windows).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import sys
import threading
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..face import PARTS, Face
from ..rig import rig_from_doc, rig_to_doc

GENERATOR_VERSION = 3  # 3: the skull, hair cap and eyelashes (issue 13 item 3)

# Modules whose source decides what the head looks like and how it is rigged (every module of the rig
# template package, whatever its files are).
_TEMPLATE = tuple(f"template/{p.name}"
                  for p in sorted((Path(__file__).resolve().parent.parent / "template").glob("*.py")))
_SOURCES = ("head/design.py", "head/sdf.py", "head/meshing.py", "head/generate.py", "head/scalp.py", "head/parts.py",
            "head/landmarks.py", "head/build.py", *_TEMPLATE, "rig.py", "face.py", "deform.py",
            "controls.py", "polar.py")  # control names end up in the cached rig

_lock = threading.Lock()
_face: Face | None = None
_mirror: NDArray[np.int64] | None = None


def cache_dir() -> Path:
    """The folder the disk cache lives in (not created here)."""
    env = os.environ.get("MIEN_CACHE_DIR")
    if env:
        return Path(env)
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
        return base / "mien" / "cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "mien"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "mien"


def cache_key() -> str:
    """Generator version + a hash of the generator's sources and the part names."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256(f"v{GENERATOR_VERSION}|{','.join(PARTS)}".encode())
    for rel in _SOURCES:
        h.update((root / rel).read_bytes())
    return f"v{GENERATOR_VERSION}-{h.hexdigest()[:16]}"


def cache_path() -> Path:
    return cache_dir() / f"head-{cache_key()}.npz"


def _save(face: Face, mirror: NDArray[np.int64], path: Path) -> None:
    from ..yamlio import atomic_write_bytes

    assert face.labels is not None
    ids = sorted(face.landmarks)
    buf = io.BytesIO()
    np.savez(buf, rest=face.rest, faces=face.faces, labels=face.labels, mirror=mirror,
             landmark_ids=np.array(ids), landmark_vertices=np.array([face.landmarks[k] for k in ids]),
             parts=np.array(PARTS), rig=np.array(json.dumps(rig_to_doc(face.rig))), name=np.array(face.name))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue())


def _load(path: Path) -> tuple[Face, NDArray[np.int64]]:
    with np.load(path, allow_pickle=False) as z:
        if tuple(str(p) for p in z["parts"]) != PARTS:
            raise ValueError("part names changed")
        rig = rig_from_doc(json.loads(str(z["rig"])), path)
        lm = {str(k): int(v) for k, v in zip(z["landmark_ids"], z["landmark_vertices"], strict=True)}
        face = Face(z["rest"], z["faces"], rig, lm, z["labels"], str(z["name"]))
        mirror = np.asarray(z["mirror"], dtype=np.int64)
    if mirror.shape != (face.n_vertices,):
        raise ValueError("mirror map has the wrong length")
    return face, mirror


def load_or_build() -> tuple[Face, NDArray[np.int64]]:
    """The built-in head and its mirror map, from memory, from the disk cache or freshly built."""
    global _face, _mirror
    with _lock:
        if _face is not None and _mirror is not None:
            return _face, _mirror
        path = cache_path()
        got: tuple[Face, NDArray[np.int64]] | None = None
        if path.is_file():
            try:
                got = _load(path)
            except Exception:  # a corrupt or foreign file: rebuild it, quietly (the cache is disposable)
                got = None
        if got is None:
            from .build import build_head

            got = build_head()
            # A read-only cache folder must not stop the program: it just builds again next time.
            with contextlib.suppress(OSError):
                _save(got[0], got[1], path)
        _face, _mirror = got
        return got


def clear_memory() -> None:
    """Forget the in-process copy (tests use it to exercise the disk cache)."""
    global _face, _mirror
    with _lock:
        _face = None
        _mirror = None
