"""facecore: the Mien face model (Zhou, Zhao, Yang 2012) in pure numpy: controls, rig, deformation.

No GL, no GUI: the studio, the renderer and the CLI live in ``app`` and import this, never the reverse.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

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
from .kinematics import Chain, rigid_chain
from .rig import Rig, load_rig, save_rig
from .synthetic import synthetic_face

__version__ = "0.1.0"

__all__ = [
    "CONTROLS", "Chain", "GROUPS", "HI", "INDEX", "LO", "MUSCLE_NAMES", "N_CONTROLS", "NAMES", "SPAN",
    "SPHINCTER_NAMES", "ControlError", "ControlSpec", "Face", "FileFormatError", "MienError", "Rig",
    "clamp", "deform", "deform_direct", "from_mapping", "linear_basis", "load_face", "load_rig", "mirror",
    "muscle_field", "rigid_chain", "save_face", "save_rig", "sphincter_field", "synthetic_face", "to_mapping",
    "vertex_normals", "zeros",
]

# Later layers (the built-in head, motion units, composition, segmentation, the solvers, teach, FACS and FAP)
# load on first use, so ``import facecore`` stays fast (no scipy.optimize, no head cache until needed).
# The table below says where each name lives, explicitly; the TYPE_CHECKING imports let mypy see them.
LAZY: dict[str, tuple[str, ...]] = {
    "head": ("build_default_face", "default_face", "default_mirror_map",),
    "motion": ("DEFAULT_EPSILON", "DEFAULT_FPS", "DEFAULT_SIGMA1", "DEFAULT_SIGMA2", "EPSILON_RANGE",
        "INTERPOLATIONS", "MAX_SAMPLES", "MAX_TIME", "Motion", "MuscleProfile", "SIGMA_RANGE", "interpolate",
        "muscle_ease", "relax_ease", "simplify", "uniform_times", "velocity_profile",),
    "units": ("POSE_HOLD", "POSE_RAMP", "UNIT_SCHEMA", "Unit", "UnitWarning", "load_unit", "pose_unit",
        "read_unit", "save_unit", "unit_from_doc", "unit_to_doc",),
    "compose": ("Clip", "DEFAULT_TRANSITION", "Timeline", "add", "concat", "mul", "same_times", "seq",),
    "segment": ("DEFAULT_MIN_REST", "DEFAULT_THRESHOLD", "find_rests", "rest_steps", "segment", "segment_motion",
        "split_points",),
    "solve": ("METHODS", "Method", "Mode", "RIGID_INDEX", "Solution", "SolveError", "Solver", "box_qp",
        "solve_points", "solver_for",),
    "teach": ("FDP_IDS", "KeyReport", "TEACH_SCHEMA", "TeachKey", "TeachResult", "TeachSpec", "load_teach",
        "save_teach", "spec_from_states", "teach_face", "teach_file", "teach_from_doc", "teach_motion",
        "teach_to_doc",),
    "facs": ("ACTION_UNITS", "ActionUnit", "DEFAULT_INTENSITY", "EMOTIONS", "INTENSITIES", "au_state",
        "facs_state", "facs_unit", "parse_facs",),
    "fap": ("AU_RAD", "DEFAULT_FAP_FPS", "FAPS", "FAP_BY_NAME", "FapImport", "FapMapping", "FapSpec", "FapStream",
        "Fapu", "N_FAPS", "fap_source", "fap_to_unit", "fapu", "format_fap", "parse_fap", "read_fap",
        "unit_to_fap", "write_fap",),
}
_WHERE = {name: module for module, names in LAZY.items() for name in names}

if TYPE_CHECKING:
    from .compose import DEFAULT_TRANSITION as DEFAULT_TRANSITION
    from .compose import Clip as Clip
    from .compose import Timeline as Timeline
    from .compose import add as add
    from .compose import concat as concat
    from .compose import mul as mul
    from .compose import same_times as same_times
    from .compose import seq as seq
    from .facs import ACTION_UNITS as ACTION_UNITS
    from .facs import DEFAULT_INTENSITY as DEFAULT_INTENSITY
    from .facs import EMOTIONS as EMOTIONS
    from .facs import INTENSITIES as INTENSITIES
    from .facs import ActionUnit as ActionUnit
    from .facs import au_state as au_state
    from .facs import facs_state as facs_state
    from .facs import facs_unit as facs_unit
    from .facs import parse_facs as parse_facs
    from .fap import AU_RAD as AU_RAD
    from .fap import DEFAULT_FAP_FPS as DEFAULT_FAP_FPS
    from .fap import FAP_BY_NAME as FAP_BY_NAME
    from .fap import FAPS as FAPS
    from .fap import N_FAPS as N_FAPS
    from .fap import FapImport as FapImport
    from .fap import FapMapping as FapMapping
    from .fap import FapSpec as FapSpec
    from .fap import FapStream as FapStream
    from .fap import Fapu as Fapu
    from .fap import fap_source as fap_source
    from .fap import fap_to_unit as fap_to_unit
    from .fap import fapu as fapu
    from .fap import format_fap as format_fap
    from .fap import parse_fap as parse_fap
    from .fap import read_fap as read_fap
    from .fap import unit_to_fap as unit_to_fap
    from .fap import write_fap as write_fap
    from .head import build_default_face as build_default_face
    from .head import default_face as default_face
    from .head import default_mirror_map as default_mirror_map
    from .motion import DEFAULT_EPSILON as DEFAULT_EPSILON
    from .motion import DEFAULT_FPS as DEFAULT_FPS
    from .motion import DEFAULT_SIGMA1 as DEFAULT_SIGMA1
    from .motion import DEFAULT_SIGMA2 as DEFAULT_SIGMA2
    from .motion import EPSILON_RANGE as EPSILON_RANGE
    from .motion import INTERPOLATIONS as INTERPOLATIONS
    from .motion import MAX_SAMPLES as MAX_SAMPLES
    from .motion import MAX_TIME as MAX_TIME
    from .motion import SIGMA_RANGE as SIGMA_RANGE
    from .motion import Motion as Motion
    from .motion import MuscleProfile as MuscleProfile
    from .motion import interpolate as interpolate
    from .motion import muscle_ease as muscle_ease
    from .motion import relax_ease as relax_ease
    from .motion import simplify as simplify
    from .motion import uniform_times as uniform_times
    from .motion import velocity_profile as velocity_profile
    from .segment import DEFAULT_MIN_REST as DEFAULT_MIN_REST
    from .segment import DEFAULT_THRESHOLD as DEFAULT_THRESHOLD
    from .segment import find_rests as find_rests
    from .segment import rest_steps as rest_steps
    from .segment import segment as segment
    from .segment import segment_motion as segment_motion
    from .segment import split_points as split_points
    from .solve import METHODS as METHODS
    from .solve import RIGID_INDEX as RIGID_INDEX
    from .solve import Method as Method
    from .solve import Mode as Mode
    from .solve import Solution as Solution
    from .solve import SolveError as SolveError
    from .solve import Solver as Solver
    from .solve import box_qp as box_qp
    from .solve import solve_points as solve_points
    from .solve import solver_for as solver_for
    from .teach import FDP_IDS as FDP_IDS
    from .teach import TEACH_SCHEMA as TEACH_SCHEMA
    from .teach import KeyReport as KeyReport
    from .teach import TeachKey as TeachKey
    from .teach import TeachResult as TeachResult
    from .teach import TeachSpec as TeachSpec
    from .teach import load_teach as load_teach
    from .teach import save_teach as save_teach
    from .teach import spec_from_states as spec_from_states
    from .teach import teach_face as teach_face
    from .teach import teach_file as teach_file
    from .teach import teach_from_doc as teach_from_doc
    from .teach import teach_motion as teach_motion
    from .teach import teach_to_doc as teach_to_doc
    from .units import POSE_HOLD as POSE_HOLD
    from .units import POSE_RAMP as POSE_RAMP
    from .units import UNIT_SCHEMA as UNIT_SCHEMA
    from .units import Unit as Unit
    from .units import UnitWarning as UnitWarning
    from .units import load_unit as load_unit
    from .units import pose_unit as pose_unit
    from .units import read_unit as read_unit
    from .units import save_unit as save_unit
    from .units import unit_from_doc as unit_from_doc
    from .units import unit_to_doc as unit_to_doc


def __getattr__(name: str) -> object:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'facecore' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
