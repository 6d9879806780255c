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

import math
from typing import Any, Sequence

import numpy as np

__all__ = [
    "STATES",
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
        ``(4 W(2n) - W(n)) / 3``: the midpoint sum's error is O(1/n^2).
    """
    w1 = writhe_polygon(polygon(n))
    w2 = writhe_polygon(polygon(2 * n))
    return (4.0 * w2 - w1) / 3.0
