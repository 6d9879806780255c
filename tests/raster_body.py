"""An independent test of the strip's body: rasterise its material and look for pixels covered twice.

Shares no code with :mod:`atl_ocp.analysis.contact`. Each region (A on [0, s1], B on [s1, s2], and C, the
layer glued on A's outer face, ``r_C = r_A - tau d1_A``) is cut at its samples into quadrilaterals between its
two faces ``r +- (tau/2) d1``, ``d1 = (cos theta, -sin theta)``; the strip's ends are the square sections of
its first and last quadrilaterals. A pixel centre is material of a quadrilateral when the quadrilateral's
winding number about it is non-zero; the coverage of a pixel is the sum of ``|winding number|`` over all the
quadrilaterals. Neighbouring quadrilaterals share an edge (A's outer face is C's inner face; A's last section
is B's first, B's last is C's first), which no pixel centre is counted inside (strict inside test), so a sound
body covers every pixel at most once. Coverage 2 or more is material overlapping material: two layers
crossing, or one face folding over itself where its radius turns negative (``|u| tau/2 > 1``: the
quadrilaterals of the inner face turn over and their winding numbers cover their neighbours').
"""

from __future__ import annotations

import numpy as np


def quads(sol) -> list[np.ndarray]:
    """The quadrilaterals (4 x 2 arrays, corners in order) of A, B and C."""
    t = sol.tau
    out = []
    A, B = sol.A, sol.B
    xc = A.x - t * np.cos(A.theta)  # C is A's outer neighbour across the glued interface
    yc = A.y + t * np.sin(A.theta)
    for x, y, th in ((A.x, A.y, A.theta), (B.x, B.y, B.theta), (xc, yc, A.theta)):
        d1 = np.c_[np.cos(th), -np.sin(th)]
        r = np.c_[x, y]
        inner, outer = r + 0.5 * t * d1, r - 0.5 * t * d1
        for i in range(len(x) - 1):
            out.append(np.array([inner[i], inner[i + 1], outer[i + 1], outer[i]]))
    return out


def _winding(poly: np.ndarray, X: np.ndarray, Y: np.ndarray, eps: float) -> np.ndarray:
    """Winding number of the closed polygon about each point (0 for points within eps of an edge)."""
    w = np.zeros(X.shape, dtype=int)
    near = np.zeros(X.shape, dtype=bool)
    n = len(poly)
    for k in range(n):
        (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % n]
        cross = (x1 - x0) * (Y - y0) - (X - x0) * (y1 - y0)
        L = np.hypot(x1 - x0, y1 - y0)
        # distance to the edge segment, to leave out points on it (shared edges of neighbours)
        tpar = np.clip(((X - x0) * (x1 - x0) + (Y - y0) * (y1 - y0)) / max(L * L, 1e-300), 0.0, 1.0)
        near |= np.hypot(X - (x0 + tpar * (x1 - x0)), Y - (y0 + tpar * (y1 - y0))) <= eps
        up = (y0 <= Y) & (y1 > Y) & (cross > 0)
        down = (y0 > Y) & (y1 <= Y) & (cross < 0)
        w += up.astype(int) - down.astype(int)
    w[near] = 0
    return w


def coverage(sol, pixel: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coverage count on a grid of pixel centres of side ``pixel`` (units of L); returns (count, X, Y)."""
    Q = quads(sol)
    pts = np.vstack(Q)
    lo, hi = pts.min(axis=0) - 2 * pixel, pts.max(axis=0) + 2 * pixel
    xs = np.arange(lo[0], hi[0], pixel)
    ys = np.arange(lo[1], hi[1], pixel)
    count = np.zeros((len(ys), len(xs)), dtype=np.int16)
    eps = 1e-9
    for q in Q:
        qlo, qhi = q.min(axis=0), q.max(axis=0)
        i0, i1 = np.searchsorted(xs, qlo[0]), np.searchsorted(xs, qhi[0])
        j0, j1 = np.searchsorted(ys, qlo[1]), np.searchsorted(ys, qhi[1])
        if i1 <= i0 or j1 <= j0:
            continue
        X, Y = np.meshgrid(xs[i0:i1], ys[j0:j1])
        count[j0:j1, i0:i1] += np.abs(_winding(q, X, Y, eps)).astype(np.int16)
    X, Y = np.meshgrid(xs, ys)
    return count, X, Y


def overlap_area(sol, pixel: float = 5e-4) -> float:
    """Area (units of L^2) of the pixels covered twice or more."""
    count, _, _ = coverage(sol, pixel)
    return float(np.count_nonzero(count >= 2)) * pixel * pixel


def end_corner_clearance(sol) -> float:
    """Distance from the free corner of A's square inner end (s = 0, on A's inner face) to the body of B (its
    quadrilaterals' edges; negative if the corner lies inside B). The end's other corner is where B lands on
    the overlap (B's last section ends there), so it touches B by construction."""
    t = sol.tau
    d1 = np.array([np.cos(sol.A.theta[0]), -np.sin(sol.A.theta[0])])
    r0 = np.array([sol.A.x[0], sol.A.y[0]])
    corners = [r0 + 0.5 * t * d1]
    Qb = quads(sol)[len(sol.A.x) - 1: 2 * (len(sol.A.x) - 1)]  # B's quadrilaterals
    best = np.inf
    for c in corners:
        inside = any(_winding(q, np.array([c[0]]), np.array([c[1]]), 0.0)[0] != 0 for q in Qb)
        d = min(min(_seg_dist(c, q[k], q[(k + 1) % 4]) for k in range(4)) for q in Qb)
        best = min(best, -d if inside else d)
    return float(best)


def _seg_dist(p, a, b) -> float:
    ab = b - a
    tt = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-300), 0.0, 1.0)
    return float(np.hypot(*(p - (a + tt * ab))))
