"""The path-following engine: one stepping loop for every homotopy, curve, fold and start.

:func:`follow` continues a solution of a transcribed problem in one of its
parameters and returns a :class:`Branch`. Two methods supply a step to the
one loop (:func:`run`), which owns the step control (halve on failure, grow
after an easy correction, halve after a slow one):

* ``"natural"``: the parameter itself is stepped towards each requested
  value (every target hit exactly); predictor :class:`~atl_ocp.ocp.predictor.Predictor`
  (quintic through the last six points, Hermite through the last points and
  their tangents, the tangent); corrector chain: certified compiled Newton
  steps, then IPOPT warm from the last point, then halving.
* ``"arclength"``: pseudo-arclength in ``(w, p_k)`` (:mod:`atl_ocp.ocp.arclength`):
  passes folds, locates each (zero of the tangent's ``p_k`` component), and
  goes on until ``p_k`` leaves ``bounds``, the family ends, a ``stop``
  callback says so, or ``max_steps``.

A point is accepted only by :meth:`~atl_ocp.ocp.transcription.Transcription.accept`.
The fold curve in two parameters (:mod:`atl_ocp.ocp.folds`) runs through the
same loop and the same corrector. Nothing here knows which problem it follows.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Literal, Sequence

import numpy as np

from atl_ocp.ocp import arclength as arc
from atl_ocp.ocp.arclength import Arclength, FamilySystem, scaled_weights, with_value
from atl_ocp.ocp.branch import Branch, BranchFold, FollowError, Point, Points as _Points
from atl_ocp.ocp.corrector import Corrected, correct_point
from atl_ocp.ocp.newton import NewtonOptions
from atl_ocp.ocp.predictor import HISTORY, Predictor
from atl_ocp.ocp.solve import Solved
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription

__all__ = ["ContinuationOptions", "Branch", "BranchFold", "FollowError", "Point", "follow", "run", "Steps",
           "Arclength", "correct_point", "Corrected", "Leg", "along"]

#: Largest number of steps any call may take (``max_steps`` is bounded by it).
MAX_STEPS = 100_000


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control and correctors of :func:`follow`.

    Parameters
    ----------
    initial_step, max_step, min_step : float
        First, largest and smallest natural step in the parameter (below
        ``min_step`` the natural method gives up).
    grow : float
        Natural step growth after an easy correction.
    easy_iterations, slow_iterations : int
        A correction with at most ``easy_iterations`` Newton steps grows the
        step; one with more than ``slow_iterations`` halves the next step.
    ipopt_fallback : bool
        Try IPOPT (warm, from the last point) when Newton fails, before halving.
    corrector : {"newton", "newton-lu", "ipopt"}
        First corrector of the natural steps. ``"newton"``: compiled Newton
        steps that certify each iterate (sparse QR inside CasADi);
        ``"newton-lu"``: Newton with SciPy's sparse LU, certified once
        converged (cheaper per step on large systems); ``"ipopt"``: IPOPT
        from the same predictor (for comparison).
    predictor : {"hermite", "lagrange"}
        Natural predictor: ``"hermite"``, the quintic through the last six
        points, else Hermite through the last points and their tangents, else
        the tangent (:meth:`~atl_ocp.ocp.predictor.Predictor.predict_at`);
        ``"lagrange"``, the same polynomials through the points' values alone,
        no tangent (:meth:`~atl_ocp.ocp.predictor.Predictor.extrapolate`), for
        a family whose Jacobian is nearly singular at its start; ``"secant"``,
        the same of degree one (a homotopy over decades of a stiffness,
        where higher degrees overshoot); ``"last"``,
        the last point itself (a homotopy from a guess whose history says
        nothing of the path).
    log_predictor : bool
        The value predictors (``"lagrange"``, ``"secant"``) extrapolate in the
        logarithm of the parameter (a positive stiffness ratio followed over
        decades); the steps stay in the parameter itself.
    accept_stalled : bool
        Accept Newton's iterate when it stopped above its own stopping
        tolerance but within ``tolerance.constraints`` (on fine meshes the
        violation stalls at its rounding level between the two).
    end_margin : float
        Distance kept from the end of a parameter's range when the end of a
        family is searched for (used by the problems' clients).
    arclength_step, arclength_max_step, arclength_min_step : float
        First, largest and smallest pseudo-arclength step (weighted norm,
        :func:`~atl_ocp.ocp.arclength.scaled_weights`).
    arclength_grow : float
        Arclength step growth after an easy correction.
    arclength_iterations : int
        Newton steps allowed per arclength correction.
    jump_guard : float or None
        A natural step whose Newton correction exceeds ``jump_guard`` times
        the step from the last point is refused (the corrector may have left
        the branch); None: no such check.
    newton : NewtonOptions
        Stopping rules of the Newton corrector.

    Raises
    ------
    ValueError
        If ``corrector`` is not one of the three, or the steps are not
        ``0 < min_step <= initial_step <= max_step`` (likewise for the arclength steps).
    """

    initial_step: float = 0.01
    max_step: float = 0.05
    min_step: float = 1e-7
    grow: float = 2.0
    easy_iterations: int = 3
    slow_iterations: int = 6
    ipopt_fallback: bool = True
    corrector: Literal["newton", "newton-lu", "ipopt"] = "newton"
    predictor: Literal["hermite", "lagrange", "secant", "last"] = "hermite"
    end_margin: float = 1e-4
    arclength_step: float = 0.05
    arclength_max_step: float = 0.5
    arclength_min_step: float = 1e-9
    arclength_grow: float = 1.5
    arclength_iterations: int = 8
    jump_guard: float | None = None
    accept_stalled: bool = False
    log_predictor: bool = False
    newton: NewtonOptions = field(default_factory=NewtonOptions)

    def __post_init__(self) -> None:
        if self.predictor not in ("hermite", "lagrange", "secant", "last"):
            raise ValueError(f"predictor must be 'hermite', 'lagrange', 'secant' or 'last', got {self.predictor!r}")
        if self.corrector not in ("newton", "newton-lu", "ipopt"):
            raise ValueError(f"corrector must be 'newton', 'newton-lu' or 'ipopt', got {self.corrector!r}")
        if not (0 < self.min_step <= self.initial_step <= self.max_step):
            raise ValueError("steps must satisfy 0 < min_step <= initial_step <= max_step")
        if not (0 < self.arclength_min_step <= self.arclength_step <= self.arclength_max_step):
            raise ValueError("arclength steps must satisfy 0 < arclength_min_step <= arclength_step <= "
                             "arclength_max_step")
        if self.log_predictor and self.predictor not in ("lagrange", "secant"):
            raise ValueError("log_predictor needs the 'lagrange' or 'secant' predictor")
        if not (self.grow >= 1.0 and self.arclength_grow >= 1.0):
            raise ValueError("grow and arclength_grow must be at least 1")

    def steps(self, method: str) -> "Steps":
        """The step control of ``method`` ("natural" or "arclength")."""
        if method == "natural":
            return Steps(self.initial_step, self.max_step, self.min_step, self.grow, self.easy_iterations,
                         self.slow_iterations)
        return Steps(self.arclength_step, self.arclength_max_step, self.arclength_min_step, self.arclength_grow,
                     self.easy_iterations, self.slow_iterations)


@dataclass(frozen=True)
class Steps:
    """One step control: first, largest, smallest step, growth, and the iteration counts that grow or halve it."""

    initial: float
    largest: float
    smallest: float
    grow: float
    easy: int
    slow: int


def run(method, steps: Steps, max_steps: int) -> str:
    """The one stepping loop: ask ``method`` for a correction of size ``h``, accept or halve, grow.

    ``method.attempt(h)`` returns ``(accepted, step_used, iterations)``;
    ``method.advance()`` records the accepted point and returns a reason to
    end (empty to go on); ``method.exhausted(h)`` is called when the step
    falls below ``steps.smallest`` and returns the reason (or raises);
    ``method.done()`` says before each step whether it has ended.

    Returns
    -------
    str
        Why the loop ended.
    """
    h, taken = steps.initial, 0
    while True:
        end = method.done()
        if end:
            return end
        if taken >= max_steps:
            return f"max_steps={max_steps} reached"
        ok, used, iterations = method.attempt(h)
        taken += 1
        if not ok:
            method.failed += 1
            h = used / 2
            if h < steps.smallest:
                return method.exhausted(h)
            continue
        end = method.advance()
        if end:
            return end
        if iterations <= steps.easy:
            h = min(max(h, used) * steps.grow, steps.largest)
        elif iterations > steps.slow:
            h = used / 2


class _Natural:
    """Natural steps towards each target in turn (the predictor and the corrector chain)."""

    def __init__(self, tr, w0, p0, k, targets, opts, tol, nc, points: _Points, callback=None) -> None:
        self.tr, self.k, self.targets, self.opts, self.tol, self.nc, self.points = tr, k, targets, opts, tol, nc, points
        self.callback = callback
        self.p = tuple(p0)
        self.value, self.w, self.dw = float(p0[k]), np.asarray(w0, dtype=float), None
        self.pred = Predictor()
        self.i, self.total, self.failed = 0, 0, 0
        self.last_failure, self.new = "", None
        self.name = tr.problem.parameters[k]
        self.timings = {"certification": 0.0, "ipopt": 0.0}

    def done(self) -> str:
        while self.i < len(self.targets) and self.value == self.targets[self.i]:
            self._record()
        return "every target reached" if self.i == len(self.targets) else ""

    def _record(self) -> None:
        c = self.cert
        self.points.add(self.w, with_value(self.p, self.k, self.value), c[0], c[1], self.corr, self.total, c[2],
                        self.status)
        self.i, self.total = self.i + 1, 0
        if self.callback is not None:
            self.callback(len(self.points.w) - 1, self.points.point(-1))

    def tangent(self) -> np.ndarray:
        """``dw/dp_k`` at the last point from a fresh factorisation (the compiled step's, or SuperLU's)."""
        p = with_value(self.p, self.k, self.value)
        if self.opts.corrector == "newton-lu":
            return self.nc.tangent(self.w, *p, refactor=True)[:, self.k]
        dw = self.tr.certified_step(self.w, *p, tangent=True, k=self.k)[1]
        if not np.all(np.isfinite(dw)):
            raise RuntimeError(f"singular Jacobian at {self.name}={self.value:g}: no tangent")
        return dw

    def attempt(self, h: float):
        target = self.targets[self.i]
        rest = target - self.value
        step = math.copysign(min(h, abs(rest)), rest)
        # land on the target rather than leave a sliver of a step (round-off in the sums of steps)
        nxt = target if abs(step) >= abs(rest) - 1e-9 * max(1.0, abs(target)) else self.value + step
        pn = with_value(self.p, self.k, nxt)
        self.last_failure = ""
        if self.opts.predictor == "last":
            guess, self.pred.tangent_free = self.w, True
        elif self.opts.predictor in ("lagrange", "secant"):
            x = math.log if self.opts.log_predictor else float
            guess = self.pred.extrapolate(x(self.value), self.w, x(nxt),
                                          1 if self.opts.predictor == "secant" else HISTORY - 1)
        else:
            guess = self.pred.predict_at(self.value, self.w, self.dw, nxt, self.tangent)
        c = correct_point(self.tr, self.nc, guess, self.w, pn, self.tol, self.opts,
                          tangent=not self.pred.tangent_free, k=self.k, timings=self.timings)
        self.total += c.iterations
        if c.w is None:
            self.last_failure = c.status
            return False, abs(step), c.iterations
        return self._accepted(nxt, c.w, c.tangent, c.certificate, c.corrector, c.iterations, abs(step), c.status)

    def _accepted(self, nxt, w, dw, cert, corr, its, used, status):
        self.new = (nxt, w, dw, cert, corr, status)
        return True, used, its

    def advance(self) -> str:
        nxt, w, dw, cert, corr, status = self.new
        self.value, self.w, self.dw, self.cert, self.corr, self.status = nxt, w, dw, cert, corr, status
        self.pred.push(math.log(nxt) if self.opts.log_predictor else nxt, w, dw)
        return ""

    def exhausted(self, h: float) -> str:
        raise _Exhausted(self.targets[self.i], self.last_failure)


class _Exhausted(Exception):
    def __init__(self, target: float, why: str) -> None:
        self.target, self.why = target, why


def _start_tangent(tr, nc, w0, p0, k, system, direction: float) -> np.ndarray:
    dw = nc.tangent(w0, *p0, refactor=True)[:, k]
    t = direction * np.r_[dw, 1.0]
    t /= arc.norm(system, t)
    return arc.tangent(system, np.r_[w0, p0[k]], t)


def follow(tr: Transcription, start: Solved, parameter: int | str, *, to: float | Sequence[float] | None = None,
           method: Literal["natural", "arclength"] = "natural", bounds: tuple[float, float] | None = None,
           max_steps: int | None = None, options: ContinuationOptions | None = None,
           tolerance: Tolerance | None = None, callback: Callable[[int, Point], None] | None = None,
           direction: int = 1, stop: Callable[[np.ndarray, tuple], str] | None = None,
           stop_at_fold: bool = False, land: bool = True) -> Branch:
    """Follow a solution of ``tr`` in one parameter.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    start : Solved
        A solution (what :func:`~atl_ocp.ocp.solve.solve` returns); it is
        accepted again as the branch's first point.
    parameter : int or str
        The followed parameter (index or name).
    to : float or sequence of float, optional
        Natural method: the value(s) to reach, in order (each hit exactly).
        Arclength method: not used (see ``bounds``).
    method : {"natural", "arclength"}
        Natural continuation in the parameter, or pseudo-arclength (passes folds).
    bounds : (float, float), optional
        Arclength method: the range of the parameter; the branch ends where
        it leaves it (landing on the bound unless ``land`` is False).
        Default: unbounded.
    max_steps : int, optional
        Largest number of corrector tries (default: 10000 for the arclength
        method, unbounded up to :data:`MAX_STEPS` for the natural one).
    options : ContinuationOptions, optional
        Step control and correctors.
    tolerance : Tolerance, optional
        The acceptance test's tolerances.
    callback : callable, optional
        ``callback(i, point)`` after point ``i`` of the branch is accepted (a :class:`Point`).
    direction : {1, -1}
        Arclength method: start towards increasing (1) or decreasing (-1) parameter.
    stop : callable, optional
        Arclength method: ``stop(w, p) -> str``, a reason to end at an accepted point (empty to go on).
    stop_at_fold : bool
        Arclength method: end at the first fold (at the fold point) instead of passing it.
    land : bool
        Arclength method: land on a bound the branch leaves.

    Returns
    -------
    Branch

    Raises
    ------
    ValueError
        On a bad parameter, method, target or bound.
    FollowError
        If the start is not accepted, or (natural) a target cannot be reached; it carries the partial branch.
    """
    k = tr.problem.parameter_index(parameter)
    opts = options or ContinuationOptions()
    tol = tolerance or Tolerance()
    if method not in ("natural", "arclength"):
        raise ValueError(f"method must be 'natural' or 'arclength', got {method!r}")
    if max_steps is None:
        max_steps = MAX_STEPS if method == "natural" else 10_000
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or not 1 <= max_steps <= MAX_STEPS:
        raise ValueError(f"max_steps must be an integer in [1, {MAX_STEPS}], got {max_steps!r}")
    name = tr.problem.parameters[k]
    p0 = tuple(float(v) for v in start.p)
    w0 = np.asarray(start.w, dtype=float)
    nc = tr.newton(replace(opts.newton, tol=min(opts.newton.tol, tol.constraints)))
    points = _Points()
    names = {"unknowns": dict(tr.scalar), "parameters": tuple(tr.problem.parameters)}
    a0 = tr.accept(w0, p0, tol)
    if not a0.ok:
        raise FollowError(f"{tr.problem.name}: the start at {name}={p0[k]:g} is not a solution ({a0.reason})",
                          points.branch(name, k, method, (), "the start is not a solution", False, 0, tol, {}, "start",
                                        names=names),
                          a0.reason)
    points.add(w0, p0, a0.residual, a0.violation, "start", getattr(start, "iterations", 0))
    if callback is not None:
        callback(0, points.point(0))
    t0 = time.perf_counter()
    if method == "natural":
        targets = [float(v) for v in np.atleast_1d(np.asarray(to if to is not None else [], dtype=float))]
        if not targets or not all(math.isfinite(v) for v in targets):
            raise ValueError("the natural method needs finite target values (to=)")
        stepper = _Natural(tr, w0, p0, k, targets, opts, tol, nc, points, callback)
        stepper.cert, stepper.corr, stepper.status = (a0.residual, a0.violation, None), "start", start.status
        try:
            end = run(stepper, opts.steps("natural"), max_steps)
        except _Exhausted as exc:
            timings = dict(stepper.timings, total=time.perf_counter() - t0)
            br = points.branch(name, k, method, (), f"could not reach {name}={exc.target:.10g}", False,
                               stepper.failed, tol, timings, "loss", names=names)
            raise FollowError(f"{tr.problem.name}: could not reach {name}={exc.target:.10g} from "
                              f"{name}={stepper.value:.10g}: step fell below {opts.min_step:g} after repeated "
                              f"corrector failures (last: {exc.why})", br, exc.why, exc.target) from None
        timings = dict(stepper.timings, total=time.perf_counter() - t0)
        success = stepper.i == len(targets)
        br = points.branch(name, k, method, (), end, success, stepper.failed, tol, timings,
                           "targets" if success else "", names=names)
        if not success:
            raise FollowError(f"{tr.problem.name}: {end} before {name}={targets[stepper.i]:.10g}", br, end,
                              targets[stepper.i])
        return br
    lo, hi = bounds if bounds is not None else (-math.inf, math.inf)
    if not lo < hi:
        raise ValueError(f"bounds must satisfy lower < upper, got {bounds!r}")
    if direction not in (1, -1):
        raise ValueError(f"direction must be 1 or -1, got {direction!r}")
    system = FamilySystem(tr, nc, p0, k, scaled_weights(w0), tol)
    t = _start_tangent(tr, nc, w0, p0, k, system, float(direction))
    folds: list = []

    def record(X, corr, it, res, viol):
        points.add(X[:tr.n], system.params(X), res, viol, corr, it)
        if callback is not None:
            callback(len(points.w) - 1, points.point(-1))

    stop_X = None if stop is None else (lambda X: stop(X[:tr.n], system.params(X)))
    stepper = Arclength(system, np.r_[w0, p0[k]], t, opts, min(tol.ipopt, tol.constraints), (lo, hi), record,
                        stop=stop_X, stop_at_fold=stop_at_fold, land=land,
                        describe=lambda v, digits=10: f"{name}={v:.{digits}g}")
    end = run(stepper, opts.steps("arclength"), max_steps)
    for Xf, i in stepper.folds:
        folds.append(BranchFold(float(Xf[tr.n]), Xf[:tr.n].copy(), system.params(Xf), i))
    timings = {"total": time.perf_counter() - t0}
    kind = stepper.kind if stepper.kind and end != f"max_steps={max_steps} reached" else ""
    return points.branch(name, k, method, folds, end, kind != "loss", stepper.failed, tol, timings, kind, names=names)


@dataclass(frozen=True)
class Leg:
    """One leg of a path to a first solution: ``parameter`` followed to ``to`` by the natural method.

    A problem that reaches its first solution from a simpler one (a circle,
    an isotropic rod, a thin strip) says so as data, a list of legs, run by
    :func:`along`.

    Attributes
    ----------
    parameter : str or int
        The parameter that moves.
    to : float or tuple of float
        The value(s) to reach, in order.
    options : ContinuationOptions, optional
        Step control and correctors of this leg.
    name : str
        What the leg is, for messages (``"homotopy in beta at delta=0.02"``).
    """

    parameter: str | int
    to: float | tuple
    options: ContinuationOptions | None = None
    name: str = ""


def along(tr: Transcription, start: Solved, legs: Sequence[Leg], *, tolerance: Tolerance | None = None) -> Solved:
    """Follow ``legs`` in turn from ``start``; the solution at the end of the last.

    Raises
    ------
    FollowError
        From the first leg that fails, its message prefixed with the leg's name.
    """
    tol = tolerance or Tolerance()
    for leg in legs:
        try:
            br = follow(tr, start, leg.parameter, to=leg.to, options=leg.options, tolerance=tol)
        except FollowError as exc:
            raise FollowError(f"{leg.name or 'leg in ' + str(leg.parameter)}: {exc}", exc.branch,
                              f"{leg.name}: {exc.status}" if leg.name else exc.status, exc.target) from None
        start = Solved(br.w[-1].copy(), tuple(float(v) for v in br.p[-1]), float(br.residual[-1]), "",
                       br.status[-1] if br.status else "", int(np.sum(br.iterations)), tol)
    return start

