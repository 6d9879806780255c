"""Ribbon physics: the corrected Sadowsky and the Wunderlich energies of a thin inextensible strip.

Pure functions with no grid; they work on floats, NumPy arrays and CasADi
symbols alike (``lib=casadi`` where a choice of library matters).

A ribbon bends into a developable surface whose centreline is a geodesic:
with the directors of :mod:`atl_ocp.physics.rod` (``d1`` the face normal,
``d2`` across the width, ``d3`` the tangent) its body curvature-twist is
``u = (0, k, t)``: in-plane curvature ``u1 = 0`` exactly, normal curvature
``k = u2``, twist ``t = u3``. Energies per unit length in units of K
(lengths by L):

- corrected Sadowsky (the narrow-strip limit, Freddi, Hornung, Mora & Paroni
  2016): ``W = (k^2 + t^2)^2 / (2 k^2)`` where ``|t| <= |k|``, ``2 t^2``
  where ``|t| > |k|`` (continuous at ``|t| = |k|``; the convex envelope of
  Sadowsky's ``(k^2 + t^2)^2 / (2 k^2)``);
- Wunderlich at width ``w/L``: with ``eta = t/k`` and ``v = (w/L) eta'``,
  ``W = (k^2 (1 + eta^2)^2 / 2) f(v)``, ``f(v) = ln((1 + v/2)/(1 - v/2)) / v``
  (``f -> 1`` as ``v -> 0``; singular at ``|v| = 2``, where a generator
  reaches the edge with infinite curvature).

The Sadowsky problem is solved in its Hamiltonian (moment) form: the body
moment ``M = dW/du`` is a state and the curvature-twist follows from it
through the convex conjugate ``H*(M) = (|M_perp| + |M2|)^2 / 8`` with
``M_perp = (M2, M3)`` (derived in :func:`sadowsky_curvature`). ``H*`` is
smooth except on ``M2 = 0``: that line is the image of the whole region
``|t| >= |k|`` of the corrected functional (where ``dW/dk = 0``), so a
trajectory that crosses it passes the switch ``|t| = |k|`` with ``k``
jumping from ``t`` to ``-t`` (``eta`` from +-1 to -+1), and one that passes
through ``M_perp = 0`` is an inflection with ``k`` and ``t`` vanishing
together and ``eta`` continuous.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from atl_ocp.physics import rod

__all__ = ["sadowsky_density", "sadowsky_curvature", "sadowsky_conjugate", "blended_curvature",
           "blended_conjugate", "wunderlich_factor", "wunderlich_density", "kirchhoff_rhs", "STATES", "NUMPY", "check_width"]

#: States of a ribbon phase: as the rod's (:data:`atl_ocp.physics.rod.STATES`); ``m1`` is the reaction of ``u1 = 0``.
STATES: tuple[str, ...] = rod.STATES


class _NumPy:
    """NumPy under CasADi's names (``if_else``, ``fmin``, ``fabs``, ...), so one expression serves both."""

    if_else = staticmethod(lambda c, a, b: np.where(c, a, b))
    fmin, fmax, fabs = staticmethod(np.minimum), staticmethod(np.maximum), staticmethod(np.abs)
    sqrt, log, sign = staticmethod(np.sqrt), staticmethod(np.log), staticmethod(np.sign)
    sinh, cosh, tanh, asinh = staticmethod(np.sinh), staticmethod(np.cosh), staticmethod(np.tanh), staticmethod(np.arcsinh)


#: NumPy with CasADi's function names (pass ``lib=NUMPY`` or ``lib=None`` for numbers and arrays).
NUMPY = _NumPy()


def _np_or(lib):
    return NUMPY if lib is None or lib is np else lib


def sadowsky_density(k: Any, t: Any, lib=None) -> Any:
    """Corrected Sadowsky energy per unit length (units K) of normal curvature ``k`` and twist ``t``.

    ``(k^2 + t^2)^2 / (2 k^2)`` where ``|t| <= |k|``, ``2 t^2`` elsewhere.
    """
    L = _np_or(lib)
    k2, t2 = k * k, t * t
    classical = (k2 + t2) ** 2 / (2.0 * L.fmax(k2, 1e-300))
    return L.if_else(t2 <= k2, classical, 2.0 * t2)


def sadowsky_curvature(M2: Any, M3: Any, lib=None) -> tuple[Any, Any]:
    """``(k, t)`` whose corrected Sadowsky moment ``dW/d(k, t)`` is ``(M2, M3)`` (single layer).

    Derivation: on ``|t| <= |k|`` write ``eta = t/k = tan(theta)``; then
    ``dW/dk = k (1 - eta^4)``, ``dW/dt = 2 k eta (1 + eta^2)``, i.e.
    ``(M2, M3) = k sec^4(theta) (cos 2 theta, sin 2 theta)``: the moment's
    polar angle is ``2 theta`` and ``sign(k) = sign(M2)``. With
    ``a = |(M2, M3)|``, ``b = |M2|``: ``cos^2 theta = (1 + b/a)/2``, so

        k = sign(M2) (a + b)^2 / (4 a),   t = M3 (a + b) / (4 a),

    the gradient of ``H*(M) = (a + b)^2 / 8`` (which is also the energy
    density at that moment: ``W`` is homogeneous of degree 2). On
    ``M2 = 0`` the gradient jumps (``k`` from ``|M3|/4`` to ``-|M3|/4``):
    the flat region ``|t| > |k|`` of the corrected functional, where
    ``dW/dk = 0``, maps onto that line.
    """
    L = _np_or(lib)
    a = L.sqrt(M2 * M2 + M3 * M3)
    b = L.fabs(M2)
    k = L.sign(M2) * (a + b) ** 2 / (4.0 * a)
    t = M3 * (a + b) / (4.0 * a)
    return k, t


def sadowsky_conjugate(M2: Any, M3: Any, lib=None) -> Any:
    """``H*(M) = (|M_perp| + |M2|)^2 / 8``: the convex conjugate of the corrected Sadowsky density (single layer)."""
    L = _np_or(lib)
    a = L.sqrt(M2 * M2 + M3 * M3)
    b = L.fabs(M2)
    return (a + b) ** 2 / 8.0


def blended_curvature(M: Sequence[Any], kf: Any, beta: Any, c: Any, lam: Any, lib=None) -> list:
    """Curvature-twist of body moment ``M`` for the conjugate ``(1 - lam) H*_rod + lam H*_Sadowsky``.

    ``lam = 1``: the Sadowsky ribbon (``u1 = 0`` exactly); ``lam = 0``: the
    Kirchhoff rod of :mod:`atl_ocp.physics.rod` with stiffnesses ``(beta, 1, c)``.
    Every ``lam`` in between is the Hamiltonian system of a convex energy
    (a convex combination of convex conjugates), the homotopy from the rod to
    the ribbon. ``kf`` multiplies the stiffness (2 for the glued bilayer).
    """
    m1, m2, m3 = M[0] / kf, M[1] / kf, M[2] / kf
    k, t = sadowsky_curvature(m2, m3, lib)
    return [(1 - lam) * m1 / beta, (1 - lam) * m2 + lam * k, (1 - lam) * m3 / c + lam * t]


def blended_conjugate(M: Sequence[Any], kf: Any, beta: Any, c: Any, lam: Any, lib=None) -> Any:
    """Energy per unit length at body moment ``M`` for the blend of :func:`blended_curvature`.

    Both conjugates are homogeneous of degree 2, so the energy density
    ``M . u - H*(M)`` equals ``H*(M)``; for stiffness ``kf`` it is ``H*(M) / kf``.
    """
    m1, m2, m3 = M[0], M[1], M[2]
    rod_part = 0.5 * (m1 * m1 / beta + m2 * m2 + m3 * m3 / c)
    return ((1 - lam) * rod_part + lam * sadowsky_conjugate(m2, m3, lib)) / kf


def wunderlich_factor(v: Any, lib=None) -> Any:
    """``f(v) = ln((1 + v/2)/(1 - v/2)) / v`` (``f(0) = 1``; its series below ``|v| < 1e-3``)."""
    L = _np_or(lib)
    series = 1.0 + v * v / 12.0 + v ** 4 / 80.0
    safe = L.if_else(L.fabs(v) < 1e-3, 1.0, v)
    full = L.log((1.0 + safe / 2.0) / (1.0 - safe / 2.0)) / safe
    return L.if_else(L.fabs(v) < 1e-3, series, full)


def wunderlich_density(k: Any, eta: Any, v: Any, lib=None) -> Any:
    """Wunderlich energy per unit length ``(k^2 (1 + eta^2)^2 / 2) f(v)``, ``v = (w/L) eta'``."""
    return 0.5 * k * k * (1.0 + eta * eta) ** 2 * wunderlich_factor(v, lib)


def kirchhoff_rhs(z: Sequence[Any], u: Sequence[Any]) -> list:
    """Kirchhoff's equations in the order of :data:`STATES` for a given body curvature-twist ``u``.

    ``r' = d3``, ``q' = q * (0, u) / 2``, ``n' = 0``, ``M' = -u x M - e3 x (R^T n)``.
    """
    q, n, m = z[3:7], z[7:10], z[10:13]
    d1, d2, d3 = rod.rotation(q)
    qdot = rod.quat_mul(q, [0.0, *u])
    nb = [sum(d[i] * n[i] for i in range(3)) for d in (d1, d2, d3)]
    uxm = [u[1] * m[2] - u[2] * m[1], u[2] * m[0] - u[0] * m[2], u[0] * m[1] - u[1] * m[0]]
    return [d3[0], d3[1], d3[2], 0.5 * qdot[0], 0.5 * qdot[1], 0.5 * qdot[2], 0.5 * qdot[3],
            0.0 * n[0], 0.0 * n[1], 0.0 * n[2], -uxm[0] + nb[1], -uxm[1] - nb[0], -uxm[2]]


def check_width(width: float) -> float:
    """``width = w/L`` as a float; ``ValueError`` unless in [0, 1)."""
    w = float(width)
    if not (math.isfinite(w) and 0.0 <= w < 1.0):
        raise ValueError(f"width w/L must be in [0, 1), got {width!r}")
    return w


def sadowsky_arc_curvature(z: Sequence[Any]) -> list:
    """Curvature-twist ``(0, k, t)`` on an arc of the corrected Sadowsky ribbon's flat region ``|t| > |k|``.

    There ``W = 2 t^2`` does not depend on ``k``: the moment conjugate to ``k`` vanishes, ``M2 = 0``, and
    ``t = M3 / 4`` (single layer). ``k`` is the singular control that keeps ``M2 = 0`` along the arc: with
    ``u = (0, k, t)`` Kirchhoff's equations (:func:`kirchhoff_rhs`) give ``M2' = -t M1 - n.d1`` (no ``k``) and

        M2'' = k (t M3 + n.d3 - M1^2 / 4) - 2 t n.d2 - t^2 M2      (using t' = M3'/4 = k M1 / 4),

    so ``k = (2 t n.d2 + t^2 M2) / (t M3 + n.d3 - M1^2 / 4)`` makes ``M2'' = 0``, and an arc entered with
    ``M2 = M2' = 0`` keeps ``M2 = 0``. ``z`` is a phase's states in the order of :data:`STATES`.
    """
    q, n, m = z[3:7], z[7:10], z[10:13]
    _, d2, d3 = rod.rotation(q)
    nd2 = n[0] * d2[0] + n[1] * d2[1] + n[2] * d2[2]
    nd3 = n[0] * d3[0] + n[1] * d3[1] + n[2] * d3[2]
    t = m[2] / 4.0
    k = (2.0 * t * nd2 + t * t * m[1]) / (t * m[2] + nd3 - m[0] * m[0] / 4.0)
    return [0.0 * m[0], k, t]
