"""Read a photograph of a loop: centreline, curvature and comparison with the theory.

This is the paper's Appendix A (there done with Mathematica's ``EdgeDetect``)
with scikit-image, plus the alignment of a model loop to the photograph that
the paper's Figure 6 shows. The steps live in :mod:`atl_ocp.images.segment`
(loading, separating the loop from the table), :mod:`atl_ocp.images.curvature`
(Appendix A's formulas), this module (the centreline) and
:mod:`atl_ocp.images.compare` (the model's visible midline and the alignment);
all their public names are importable from here.

Pipeline of :func:`extract_centreline`
--------------------------------------
1. The image (PNG, JPEG, TIFF; colour or grey) is turned into grey levels,
   lightly blurred (``sigma``) and split by Otsu's threshold. The class that
   holds most of the frame's border is the background, so a dark strip on a
   light table and a light strip on a dark table both work. Uneven light
   (a gradient, vignetting) is flattened first when that separates the
   classes better: a smooth surface (polynomial of degree 4) is fitted to the
   table's pixels and the image divided by it, or minus it; each version is
   tried, best separated first (:func:`_flatten`). If no threshold gives one
   ring with one hole, e.g. a translucent strip whose interior looks like
   the table and which is seen by its edge lines, the *edge route* does what
   the paper's ``EdgeDetect`` does: Canny's edges, small gaps closed, the
   regions between them labelled (table: those reaching the frame; hole: the
   largest simply connected one inside), and both faces traced where the
   contrast from the table is half the edge lines' peak, on their flanks
   towards table and hole (:func:`_segment_edges`). These faces lie outside
   the lines' centres by about the lines' half width on both sides alike,
   which cancels in the centreline and adds to the thickness. If both routes
   fail, the threshold route's error is raised.
2. Topology: the photograph must hold exactly one object, not touching the
   frame, and that object must have one hole. A loop lying on its side is a
   ring-like blob: its hole is bounded by the *inner boundary*, the rest by
   the *outer boundary*. The overlap (A under C) is a thicker arc of the
   ring; the overhang D is a tail on the outside. Neither changes the
   topology, so neither disturbs the separation of the two boundaries.
3. Both boundaries are traced with sub-pixel accuracy as the half-contrast
   level set (marching squares): the inner one on the side of the strip that
   is nearer the hole, the outer one on the side nearer the background.
4. Centreline (as in the paper): for each point of the inner boundary, the
   midpoint to its nearest point on the outer boundary. The same distance is
   the local thickness: about one thickness ``t`` on the single layer B and
   ``2 t`` on the overlap, which gives the layer count of each point. In the
   overlap the midpoint lies on the interface between A and C, not on either
   layer's centreline.
5. The midpoints are resampled at a constant spacing ``step`` (pixels),
   smoothed by a circular moving average of ``smooth_window`` points, and the
   length is the sum of the chords; coordinates and arc length are divided by
   it.
6. Tangent and curvature exactly as Appendix A (:func:`discrete_curvature`):
   chord unit vectors ``c_i``, tangents ``(c_i + c_{i+1})/2``, curvature
   ``|c_{i+1} - c_i| / |x_{i+1} - x_i|``, then a moving average of
   ``curvature_window`` points.

What the photograph's centreline is
-----------------------------------
The outline of a loop is the outline of the union of the strip's bands. Its
midline (step 4) is one closed ring: along B it is B's centreline; along the
overlap it is the A/C interface ``r_I = r_A - (tau/2) d1_A`` with curvature
``u_A / (1 + tau u_A / 2)``; at both ends of the overlap it steps by ``tau/2``
between the two. It runs once around, so its length is about
``delta + (s2 - s1)`` in units of L (the overlap is seen once), not ``L``.
:func:`visible_midline` builds this curve from a
:class:`~atl_ocp.solving.loop.solve.LoopSolution`; it is what :func:`compare` aligns to the
photograph, and what the tests compare with.

Orientation: the arc length starts at the inner free end of the strip
(s = 0 of the model, where the inner boundary has a step of one thickness)
and runs first through the overlap, as the model's s does. If no overlap is
detected, it starts at the topmost point and runs clockwise on the displayed
image. ``x`` points right and ``y`` up (origin at the lower-left pixel), in
units of the measured length.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

# The pieces of the pipeline live in their own modules; their names stay importable from here
# (and from the old alias ``atl_ocp.image``).
from atl_ocp.images.compare import (  # noqa: F401
    Comparison,
    VisibleMidline,
    _fit_mask,
    _nearest_on_polyline,
    _polish,
    _procrustes,
    compare,
    visible_midline,
)
from atl_ocp.images.curvature import discrete_curvature, moving_average  # noqa: F401
from atl_ocp.images.contours import (layers_by_area, longest_contour, odd_window, resample_closed, runs as flag_runs,
                                     signed_area, single_thickness, smooth_closed, turning)
from atl_ocp.images.profile import evenly_lit, profile_tube, profile_width, reach_too_short
from atl_ocp.images.segment import (  # noqa: F401
    ImageError,
    _background,
    _flatten,
    _otsu_effectiveness,
    _segment,
    _segment_edges,
    _segment_threshold,
    load_image,
)

__all__ = [
    "Centreline",
    "Comparison",
    "ImageError",
    "VisibleMidline",
    "compare",
    "discrete_curvature",
    "extract_centreline",
    "load_image",
    "moving_average",
    "visible_midline",
]


# ---------------------------------------------------------------------------
# the photograph's centreline


@dataclass(frozen=True)
class Centreline:
    """Centreline of a loop measured on a photograph.

    Parameters
    ----------
    s : ndarray, shape (n,)
        Normalised arc length in [0, 1) (summed chords / length), from the
        inner free end through the overlap (see the module notes).
    x, y : ndarray, shape (n,)
        Position in units of the measured length, x right, y up, origin at
        the lower-left pixel of the image.
    tangent : ndarray, shape (n, 2)
        Appendix A tangent ``(c_{i-1} + c_i)/2`` in the (x, y) frame.
    curvature : ndarray, shape (n,)
        Smoothed Appendix A curvature in units of 1/(measured length),
        positive when turning with the ring.
    thickness : ndarray, shape (n,)
        Distance between the boundaries (inner point to nearest outer point),
        in units of the measured length.
    layers : ndarray of int, shape (n,)
        1 on the single layer, 2 on the overlap (double layer A + C).
    length_px : float
        Length of the closed centreline in pixels (summed chords).
    thickness_px : float
        Single-layer thickness in pixels (median of the single-layer points).
    overlap_fraction : float
        Fraction of the centreline's length that is double layer.
    delta_estimate : float
        ``overlap_fraction / (1 + overlap_fraction)``: the overlap as a
        fraction of the strip's length, counting the overlap twice (once per
        layer) — an estimate of the model's ``delta``. The overhang is not
        counted.
    orientation : str
        ``"clockwise"`` or ``"counterclockwise"``: the sense of increasing s
        on the displayed image. An unmirrored model loop is clockwise, so
        ``"counterclockwise"`` means the photograph shows the loop from the
        other side. Meaningless when no overlap was found.
    points_px : ndarray, shape (n, 2)
        The centreline in pixel coordinates (column, row).
    inner_px, outer_px : ndarray, shape (m, 2)
        The traced boundaries in pixel coordinates (column, row).
    image_shape : tuple of int
        (rows, columns) of the image.
    step, smooth_window, curvature_window, sigma : float or int
        Settings that produced it: resampling step (px), centreline and
        curvature moving-average windows (points), pre-blur (px).
    width_px, width_std_px : float
        Single-layer width measured from the grey levels across the strip
        (:mod:`atl_ocp.images.profile`, unbiased by the blur), px, and its
        standard error. ``thickness_px`` is the distance between the traced
        faces, which a blur widens on a thin strip.
    widths : ndarray, shape (n,)
        That width at each point, in units of the measured length (NaN where
        the strip's profile is not clear of its other parts).
    blur_px : float
        The blur measured on the profile (camera, pixels and pre-blur), px.
    width_resolved : bool
        The width is measured to within :data:`~atl_ocp.images.profile.WIDTH_RESOLVED`.
    width_reason : str
        Why not ("" when resolved).
    contrast : float
        The single layer's height in the normalised grey levels the outline
        is traced on (table 0, traced at 1/2): above 1 on a thin strip,
        whose blurred peak is all the reader's threshold sees.
    """

    s: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    tangent: np.ndarray = field(repr=False)
    curvature: np.ndarray = field(repr=False)
    thickness: np.ndarray = field(repr=False)
    layers: np.ndarray = field(repr=False)
    length_px: float
    thickness_px: float
    overlap_fraction: float
    delta_estimate: float
    orientation: str
    points_px: np.ndarray = field(repr=False)
    inner_px: np.ndarray = field(repr=False)
    outer_px: np.ndarray = field(repr=False)
    image_shape: tuple[int, int]
    step: float
    smooth_window: int
    curvature_window: int
    sigma: float
    width_px: float = float("nan")
    width_std_px: float = float("nan")
    widths: np.ndarray = field(default=None, repr=False)
    blur_px: float = float("nan")
    width_resolved: bool = False
    width_reason: str = ""
    contrast: float = float("nan")

    @property
    def curvature_mean(self) -> float:
        """Mean curvature over the centreline (1/measured length)."""
        return float(np.mean(self.curvature))

    @property
    def points(self) -> np.ndarray:
        """(n, 2) array of (x, y)."""
        return np.column_stack([self.x, self.y])

    def to_pixels(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Map (x, y) in measured-length units to pixel (column, row).

        Parameters
        ----------
        x, y : ndarray
            Position in units of the measured length (frame of :attr:`x`,
            :attr:`y`).

        Returns
        -------
        ndarray, shape (n, 2)
            Pixel coordinates (column, row).
        """
        rows = self.image_shape[0]
        return np.column_stack([np.asarray(x) * self.length_px, (rows - 1) - np.asarray(y) * self.length_px])

    def summary(self) -> dict:
        """Key numbers as a JSON-serialisable dict.

        Returns
        -------
        dict
            Length, overlap fraction, mean curvature, delta estimate,
            thickness, orientation, number of points and the settings.
        """
        return {
            "length_px": self.length_px,
            "overlap_fraction": self.overlap_fraction,
            "curvature_mean": self.curvature_mean,
            "delta_estimate": self.delta_estimate,
            "thickness_px": self.thickness_px,
            "orientation": self.orientation,
            "points": int(self.s.size),
            "settings": {"step": self.step, "smooth_window": self.smooth_window,
                         "curvature_window": self.curvature_window, "sigma": self.sigma},
        }


def extract_centreline(
    image: str | os.PathLike | np.ndarray,
    *,
    step: float = 1.0,
    smooth_window: int | None = None,
    curvature_window: int | None = None,
    sigma: float = 1.0,
) -> Centreline:
    """Centreline, layers and curvature of the loop in a photograph.

    Parameters
    ----------
    image : path or ndarray
        PNG, JPEG or TIFF file, or an array (grey, RGB or RGBA). The loop
        may be anywhere in the frame, rotated or mirrored; it must lie wholly
        inside the frame, and be the only object.
    step : float
        Spacing of the centreline points in pixels (default 1).
    smooth_window : int, optional
        Moving-average window of the centreline, in points. Default: the
        odd number of points nearest the larger of one single-layer
        thickness and 1/60 of the centreline's length (at least 3).
    curvature_window : int, optional
        Moving-average window of the curvature, in points. Default: the odd
        number of points nearest the larger of two thicknesses and 1/30 of
        the length (at least 5). The steps of the midline at the ends of the
        overlap are a thickness wide, so smoothing over about a thickness
        costs no resolution there; 1/30 of the length (an arc of 12 degrees
        of a circle) keeps pixel noise in the curvature small even for thin
        strips.
    sigma : float
        Gaussian pre-blur in pixels before thresholding and tracing
        (default 1; 0 for none).

    Returns
    -------
    Centreline
        Centreline, tangent, curvature, layers and thickness, with the
        settings used.

    Raises
    ------
    ImageError (a ValueError)
        Unreadable file, no loop (no object, or an object without a hole),
        several objects, or a loop cut by the frame.
    """
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"step must be a positive number of pixels, got {step}")
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"sigma must be >= 0 pixels, got {sigma}")
    name = str(image) if isinstance(image, (str, os.PathLike)) else "array"
    grey = load_image(image)
    f, obj, filled, hole = _segment(grey, float(sigma), name)
    lit = evenly_lit(grey, float(sigma), obj, filled, hole, f)

    # Work in the object's bounding box (with a margin) and split the strip by which side is
    # nearer: the hole or the background.
    rows_, cols_ = np.nonzero(filled)
    pad = int(np.ceil(4 + 3 * sigma))
    r0, r1 = max(rows_.min() - pad, 0), min(rows_.max() + pad + 1, grey.shape[0])
    c0, c1 = max(cols_.min() - pad, 0), min(cols_.max() + pad + 1, grey.shape[1])
    f, filled, hole = f[r0:r1, c0:c1], filled[r0:r1, c0:c1], hole[r0:r1, c0:c1]
    lit = lit[r0:r1, c0:c1]
    d_hole = ndimage.distance_transform_edt(~hole)
    d_out = ndimage.distance_transform_edt(filled)
    inner_side = np.where(d_hole <= d_out, f, 1.0)
    outer_side = np.where(d_out < d_hole, f, 1.0)
    corner = np.array([c0, r0], dtype=float)
    inner = resample_closed(longest_contour(inner_side) + corner, min(step, 0.5))
    outer = resample_closed(longest_contour(outer_side) + corner, 0.25)

    dist, idx = cKDTree(outer).query(inner)
    mid = 0.5 * (inner + outer[idx])
    # resample midpoints (and thickness) along their own arc length
    closed = np.vstack([mid, mid[:1]])
    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(closed, axis=0).T))]
    n = int(round(arc[-1] / step))
    if n < 16:
        raise ImageError(
            f"step {step:g} px is too coarse for a centreline {arc[-1]:.0f} px long: it would give {n} points, "
            f"at least 16 are needed (use step <= {arc[-1] / 16:.3g})"
        )
    t = np.linspace(0.0, arc[-1], n, endpoint=False)
    pts = np.column_stack([np.interp(t, arc, closed[:, 0]), np.interp(t, arc, closed[:, 1])])
    thick = np.interp(t, arc, np.r_[dist, dist[:1]])

    # layers from the thickness: single ~ t, double ~ 2 t
    thick_med = ndimage.median_filter(thick, size=max(3, int(np.median(thick) / step) | 1), mode="wrap")
    t_single = single_thickness(thick_med)
    double = thick_med > 1.5 * t_single
    # ... or better from the area under the grey levels' profile across the strip, which the blur keeps:
    # exactly twice on the overlap, where the traced faces of a thin strip are less than twice as far apart
    tube = profile_tube(lit, corner, pts, thick, filled & ~hole, sigma)
    traced_ratio = float(np.median(thick[double]) / np.median(thick[~double])) if double.any() and (~double).any() else 0.0
    # (a double layer of a few points is noise on a thin strip, not an overlap: the area decides then too)
    if not 1.8 <= traced_ratio <= 2.25 or double.mean() < 0.03:
        by_area = layers_by_area(tube.per_length, tube.clear, thick / t_single, step, t_single)
        if by_area is not None:
            double = by_area
    runs = [r for r in flag_runs(double) if r[1] * step >= t_single]
    double[:] = False
    if runs:
        start, length = max(runs, key=lambda r: r[1])
        double[(start + np.arange(length)) % n] = True
    if (~double).any():
        t_single = float(np.median(thick[~double]))

    width = profile_width(tube, double, thick, step, t_single, sigma)
    for _ in range(3):  # a blur wider than guessed (an upscaled photograph): widen the tube to its reach
        if not reach_too_short(tube, width):
            break
        tube = profile_tube(lit, corner, pts, thick, filled & ~hole, sigma, blur=width.blur_px)
        width = profile_width(tube, double, thick, step, t_single, sigma, blur=width.blur_px)

    ring_px = n * step
    sw = odd_window(max(t_single, ring_px / 60) / step, 3) if smooth_window is None else int(smooth_window)
    cw = odd_window(max(2 * t_single, ring_px / 30) / step, 5) if curvature_window is None else int(curvature_window)
    if sw < 1 or cw < 1:
        raise ValueError("moving-average windows must be >= 1 point")

    # orientation: start at the inner free end, run through the overlap first
    order = np.arange(n)
    if runs and not double.all():
        start, length = max(runs, key=lambda r: r[1])
        first, last = start, (start + length - 1) % n
        # Both boundaries resampled and smoothed on the strip's own scale (a quarter of its thickness),
        # so that the turning counted near each end is the step's, not the pixels' noise: the same
        # photograph upscaled (more points per thickness, a smoother outline) is read the same way.
        spacing = max(0.25 * t_single, 0.5)
        inner_c, outer_c = resample_closed(inner, spacing), resample_closed(outer, spacing)
        inner_t, outer_t = turning(smooth_closed(inner_c, 3)), turning(smooth_closed(outer_c, 3))
        radius = 1.5 * t_single

        def step_score(j: int) -> float:
            p = pts[j]
            wi = np.hypot(*(inner_c - p).T) < radius
            wo = np.hypot(*(outer_c - p).T) < radius
            return float(inner_t[wi].sum() - outer_t[wo].sum())

        # the inner free end is where the inner boundary, not the outer, has the step
        if step_score(first) >= step_score(last):
            order = np.roll(order, -first)
        else:
            order = np.roll(order[::-1], -(n - 1 - last))
    else:
        top = int(np.argmin(pts[:, 1]))
        order = np.roll(order, -top)
        if signed_area(pts[:, 0], -pts[:, 1]) > 0:  # counterclockwise on screen -> reverse
            order = np.roll(order[::-1], 1)
    pts, thick, double = pts[order], thick[order], double[order]
    widths = width.widths_px[order]

    smooth = moving_average(pts, sw)
    chords = np.hypot(*(np.roll(smooth, -1, axis=0) - smooth).T)
    length = float(chords.sum())
    rows = grey.shape[0]
    xy = np.column_stack([smooth[:, 0], (rows - 1) - smooth[:, 1]]) / length
    s = np.r_[0.0, np.cumsum(chords[:-1])] / length
    tangent, kappa = discrete_curvature(xy, window=cw)
    area = signed_area(xy[:, 0], xy[:, 1])
    sense = 1.0 if area > 0 else -1.0
    kappa = sense * kappa
    orientation = "counterclockwise" if area > 0 else "clockwise"
    overlap = float(chords[double].sum() / length) if double.any() else 0.0
    return Centreline(
        s=s, x=xy[:, 0], y=xy[:, 1], tangent=tangent, curvature=kappa,
        thickness=thick / length, layers=np.where(double, 2, 1).astype(np.int8),
        length_px=length, thickness_px=float(t_single), overlap_fraction=overlap,
        delta_estimate=overlap / (1.0 + overlap), orientation=orientation,
        points_px=smooth, inner_px=inner, outer_px=outer, image_shape=(int(grey.shape[0]), int(grey.shape[1])),
        step=float(step), smooth_window=sw, curvature_window=cw, sigma=float(sigma),
        width_px=width.width_px, width_std_px=width.width_std_px, widths=widths / length, blur_px=width.blur_px,
        width_resolved=width.resolved, width_reason=width.reason, contrast=width.contrast,
    )
