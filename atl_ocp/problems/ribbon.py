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

from atl_ocp.ocp.declaration import FreeBoundaryProblem, Phase
from atl_ocp.physics import ribbon as phys
from atl_ocp.problems import twisted as rodloop

__all__ = ["sadowsky_declaration", "sadowsky_ring_declaration", "PARAMETERS"]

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
        admissible=rodloop.twisted_admissible,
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
