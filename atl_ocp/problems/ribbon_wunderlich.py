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
(B runs on into C; A's free end lies at s = 0). 32 conditions for 32 unknowns, and the continuity of
every state between the phases A1 | A2 | A3 and B1 | ... | B12 (graded: :data:`B_PHASES`, :data:`A_PHASES`).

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
           "PARAMETERS", "middle_fraction", "b_fractions", "side_lengths", "phase_spans", "B_PHASES", "LEVELS", "SIDE",
           "GRADING",
           "A_PHASES", "a_end"]

#: States of a Wunderlich phase: the rod's, then ``eta = t/k`` and its costate.
STATES: tuple[str, ...] = rod.STATES + ("eta", "p_eta")
#: Parameters of the Wunderlich declarations.
PARAMETERS: tuple[str, ...] = ("delta", "width")
#: Modules whose code defines the declarations (part of the cache key of their compiled functions).
SOURCES: tuple[str, ...] = ("atl_ocp.problems.ribbon_wunderlich", "atl_ocp.problems.twisted",
                            "atl_ocp.physics.ribbon", "atl_ocp.physics.rod")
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


#: B is declared as ``2 SIDE`` phases, ``SIDE = LEVELS + 2`` on each side of the Moebius loop's inflection
#: (``k = 0``, ``|v| = 2``), which on the loop is a free boundary ``si`` of its own (the joint of the two
#: innermost phases, where ``A = M2 + M3 eta = 0``): at B's midpoint on a flip-symmetric loop, off it on an
#: asymmetric one (w/L = 0.3, delta = 0.2: 29 % along B). There ``k ~ A / ln(1/|A|)`` is not smooth, so on a
#: uniform mesh the fine-grid residual falls only like the interval's length (ring, w/L = 0.1, one middle
#: phase of 1/8 of B: 1.9e-4 on 16 intervals, 8.2e-5 on 32); nested regions around ``si``, each
#: :data:`GRADING` times the last, put intervals of a few 1e-4 at the inflection and keep every interval short
#: against its distance from it (hp-grading), without a non-uniform mesh in the layer. Outside the nested
#: regions each side begins with an end phase :func:`a_end` long at B's end (s1 or s2): eta and p_eta have a
#: boundary layer about w wide there, which the long outer phase did not resolve (w/L = 0.02: the curve in
#: delta lost the certificate in B1, in p_eta, at delta = 0.034; w/L = 0.4 at 0.0356, in m2).
LEVELS = 4
#: Phases on each side of the inflection: B's end phase, the rest of the outer region, the ``LEVELS`` nested ones.
SIDE = LEVELS + 2
#: Ratio of the lengths of two nested middle regions of B.
GRADING = 1.0 / 5.0
B_PHASES: tuple[str, ...] = tuple(f"B{i + 1}" for i in range(2 * SIDE))
#: A (the bilayer) is declared as three phases, its two ends of length :func:`a_end` each: eta has boundary
#: layers about w/5 wide at A's free end (s = 0) and at C's (s1), where the natural conditions hold (at
#: w/L = 0.05, delta = 0.32, A in one phase: residual 4.5e-4 within 1/16 of A's ends, below 1e-7 inside).
A_PHASES: tuple[str, ...] = ("A1", "A2", "A3")


def a_end(s1, width):
    """Length of an end phase of a region of length ``s1`` (A, or one side of B): ``4 s1 w / (s1 + 12 w)``.

    About 4 w on a long region, less than s1/3 on a short one. With ``2 s1 w / (s1 + 6 w)`` (about 2 w) A's
    middle phase held the largest residual at its ends, the boundary layers' tails, at w/L = 0.02 and
    delta = 0.36-0.40 (p_eta: 4.9e-5 to 1.0e-4, the certificate lost at delta = 0.3992; the end phases' own
    residual 2e-7).
    """
    return 4.0 * s1 * width / (s1 + 12.0 * width)


def middle_fraction(width):
    """Fraction of B given to its outermost middle region: ``(1/4 + 6 w) / (1 + 12 w)`` (1/4 at w -> 0, 0.39 at 0.1).

    The outer phases must stay short against their distance from the inflection: with
    ``6 w / (1 + 12 w)`` (0.097 of B at w/L = 0.02) they held the largest residual (1.3e-4), as did
    ``w / (4 (w + 0.1))`` at w/L = 0.05 (3.7e-4).
    """
    return (0.25 + 6.0 * width) / (1.0 + 12.0 * width)


def side_lengths(width, side) -> list:
    """Lengths of the :data:`SIDE` phases of one side of B of length ``side``, from B's end to the inflection.

    B's end phase (:func:`a_end`), the rest of the outer region, then the nested regions (sum ``side``);
    numbers or CasADi symbols.
    """
    nested = [middle_fraction(width) * GRADING ** j * side for j in range(LEVELS)]
    end = a_end(side, width)
    return [end, side - nested[0] - end] + [o - i for o, i in zip(nested[:-1], nested[1:])] + [nested[-1]]


def b_fractions(width, centre=0.5, length=1.0) -> list:
    """Fractions of B's length of the phases B1, ..., B(2 SIDE), graded towards ``centre`` (a fraction of B).

    ``length`` is B's length (the end phases' are absolute, so the fractions depend on it); ``centre = 1/2``
    (a flip-symmetric loop, the ring) gives phases symmetric about B's midpoint.
    """
    left = side_lengths(width, centre * length)
    right = side_lengths(width, (1.0 - centre) * length)[::-1]
    return [x / length for x in left + right]


def _conditions_for(half_twists: int, ring: bool = False):
    base = rodloop.twisted_conditions(half_twists, ring)
    sign = -1.0 if half_twists % 2 else 1.0

    def conditions(ends, q, p) -> list:
        b0, b1 = ends[B_PHASES[0]].start, ends[B_PHASES[-1]].end
        phases = {"B": (b0, b1)}
        if not ring:
            phases["A"] = (ends[A_PHASES[0]].start, ends[A_PHASES[-1]].end)
        out = base(Ends(phases), q, p)
        a0, a1 = (b0, None) if ring else phases["A"]
        joints = list(zip(B_PHASES[:-1], B_PHASES[1:])) + ([] if ring else list(zip(A_PHASES[:-1], A_PHASES[1:])))
        for left, right in joints:
            e, st = ends[left].end, ends[right].start
            out += [(f"[{s}]_{left}/{right} = 0", getattr(e, s) - getattr(st, s)) for s in STATES]
        if not ring:
            out += [("[eta]_s1 = 0", a1.eta - b0.eta), ("[p_eta]_s1 = 0", a1.p_eta - b0.p_eta)]
            e = ends[B_PHASES[SIDE - 1]].end  # the joint at si
            # odd n: k changes sign on B (the topology), at si; even n: no inflection is forced, si is B's midpoint
            out += [("A(si) = m2 + m3 eta = 0", e.m2 + e.m3 * e.eta) if half_twists % 2
                    else ("si = (s1 + s2)/2", q.si - 0.5 * (q.s1 + q.s2))]
        out += [("eta_B(s2) = (-1)^n eta_A(0)", b1.eta - sign * a0.eta),
                ("p_eta_A(0) = (-1)^n p_eta_B(s2)", a0.p_eta - sign * b1.p_eta)]
        return out

    return conditions


def _b_phases(left, right):
    """B1, ..., B(2 SIDE): :data:`SIDE` phases over each side of the inflection, of arc lengths
    ``left(q, p)`` (s1 to si) and ``right(q, p)`` (si to s2)."""
    def part(i):
        if i < SIDE:
            return lambda q, p: side_lengths(p.width, left(q, p))[i]
        return lambda q, p: side_lengths(p.width, right(q, p))[2 * SIDE - 1 - i]

    return tuple(Phase(name, STATES, _rhs(1.0), part(i)) for i, name in enumerate(B_PHASES))


def _a_phases():
    """A1, A2, A3: the bilayer, its ends :func:`a_end` long."""
    rhs = _rhs(rodloop.STIFFNESS_FACTOR["A"])

    def end(q, p):
        return a_end(q.s1, p.width)

    return (Phase("A1", STATES, rhs, end), Phase("A2", STATES, rhs, lambda q, p: q.s1 - 2.0 * end(q, p)),
            Phase("A3", STATES, rhs, end))


def _admissible(tr, w, p) -> str:
    out = rodloop.twisted_admissible(tr, w, p)
    s1, s2, si = (w[tr.scalar[n]] for n in ("s1", "s2", "si"))
    if not out and not s1 < si < s2:
        out = f"inflection outside B (s1={s1:.6g}, si={si:.6g}, s2={s2:.6g})"
    return out


@lru_cache(maxsize=8)
def wunderlich_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The adhesive loop of a Wunderlich ribbon with ``half_twists`` half-twists (cached)."""
    return FreeBoundaryProblem(
        name=f"wunderlich{half_twists}", cache_key=f"wunderlich{half_twists}",
        phases=_a_phases() + _b_phases(lambda q, p: q.si - q.s1, lambda q, p: q.s2 - q.si),
        unknowns=("s1", "s2", "si"), parameters=PARAMETERS, conditions=_conditions_for(half_twists),
        admissible=_admissible, sources=SOURCES)


@lru_cache(maxsize=8)
def wunderlich_ring_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The free ring (no overlap) of a Wunderlich ribbon: B alone (as :data:`B_PHASES`), length 1."""
    return FreeBoundaryProblem(
        name=f"wunderlich_ring{half_twists}", cache_key=f"wunderlich_ring{half_twists}",
        phases=_b_phases(lambda q, p: 0.5, lambda q, p: 0.5),
        unknowns=(), parameters=PARAMETERS, conditions=_conditions_for(half_twists, ring=True), sources=SOURCES)


def phase_spans(tr, w, width: float) -> dict:
    """``{phase: (start, length)}`` in arc length along the ring A + B of a Wunderlich solution."""
    ring = "s1" not in tr.scalar
    s1 = 0.0 if ring else float(w[tr.scalar["s1"]])
    s2 = 1.0 if ring else float(w[tr.scalar["s2"]])
    out = {}
    if not ring:
        e = a_end(s1, width)
        out.update({"A1": (0.0, e), "A2": (e, s1 - 2.0 * e), "A3": (s1 - e, e)})
    si = float(w[tr.scalar["si"]]) if "si" in tr.scalar else 0.5 * (s1 + s2)
    start = s1
    for name, f in zip(B_PHASES, b_fractions(width, (si - s1) / (s2 - s1), s2 - s1)):
        out[name] = (start, f * (s2 - s1))
        start += f * (s2 - s1)
    return out
