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
from atl_ocp.ocp.engine import ContinuationOptions, FollowError, follow
from atl_ocp.solving.loop.curves import (  # noqa: F401  (the curve types, public beside the function that makes them)
    CRITERIA,
    CSV_COLUMNS,
    CSV_UNITS,
    Criterion,
    Fold,
    LimitCurve,
    read_curves_csv,
    write_curves_csv,
)
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solution import loop_start
from atl_ocp.solving.loop.solve import (
    DEFAULT_MESH,
    LoopSolution,
    SolveError,
    Tolerance,
    build_solution,
    check_inputs,
    max_overlap,
    solve_loop,
)

#: Most points of one curve (each is a certified solve kept in memory).
MAX_CURVE_POINTS = 20_000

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
    infinite at a fold (it grows like ``(delta_fold - delta)^(-1/2)``
    towards it), and the implicit differentiation behind it is singular there.
    """
    if at_fold and criterion == "energy":
        return math.nan
    return float(sol.gamma(criterion))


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
        Number of equally spaced overlaps, 2 to 20000; all are in the result.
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
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or not 2 <= points <= MAX_CURVE_POINTS:
        raise ValueError(f"points must be an integer in [2, {MAX_CURVE_POINTS}], got {points!r}")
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
    start = loop_start(sol0)
    cap = max_overlap(tau)
    folds: list[Fold] = []
    fold_w = None
    if delta_max is None:
        t_ex = time.perf_counter()
        ex = follow(problem, start, "delta", method="arclength", bounds=(-math.inf, 0.5 - opts.end_margin),
                    options=opts, tolerance=tol, stop_at_fold=True, land=False)
        timings["explore"] = time.perf_counter() - t_ex
        newton.reset_timings()
        cap_end = cap - opts.end_margin
        for f in ex.folds:
            try:
                sf = build_solution(problem, f.w, np.zeros(problem.n), f.value, tau, tol, "fold (pseudo-arclength)",
                                    0, 0.0)
                g_f = _gamma(sf, criterion, at_fold=True)
                note = "the energy release rate diverges at a fold" if math.isnan(g_f) else ""
            except SolveError as exc:
                g_f, note = math.nan, f"fold point not certified: {exc}"
            folds.append(Fold(f.value, g_f, f.value >= cap, note))
        if ex.stopped_by == "bounds":
            value_end, why = 0.5 - opts.end_margin, "region B's length 1 - 2 delta tends to zero (delta -> 1/2)"
        elif ex.stopped_by == "fold":
            value_end, why = ex.folds[0].value, ex.end
        else:
            value_end, why = float(ex.values[-1]), ex.end
        if value_end < cap_end:
            delta_end, reason = value_end, why
            if ex.stopped_by == "fold":
                fold_w = ex.folds[0].w
        else:
            delta_end = cap_end
            if tau > 0 and ex.folds:
                reason = (f"cap (1 - tau)/2 = {cap:.6g} less {opts.end_margin:g}: region B, of length 1 - 2 delta, "
                          f"becomes shorter than the thickness; the family goes on to a fold at "
                          f"delta={ex.folds[0].value:.8g} {'beyond the cap' if ex.folds[0].value >= cap else 'within the margin'}")
            elif tau > 0:
                reason = (f"cap (1 - tau)/2 = {cap:.6g} less {opts.end_margin:g}: region B, of length 1 - 2 delta, "
                          f"becomes shorter than the thickness; beyond it: {why}")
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

    sols: list[LoopSolution] = [sol0]
    iters: list[int] = [sol0.iterations]
    corrs: list[str] = ["ipopt"]
    if callback is not None:
        callback(0, sol0)

    def solution(i, pt):
        if i == 0:
            return
        status = "Newton: converged" if pt.corrector.startswith("newton") else "IPOPT (warm start)"
        s = build_solution(problem, pt.w, None, float(pt.p[0]), tau, tol, status, pt.iterations, 0.0,
                           certificate=pt.certificate)
        sols.append(s)
        iters.append(pt.iterations)
        corrs.append("ipopt" if pt.corrector == "ipopt" else "newton")
        if callback is not None:
            callback(i, s)

    natural_targets = targets[1:-1] if fold_w is not None else targets[1:]
    br = None
    if len(natural_targets):
        try:
            br = follow(problem, start, "delta", to=natural_targets, options=opts, tolerance=tol, callback=solution)
        except FollowError as exc:
            raise ContinuationError(float(exc.branch.values[-1]), tau, exc.target,
                                    f"step fell below {opts.min_step:g} after repeated corrector failures (last: "
                                    f"{exc.status}); the family may fold or end here, or the mesh may be too "
                                    f"coarse") from None
    if fold_w is not None:
        s = build_solution(problem, fold_w, np.zeros(problem.n), float(targets[-1]), tau, tol,
                           "fold (pseudo-arclength)", 0, 0.0)
        sols.append(s)
        iters.append(0)
        corrs.append("newton")
        if callback is not None:
            callback(points - 1, s)
    is_fold = [False] * (points - 1) + [fold_w is not None]

    for k, v in newton.timings.items():
        timings[f"newton_{k}"] = v
    timings["certification"] = br.timings.get("certification", 0.0) if br is not None else 0.0
    timings["ipopt"] = br.timings.get("ipopt", 0.0) if br is not None else 0.0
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
        failed_steps=br.failed_steps if br is not None else 0,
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
    from atl_ocp.interrupts import die_with_parent

    with ProcessPoolExecutor(max_workers=min(jobs, len(taus)), mp_context=ctx, initializer=die_with_parent) as pool:
        futures = {pool.submit(_trace_one, (t, kwargs)): i for i, t in enumerate(taus)}
        for fut in as_completed(futures):
            c = fut.result()
            results[futures[fut]] = c
            if on_done:
                on_done(c)
    return tuple(results[i] for i in range(len(taus)))
