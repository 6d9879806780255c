"""The strip's width from the grey levels across it, not from a threshold.

A threshold (the half-contrast level set of :mod:`atl_ocp.images.reading`)
places the faces of a strip a few pixels thick where the blurred profile
crosses half of the *measured* contrast, and the contrast measured on a thin
strip is that of its blurred peak, not of the strip: the faces move outwards
and the thickness comes out too large, by 17-80 % at 2-4 px (the bias Steger
corrects in his unbiased detector of curvilinear structures, C. Steger, IEEE
PAMI 20, 113 (1998)). Here the width is measured from a model of the
intensity across the strip instead.

Model
-----
Across the strip, at signed distance ``d`` from the centreline, the grey
level (normalised: table 0, strip about 1) is a bar of width ``w`` and
height ``A`` convolved with the blur, on the local background ``b(d)``::

    f(d) = b(d) + A [Phi((d - o + w/2) / s) - Phi((d - o - w/2) / s)]

with ``Phi`` the normal distribution function and ``s`` the blur (the
camera's, the pixels' and the reader's pre-blur together). ``b(d)`` is
linear in ``d``, interpolated between the mean levels of the table on the
two sides (unequal contrast on the two sides shifts neither the width nor
the centre, as in Steger's correction).

* **Width per point, from the area.** A blur of any shape (Gaussian, motion,
  JPEG's blocks on average) keeps the area under the profile: ``A w``. The
  area per unit length of the centreline is the sum of ``f - b`` over the
  pixels of a tube around it divided by the tube's length, with no
  interpolation of grey levels. So ``w = area / A`` at every point, with
  only ``A`` from the model.
* **The contrast A, from the shapes of one and two layers.** A strip several
  blurs wide shows ``A`` as its plateau, and ``A`` is the median there
  (whatever the blur's shape). A thin one does not: its profile is
  nearly the blur's own, ``A w`` in area and ``s^2 + w^2/12`` in variance, so
  ``A``, ``w`` and ``s`` cannot be told apart from one layer. The overlap
  is the same strip twice, ``2 w`` wide with the same blur: its variance is
  ``s^2 + w^2/3``, and the difference ``w^2/4`` does not depend on the blur.
  The model is fitted to the pooled profiles of the single layer and of the
  overlap at once (a common height ``A`` and blur ``s``, each its own width,
  since a tilted camera foreshortens the overlap, on one side of the loop,
  otherwise than the single layer's median), by least squares on the pixels'
  values binned by distance, each profile first scaled to its layer's median
  width (the area per length is the width times the common height). A strip
  whose overlap is darker than its single layer (translucent tape) breaks the
  common height: its thickness is then right only where it is several blurs
  wide (the plateau shows ``A``).

Where it stops
--------------
The fit's standard error of ``w`` (from the binned residuals, their scatter
measured), with the error of the blur's shape (:data:`WIDTH_SHAPE`), gives
the resolution: a width resolved to better than :data:`WIDTH_RESOLVED`
(relative) is used. Below, the photograph does not
show the strip's thickness and a fit of ``tau`` is refused with that reason
(give ``--tau``, or ``--thickness`` with ``--length``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.special import ndtr

__all__ = ["WidthProfile", "measure_width", "profile_areas", "traced_offsets", "WIDTH_RESOLVED", "bar_profile",
           "evenly_lit", "blur_from_sigma", "profile_tube", "profile_width", "reach_too_short",
           "pixel_unit", "BLUR_REFERENCE_PX"]

#: Largest relative standard error of the width for it to count as resolved (then within 10 % at 2 sigma).
WIDTH_RESOLVED = 0.05
#: The blur's shape, which the Gaussian of the model only approximates (a defocus disk, a motion streak,
#: JPEG's blocks), biases the contrast of a strip not much wider than the blur: by 3-6 % at w ~ s on
#: photographs of tests/second_renderer.py, within 0.3 % at w ~ 12 s. Its relative standard error is
#: taken as WIDTH_SHAPE (s / w)^2, common to every point.
WIDTH_SHAPE = 0.04
#: The blur (px, measured on the strip's profile, pre-blur included) of an ordinary photograph: where the
#: blur is wider, the outline's resolution element is wider than a pixel (a photograph upscaled k times
#: has a blur k times wider and every error of the reader k times larger in pixels), and the reader's
#: systematic errors and the fit's thresholds in pixels are scaled by blur / BLUR_REFERENCE_PX.
BLUR_REFERENCE_PX = 1.5


def pixel_unit(cl) -> float:
    """The outline's resolution element in pixels: 1, or the measured blur over :data:`BLUR_REFERENCE_PX`."""
    b = float(getattr(cl, "blur_px", math.nan))
    return max(1.0, b / BLUR_REFERENCE_PX) if math.isfinite(b) and b > 0 else 1.0


#: Background band beyond the profile's window, in pixels.
BACKGROUND_PX = 4.0


@dataclass(frozen=True)
class WidthProfile:
    """The strip's width and blur measured from the grey levels across it.

    Parameters
    ----------
    width_px, width_std_px : float
        Single-layer width ``w`` in pixels and its standard error (NaN if
        not measured).
    blur_px : float
        Standard deviation ``s`` of the blur (camera, pixels and pre-blur), px.
    contrast : float
        Height ``A_1`` of the single layer's bar in the normalised levels.
    contrast_double : float
        The overlap's height (the same ``A``: one height is fitted).
    widths_px : ndarray, shape (n,)
        Width at each centreline point (area over ``A_1``), px; NaN where
        the tube is not clear of other parts of the strip.
    centre_offset_px : float
        Mean offset of the single layer's centre from the reader's centreline (px).
    resolved : bool
        ``width_std_px / width_px <= WIDTH_RESOLVED``.
    reason : str
        Why not resolved ("" when resolved).
    """

    width_px: float
    width_std_px: float
    blur_px: float
    contrast: float
    contrast_double: float
    widths_px: np.ndarray = field(repr=False)
    centre_offset_px: float = 0.0
    resolved: bool = True
    reason: str = ""


def bar_profile(d: np.ndarray, width: float, blur: float, height: float = 1.0, offset: float = 0.0) -> np.ndarray:
    """A bar of ``width`` and ``height`` convolved with a Gaussian of standard deviation ``blur``.

    Parameters
    ----------
    d : ndarray
        Signed distances from the centreline.
    width, blur, height, offset : float
        The bar's width, the blur, the height and the centre's offset.

    Returns
    -------
    ndarray
        The profile at ``d``.
    """
    s = max(float(blur), 1e-6)
    return height * (ndtr((d - offset + 0.5 * width) / s) - ndtr((d - offset - 0.5 * width) / s))


def traced_offsets(width: float, blur: float, contrast: float, level: float = 0.5) -> tuple[float, float]:
    """How far outside the strip's true faces the reader's traced outline lies, in pixels.

    The reader traces the outline where the normalised grey level crosses
    ``level``. Across a strip (a bar of ``width`` and height ``contrast``
    blurred by ``blur``) that is outside each face by the first value; at
    the strip's end (a blurred step as high as the blurred bar's peak) by the second. Both are 0 for a sharp,
    full-contrast strip, and grow on a thin one, whose normalised height
    ``contrast`` exceeds 1 (the reader's contrast is that of the blurred peak).

    Parameters
    ----------
    width, blur, contrast : float
        As measured (:class:`WidthProfile`): px, px, normalised level.
    level : float
        The traced level.

    Returns
    -------
    side, end : float
        Offsets of the traced outline outside the faces and beyond the end (px); NaN if not defined.
    """
    from scipy.optimize import brentq
    from scipy.special import ndtri

    if not (np.isfinite(width) and np.isfinite(blur) and np.isfinite(contrast) and contrast > level):
        return math.nan, math.nan
    # along the strip's axis the end is a blurred step of the height of the blurred bar's peak
    peak = float(bar_profile(np.array([0.0]), width, blur, contrast)[0])
    end = float(blur * ndtri(1.0 - level / peak)) if peak > level else math.nan
    f = lambda x: float(bar_profile(np.array([x]), width, blur, contrast)[0]) - level  # noqa: E731
    if f(0.0) <= 0:
        return math.nan, end
    hi = 0.5 * width + 10 * blur + 1.0
    side = brentq(f, 0.0, hi) - 0.5 * width
    return float(side), end


def _normals(pts: np.ndarray) -> np.ndarray:
    t = np.roll(pts, -2, axis=0) - np.roll(pts, 2, axis=0)
    t /= np.maximum(np.hypot(*t.T), 1e-12)[:, None]
    return np.column_stack([-t[:, 1], t[:, 0]])


def _circular_sum(v: np.ndarray, window: int) -> np.ndarray:
    return ndimage.uniform_filter1d(v.astype(float), window, mode="wrap") * window


@dataclass(frozen=True)
class _Tube:
    """Pixels around the centreline, their signed distances and excess over the table; area per length."""

    j: np.ndarray
    d: np.ndarray
    excess: np.ndarray
    core: np.ndarray
    per_length: np.ndarray
    clear: np.ndarray
    reach: float


def profile_areas(
    f: np.ndarray,
    corner: np.ndarray,
    pts: np.ndarray,
    thick: np.ndarray,
    strip_mask: np.ndarray,
    *,
    blur_guess: float = 1.5,
) -> _Tube:
    """The area under the strip's profile per unit length at each centreline point (see the module notes).

    The tube around point i holds the pixels nearest to it within
    ``thick_i / 2`` plus the blur's reach; the table's level is measured
    on each side in a band :data:`BACKGROUND_PX` wide beyond it (pixels of
    the strip excluded), averaged over about two thicknesses of centreline.
    ``clear`` is false where those bands hold pixels of other parts of the
    strip (a change of layers, the tail).
    """
    from scipy.spatial import cKDTree

    n = pts.shape[0]
    nrm = _normals(pts)
    half = 0.5 * np.asarray(thick, float)
    t_med = float(np.median(thick))
    reach = max(3.0, 3.5 * blur_guess + 1.0)
    out_r = float(np.max(half)) + reach + BACKGROUND_PX + 1.0
    ring = ndimage.distance_transform_edt(~strip_mask) <= out_r
    rr, cc = np.nonzero(ring)
    pix = np.column_stack([cc + corner[0], rr + corner[1]]).astype(float)
    val = f[rr, cc]
    obj = strip_mask[rr, cc]
    dist, j = cKDTree(pts).query(pix, distance_upper_bound=out_r + 1.0)
    ok = np.isfinite(dist)
    pix, val, obj, j = pix[ok], val[ok], obj[ok], j[ok]
    d = np.sum((pix - pts[j]) * nrm[j], axis=1)
    R = half[j] + reach
    core = np.abs(d) <= R
    band = (np.abs(d) > R) & (np.abs(d) <= R + BACKGROUND_PX)
    bgp = band & ~obj
    side = d > 0
    win = max(5, int(round(2 * t_med + 2 * reach)) | 1)
    levels = []
    for s_ in (False, True):
        m = bgp & (side == s_)
        num = _circular_sum(np.bincount(j[m], weights=val[m], minlength=n), win)
        den = _circular_sum(np.bincount(j[m], minlength=n), win)
        levels.append(np.where(den > 0, num / np.maximum(den, 1), np.nan))
    b_neg, b_pos = levels
    have_bg = np.isfinite(b_neg) & np.isfinite(b_pos)
    b_neg, b_pos = np.where(have_bg, b_neg, 0.0), np.where(have_bg, b_pos, 0.0)
    # linear in d between the two sides: unequal contrast on the two sides biases neither width nor centre
    bj = 0.5 * (b_neg[j] + b_pos[j]) + 0.5 * (b_pos[j] - b_neg[j]) * d / np.maximum(R, 1e-9)
    excess = val - bj
    foreign = _circular_sum(np.bincount(j[band & obj], minlength=n), 3)
    clear = have_bg & (foreign == 0)
    area = np.bincount(j[core], weights=excess[core], minlength=n)
    count = np.bincount(j[core], minlength=n).astype(float)
    # area per unit length: the tube's sum of (f - b) times its width over its number of pixels
    win_w = max(3, int(round(max(t_med, 3.0))) | 1)
    a_sum = _circular_sum(np.where(clear, area, 0.0), win_w)
    c_sum = _circular_sum(np.where(clear, count, 0.0), win_w)
    w_sum = _circular_sum(np.where(clear, 2.0 * (half + reach) * count, 0.0), win_w)
    per_length = np.where(c_sum > 0, a_sum * w_sum / np.maximum(c_sum, 1) ** 2, np.nan)
    return _Tube(j=j, d=d, excess=excess, core=core, per_length=per_length, clear=clear, reach=reach)


def measure_width(
    tube: _Tube,
    double: np.ndarray,
    keep: np.ndarray,
    *,
    blur_guess: float = 1.5,
) -> WidthProfile:
    """Width, blur and contrast of the strip from its profile (see the module notes).

    Parameters
    ----------
    tube : _Tube
        From :func:`profile_areas`.
    double : ndarray of bool, shape (n,)
        Points on the overlap.
    keep : ndarray of bool, shape (n,)
        Points whose profile may enter the pooled fit (away from the
        changes of layer and the tail).
    blur_guess : float
        Starting blur, px.

    Returns
    -------
    WidthProfile
    """
    from scipy.optimize import least_squares

    j, d, excess, core, per_length, clear = tube.j, tube.d, tube.excess, tube.core, tube.per_length, tube.clear
    n = double.size
    layers = np.where(double, 2.0, 1.0)
    t_med = float(np.nanmedian(per_length[~double])) if (~double).any() else 1.0
    # pooled profiles of one and two layers, binned by distance
    use = core & keep[j] & clear[j]
    bins = 0.1
    out = {}
    for k in (1, 2):
        m = use & (layers[j] == k)
        if m.sum() < 50:
            out[k] = None
            continue
        # each profile scaled to the layer's median width (the area per length is the width times the
        # common contrast): widths that vary along the ring (a tilted camera foreshortens them by
        # several per cent) would otherwise pool into sloped shoulders, read as a higher contrast
        pts_k = np.flatnonzero((layers == k) & np.isfinite(per_length) & (per_length > 0))
        ref = float(np.median(per_length[pts_k])) if pts_k.size else 1.0
        scale = np.clip(ref / np.where(np.isfinite(per_length) & (per_length > 0), per_length, ref), 0.7, 1.4)
        idx = np.round(d[m] * scale[j[m]] / bins).astype(int)
        i0 = idx.min()
        cnt = np.bincount(idx - i0)
        s1 = np.bincount(idx - i0, weights=excess[m])
        s2 = np.bincount(idx - i0, weights=excess[m] ** 2)
        good = cnt >= 3
        x = (np.arange(cnt.size) + i0)[good] * bins
        mean = s1[good] / cnt[good]
        var = np.maximum(s2[good] / cnt[good] - mean**2, 1e-12)
        out[k] = (x, mean, cnt[good], var)
    nan = np.full(n, np.nan)
    if out[1] is None:
        return WidthProfile(math.nan, math.nan, math.nan, math.nan, math.nan, nan, resolved=False,
                            reason="too little of the single layer is clear of the rest of the strip to measure its profile")
    x1, m1, n1, v1 = out[1]
    w0 = max(0.5, float(np.nansum(m1) * bins))  # area with A = 1
    has2 = out[2] is not None

    def model(p):
        A, w1, w2, s, o1, o2 = p
        r = [(bar_profile(x1, w1, s, A, o1) - m1)]
        if has2:
            x2, m2 = out[2][0], out[2][1]
            r.append(bar_profile(x2, w2, s, A, o2) - m2)
        return r

    # each bin by its count over the scatter of single pixels (at least a grey level of 1 %: in a clean
    # picture the scatter is the profiles' residual spread, not noise)
    wts = [np.sqrt(n1 / max(float(np.median(v1)), 1e-4))]
    if has2:
        wts.append(np.sqrt(out[2][2] / max(float(np.median(out[2][3])), 1e-4)))

    def resid(p):
        return np.concatenate([w_ * r for w_, r in zip(wts, model(p))])

    p0 = np.array([1.0, w0, 2 * w0, max(blur_guess, 0.5), 0.0, 0.0])
    lo = np.array([0.05, 0.2, 0.4, 0.2, -3.0, -3.0])
    hi = np.array([5.0, max(8 * t_med, 10.0), max(16 * t_med, 20.0), 20.0, 3.0, 3.0])
    best = None
    for w_start in (w0, 0.6 * w0, 1.5 * w0):
        q0 = p0.copy()
        q0[1] = float(np.clip(w_start, lo[1] * 1.01, hi[1] * 0.99))
        q0[2] = 2 * q0[1]
        q0[0] = float(np.clip(w0 / q0[1], 0.06, 4.9))
        sol = least_squares(resid, q0, bounds=(lo, hi), x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=400)
        if best is None or sol.cost < best.cost:
            best = sol
    p = best.x
    J = best.jac
    dof = max(best.fun.size - p.size, 1)
    chi2_red = float(2 * best.cost / dof)
    try:
        cov = np.linalg.inv(J.T @ J) * max(chi2_red, 1.0)
        # the bins of one profile are not independent of a misfit of the model's shape: the reduced
        # chi^2 scales the covariance (a profile the model does not describe widens the error)
        w_std_fit = float(np.sqrt(max(cov[1, 1], 0.0)))
        a_std = float(np.sqrt(max(cov[0, 0], 0.0)))
    except np.linalg.LinAlgError:
        w_std_fit, a_std = math.inf, math.inf
    A1, w_fit, _, s, o1, _ = p
    # A strip wider than the blur's reach on both sides shows its height as a plateau: take it there
    # (whatever the blur's shape), the median over the pixels of the single layer's core
    core_half = 0.5 * w_fit - 3.0 * s - 1.0
    if core_half > 1.0:
        m = use & (layers[j] == 1) & (np.abs(d) < core_half)
        if m.sum() >= 100:
            vals = excess[m]
            A_plateau = float(np.median(vals))
            spread = 1.4826 * float(np.median(np.abs(vals - A_plateau)))
            # neighbouring pixels share noise through the blur: about (2 s + 1)^2 pixels per independent value
            a_std = max(spread * math.sqrt((2 * s + 1) ** 2 / m.sum()), 1e-4 * A_plateau)
            A1 = A_plateau
    A2 = A1
    widths = per_length / A1
    sel = keep & clear & np.isfinite(widths) & ~double
    w_area = float(np.median(widths[sel])) if sel.any() else w_fit
    # the width is the area over A_1: its error is A_1's (relative), common to every point
    w_std = float(w_area * a_std / A1) if np.isfinite(a_std) else math.inf
    w_std = max(w_std, w_std_fit * w_area / max(w_fit, 1e-9) if np.isfinite(w_std_fit) else math.inf)
    w_std = float(math.hypot(w_std, WIDTH_SHAPE * (s / max(w_fit, 1e-9)) ** 2 * w_area))
    resolved = bool(np.isfinite(w_std) and w_std <= WIDTH_RESOLVED * w_area and (has2 or w_fit > 3 * s))
    reason = ""
    if not resolved:
        why = "no overlap profile to compare it with" if not has2 else f"+- {100 * w_std / max(w_area, 1e-9):.0f} %"
        reason = (f"the strip's thickness is not resolved: {w_area:.2f} px wide under a blur of {s:.2f} px ({why}); "
                  f"give --tau, or --thickness with --length")
    return WidthProfile(width_px=w_area, width_std_px=w_std, blur_px=float(s), contrast=float(A1),
                        contrast_double=float(A2), widths_px=np.where(clear, widths, np.nan),
                        centre_offset_px=float(o1), resolved=resolved, reason=reason)


def evenly_lit(grey, sigma, obj, filled, hole, f):
    """The grey levels divided by the table's light, normalised (table 0, strip 1): for the strip's profile.

    Light multiplies: the strip's contrast under a lamp to one side is larger where the table is
    brighter. Its width is its profile's area over its contrast, so the profile is read on the
    picture divided by the table's light (:func:`~atl_ocp.images.segment._background`, fitted to
    the table), whichever version separated the loop. ``f`` itself where that light is not positive.
    """
    g = ndimage.gaussian_filter(grey, sigma) if sigma > 0 else grey
    from atl_ocp.images.segment import _background  # local: segment imports nothing of this module

    light = _background(g)
    if not light.min() > 0.05 * max(float(np.abs(light).max()), 1e-12):
        return f
    h = g / light
    table = ~ndimage.binary_dilation(filled, iterations=3) | (hole & ~ndimage.binary_dilation(~hole, iterations=3))
    if not table.any() or not obj.any():
        return f
    lo, hi = float(np.median(h[table])), float(np.median(h[obj]))
    if abs(hi - lo) < 1e-9:
        return f
    return (h - lo) / (hi - lo)


def blur_from_sigma(sigma: float) -> float:
    return float(np.hypot(max(sigma, 0.5), 1.0))


def profile_tube(f, corner, pts, thick, strip, sigma, blur=None):
    """:func:`profile_areas` with the blur guessed from the pre-blur ``sigma``, or the measured ``blur``."""
    return profile_areas(f, corner, pts, thick, strip, blur_guess=blur_from_sigma(sigma) if blur is None else blur)


def reach_too_short(tube, width) -> bool:
    """The tube's reach (from a guessed blur) cuts the tails of the profile of the blur measured on it.

    A photograph upscaled k times has a blur k times wider in pixels: a reach fixed in pixels would
    lose the profile's tails and read the strip thin, more so the larger the upscaling. A reach of
    2.5 blurs loses 0.002 blurs of area on each side (and its background band starts where the
    profile is below 1 % of the contrast): the tube is widened only below that.
    """
    return bool(np.isfinite(width.blur_px) and tube.reach < 2.5 * width.blur_px)


def profile_width(tube, double, thick, step, t_single, sigma, blur=None):
    """The strip's width from its profile (:func:`atl_ocp.images.profile.measure_width`), points kept away
    from the changes of layer and from the tail (thickness far from its layer's)."""

    n = double.size
    change = np.flatnonzero(double != np.roll(double, 1))
    keep = np.ones(n, dtype=bool)
    margin = int(np.ceil((1.5 * t_single + tube.reach + 2.0) / step))
    for c in change:
        keep[(c + np.arange(-margin, margin + 1)) % n] = False
    # the tail and wedges: a thickness far from its layer's own median (on a thin strip the traced double
    # layer is less than twice the traced single one: the faces of both are widened by the same blur)
    for cls in (False, True):
        m = double == cls
        if m.any():
            keep[m] &= np.abs(thick[m] / np.median(thick[m]) - 1.0) < 0.25
    return measure_width(tube, double, keep, blur_guess=blur_from_sigma(sigma) if blur is None else blur)
