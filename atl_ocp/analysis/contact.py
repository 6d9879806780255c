"""Physical admissibility of a loop: the strip's body, thickness included.

The strip runs from its inner free end (s = 0) through A, B and C to its
outer free end (s = 1), and on along the straight overhang D if one is
given; every part is a layer of thickness tau about its centreline, so its
faces lie at ``r +- (tau/2) d1`` with ``d1 = (cos theta, -sin theta)``. A
shape is physical when

1. **curvature**: both faces of every layer have a positive radius,
   ``|u| tau/2 < 1`` in A, B and C (C's own curvature ``u_A/(1 + tau u_A)``);
2. **crossing**: no two pieces of the centreline, and (tau > 0) no two pieces
   of the faces, cross (the glued A/C interface, where A's outer face is C's
   inner face, excepted; crossings within 1e-7 of a segment's end, where the
   layers meet at s1 and s2, are touching, not crossing);
3. **overlap** (tau > 0): two layers' bodies do not overlap, i.e. any two
   centreline points of the strip are at least tau apart unless they are
   neighbours. Neighbours are scaled by the local geometry, not a fixed
   margin: from each point the distance to the rest of the strip grows along
   the strip on both sides of its foot until the strip turns back; the
   stretch over which it grows (and the same stretch about the point's glued
   partner across the A/C interface) is left out, and every other stretch
   must keep its distance at least tau. A strip that comes back towards
   itself is so checked wherever it comes back, however close to a junction.

Distances are measured from sample points to the chords of the sampled
centreline; they are accepted down to ``tau`` less twice the largest chord
sagitta ``h^2 |u| / 8`` (the polyline's own error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from atl_ocp.analysis.polyline import Segments, first_crossing

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["Contact", "Violation", "self_contact", "CROSSING_TOLERANCE"]

#: Crossings closer than this (units of L) to a segment's end count as touching.
CROSSING_TOLERANCE = 1e-7


@dataclass(frozen=True)
class Violation:
    """One failed admissibility condition.

    Attributes
    ----------
    condition : {"curvature", "crossing", "overlap"}
        Which condition failed (see the module docstring).
    region, region_other : str
        Region(s) where it fails (``"A"``, ``"B"``, ``"C"``, ``"D"``; the
        second empty for ``curvature``).
    s, s_other : float
        Arc length of the strip (0 at the inner free end, 1 at the outer one)
        where it fails worst (``s_other`` NaN for ``curvature``).
    amount : float
        How much: ``max |u| tau/2 - 1`` (curvature), ``tau - distance``
        (overlap depth), the crossing's distance from the nearest segment
        end (crossing).
    """

    condition: str
    region: str
    s: float
    amount: float
    region_other: str = ""
    s_other: float = math.nan

    @property
    def message(self) -> str:
        """One line: what failed, where, by how much."""
        if self.condition == "curvature":
            return (f"curvature: |u| tau/2 = {1 + self.amount:.4g} >= 1 in region {self.region} at s={self.s:.4g} "
                    f"(a face would have a negative radius)")
        if self.condition == "crossing":
            return (f"crossing: region {self.region} (s={self.s:.4g}) crosses region {self.region_other} "
                    f"(s={self.s_other:.4g})")
        return (f"overlap: region {self.region} (s={self.s:.4g}) comes within tau - {self.amount:.3g} of region "
                f"{self.region_other} (s={self.s_other:.4g}): the layers' bodies overlap by {self.amount:.3g}")


@dataclass(frozen=True)
class Contact:
    """Result of the admissibility test (see the module docstring).

    Attributes
    ----------
    physical : bool
        Every condition holds.
    violations : tuple of Violation
        The conditions that failed, worst first within each condition.
    curvature : float
        Largest ``|u| tau/2`` over the layers (must stay below 1).
    clearance_overlap : float
        Smallest centreline distance from B (and D) to A or C away from the
        neighbours (must be at least tau; ``inf`` if nothing is checked).
    clearance_self : float
        Smallest centreline distance between non-neighbouring points of one
        region.
    crosses : bool
        Centrelines or faces cross.
    exclusion : float
        Smallest neighbourhood left out about a point (half-width in arc
        length of the stretch where the distance from it grows).
    overhang : float
        Length of the overhang D included (units of L).
    reason : str
        Empty if physical, otherwise the violations' messages.
    """

    physical: bool
    violations: tuple[Violation, ...]
    curvature: float
    clearance_overlap: float
    clearance_self: float
    crosses: bool
    exclusion: float
    overhang: float
    reason: str

    def to_json(self) -> dict:
        """The verdict as a JSON-serialisable dict (infinite clearances as None).

        Returns
        -------
        dict
            ``physical``, ``curvature``, clearances and the violations.
        """
        def num(x: float):
            return x if math.isfinite(x) else None

        return {
            "physical": self.physical,
            "curvature": self.curvature,
            "clearance_overlap": num(self.clearance_overlap),
            "clearance_self": num(self.clearance_self),
            "violations": [{"condition": v.condition, "region": v.region, "s": v.s, "amount": v.amount,
                            "region_other": v.region_other, "s_other": num(v.s_other), "message": v.message}
                           for v in self.violations],
        }


def _strip(sol: "LoopSolution", overhang: float):
    """The strip's centreline in order of arc length: points, s, region, theta, curvature, glued partner."""
    tau = sol.tau
    parts = [("A", sol.A.s, sol.A), ("B", sol.B.s, sol.B)]
    if tau > 0:
        parts.append(("C", sol.C.s, sol.C))
    P, S, R, TH, U = [], [], [], [], []
    for name, s, f in parts:
        P.append(np.column_stack([f.x, f.y]))
        S.append(np.asarray(s, float))
        R += [name] * len(s)
        TH.append(np.asarray(f.theta, float))
        U.append(np.asarray(f.u, float))
    if overhang > 0:
        # straight, unloaded, from the outer free end (C's end at s = 1; A's end at tau = 0)
        end = sol.C if tau > 0 else sol.A
        th = float(end.theta[-1])
        n = max(2, int(math.ceil(overhang / 0.0025)) + 1)
        xi = np.linspace(0.0, overhang, n)[1:]
        P.append(np.column_stack([end.x[-1] + xi * math.sin(th), end.y[-1] + xi * math.cos(th)]))
        S.append(1.0 + xi)
        R += ["D"] * len(xi)
        TH.append(np.full(len(xi), th))
        U.append(np.zeros(len(xi)))
    P, S, TH, U = np.vstack(P), np.concatenate(S), np.concatenate(TH), np.concatenate(U)
    R = np.array(R)
    # one point where two regions meet (B starts at A's end, C at B's end)
    keep = np.r_[True, np.hypot(*np.diff(P, axis=0).T) > 1e-9]
    nA = len(sol.A.s)
    partner = np.full(len(P), -1)
    if tau > 0:  # A's sample j and C's sample j are the two sides of one section of the overlap
        iC0 = nA + len(sol.B.s)
        partner[:nA] = iC0 + np.arange(nA)
        partner[iC0:iC0 + nA] = np.arange(nA)
    old_to_new = np.cumsum(keep) - 1
    partner = np.where(partner >= 0, old_to_new[np.maximum(partner, 0)], -1)[keep]
    return P[keep], S[keep], R[keep], TH[keep], U[keep], partner


def self_contact(sol: "LoopSolution", *, overhang: float = 0.0) -> Contact:
    """Admissibility test of a loop's body (see the module docstring).

    Parameters
    ----------
    sol : LoopSolution
        A solved loop (its sampled fields of A, B and C are used).
    overhang : float, optional
        Length of the straight overhang D beyond the outer free end, in units
        of L (default 0: none).

    Returns
    -------
    Contact
        The verdict, the clearances and every failed condition with where and
        by how much.

    Raises
    ------
    ValueError
        If ``overhang`` is negative or not finite.
    """
    overhang = float(overhang)
    if not math.isfinite(overhang) or overhang < 0:
        raise ValueError(f"overhang must be a finite length >= 0 (units of L), got {overhang!r}")
    tau = float(sol.tau)
    P, S, R, TH, U, partner = _strip(sol, overhang)
    n = len(P)
    violations: list[Violation] = []

    # 1. curvature: both faces keep a positive radius
    curv = np.abs(U) * tau / 2
    i_c = int(np.argmax(curv)) if n else 0
    kappa = float(curv[i_c]) if n else 0.0
    if not kappa < 1.0:
        violations.append(Violation("curvature", str(R[i_c]), float(S[i_c]), kappa - 1.0))

    # 2. crossings of the centreline, then of the faces
    crosses = False
    cross = first_crossing(P, tolerance=CROSSING_TOLERANCE)
    if cross is not None:
        k, l, margin = cross
        violations.append(Violation("crossing", str(R[k]), float(S[k]), margin, str(R[l]), float(S[l])))
        crosses = True
    clear_overlap = clear_self = math.inf
    exclusion = math.inf
    if tau > 0 and n > 2:
        d1 = np.column_stack([np.cos(TH), -np.sin(TH)])
        inner, outer = P + 0.5 * tau * d1, P - 0.5 * tau * d1
        m = n - 1
        # the body's boundary, one closed polyline: inner face, end cap, outer face backwards, cap at s = 0
        bound = np.vstack([inner, outer[::-1], inner[:1]])
        seg_pt = np.r_[np.arange(m), n - 1, m - 1 - np.arange(m), 0]  # the strip point (segment) each side is at
        is_outer = np.r_[np.zeros(m, bool), False, np.ones(m, bool), False]
        is_inner = np.r_[np.ones(m, bool), False, np.zeros(m, bool), False]
        reg = R[np.minimum(seg_pt, n - 1)]
        # C's inner face is A's outer face (the glued interface): those sides touch along their length
        c_inner, a_outer = is_inner & (reg == "C"), is_outer & (reg == "A")
        last = len(bound) - 2

        def skip(k, l):
            closed = ((k == 0) & (l == last)) | ((k == last) & (l == 0))  # the polyline is closed
            return (c_inner[k] & a_outer[l]) | (c_inner[l] & a_outer[k]) | closed

        if not crosses:
            hit = first_crossing(bound, None, skip, tolerance=CROSSING_TOLERANCE)
            if hit is not None:
                k, l, margin = hit
                a, b = min(seg_pt[k], n - 1), min(seg_pt[l], n - 1)
                violations.append(Violation("crossing", str(R[a]), float(S[a]), margin, str(R[b]), float(S[b])))
                crosses = True

        # 3. overlap: faces against the centreline, outside the neighbourhoods
        seg_region = R[:-1]
        seg_mid_s = 0.5 * (S[:-1] + S[1:])
        seg_len = np.hypot(*np.diff(P, axis=0).T)
        u_seg = np.maximum(np.abs(U[:-1]), np.abs(U[1:]))
        sag = float(np.max(seg_len**2 * u_seg / 8.0))
        idx = np.arange(n)
        # the distances of every point to every segment, evaluated only where they can matter
        # (atl_ocp.analysis.polyline: the same numbers as the dense n x (n - 1) arrays)
        segs = Segments(P)
        # every query at once: the centreline's points and both faces' (rows of X), each about its own foot,
        # and the faces' points about their glued partners
        X = np.vstack([P, inner, outer])
        bounds = segs.block_bounds(X)
        sub = np.flatnonzero(partner >= 0)
        ends = segs.basin_ends(X, np.r_[idx, idx, idx, partner[sub], partner[sub]], bounds,
                               rows=np.r_[np.arange(3 * n), n + sub, 2 * n + sub])
        left, right = ends[0][:n], ends[1][:n]
        if np.all(np.diff(seg_mid_s) >= 0):
            left_s, right_s = seg_mid_s[left], seg_mid_s[right]
        else:  # pragma: no cover  (S increases along the strip)
            k = np.arange(n - 1)[None, :]
            own = (left[:, None] <= k) & (k <= right[:, None])
            left_s = np.where(own, seg_mid_s[None, :], np.inf).min(axis=1)
            right_s = np.where(own, seg_mid_s[None, :], -np.inf).max(axis=1)
        interior = (idx > 0) & (idx < n - 1)
        if interior.any():
            exclusion = float(np.min(np.minimum(S - left_s, right_s - S)[interior]))
        # both faces together (inner then outer), outside their basins and their partners' (empty if none)
        near = [(ends[0][n:3 * n], ends[1][n:3 * n])]
        if len(sub):
            lo2, hi2 = np.ones(2 * n, dtype=int), np.zeros(2 * n, dtype=int)
            lo2[np.r_[sub, n + sub]], hi2[np.r_[sub, n + sub]] = ends[0][3 * n:], ends[1][3 * n:]
            near.append((lo2, hi2))
        dbody, j = segs.nearest_outside(X[n:], near, tuple(b[n:] for b in bounds))
        dmin = dbody + 0.5 * tau  # as a centreline distance: the layers need tau
        RR = np.r_[R, R]
        fin = np.isfinite(dmin)
        other = seg_region[j]
        same = fin & (RR == other)
        with_b = (RR == "B") | (other == "B") | (RR == "D") | (other == "D")
        if same.any():
            clear_self = min(clear_self, float(dmin[same].min()))
        if (fin & ~same & with_b).any():
            clear_overlap = min(clear_overlap, float(dmin[fin & ~same & with_b].min()))
        i = int(np.argmin(dmin[:n]))  # the inner face's worst, unless the outer face's is smaller
        o = n + int(np.argmin(dmin[n:]))
        i = o if dmin[o] < dmin[i] else i
        worst = (float(dmin[i]), i % n, int(j[i]))
        if worst[0] < tau - 2.0 * sag - 1e-12:
            dm, i, lo = worst
            violations.append(Violation("overlap", str(R[i]), float(S[i]), float(tau - dm),
                                        str(seg_region[lo]), float(seg_mid_s[lo])))
    reason = "; ".join(v.message for v in violations)
    return Contact(not violations, tuple(violations), kappa, clear_overlap, clear_self, crosses, exclusion,
                   overhang, reason)


def admissibility_warning(delta: float, tau: float, *, overhang: float = 0.0, mesh=None) -> str:
    """Why the loop at ``(delta, tau)`` cannot stand behind a G_c: empty if it is physical and principal.

    Solves the loop (:func:`~atl_ocp.solving.loop.solve.solve_loop`, principal branch) and tests its body
    with the overhang included (:func:`self_contact`).

    Parameters
    ----------
    delta, tau : float
        The state.
    overhang : float, optional
        Overhang D in units of this loop's L.
    mesh : Mesh, optional
        Discretisation (default: the solver's, refined automatically).

    Returns
    -------
    str
        ``""``, or one line saying what is wrong (unphysical, another branch, or no loop).
    """
    from atl_ocp.solving.loop.solve import SolveError, solve_loop

    try:
        sol = solve_loop(delta, tau, mesh=mesh)
    except SolveError as exc:
        return f"no certified loop on the principal branch at delta={delta:.6g}, tau={tau:.6g}: {exc}"
    c = self_contact(sol, overhang=overhang) if overhang > 0 else sol.contact
    notes = []
    if not c.physical:
        notes.append(f"the loop at delta={delta:.6g}, tau={tau:.6g} is not physical: {c.reason}")
    if sol.branch != "principal":
        notes.append(f"the loop at delta={delta:.6g}, tau={tau:.6g} is on branch {sol.branch}")
    return "; ".join(notes)
