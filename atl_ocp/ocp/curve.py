"""A solution's states along a chain of phases as one piecewise polynomial of arc length.

The collocation solution is a polynomial of degree ``d`` on each interval of
each phase; :func:`piecewise_curve` gives those polynomials (evaluated by
Horner's rule) and their derivatives for a chain of phases laid end to end in
arc length, e.g. a closed centreline for
:func:`atl_ocp.physics.rod.writhe_gauss`, whose panels are then the
collocation intervals (where the curve is smooth). Which phases, in which
order, over which lengths and which columns is the declaration's to say.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from atl_ocp.ocp.collocation import PhaseGrid

__all__ = ["piecewise_curve"]


def piecewise_curve(pieces: Sequence[tuple[PhaseGrid, float, float]], w: np.ndarray,
                    columns: slice = slice(0, 3)) -> tuple[Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                                                           np.ndarray]:
    """The states ``columns`` of the phases ``pieces`` as one function of arc length, and its intervals' ends.

    Parameters
    ----------
    pieces : sequence of (PhaseGrid, start, length)
        The phases in order, each over ``[start, start + length]`` of arc
        length (``length > 0``; the next piece starts where it ends).
    w : ndarray
        The decision vector.
    columns : slice
        The states returned (default the first three: a position).

    Returns
    -------
    curve : callable
        ``curve(s) -> (z, dz/ds)``, arrays of shape ``(len(s), ncols)``, for
        ``s`` in ``[pieces[0].start, end)`` (a value beyond the ends takes the
        nearest interval's polynomial).
    edges : ndarray
        The ends of every collocation interval of every piece, increasing, the
        last one the chain's end.

    Raises
    ------
    ValueError
        If ``pieces`` is empty or a length is not positive.
    """
    if not pieces:
        raise ValueError("piecewise_curve needs at least one piece")
    degree = max(ph.mesh.degree for ph, _, _ in pieces)
    starts, widths, coefs = [], [], []
    end = None
    for ph, start, length in pieces:
        if not length > 0:
            raise ValueError(f"piece {ph.name} has length {length!r}; lengths must be positive")
        N, d = ph.mesh.intervals, ph.mesh.degree
        vals = ph.values(w)[:, columns]
        idx = np.arange(N)[:, None] * (d + 1) + np.arange(d + 1)[None, :]
        V = np.vander(ph.nodes, d + 1, increasing=True)  # the interval's polynomial in monomials of t in [0, 1]
        c = np.zeros((N, degree + 1, vals.shape[1]))
        c[:, :d + 1] = np.linalg.solve(V[None], vals[idx])
        coefs.append(c)
        starts.append(start + length * np.arange(N) / N)
        widths.append(np.full(N, length / N))
        end = start + length
    C = np.concatenate(coefs).transpose(1, 0, 2)  # (degree + 1, intervals, ncols)
    nc = C.shape[2]
    # the values' and the derivatives' coefficients side by side, stepped together by one Horner's rule
    # (the derivative's top coefficient is 0), interval first: one gather for every power and both
    K = np.zeros((C.shape[1], degree + 1, 2 * nc))  # (interval, power, column)
    K[:, :, :nc] = C.transpose(1, 0, 2)
    K[:, :degree, nc:] = (C[1:] * np.arange(1, degree + 1)[:, None, None]).transpose(1, 0, 2)
    a, h = np.concatenate(starts), np.concatenate(widths)

    def curve(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=float)
        j = np.clip(np.searchsorted(a, s, side="right") - 1, 0, len(a) - 1)
        t = ((s - a[j]) / h[j])[:, None]
        G = K[j]  # every point's coefficients at once (a gather per power cost 1.5 times as much)
        y = G[:, degree].copy()
        for i in range(degree - 1, -1, -1):
            y *= t
            y += G[:, i]
        return y[:, :nc], y[:, nc:] / h[j][:, None]

    return curve, np.r_[a, end]
