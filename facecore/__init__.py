"""facecore: the Mien face model (Zhou, Zhao, Yang 2012) in pure numpy: controls, rig, deformation.

No GL, no GUI: the studio, the renderer and the CLI live in ``app`` and import this, never the reverse.
"""

from __future__ import annotations

from .controls import (
    CONTROLS,
    GROUPS,
    HI,
    INDEX,
    LO,
    MUSCLE_NAMES,
    N_CONTROLS,
    NAMES,
    SPAN,
    SPHINCTER_NAMES,
    ControlSpec,
    clamp,
    from_mapping,
    mirror,
    to_mapping,
    zeros,
)
from .deform import deform, deform_direct, linear_basis, muscle_field, sphincter_field, vertex_normals
from .errors import ControlError, FileFormatError, MienError
from .face import Face, load_face, save_face
from .rig import Rig, load_rig, save_rig
from .synthetic import synthetic_face

__version__ = "0.1.0"

__all__ = [
    "CONTROLS", "GROUPS", "HI", "INDEX", "LO", "MUSCLE_NAMES", "N_CONTROLS", "NAMES", "SPAN",
    "SPHINCTER_NAMES", "ControlError", "ControlSpec", "Face", "FileFormatError", "MienError", "Rig",
    "clamp", "deform", "deform_direct", "from_mapping", "linear_basis", "load_face", "load_rig", "mirror",
    "muscle_field", "save_face", "save_rig", "sphincter_field", "synthetic_face", "to_mapping",
    "vertex_normals", "zeros",
]

# Later layers (the built-in head, motion units, composition, solvers) are imported on first use, so
# ``import facecore`` stays fast and each layer lives in its own module: ``facecore.default_face`` is
# ``facecore.head.default_face``, ``facecore.load_unit`` is ``facecore.units.load_unit``, and so on.
_LAZY_MODULES = ("head", "motion", "units", "compose", "segment", "solve", "teach", "facs", "fap")


def __getattr__(name: str) -> object:
    import importlib

    for mod_name in _LAZY_MODULES:
        try:
            mod = importlib.import_module(f"{__name__}.{mod_name}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{mod_name}":
                raise
            continue
        if name in getattr(mod, "__all__", ()):
            return getattr(mod, name)
    raise AttributeError(f"module 'facecore' has no attribute {name!r}")
