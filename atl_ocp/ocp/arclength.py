"""The pseudo-arclength corrector: one Newton iteration for every system the engine follows.

A system (:class:`FamilySystem` for ``g(w, p) = 0`` in ``X = (w, p_k)``; the
fold system of :mod:`atl_ocp.ocp.folds` in ``X = (w, p_k, p_j)``) supplies its
residual, the factorisation of its Jacobian bordered by one more row, and
its acceptance test. :func:`correct` appends the arclength condition
``sum(theta t (X - X0)) = h`` (or pins the followed coordinate to a value, to
land on a bound) and runs Newton with chord steps; :func:`tangent` and
:func:`refine_fold` are the tangent and the fold's location on the same
factorisations. Nothing here knows which problem a system comes from.
"""

from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np

from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription

__all__ = ["System", "FamilySystem", "Arclength", "scaled_weights", "correct", "tangent", "refine_fold", "with_value"]


def with_value(p: Sequence[float], k: int, value: float) -> tuple[float, ...]:
    """The parameter values ``p`` with ``p[k]`` replaced by ``value``."""
    out = list(p)
    out[k] = value
    return tuple(out)


def scaled_weights(w0: np.ndarray, extra: int = 1) -> np.ndarray:
    """Weights of the arclength norm on ``X = (w, p)`` (``p``: the parameters followed).

    Each unknown is measured relative to its size at the start
    (``max(1, |w_i|)``) and averaged over the ``n`` unknowns; each of the
    ``extra`` parameters counts with weight 1. So a unit step changes the
    state by about one part in one (rms) or a parameter by one, whichever
    the family does.
    """
    n = len(w0)
    scale = np.maximum(1.0, np.abs(w0))
    return np.r_[1.0 / (n * scale * scale), np.ones(extra)]


class System(Protocol):
    """What :func:`correct` needs of a system ``F(X) = 0`` of ``m`` equations in ``m + 1`` unknowns."""

    m: int  #: number of equations
    follow: int  #: index in X of the followed coordinate (the parameter whose folds are looked for)
    theta: np.ndarray  #: weights of the arclength norm, shape (m + 1,)

    def residual(self, X: np.ndarray) -> np.ndarray: ...  # noqa: D102, E704

    def factorise(self, X: np.ndarray, row: np.ndarray): ...  # noqa: D102, E704  (``[dF/dX; row]``, has .solve)

    def accept(self, X: np.ndarray) -> tuple[str, float, float]: ...  # noqa: D102, E704  (why not, residual, viol)

    def residual_scale(self, X: np.ndarray) -> np.ndarray | float: ...  # noqa: D102, E704  (what r is divided by)


class FamilySystem:
    """The family ``g(w, p) = 0`` of a transcription in ``X = (w, p_k)`` (the other parameters fixed).

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    newton : NewtonCorrector
        Its corrector (residuals and bordered factorisations).
    p : sequence of float
        Parameter values (``p[k]`` is replaced by ``X[n]``).
    k : int
        The followed parameter.
    theta : ndarray, shape (n + 1,)
        Weights of the arclength norm.
    tol : Tolerance
        The acceptance test's tolerances.
    """

    def __init__(self, tr: Transcription, newton, p: Sequence[float], k: int, theta: np.ndarray,
                 tol: Tolerance) -> None:
        self.tr, self.nc, self.p, self.k, self.theta, self.tol = tr, newton, tuple(p), k, theta, tol
        self.m = self.follow = tr.n

    def params(self, X: np.ndarray) -> tuple[float, ...]:
        """The parameter values at ``X``."""
        return with_value(self.p, self.k, float(X[self.m]))

    def residual_scale(self, X: np.ndarray) -> float:
        """1: the transcription's residuals are already scaled (its equations are of order one)."""
        return 1.0

    def residual(self, X: np.ndarray) -> np.ndarray:
        """``g(w, p)`` at ``X``."""
        return self.nc.residual(X[:self.m], *self.params(X))

    def factorise(self, X: np.ndarray, row: np.ndarray):
        """LU of ``[[dg/dw, dg/dp_k], [row]]`` at ``X``."""
        return self.nc.factorise(self.nc.bordered(X[:self.m], self.params(X), row, self.k))

    def accept(self, X: np.ndarray) -> tuple[str, float, float]:
        """The transcription's acceptance test at ``X`` (:meth:`~atl_ocp.ocp.transcription.Transcription.accept`)."""
        a = self.tr.accept(X[:self.m], self.params(X), self.tol)
        if a.ok:
            return "", a.residual, a.violation
        return self.tr.admissible(X[:self.m], *self.params(X)) or "fine-grid residual above tolerance", a.residual, \
            a.violation


def norm(system: System, v: np.ndarray) -> float:
    """The weighted norm of ``v``."""
    return float(np.sqrt(np.sum(system.theta * v * v)))


def tangent(system: System, X: np.ndarray, t_prev: np.ndarray, lu=None) -> np.ndarray:
    """Unit tangent at ``X`` oriented along ``t_prev`` (``lu``: a bordered factorisation to reuse)."""
    if lu is None:
        lu = system.factorise(X, system.theta * t_prev)
    e = np.zeros(system.m + 1)
    e[-1] = 1.0
    t = lu.solve(e)
    t /= norm(system, t)
    if np.sum(system.theta * t * t_prev) < 0:
        t = -t
    return t


def correct(system: System, X0: np.ndarray, t: np.ndarray, h: float, conv: float, max_iter: int = 8,
            fix: float | None = None):
    """Newton on ``F = 0`` and the arclength condition ``sum(theta t (X - X0)) = h``, from ``X0 + h t``.

    With ``fix``, the last equation pins the followed coordinate to ``fix``
    instead (from the same predictor). A factorisation is kept for the next
    step while each step cuts the residual at least tenfold (chord steps).
    Converged at ``max |r| <= conv`` after at least one step (``r`` divided
    by the system's ``residual_scale(X0)``). Returns
    ``(X, iterations, lu)`` with the last factorisation (of an iterate a few
    chord steps from ``X`` at most), or ``(None, iterations, None)``.
    """
    m, theta = system.m, system.theta
    row = theta * t
    if fix is not None:
        row = np.zeros(m + 1)
        row[system.follow] = 1.0
    X = X0 + h * t
    scale = system.residual_scale(X0)
    lu, prev = None, math.inf
    for it in range(max_iter + 1):
        last = (X[system.follow] - fix) if fix is not None else np.sum(row * (X - X0)) - h
        r = np.r_[system.residual(X), last]
        viol = float(np.max(np.abs(r) / scale)) if np.all(np.isfinite(r)) else math.inf
        if not math.isfinite(viol):
            return None, it, None
        if viol <= conv and it > 0:
            return X, it, lu
        if it == max_iter:
            return None, it, None
        if lu is not None and not viol <= 0.1 * prev:
            lu = None  # too slow for a kept factorisation: refactorise here
        if lu is None:
            try:
                lu = system.factorise(X, row)
            except RuntimeError:
                return None, it, None
        prev = viol
        X = X - lu.solve(r)
    return None, max_iter, None  # pragma: no cover  (the loop returns at it == max_iter)


def refine_fold(system: System, X0: np.ndarray, t0: np.ndarray, h: float, conv: float,
                max_iter: int = 8) -> np.ndarray:
    """Locate the fold between ``X0`` and the step ``h`` beyond it: zero of the tangent's followed component."""
    j = system.follow
    sign = 1.0 if t0[j] > 0 else -1.0
    # regula falsi (Illinois) on f(s) = t_j at arclength s from X0; f(0) > 0 > f(h)
    lo, hi = 0.0, h
    f_lo = sign * t0[j]
    Y, _, _ = correct(system, X0, t0, h, conv, max_iter)
    f_hi = sign * tangent(system, Y, t0)[j] if Y is not None else -f_lo
    best, side = (Y if Y is not None else X0), 0
    for _ in range(40):
        mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        Y, _, _ = correct(system, X0, t0, mid, conv, max_iter)
        if Y is None:
            hi, f_hi = mid, -abs(f_lo)
            continue
        best = Y
        f = sign * tangent(system, Y, t0)[j]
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


class Arclength:
    """The engine's pseudo-arclength method on a system: steps for :func:`~atl_ocp.ocp.engine.run`, folds located and passed.

    Parameters
    ----------
    system : System
        What is followed.
    X0, t0 : ndarray
        The start (accepted) and the unit tangent there, oriented the way to go.
    opts : ContinuationOptions
        Iteration counts.
    conv : float
        The corrector's convergence threshold (``max |r|``).
    bounds : (float, float)
        Range of the followed coordinate.
    record : callable
        ``record(X, corrector, iterations, residual, violation)`` for each accepted point.
    stop : callable, optional
        ``stop(X) -> str``: a reason to end at an accepted point.
    stop_at_fold : bool
        End at the first fold (at the refined fold point) instead of passing it.
    refine_folds : bool
        Locate each fold (else only its index is recorded).
    land : bool
        When a step leaves ``bounds``, land on the bound (the followed
        coordinate pinned there) and end; else end without that point.
    on_accept : callable, optional
        Called with each accepted ``X`` before its tangent (a system may refresh its data).
    """

    def __init__(self, system, X0, t0, opts, conv, bounds, record, stop=None, stop_at_fold=False,
                 refine_folds=True, land=True, on_accept=None, describe=None) -> None:
        self.s, self.X, self.t, self.opts, self.conv = system, X0, t0, opts, conv
        self.lo, self.hi = bounds
        self.record, self.stop, self.stop_at_fold, self.refine, self.land = record, stop, stop_at_fold, refine_folds, land
        self.on_accept = on_accept
        self.describe = describe or (lambda v, digits=10: f"{v:.{digits}g}")
        self.folds: list = []  # (X at the fold or None, index of the point after which it lies)
        self.failed, self.why, self.count = 0, "", 0
        self.new, self.kind, self.bound = None, "", math.nan

    def done(self) -> str:
        return ""

    def attempt(self, h: float):
        Y, it, lu = correct(self.s, self.X, self.t, h, self.conv, self.opts.arclength_iterations)
        if Y is None:
            self.why = "corrector did not converge"
            return False, h, it
        bad, res, viol = self.s.accept(Y)
        if bad:
            self.why = bad
            return False, h, it
        self.new = (Y, it, lu, res, viol, h)
        return True, h, it

    def exhausted(self, h: float) -> str:
        j = self.s.follow
        kind = "certification" if ("residual" in self.why or "certificate" in self.why) else "convergence"
        self.kind = "loss"
        return f"loss of {kind} at {self.describe(self.X[j], 8)} ({self.why})"

    def advance(self) -> str:
        Y, it, lu, res, viol, h = self.new
        j = self.s.follow
        if not self.lo <= Y[j] <= self.hi:
            bound = self.bound = self.hi if Y[j] > self.hi else self.lo
            if self.land:
                hb = h * (bound - self.X[j]) / (Y[j] - self.X[j])
                Yb, itb, _ = correct(self.s, self.X, self.t, hb, self.conv, self.opts.arclength_iterations,
                                         fix=bound)
                if Yb is not None:
                    bad, rb, vb = self.s.accept(Yb)
                    if not bad:
                        if self.on_accept is not None:
                            self.on_accept(Yb)
                        self.record(Yb, "bound", itb, rb, vb)
            self.kind = "bounds"
            return f"left the bounds at {self.describe(bound)}"
        if self.on_accept is not None:
            self.on_accept(Y)
        tn = tangent(self.s, Y, self.t, lu)  # from the corrector's last factorisation: enough for a predictor
        if tn[j] * self.t[j] < 0 or abs(tn[j]) < 0.1 * abs(self.t[j]):
            # near a turn (the component changes sign or falls fast) decide on the tangent factorised at Y
            tn = tangent(self.s, Y, self.t)
        if tn[j] * self.t[j] < 0:
            if self.refine:
                Xf = refine_fold(self.s, self.X, self.t, h, self.conv, self.opts.arclength_iterations)
                self.folds.append((Xf, self.count))
                if self.stop_at_fold:
                    self.kind = "fold"
                    return f"fold of the family at {self.describe(Xf[j])}"
            else:
                self.folds.append((None, self.count))
        self.X, self.t = Y, tn
        self.count += 1
        self.record(Y, "arclength", it, res, viol)
        if self.stop is not None:
            self.kind = "stop"
            return self.stop(Y)
        return ""
