"""Closed contours and thickness profiles of a photographed strip: the helpers of :mod:`atl_ocp.images.reading`."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from atl_ocp.images.curvature import moving_average

__all__ = ["longest_contour", "resample_closed", "turning", "runs", "odd_window", "smooth_closed", "signed_area",
           "single_thickness", "layers_by_area"]


def longest_contour(level_image: np.ndarray) -> np.ndarray:
    """Longest closed 0.5-level contour of a padded image, as (col, row) points."""
    from skimage.measure import find_contours

    padded = np.pad(level_image, 2, mode="edge")
    contours = find_contours(padded, 0.5)
    best = max(contours, key=len)
    pts = best[:, ::-1] - 2.0  # (row, col) -> (col, row), undo the padding
    if np.hypot(*(pts[0] - pts[-1])) < 1e-9:
        pts = pts[:-1]
    keep = np.r_[True, np.any(np.diff(pts, axis=0) != 0, axis=1)]
    return pts[keep]


def resample_closed(points: np.ndarray, step: float) -> np.ndarray:
    """Resample a closed polyline at (nearly) constant arc-length spacing ``step``."""
    closed = np.vstack([points, points[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    arc = np.r_[0.0, np.cumsum(seg)]
    n = max(8, int(round(arc[-1] / step)))
    t = np.linspace(0.0, arc[-1], n, endpoint=False)
    return np.column_stack([np.interp(t, arc, closed[:, 0]), np.interp(t, arc, closed[:, 1])])


def turning(points: np.ndarray) -> np.ndarray:
    """Absolute turning angle at each vertex of a closed polyline."""
    a = np.roll(points, -1, axis=0) - points
    b = points - np.roll(points, 1, axis=0)
    cross = b[:, 0] * a[:, 1] - b[:, 1] * a[:, 0]
    dot = np.sum(a * b, axis=1)
    return np.abs(np.arctan2(cross, dot))


def runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """Circular runs of True as (start, length)."""
    n = flags.size
    if flags.all():
        return [(0, n)]
    if not flags.any():
        return []
    start = int(np.flatnonzero(~flags)[0])  # begin scanning after a False
    rolled = np.roll(flags, -start)
    runs, i = [], 0
    while i < n:
        if rolled[i]:
            j = i
            while j < n and rolled[j]:
                j += 1
            runs.append(((i + start) % n, j - i))
            i = j
        else:
            i += 1
    return runs


def layers_by_area(per_length, clear, ratio, step, t_single):
    """Double layer where the profile's area is about twice the single layer's; None if it does not split so.

    Where the profile is not clear of other parts of the strip, the traced
    thickness ratio stands in. A strip seen by its edges (the edge route) has
    no such area: its areas do not split into one and two, and None is returned.
    """
    a = per_length[clear & np.isfinite(per_length)]
    if a.size < 0.3 * per_length.size:
        return None
    level = single_thickness(a)
    if not (level > 0 and np.any(a > 1.6 * level) and np.median(a[a > 1.5 * level]) / level > 1.6):
        return None
    r = np.where(clear & np.isfinite(per_length), per_length / level, ratio)
    r = ndimage.median_filter(r, size=max(5, int(2 * t_single / step) | 1), mode="wrap")
    return r > 1.5


def odd_window(x: float, minimum: int) -> int:
    k = int(round(x))
    k = k if k % 2 == 1 else k + 1
    return max(minimum, k)


def smooth_closed(points: np.ndarray, window: int) -> np.ndarray:
    return moving_average(points, window) if points.shape[0] > window else points


def signed_area(x: np.ndarray, y: np.ndarray) -> float:
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def single_thickness(thick: np.ndarray) -> float:
    """Single-layer thickness from a thickness profile that may hold a double-layer arc.

    Otsu's split of the thickness values; if the two classes differ by a
    factor near two, the thinner one is the single layer; otherwise the
    whole ring is one layer and the median is returned.
    """
    from skimage.filters import threshold_otsu

    med = float(np.median(thick))
    if np.ptp(thick) < 0.2 * med:
        return med
    thr = threshold_otsu(thick)
    lo, hi = thick[thick <= thr], thick[thick > thr]
    if lo.size and hi.size:
        ratio = np.median(hi) / np.median(lo)
        if 1.6 < ratio < 2.5:
            return float(np.median(lo))
    return med
