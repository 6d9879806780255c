"""Distance and crossing queries of points against a polyline, pruned by blocks of segments.

The engine of the body test (:func:`atl_ocp.analysis.contact.self_contact`). Each query returns
exactly what the dense evaluation (every point against every segment, an ``n x (n - 1)`` array; the
test's former code, kept as the reference in ``tests/contact_reference.py``) returns: the same
floating-point formulas are evaluated, pair by pair, on the pairs that can matter, and a block of
:data:`BLOCK` consecutive segments is skipped only when a bound proves that it cannot change the
answer. ``tests/test_contact_fast.py`` checks every field of the two verdicts against each other.
On the 601-point strip of a ``t/L = 0.03`` loop the test takes about 12 ms
(``scripts/bench_contact.py``).

- :meth:`Segments.basin_ends`: the stretch about a foot segment over which the distance from a point
  grows (the reference's ``_basin``). A step from segment ``c`` to
  ``c + 1`` cannot fall when the point lies behind the starts of both segments (the nearest points are
  their starts, and ``|X - v_{c+1}|^2 >= |X - v_c|^2 + |v_{c+1} - v_c|^2``); a bound on the directions
  and extent of a block proves that for all its segments at once, so only the blocks where the strip
  may turn back towards the point are evaluated. The same with "ahead of the ends" walking down. All
  queries walk together (both directions, any number of points and feet: ``rows``), one window of
  ``B + 2`` segments per walk and step, and a window is evaluated only if a step in it can fall
  (``_falls``).
- :meth:`Segments.nearest_outside`: the smallest distance to the strip's body outside given
  stretches and where it is attained (first index on ties); only blocks beside a section of the body
  and outside the stretches are open, and of a point with more than :data:`FEW` open blocks a block is
  evaluated only if its lower bound (the distance to its chord less the chord's width) does not exceed
  a distance already found.
- :func:`~atl_ocp.analysis.crossings.first_crossing`: the first proper crossing in row-major order of candidate pairs; pairs of
  blocks whose bounding boxes are disjoint are never expanded, nor a block with itself or its
  successor when their segments turn by less than a half turn (the polyline is monotone there).
"""

from __future__ import annotations


import numpy as np

__all__ = ["BLOCK", "Segments"]

#: Segments per block.
BLOCK = 8
#: Safety margin of the bounds (units of length; the rounding of the bounds is about 1e-15).
MARGIN = 1e-10
#: Slack of a step of the distance (as in the reference's ``_basin``).
SLACK = 1e-12
#: Walks still open for this many points or fewer are finished on all their remaining steps at once.
TAIL = 32
#: Elements of a temporary array of the bounds (rows at a time times blocks; they stay in the cache).
CHUNK = 16384
#: Walks of the basins evaluated at a time.
WALKS = 1024
#: Points with this many open blocks or fewer have their nearest distance evaluated on all of them.
FEW = 16
#: Largest magnitude of the coordinates for which the walks screen their windows (see ``_falls``).
SCREEN = 64.0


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
        b = self.block_of
        # each block's chord (first to last vertex): its midpoint, unit direction and half length
        x0, y0 = P[self.bstart, 0], P[self.bstart, 1]
        cdx, cdy = P[self.bend, 0] - x0, P[self.bend, 1] - y0
        clen = np.hypot(cdx, cdy)
        flat = clen > 0
        self.ux = np.where(flat, cdx / np.where(flat, clen, 1.0), 1.0)
        self.uy = np.where(flat, cdy / np.where(flat, clen, 1.0), 0.0)
        self.mx, self.my = x0 + 0.5 * cdx, y0 + 0.5 * cdy
        self.half = 0.5 * clen
        # radius of the vertices about the midpoint, and the largest distance of a vertex from the chord:
        # every point of the block's segments lies within ``width`` of the chord (the distance to a segment
        # is convex), so the distance from X to the block is at least dist(X, chord) - width
        rv = np.hypot(P[:m, 0] - self.mx[b], P[:m, 1] - self.my[b])
        self.rho = np.maximum(np.maximum.reduceat(rv, self.bstart), np.hypot(P[self.bend, 0] - self.mx,
                                                                              P[self.bend, 1] - self.my))
        cL2 = np.maximum(cdx * cdx + cdy * cdy, 1e-300)
        tv = np.clip(((P[:m, 0] - x0[b]) * cdx[b] + (P[:m, 1] - y0[b]) * cdy[b]) / cL2[b], 0.0, 1.0)
        dv = np.hypot(P[:m, 0] - x0[b] - tv * cdx[b], P[:m, 1] - y0[b] - tv * cdy[b])
        self.width = np.maximum.reduceat(dv, self.bstart)  # the end vertex lies on the chord
        # the largest deviation of a segment's unit direction from the chord's
        length = np.sqrt(self.abx * self.abx + self.aby * self.aby)
        with np.errstate(invalid="ignore", divide="ignore"):
            dev = np.hypot(self.abx / length - self.ux[b], self.aby / length - self.uy[b])
            alpha = np.maximum.reduceat(dev, self.bstart)
        self.alpha = np.where(np.isfinite(alpha) & flat, alpha, np.inf)  # a zero-length segment: no bound
        # the windows (B + 2 consecutive segments from a start, up or down, clipped to the ends) of the
        # segments' fields, as rows of one array: window up from s >= -1 at s + 1, down from s at
        # _down + m - 1 - s
        fields = np.vstack([self.ax, self.ay, self.abx, self.aby, self.L2])
        pad = B + 1
        table = np.hstack([fields[:, :1], fields, np.repeat(fields[:, -1:], pad, axis=1),
                           fields[:, ::-1], np.repeat(fields[:, :1], pad, axis=1)])
        self._down = 1 + m + pad
        self._windows = np.ascontiguousarray(np.lib.stride_tricks.sliding_window_view(table, B + 2, axis=1))
        self._cols = np.arange(B + 1)
        self._scale = float(np.abs(P).max())
        # per block, of its segments k = bstart .. bstart + B - 1: which exist, which have an interior vertex
        # at their start and at their end (the wedges of the body)
        k = self.bstart[:, None] + np.arange(B)[None, :]
        self._inside = k < self.bend[:, None]
        self._starts = self._inside & (k >= 1)
        self._ends = self._inside & (k <= m - 2)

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
        beyond the block's end). Each distance is evaluated only where it is the answer.
        """
        B = self.B
        ax, ay, abx, aby, L2 = np.take(self._windows, self.bstart[blocks], axis=1)  # segments bstart - 1 ..
        apx = X[rows, 0:1] - ax
        apy = X[rows, 1:2] - ay
        t = apx * abx
        t += apy * aby
        t /= L2
        tm = t[:, 1:B + 1]
        inside = self._inside[blocks]
        value = np.full(tm.shape, np.inf)
        i, j = np.nonzero((tm >= 0) & (tm <= 1) & inside)  # X projects onto the segment (t needs no clip)
        c = j + 1
        tc = t[i, c]
        value[i, j] = np.hypot(apx[i, c] - tc * abx[i, c], apy[i, c] - tc * aby[i, c])
        for wedge, v in (((t[:, :B] > 1) & (tm < 0) & self._starts[blocks], 1),  # at the start vertex
                         ((tm > 1) & (t[:, 2:] < 0) & self._ends[blocks], 2)):  # at the end vertex
            i, j = np.nonzero(wedge)
            if len(i):
                value[i, j] = np.minimum(value[i, j], np.hypot(apx[i, j + v], apy[i, j + v]))
        kk = self.bstart[blocks][:, None] + self._cols[None, :B]
        return kk, value, inside

    # --- block bounds --------------------------------------------------------------------------------
    def block_bounds(self, X: np.ndarray):
        """Per point of ``X`` and block: a lower bound of the distance, and whether the point lies behind the
        start or ahead of the end of every segment of the block (``(lower, behind, ahead)``).

        With ``c`` the chord's midpoint, ``e`` its direction and ``rho``, ``alpha`` the block's radius about
        ``c`` and largest deviation of a segment's direction ``d`` from ``e``, ``(X - a).d <= (X - c).e +
        |X - c| alpha + rho`` for every segment start ``a`` (and the same below for the ends).
        """
        nx, nb = len(X), self.nb
        lower = np.empty((nx, nb))
        behind = np.empty((nx, nb), dtype=bool)
        ahead = np.empty((nx, nb), dtype=bool)
        rows = max(1, CHUNK // max(nb, 1))  # rows at a time: the temporaries stay in the cache
        reach = self.width + MARGIN
        for s in range(0, nx, rows):
            sl = slice(s, s + rows)
            px = X[sl, 0:1] - self.mx
            py = X[sl, 1:2] - self.my
            along = px * self.ux
            along += py * self.uy
            perp = px * self.uy
            perp -= py * self.ux
            perp *= perp
            r = np.multiply(along, along, out=px)
            r += perp
            np.sqrt(r, out=r)
            with np.errstate(invalid="ignore"):  # inf * 0 where a point is a block's centre
                r *= self.alpha
                r += self.rho  # the spread of (X - a).d about (X - c).e
                np.add(along, r, out=py)
                np.less(py, -MARGIN, out=behind[sl])  # X behind the start of every segment of the block
                np.subtract(along, r, out=py)
                np.greater(py, MARGIN, out=ahead[sl])  # X ahead of the end of every segment of the block
            # the distance to the chord, less the width
            np.abs(along, out=along)
            along -= self.half
            np.maximum(along, 0.0, out=along)
            along *= along
            along += perp
            np.sqrt(along, out=along)
            np.subtract(along, reach, out=lower[sl])
        return lower, behind, ahead

    # --- queries -------------------------------------------------------------------------------------
    def basin_ends(self, X: np.ndarray, feet: np.ndarray, bounds=None,
                   rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """First and last segment of the stretch about ``feet[i]`` over which the distance from ``X[i]`` grows.

        Exactly the dense ``_basin``'s mask ``left[i] <= k <= right[i]`` for
        ``D[i, k] = distance(X[i], segment k)``.

        Parameters
        ----------
        X : ndarray, shape (n_x, 2)
            The points.
        feet : ndarray of int, shape (n_q,)
            The foot segments of the queries.
        bounds : tuple, optional
            ``self.block_bounds(X)`` if already computed.
        rows : ndarray of int, shape (n_q,), optional
            The point of each query (default: ``X[i]`` for ``feet[i]``, ``n_q = n_x``).

        Returns
        -------
        left, right : ndarray of int, shape (n_q,)
        """
        m = self.m
        feet = np.asarray(feet)
        rows = np.arange(len(X)) if rows is None else np.asarray(rows)
        nq = len(feet)
        right = np.full(nq, m - 1)
        left = np.zeros(nq, dtype=int)
        if m < 2 or nq == 0:
            return left, right
        _, behind, ahead = bounds if bounds is not None else self.block_bounds(X)
        nb = self.nb
        # the blocks not proven behind (ahead) the point, as sorted flat indices row * nb + block: the next
        # block at or after b not proven behind, the last at or before b not proven ahead, by bisection
        open_up = np.flatnonzero(~behind.ravel())
        open_down = np.flatnonzero(~ahead.ravel())
        # In terms of the segment k a walk returns: the right walk the first k >= p with
        # D[k + 1] - D[k] < -slack, the left walk the last k <= p with D[k - 1] - D[k] < -slack (the
        # reference's step D[k] - D[k - 1] > slack: the negation is exact), from p at the foot (foot - 1).
        qr, pr = np.arange(nq), np.clip(feet, 0, m - 1)
        ql, pl = np.arange(nq), np.clip(feet - 1, 0, m - 1)
        bstart, bend, block_of = self.bstart, self.bend, self.block_of
        screen = bool(np.abs(X).max() <= SCREEN) and self._scale <= SCREEN
        while True:
            live = pr <= m - 2
            qr, pr = qr[live], pr[live]
            b, found = _next_open(open_up, rows[qr], block_of[pr], nb, up=True)
            qr, pr, b = qr[found], pr[found], b[found]
            lo_r, hi_r = np.maximum(pr, bstart[b] - 1), np.minimum(bend[b] - 1, m - 2)  # k's to test
            live = pl >= 1
            ql, pl = ql[live], pl[live]
            b, found = _next_open(open_down, rows[ql], block_of[pl], nb, up=False)
            ql, pl, b = ql[found], pl[found], b[found]
            lo_l, hi_l = np.maximum(bstart[b], 1), np.minimum(bend[b], pl)
            nr = len(qr)
            if nr + len(ql) <= TAIL:  # the last few walks: every remaining step at once
                self._tail(X, rows[qr], pr, right, qr, rows[ql], pl, left, ql)
                break
            # one window of B + 2 segments per walk, up from lo (right) or down from hi (left)
            win = np.r_[lo_r + 1, self._down + m - 1 - hi_l]
            count = np.r_[hi_r - lo_r, hi_l - lo_l] + 1
            pts = rows[np.r_[qr, ql]]
            hit, j = np.empty(len(pts), dtype=bool), np.empty(len(pts), dtype=int)
            for s in range(0, len(pts), WALKS):  # walks at a time: the temporaries stay in the cache
                sl = slice(s, s + WALKS)
                hit[sl], j[sl] = self._falls(X, pts[sl], win[sl], count[sl], screen)
            h = hit[:nr]
            right[qr[h]] = lo_r[h] + j[:nr][h]
            h = hit[nr:]
            left[ql[h]] = hi_l[h] - j[nr:][h]
            h = ~hit[:nr]
            qr, pr = qr[h], hi_r[h] + 1
            h = ~hit[nr:]
            ql, pl = ql[h], lo_l[h] - 1
        return left, right

    def _falls(self, X, pts, win, count, screen: bool):
        """First j < count[w] with D[k_{j+1}] - D[k_j] < -slack in window ``win[w]`` (its segments k_j) from
        ``X[pts[w]]``: (found, j).

        With ``screen``, the windows where no step can fall are found first and not evaluated: walking up,
        a step cannot fall when X lies behind the start of segment k_{j+1} (its distance is X's from that
        start, the end of segment k_j, which is no nearer), walking down when X lies ahead of the end of
        segment k_{j+1}; the rounding of the distances (below 4e-15 times the coordinates' magnitude) stays
        far below the slack for coordinates up to :data:`SCREEN`.
        """
        G = np.take(self._windows, win, axis=1)  # (5, walks, B + 2)
        ax, ay, abx, aby, L2 = G
        apx = X[pts, 0:1] - ax
        apy = X[pts, 1:2] - ay
        t = apx * abx
        t += apy * aby  # the numerator of t, as the reference's
        valid = self._cols[None, :] < count[:, None]
        hit = np.zeros(len(pts), dtype=bool)
        j = np.zeros(len(pts), dtype=int)
        if screen:
            up = (win < self._down)[:, None]
            nxt = t[:, 1:]
            may = np.where(up, nxt > 0, nxt < L2[:, 1:])  # num >= L2 implies t >= 1 (rounding is monotone)
            may &= valid
            rows = np.flatnonzero(may.any(axis=1))
            if not len(rows):
                return hit, j
            apx, apy, t, abx, aby, L2, valid = apx[rows], apy[rows], t[rows], abx[rows], aby[rows], L2[rows], valid[rows]
        else:
            rows = slice(None)
        t /= L2
        np.clip(t, 0.0, 1.0, out=t)
        abx *= t
        aby *= t
        np.subtract(apx, abx, out=apx)
        np.subtract(apy, aby, out=apy)
        D = np.hypot(apx, apy, out=apx)
        fall = np.subtract(D[:, 1:], D[:, :-1], out=apy[:, 1:])
        fall = fall < -SLACK
        fall &= valid
        jj = fall.argmax(axis=1)
        hit[rows], j[rows] = fall[np.arange(len(jj)), jj], jj
        return hit, j

    def _tail(self, X, pts_r, pr, right, qr, pts_l, pl, left, ql) -> None:
        """Finish the walks on every remaining step: right walks from ``pr`` up, left walks from ``pl`` down."""
        m = self.m
        k = np.arange(m - 1)[None, :]  # step c: D[c + 1] - D[c]
        if len(qr):
            D = self.distance(X, pts_r[:, None], np.arange(m)[None, :])
            fall = (D[:, 1:] - D[:, :-1] < -SLACK) & (k >= pr[:, None])
            found = fall.any(axis=1)
            right[qr[found]] = fall[found].argmax(axis=1)
        if len(ql):
            D = self.distance(X, pts_l[:, None], np.arange(m)[None, :])
            rise = (D[:, 1:] - D[:, :-1] > SLACK) & (k < pl[:, None])
            found = rise.any(axis=1)
            left[ql[found]] = m - 1 - rise[found, ::-1].argmax(axis=1)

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
        nx, B, m = len(X), self.B, self.m
        lower, behind, ahead = bounds if bounds is not None else self.block_bounds(X)
        # blocks beside no section of the body: X ahead of the ends of all their segments and of the next
        # block's (no segment projects X inside, no vertex wedge holds it), or behind the starts of all
        # their segments and of the previous block's
        beside = ahead.copy()
        beside[:, :-1] &= ahead[:, 1:]
        back = behind.copy()
        back[:, 1:] &= behind[:, :-1]
        beside |= back
        r, b = np.nonzero(~beside)  # row by row
        # blocks inside an excluded stretch, or inside the union of two overlapping or adjacent ones
        stretches = list(excluded)
        if len(excluded) == 2:
            (l1, h1), (l2, h2) = excluded
            for (la, ha), (lb, hb) in (((l1, h1), (l2, h2)), ((l2, h2), (l1, h1))):
                joined = (lb <= ha + 1) & (la <= lb) & (lb <= hb)
                stretches.append((np.where(joined, la, 1), np.where(joined, hb, 0)))
        keep = np.ones(len(r), dtype=bool)
        for lo, hi in stretches:
            first = (lo + (B - 1)) // B  # the first block starting at lo or after, the last ending at hi or before
            last = np.where(hi >= m - 1, self.nb - 1, (hi + 1) // B - 1)
            keep &= (b < first[r]) | (b > last[r])
        r, b = r[keep], b[keep]
        low = lower[r, b]
        fin = np.isfinite(low)
        r, b, low = r[fin], b[fin], low[fin]

        def evaluate(rows, blocks):
            kk, val, _ = self._body_blocks(X, rows, blocks)
            for lo, hi in excluded:
                val = np.where((lo[rows, None] <= kk) & (kk <= hi[rows, None]), np.inf, val)
            return kk, val

        # rows with many open blocks: a distance found in their nearest block(s) bounds which can hold the
        # smallest one; the others are evaluated on all their open blocks
        best = np.full(nx, np.inf)
        many = np.bincount(r, minlength=nx) > FEW
        if many.any():
            sel = np.flatnonzero(many[r])
            sel = sel[np.lexsort((low[sel], r[sel]))]  # by row, then by bound
            rs = r[sel]
            heads = np.flatnonzero(np.r_[True, rs[1:] != rs[:-1]])
            for depth in range(min(4, self.nb)):
                at = heads + depth
                at = at[(at < len(sel)) & (rs[np.minimum(at, len(sel) - 1)] == rs[heads])]
                at = at[np.isinf(best[rs[at]])]
                if not len(at):
                    break
                _, v = evaluate(rs[at], b[sel[at]])
                best[rs[at]] = np.minimum(best[rs[at]], v.min(axis=1))
                heads = heads[np.isinf(best[rs[heads]])]
        cand = low <= best[r]
        cand_r, cand_b = r[cand], b[cand]
        kk, val = evaluate(cand_r, cand_b)
        value = np.full(nx, np.inf)
        j = np.zeros(nx, dtype=int)
        if len(cand_r):  # the pairs are listed row by row
            heads = np.flatnonzero(np.r_[True, cand_r[1:] != cand_r[:-1]])
            rows = cand_r[heads]
            value[rows] = np.minimum.reduceat(val.min(axis=1), heads)
            # the first segment attaining it (np.argmin's choice on ties)
            at = np.where(val == value[cand_r][:, None], kk, self.m).min(axis=1)
            first_k = np.minimum.reduceat(at, heads)
            j[rows] = np.where(np.isfinite(value[rows]), first_k, 0)
        return value, j


def _next_open(flat, rows, blocks, nb, up: bool):
    """The first entry of ``flat`` (sorted ``row * nb + block``) at or after (``up``) or at or before
    ``(rows, blocks)`` in the same row: (block, found)."""
    key = rows * nb + blocks
    if up:
        at = np.searchsorted(flat, key, side="left")
        f = flat[np.minimum(at, len(flat) - 1)] if len(flat) else key
        found = (at < len(flat)) & (f < (rows + 1) * nb)
    else:
        at = np.searchsorted(flat, key, side="right") - 1
        f = flat[np.maximum(at, 0)] if len(flat) else key
        found = (at >= 0) & (f >= rows * nb)
    return f - rows * nb, found
