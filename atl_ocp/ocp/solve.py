"""Solving a transcribed problem at one set of parameter values, certified."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from atl_ocp.ocp.errors import NotSolvedError
from atl_ocp.ocp.newton import NewtonOptions
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription

__all__ = ["Solved", "ProblemSolveError", "solve", "certificate_of", "ipopt_correct", "solved"]


class ProblemSolveError(NotSolvedError):
    """A problem of the layer was not solved: the message names the problem, the parameters and the status.

    Attributes
    ----------
    problem : str
        The problem's name.
    parameters : dict of str to float
        The parameter values asked for.
    status : str
        What failed (solver status or check).
    residual : float
        The residual reached (``nan`` if not evaluated).
    """

    def __init__(self, problem: str, parameters: dict, status: str, residual: float = math.nan) -> None:
        self.problem, self.parameters, self.status, self.residual = problem, parameters, status, residual
        par = ", ".join(f"{k}={v:.10g}" for k, v in parameters.items())
        super().__init__(f"{problem} not solved for {par}: {status}, residual {residual:.3g}")


@dataclass(frozen=True)
class Solved:
    """A certified solution vector of a transcribed problem.

    Attributes
    ----------
    w : ndarray, shape (n,)
        The decision vector.
    p : tuple of float
        The parameter values.
    residual : float
        ``max(fine-grid ODE residual, max |g|)`` (the certificate).
    worst : str
        The ODE (``"phase, state"``) of the largest fine-grid residual.
    status : str
        The solver that produced it.
    iterations : int
        Newton steps or IPOPT iterations.
    tolerance : Tolerance
        The tolerances it satisfies.
    """

    w: np.ndarray
    p: tuple
    residual: float
    worst: str
    status: str
    iterations: int
    tolerance: Tolerance


def certificate_of(tr: Transcription, w: np.ndarray, p: Sequence[float]) -> tuple[float, float, str]:
    """``(residual, violation, worst ODE)`` of ``w``: the fine-grid ODE residual with ``max |g|``."""
    ode, viol = tr.certify(w, *p)
    i = int(np.argmax(ode))
    return max(float(ode[i]), viol), viol, tr.state_names()[i]


def solved(tr: Transcription, w: np.ndarray, p: Sequence[float], tolerance: Tolerance | None = None,
           status: str = "given") -> Solved:
    """A vector already known to solve ``tr`` at ``p``, checked by the acceptance test and wrapped as :class:`Solved`.

    Raises
    ------
    ProblemSolveError
        If it is not accepted.
    """
    tol = tolerance or Tolerance()
    p = tuple(float(v) for v in p)
    w = np.asarray(w, dtype=float)
    a = tr.accept(w, p, tol)
    if not a.ok:
        raise ProblemSolveError(tr.problem.name, dict(zip(tr.problem.parameters, p)), a.reason, a.residual)
    return Solved(w.copy(), p, a.residual, a.worst, status, 0, tol)


def ipopt_correct(tr: Transcription, w0: np.ndarray, p: Sequence[float], tol: Tolerance,
                  lam0: np.ndarray | None = None,
                  check=None) -> tuple[np.ndarray, np.ndarray, str, int, bool]:
    """IPOPT on ``g(w, p) = 0`` from ``w0``: first with every trial step accepted, then globalised.

    On a square system IPOPT with every trial step accepted takes Newton's
    steps, which converge from farther than its filter line search allows
    (the filter rejects the long first steps of a homotopy); the globalised
    default is the fallback. A Ctrl-C or time limit that CasADi swallowed
    inside IPOPT is raised again here (:mod:`atl_ocp.interrupts`).

    ``check(w) -> bool``, if given, must also hold for a try to count
    (else the next try runs).

    Returns
    -------
    (w, lam, status, iterations, ok)
        The last try's vector and multipliers; ``status``: IPOPT's return
        status of the last try; ``ok``: IPOPT reported success, ``max |g| <=
        tol.constraints`` and ``check`` held.
    """
    from atl_ocp import interrupts

    total, w, lam, status = 0, np.asarray(w0, dtype=float), np.zeros(tr.n), "not started"
    for opts in ({"tol": tol.ipopt, "accept_every_trial_step": "yes", "max_iter": 30},
                 {"tol": tol.ipopt, "max_iter": 100}):
        solver = tr.solver(opts)
        args = {"x0": w0, "p": list(p), "lbg": 0.0, "ubg": 0.0}
        if lam0 is not None:
            args["lam_g0"] = lam0
        res = solver(**args)
        st = solver.stats()
        interrupts.check()
        if st.get("return_status") in ("User_Requested_Stop", "User_Interrupt"):
            raise KeyboardInterrupt
        w, lam = np.asarray(res["x"]).ravel(), np.asarray(res["lam_g"]).ravel()
        status, total = str(st.get("return_status", "unknown")), total + int(st.get("iter_count", 0))
        viol = float(np.max(np.abs(tr.residual(w, *p)))) if np.all(np.isfinite(w)) else math.inf
        if bool(st.get("success", False)) and viol <= tol.constraints and (check is None or check(w)):
            return w, lam, status, total, True
    return w, lam, status, total, False


def solve(tr: Transcription, p: Sequence[float], w0: np.ndarray | None = None, *,
          tolerance: Tolerance | None = None, max_iter: int = 30, newton: NewtonOptions | None = None,
          ipopt: bool = True) -> Solved:
    """Solve ``g(w, p) = 0`` from ``w0`` (the declaration's guess if None) and certify the answer.

    Newton first (SuperLU steps, at most ``max_iter``), IPOPT from ``w0``
    if Newton does not converge (unless ``ipopt`` is False). The answer must
    satisfy the tolerance's constraint and fine-grid residual bounds and the
    declaration's admissibility check.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    p : sequence of float
        Parameter values in the declaration's order.
    w0 : ndarray, optional
        Starting vector.
    tolerance : Tolerance, optional
        Convergence and certification.
    max_iter : int, optional
        Newton steps allowed (when ``newton`` is not given).
    newton : NewtonOptions, optional
        Newton's stopping rules (default: the tolerance, ``max_iter`` steps, no growth limit).
    ipopt : bool, optional
        Fall back on IPOPT when Newton does not converge.

    Returns
    -------
    Solved

    Raises
    ------
    ProblemSolveError
        If neither Newton nor IPOPT returns a certified, admissible solution.
    """
    tol = tolerance or Tolerance()
    p = tuple(float(v) for v in p)
    names = dict(zip(tr.problem.parameters, p))
    w0 = tr.guess(*p) if w0 is None else np.asarray(w0, dtype=float)
    nc = tr.newton(newton or NewtonOptions(tol=min(tol.ipopt, tol.constraints), max_iter=max_iter,
                                           max_growth=math.inf))
    r = nc.solve(w0, *p)
    last = f"Newton: {r.reason}"
    tries = [("Newton", r.w, last, r.iterations)] if r.converged else []
    if not r.converged and ipopt:
        solver = tr.solver({"tol": tol.ipopt})
        res = solver(x0=w0, p=list(p), lbg=0.0, ubg=0.0)
        st = solver.stats()
        tries.append(("IPOPT", np.asarray(res["x"]).ravel(), f"IPOPT: {st.get('return_status', 'unknown')}",
                      int(st.get("iter_count", 0))))
    for _, w, status, iters in tries:
        if not np.all(np.isfinite(w)):
            last = f"{status} (non-finite iterate)"
            continue
        a = tr.accept(w, p, tol)
        if a.ok:
            return Solved(w.copy(), p, a.residual, a.worst, status, iters, tol)
        last = f"{status}; {a.reason}"
    raise ProblemSolveError(tr.problem.name, names, last, math.nan)
