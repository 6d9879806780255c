"""The Wunderlich ribbon's loop whose inflection lies in the overlap A, declared on the problem layer (zero thickness).

For odd ``n`` the topology forces ``k`` to change sign an odd number of times on the ring A + B.
:mod:`atl_ocp.problems.ribbon_wunderlich` puts that inflection (``k = 0``, ``|v| = 2``, the edge
singularity) on B; here it lies in the glued bilayer A (doubled stiffness), at a free boundary ``si`` in
``(0, s1)``, where ``A = M2 + M3 eta = 0`` (the moment conjugate to ``k``: in the bilayer as in B, ``k``
vanishes with it). The stable states beside the Moebius loops at delta = 0.45, w/L = 0.05-0.2, and the
n = 3 loop at delta = 0.2 are of this kind (the discrete ribbon's descents, docs/ribbon.md).

Phases, along the ring (:data:`A_PHASES`, :data:`B_PHASES`):

- A1, ..., A(2 SIDE): each side of ``si`` laid out as a side of B in the other declaration
  (:func:`~atl_ocp.problems.ribbon_wunderlich.side_lengths`): an end phase
  :func:`~atl_ocp.problems.ribbon_wunderlich.a_end` of the side's length long, for eta's boundary layers at
  A's free end (s = 0) and at C's (s1), where the natural conditions hold; then phases graded geometrically
  towards ``si``, where ``k ~ A / ln(1/|A|)`` is not smooth;
- B (no inflection) in three phases, its ends ``a_end`` of B's length long (eta's boundary layers at s1 and s2).

Conditions: the twisted rod's (closure, continuity of r, q, n, M at s1), eta and p_eta continuous at s1,
``eta_B(s2) = (-1)^n eta_A(0)``, ``p_eta_A(0) = (-1)^n p_eta_B(s2)`` (:mod:`atl_ocp.problems.ribbon_wunderlich`),
every state continuous between consecutive phases, and ``A(si) = 0`` at the joint of A's two innermost phases.
Parameters ``p = (delta, width)``; unknowns ``s1, s2, si``.
"""

from __future__ import annotations

from functools import lru_cache

from atl_ocp.ocp.declaration import Ends, FreeBoundaryProblem, Phase
from atl_ocp.problems import ribbon_wunderlich as wdecl
from atl_ocp.problems import twisted as rodloop

__all__ = ["wunderlich_a_declaration", "phase_spans", "inflection_region", "ribbon_conditions", "A_PHASES",
           "B_PHASES", "NAME"]

#: Name (and cache key) prefix of the declaration.
NAME = "wunderlich_a"
#: A: :data:`~atl_ocp.problems.ribbon_wunderlich.SIDE` phases on each side of the inflection (an end phase, then graded).
A_PHASES: tuple[str, ...] = tuple(f"A{i + 1}" for i in range(2 * wdecl.SIDE))
#: B: two end phases and a middle one.
B_PHASES: tuple[str, ...] = ("B1", "B2", "B3")
#: The phase whose end is the inflection ``si`` (A's innermost phase on the side of s = 0).
INFLECTION_AFTER = A_PHASES[wdecl.SIDE - 1]
SOURCES: tuple[str, ...] = wdecl.SOURCES + ("atl_ocp.problems.ribbon_wunderlich_a",)


def lengths(s1, s2, si, width) -> list:
    """Arc lengths of :data:`A_PHASES` then :data:`B_PHASES` (numbers or CasADi symbols)."""
    # each side of the inflection as a side of B in the other declaration: its end phase, then graded towards si
    b, eb = s2 - s1, wdecl.a_end(s2 - s1, width)
    return (wdecl.side_lengths(width, si) + wdecl.side_lengths(width, s1 - si)[::-1]
            + [eb, b - 2.0 * eb, eb])


def ribbon_conditions(half_twists: int, a_phases, b_phases, inflection_after: str):
    """The Wunderlich loop's conditions (see the module) on A in ``a_phases`` and B in ``b_phases`` (in order along
    s), with the inflection ``A(si) = 0`` at the end of the phase ``inflection_after``."""
    base = rodloop.twisted_conditions(half_twists)
    sign = -1.0 if half_twists % 2 else 1.0

    def conditions(ends, q, p) -> list:
        a0, a1 = ends[a_phases[0]].start, ends[a_phases[-1]].end
        b0, b1 = ends[b_phases[0]].start, ends[b_phases[-1]].end
        out = base(Ends({"A": (a0, a1), "B": (b0, b1)}), q, p)
        for names in (b_phases, a_phases):
            for left, right in zip(names[:-1], names[1:]):
                e, st = ends[left].end, ends[right].start
                out += [(f"[{s}]_{left}/{right} = 0", getattr(e, s) - getattr(st, s)) for s in wdecl.STATES]
        e = ends[inflection_after].end
        return out + [("[eta]_s1 = 0", a1.eta - b0.eta), ("[p_eta]_s1 = 0", a1.p_eta - b0.p_eta),
                      ("A(si) = m2 + m3 eta = 0", e.m2 + e.m3 * e.eta),
                      ("eta_B(s2) = (-1)^n eta_A(0)", b1.eta - sign * a0.eta),
                      ("p_eta_A(0) = (-1)^n p_eta_B(s2)", a0.p_eta - sign * b1.p_eta)]

    return conditions


def _admissible(tr, w, p) -> str:
    out = rodloop.twisted_admissible(tr, w, p)
    s1, si = (w[tr.scalar[n]] for n in ("s1", "si"))
    if not out and not 0.0 < si < s1:
        out = f"inflection outside A (si={si:.6g}, s1={s1:.6g})"
    return out


def _phases() -> tuple:
    names = A_PHASES + B_PHASES
    kf = {"A": rodloop.STIFFNESS_FACTOR["A"], "B": rodloop.STIFFNESS_FACTOR["B"]}

    def length(i):
        return lambda q, p: lengths(q.s1, q.s2, q.si, p.width)[i]

    return tuple(Phase(name, wdecl.STATES, wdecl._rhs(kf[name[0]]), length(i)) for i, name in enumerate(names))


@lru_cache(maxsize=4)
def wunderlich_a_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The adhesive loop of a Wunderlich ribbon with an odd number ``half_twists`` of half-twists, its inflection in A."""
    if half_twists % 2 != 1:
        raise ValueError(f"the inflection in A is declared for an odd number of half-twists, got {half_twists!r}")
    return FreeBoundaryProblem(
        name=f"{NAME}{half_twists}", cache_key=f"{NAME}{half_twists}", phases=_phases(),
        unknowns=("s1", "s2", "si"), parameters=wdecl.PARAMETERS,
        conditions=ribbon_conditions(half_twists, A_PHASES, B_PHASES, INFLECTION_AFTER),
        admissible=_admissible, sources=SOURCES)


def inflection_region(problem: FreeBoundaryProblem) -> str:
    """``"A"`` for this module's declaration, ``"B"`` for :mod:`atl_ocp.problems.ribbon_wunderlich`'s."""
    return "A" if problem.name.startswith(NAME) else "B"


def phase_spans(tr, w, width: float) -> dict:
    """``{phase: (start, length)}`` along the ring A + B of a Wunderlich solution of either declaration."""
    if inflection_region(tr.problem) == "B":
        return wdecl.phase_spans(tr, w, width)
    s1, s2, si = (float(w[tr.scalar[n]]) for n in ("s1", "s2", "si"))
    out, start = {}, 0.0
    for name, length in zip(A_PHASES + B_PHASES, lengths(s1, s2, si, width)):
        out[name] = (start, float(length))
        start += float(length)
    return out
