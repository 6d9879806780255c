"""The certificate of a loop: the fine-grid ODE residual and the conditions' violation, and the wrapping.

:func:`build_solution` certifies a converged decision vector and wraps it as a
:class:`~atl_ocp.solving.loop.solution.LoopSolution`; :func:`ode_residual_detail`
is the NumPy reference of the compiled certificate
(:meth:`~atl_ocp.ocp.transcription.Transcription.certify`).
"""

from __future__ import annotations

import math

import numpy as np

from atl_ocp.physics import loop as model
from atl_ocp.ocp.collocation import check_grid
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import BC_NAMES, LoopProblem
from atl_ocp.solving.loop.solution import LoopSolution, SolveError

__all__ = ["build_solution", "ode_residual", "ode_residual_detail"]


def ode_residual(problem: LoopProblem, w: np.ndarray, tau: float) -> float:
    """Largest scaled ODE residual of the collocation polynomials on the fine grid.

    Parameters
    ----------
    problem : LoopProblem
        The discretised BVP.
    w : ndarray, shape (problem.n,)
        Decision vector.
    tau : float
        Thickness.

    Returns
    -------
    float
        ``max |dz/ds - f(z)| / max(1, max |f|)`` (see :func:`ode_residual_detail`).
    """
    return ode_residual_detail(problem, w, tau)[0]


def ode_residual_detail(problem: LoopProblem, w: np.ndarray, tau: float) -> tuple[float, str]:
    """Largest scaled ODE residual on the fine grid and where it occurs (NumPy).

    The reference evaluation of the certificate: solutions are certified by
    the compiled :meth:`LoopProblem.certify`, which the tests check against
    this one.

    Parameters
    ----------
    problem : LoopProblem
        The discretised BVP.
    w : ndarray, shape (problem.n,)
        Decision vector.
    tau : float
        Thickness.

    Returns
    -------
    residual : float
        ``max |dz/ds - f(z)| / max(1, max |f|)`` over the check points, per equation.
    where : str
        The region and the state whose equation attains it, e.g. ``"region B, n1"``.
    """
    s1, s2 = w[problem.index.s1], w[problem.index.s2]
    xi = check_grid(problem.mesh)
    worst, where = 0.0, ""
    for ph, length, names in ((problem.A, s1, model.STATES_A), (problem.B, s2 - s1, model.STATES_B)):
        z, dz = ph.interpolate(w, xi)
        if ph.nx == len(model.STATES_A):
            f = np.array(model.rhs_A(z.T, tau)).T
        else:
            f = np.array(model.rhs_B(z.T)).T
        scale = np.maximum(1.0, np.max(np.abs(f), axis=0))
        res = np.max(np.abs(dz / length - f) / scale, axis=0)
        i = int(np.argmax(res))
        if not np.isfinite(res[i]) or res[i] > worst:
            worst, where = float(res[i]), f"region {ph.name}, {names[i]}"
            if not np.isfinite(res[i]):
                break
    return worst, where


def build_solution(
    problem: LoopProblem,
    w: np.ndarray,
    lam: np.ndarray | None,
    delta: float,
    tau: float,
    tol: Tolerance,
    status: str,
    iters: int,
    elapsed: float,
    samples: int = 201,
    certificate: tuple[np.ndarray, float] | None = None,
) -> LoopSolution:
    """Certify a converged decision vector and wrap it as a :class:`LoopSolution`.

    Parameters
    ----------
    problem : LoopProblem
        The discretised BVP ``w`` solves.
    w, lam : ndarray
        Primal solution and constraint multipliers (``lam`` None: zeros, as
        for a Newton solve).
    delta, tau : float
        Overlap and thickness.
    tol : Tolerance
        Tolerances the solution must satisfy.
    status : str
        Solver status.
    iters : int
        Solver iterations.
    elapsed : float
        Wall time of the solve in seconds.
    samples : int, optional
        Number of arc-length samples of each region's fields.
    certificate : (ndarray, float), optional
        The ``(ode, violation)`` of exactly this ``w``, ``delta`` and ``tau``
        when already evaluated by :meth:`LoopProblem.certify` or
        :meth:`LoopProblem.certified_step` (the same compiled check); it is
        evaluated here otherwise.

    Returns
    -------
    LoopSolution
        The certified solution (its arrays read-only).

    Raises
    ------
    SolveError
        If the fine-grid residual or the constraint violation is above tolerance.
    """
    w = np.asarray(w, dtype=float)
    if certificate is not None:
        odes, viol = certificate
    elif np.all(np.isfinite(w)):
        odes, viol = problem.certify(w, delta, tau)
    else:
        odes, viol = np.full(problem.A.nx + problem.B.nx, math.inf), math.inf
    i_worst = int(odes.argmax())
    ode = float(odes[i_worst])
    res = max(ode, viol)
    if not (res <= tol.residual) or not (viol <= tol.constraints):
        if viol <= tol.constraints:
            names = [f"region A, {n}" for n in model.STATES_A] + [f"region B, {n}" for n in model.STATES_B]
            detail = (f"ODE residual above tolerance {tol.residual:g} in {names[i_worst]} on a "
                      f"{problem.mesh.intervals} x {problem.mesh.degree} mesh")
        else:
            g = np.abs(problem.residual(w, delta, tau))
            worst_bc = BC_NAMES[int(np.argmax(g[-len(BC_NAMES):]))]
            detail = f"conditions violated by {viol:.3g}; worst boundary condition {worst_bc}"
        raise SolveError(delta, tau, status, res, detail)
    ix = problem.index
    s1, s2, H_C = float(w[ix.s1]), float(w[ix.s2]), float(w[ix.H_C])
    uA1 = float(w[problem.A.last.start + 5])
    uB1 = float(w[problem.B.first.start + 5])
    w_out = np.array(w, dtype=float, copy=True)
    lam_out = np.zeros(problem.n) if lam is None else np.array(lam, dtype=float, copy=True)
    w_out.flags.writeable = False
    lam_out.flags.writeable = False
    return LoopSolution(
        delta=delta,
        tau=tau,
        s1=s1,
        s2=s2,
        H_C=H_C,
        u_A_s1=uA1,
        u_B_s1=uB1,
        gamma_paper=float(model.gamma_paper(uA1, uB1)),
        mesh=problem.mesh,
        tolerance=tol,
        residual=res,
        status=status,
        iterations=iters,
        solve_time=elapsed,
        w=w_out,
        lam_g=lam_out,
        samples=samples,
    )
