"""What the figures draw of the solver's results, as small objects that import no solver (nor matplotlib).

:mod:`atl_ocp.plotting.worker` draws a command's figure in a second process
from a pickle of its data; these views pickle and unpickle with NumPy alone,
so that process need not import CasADi and the solver's modules.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["CurveView", "FoldCurveView"]


@dataclass(frozen=True)
class CurveView:
    """What the state-space figure draws of a :class:`~atl_ocp.solving.loop.curves.LimitCurve`.

    A curve and its view draw the same figure; the view pickles without the
    solver's modules (for :mod:`atl_ocp.plotting.worker`).

    Parameters
    ----------
    tau : float
        Thickness t/L.
    criterion : str
        Adhesion criterion of ``gamma``.
    delta, gamma : ndarray
        The points.
    fold : ndarray of bool
        Which points are folds.
    """

    tau: float
    criterion: str
    delta: np.ndarray = field(repr=False)
    gamma: np.ndarray = field(repr=False)
    fold: np.ndarray = field(repr=False)

    @classmethod
    def of(cls, curve) -> CurveView:
        """The view of ``curve`` (a LimitCurve or anything with these attributes)."""
        return cls(float(curve.tau), str(curve.criterion), np.asarray(curve.delta, dtype=float),
                   np.asarray(curve.gamma, dtype=float), np.asarray(curve.fold, dtype=bool))


@dataclass(frozen=True)
class FoldCurveView:
    """What the state-space figure draws of a :class:`~atl_ocp.solving.loop.folds.LoopFoldCurve` (see :class:`CurveView`).

    Parameters
    ----------
    delta, tau, gamma : ndarray
        The fold points.
    turning_tau : tuple of float
        Thicknesses of the cusps.
    """

    delta: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)
    gamma: np.ndarray = field(repr=False)
    turning_tau: tuple = ()

    @classmethod
    def of(cls, fold_curve) -> FoldCurveView:
        """The view of ``fold_curve``."""
        return cls(np.asarray(fold_curve.delta, dtype=float), np.asarray(fold_curve.tau, dtype=float),
                   np.asarray(fold_curve.gamma, dtype=float), tuple(float(t) for t in fold_curve.turning_tau))
