"""The dense O(n^2) admissibility test of atl_ocp (every point against every segment), as it was.

The reference that :func:`atl_ocp.analysis.contact.self_contact` (pruned by
:mod:`atl_ocp.analysis.polyline`) must agree with exactly: ``tests/test_contact_fast.py``.
"""

from __future__ import annotations

import math

import numpy as np

from atl_ocp.analysis.contact import CROSSING_TOLERANCE, Contact, Violation, _strip


def _point_segment_distance(X: np.ndarray, P: np.ndarray, body: bool = False):
    """Distance from every point X to every segment of the polyline P, shape (len(X), len(P) - 1).

    With ``body`` also the distance to the segment's part of the strip's body as a second array: along
    the normal of the segment where X projects onto it, at an interior vertex only from within the
    wedge between its two segments' normals, and never beyond the strip's square free ends (infinite
    where X lies beside no section of that segment).
    """
    # component by component on (len(X), len(P) - 1) arrays (no (n, m, 2) temporaries: about twice as fast)
    ax, ay = P[:-1, 0], P[:-1, 1]
    abx, aby = P[1:, 0] - ax, P[1:, 1] - ay
    L2 = np.maximum(abx * abx + aby * aby, 1e-300)
    apx = X[:, 0:1] - ax[None, :]
    apy = X[:, 1:2] - ay[None, :]
    t_raw = (apx * abx + apy * aby) / L2
    t = np.clip(t_raw, 0.0, 1.0)
    out = np.hypot(apx - t * abx, apy - t * aby)
    if not body:
        return out
    along = np.where((t_raw >= 0) & (t_raw <= 1), out, np.inf)
    # interior vertex v (start of segment v, end of v - 1): X beyond the end of v - 1 and before v's start
    vert = np.hypot(X[:, None, 0] - P[None, 1:-1, 0], X[:, None, 1] - P[None, 1:-1, 1])
    wedge = (t_raw[:, :-1] > 1) & (t_raw[:, 1:] < 0)
    vert = np.where(wedge, vert, np.inf)
    inside = along.copy()
    inside[:, 1:] = np.minimum(inside[:, 1:], vert)  # vertex at the start of segments 1..m-1
    inside[:, :-1] = np.minimum(inside[:, :-1], vert)  # and at the end of segments 0..m-2
    return out, inside


def _basin(D: np.ndarray, foot: np.ndarray) -> np.ndarray:
    """Mask (n, n - 1) of the segments about ``foot[i]`` over which the distance from point i grows.

    From segment ``foot[i]`` (and ``foot[i] - 1``) outwards along the strip, as long as the
    distance to the next segment does not fall.
    """
    n, m = D.shape
    k = np.arange(m)
    step = np.diff(D, axis=1)  # step[i, k] = D[i, k+1] - D[i, k]
    slack = 1e-12
    fr = np.clip(foot, 0, m - 1)
    # right end: first k >= foot with step[k] < -slack
    falls = (step < -slack) & (k[None, :-1] >= fr[:, None])
    right = np.where(falls.any(axis=1), falls.argmax(axis=1), m - 1)
    # left end: last k <= foot - 1 with step[k - 1] > slack, i.e. D[k-1] < D[k] (walking left it falls)
    fl = np.clip(foot - 1, 0, m - 1)
    rises = (step > slack) & (k[None, :-1] < fl[:, None])
    last = m - 2 - np.argmax(rises[:, ::-1], axis=1)
    left = np.where(rises.any(axis=1), last + 1, 0)
    mask = (k[None, :] >= left[:, None]) & (k[None, :] <= right[:, None])
    return mask


def _crossings(P: np.ndarray, Q: np.ndarray | None = None,
               skip: np.ndarray | None = None) -> tuple[int, int, float] | None:
    """First proper crossing of a segment of polyline P with one of Q (P itself if None): (k, l, margin).

    Adjacent segments of one polyline are not compared; ``skip`` (shape (len(P) - 1, len(Q) - 1)) masks
    other pairs not to test. The margin is the smallest distance of an end point from the other segment's
    line; crossings within :data:`CROSSING_TOLERANCE` of an end count as touching.
    """
    same = Q is None
    Q = P if same else Q
    if len(P) < 2 or len(Q) < 2:
        return None
    a, b, c, e = P[:-1], P[1:], Q[:-1], Q[1:]
    # candidates: pairs whose bounding boxes overlap (the orientation tests only for those)
    lo_p, hi_p = np.minimum(a, b), np.maximum(a, b)
    lo_q, hi_q = np.minimum(c, e), np.maximum(c, e)
    cand = ((lo_p[:, None, 0] <= hi_q[None, :, 0]) & (lo_q[None, :, 0] <= hi_p[:, None, 0])
            & (lo_p[:, None, 1] <= hi_q[None, :, 1]) & (lo_q[None, :, 1] <= hi_p[:, None, 1]))
    if same:
        cand = np.triu(cand, 2)  # each pair once, neighbours left out
    if skip is not None:
        cand &= ~skip
    k, l = np.nonzero(cand)
    if len(k) == 0:
        return None
    a, b, c, e = a[k], b[k], c[l], e[l]
    ab, ce = b - a, e - c
    Lab = np.maximum(np.hypot(ab[:, 0], ab[:, 1]), 1e-300)
    Lce = np.maximum(np.hypot(ce[:, 0], ce[:, 1]), 1e-300)

    def side(p0, d, L0, q):  # signed distance of q from the line through p0 along d
        return (d[:, 0] * (q[:, 1] - p0[:, 1]) - d[:, 1] * (q[:, 0] - p0[:, 0])) / L0

    o1, o2 = side(a, ab, Lab, c), side(a, ab, Lab, e)
    o3, o4 = side(c, ce, Lce, a), side(c, ce, Lce, b)
    tol = CROSSING_TOLERANCE
    ok = (o1 * o2 < 0) & (o3 * o4 < 0)
    ok &= (np.abs(o1) > tol) & (np.abs(o2) > tol) & (np.abs(o3) > tol) & (np.abs(o4) > tol)
    if not ok.any():
        return None
    i = int(np.argmax(ok))
    margin = float(min(abs(o1[i]), abs(o2[i]), abs(o3[i]), abs(o4[i])))
    return int(k[i]), int(l[i]), margin


def self_contact_dense(sol, *, overhang: float = 0.0) -> Contact:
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
    cross = _crossings(P)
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
        glued = ((is_inner & (reg == "C"))[:, None] & (is_outer & (reg == "A"))[None, :])
        glued |= glued.T
        skip = glued
        skip[0, -1] = skip[-1, 0] = True  # the polyline is closed
        if not crosses:
            hit = _crossings(bound, None, skip)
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
        Dc = _point_segment_distance(P, P)
        own = _basin(Dc, idx)
        left_s = np.where(own, seg_mid_s[None, :], np.inf).min(axis=1)
        right_s = np.where(own, seg_mid_s[None, :], -np.inf).max(axis=1)
        interior = (idx > 0) & (idx < n - 1)
        if interior.any():
            exclusion = float(np.min(np.minimum(S - left_s, right_s - S)[interior]))
        worst = None
        for face, sign in ((inner, 1.0), (outer, -1.0)):
            D, Dbody = _point_segment_distance(face, P, body=True)
            near = _basin(D, idx)
            has_partner = partner >= 0
            if has_partner.any():
                near[has_partner] |= _basin(D[has_partner], partner[has_partner])
            Dm = np.where(near, np.inf, Dbody)
            j = np.argmin(Dm, axis=1)
            dmin = Dm[idx, j] + 0.5 * tau  # as a centreline distance: the layers need tau
            for i in np.flatnonzero(np.isfinite(dmin)):
                other = seg_region[j[i]]
                if R[i] == other:
                    clear_self = min(clear_self, float(dmin[i]))
                elif "B" in (R[i], other) or "D" in (R[i], other):
                    clear_overlap = min(clear_overlap, float(dmin[i]))
            i = int(np.argmin(dmin))
            if worst is None or dmin[i] < worst[0]:
                worst = (float(dmin[i]), i, int(j[i]))
        if worst is not None and worst[0] < tau - 2.0 * sag - 1e-12:
            dm, i, lo = worst
            violations.append(Violation("overlap", str(R[i]), float(S[i]), float(tau - dm),
                                        str(seg_region[lo]), float(seg_mid_s[lo])))
    reason = "; ".join(v.message for v in violations)
    return Contact(not violations, tuple(violations), kappa, clear_overlap, clear_self, crosses, exclusion,
                   overhang, reason)
