"""What a solution of any problem of the layer must satisfy to be returned."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

__all__ = ["Tolerance", "ToleranceTypeError"]


class ToleranceTypeError(TypeError, ValueError):
    """A field of :class:`Tolerance` that is not a real number (a TypeError that is also a ValueError)."""


@dataclass(frozen=True)
class Tolerance:
    """What a solution must satisfy to be returned.

    Parameters
    ----------
    ipopt : float
        IPOPT's ``tol`` (its overall convergence tolerance).
    constraints : float
        Largest admissible absolute violation of any collocation or boundary
        condition at the solver's solution.
    residual : float
        Largest admissible scaled residual of the ODEs on the fine check grid
        (:meth:`~atl_ocp.ocp.transcription.Transcription.certify`).
    """

    ipopt: float = 1e-10
    constraints: float = 1e-9
    residual: float = 1e-4

    def __post_init__(self) -> None:
        for name in ("ipopt", "constraints", "residual"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ToleranceTypeError(f"Tolerance.{name} must be a real number, got {type(v).__name__} {v!r:.60}")
            try:
                v = float(v)
            except OverflowError:
                raise ValueError(f"Tolerance.{name} is too large for a float") from None
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"Tolerance.{name} must be a finite number > 0, got {v!r}")
            if name == "ipopt" and v < 1e-16:
                raise ValueError(f"Tolerance.ipopt must be at least 1e-16 (IPOPT's tol), got {v!r}")
