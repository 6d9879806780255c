"""Newton's stopping rules and what its two iterations return (:mod:`atl_ocp.ocp.newton`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NewtonOptions", "NewtonResult", "CertifiedResult"]


@dataclass(frozen=True)
class NewtonOptions:
    """Stopping rules of the Newton corrector.

    Parameters
    ----------
    tol : float
        Converged when the largest absolute condition violation ``max |g|`` is
        at most ``tol``. The round-off floor of ``g`` is about 1e-11 (forces
        reach O(10^3)); the default equals IPOPT's tolerance in
        :class:`~atl_ocp.ocp.tolerance.Tolerance`.
    max_iter : int
        Largest number of Newton steps.
    max_growth : float
        The iteration is abandoned as diverging when ``max |g|`` grows by more
        than this factor in one step (after the first step).
    chord_rate : float
        In :meth:`NewtonCorrector.solve`, a factorisation is kept for the
        next step only while each step cuts ``max |g|`` by at least this
        factor.
    reuse_lu : bool
        :meth:`NewtonCorrector.solve` first steps with the LU kept from its
        last solve (a neighbouring point of a continuation); a step with it
        that neither cuts ``max |g|`` ``chord_rate``-fold nor meets ``tol``
        is undone and the Jacobian factorised at the iterate. The stopping rule is the same;
        only the iterates differ (to within the tolerance).
    """

    tol: float = 1e-10
    max_iter: int = 12
    max_growth: float = 2.0
    chord_rate: float = 0.1
    reuse_lu: bool = False


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of one Newton solve.

    Parameters
    ----------
    w : ndarray
        Last iterate.
    converged : bool
        Whether ``max |g| <= tol`` was reached.
    iterations : int
        Newton steps taken.
    violation : float
        ``max |g|`` at ``w``.
    reason : str
        Why the iteration stopped.
    elapsed : float
        Wall time in seconds.
    factorisations : int
        LU factorisations done (0: every step reused a kept LU).
    """

    w: np.ndarray
    converged: bool
    iterations: int
    violation: float
    reason: str
    elapsed: float
    factorisations: int = 0


@dataclass(frozen=True)
class CertifiedResult:
    """Outcome of :meth:`NewtonCorrector.solve_certified`.

    Parameters
    ----------
    w : ndarray
        Last iterate.
    tangent : ndarray or None
        ``dw/dp_k`` at the iterate before the last one (from the
        factorisation of the last step; a predictor for the next point);
        None when the solve was asked for none.
    ode : ndarray
        Fine-grid ODE residuals of ``w`` (:meth:`~atl_ocp.ocp.transcription.Transcription.certify`).
    violation : float
        ``max |g|`` at ``w``.
    converged : bool
        Whether ``violation <= tol`` was reached.
    iterations : int
        Newton steps taken.
    reason : str
        Why the iteration stopped.
    elapsed : float
        Wall time in seconds.
    """

    w: np.ndarray
    tangent: np.ndarray | None
    ode: np.ndarray
    violation: float
    converged: bool
    iterations: int
    reason: str
    elapsed: float
