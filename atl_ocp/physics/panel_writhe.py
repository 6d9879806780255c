"""The writhe of a piecewise-polynomial closed curve by panel quadrature: :func:`writhe_piecewise_polynomial`.

The rule is :func:`atl_ocp.physics.rod.writhe_gauss`'s, node for node and weight for weight
(Gauss-Legendre tensor rules for panels apart, the triangle rule for a panel with itself,
Duffy's rule for neighbours, on the panels of :func:`~atl_ocp.physics.rod.balanced_panels`);
only the evaluation differs. Where the curve is a polynomial of degree at most ``degree``
on every panel (a collocation solution's centreline, whose panels are its intervals), its
position and tangent are sampled at ``degree + 1`` Chebyshev points of each panel and every
node's value is their Lagrange interpolant -- exact for such a curve, so one small matrix
product replaces the evaluation of the curve at each of the rule's ``218`` nodes per panel
(``order = 8``). The far rule's kernel is symmetric in its two nodes: it is formed on the
blocks on and above the diagonal alone, a block of panels at a time (a block fits the cache,
the whole matrix does not). Pure functions with no grid.
"""

from __future__ import annotations

import functools
import math
from typing import Callable, Sequence

import numpy as np

from atl_ocp.physics.rod import _gauss_01, balanced_panels

__all__ = ["writhe_piecewise_polynomial"]

#: Panels per block of the far rule (16 panels x 8 nodes by the columns: about 0.6 MB of kernel at 70 panels).
_BLOCK = 16


def _lagrange(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``L[i, k]``: the Lagrange basis of ``nodes`` (index k) at the points ``x`` (index i)."""
    L = np.ones((len(x), len(nodes)))
    for k, xk in enumerate(nodes):
        for j, xj in enumerate(nodes):
            if j != k:
                L[:, k] *= (x - xj) / (xk - xj)
    return L


@functools.lru_cache(maxsize=16)
def _rule(degree: int, o: int, m: int) -> tuple:
    """The rule's nodes in a panel's own coordinate ``u`` in [0, 1), as the Lagrange basis of the panel's
    ``degree + 1`` Chebyshev points there: ``(cheb, L, {name: (first, last)}, p, q, wpq, wg)`` (computed once).

    Far nodes; a panel with itself (t > s: ``u_s = (1 - q) p``, ``u_t = u_s + q``); panel k and the next
    meeting at k's end: ``s = 1 - rho`` in k, ``t = rho v`` in k + 1, and ``s = 1 - rho v`` in k, ``t = rho``
    in k + 1 (``rho = p``, ``v = q``)."""
    x, wg = _gauss_01(o)
    y, wy = _gauss_01(m)
    p, q = (v.ravel() for v in np.meshgrid(y, y, indexing="ij"))
    wpq = np.outer(wy, wy).ravel()
    local = {"far": x, "self_s": (1.0 - q) * p, "self_t": (1.0 - q) * p + q, "end": 1.0 - y, "end_pq": 1.0 - p * q,
             "start_pq": p * q, "start": y}
    cheb = 0.5 * (1.0 - np.cos((2.0 * np.arange(degree + 1) + 1.0) * math.pi / (2.0 * (degree + 1))))
    bounds = np.cumsum([0] + [len(v) for v in local.values()])
    cut = {name: (int(bounds[i]), int(bounds[i + 1])) for i, name in enumerate(local)}
    return cheb, _lagrange(cheb, np.concatenate(list(local.values()))), cut, p, q, wpq, wg


def _kernel(ra: np.ndarray, da: np.ndarray, rb: np.ndarray, db: np.ndarray) -> np.ndarray:
    """``(r_a' x r_b') . (r_a - r_b) / |r_a - r_b|^3`` over the last axis (written out: ``np.cross`` costs more)."""
    d0, d1, d2 = (ra[..., i] - rb[..., i] for i in range(3))
    num = ((da[..., 1] * db[..., 2] - da[..., 2] * db[..., 1]) * d0
           + (da[..., 2] * db[..., 0] - da[..., 0] * db[..., 2]) * d1
           + (da[..., 0] * db[..., 1] - da[..., 1] * db[..., 0]) * d2)
    r2 = d0 * d0 + d1 * d1 + d2 * d2
    return num / (r2 * np.sqrt(r2))


def writhe_piecewise_polynomial(curve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], edges: Sequence[float],
                                degree: int, order: int = 8, near_order: int | None = None) -> float:
    """Writhe of a closed curve that is a polynomial of degree at most ``degree`` between consecutive ``edges``.

    The value of :func:`atl_ocp.physics.rod.writhe_gauss` ``(curve, edges, order, near_order)`` (the same
    rule; equal to round-off, ``tests/test_ribbon.py`` checks 1e-13 on the Sadowsky loops), computed from
    ``degree + 1`` samples of the curve per panel.

    Parameters
    ----------
    curve : callable
        ``curve(s) -> (r, dr)``: points and tangents ``dr/ds``, arrays of shape ``(len(s), 3)``, for ``s``
        strictly inside the panels (never called on an edge).
    edges : sequence of float
        Increasing ends of the polynomial pieces, ``edges[-1]`` the same point as ``edges[0]``.
    degree : int
        Largest degree of a piece, 1 to 20 (a piece of higher degree would be interpolated, not reproduced).
    order, near_order : int
        As :func:`~atl_ocp.physics.rod.writhe_gauss` (2 to 30; ``near_order`` default ``order - 1``, at least 2).

    Returns
    -------
    float
    """
    if near_order is None and isinstance(order, (int, np.integer)) and not isinstance(order, bool):
        near_order = max(2, int(order) - 1)
    for label, value, lo, hi in (("order", order, 2, 30), ("near_order", near_order, 2, 30), ("degree", degree, 1, 20)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise ValueError(f"{label} must be an integer in [{lo}, {hi}], got {value!r}")
    e = balanced_panels(edges)
    a, h = e[:-1], np.diff(e)
    n, m, o = len(h), int(near_order), int(order)
    cheb, L, cut, p, q, wpq, wg = _rule(int(degree), o, m)
    R, D = curve((a[:, None] + h[:, None] * cheb[None, :]).ravel())
    samples = np.concatenate([np.asarray(R, dtype=float), np.asarray(D, dtype=float)], axis=1)
    # (panel, node, r and dr): one matrix product (einsum does not reach BLAS here)
    vals = (L @ samples.reshape(n, len(cheb), 6).transpose(1, 0, 2).reshape(len(cheb), 6 * n)).reshape(-1, n, 6)
    vals = vals.transpose(1, 0, 2)
    at = {name: (vals[:, i0:i1, :3], vals[:, i0:i1, 3:]) for name, (i0, i1) in cut.items()}
    nxt = (np.arange(n) + 1) % n
    # a panel with itself, twice (the triangle t > s); Jacobian h^2 (1 - q)
    (rs, ds), (rt, dt) = at["self_s"], at["self_t"]
    self_part = float(np.sum(_kernel(rs, ds, rt, dt) * (h[:, None] ** 2 * ((1.0 - q) * wpq)[None, :])))
    # neighbours, twice (Duffy about their common end); Jacobian h_k h_k+1 rho
    r1, d1 = (v.reshape(n, m, 1, 3).repeat(m, axis=2).reshape(n, m * m, 3) for v in at["end"])
    r1t, d1t = (v[nxt] for v in at["start_pq"])
    r2, d2 = at["end_pq"]
    r2t, d2t = (v[nxt].reshape(n, m, 1, 3).repeat(m, axis=2).reshape(n, m * m, 3) for v in at["start"])
    w_adj = (h * h[nxt])[:, None] * (p * wpq)[None, :]
    adjacent = float(np.sum((_kernel(r1, d1, r1t, d1t) + _kernel(r2, d2, r2t, d2t)) * w_adj))
    far = _far(at["far"][0].reshape(-1, 3), at["far"][1].reshape(-1, 3), (h[:, None] * wg[None, :]).ravel(), n, o)
    return (far + 2.0 * self_part + 2.0 * adjacent) / (4.0 * math.pi)


def _far(r: np.ndarray, d: np.ndarray, wf: np.ndarray, n: int, o: int) -> float:
    """``sum_ab wf_a wf_b K_ab`` over far nodes of panels neither the same nor neighbours (cyclically), ``K`` the
    Gauss kernel ``((r_a x d_a) . d_b + d_a . (r_b x d_b)) / |r_a - r_b|^3`` (symmetric): the blocks of
    :data:`_BLOCK` panels on and above the diagonal, those above twice."""
    r = r - r.mean(axis=0)
    A = np.cross(r, d)
    sq = np.sum(r * r, axis=1)
    sq, one = sq[:, None], np.ones((len(sq), 1))
    # |r_a - r_b|^2 = sq_a + sq_b - 2 r_a . r_b and the numerator A_a . d_b + d_a . A_b, each one matrix product
    left_r, right_r = np.concatenate([r, sq, one], axis=1), np.concatenate([-2.0 * r, one, sq], axis=1)
    left_n, right_n = np.concatenate([A, d], axis=1), np.concatenate([d, A], axis=1)
    near = np.array([-1, 0, 1] * _BLOCK)
    total = 0.0
    for b0 in range(0, n, _BLOCK):
        b1 = min(n, b0 + _BLOCK)
        i0, i1 = b0 * o, b1 * o
        den = left_r[i0:i1] @ right_r[i0:].T
        num = left_n[i0:i1] @ right_n[i0:].T
        with np.errstate(divide="ignore", invalid="ignore"):  # a node with itself: 0 up to round-off (zeroed below)
            root = np.sqrt(den)
            den *= root
            K = np.divide(num, den, out=num)
        # the same or neighbouring panels (their own rules): rows of panel k, columns of k - 1, k, k + 1
        K4 = K.reshape(b1 - b0, o, -1, o)  # (row panel, node, column panel from b0, node)
        rows = np.repeat(np.arange(b0, b1), 3)
        cols = (rows + near[:len(rows)]) % n - b0
        keep = (cols >= 0) & (cols < K4.shape[2])
        K4[rows[keep] - b0, :, cols[keep], :] = 0.0
        wr = wf[i0:i1] @ K
        total += float(wr[:i1 - i0] @ wf[i0:i1]) + 2.0 * float(wr[i1 - i0:] @ wf[i1:])
    return total
