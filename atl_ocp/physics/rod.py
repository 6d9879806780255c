"""Kirchhoff rod physics for the twisted loop: quaternion frames, equilibrium equations, energy, writhe.

Pure functions with no grid. The quaternion and right-hand-side functions
work on floats, NumPy arrays and CasADi symbols alike (pass ``lib=casadi``);
:func:`writhe_polygon` is numerical (NumPy).

Conventions (non-dimensional: lengths by L, moments by K/L, forces by K/L^2)

- Directors: ``d1`` normal to the strip's face, ``d2`` across its width,
  ``d3`` the tangent (``d1 x d2 = d3``). The frame is the rotation
  ``R(q) = [d1 d2 d3]`` of a unit quaternion ``q = (q0, q1, q2, q3)``
  (scalar first), body to space.
- Curvature-twist vector ``u`` in the body frame: ``d_i' = (R u) x d_i``;
  ``u2`` is the strip's easy bending (stiffness K = 1), ``u1`` its in-plane
  bending (stiffness ``beta``), ``u3`` its twist (stiffness ``c``).
- Kinematics: ``r' = d3``, ``q' = (1/2) q * (0, u)``. Statics: the internal
  force ``n`` (space frame) and the moment ``m = R M`` with body components
  ``M = k (beta u1, u2, c u3)`` (``k`` = 2 for the glued bilayer at zero
  thickness, 1 for one layer) satisfy ``n' = 0`` and ``m' + d3 x n = 0``,
  i.e. ``M' = -u x M - e3 x (R^T n)``.

These are the optimality conditions of the optimal-control problem
"minimise the elastic energy ``int W(u) ds`` subject to the kinematics",
with ``u`` the control: Pontryagin's Hamiltonian
``H = n . d3 + <p_q, q * (0, u)/2> - W(u)`` is stationary in ``u`` when
``M = dW/du`` (``M`` the body moment carried by the costate ``p_q`` of ``q``)
and the costate of ``r`` is the force ``n`` (constant because ``H`` does
not depend on ``r``).
"""

from __future__ import annotations

import functools
import math
from typing import Any, Callable, Sequence

import numpy as np

__all__ = [
    "STATES",
    "writhe_polygon_exact",
    "writhe_gauss",
    "balanced_panels",
    "quat_mul",
    "quat_conj",
    "rotation",
    "axis_angle",
    "rhs",
    "curvature",
    "energy_density",
    "default_beta",
    "default_c",
    "writhe_polygon",
    "writhe",
    "Q_START",
]

#: States of one rod phase: position, frame quaternion, force (space frame), moment (body frame).
STATES: tuple[str, ...] = ("x", "y", "z", "q0", "q1", "q2", "q3", "n1", "n2", "n3", "m1", "m2", "m3")

#: The frame at s = 0: d1 = e_x (towards the loop's centre), d2 = -e_z, d3 = e_y (the planar loop's
#: start, r' = (sin th, cos th) with th = 0), a rotation by -pi/2 about e_x.
Q_START: tuple[float, float, float, float] = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)


def quat_mul(p: Sequence[Any], q: Sequence[Any]) -> list:
    """Hamilton product ``p * q`` of quaternions given scalar first."""
    p0, p1, p2, p3 = p
    q0, q1, q2, q3 = q
    return [
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    ]


def quat_conj(q: Sequence[Any]) -> list:
    """Conjugate ``(q0, -q1, -q2, -q3)`` (the inverse of a unit quaternion)."""
    return [q[0], -q[1], -q[2], -q[3]]


def axis_angle(axis: Sequence[float], angle: float) -> list:
    """Unit quaternion of the rotation by ``angle`` about the unit vector ``axis``."""
    h = 0.5 * angle
    return [math.cos(h)] + [math.sin(h) * a for a in axis]


def rotation(q: Sequence[Any]) -> list[list]:
    """Directors of the unit quaternion ``q``: ``[d1, d2, d3]``, each a list of three space components."""
    q0, q1, q2, q3 = q
    d1 = [q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 + q0 * q3), 2 * (q1 * q3 - q0 * q2)]
    d2 = [2 * (q1 * q2 - q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 + q0 * q1)]
    d3 = [2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3]
    return [d1, d2, d3]


def _cross(a: Sequence[Any], b: Sequence[Any]) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def curvature(m: Sequence[Any], beta: Any, c: Any, k: Any = 1.0) -> list:
    """Body curvature-twist ``u`` of the body moment ``M = k (beta u1, u2, c u3)``."""
    return [m[0] / (k * beta), m[1] / k, m[2] / (k * c)]


def rhs(z: Sequence[Any], beta: Any, c: Any, k: Any = 1.0) -> list:
    """Right-hand side of the Kirchhoff rod in the order of :data:`STATES`.

    Parameters
    ----------
    z : sequence
        The 13 states (position, quaternion, space force, body moment).
    beta, c : number or expression
        In-plane bending and torsional stiffness relative to K.
    k : number
        Multiplier of all three stiffnesses (2 for the glued bilayer at zero thickness).

    Returns
    -------
    list
        The 13 derivatives.
    """
    q, n, m = z[3:7], z[7:10], z[10:13]
    u = curvature(m, beta, c, k)
    d1, d2, d3 = rotation(q)
    qdot = quat_mul(q, [0.0, *u])
    nb = [d1[0] * n[0] + d1[1] * n[1] + d1[2] * n[2],
          d2[0] * n[0] + d2[1] * n[1] + d2[2] * n[2],
          d3[0] * n[0] + d3[1] * n[1] + d3[2] * n[2]]  # R^T n
    uxm = _cross(u, m)
    e3xn = [-nb[1], nb[0], 0.0]
    return [d3[0], d3[1], d3[2],
            0.5 * qdot[0], 0.5 * qdot[1], 0.5 * qdot[2], 0.5 * qdot[3],
            0.0 * n[0], 0.0 * n[1], 0.0 * n[2],
            -uxm[0] - e3xn[0], -uxm[1] - e3xn[1], -uxm[2] - e3xn[2]]


def energy_density(u: Sequence[Any], beta: Any, c: Any, k: Any = 1.0) -> Any:
    """Elastic energy per unit length ``k (beta u1^2 + u2^2 + c u3^2) / 2``."""
    return 0.5 * k * (beta * u[0] * u[0] + u[1] * u[1] + c * u[2] * u[2])


def default_beta(aspect: float, nu: float = 0.5) -> float:
    """In-plane to out-of-plane bending stiffness of a strip: ``(w/t)^2 (1 - nu^2)``.

    Parameters
    ----------
    aspect : float
        Width over thickness ``w/t`` (positive).
    nu : float
        Poisson's ratio in (-1, 1/2].
    """
    if not (aspect > 0 and math.isfinite(aspect)):
        raise ValueError(f"aspect ratio w/t must be positive and finite, got {aspect!r}")
    if not -1.0 < nu <= 0.5:
        raise ValueError(f"Poisson's ratio must be in (-1, 1/2], got {nu!r}")
    return aspect * aspect * (1.0 - nu * nu)


def default_c(nu: float = 0.5) -> float:
    """Torsional to bending stiffness of a thin strip: ``2 (1 - nu)``."""
    if not -1.0 < nu <= 0.5:
        raise ValueError(f"Poisson's ratio must be in (-1, 1/2], got {nu!r}")
    return 2.0 * (1.0 - nu)


def writhe_polygon(points: np.ndarray, chunk: int = 512) -> float:
    """Gauss double integral of the closed polygon through ``points`` (the last joined to the first), midpoint rule.

    ``Wr = (1/4 pi) sum_{i != j} (e_i x e_j) . (m_i - m_j) / |m_i - m_j|^3``
    with ``e_i`` the edges and ``m_i`` their midpoints: the Gauss integral
    of the smooth curve through the vertices to O(h^2). (The exact
    solid-angle formula for polygons is ill-conditioned for nearly planar
    curves, where its arcsines sit at +-pi/2; this sum of small products
    is not.)

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        Vertices, without repeating the first at the end.
    chunk : int
        Rows of edge pairs evaluated at once (memory bound).

    Returns
    -------
    float
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 4:
        raise ValueError(f"points must be an (N, 3) array with N >= 4, got shape {P.shape}")
    P = P - P.mean(axis=0)  # centred: the Gram expansion of |m_i - m_j|^2 below loses less
    E = np.roll(P, -1, axis=0) - P
    M = P + 0.5 * E
    # (e_i x e_j) . (m_i - m_j) = e_j . a_i + e_i . a_j with a_i = m_i x e_i: two matrix products
    A = np.cross(M, E)
    sq = np.sum(M * M, axis=1)
    N = len(P)
    total = 0.0
    for i0 in range(0, N, chunk):
        i = slice(i0, min(i0 + chunk, N))
        triple = A[i] @ E.T + E[i] @ A.T
        r2 = sq[i, None] + sq[None, :] - 2.0 * (M[i] @ M.T)
        rows = np.arange(i0, min(i0 + chunk, N))
        r2[np.arange(len(rows)), rows] = np.inf  # i = j contributes nothing
        total += float(np.sum(triple / (r2 * np.sqrt(r2))))
    return total / (4.0 * math.pi)


def writhe(polygon, n: int = 800) -> float:
    """Writhe of a closed smooth curve: polygon writhe at ``n`` and ``2 n`` vertices, Richardson-extrapolated.

    Parameters
    ----------
    polygon : callable
        ``polygon(n) -> (n, 3)`` vertices of the curve sampled at about ``n``
        points, every spacing halved when ``n`` is doubled (put the
        breakpoints of the curve's smoothness on vertices).
    n : int
        Vertices of the coarser polygon.

    Returns
    -------
    float
        ``(4 W(2n) - W(n)) / 3`` of the polygons' exact writhes
        (:func:`writhe_polygon_exact`), whose error is O(1/n^2) (with an
        O(1/n^3) term where the curvature jumps). For a curve given by
        polynomial pieces :func:`writhe_gauss` is far more accurate.
    """
    w1 = writhe_polygon_exact(polygon(n))
    w2 = writhe_polygon_exact(polygon(2 * n))
    return (4.0 * w2 - w1) / 3.0


def writhe_polygon_exact(points: np.ndarray, chunk: int = 64) -> float:
    """Writhe of the closed polygon through ``points`` (the last joined to the first), exactly.

    The Gauss double integral over two straight edges is the signed solid
    angle of the parallelogram ``{q - p : p on edge i, q on edge j}`` seen
    from the origin (Klenin and Langowski's formula, *Biopolymers* 54, 307,
    2000); here it is the sum of its two triangles by Van Oosterom and
    Strackee's ``tan(Omega/2) = det / (...)`` (*IEEE Trans. Biomed. Eng.*
    30, 125, 1983), an ``atan2`` that keeps its digits when the polygon is
    nearly planar (where the arcsines of the usual form sit at +-pi/2). Both
    triangles' determinants are ``(e_i x e_j) . (P_j - P_i)``, and every
    distance comes from one Gram matrix, so the pairs are matrix products
    (``chunk`` rows at a time, in cache). A ribbon's discrete twist plus
    this writhe is its linking number to rounding (Calugareanu's theorem for
    polygons), which the midpoint sum :func:`writhe_polygon` is only to O(h^1.8).

    Parameters
    ----------
    points : ndarray, shape (N, 3)
        Vertices, N >= 4, without repeating the first at the end.
    chunk : int
        Rows of edge pairs evaluated at once.

    Returns
    -------
    float
        The writhe (same sign convention as :func:`writhe_polygon`).
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 4:
        raise ValueError(f"points must be an (N, 3) array with N >= 4, got shape {P.shape}")
    P = P - P.mean(axis=0)  # centred: the Gram expansion of the distances loses less
    N = len(P)
    Q = np.roll(P, -1, axis=0)
    E = Q - P
    A = np.cross(P, E)
    sp, sq = np.sum(P * P, axis=1), np.sum(Q * Q, axis=1)
    ee = np.sum(E * E, axis=1)
    total = 0.0
    for i0 in range(0, N, chunk):
        r = slice(i0, min(i0 + chunk, N))
        Pi, Qi, ei, ej = P[r], Q[r], ee[r, None], ee[None, :]
        T = E[r] @ A.T + A[r] @ E.T  # -(e_i x e_j) . (P_j - P_i)
        a2 = np.maximum(sp[r, None] + sp[None, :] - 2.0 * (Pi @ P.T), 0.0)  # |P_j - P_i|^2
        b2 = np.maximum(sp[r, None] + sq[None, :] - 2.0 * (Pi @ Q.T), 0.0)  # |P_j+1 - P_i|^2
        c2 = np.maximum(sq[r, None] + sq[None, :] - 2.0 * (Qi @ Q.T), 0.0)  # |P_j+1 - P_i+1|^2
        d2 = np.maximum(sq[r, None] + sp[None, :] - 2.0 * (Qi @ P.T), 0.0)  # |P_j - P_i+1|^2
        a, b, c, d = np.sqrt(a2), np.sqrt(b2), np.sqrt(c2), np.sqrt(d2)
        ac = 0.5 * (d2 + b2 - ej - ei)  # the dot products by the law of cosines
        den1 = a * b * c + 0.5 * (a2 + b2 - ej) * c + ac * b + 0.5 * (b2 + c2 - ei) * a
        den2 = a * c * d + ac * d + 0.5 * (a2 + d2 - ei) * c + 0.5 * (c2 + d2 - ej) * a
        om = np.arctan2(T, den1) + np.arctan2(T, den2)
        k = np.arange(r.start, r.stop)
        om[k - i0, k] = 0.0  # an edge with itself or a neighbour: no solid angle
        om[k - i0, (k + 1) % N] = 0.0
        om[k - i0, (k - 1) % N] = 0.0
        total += float(np.sum(om))
    return total / (2.0 * math.pi)


def balanced_panels(edges: Sequence[float], ratio: float = 2.0) -> np.ndarray:
    """``edges`` with panels halved until no panel is more than ``ratio`` times a neighbour's length (cyclically).

    Parameters
    ----------
    edges : sequence of float
        Increasing panel ends of a closed curve, the first and the last the same point.
    ratio : float
        Largest ratio of neighbouring panels' lengths.

    Returns
    -------
    ndarray
        The refined ends (every original end kept).
    """
    e = [float(x) for x in edges]
    if len(e) < 3 or any(b <= a for a, b in zip(e, e[1:])):
        raise ValueError("edges must be at least 3 increasing values")
    while True:
        L = [b - a for a, b in zip(e, e[1:])]  # Python floats: a pass over NumPy scalars costs twice as much
        n = len(L)
        out = [e[0]]
        for k in range(n):
            if L[k] > ratio * min(L[k - 1], L[(k + 1) % n]) * (1.0 + 1e-9):
                out.append(0.5 * (e[k] + e[k + 1]))
            out.append(e[k + 1])
        if len(out) == len(e):
            return np.array(e)
        e = out


@functools.lru_cache(maxsize=32)
def _gauss_01(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1] (read-only arrays, computed once per order)."""
    x, w = np.polynomial.legendre.leggauss(order)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    x.flags.writeable = w.flags.writeable = False
    return x, w


def _gauss_kernel(ra: np.ndarray, da: np.ndarray, rb: np.ndarray, db: np.ndarray) -> np.ndarray:
    """``(r_a' x r_b') . (r_a - r_b) / |r_a - r_b|^3`` over the last axis."""
    d = ra - rb
    num = np.einsum("...i,...i->...", np.cross(da, db), d)
    r2 = np.einsum("...i,...i->...", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        return num / (r2 * np.sqrt(r2))


def writhe_gauss(curve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], edges: Sequence[float],
                 order: int = 8, near_order: int | None = None) -> float:
    """Writhe of a closed curve made of smooth pieces: the Gauss integral by panel quadrature.

    ``Wr = (1/4 pi) int int (r'(s) x r'(t)) . (r(s) - r(t)) / |r(s) - r(t)|^3 ds dt``.
    The integrand is smooth where s and t lie on different pieces, but
    behaves as ``|s - t|`` along the diagonal (its Taylor expansion starts
    with ``|s - t| det(r', r'', r''') / 12``), which is what limits a
    polygon's or a midpoint sum's accuracy. Here the curve is cut into
    panels at ``edges`` (where it may be less smooth; halved until
    neighbours differ at most twofold, :func:`balanced_panels`) and each pair
    of panels is integrated by Gauss-Legendre rules: an ``order``-point
    tensor rule for panels that do not touch; for a panel with itself, a
    ``near_order``-point tensor rule on the triangle ``t > s`` (where the
    integrand is smooth) twice; for neighbours, Duffy's rule about their
    common end (the integrand is bounded but direction-dependent there)
    twice. The error falls geometrically with the orders. On the Moebius
    loops of ``twisted_curve`` (12 x 5 mesh, delta 0.02 to 0.46) the
    defaults are within 1.3e-11 of order 16 on panels halved once
    (``scripts/bench_twisted.py`` measures it and the time per loop).

    Parameters
    ----------
    curve : callable
        ``curve(s) -> (r, dr)``: points and tangents ``dr/ds`` (any
        parametrisation), arrays of shape ``(len(s), 3)``, for ``s`` inside
        ``[edges[0], edges[-1])``; never called on an edge itself.
    edges : sequence of float
        Increasing ends of the smooth pieces, ``edges[-1]`` the same point as ``edges[0]``.
    order : int
        Gauss points per panel of the tensor rule of panels apart, 2 to 30.
    near_order : int, optional
        Gauss points per direction of the rules of a panel with itself and
        with its neighbours, 2 to 30 (default ``order - 1``, at least 2:
        those rules take ``near_order**2`` points per pair of panels, the
        far rule ``order`` per panel).

    Returns
    -------
    float
        The writhe (same sign convention as :func:`writhe_polygon`).
    """
    if near_order is None and isinstance(order, (int, np.integer)) and not isinstance(order, bool):
        near_order = max(2, int(order) - 1)
    for label, value in (("order", order), ("near_order", near_order)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 2 <= value <= 30:
            raise ValueError(f"{label} must be an integer in [2, 30], got {value!r}")
    e = balanced_panels(edges)
    a, h = e[:-1], np.diff(e)
    n, m = len(h), int(near_order)
    x, wg = _gauss_01(int(order))
    y, wy = _gauss_01(m)
    p, q = np.meshgrid(y, y, indexing="ij")
    wpq = np.outer(wy, wy)
    s_far = (a[:, None] + h[:, None] * x[None, :]).ravel()
    w_far = (h[:, None] * wg[None, :]).ravel()
    # a panel with itself, t > s: u = t - s = h q, s = a + (h - u) p, Jacobian h (h - u)
    H = h[:, None, None]
    s_self = a[:, None, None] + H * (1.0 - q) * p
    t_self = s_self + H * q
    w_self = H**2 * (1.0 - q) * wpq
    # panel k and the next, meeting at c: s = c - h1 rho, t = c + h2 rho v (and s, t exchanged), Jacobian
    # h1 h2 rho; c - h1 rho and c + h2 rho depend on rho alone: evaluated once per rho, not per (rho, v)
    nxt = (np.arange(n) + 1) % n
    c, h1, h2 = e[1:, None, None], H, h[nxt][:, None, None]
    s_1, t_2 = e[1:, None] - h[:, None] * y[None, :], e[1:, None] + h[nxt][:, None] * y[None, :]
    t_1, s_2 = c + h2 * p * q, c - h1 * p * q
    w_adj = h1 * h2 * p * wpq
    period = e[-1] - e[0]
    parts = [s_far, s_self, t_self, s_1, t_1, s_2, t_2]
    S = np.concatenate([np.ravel(v) for v in parts])
    R, D = curve(np.mod(S - e[0], period) + e[0])
    R, D = np.asarray(R, dtype=float), np.asarray(D, dtype=float)
    cut = np.cumsum([0] + [np.size(v) for v in parts])
    (rf, rs, rt, r1, r1t, r2, r2t), (df, ds, dt, d1, d1t, d2, d2t) = (
        [X[cut[k]:cut[k + 1]] for k in range(len(parts))] for X in (R, D))
    r1, d1, r2t, d2t = (np.broadcast_to(v.reshape(n, m, 1, 3), (n, m, m, 3)).reshape(-1, 3)
                        for v in (r1, d1, r2t, d2t))
    # every pair of far nodes at once: (d_a x d_b) . (r_a - r_b) = (r_a x d_a) . d_b + d_a . (r_b x d_b)
    rf = rf - rf.mean(axis=0)
    Af = np.cross(rf, df)
    sq = np.sum(rf * rf, axis=1)
    # the same arithmetic as (A d^T + d A^T) / |r_a - r_b|^3 with |r_a - r_b|^2 = sq_a + sq_b - 2 r_a . r_b,
    # in place (the far matrix is the largest array of the rule: one pass per operation)
    dist2 = rf @ rf.T
    dist2 *= -2.0
    dist2 += sq[:, None]
    dist2 += sq[None, :]
    np.maximum(dist2, 0.0, out=dist2)
    num = Af @ df.T
    num += num.T
    den = np.sqrt(dist2)
    den *= dist2
    with np.errstate(divide="ignore", invalid="ignore"):
        K = np.divide(num, den, out=num)
    # the same or neighbouring panels: by their own rules below
    K4 = K.reshape(n, int(order), n, int(order))
    k = np.arange(n)
    K4[k, :, k, :] = 0.0
    K4[k, :, (k + 1) % n, :] = 0.0
    K4[k, :, (k - 1) % n, :] = 0.0
    far = float(w_far @ K @ w_far)
    self_part = float(np.sum(_gauss_kernel(rs, ds, rt, dt) * w_self.ravel()))
    adjacent = float(np.sum((_gauss_kernel(r1, d1, r1t, d1t) + _gauss_kernel(r2, d2, r2t, d2t)) * w_adj.ravel()))
    return (far + 2.0 * self_part + 2.0 * adjacent) / (4.0 * math.pi)
