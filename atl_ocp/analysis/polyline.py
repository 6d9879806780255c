"""Distance and crossing queries of points against a polyline, pruned by blocks of segments.

The engine of the body test (:func:`atl_ocp.analysis.contact.self_contact`). Each query returns
exactly what the dense evaluation (every point against every segment, an ``n x (n - 1)`` array; the
test's former code, kept as the reference in ``tests/contact_reference.py``) returns: the same
floating-point formulas are evaluated, pair by pair, on the pairs that can matter, and a block of
:data:`BLOCK` consecutive segments is skipped only when a bound proves that it cannot change the
answer. ``tests/test_contact_fast.py`` checks every field of the two verdicts against each other.
On the 601-point strip of a ``t/L = 0.03`` loop the test takes about a third of the dense one's time.

- :meth:`Segments.basin_ends`: the stretch about a foot segment over which the distance from a point
  grows (the reference's ``_basin``). A step from segment ``c`` to
  ``c + 1`` cannot fall when the point lies behind the starts of both segments (the nearest points are
  their starts, and ``|X - v_{c+1}|^2 >= |X - v_c|^2 + |v_{c+1} - v_c|^2``); a bound on the directions
  and extent of a block proves that for all its segments at once, so only the blocks where the strip
  may turn back towards the point are evaluated. The same with "ahead of the ends" walking down.
- :meth:`Segments.nearest_outside`: the smallest distance to the strip's body outside given
  stretches and where it is attained (first index on ties); a block is evaluated only if its lower
  bound ``|X - c| - rho`` (centre and radius of its vertices) does not exceed a distance already found.
- :func:`first_crossing`: the first proper crossing in row-major order of candidate pairs; pairs of
  blocks whose bounding boxes are disjoint are never expanded.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["BLOCK", "Segments", "first_crossing"]

#: Segments per block.
BLOCK = 8
#: Safety margin of the bounds (units of length; the rounding of the bounds is about 1e-15).
MARGIN = 1e-10
#: Slack of a step of the distance (as in the reference's ``_basin``).
SLACK = 1e-12
#: Walks still open for this many points or fewer are finished on all their remaining steps at once.
TAIL = 32


class Segments:
    """The segments of a polyline ``P`` (shape (n, 2)), grouped in blocks of :data:`BLOCK`.

    Parameters
    ----------
    P : ndarray, shape (n, 2)
        The polyline's vertices (n >= 2).
    block : int, optional
        Segments per block.
    """

    def __init__(self, P: np.ndarray, block: int = BLOCK) -> None:
        P = np.asarray(P, dtype=float)
        self.P = P
        m = self.m = len(P) - 1
        self.ax, self.ay = P[:-1, 0], P[:-1, 1]
        self.abx, self.aby = P[1:, 0] - self.ax, P[1:, 1] - self.ay
        self.L2 = np.maximum(self.abx * self.abx + self.aby * self.aby, 1e-300)
        self.B = B = int(block)
        nb = self.nb = -(-m // B)
        self.bstart = np.arange(nb) * B
        self.bend = np.minimum(self.bstart + B, m)  # exclusive; the block's vertices are bstart..bend
        self.block_of = np.arange(m) // B
        # centre (of the vertices' bounding box) and radius of each block's vertices
        lo = np.minimum(np.minimum.reduceat(P[:m], self.bstart, axis=0), P[self.bend])
        hi = np.maximum(np.maximum.reduceat(P[:m], self.bstart, axis=0), P[self.bend])
        self.lo, self.hi = lo, hi
        c = 0.5 * (lo + hi)
        self.cx, self.cy = c[:, 0], c[:, 1]
        rv = np.hypot(P[:m, 0] - self.cx[self.block_of], P[:m, 1] - self.cy[self.block_of])
        self.rho = np.maximum(np.maximum.reduceat(rv, self.bstart), np.hypot(*(P[self.bend] - c).T))
        # chord of each block (first to last vertex) and the largest distance of a vertex from it: every
        # point of the block's segments lies within ``width`` of the chord (the distance to a segment is
        # convex), so the distance from X to the block is at least dist(X, chord) - width
        self.chord = Segments._chords(P, self.bstart, self.bend)
        cx0, cy0, cdx, cdy, cL2 = self.chord
        b = self.block_of
        tv = np.clip(((P[:m, 0] - cx0[b]) * cdx[b] + (P[:m, 1] - cy0[b]) * cdy[b]) / cL2[b], 0.0, 1.0)
        dv = np.hypot(P[:m, 0] - cx0[b] - tv * cdx[b], P[:m, 1] - cy0[b] - tv * cdy[b])
        self.width = np.maximum.reduceat(dv, self.bstart)  # the end vertex lies on the chord
        # mean unit direction of each block and the largest deviation of a segment's from it
        length = np.sqrt(self.abx * self.abx + self.aby * self.aby)
        with np.errstate(invalid="ignore", divide="ignore"):
            ux, uy = self.abx / length, self.aby / length
            sx, sy = np.add.reduceat(ux, self.bstart), np.add.reduceat(uy, self.bstart)
            norm = np.hypot(sx, sy)
            self.ex, self.ey = sx / norm, sy / norm
            dev = np.hypot(ux - self.ex[self.block_of], uy - self.ey[self.block_of])
            alpha = np.maximum.reduceat(dev, self.bstart)
        self.alpha = np.where(np.isfinite(alpha) & (norm > 0), alpha, np.inf)  # a zero-length segment: no bound

    @staticmethod
    def _chords(P, start, end):
        x0, y0 = P[start, 0], P[start, 1]
        dx, dy = P[end, 0] - x0, P[end, 1] - y0
        return x0, y0, dx, dy, np.maximum(dx * dx + dy * dy, 1e-300)

    # --- exact evaluations (the dense formulas, pair by pair) ----------------------------------------
    def _project(self, X: np.ndarray, i: np.ndarray, k: np.ndarray):
        apx = X[i, 0] - self.ax[k]
        apy = X[i, 1] - self.ay[k]
        t_raw = (apx * self.abx[k] + apy * self.aby[k]) / self.L2[k]
        return apx, apy, t_raw

    def distance(self, X: np.ndarray, i: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Distance from point ``X[i]`` to segment ``k`` (arrays of one shape)."""
        apx, apy, t_raw = self._project(X, i, k)
        t = np.clip(t_raw, 0.0, 1.0)
        return np.hypot(apx - t * self.abx[k], apy - t * self.aby[k])

    def _body_blocks(self, X: np.ndarray, rows: np.ndarray, blocks: np.ndarray):
        """Distance to the body of every segment of block ``blocks[p]`` from ``X[rows[p]]``: (k, value).

        Value as the dense ``inside`` array: along the segment's normal where ``X`` projects onto it, at
        an interior vertex from within the wedge of its two normals, infinite otherwise (also for ``k``
        beyond the block's end).
        """
        B, m = self.B, self.m
        k = self.bstart[blocks][:, None] + np.arange(-1, B + 1)[None, :]  # one segment either side
        valid = (k >= 0) & (k <= m - 1)
        kc = np.clip(k, 0, m - 1)
        r = rows[:, None]
        apx, apy, t_raw = self._project(X, r, kc)
        t = np.clip(t_raw, 0.0, 1.0)
        out = np.hypot(apx - t * self.abx[kc], apy - t * self.aby[kc])
        along = np.where((t_raw >= 0) & (t_raw <= 1), out, np.inf)
        vert = np.hypot(apx, apy)  # distance to segment k's start vertex k
        mid = slice(1, B + 1)
        kk = k[:, mid]
        start_ok = (kk >= 1) & (t_raw[:, :B] > 1) & (t_raw[:, mid] < 0) & valid[:, :B]
        end_ok = (kk <= m - 2) & (t_raw[:, mid] > 1) & (t_raw[:, 2:] < 0) & valid[:, 2:]
        value = np.minimum(along[:, mid], np.where(start_ok, vert[:, mid], np.inf))
        value = np.minimum(value, np.where(end_ok, vert[:, 2:], np.inf))
        inside = valid[:, mid] & (kk < self.bend[blocks][:, None])
        return kk, np.where(inside, value, np.inf), inside

    # --- block bounds --------------------------------------------------------------------------------
    def block_bounds(self, X: np.ndarray):
        """Per point of ``X`` and block: a lower bound of the distance, and whether the point lies behind the
        start or ahead of the end of every segment of the block (``(lower, behind, ahead)``)."""
        dx = X[:, 0:1] - self.cx[None, :]
        dy = X[:, 1:2] - self.cy[None, :]
        r = np.hypot(dx, dy)
        proj = dx * self.ex[None, :] + dy * self.ey[None, :]
        spread = r * self.alpha[None, :] + self.rho[None, :]
        with np.errstate(invalid="ignore"):  # inf * 0 where a point is a block's centre
            behind = proj + spread < -MARGIN  # X behind the start of every segment of the block
            ahead = proj - spread > MARGIN  # X ahead of the end of every segment of the block
        # lower bound of the distance from X to each block (to its chord, less the chord's width)
        x0, y0, cdx, cdy, cL2 = self.chord
        px, py = X[:, 0:1] - x0[None, :], X[:, 1:2] - y0[None, :]
        t = np.clip((px * cdx[None, :] + py * cdy[None, :]) / cL2[None, :], 0.0, 1.0)
        lower = np.hypot(px - t * cdx[None, :], py - t * cdy[None, :]) - self.width[None, :] - MARGIN
        return lower, behind, ahead

    # --- queries -------------------------------------------------------------------------------------
    def basin_ends(self, X: np.ndarray, feet: np.ndarray, bounds=None) -> tuple[np.ndarray, np.ndarray]:
        """First and last segment of the stretch about ``feet[i]`` over which the distance from ``X[i]`` grows.

        Exactly the dense ``_basin``'s mask ``left[i] <= k <= right[i]`` for
        ``D[i, k] = distance(X[i], segment k)``.

        Parameters
        ----------
        X : ndarray, shape (n_x, 2)
            The points.
        feet : ndarray of int, shape (n_x,)
            Their foot segments.
        bounds : tuple, optional
            ``self.block_bounds(X)`` if already computed.

        Returns
        -------
        left, right : ndarray of int
        """
        m, B = self.m, self.B
        nx = len(X)
        feet = np.asarray(feet)
        right = np.full(nx, m - 1)
        left = np.zeros(nx, dtype=int)
        if m < 2 or nx == 0:
            return left, right
        _, behind, ahead = bounds if bounds is not None else self.block_bounds(X)
        nb = self.nb
        ar = np.arange(nb)
        # next block at or after b not proven behind; last block at or before b not proven ahead
        nxt = np.minimum.accumulate(np.where(~behind, ar, nb)[:, ::-1], axis=1)[:, ::-1]
        prv = np.maximum.accumulate(np.where(~ahead, ar, -1), axis=1)
        W = np.arange(B + 2)
        # right end: first step c >= clip(foot) with D[c + 1] - D[c] < -slack
        rows = np.arange(nx)
        pos = np.clip(feet, 0, m - 1)
        while len(rows):
            live = pos <= m - 2
            rows, pos = rows[live], pos[live]
            if not len(rows):
                break
            b = nxt[rows, self.block_of[pos]]
            found = b < nb
            rows, pos, b = rows[found], pos[found], b[found]
            if len(rows) <= TAIL:  # the last few rows: every remaining step at once
                self._tail(X, rows, pos, right, rise=False)
                break
            lo = np.maximum(pos, self.bstart[b] - 1)
            hi = np.minimum(self.bend[b] - 1, m - 2)  # last step of the window
            k = lo[:, None] + W[None, :]  # segments lo .. lo + B + 1: steps lo .. lo + B
            D = self.distance(X, rows[:, None], np.minimum(k, m - 1))
            step = D[:, 1:] - D[:, :-1]
            c = k[:, :-1]
            fall = (step < -SLACK) & (c <= hi[:, None])
            hit = fall.any(axis=1)
            right[rows[hit]] = c[hit, fall[hit].argmax(axis=1)]
            rows, pos = rows[~hit], hi[~hit] + 1
        # left end: one past the last step c < clip(foot - 1) with D[c + 1] - D[c] > slack
        rows = np.arange(nx)
        pos = np.clip(feet - 1, 0, m - 1) - 1
        while len(rows):
            live = pos >= 0
            rows, pos = rows[live], pos[live]
            if not len(rows):
                break
            b = prv[rows, self.block_of[pos + 1]]
            found = b >= 0
            rows, pos, b = rows[found], pos[found], b[found]
            if len(rows) <= TAIL:
                self._tail(X, rows, pos, left, rise=True)
                break
            lo = np.maximum(self.bstart[b] - 1, 0)
            hi = np.minimum(self.bend[b] - 1, pos)
            k = hi[:, None] - B + W[None, :]  # segments hi - B .. hi + 1: steps hi - B .. hi
            D = self.distance(X, rows[:, None], np.maximum(k, 0))
            step = D[:, 1:] - D[:, :-1]
            c = k[:, :-1]
            rise = (step > SLACK) & (c >= lo[:, None])
            hit = rise.any(axis=1)
            last = B - rise[hit, ::-1].argmax(axis=1)  # index of the last rise in the window
            left[rows[hit]] = c[hit, last] + 1
            rows, pos = rows[~hit], lo[~hit] - 1
        return left, right

    def _tail(self, X, rows, pos, out, rise: bool) -> None:
        """Finish the walks of ``rows`` from step ``pos`` on every remaining step (up, or down if ``rise``)."""
        if not len(rows):
            return
        m = self.m
        k = np.arange(m)[None, :]
        D = self.distance(X, rows[:, None], k)
        step = D[:, 1:] - D[:, :-1]
        c = k[:, :-1]
        if rise:
            hit = (step > SLACK) & (c <= pos[:, None])
            found = hit.any(axis=1)
            out[rows[found]] = (m - 2 - hit[found, ::-1].argmax(axis=1)) + 1
        else:
            hit = (step < -SLACK) & (c >= pos[:, None])
            found = hit.any(axis=1)
            out[rows[found]] = hit[found].argmax(axis=1)

    def nearest_outside(self, X: np.ndarray, excluded: list[tuple[np.ndarray, np.ndarray]],
                        bounds=None) -> tuple[np.ndarray, np.ndarray]:
        """Smallest distance from ``X[i]`` to the body of a segment outside the excluded stretches.

        Exactly the dense ``D = np.where(mask, inf, inside); j = D.argmin(axis=1); D[i, j]`` with
        ``mask[i, k]`` true where ``lo[i] <= k <= hi[i]`` for some ``(lo, hi)`` of ``excluded`` (an
        empty stretch has ``lo > hi``).

        Parameters
        ----------
        X : ndarray, shape (n_x, 2)
            The points.
        excluded : list of (lo, hi)
            Stretches of segments left out, per point (arrays of int, shape (n_x,)).
        bounds : tuple, optional
            ``self.block_bounds(X)`` if already computed.

        Returns
        -------
        value, j : ndarray
            The smallest distance (``inf`` if none is finite) and its segment (0 then).
        """
        nx, nb = len(X), self.nb
        lower, behind, ahead = bounds if bounds is not None else self.block_bounds(X)
        s, e = self.bstart[None, :], self.bend[None, :] - 1
        covered = np.zeros(lower.shape, dtype=bool)  # blocks inside the excluded stretches: never evaluated
        for lo, hi in excluded:
            covered |= (lo[:, None] <= s) & (e <= hi[:, None])
        if len(excluded) == 2:  # inside the union of two overlapping or adjacent stretches
            (l1, h1), (l2, h2) = excluded
            for (la, ha), (lb, hb) in (((l1, h1), (l2, h2)), ((l2, h2), (l1, h1))):
                covered |= ((la[:, None] <= s) & (lb <= ha + 1)[:, None] & (la <= lb)[:, None]
                            & (e <= hb[:, None]) & (lb <= hb)[:, None])
        # blocks beside no section of the body: X ahead of the ends of all their segments and of the next
        # block's (no segment projects X inside, no vertex wedge holds it), or behind the starts of all
        # their segments and of the previous block's
        ahead_next = np.c_[ahead[:, 1:], np.ones((len(X), 1), dtype=bool)]
        behind_prev = np.c_[np.ones((len(X), 1), dtype=bool), behind[:, :-1]]
        lower = np.where(covered | (ahead & ahead_next) | (behind & behind_prev), np.inf, lower)
        order = np.argsort(lower, axis=1, kind="stable")
        first = order[:, 0]
        rows_all = np.arange(nx)

        def evaluate(rows, blocks):
            kk, val, _ = self._body_blocks(X, rows, blocks)
            for lo, hi in excluded:
                val = np.where((lo[rows, None] <= kk) & (kk <= hi[rows, None]), np.inf, val)
            return kk, val

        # a distance found in the nearest block(s) bounds which blocks can hold the smallest one
        has = np.isfinite(lower[rows_all, first])
        kk, val = evaluate(rows_all[has], first[has])
        best = np.full(nx, np.inf)
        best[has] = val.min(axis=1)
        for depth in range(1, min(4, nb)):
            more = np.isinf(best) & np.isfinite(lower[rows_all, order[:, depth]])
            if not more.any():
                break
            _, v = evaluate(rows_all[more], order[more, depth])
            best[more] = np.minimum(best[more], v.min(axis=1))
        cand_r, cand_b = np.nonzero(np.isfinite(lower) & (lower <= best[:, None]))
        kk, val = evaluate(cand_r, cand_b)
        value = np.full(nx, np.inf)
        j = np.zeros(nx, dtype=int)
        if len(cand_r):  # np.nonzero lists the pairs row by row
            heads = np.flatnonzero(np.r_[True, cand_r[1:] != cand_r[:-1]])
            rows = cand_r[heads]
            value[rows] = np.minimum.reduceat(val.min(axis=1), heads)
            # the first segment attaining it (np.argmin's choice on ties)
            at = np.where(val == value[cand_r][:, None], kk, self.m).min(axis=1)
            first_k = np.minimum.reduceat(at, heads)
            j[rows] = np.where(np.isfinite(value[rows]), first_k, 0)
        return value, j


def _block_boxes(P: np.ndarray, B: int):
    m = len(P) - 1
    start = np.arange(0, m, B)
    end = np.minimum(start + B, m)
    lo = np.minimum(np.minimum.reduceat(P[:m], start, axis=0), P[end])
    hi = np.maximum(np.maximum.reduceat(P[:m], start, axis=0), P[end])
    return start, end, lo, hi


def first_crossing(P: np.ndarray, Q: np.ndarray | None = None,
                   skip: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None, *,
                   tolerance: float, block: int = BLOCK) -> tuple[int, int, float] | None:
    """First proper crossing of a segment of polyline P with one of Q (P itself if None): (k, l, margin).

    Exactly the reference's ``_crossings``: candidates are the pairs
    whose bounding boxes overlap (adjacent segments of one polyline, and pairs for which ``skip(k, l)``
    is true, left out), the first in row-major order that crosses by more than ``tolerance`` from
    every end is returned with its margin (the smallest distance of an end point from the other
    segment's line).
    """
    same = Q is None
    Q = P if same else Q
    if len(P) < 2 or len(Q) < 2:
        return None
    B = int(block)
    sp, ep, lop, hip = _block_boxes(P, B)
    sq, eq, loq, hiq = (sp, ep, lop, hip) if same else _block_boxes(Q, B)
    over = ((lop[:, None, 0] <= hiq[None, :, 0]) & (loq[None, :, 0] <= hip[:, None, 0])
            & (lop[:, None, 1] <= hiq[None, :, 1]) & (loq[None, :, 1] <= hip[:, None, 1]))
    if same:
        over = np.triu(over)
    bp, bq = np.nonzero(over)
    if not len(bp):
        return None
    off = np.arange(B)
    k = (sp[bp][:, None, None] + off[None, :, None]) + 0 * off[None, None, :]
    l = (sq[bq][:, None, None] + off[None, None, :]) + 0 * off[None, :, None]
    ok_idx = (k < ep[bp][:, None, None]) & (l < eq[bq][:, None, None])
    k, l = k[ok_idx], l[ok_idx]
    a, b, c, e = P[:-1][k], P[1:][k], Q[:-1][l], Q[1:][l]
    lo_p, hi_p = np.minimum(a, b), np.maximum(a, b)
    lo_q, hi_q = np.minimum(c, e), np.maximum(c, e)
    cand = ((lo_p[:, 0] <= hi_q[:, 0]) & (lo_q[:, 0] <= hi_p[:, 0])
            & (lo_p[:, 1] <= hi_q[:, 1]) & (lo_q[:, 1] <= hi_p[:, 1]))
    if same:
        cand &= l >= k + 2
    if skip is not None:
        cand &= ~skip(k, l)
    if not cand.any():
        return None
    k, l, a, b, c, e = k[cand], l[cand], a[cand], b[cand], c[cand], e[cand]
    ab, ce = b - a, e - c
    Lab = np.maximum(np.hypot(ab[:, 0], ab[:, 1]), 1e-300)
    Lce = np.maximum(np.hypot(ce[:, 0], ce[:, 1]), 1e-300)

    def side(p0, d, L0, q):  # signed distance of q from the line through p0 along d
        return (d[:, 0] * (q[:, 1] - p0[:, 1]) - d[:, 1] * (q[:, 0] - p0[:, 0])) / L0

    o1, o2 = side(a, ab, Lab, c), side(a, ab, Lab, e)
    o3, o4 = side(c, ce, Lce, a), side(c, ce, Lce, b)
    tol = tolerance
    ok = (o1 * o2 < 0) & (o3 * o4 < 0)
    ok &= (np.abs(o1) > tol) & (np.abs(o2) > tol) & (np.abs(o3) > tol) & (np.abs(o4) > tol)
    if not ok.any():
        return None
    w = np.flatnonzero(ok)
    i = w[np.lexsort((l[w], k[w]))[0]]
    margin = float(min(abs(o1[i]), abs(o2[i]), abs(o3[i]), abs(o4[i])))
    return int(k[i]), int(l[i]), margin
