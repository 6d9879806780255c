"""The one corrector chain of the layer: Newton, then IPOPT, each point accepted by the one acceptance test.

:func:`correct_point` is used by every natural step of the engine
(:mod:`atl_ocp.ocp.engine`) and by the problems' single solves from a guess.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from atl_ocp.ocp.solve import ipopt_correct
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.ocp.engine import ContinuationOptions

__all__ = ["Corrected", "correct_point"]


@dataclass(frozen=True)
class Corrected:
    """What :func:`correct_point` returns: the accepted point, or ``w`` None and why not in ``status``."""

    w: np.ndarray | None
    tangent: np.ndarray | None
    iterations: int
    certificate: tuple | None  # (residual, violation, (ode, violation) of the compiled step or None)
    status: str
    corrector: str
    lam: np.ndarray | None = None
    last: np.ndarray | None = None  # the last iterate of a failed correction
    last_violation: float = math.inf  # its max |g|


def correct_point(tr: Transcription, nc, guess: np.ndarray, w_from: np.ndarray, p: Sequence[float],
                  tol: Tolerance, opts: "ContinuationOptions", *, tangent: bool = False, k: int = 0,
                  lam0: np.ndarray | None = None, timings: dict | None = None) -> Corrected:
    """One point by the corrector chain: Newton from ``guess``, then IPOPT, each accepted by ``tr.accept``.

    Newton is the compiled certified steps (``opts.corrector == "newton"``,
    with the tangent ``dw/dp_k`` if ``tangent``) or SciPy's sparse LU
    (``"newton-lu"``); if it fails and ``opts.ipopt_fallback``, IPOPT from
    ``w_from`` (the last point; with ``opts.corrector == "ipopt"`` IPOPT is
    the corrector, from ``guess``). ``opts.jump_guard`` refuses a Newton
    correction larger than that many times the step from ``w_from``.

    Returns
    -------
    Corrected
    """
    why, its = "", 0
    if opts.corrector != "ipopt":
        if opts.corrector == "newton-lu":
            r = nc.solve(guess, *p)
            cert, tan = None, None
        else:
            r = nc.solve_certified(guess, *p, tangent=tangent, k=k)
            cert, tan = (r.ode, r.violation), r.tangent
        its = r.iterations
        status = "Newton: converged"
        if not r.converged and opts.accept_stalled and r.violation <= tol.constraints:
            status = f"Newton: at its rounding level (violation {r.violation:.2g} <= {tol.constraints:g})"
        elif not r.converged:
            why = f"Newton: {r.reason} after {r.iterations} steps, max|g|={r.violation:.3g}"
        if not why and opts.jump_guard is not None:
            moved, corrected = float(np.max(np.abs(r.w - w_from))), float(np.max(np.abs(r.w - guess)))
            if not corrected <= opts.jump_guard * moved:
                why = (f"Newton's correction {corrected:.3g} exceeds {opts.jump_guard:g} times the step "
                       f"{moved:.3g} from the last point (it may have left the branch)")
        if not why:
            t = time.perf_counter()
            a = tr.accept(r.w, p, tol, cert)
            if timings is not None:
                timings["certification"] = timings.get("certification", 0.0) + time.perf_counter() - t
            if a.ok:
                return Corrected(r.w, tan, its, (a.residual, a.violation, cert), status, opts.corrector)
            why = f"Newton converged but not accepted: {a.reason}"
        if not opts.ipopt_fallback:
            return Corrected(None, None, its, None, why, opts.corrector, last=r.w, last_violation=r.violation)
    t = time.perf_counter()
    # IPOPT from the predictor when it is the corrector, else (the fallback) from the last point
    verdict: list = []
    w, lam, status, iters, ok = ipopt_correct(tr, guess if opts.corrector == "ipopt" else w_from, p, tol, lam0,
                                              check=lambda w: verdict.append(tr.accept(w, p, tol)) or verdict[-1].ok)
    if timings is not None:
        timings["ipopt"] = timings.get("ipopt", 0.0) + time.perf_counter() - t
    if ok:
        a = verdict[-1]
        return Corrected(w, None, its + iters, (a.residual, a.violation, None), status, "ipopt", lam)
    if verdict and not verdict[-1].ok:
        status = f"{status}; {verdict[-1].reason}"
    why += ("; " if why else "") + f"IPOPT: {status}"
    viol = float(np.max(np.abs(tr.residual(w, *p)))) if np.all(np.isfinite(w)) else math.inf
    return Corrected(None, None, its + iters, None, why, "ipopt", lam, last=w, last_violation=viol)
