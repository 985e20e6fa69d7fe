"""Where the studio keeps its files: the user's config folder (layout, recent files) and data folder
(autosave, the user's units).

XDG on Linux (``$XDG_CONFIG_HOME`` or ``~/.config``, ``$XDG_DATA_HOME`` or ``~/.local/share``), the usual
places on macOS and Windows. ``MIEN_CONFIG_DIR`` / ``MIEN_DATA_DIR`` override both, which is how tests and
the benchmark keep away from the real ones.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from pathlib import Path

from facecore.yamlio import atomic_write_text

APP = "mien"
RECENT_MAX = 10


def _base(env: str, xdg: str, fallback: str, mac: str, win_env: str) -> Path:
    override = os.environ.get(env)
    if override:
        return Path(override)
    if sys.platform == "darwin":
        return Path.home() / mac / APP
    if sys.platform.startswith("win"):
        return Path(os.environ.get(win_env, Path.home())) / APP
    return Path(os.environ.get(xdg) or Path.home() / fallback) / APP


def config_dir() -> Path:
    """The user's config folder for Mien (layout, recent files)."""
    return _base("MIEN_CONFIG_DIR", "XDG_CONFIG_HOME", ".config", "Library/Application Support", "APPDATA")


def data_dir() -> Path:
    """The user's data folder for Mien (autosave, saved units)."""
    return _base("MIEN_DATA_DIR", "XDG_DATA_HOME", ".local/share", "Library/Application Support",
                 "LOCALAPPDATA")


def units_dir() -> Path:
    """Where "save as unit" and ADD / MUL put the user's units."""
    return data_dir() / "units"


def autosave_path() -> Path:
    return data_dir() / "autosave.yaml"


def layout_path() -> Path:
    return config_dir() / "layout.ini"


def recent_path() -> Path:
    return config_dir() / "recent.json"


def load_recent() -> list[str]:
    """Recently opened or saved documents, newest first; a broken or missing list is an empty one."""
    try:
        data = json.loads(recent_path().read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if not isinstance(data, list):
        return []
    return [str(x) for x in data if isinstance(x, str)][:RECENT_MAX]


def add_recent(path: str | os.PathLike[str]) -> list[str]:
    """Put ``path`` first in the recent list (deduplicated, at most ``RECENT_MAX``) and save it."""
    p = str(Path(path).resolve())
    items = [p] + [x for x in load_recent() if x != p]
    items = items[:RECENT_MAX]
    # A read-only config folder must not stop the studio.
    with contextlib.suppress(OSError):
        atomic_write_text(recent_path(), json.dumps(items, indent=1) + "\n")
    return items
