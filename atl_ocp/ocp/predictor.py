"""The natural continuation's predictor: polynomial extrapolation of the last points of a family."""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from atl_ocp.ocp.collocation import lagrange_basis

__all__ = ["Predictor", "hermite_weights", "lagrange_checked", "HISTORY"]


#: Number of points the predictor keeps (see :meth:`Predictor.predict`).
HISTORY = 6


def lagrange_checked(nodes: Sequence[float], x: float) -> tuple[np.ndarray, bool]:
    """Lagrange weights on ``nodes`` at ``x`` (``p(x) = sum_i c_i f(x_i)``) and whether they are usable.

    Usable: finite and summing in absolute value to at most 256 (63 for an extrapolation by one of six
    equal steps). Coincident nodes (not reachable from the continuation's steps) are not usable.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        c = lagrange_basis(np.asarray(nodes, dtype=float), x)[0][0]
    return c, bool(np.all(np.isfinite(c)) and np.sum(np.abs(c)) <= 256.0)


def hermite_weights(nodes: Sequence[float], x: float) -> tuple[np.ndarray, np.ndarray]:
    """Weights of Hermite interpolation on ``nodes`` at ``x``: ``p(x) = sum_i a_i f(x_i) + b_i f'(x_i)``.

    With ``l_i`` the Lagrange basis on the nodes, ``a_i = (1 - 2 l_i'(x_i) (x - x_i)) l_i(x)^2`` and
    ``b_i = (x - x_i) l_i(x)^2``; exact for polynomials of degree ``2 len(nodes) - 1``.
    """
    nodes = np.asarray(nodes, dtype=float)
    l2 = lagrange_basis(nodes, x)[0][0] ** 2
    dl = np.diag(lagrange_basis(nodes, nodes)[1])  # l_i'(x_i)
    return (1.0 - 2.0 * dl * (x - nodes)) * l2, (x - nodes) * l2


class Predictor:
    """The last points of a family (a ring) and the predictor built on them.

    Call :meth:`_reset_history` before use (the constructor does), push the
    solved points with :meth:`push` and predict with :meth:`predict_at`.
    """

    def __init__(self) -> None:
        self._reset_history()

    def _reset_history(self) -> None:
        # the last points (rows of HW, a ring; values oldest first) and their tangents dw/dp (rows of
        # HT where known: the corrector returns none when the predictor needs none)
        self.pd: list[float] = []
        self.slots: list[int] = []
        self.has_t: list[bool] = [False] * HISTORY
        self.HW: np.ndarray | None = None
        self.HT: np.ndarray | None = None
        self.c = np.zeros(HISTORY)
        self._weights: dict = {}  # predictor weights by normalised node positions (equal steps repeat them)
        self.tangent_free = False  # whether the last prediction used no tangent

    def push(self, value: float, w: np.ndarray, dw: np.ndarray | None, reset: bool = False) -> None:
        if self.HW is None:
            self.HW, self.HT = np.empty((HISTORY, len(w))), np.empty((HISTORY, len(w)))
        if reset:
            self.pd.clear()
            self.slots.clear()
            self.has_t = [False] * HISTORY
        if len(self.pd) == HISTORY:
            self.pd.pop(0)
            slot = self.slots.pop(0)
        else:
            slot = len(self.pd)
        self.HW[slot] = w
        self.has_t[slot] = dw is not None
        if dw is not None:
            self.HT[slot] = dw
        self.pd.append(value)
        self.slots.append(slot)

    def _cached(self, key: tuple, make: Callable[[], Any]) -> Any:
        out = self._weights.get(key)
        if out is None:
            out = self._weights[key] = make()
        return out

    def extrapolate(self, value0: float, w0: np.ndarray, value: float, degree: int = HISTORY - 1) -> np.ndarray:
        """Predictor at ``value`` from the last points' values alone (no tangents): Lagrange extrapolation.

        The polynomial through as many of the last points (at most
        ``degree + 1``) as keep the extrapolation weights usable
        (:func:`lagrange_checked`), down to the secant through two; the last
        point itself when it is the only one.
        For families whose tangent is not to be trusted (near a singular
        Jacobian, as at a symmetry).
        """
        if not self.pd or self.pd[-1] != value0:
            self.push(value0, w0, None, reset=True)
        self.tangent_free = True
        for m in range(min(len(self.pd), degree + 1), 1, -1):
            nodes = self.pd[-m:]
            h1 = nodes[-1] - nodes[-2]
            if h1 != 0.0:
                # as in predict_at: the weights depend on the nodes relative to the last one in units of the
                # last step, so a curve's equal steps compute them once (lagrange_basis costs ~0.5 ms a call)
                inv, last = 1.0 / h1, nodes[-1]
                key = ("values",) + tuple(round((x - last) * inv, 12) for x in nodes[:-1]) + (
                    round((value - last) * inv, 12),)
                c, ok = self._cached(key, lambda: lagrange_checked(list(key[1:-1]) + [0.0], key[-1]))
            else:
                c, ok = lagrange_checked(nodes, value)
            if ok:
                return np.dot(c, self.HW[self.slots[-m:]])
        return np.array(w0, dtype=float, copy=True)

    def predict_at(self, value0: float, w0: np.ndarray, dw: np.ndarray | None, value: float,
                   tangent: Callable[[], np.ndarray]) -> np.ndarray:
        """Predictor at ``value`` from the last points, the last being ``(value0, w0)`` with tangent ``dw``.

        ``tangent_free`` says afterwards whether it used a tangent. In order
        of preference:

        1. the polynomial of degree 5 through the last six points, when its
           extrapolation weights sum in absolute value to at most 256 (63 on
           equal steps), so it does not amplify the points' errors much; it
           needs no tangent, so the corrector can skip it;
        2. Hermite through the last points and their tangents, when the
           corrector returned them (before six points are known): degree 5
           through three when they and ``value`` are nearly equally spaced
           (steps within a factor 2 of each other), else the cubic through
           the last two for an extrapolation at most three times the length
           of its interval (beyond that its cubic term amplifies the error of
           the interval's ends);
        3. the tangent ``w + (value - value0) dw`` (from ``tangent()`` if the
           corrector returned none, and kept for a retry).
        """
        if not self.pd or self.pd[-1] != value0:
            self.push(value0, w0, dw, reset=True)
        pd, k, slots = self.pd, len(self.pd), self.slots
        step = value - value0
        self.tangent_free = False
        h1 = pd[-1] - pd[-2] if k >= 2 else 0.0
        if k == HISTORY and h1 > 0:
            # the weights depend on the nodes relative to the last one, in units of the last step (the
            # fifth node is at -1 by that unit, the last at 0)
            inv, last = 1.0 / h1, pd[-1]
            key = (round((pd[0] - last) * inv, 12), round((pd[1] - last) * inv, 12),
                   round((pd[2] - last) * inv, 12), round((pd[3] - last) * inv, 12), round(step * inv, 12))
            lw, ok = self._cached(key, lambda: lagrange_checked(list(key[:4]) + [-1.0, 0.0], key[4]))
            if ok:
                c = self.c
                for j, slot in enumerate(slots):  # the ring's rows are in slot order
                    c[slot] = lw[j]
                self.tangent_free = True
                return np.dot(c, self.HW)
        have = [self.has_t[sl] for sl in slots]
        if k >= 3 and all(have[-3:]) and 0.5 * h1 <= pd[-2] - pd[-3] <= 2.0 * h1 and 0.5 * h1 <= step <= 2.0 * h1:
            use = slots[-3:]  # the quintic through three points
            key = (round((pd[-3] - pd[-1]) / h1, 12), round(step / h1, 12))
        elif k >= 2 and all(have[-2:]) and h1 > 0 and step <= 3.0 * h1:
            use = slots[-2:]  # the cubic through two
            key = (round(step / h1, 12),)
        else:
            use = None
        if use is not None:
            # nodes relative to the last one, in units of the last step (the one before is at -1)
            a, b = self._cached(key, lambda: hermite_weights(list(key[:-1]) + [-1.0, 0.0], key[-1]))
            out = 0.0
            for j, slot in enumerate(use):
                out = out + a[j] * self.HW[slot] + (b[j] * h1) * self.HT[slot]
            return out
        if dw is None:
            if self.has_t[slots[-1]]:  # factorised for an earlier try from this point
                dw = self.HT[slots[-1]]
            else:
                dw = tangent()
                self.HT[slots[-1]], self.has_t[slots[-1]] = dw, True
        return w0 + step * dw


