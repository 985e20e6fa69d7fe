"""Loading GLSL from ``shaders/``: ``#include "file"`` expansion and the defines every shader gets.

Shaders are files, never Python strings (STYLE.md rule 6). Each stage file is plain GLSL without a
``#version`` line; :func:`load_source` prepends ``#version 330 core`` (the lowest version with everything
used: transform feedback, ``texelFetch``, integer attributes, fragment output locations, so it also runs on
macOS's 4.1; newer for the variants in :data:`VARIANT_VERSIONS`), the caller's ``#define`` variants and
``N_CONTROLS`` / ``CTRL_<NAME>`` from :mod:`facecore.controls`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

from facecore.bulges import MAX_BULGES, MAX_DRIVERS
from facecore.controls import INDEX, N_CONTROLS

from ..resources import shader_path

GLSL_VERSION = "#version 330 core"
#: Variants that need a newer GLSL: MIEN_FP64 (double-precision deformation) 4.0, MIEN_SSBO (the normal
#: pass reading storage buffers) 4.3.
VARIANT_VERSIONS: dict[str, int] = {"MIEN_FP64": 400, "MIEN_SSBO": 430}
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.MULTILINE)


def control_defines() -> dict[str, str]:
    """``N_CONTROLS`` and ``CTRL_JAW_OPEN`` etc.: each control's index in the face state."""
    out = {"N_CONTROLS": str(N_CONTROLS), "BULGE_DRIVERS": str(MAX_DRIVERS),
           "N_BULGE_TABLE": str(MAX_BULGES * MAX_DRIVERS)}
    out.update({f"CTRL_{name.upper()}": str(i) for name, i in INDEX.items()})
    return out


@lru_cache(maxsize=64)
def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def expand_includes(name: str, _seen: tuple[str, ...] = ()) -> str:
    """The text of ``shaders/<name>`` with every ``#include "other"`` replaced by that file, recursively."""
    if name in _seen:
        raise ValueError(f"shader include cycle: {' -> '.join((*_seen, name))}")
    text = _read(shader_path(name))

    def sub(m: re.Match[str]) -> str:
        return f"// begin {m.group(1)}\n{expand_includes(m.group(1), (*_seen, name))}\n// end {m.group(1)}"

    return _INCLUDE.sub(sub, text)


def load_source(name: str, defines: Mapping[str, object] | None = None) -> str:
    """Compilable GLSL for ``shaders/<name>``: version line, defines, then the expanded file."""
    version = max([330] + [v for k, v in VARIANT_VERSIONS.items() if defines and k in defines])
    lines = [f"#version {version} core"]
    for key, value in {**control_defines(), **(defines or {})}.items():
        lines.append(f"#define {key} {value}")
    lines.append("#line 1")
    return "\n".join(lines) + "\n" + expand_includes(name)


_DECL = re.compile(r"^\s*(uniform|in)\s+(\w+)\s+(\w+)\s*(\[[^\]]*\])?\s*;", re.MULTILINE)


def declared(name: str, kind: str) -> dict[str, str]:
    """``{name: type}`` of the ``uniform`` or ``in`` (vertex attribute) declarations in ``shaders/<name>``
    and its includes (comments stripped). Used by the tests that hold the packing to the shader."""
    text = re.sub(r"//[^\n]*", "", expand_includes(name))
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)
    return {m.group(3): m.group(2) + (m.group(4) or "") for m in _DECL.finditer(text) if m.group(1) == kind}
