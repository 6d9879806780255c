"""Curves of limiting equilibria by warm-started homotopy in the overlap.

:func:`trace_limit_curve` follows the family of loop equilibria of one
thickness ``tau`` in the overlap ``delta`` and returns, for each requested
overlap, the critical adhesion strength ``gamma`` (paper's Figure 4) in a
:class:`LimitCurve`.

How it works
------------
1. One loop is solved cold at ``delta_min`` (:func:`~atl_ocp.solving.loop.solve.solve_loop`:
   a circle at ``tau = 0``, then homotopy in thickness up to ``tau``).
2. If ``delta_max`` is None the end of the family is found first by
   pseudo-arclength continuation in ``(w, delta)`` (the arclength condition is
   appended to the collocation system, so the corrector passes folds). This
   exploration works on the :class:`~atl_ocp.problems.loop.LoopProblem` directly
   and so may go beyond the public cap ``delta < (1 - tau)/2``
   (:func:`~atl_ocp.solving.loop.solve.max_overlap`); it stops at a fold (the family turns
   back in ``delta``), where region B's length ``1 - 2 delta`` reaches zero,
   or where the corrector loses convergence or certification. ``delta_end``
   is the first of: the fold, that loss, and the cap (less ``end_margin``);
   ``LimitCurve.delta_end_reason`` says which, and every fold found is
   listed in ``LimitCurve.folds`` even when it lies beyond the cap.
3. The requested points ``linspace(delta_min, delta_end, points)`` are
   solved by natural continuation in ``delta``: a predictor that
   extrapolates the last six points by a quintic once they are known, and
   before that (or on uneven steps) Hermite through the last points and
   their tangents ``dw/d delta`` (the tangent ``w + h dw/d delta`` at the
   first step), and a Newton corrector whose compiled steps also return the
   fine-grid certificate and, when the predictor needs it, the tangent
   (:meth:`~atl_ocp.ocp.newton.NewtonCorrector.solve_certified`; IPOPT is the
   fallback). Steps
   grow after easy corrections and halve after a failed or slow one, and
   every requested ``delta`` is hit exactly. Each point is certified by
   :func:`~atl_ocp.solving.loop.solve.build_solution`.

If a requested point cannot be reached, :class:`ContinuationError` says where
and why; no point is skipped.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any, Callable, Sequence

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.continuation import (  # noqa: F401  (hermite_weights: old name _hermite_weights)
    ContinuationOptions,
    Predictor,
    explore,
    hermite_weights as _hermite_weights,
)
from atl_ocp.ocp.newton import NewtonCorrector
from atl_ocp.solving.loop.curves import (  # noqa: F401  (re-exported: their old home)
    CRITERIA,
    CSV_COLUMNS,
    CSV_UNITS,
    Criterion,
    Fold,
    LimitCurve,
    read_curves_csv,
    write_curves_csv,
)
from atl_ocp.problems.loop import LoopProblem, loop_problem
from atl_ocp.solving.loop.solve import (
    DEFAULT_MESH,
    LoopSolution,
    SolveError,
    Tolerance,
    build_solution,
    check_inputs,
    _solve_on,
    max_overlap,
    solve_loop,
)

__all__ = [
    "LimitCurve",
    "Fold",
    "ContinuationError",
    "ContinuationOptions",
    "trace_limit_curve",
    "trace_limit_curves",
    "write_curves_csv",
    "read_curves_csv",
]

class ContinuationError(SolveError):
    """The continuation could not reach a requested point.

    Parameters
    ----------
    delta, tau : float
        Where it stopped (the last point reached and the thickness).
    target : float
        The requested overlap it could not reach.
    detail : str
        Why, appended to the message.
    residual : float, optional
        The residual reached (``nan`` if not evaluated).

    Attributes
    ----------
    delta, tau : float
        Where it stopped (the last point reached and the thickness).
    target : float
        The requested overlap it could not reach.
    status : str
        ``"continuation stopped"``.
    residual : float
        The residual reached.
    """

    def __init__(self, delta: float, tau: float, target: float, detail: str, residual: float = math.nan) -> None:
        self.target = target
        super().__init__(delta, tau, "continuation stopped", residual,
                         f"could not reach delta={target:.10g}: {detail}")


# ---------------------------------------------------------------------------
# pseudo-arclength exploration (on the LoopProblem, no public cap)


# ---------------------------------------------------------------------------
# natural continuation through the requested points


def _gamma(sol: LoopSolution, criterion: str, at_fold: bool = False) -> float:
    """gamma of ``sol`` under ``criterion``; NaN for the energy criterion at a fold, where it diverges.

    The energy release rate uses ``dE/d delta`` along the family, which is
    infinite at a fold (measured at tau = 0.05: it grows like
    ``(delta_fold - delta)^(-1/2)`` towards the fold), and the implicit
    differentiation behind it is singular there.
    """
    if at_fold and criterion == "energy":
        return math.nan
    return float(sol.gamma(criterion))


class _Natural(Predictor):
    """Natural continuation in delta: the :class:`~atl_ocp.ocp.continuation.Predictor`, Newton (or IPOPT), step control."""

    def __init__(self, problem: LoopProblem, tau: float, opts: ContinuationOptions, tol: Tolerance,
                 newton: NewtonCorrector, jump_guard: float | None = None) -> None:
        self.P, self.tau, self.opts, self.tol, self.nc = problem, tau, opts, tol, newton
        # a Newton correction larger than jump_guard times the step from the last point counts as a failure
        # (the corrector may have left the branch); None: no such check
        self.jump_guard = jump_guard
        self.h = opts.initial_step
        self.failed = 0
        self.time_certify = 0.0
        self.time_ipopt = 0.0
        self.last_failure = ""
        self.effort = 0  # Newton steps of the last correction (step control)
        self._reset_history()

    def predict(self, sol: LoopSolution, dw: np.ndarray | None, delta: float) -> np.ndarray:
        """Predictor at ``delta`` from the last points (:meth:`~atl_ocp.ocp.continuation.Predictor.predict_at`)."""
        return self.predict_at(sol.delta, sol.w, dw, delta, lambda: self.tangent(sol))

    def _certify(self, w, delta, status, iters, elapsed, certificate=None):
        t = time.perf_counter()
        try:
            return build_solution(self.P, w, None, delta, self.tau, self.tol, status, iters, elapsed,
                                  certificate=certificate)
        finally:
            self.time_certify += time.perf_counter() - t

    def step(self, sol: LoopSolution, dw: np.ndarray | None, delta: float):
        """One corrector solve at ``delta`` from ``sol`` (``dw``: its tangent, None if not known).

        Returns (solution, tangent at the solution or None, iterations, corrector); solution None on failure.
        """
        t0 = time.perf_counter()
        self.last_failure = ""
        if self.opts.corrector == "newton":
            pred = self.predict(sol, dw, delta)
            r = self.nc.solve_certified(pred, delta, self.tau, tangent=not self.tangent_free)
            if r.converged and self.jump_guard is not None:
                moved, corrected = float(np.max(np.abs(r.w - sol.w))), float(np.max(np.abs(r.w - pred)))
                if not corrected <= self.jump_guard * moved:
                    self.last_failure = (f"Newton's correction {corrected:.3g} exceeds {self.jump_guard:g} times the "
                                         f"step {moved:.3g} from the last point (it may have left the branch)")
                    return None, None, r.iterations, "newton"
            if r.converged:
                try:
                    s = self._certify(r.w, delta, "Newton: converged", r.iterations, time.perf_counter() - t0,
                                      certificate=(r.ode, r.violation))
                    if 0.0 < s.s1 < s.s2 < 1.0:
                        self.effort = r.iterations
                        return s, r.tangent, r.iterations, "newton"
                    self.last_failure = f"Newton: free boundaries out of order (s1={s.s1:.6g}, s2={s.s2:.6g})"
                except SolveError as exc:
                    self.last_failure = f"Newton converged but not certified: {exc}"
            else:
                self.last_failure = f"Newton: {r.reason} after {r.iterations} steps, max|g|={r.violation:.3g}"
            if not self.opts.ipopt_fallback:
                return None, None, r.iterations, "newton"
        t = time.perf_counter()
        try:
            if self.opts.corrector == "ipopt":
                # IPOPT as the corrector, from the same predictor as Newton's
                w, _lam, status, iters, ok, viol = _solve_on(self.P, self.predict(sol, dw, delta), sol.lam_g, delta,
                                                             self.tau, self.tol, newton_first=False)
                if not ok:
                    raise SolveError(delta, self.tau, status, viol, "IPOPT corrector did not converge")
                s = self._certify(w, delta, status, iters, time.perf_counter() - t0)
            else:  # the fallback after Newton failed: IPOPT from the last solved loop
                s = solve_loop(delta, self.tau, guess=sol, mesh=self.P.mesh, tolerance=self.tol, solver="ipopt")
        except SolveError as exc:
            self.last_failure += ("; " if self.last_failure else "") + f"IPOPT: {exc}"
            return None, None, 0, "ipopt"
        finally:
            self.time_ipopt += time.perf_counter() - t
        self.effort = s.iterations
        return s, None, s.iterations, "ipopt"

    def tangent(self, sol: LoopSolution) -> np.ndarray:
        """``dw/d delta`` at ``sol`` from a fresh factorisation (the compiled step's sparse QR at ``sol``, the
        function the corrector calls: no SuperLU, so a curve needs neither SciPy nor ``g``, ``jac_w``, ``jac_p``).

        Raises
        ------
        RuntimeError
            If the Jacobian is singular there (the tangent is not finite).
        """
        _w, dw, _ode, _viol = self.P.certified_step(sol.w, sol.delta, self.tau, tangent=True, k=0)
        if not np.all(np.isfinite(dw)):
            raise RuntimeError(f"singular Jacobian at delta={sol.delta:g}, tau={self.tau:g}: no tangent")
        return dw

    def reach(self, sol: LoopSolution, dw: np.ndarray | None, target: float):
        """Continue from ``sol`` to exactly ``target``; returns (solution, tangent or None, iterations, corrector)."""
        total = 0
        corr = "newton"
        while sol.delta != target:
            rest = target - sol.delta
            h = min(self.h, rest)
            # land on the target rather than leave a sliver of a step (round-off in the sums of steps)
            d_next = target if h >= rest - 1e-9 * max(1.0, abs(target)) else sol.delta + h
            new, dw_new, it, corr = self.step(sol, dw, d_next)
            total += it
            if new is None:
                self.failed += 1
                self.h = h / 2
                if self.h < self.opts.min_step:
                    raise ContinuationError(sol.delta, self.tau, target,
                                            f"step fell below {self.opts.min_step:g} after repeated corrector "
                                            f"failures (last tried delta={d_next:.10g}: {self.last_failure}); the "
                                            f"family may fold or end here, or the mesh may be too coarse")
                continue
            sol = new
            # the corrector's tangent is that of its last factorisation, one Newton step from the solution;
            # None if the predictor needed none (it factorises one if it does after all)
            dw = dw_new
            self._push(sol.delta, sol.w, dw)
            if self.effort <= self.opts.easy_iterations:
                self.h = min(max(self.h, h) * self.opts.grow, self.opts.max_step)
            elif self.effort > self.opts.slow_iterations:
                self.h = h / 2
        return sol, dw, total, corr


def trace_limit_curve(
    tau: float,
    *,
    delta_min: float = 0.001,
    delta_max: float | None = None,
    points: int = 200,
    criterion: Criterion = "paper",
    callback: Callable[[int, LoopSolution], None] | None = None,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    options: ContinuationOptions | None = None,
) -> LimitCurve:
    """Trace the curve of limiting equilibria ``gamma(delta)`` at thickness ``tau``.

    Parameters
    ----------
    tau : float
        Thickness t/L in [0, 0.2].
    delta_min : float, optional
        First overlap.
    delta_max : float or None, optional
        Last overlap. If None, the end of the family is found (a fold, loss of
        convergence or certification, or the cap ``(1 - tau)/2`` less
        ``options.end_margin``) and the points span ``[delta_min, delta_end]``.
    points : int, optional
        Number of equally spaced overlaps, at least 2; all are in the result.
    criterion : {"paper", "energy"}, optional
        Adhesion criterion (:meth:`LoopSolution.gamma`).
    callback : callable, optional
        ``callback(i, solution)`` after point ``i`` is solved.
    mesh : Mesh, optional
        Discretisation (:data:`~atl_ocp.solving.loop.solve.DEFAULT_MESH`).
    tolerance : Tolerance, optional
        Certification tolerances.
    options : ContinuationOptions, optional
        Step control and corrector.

    Returns
    -------
    LimitCurve
        One point per requested overlap, with the end of the family, folds
        and timings.

    Raises
    ------
    ValueError
        If an input is out of range.
    SolveError
        If the first loop cannot be solved, or :class:`ContinuationError` if a
        requested point cannot be reached (it names where and why).
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    delta_min, tau = check_inputs(delta_min, tau)
    if delta_max is not None:
        delta_max, _ = check_inputs(delta_max, tau)
        if not delta_max > delta_min:
            raise ValueError(f"delta_max must exceed delta_min={delta_min:g}, got {delta_max:g}")
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    opts = options or ContinuationOptions()
    t_start = time.perf_counter()
    problem = loop_problem(mesh)
    # Newton converges as far as the certificate asks (cached per problem and options: it holds buffers)
    newton = problem.newton(replace(opts.newton, tol=min(opts.newton.tol, tol.constraints)))
    newton.reset_timings()

    sol0 = solve_loop(delta_min, tau, mesh=mesh, tolerance=tol)  # cold: circle, then homotopy in tau
    timings = {"cold_start": time.perf_counter() - t_start}
    cap = max_overlap(tau)
    folds: list[Fold] = []
    fold_w = None
    if delta_max is None:
        t_ex = time.perf_counter()
        ex = explore(problem, newton, sol0.w, (sol0.delta, tau), 0, opts, tol, upper=0.5 - opts.end_margin,
                     upper_reason="region B's length 1 - 2 delta tends to zero (delta -> 1/2)")
        timings["explore"] = time.perf_counter() - t_ex
        newton.reset_timings()
        cap_end = cap - opts.end_margin
        for d_f, w_f in ex.folds:
            try:
                sf = build_solution(problem, w_f, np.zeros(problem.n), d_f, tau, tol, "fold (pseudo-arclength)", 0, 0.0)
                g_f = _gamma(sf, criterion, at_fold=True)
                note = "the energy release rate diverges at a fold" if math.isnan(g_f) else ""
            except SolveError as exc:
                g_f, note = math.nan, f"fold point not certified: {exc}"
            folds.append(Fold(d_f, g_f, d_f >= cap, note))
        if ex.value_end < cap_end:
            delta_end, reason = ex.value_end, ex.reason
            if ex.folds and ex.value_end == ex.folds[0][0]:
                fold_w = ex.folds[0][1]
        else:
            delta_end = cap_end
            if tau > 0 and ex.folds:
                reason = (f"cap (1 - tau)/2 = {cap:.6g} less {opts.end_margin:g}: region B, of length 1 - 2 delta, "
                          f"becomes shorter than the thickness; the family goes on to a fold at "
                          f"delta={ex.folds[0][0]:.8g} {'beyond the cap' if ex.folds[0][0] >= cap else 'within the margin'}")
            elif tau > 0:
                reason = (f"cap (1 - tau)/2 = {cap:.6g} less {opts.end_margin:g}: region B, of length 1 - 2 delta, "
                          f"becomes shorter than the thickness; beyond it: {ex.reason}")
            else:
                reason = f"region B's length 1 - 2 delta tends to zero (delta -> 1/2); stopped {opts.end_margin:g} short"
    else:
        delta_end, reason = delta_max, "requested delta_max"
    if not delta_end - delta_min >= opts.min_step:
        raise ContinuationError(delta_min, tau, delta_min,
                                f"the family ends at delta={delta_end:.10g}, within {opts.min_step:g} of "
                                f"delta_min ({reason})")
    targets = np.linspace(delta_min, delta_end, points)
    targets[0], targets[-1] = delta_min, delta_end

    nat = _Natural(problem, tau, opts, tol, newton)
    sols: list[LoopSolution] = []
    iters: list[int] = []
    corrs: list[str] = []
    is_fold: list[bool] = []
    sol, dw = sol0, nat.tangent(sol0)
    for i, target in enumerate(targets):
        if i == 0:
            s, it, corr = sol0, sol0.iterations, "ipopt"
        elif i == points - 1 and fold_w is not None:
            s = build_solution(problem, fold_w, np.zeros(problem.n), float(target), tau, tol,
                               "fold (pseudo-arclength)", 0, 0.0)
            it, corr = 0, "newton"
        else:
            s, dw, it, corr = nat.reach(sol, dw, float(target))
        sol = s
        sols.append(s)
        iters.append(it)
        corrs.append(corr)
        is_fold.append(i == points - 1 and fold_w is not None)
        if callback is not None:
            callback(i, s)

    for k, v in newton.timings.items():
        timings[f"newton_{k}"] = v
    timings["certification"] = nat.time_certify
    timings["ipopt"] = nat.time_ipopt
    arr = lambda f: np.array([f(s) for s in sols], dtype=float)  # noqa: E731
    return LimitCurve(
        tau=tau,
        criterion=criterion,
        delta=arr(lambda s: s.delta),
        gamma=np.array([_gamma(s, criterion, f) for s, f in zip(sols, is_fold)], dtype=float),
        s1=arr(lambda s: s.s1),
        s2=arr(lambda s: s.s2),
        H_C=arr(lambda s: s.H_C),
        residual=arr(lambda s: s.residual),
        iterations=np.array(iters, dtype=int),
        corrector=tuple(corrs),
        fold=np.array(is_fold, dtype=bool),
        delta_end=float(delta_end),
        delta_end_reason=reason,
        folds=tuple(folds),
        mesh=mesh,
        tolerance=tol,
        elapsed=time.perf_counter() - t_start,
        failed_steps=nat.failed,
        timings=timings,
    )


def _trace_one(args: tuple) -> LimitCurve:
    tau, kwargs = args
    return trace_limit_curve(tau, **kwargs)


def trace_limit_curves(
    taus: Sequence[float],
    *,
    jobs: int = 1,
    on_done: Callable[[LimitCurve], None] | None = None,
    **kwargs: Any,
) -> tuple[LimitCurve, ...]:
    """Trace several curves, in parallel processes if ``jobs > 1``.

    Parameters
    ----------
    taus : sequence of float
        Thicknesses, one curve each (in this order in the result).
    jobs : int, optional
        Worker processes (one tau per task). The results are the same as
        serial ones: each curve is computed by the same deterministic code.
    on_done : callable, optional
        Called with each curve as it completes (in completion order).
    **kwargs
        Passed to :func:`trace_limit_curve` (not ``callback`` when ``jobs > 1``).

    Returns
    -------
    tuple of LimitCurve
        One curve per thickness, in the order of ``taus``.

    Raises
    ------
    ValueError
        If ``jobs`` is not an integer >= 1, an input is out of range, or
        ``callback`` is passed with ``jobs > 1``.
    SolveError
        If a curve cannot be traced (see :func:`trace_limit_curve`).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    taus = [check_inputs(kwargs.get("delta_min", 0.001), t)[1] for t in taus]  # fail early, in this process
    if jobs == 1 or len(taus) == 1:
        out = []
        for t in taus:
            c = trace_limit_curve(t, **kwargs)
            if on_done:
                on_done(c)
            out.append(c)
        return tuple(out)
    if kwargs.get("callback") is not None:
        raise ValueError("callback cannot be used with jobs > 1 (it would run in another process); use on_done")
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: dict[int, LimitCurve] = {}
    ctx = mp.get_context("spawn")  # a fresh interpreter: no state inherited from the caller
    with ProcessPoolExecutor(max_workers=min(jobs, len(taus)), mp_context=ctx) as pool:
        futures = {pool.submit(_trace_one, (t, kwargs)): i for i, t in enumerate(taus)}
        for fut in as_completed(futures):
            c = fut.result()
            results[futures[fut]] = c
            if on_done:
                on_done(c)
    return tuple(results[i] for i in range(len(taus)))
