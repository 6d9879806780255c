"""The first proper crossing of two polylines (or of one with itself), by blocks of segments.

The segments are grouped in blocks of :data:`~atl_ocp.analysis.polyline.BLOCK`;
only pairs of blocks whose bounding boxes overlap are tested, and a block (or
two consecutive blocks of one polyline) whose segments' directions all lie
within less than a half turn is monotone along some direction, so none of its
segments cross.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from atl_ocp.analysis.polyline import BLOCK

__all__ = ["first_crossing"]


def _block_boxes(P: np.ndarray, B: int):
    m = len(P) - 1
    start = np.arange(0, m, B)
    end = np.minimum(start + B, m)
    lo = np.minimum(np.minimum.reduceat(P[:m], start, axis=0), P[end])
    hi = np.maximum(np.maximum.reduceat(P[:m], start, axis=0), P[end])
    return start, end, lo, hi


def _turning(P: np.ndarray, start: np.ndarray, end: np.ndarray):
    """Per block: its chord's direction (angle) and the largest angle of a segment's direction from it
    (inf where the chord or a segment has zero length)."""
    d = P[1:] - P[:-1]
    phi = np.arctan2(d[:, 1], d[:, 0])
    c = P[end] - P[start]
    psi = np.arctan2(c[:, 1], c[:, 0])
    b = np.repeat(np.arange(len(start)), end - start)
    dev = np.abs(np.remainder(phi - psi[b] + np.pi, 2.0 * np.pi) - np.pi)
    dev[(d[:, 0] == 0) & (d[:, 1] == 0)] = np.inf
    theta = np.maximum.reduceat(dev, start)
    theta[(c[:, 0] == 0) & (c[:, 1] == 0)] = np.inf
    return psi, theta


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
        # a block, or two consecutive blocks, whose segments' directions all lie within less than a half
        # turn is monotone along some direction: no two of its segments cross (the reference finds none)
        psi, theta = _turning(P, sp, ep)
        nb = len(sp)
        ar = np.arange(nb)
        over[ar, ar] &= ~(2.0 * theta < np.pi - 1e-6)
        turn = np.abs(np.remainder(psi[1:] - psi[:-1] + np.pi, 2.0 * np.pi) - np.pi)
        over[ar[:-1], ar[1:]] &= ~(theta[:-1] + theta[1:] + turn < np.pi - 1e-6)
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
