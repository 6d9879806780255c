"""The twisted loop as a ribbon (corrected Sadowsky, w/L -> 0), declared on the problem layer, zero thickness.

The regions, closure and junction conditions are the twisted rod's
(:mod:`atl_ocp.problems.twisted`): A = [0, s1] the glued bilayer A + C
(stiffness multiplier 2: C's curvature in its own frame is ``(0, (-1)^n k, t)``
and every ribbon energy is even in ``k``), B = [s1, s2] the single layer,
``r_B(s2) = r_A(0)``, ``q_B(s2) = q_A(0) e3(n pi)``, and r, q, n, M continuous
at s1. Only the constitutive law differs: in each phase the body moment
``M`` is a state and the curvature-twist is ``u = dH*/dM`` of the convex
conjugate of the energy (:func:`atl_ocp.physics.ribbon.blended_curvature`).

Optimality system (Pontryagin, controls ``k, t`` with ``u1 = 0``):
``H = n . d3 + M2 k + M3 t - W(k, t)``; stationarity gives ``(M2, M3) =
dW/d(k, t)``, inverted in closed form, and ``M1`` is the reaction moment of
the geodesic constraint ``u1 = 0`` (a state without a constitutive law,
fixed by the boundary conditions). The states and conditions are the rod's,
28 for 28.

Parameters ``p = (delta, beta, c, lam)``: ``lam = 1`` is the Sadowsky ribbon
(``beta``, ``c`` then enter nothing); ``lam = 0`` is the Kirchhoff rod with
``(beta, 1, c)`` exactly (the same system as :mod:`atl_ocp.problems.twisted`),
the start of the homotopy.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from atl_ocp.ocp.declaration import Ends, FreeBoundaryProblem, Phase
from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.problems import twisted as rodloop

__all__ = ["sadowsky_declaration", "sadowsky_ring_declaration", "sadowsky_arc_declaration", "PARAMETERS", "ARC_PHASES",
           "crossing_transversality", "switch_admissible", "NOT_TRANSVERSAL"]

#: Parameters of the Sadowsky declarations.
PARAMETERS: tuple[str, ...] = ("delta", "beta", "c", "lam")


def _rhs(kf: float):
    def rhs(z, q, p):
        u = phys.blended_curvature([z.m1, z.m2, z.m3], kf, p.beta, p.c, p.lam, lib=ca)
        return phys.kirchhoff_rhs(list(z), u)

    return rhs


#: Modules whose code defines the declarations (part of the cache key of their compiled functions).
SOURCES: tuple[str, ...] = ("atl_ocp.problems.ribbon", "atl_ocp.problems.twisted", "atl_ocp.physics.ribbon",
                            "atl_ocp.physics.rod")


def crossing_transversality(tr, w) -> list:
    """At each switch of B (a sign change of ``M2`` between stored points): ``M2'`` there times the sign of the change.

    ``M2' = -(t M1 + n.d1)`` (``t = M3/4`` at ``M2 = 0``, single layer) does not depend on ``k``, so it is
    continuous through the switch, where ``k`` jumps from ``+-|t|`` to ``-+|t|``; the crossing is consistent
    with that jump only while this is positive (else the trajectory would turn back into the side it left).
    Where it reaches 0 the crossing is tangential: the flat arc of :func:`sadowsky_arc_declaration` is born.
    One value per switch.
    """
    import numpy as np

    ph = tr.phases["B"]
    m2 = ph.values(w)[:, 11]
    xi = ph.xi_points()
    out = []
    for i in np.where(np.sign(m2[1:]) * np.sign(m2[:-1]) < 0)[0]:
        x = xi[i] - m2[i] * (xi[i + 1] - xi[i]) / (m2[i + 1] - m2[i])  # the sign change, linearly
        z = ph.interpolate(w, np.array([x]))[0][0]
        d1 = rod.rotation(z[3:7])[0]
        slope = -(z[12] / 4.0 * z[10] + float(np.dot(z[7:10], d1)))
        out.append(float(slope * np.sign(m2[i + 1] - m2[i])))
    return out


#: Start of the message of :func:`switch_admissible` (the continuation recognises it).
NOT_TRANSVERSAL = "the switch's crossing is not transversal"


def switch_admissible(tr, w, p) -> str:
    """The loop's free boundaries in order and every switch of B crossed transversally (:func:`crossing_transversality`)."""
    bad = rodloop.twisted_admissible(tr, w, p)
    if bad:
        return bad
    tau = crossing_transversality(tr, w)
    if tau and min(tau) <= 0.0:
        return f"{NOT_TRANSVERSAL} (dM2/ds there {min(tau):.3g} against the jump of k: past the flat arc's birth)"
    return ""


@lru_cache(maxsize=8)
def sadowsky_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The adhesive loop of a Sadowsky ribbon with ``half_twists`` half-twists (cached)."""
    kA, kB = rodloop.STIFFNESS_FACTOR["A"], rodloop.STIFFNESS_FACTOR["B"]
    return FreeBoundaryProblem(
        name=f"sadowsky{half_twists}", cache_key=f"sadowsky{half_twists}",
        phases=(Phase("A", phys.STATES, _rhs(kA), lambda q, p: q.s1),
                Phase("B", phys.STATES, _rhs(kB), lambda q, p: q.s2 - q.s1)),
        unknowns=("s1", "s2"),
        parameters=PARAMETERS,
        conditions=rodloop.twisted_conditions(half_twists),
        admissible=switch_admissible,
        sources=SOURCES,
    )


@lru_cache(maxsize=8)
def sadowsky_ring_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The free ring (no overlap, ``delta = 0``) of a Sadowsky ribbon: phase B alone, length 1."""
    return FreeBoundaryProblem(
        name=f"sadowsky_ring{half_twists}", cache_key=f"sadowsky_ring{half_twists}",
        phases=(Phase("B", phys.STATES, _rhs(1.0), lambda q, p: 1.0),),
        unknowns=(),
        parameters=PARAMETERS,
        conditions=rodloop.twisted_conditions(half_twists, ring=True),
        sources=SOURCES,
    )


#: B of the loop with an arc on the flat region: B1 = [s1, sigma1], the arc Bs = [sigma1, sigma2], B2 = [sigma2, s2].
ARC_PHASES: tuple[str, ...] = ("B1", "Bs", "B2")


def _arc_rhs(z, q, p):
    return phys.kirchhoff_rhs(list(z), phys.sadowsky_arc_curvature(list(z)))


def _arc_conditions(half_twists: int):
    base = rodloop.twisted_conditions(half_twists)

    def conditions(ends, q, p) -> list:
        b1, bs, b2 = (ends[name] for name in ARC_PHASES)
        out = base(Ends({"A": (ends.A.start, ends.A.end), "B": (b1.start, b2.end)}), q, p)
        for left, right in zip(ARC_PHASES[:-1], ARC_PHASES[1:]):
            e, st = ends[left].end, ends[right].start
            out += [(f"[{s}]_{left}/{right} = 0", getattr(e, s) - getattr(st, s)) for s in phys.STATES]
        # entry into the flat region at sigma1: M2 = 0 and M2' = -(t M1 + n.d1) = 0, t = M3/4 (the arc's
        # curvature keeps both along it, so the exit sigma2 is fixed by the closure alone)
        e = bs.start
        d1 = rod.rotation([e.q0, e.q1, e.q2, e.q3])[0]
        out += [("m2(sigma1) = 0", e.m2),
                ("m2'(sigma1) = 0", e.m3 / 4.0 * e.m1 + e.n1 * d1[0] + e.n2 * d1[1] + e.n3 * d1[2])]
        return out

    return conditions


def _arc_admissible(tr, w, p) -> str:
    s1, a, b, s2 = (w[tr.scalar[k]] for k in ("s1", "sigma1", "sigma2", "s2"))
    if not (0.0 <= s1 < a < b < s2 <= 1.0):
        return f"free boundaries out of order (s1={s1:.6g}, sigma1={a:.6g}, sigma2={b:.6g}, s2={s2:.6g})"
    return ""


@lru_cache(maxsize=8)
def sadowsky_arc_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The Sadowsky loop whose B holds an arc on the flat region ``|t| > |k|`` (cached).

    Phases A, B1 = [s1, sigma1], Bs = [sigma1, sigma2] (the arc: ``M2 = 0``, ``t = M3/4``, ``k`` the singular
    control of :func:`atl_ocp.physics.ribbon.sadowsky_arc_curvature`), B2 = [sigma2, s2]; B1 and B2 on the
    classical region (the closed-form inverse of the moment). ``sigma1``, ``sigma2`` are free boundaries:
    entry conditions ``M2 = M2' = 0`` at sigma1; the states continuous at both.
    """
    kA, kB = rodloop.STIFFNESS_FACTOR["A"], rodloop.STIFFNESS_FACTOR["B"]
    return FreeBoundaryProblem(
        name=f"sadowsky_arc{half_twists}", cache_key=f"sadowsky_arc{half_twists}",
        phases=(Phase("A", phys.STATES, _rhs(kA), lambda q, p: q.s1),
                Phase("B1", phys.STATES, _rhs(kB), lambda q, p: q.sigma1 - q.s1),
                Phase("Bs", phys.STATES, _arc_rhs, lambda q, p: q.sigma2 - q.sigma1),
                Phase("B2", phys.STATES, _rhs(kB), lambda q, p: q.s2 - q.sigma2)),
        unknowns=("s1", "s2", "sigma1", "sigma2"),
        parameters=PARAMETERS,
        conditions=_arc_conditions(half_twists),
        admissible=_arc_admissible,
        sources=SOURCES,
    )
