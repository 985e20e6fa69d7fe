"""What both solvers share: the error, the result (:class:`Solution`), the length scale residuals are
quoted in (the mouth width), and the split of the 39 controls into linear and rigid ones."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from ..controls import N_CONTROLS
from ..deform import LINEAR_INDEX
from ..errors import MienError

if TYPE_CHECKING:
    from ..face import Face

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
Method = Literal["lsq", "paper"]
Mode = Literal["position", "displacement"]

__all__ = ["F64", "I64", "METHODS", "RIGID_INDEX", "Method", "Mode", "Solution", "SolveError", "mouth_width",
           "numeric"]

METHODS: tuple[str, ...] = ("lsq", "paper")

# The 13 controls that are not muscle/sphincter contractions: the rigid parts, linearised by the solver.
RIGID_INDEX: I64 = np.array(sorted(set(range(N_CONTROLS)) - set(LINEAR_INDEX.tolist())), dtype=np.int64)


class SolveError(MienError, ValueError):
    """Bad solver input a user can cause: an unknown feature point, a target that is not three numbers."""


@dataclass
class Solution:
    """What a solve found.

    Attributes
    ----------
    state : (39,) float64, the solved face state, every control inside its range
    ids : the feature points that had targets, in the order of the arrays below
    targets : (k, 3) the target positions (metres)
    reached : (k, 3) where the solved state puts those points
    residual : (k,) ``|reached - targets|`` in metres: 0 where a target was reached
    method : "lsq" or "paper"
    iterations : Gauss-Newton steps (lsq) or passes (paper)
    mouth_width : the face's mouth width (8.3 to 8.4 at rest), the scale residuals are quoted against
    controls : for a drag (lsq), the controls it let move (its active set); empty otherwise
    """

    state: F64
    ids: tuple[str, ...]
    targets: F64
    reached: F64
    residual: F64
    method: str
    iterations: int
    mouth_width: float
    controls: tuple[str, ...] = ()

    @property
    def worst(self) -> float:
        """The largest residual (metres), 0 without targets."""
        return float(self.residual.max()) if self.residual.size else 0.0

    @property
    def worst_id(self) -> str | None:
        return self.ids[int(np.argmax(self.residual))] if self.residual.size else None

    @property
    def relative(self) -> F64:
        """(k,) residuals as fractions of the mouth width."""
        out: F64 = self.residual / self.mouth_width
        return out

    def residual_map(self) -> dict[str, float]:
        """``{fdp: residual in metres}``."""
        return {k: float(v) for k, v in zip(self.ids, self.residual, strict=True)}


def numeric(value: object) -> bool:
    try:
        np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return True


def mouth_width(face: Face) -> float:
    """8.3 to 8.4 at rest, else the rig's mouth width, else a quarter of the face height."""
    lm = face.landmarks
    if "8.3" in lm and "8.4" in lm:
        d = float(np.linalg.norm(face.rest[lm["8.3"]] - face.rest[lm["8.4"]]))
        if d > 0:
            return d
    if face.rig.jaw is not None and face.rig.jaw.mouth_width > 0:
        return float(face.rig.jaw.mouth_width)
    return max(face.height / 4.0, 1e-6)
