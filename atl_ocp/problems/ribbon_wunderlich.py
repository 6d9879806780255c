"""The twisted loop of a Wunderlich ribbon (finite width ``w/L``), declared on the problem layer, zero thickness.

Energy per unit length (units K, full width ``w``): ``(k^2 (1 + eta^2)^2 / 2) f(v)``,
``eta = t/k``, ``v = (w/L) eta'``, ``f(v) = ln((1 + v/2)/(1 - v/2)) / v``.
``eta`` is a state; the controls are ``k`` (with ``u1 = 0``, ``t = eta k``)
and ``v``.

Optimality system (Pontryagin). With ``A = M2 + M3 eta`` (the moment
conjugate to ``k``) the Hamiltonian maximised over ``k`` is
``n . d3 + p_eta v / w + B g(v)``, ``B = A^2 / (2 kf (1 + eta^2)^2)``,
``g = 1/f``. Writing ``v = 2 tanh(zeta)`` turns ``g`` into
``tanh(zeta)/zeta`` and stationarity in ``v`` into

    S(zeta) = (sinh 2 zeta - 2 zeta) / (4 zeta^2) = p_eta / (w B) = sigma,

an odd, increasing map of the real line onto itself, inverted here by
unrolled Newton steps (:func:`zeta_of_sigma`). Then ``k = g A / (kf (1 + eta^2)^2)``,
``eta' = v / w``, ``p_eta' = -k (M3 - 2 A eta / (1 + eta^2))`` and Kirchhoff's
equations with ``u = (0, k, eta k)``. The form is regular where the
Lagrangian one is not: at an inflection ``k = 0`` (``A = 0``, forced by the
Moebius topology) ``sigma -> +-infinity`` and ``v -> +-2`` -- the edge
singularity of Starostin & van der Heijden (J. Elasticity 2015) appears as
the limit of a bounded control, not as a division by zero in a state
equation (the collocation points never sit exactly on ``A = 0``).

Junction conditions for the new states (from the boundary terms
``p_eta delta eta`` of the bilayer, whose ``p_eta`` is the sum of A's and C's
layers; C's ``eta`` is ``(-1)^n`` A's): ``eta`` and ``p_eta`` continuous at
s1 (A's layer runs on into B; C's free end lies at s1, its ``p_eta`` zero),
``eta_B(s2) = (-1)^n eta_A(0)`` and ``p_eta_A(0) = (-1)^n p_eta_B(s2)``
(B runs on into C; A's free end lies at s = 0). 32 conditions for 32 unknowns.

Parameters ``p = (delta, width)``.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from atl_ocp.ocp.declaration import Ends, FreeBoundaryProblem, Phase
from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.problems import twisted as rodloop

__all__ = ["STATES", "wunderlich_declaration", "wunderlich_ring_declaration", "zeta_of_sigma", "controls",
           "PARAMETERS", "middle_fraction", "phase_spans"]

#: States of a Wunderlich phase: the rod's, then ``eta = t/k`` and its costate.
STATES: tuple[str, ...] = rod.STATES + ("eta", "p_eta")
#: Parameters of the Wunderlich declarations.
PARAMETERS: tuple[str, ...] = ("delta", "width")
_NEWTON_STEPS = 14
_ZETA_MAX = 40.0


def _S(zeta, lib):
    """``(sinh 2 zeta - 2 zeta) / (4 zeta^2)`` and its derivative (series below |zeta| < 1e-2)."""
    small = lib.fabs(zeta) < 1e-2
    z = lib.if_else(small, 1.0, zeta)
    S_full = (lib.sinh(2 * z) - 2 * z) / (4 * z * z)
    dS_full = (lib.cosh(2 * z) - 1) / (2 * z * z) - (lib.sinh(2 * z) - 2 * z) / (2 * z ** 3)
    S_ser = zeta / 3 + zeta ** 3 / 15 + 2 * zeta ** 5 / 315
    dS_ser = 1.0 / 3 + zeta ** 2 / 5 + 2 * zeta ** 4 / 63
    return lib.if_else(small, S_ser, S_full), lib.if_else(small, dS_ser, dS_full)


def zeta_of_sigma(sigma, lib=ca):  # noqa: D401
    """The root ``zeta`` of ``S(zeta) = sigma`` (Newton on ``asinh(3 S) = asinh(3 sigma)``, unrolled).

    ``asinh(3 S)`` is close to linear in ``zeta`` (slope 1 at 0, 2 far out),
    so a fixed number of steps from ``asinh(3 sigma) / 2`` reaches round-off
    (checked in ``tests/test_ribbon.py``); steps are clipped to ``|zeta| <= 40``.
    """
    y = lib.asinh(3 * sigma)
    zeta = lib.fmin(lib.fmax(0.5 * y, -_ZETA_MAX), _ZETA_MAX)
    for _ in range(_NEWTON_STEPS):
        S, dS = _S(zeta, lib)
        F = lib.asinh(3 * S) - y
        dF = 3 * dS / lib.sqrt(1 + 9 * S * S)
        zeta = lib.fmin(lib.fmax(zeta - F / dF, -_ZETA_MAX), _ZETA_MAX)
    return zeta


def controls(z, kf, width, lib=ca) -> dict:
    """``k, t, v, g = 1/f`` and the energy density of a phase's states ``z`` (:data:`STATES`).

    ``lib``: ``casadi`` for symbols, :data:`atl_ocp.physics.ribbon.NUMPY` (or None) for arrays.
    """
    lib = phys.NUMPY if lib is None else lib
    M2, M3, eta, p_eta = z[11], z[12], z[13], z[14]
    c = (1 + eta * eta) ** 2
    A = M2 + M3 * eta
    B = A * A / (2 * kf * c)
    zeta = zeta_of_sigma(p_eta / (width * B + 1e-300), lib)  # B = 0 exactly: sigma = +-huge, v = +-2
    small = lib.fabs(zeta) < 1e-6
    g = lib.if_else(small, 1 - zeta * zeta / 3, lib.tanh(zeta) / lib.if_else(small, 1.0, zeta))
    k = g * A / (kf * c)
    v = 2 * lib.tanh(zeta)
    return {"A": A, "k": k, "t": eta * k, "v": v, "g": g, "density": kf * k * k * c / (2 * g)}


def _rhs(kf: float):
    def rhs(z, q, p):
        zl = list(z)
        cv = controls(zl, kf, p.width)
        k, eta, A = cv["k"], zl[13], cv["A"]
        out = phys.kirchhoff_rhs(zl, [0.0, k, cv["t"]])
        return out + [cv["v"] / p.width, -k * (zl[12] - 2 * A * eta / (1 + eta * eta))]

    return rhs


#: B is declared as three phases, B1 | B2 | B3, B2 the middle fraction ``middle_fraction(w/L)`` of B's
#: length: the Moebius loop's inflection (``k = 0``, ``|v| = 2``), at B's midpoint by its flip symmetry, lies in
#: B2, whose mesh is correspondingly finer (the solution is not smooth there, and its layer is about w wide).
_B_PHASES = ("B1", "B2", "B3")


def middle_fraction(width):
    """Fraction of B given to its middle phase B2: ``w / (4 (w + 0.1))`` (1/8 at w/L = 0.1, smooth in w)."""
    return 0.25 * width / (width + 0.1)


def _conditions_for(half_twists: int, ring: bool = False):
    base = rodloop.twisted_conditions(half_twists, ring)
    sign = -1.0 if half_twists % 2 else 1.0

    def conditions(ends, q, p) -> list:
        b0, b1 = ends.B1.start, ends.B3.end
        phases = {"B": (b0, b1)}
        if not ring:
            phases["A"] = (ends.A.start, ends.A.end)
        out = base(Ends(phases), q, p)
        a0, a1 = (b0, None) if ring else (ends.A.start, ends.A.end)
        for left, right in (("B1", "B2"), ("B2", "B3")):
            e, st = ends[left].end, ends[right].start
            out += [(f"[{s}]_{left}/{right} = 0", getattr(e, s) - getattr(st, s)) for s in STATES]
        if not ring:
            out += [("[eta]_s1 = 0", a1.eta - b0.eta), ("[p_eta]_s1 = 0", a1.p_eta - b0.p_eta)]
        out += [("eta_B(s2) = (-1)^n eta_A(0)", b1.eta - sign * a0.eta),
                ("p_eta_A(0) = (-1)^n p_eta_B(s2)", a0.p_eta - sign * b1.p_eta)]
        return out

    return conditions


def _b_phases(length):
    """B1, B2, B3 of a B of arc length ``length(q, p)``."""
    def side(q, p):
        return 0.5 * (1.0 - middle_fraction(p.width)) * length(q, p)

    return (Phase("B1", STATES, _rhs(1.0), side),
            Phase("B2", STATES, _rhs(1.0), lambda q, p: middle_fraction(p.width) * length(q, p)),
            Phase("B3", STATES, _rhs(1.0), side))


@lru_cache(maxsize=8)
def wunderlich_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The adhesive loop of a Wunderlich ribbon with ``half_twists`` half-twists (cached)."""
    return FreeBoundaryProblem(
        name=f"wunderlich{half_twists}", cache_key=f"wunderlich{half_twists}",
        phases=(Phase("A", STATES, _rhs(rodloop.STIFFNESS_FACTOR["A"]), lambda q, p: q.s1),)
        + _b_phases(lambda q, p: q.s2 - q.s1),
        unknowns=("s1", "s2"), parameters=PARAMETERS, conditions=_conditions_for(half_twists),
        admissible=rodloop.twisted_admissible)


@lru_cache(maxsize=8)
def wunderlich_ring_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The free ring (no overlap) of a Wunderlich ribbon: B alone (as B1 | B2 | B3), length 1."""
    return FreeBoundaryProblem(
        name=f"wunderlich_ring{half_twists}", cache_key=f"wunderlich_ring{half_twists}",
        phases=_b_phases(lambda q, p: 1.0),
        unknowns=(), parameters=PARAMETERS, conditions=_conditions_for(half_twists, ring=True))


def phase_spans(tr, w, width: float) -> dict:
    """``{phase: (start, length)}`` in arc length along the ring A + B of a Wunderlich solution."""
    ring = "s1" not in tr.scalar
    s1 = 0.0 if ring else float(w[tr.scalar["s1"]])
    s2 = 1.0 if ring else float(w[tr.scalar["s2"]])
    m = middle_fraction(width)
    side = 0.5 * (1.0 - m) * (s2 - s1)
    out = {} if ring else {"A": (0.0, s1)}
    out.update({"B1": (s1, side), "B2": (s1 + side, m * (s2 - s1)), "B3": (s2 - side, side)})
    return out
