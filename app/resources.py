"""Where the top-level data folders (``shaders/``, ``presets/``) are at run time.

In an installed wheel they ride inside the package as ``app/_data/<name>`` (see pyproject's
force-include); in a clone or an editable install they are the repository's top-level folders.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """The folder ``name`` ("shaders" or "presets"); raises FileNotFoundError naming both places tried."""
    for cand in (_HERE / "_data" / name, _HERE.parent / name):
        if cand.is_dir():
            return cand
    raise FileNotFoundError(f"mien: data folder {name!r} not found in {_HERE / '_data'} or {_HERE.parent}")


def shader_path(filename: str) -> Path:
    return data_dir("shaders") / filename


def presets_dir() -> Path:
    return data_dir("presets")
