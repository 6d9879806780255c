"""The model's visible midline and its alignment to a photograph's centreline (paper Figure 6).

:func:`visible_midline` builds the curve a photograph of a model loop shows
(see :mod:`atl_ocp.images.reading`, "What the photograph's centreline is");
:func:`compare` aligns it to a measured :class:`~atl_ocp.images.reading.Centreline`
over rotation, reflection, scale and shift.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from atl_ocp.images.curvature import moving_average

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.reading import Centreline
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["Comparison", "VisibleMidline", "compare", "visible_midline", "smoothed_midline", "resample_smooth"]


@dataclass(frozen=True)
class VisibleMidline:
    """Midline of a model loop's outline, the curve a photograph shows.

    Along the overlap, the A/C interface ``r_A - (tau/2) d1_A`` with curvature
    ``u_A / (1 + tau u_A / 2)``; along B, B's centreline. Ordered from the
    inner free end (s = 0) through the overlap, then B; closed by the step
    of ``tau/2`` at s2 back to the start.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        Points in units of L.
    curvature : ndarray, shape (n,)
        Curvature in 1/L.
    region : ndarray of str, shape (n,)
        ``"overlap"`` or ``"B"``.
    s_model : ndarray, shape (n,)
        The model's arc length of the point's material: s_A on the overlap,
        s on B.
    sigma : ndarray, shape (n,)
        Arc length of this closed curve by chords, divided by its length.
    length : float
        Its length in units of L.
    """

    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    curvature: np.ndarray = field(repr=False)
    region: np.ndarray = field(repr=False)
    s_model: np.ndarray = field(repr=False)
    sigma: np.ndarray = field(repr=False)
    length: float


def visible_midline(solution: LoopSolution) -> VisibleMidline:
    """The midline of a :class:`~atl_ocp.solving.loop.solve.LoopSolution`'s outline.

    See :class:`VisibleMidline`.

    Parameters
    ----------
    solution : LoopSolution
        A solved loop (its sampled fields of A and B and ``tau`` are used).

    Returns
    -------
    VisibleMidline
        The midline from s = 0 through the overlap and B, with curvature,
        region and arc lengths.
    """
    A, B, tau = solution.A, solution.B, float(solution.tau)
    xi = A.x - 0.5 * tau * np.cos(A.theta)
    yi = A.y + 0.5 * tau * np.sin(A.theta)
    ui = A.u / (1.0 + 0.5 * tau * A.u)
    x = np.r_[xi, B.x[1:-1]]
    y = np.r_[yi, B.y[1:-1]]
    u = np.r_[ui, B.u[1:-1]]
    region = np.array(["overlap"] * A.x.size + ["B"] * (B.x.size - 2))
    s_model = np.r_[A.s, B.s[1:-1]]
    closed = np.column_stack([np.r_[x, x[:1]], np.r_[y, y[:1]]])
    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(closed, axis=0).T))]
    return VisibleMidline(x, y, u, region, s_model, arc[:-1] / arc[-1], float(arc[-1]))


def smoothed_midline(solution: LoopSolution, points: int, window: int, *, subdivisions: int = 8,
                     unsmoothed: bool = False) -> np.ndarray:
    """The model's visible midline as :func:`~atl_ocp.images.reading.extract_centreline` reports it.

    The reader samples the photograph's midpoints at equal steps of arc
    length around the ring and smooths them by a circular moving average of
    ``window`` points (the paper's Appendix A). A moving average of ``w``
    points spaced ``h`` moves a curve of curvature ``kappa`` towards its
    centre of curvature by about ``kappa h^2 (w^2 - 1) / 24``: 0.2 px for a
    window of 45 px on a ring of radius 380 px, as large as the reader's
    own accuracy. A fit that compares the smoothed photograph with the
    unsmoothed model therefore finds the loop too small where it is most
    curved. This function applies the same operation to the model.

    The curve (:func:`visible_midline`) is first densified between its
    samples by cubic Hermite interpolation with the exact tangents
    ``(sin theta, cos theta)``, so the chords of the samples add no sag. The
    steps of ``tau/2`` at the ends of the overlap stay straight segments.
    The curve is then sampled at ``points`` equal steps of arc length from
    s = 0 and smoothed by :func:`~atl_ocp.images.curvature.moving_average`.

    Parameters
    ----------
    solution : LoopSolution
        A solved loop.
    points : int
        Number of samples around the ring. Use the photograph's number of
        centreline points, so that the spacing is the reader's ``step``.
    window : int
        Moving-average window in points: the centreline's ``smooth_window``.
    subdivisions : int
        Hermite points per interval between the solution's samples.
    unsmoothed : bool
        Return the densified curve itself, before sampling and smoothing
        (for a photograph through a tilted camera, which is smoothed after
        the camera's homography: :func:`resample_smooth`).

    Returns
    -------
    ndarray, shape (points, 2)
        Points in units of L, in the order of :func:`visible_midline`.

    Raises
    ------
    ValueError
        If ``points`` is below 16, or ``window`` is not in [1, points].
    """
    points, window, m = int(points), int(window), max(1, int(subdivisions))
    if points < 16:
        raise ValueError(f"points must be >= 16, got {points}")
    if not 1 <= window <= points:
        raise ValueError(f"window must be in [1, {points}] points, got {window}")
    A, B, tau = solution.A, solution.B, float(solution.tau)
    pieces = []
    for x, y, th in ((A.x - 0.5 * tau * np.cos(A.theta), A.y + 0.5 * tau * np.sin(A.theta), A.theta),
                     (B.x[1:-1], B.y[1:-1], B.theta[1:-1])):
        P = np.column_stack([x, y])
        T = np.column_stack([np.sin(th), np.cos(th)])
        h = np.hypot(*np.diff(P, axis=0).T)[:, None, None]
        q = (np.arange(m) / m)[None, :, None]
        h00, h10, h01, h11 = 2 * q**3 - 3 * q**2 + 1, q**3 - 2 * q**2 + q, -2 * q**3 + 3 * q**2, q**3 - q**2
        dense = (h00 * P[:-1, None] + h10 * h * T[:-1, None] + h01 * P[1:, None] + h11 * h * T[1:, None])
        pieces += [dense.reshape(-1, 2), P[-1:]]
    curve = np.vstack(pieces)
    return curve if unsmoothed else resample_smooth(curve, points, window)


def resample_smooth(curve: np.ndarray, points: int, window: int) -> np.ndarray:
    """A closed curve sampled at ``points`` equal steps of its arc length from its first point, then
    averaged over ``window`` points (what the reader does to a photograph's midpoints).

    Parameters
    ----------
    curve : ndarray, shape (m, 2)
        Dense points of the closed curve.
    points, window : int
        As :func:`smoothed_midline`.

    Returns
    -------
    ndarray, shape (points, 2)
    """
    closed = np.vstack([curve, curve[:1]])
    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(closed, axis=0).T))]
    t = np.linspace(0.0, arc[-1], int(points), endpoint=False)
    sampled = np.column_stack([np.interp(t, arc, closed[:, 0]), np.interp(t, arc, closed[:, 1])])
    return moving_average(sampled, int(window))


@dataclass(frozen=True)
class Comparison:
    """A model loop aligned to a photograph's centreline.

    The model's visible midline ``m`` (units of L) is mapped onto the
    photograph's centreline (units of the measured length) by
    ``x = scale * Q m + shift`` with ``Q`` orthogonal (a rotation, or a
    rotation with a reflection) chosen by least squares over point pairs,
    refined by matching each photograph point to its nearest model point.

    Parameters
    ----------
    delta, tau : float
        Parameters of the model loop.
    scale : float
        Measured lengths per L (the model's ring length over L is about
        ``1/scale``).
    rotation : ndarray, shape (2, 2)
        ``Q``.
    shift : ndarray, shape (2,)
        Translation, in the photograph's (x, y) units.
    reflected : bool
        ``det Q < 0``: the photograph shows the model's mirror image.
    distance : float
        RMS distance of the photograph's centreline points from the aligned
        model midline, in units of L.
    distance_max : float
        Largest such distance, in units of L.
    model_x, model_y : ndarray, shape (m,)
        The aligned model midline in the photograph's (x, y) units.
    model_curvature : ndarray, shape (n,)
        Model curvature (1/L) at the model point nearest each photograph
        point.
    image_curvature : ndarray, shape (n,)
        The photograph's curvature converted to 1/L (``scale`` times).
    region : ndarray of str, shape (n,)
        Model region (``"overlap"`` or ``"B"``) nearest each photograph point.
    model_s : ndarray, shape (n,)
        Model arc length (s_A on the overlap, s on B) nearest each point.
    curvature_error_B : float
        RMS of ``image_curvature - model_curvature`` over photograph points
        matched to B farther than two thicknesses plus half the two
        smoothing windows (of the photograph) from s1 and s2, in 1/L; NaN if
        there are none.
    point_distance : ndarray, shape (n,)
        Distance of each photograph point from the aligned model midline (L).
    fitted : ndarray of bool, shape (n,)
        The points the alignment was fitted to (away from changes of layer).
    """

    delta: float
    tau: float
    scale: float
    rotation: np.ndarray = field(repr=False)
    shift: np.ndarray = field(repr=False)
    reflected: bool
    distance: float
    distance_max: float
    model_x: np.ndarray = field(repr=False)
    model_y: np.ndarray = field(repr=False)
    model_curvature: np.ndarray = field(repr=False)
    image_curvature: np.ndarray = field(repr=False)
    region: np.ndarray = field(repr=False)
    model_s: np.ndarray = field(repr=False)
    curvature_error_B: float
    point_distance: np.ndarray = field(repr=False, default=None)
    fitted: np.ndarray = field(repr=False, default=None)

    def summary(self) -> dict:
        """Key numbers as a JSON-serialisable dict.

        Returns
        -------
        dict
            delta, tau, distance, distance_max, scale, reflected and
            curvature_error_B.
        """
        return {"delta": self.delta, "tau": self.tau, "distance": self.distance,
                "distance_max": self.distance_max, "scale": self.scale, "reflected": self.reflected,
                "curvature_error_B": self.curvature_error_B}


def _procrustes(m: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
    """Least-squares ``x ~ c Q m + t`` with Q orthogonal (reflection allowed)."""
    mc, xc = m.mean(axis=0), x.mean(axis=0)
    M, X = m - mc, x - xc
    U, S, Vt = np.linalg.svd(M.T @ X)
    Q = (U @ Vt).T
    mm = float(np.sum(M * M))
    c = float(S.sum() / mm)
    res = float(np.sum(X * X) - S.sum() ** 2 / mm)
    return c, Q, xc - c * Q @ mc, res


def _nearest_on_polyline(p: np.ndarray, poly: np.ndarray, closed: bool = True, candidates: int = 8):
    """For each point of ``p``: distance to the polyline, segment index and fraction.

    The segments next to the ``candidates`` nearest vertices are searched (8: also long segments,
    such as the midline's steps; 3 suffice for points away from them on a curve sampled densely).
    """
    a = poly
    b = np.roll(poly, -1, axis=0) if closed else poly[1:]
    a = a if closed else poly[:-1]
    tree = cKDTree(a)
    k = min(int(candidates), a.shape[0])
    _, cand = tree.query(p, k=k)
    cand = np.atleast_2d(cand)
    best_d = np.full(p.shape[0], np.inf)
    best_i = np.zeros(p.shape[0], dtype=int)
    best_f = np.zeros(p.shape[0])
    for j in range(k):
        for shift in (0, -1):
            i = (cand[:, j] + shift) % a.shape[0]
            ab = b[i] - a[i]
            denom = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
            fr = np.clip(np.sum((p - a[i]) * ab, axis=1) / denom, 0.0, 1.0)
            d = np.hypot(*(a[i] + fr[:, None] * ab - p).T)
            better = d < best_d
            best_d[better], best_i[better], best_f[better] = d[better], i[better], fr[better]
    return best_d, best_i, best_f


def _polish(model: np.ndarray, img: np.ndarray, c: float, Q: np.ndarray, t: np.ndarray):
    """Least squares of the point-to-curve distances over (scale, angle, shift), reflection fixed.

    The nearest-point iteration slides slowly along the curve; this finishes
    the minimisation of the same objective with a Gauss-Newton method.
    """
    from scipy.optimize import least_squares

    det = np.sign(np.linalg.det(Q))
    F = np.diag([1.0, det])
    R0 = Q @ F  # a rotation
    phi0 = float(np.arctan2(R0[1, 0], R0[0, 0]))

    def transform(p):
        a = p[1]
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return p[0], R @ F, p[2:4]

    def residual(p):
        cc, QQ, tt = transform(p)
        aligned = cc * model @ QQ.T + tt
        _, si, fr = _nearest_on_polyline(img, aligned)
        nxt = (si + 1) % aligned.shape[0]
        nearest = aligned[si] + fr[:, None] * (aligned[nxt] - aligned[si])
        return (img - nearest).ravel()

    p0 = np.r_[c, phi0, t]
    sol = least_squares(residual, p0, x_scale=np.r_[c, 1.0, c, c], diff_step=1e-7, xtol=1e-12, ftol=1e-12)
    if np.sum(sol.fun**2) <= np.sum(residual(p0) ** 2):
        return transform(sol.x)
    return c, Q, t


def _fit_mask(cl: Centreline) -> np.ndarray:
    """Points farther than two thicknesses plus half the smoothing window from a change of layers.

    All points if that leaves fewer than a third of them.
    """
    change = np.flatnonzero(cl.layers != np.roll(cl.layers, 1))
    if change.size == 0:
        return np.ones(cl.s.size, dtype=bool)
    margin = (2.0 * cl.thickness_px + 0.5 * cl.smooth_window * cl.step) / cl.length_px
    gap = np.abs(cl.s[:, None] - cl.s[change][None, :])
    gap = np.minimum(gap, 1.0 - gap).min(axis=1)
    keep = gap > margin
    return keep if keep.mean() > 1 / 3 else np.ones(cl.s.size, dtype=bool)


def compare(centreline: Centreline, solution: LoopSolution, *, pairs: int = 400, iterations: int = 30) -> Comparison:
    """Align a model loop to a photograph's centreline and measure the difference.

    The model's visible midline (:func:`visible_midline`) and the
    photograph's centreline are sampled at ``pairs`` equal steps of their
    normalised arc lengths; every cyclic shift and both directions of the
    pairing are tried with a least-squares similarity (rotation, reflection,
    scale, translation), and the best is refined by iterating: match each
    photograph point to its nearest point on the aligned model curve, refit.
    The fit uses the points farther than two thicknesses plus half the
    smoothing window from a change in the number of layers (there the
    photograph's midline steps between the A/C interface and B's
    centreline, and near s1 with an overhang it cannot tell D on B from C
    on A); the distances are reported over all points.

    Parameters
    ----------
    centreline : Centreline
        The photograph's centreline (:func:`extract_centreline`).
    solution : LoopSolution
        The model loop.
    pairs : int
        Points per curve for the initial pairing.
    iterations : int
        Largest number of nearest-point refinements.

    Returns
    -------
    Comparison
        The alignment and the distances and curvatures it gives.
    """
    vm = visible_midline(solution)
    model = np.column_stack([vm.x, vm.y])
    img = centreline.points
    grid = np.linspace(0.0, 1.0, pairs, endpoint=False)
    msig = np.r_[vm.sigma, 1.0]
    mx = np.r_[vm.x, vm.x[0]]
    my = np.r_[vm.y, vm.y[0]]
    m_s = np.column_stack([np.interp(grid, msig, mx), np.interp(grid, msig, my)])
    isig = np.r_[centreline.s, 1.0]
    i_s = np.column_stack([np.interp(grid, isig, np.r_[img[:, 0], img[0, 0]]),
                           np.interp(grid, isig, np.r_[img[:, 1], img[0, 1]])])
    fit = _fit_mask(centreline)
    fit_s = np.interp(grid, isig, np.r_[fit, fit[0]].astype(float)) > 0.5
    # Fit on the points that can match the model: away from the changes of layer count, where
    # the midline steps by half a thickness between the interface and B's centreline (and, at s1
    # with an overhang, where the photograph cannot tell D lying on B from C lying on A).
    img_fit = img[fit]
    best = None
    # With an overlap found, s = 0 is the inner free end and s runs through the overlap first, as
    # in the model: pair in that order (shifts up to a tenth of the loop). The sense of travel on
    # the photograph then decides the reflection; the loop's shape alone nearly cannot (at
    # tau = 0 it is mirror-symmetric). Without an overlap, try every shift and both directions.
    ordered = bool(np.any(centreline.layers == 2))
    shifts = [k % pairs for k in range(-pairs // 10, pairs // 10 + 1)] if ordered else range(0, pairs, 2)
    for direction in ((1,) if ordered else (1, -1)):
        mm = m_s if direction == 1 else np.roll(m_s[::-1], 1, axis=0)
        for k in shifts:
            trial = _procrustes(np.roll(mm, k, axis=0)[fit_s], i_s[fit_s])
            if best is None or trial[3] < best[3]:
                best = trial
    c, Q, t, _ = best
    dense = model  # model points are dense (hundreds), chords between them
    for _ in range(iterations):
        aligned = c * dense @ Q.T + t
        _, si, fr = _nearest_on_polyline(img_fit, aligned)
        nxt = (si + 1) % dense.shape[0]
        matched = dense[si] + fr[:, None] * (dense[nxt] - dense[si])
        c_new, Q_new, t_new, _ = _procrustes(matched, img_fit)
        change = abs(c_new - c) / c + np.abs(Q_new - Q).max()
        c, Q, t = c_new, Q_new, t_new
        if change < 1e-10:
            break
    c, Q, t = _polish(dense, img_fit, c, Q, t)
    aligned = c * dense @ Q.T + t
    d, si, fr = _nearest_on_polyline(img, aligned)
    nxt = (si + 1) % dense.shape[0]
    u_model = vm.curvature[si] + fr * (vm.curvature[nxt] - vm.curvature[si])
    region = np.where(fr < 0.5, vm.region[si], vm.region[nxt])
    s_model = np.where(fr < 0.5, vm.s_model[si], vm.s_model[nxt])
    u_img = c * centreline.curvature
    dist_L = d / c
    cl = centreline
    margin_px = 2.0 * cl.thickness_px + 0.5 * (cl.smooth_window + cl.curvature_window) * cl.step
    margin = margin_px / cl.length_px / c  # in units of L
    inB = (region == "B") & (s_model > solution.s1 + margin) & (s_model < solution.s2 - margin)
    errB = float(np.sqrt(np.mean((u_img[inB] - u_model[inB]) ** 2))) if inB.any() else float("nan")
    return Comparison(
        delta=float(solution.delta), tau=float(solution.tau), scale=float(c), rotation=Q, shift=t,
        reflected=bool(np.linalg.det(Q) < 0), distance=float(np.sqrt(np.mean(dist_L**2))),
        distance_max=float(dist_L.max()), model_x=aligned[:, 0], model_y=aligned[:, 1],
        model_curvature=u_model, image_curvature=u_img, region=region, model_s=s_model,
        curvature_error_B=errB, point_distance=dist_L, fitted=fit,
    )
