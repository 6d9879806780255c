"""Continuation of any transcribed problem in any one of its parameters.

* :class:`Arclength` and :func:`explore`: pseudo-arclength continuation in
  ``(w, p_k)`` (the arclength condition appended to the collocation system,
  so the corrector passes folds), with folds located by
  :func:`refine_fold` (zero of the tangent's ``p_k`` component).
* :class:`Predictor`: the natural continuation's predictor (the quintic
  through the last six points once known, Hermite through the last points
  and their tangents before that, the tangent otherwise).
* :func:`natural`: natural continuation through requested values of
  ``p_k`` with that predictor and certified Newton steps.

Nothing here knows which problem it continues; a client (for the loop
:func:`atl_ocp.solving.loop.continuation.trace_limit_curve`) turns the vectors
into its own solutions. Fold curves in two parameters are in
:mod:`atl_ocp.ocp.folds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np

from atl_ocp.ocp.newton import NewtonCorrector, NewtonOptions
from atl_ocp.ocp.predictor import HISTORY, Predictor, hermite_weights, lagrange_checked  # noqa: F401
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription

__all__ = ["ContinuationOptions", "Arclength", "Explored", "explore", "refine_fold", "scaled_weights",
           "Predictor", "hermite_weights", "natural", "NaturalResult", "with_value"]


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control of the continuation.

    Parameters
    ----------
    initial_step : float
        First natural step in the continuation parameter.
    max_step : float
        Largest natural step.
    min_step : float
        Smallest natural step before giving up.
    grow : float
        Step growth factor after an easy correction (at most ``easy_iterations``).
    easy_iterations, slow_iterations : int
        A correction with at most ``easy_iterations`` Newton steps grows the
        step; one with more than ``slow_iterations`` halves the next step.
    ipopt_fallback : bool
        Try IPOPT (warm) when Newton fails, before halving.
    corrector : {"newton", "ipopt"}
        Corrector of the natural steps. ``"newton"``: certified compiled
        Newton steps from the :class:`Predictor`. ``"ipopt"``: IPOPT from the
        same predictor (the benchmark compares both). Either way IPOPT,
        warm-started from the last solved point, is the fallback.
    end_margin : float
        Distance kept from the end of the parameter's range when the end of
        the family is searched for.
    arclength_step, arclength_max_step : float
        First and largest pseudo-arclength step (scaled norm, see
        :func:`scaled_weights`).
    newton : NewtonOptions
        Stopping rules of the Newton corrector.

    Raises
    ------
    ValueError
        If ``corrector`` is not ``"newton"`` or ``"ipopt"``, or the steps do
        not satisfy ``0 < min_step <= initial_step <= max_step``.
    """

    initial_step: float = 0.01
    max_step: float = 0.05
    min_step: float = 1e-7
    grow: float = 2.0
    easy_iterations: int = 3
    slow_iterations: int = 6
    ipopt_fallback: bool = True
    corrector: Literal["newton", "ipopt"] = "newton"
    end_margin: float = 1e-4
    arclength_step: float = 0.05
    arclength_max_step: float = 0.5
    newton: NewtonOptions = field(default_factory=NewtonOptions)

    def __post_init__(self) -> None:
        if self.corrector not in ("newton", "ipopt"):
            raise ValueError(f"corrector must be 'newton' or 'ipopt', got {self.corrector!r}")
        if not (0 < self.min_step <= self.initial_step <= self.max_step):
            raise ValueError("steps must satisfy 0 < min_step <= initial_step <= max_step")


def with_value(p: Sequence[float], k: int, value: float) -> tuple[float, ...]:
    """The parameter values ``p`` with ``p[k]`` replaced by ``value``."""
    out = list(p)
    out[k] = value
    return tuple(out)


def scaled_weights(w0: np.ndarray) -> np.ndarray:
    """Weights of the arclength norm on ``X = (w, p_k)``.

    Each unknown is measured relative to its size at the start
    (``max(1, |w_i|)``) and averaged over the ``n`` unknowns; the parameter
    counts with weight 1. So a unit step changes the state by about one part
    in one (rms) or the parameter by one, whichever the family does.
    """
    n = len(w0)
    scale = np.maximum(1.0, np.abs(w0))
    return np.r_[1.0 / (n * scale * scale), 1.0]


@dataclass
class Explored:
    """What :func:`explore` found.

    Attributes
    ----------
    value_end : float
        Where the family ends in the continuation parameter.
    reason : str
        Why it ends there.
    folds : list of (float, ndarray)
        Folds found: the parameter value and the decision vector.
    last_w : ndarray or None
        The last decision vector reached (None when the family reached the
        end of the parameter's range).
    """

    value_end: float
    reason: str
    folds: list
    last_w: np.ndarray | None = None


class Arclength:
    """Pseudo-arclength continuation of ``g(w, p) = 0`` in ``(w, p_k)``.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    newton : NewtonCorrector
        Its corrector (for residuals and bordered factorisations).
    p : sequence of float
        Parameter values (``p[k]`` is replaced by the continuation's).
    k : int
        The continuation parameter.
    weights : ndarray, shape (n + 1,)
        Weights of the arclength norm (:func:`scaled_weights`).
    tol : Tolerance
        Convergence (``min(ipopt, constraints)``) and certification (``residual``).
    """

    def __init__(self, tr: Transcription, newton: NewtonCorrector, p: Sequence[float], k: int,
                 weights: np.ndarray, tol: Tolerance) -> None:
        self.P, self.nc, self.p, self.k, self.theta, self.tol = tr, newton, tuple(p), k, weights, tol
        self.n = tr.n

    def params(self, value: float) -> tuple[float, ...]:
        """The parameter values with the continuation parameter at ``value``."""
        return with_value(self.p, self.k, value)

    def _bordered(self, X: np.ndarray, t: np.ndarray):
        n = self.n
        return self.nc.factorise(self.nc.bordered(X[:n], self.params(X[n]), self.theta * t, self.k))

    def norm(self, v: np.ndarray) -> float:
        """The weighted norm of ``v``."""
        return float(np.sqrt(np.sum(self.theta * v * v)))

    def tangent(self, X: np.ndarray, t_prev: np.ndarray, lu=None) -> np.ndarray:
        """Unit tangent at ``X`` oriented along ``t_prev`` (``lu``: a bordered factorisation to reuse)."""
        if lu is None:
            lu = self._bordered(X, t_prev)
        t = lu.solve(np.r_[np.zeros(self.n), 1.0])
        t /= self.norm(t)
        if np.sum(self.theta * t * t_prev) < 0:
            t = -t
        return t

    def correct(self, X0: np.ndarray, t: np.ndarray, h: float, max_iter: int = 8):
        """Newton on ``g = 0`` and ``theta t . (X - X0) = h`` from ``X0 + h t``.

        A factorisation is kept for the next step while each step cuts the
        residual at least tenfold (chord steps). Converged at ``max |r| <=
        min(tol.ipopt, tol.constraints)``. Returns ``(X, iterations, lu)``
        with the last factorisation (of an iterate of this correction, a few
        chord steps from ``X`` at most), or ``(None, iterations, None)``.
        """
        n = self.n
        X = X0 + h * t
        lu, prev = None, math.inf
        for it in range(max_iter + 1):
            r = np.r_[self.nc.residual(X[:n], *self.params(X[n])), np.sum(self.theta * t * (X - X0)) - h]
            viol = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf
            if not math.isfinite(viol):
                return None, it, None
            if viol <= min(self.tol.ipopt, self.tol.constraints) and it > 0:
                return X, it, lu
            if it == max_iter:
                return None, it, None
            if lu is not None and not viol <= 0.1 * prev:
                lu = None  # too slow for a kept factorisation: refactorise here
            if lu is None:
                try:
                    lu = self._bordered(X, t)
                except RuntimeError:
                    return None, it, None
            prev = viol
            X = X - lu.solve(r)
        return None, max_iter, None

    def admissible(self, X: np.ndarray) -> str:
        """Empty if ``X`` is admissible (the declaration's check and the certificate), else why not."""
        w, p = X[:self.n], self.params(X[self.n])
        bad = self.P.admissible(w, *p)
        if bad:
            return bad
        if not float(np.max(self.P.certify(w, *p)[0])) <= self.tol.residual:
            return "fine-grid residual above tolerance"
        return ""


def explore(tr: Transcription, newton: NewtonCorrector, w0: np.ndarray, p0: Sequence[float], k: int,
            opts: ContinuationOptions, tol: Tolerance, *, upper: float = math.inf,
            upper_reason: str = "the end of the parameter's range", path: list | None = None,
            passing: float | None = None) -> Explored:
    """Follow the family upward in ``p_k`` from the solution ``w0`` until it ends, folds or reaches ``upper``.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    newton : NewtonCorrector
        Its corrector.
    w0 : ndarray
        A certified solution at ``p0``.
    p0 : sequence of float
        Its parameter values.
    k : int
        The continuation parameter.
    opts : ContinuationOptions
        Steps (``arclength_step``, ``arclength_max_step``, iteration counts).
    tol : Tolerance
        Convergence and certification tolerances.
    upper : float, optional
        Largest value of ``p_k`` to reach.
    upper_reason : str, optional
        Why the family stops at ``upper`` (for :attr:`Explored.reason`).
    path : list, optional
        Receives every accepted point ``X = (w, p_k)``.
    passing : float, optional
        Stop as soon as two accepted points lie above this value of ``p_k``
        (the points before are those of the whole trace; ``value_end`` is
        then the last point's value and ``last_w`` its vector).

    Returns
    -------
    Explored
        Where the family ends, why, and the folds found (the first fold ends it).
    """
    n = tr.n
    theta = scaled_weights(w0)
    arc = Arclength(tr, newton, p0, k, theta, tol)
    X = np.r_[w0, p0[k]]
    dw = newton.tangent(w0, *p0, refactor=True)[:, k]
    t = np.r_[dw, 1.0]
    t /= arc.norm(t)
    t = arc.tangent(X, t)
    h = opts.arclength_step
    folds: list = []
    h_min = 1e-9
    name = tr.problem.parameters[k]
    above = 0
    while True:
        Y, it, lu = arc.correct(X, t, h)
        bad = "corrector did not converge" if Y is None else arc.admissible(Y)
        if bad:
            h /= 2
            if h < h_min:
                return Explored(float(X[n]), f"loss of {'certification' if 'residual' in bad else 'convergence'} "
                                f"at {name}={X[n]:.8g} ({bad})", folds, X[:n].copy())
            continue
        if Y[n] >= upper:
            return Explored(upper, upper_reason, folds, None)
        tn = arc.tangent(Y, t, lu)  # from the corrector's last factorisation: enough for a predictor
        if tn[n] * t[n] < 0 or abs(tn[n]) < 0.1 * abs(t[n]):
            # near a turn in p_k (its component changes sign or falls fast) decide on the tangent
            # factorised at Y itself
            tn = arc.tangent(Y, t)
        if tn[n] * t[n] < 0:
            Xf = refine_fold(arc, X, t, h)
            folds.append((float(Xf[n]), Xf[:n].copy()))
            return Explored(float(Xf[n]), f"fold of the family at {name}={Xf[n]:.10g}", folds, Xf[:n].copy())
        X, t = Y, tn
        if path is not None:
            path.append(X.copy())
        if passing is not None and X[n] > passing:
            above += 1
            if above == 2:
                return Explored(float(X[n]), f"stopped two points beyond {name}={passing:.8g}", folds, X[:n].copy())
        if it <= opts.easy_iterations:
            h = min(h * 1.5, opts.arclength_max_step)
        elif it > opts.slow_iterations:
            h /= 2


def refine_fold(arc: Arclength, X0: np.ndarray, t0: np.ndarray, h: float) -> np.ndarray:
    """Locate the fold between ``X0`` and the step ``h`` beyond it: zero of the tangent's ``p_k`` component."""
    n = arc.n
    sign = 1.0 if t0[n] > 0 else -1.0
    # regula falsi (Illinois) on f(s) = t_k at arclength s from X0; f(0) > 0 > f(h)
    lo, hi = 0.0, h
    f_lo = sign * t0[n]
    Y, _, _ = arc.correct(X0, t0, h)
    f_hi = sign * arc.tangent(Y, t0)[n] if Y is not None else -f_lo
    best, side = (Y if Y is not None else X0), 0
    for _ in range(40):
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        Y, _, _ = arc.correct(X0, t0, mid)
        if Y is None:
            hi, f_hi = mid, -abs(f_lo)
            continue
        best = Y
        f = sign * arc.tangent(Y, t0)[n]
        if abs(f) < 1e-9:
            break
        if f > 0:
            lo, f_lo = mid, f
            if side == 1:
                f_hi /= 2
            side = 1
        else:
            hi, f_hi = mid, f
            if side == -1:
                f_lo /= 2
            side = -1
        if hi - lo < 1e-13 * h:
            break
    return best


# ---------------------------------------------------------------------------
# natural continuation of any problem


@dataclass(frozen=True)
class NaturalResult:
    """Points of a natural continuation (:func:`natural`).

    Attributes
    ----------
    values : ndarray, shape (m,)
        The continuation parameter at each point (the requested values).
    w : ndarray, shape (m, n)
        The certified decision vectors.
    residual : ndarray, shape (m,)
        Each point's certificate: ``max(fine-grid ODE residual, max |g|)``.
    iterations : ndarray of int, shape (m,)
        Newton steps spent on each point.
    parameter : str
        Name of the continuation parameter.
    tolerance : Tolerance
        Tolerances every point satisfies.
    """

    values: np.ndarray
    w: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    parameter: str
    tolerance: Tolerance


class ContinuationFailed(RuntimeError):
    """The natural continuation could not reach a requested value (the message says where and why)."""


def natural(tr: Transcription, w0: np.ndarray, p0: Sequence[float], k: int | str, targets: Sequence[float], *,
            options: ContinuationOptions | None = None, tolerance: Tolerance | None = None) -> NaturalResult:
    """Natural continuation of a solution through requested values of one parameter.

    Predictor :class:`Predictor`, corrector certified compiled Newton steps
    (:meth:`~atl_ocp.ocp.newton.NewtonCorrector.solve_certified`); steps grow
    after easy corrections, halve on failure, and land on every target.
    Each point is certified (fine-grid ODE residual and ``max |g|``) and
    passes the declaration's admissibility check.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    w0 : ndarray, shape (n,)
        A solution at ``p0`` (it is certified as the first point).
    p0 : sequence of float
        Its parameter values.
    k : int or str
        The continuation parameter (index or name).
    targets : sequence of float
        Values of ``p_k`` to reach, in order (monotone, starting anywhere).
    options : ContinuationOptions, optional
        Step control.
    tolerance : Tolerance, optional
        Convergence and certification.

    Returns
    -------
    NaturalResult
        One certified point per target.

    Raises
    ------
    ContinuationFailed
        If a target cannot be reached or a point fails its certificate.
    """
    k = tr.problem.parameter_index(k)
    opts = options or ContinuationOptions()
    tol = tolerance or Tolerance()
    name = tr.problem.parameters[k]
    nc = tr.newton(NewtonOptions(tol=min(opts.newton.tol, tol.constraints), max_iter=opts.newton.max_iter))
    p = tuple(float(v) for v in p0)

    def certified(w, value):
        pv = with_value(p, k, value)
        ode, viol = tr.certify(w, *pv)
        res = max(float(np.max(ode)), viol)
        bad = tr.admissible(w, *pv)
        if not (res <= tol.residual and viol <= tol.constraints) or bad:
            return None, res, bad or f"certificate {res:.3g} above tolerance"
        return w, res, ""

    w, res, bad = certified(np.asarray(w0, dtype=float), p[k])
    if w is None:
        raise ContinuationFailed(f"{tr.problem.name}: the start at {name}={p[k]:g} is not a solution ({bad})")
    pred = Predictor()
    value, dw = p[k], None
    h = opts.initial_step
    out_w, out_r, out_i = [], [], []
    for target in targets:
        target = float(target)
        total = 0
        while value != target:
            rest = target - value
            step = math.copysign(min(h, abs(rest)), rest)
            nxt = target if abs(step) >= abs(rest) - 1e-9 * max(1.0, abs(target)) else value + step
            guess = pred.predict_at(value, w, dw, nxt, lambda: nc.tangent(w, *with_value(p, k, value),
                                                                            refactor=True)[:, k])
            r = nc.solve_certified(guess, *with_value(p, k, nxt), tangent=not pred.tangent_free, k=k)
            total += r.iterations
            new, res, _ = certified(r.w, nxt) if r.converged else (None, math.nan, "")
            if new is None:
                h = abs(step) / 2
                if h < opts.min_step:
                    raise ContinuationFailed(f"{tr.problem.name}: could not reach {name}={target:.10g} from "
                                             f"{name}={value:.10g} (Newton: {r.reason}, max|g|={r.violation:.3g})")
                continue
            w, dw, value = new, r.tangent, nxt
            pred._push(value, w, dw)
            if r.iterations <= opts.easy_iterations:
                h = min(max(h, abs(step)) * opts.grow, opts.max_step)
        out_w.append(w.copy())
        out_r.append(res)
        out_i.append(total)
    return NaturalResult(np.array([float(t) for t in targets]), np.array(out_w), np.array(out_r),
                         np.array(out_i, dtype=int), name, tol)
