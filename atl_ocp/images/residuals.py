"""The residuals of a photograph against a model loop, and their least squares (for :mod:`atl_ocp.images.fit`).

See :mod:`atl_ocp.images.fit` for what the residuals, the weights and the
covariance are.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import least_squares

from atl_ocp.images.camera import Camera, across, unwarp, warp  # noqa: F401  (Camera: the fit's camera)
from atl_ocp.images.compare import _fit_mask, _nearest_on_polyline, resample_smooth, smoothed_midline
from atl_ocp.images.loops import MAX_SOLVES, SolveBudget, _Loops  # noqa: F401  (the fit's solves and budget)
from atl_ocp.images.profile import pixel_unit
from atl_ocp.solving.loop.solve import TAU_MAX, max_overlap

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.reading import Centreline
    from atl_ocp.solving.loop.solve import LoopSolution

#: Outer-boundary points farther than this many thicknesses from the inner boundary are the tail's.
TAIL_DISTANCE = 2.2
#: The reader's systematic error of each block of residuals, in pixels (root mean square): common
#: to runs of one thickness along the midline and the thickness, and to the whole outline of the
#: tail (the placement of its end). Calibrated by scripts/calibrate_fit_errors.py on 45 rendered
#: photographs (seed 78, not the slow test's): the values whose rates within 1 and 2 standard errors
#: come closest to the normal ones (there delta 0.71, 0.91; tau 0.73, 0.91; overhang 0.70, 0.97).
SYSTEMATIC_PX = {"midline": 0.03, "thickness": 0.08, "tail": 0.075}
#: Relative error of the strip's width common to the whole ring when the camera is fitted: thick strips
#: (25 px) of tests/second_renderer.py tilted 8-10 degrees came out 0.29-0.39 % thin at up to 3.3
#: standard errors without it (scripts/lab_photos.py, docs/fitting.md), 0.23 % square on with the
#: homography fitted against 0.04 % with none: a bias not found, taken as a model error of its size
#: rather than left out of tau's error bar.
CAMERA_WIDTH = 0.003
#: Length of the runs over which the reader's systematic error is common, in thicknesses.
SYSTEMATIC_RUN = 1.0
#: Midline points whose thickness is not within this fraction of one or two layers are left out.
THICKNESS_TOLERANCE = 0.15
#: Smallest overlap fitted (the lower bound of delta).
DELTA_MIN = 0.01
#: Largest overhang fitted, in units of L (its upper bound).
OVERHANG_MAX = 1.0


def _rotation(angle: float, reflected: bool) -> np.ndarray:
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return R @ np.diag([1.0, -1.0 if reflected else 1.0])


def _tail_frame(sol: LoopSolution) -> tuple[np.ndarray, np.ndarray]:
    """Root C(1) of the overhang and its direction (C's tangent at s = 1), model units."""
    th = float(sol.C.theta[-1])
    return np.array([sol.C.x[-1], sol.C.y[-1]]), np.array([math.sin(th), math.cos(th)])


def _autocorrelation_length(r: np.ndarray) -> float:
    """``1 + 2 sum rho_j`` over the initial positive autocorrelations of ``r`` (at least 1)."""
    r = np.asarray(r, float) - np.mean(r)
    n = r.size
    var = float(r @ r)
    if n < 4 or var <= 0:
        return 1.0
    f = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n] / var
    total = 1.0
    for j in range(1, n // 2):
        if acf[j] <= 0:
            break
        total += 2.0 * acf[j]
    return float(max(total, 1.0))


class _Problem:
    """The residuals of one photograph as a function of the parameters."""

    def __init__(self, cl: Centreline, loops: _Loops, tau_fixed: float | None, reflected: bool,
                 camera: Camera | None = None):
        self.cl, self.loops, self.tau_fixed, self.reflected = cl, loops, tau_fixed, reflected
        self.camera = camera if camera is not None else Camera("none")
        self.camera.attach(cl)
        self.lpx = cl.length_px
        # away from the changes of layer (as compare), and where the strip is one or two layers thick
        # within THICKNESS_TOLERANCE: not where the overhang D lies on B or a narrow wedge between them
        # opens (there the midline is neither B's centreline nor the A/C interface)
        self.fit = _fit_mask(cl) & _layered(cl)
        self.img = cl.points[self.fit]
        single = (cl.layers == 1) & self.fit
        # the strip's width from its grey-level profile (unbiased by the blur) where it was measured;
        # the traced faces' distance only for a photograph read by its edges
        self.width_common_px = 0.0
        if getattr(cl, "width_resolved", False) and cl.widths is not None:
            w = cl.widths * self.lpx
            single &= np.isfinite(w)
            self.thick_px = w[single]
            self.width_common_px = float(cl.width_std_px)
        else:
            self.thick_px = cl.thickness[single] * self.lpx
        if self.camera.size and self.thick_px.size:
            # a fitted camera trades the strip's width against its keystone: a model error (CAMERA_WIDTH)
            self.width_common_px = math.hypot(self.width_common_px, CAMERA_WIDTH * float(np.median(self.thick_px)))
        # where the thickness is measured, and the photograph's normal there (a tilted camera
        # foreshortens the strip's constant width by the local scale across it)
        self.thick_xy = cl.points[single]
        tg = cl.tangent[single]
        self.thick_n = np.column_stack([-tg[:, 1], tg[:, 0]]) / np.maximum(np.hypot(*tg.T), 1e-12)[:, None]
        self.tail = _tail_points(cl)
        # the tail's traced outline lies outside its true faces and beyond its tip by what the blur
        # of a thin strip moves the traced level (0 on a sharp, thick strip)
        self.side_px, self.end_px = 0.0, 0.0
        if getattr(cl, "width_resolved", False):
            from atl_ocp.images.profile import traced_offsets

            side, end = traced_offsets(cl.width_px, cl.blur_px, cl.contrast)
            self.side_px = side if math.isfinite(side) else 0.0
            self.end_px = end if math.isfinite(end) else 0.0
        self.has_tail = self.tail.shape[0] > 0
        self.weights = {"midline": 1.0, "thickness": 1.0, "tail": 1.0}
        self._midline: tuple = (None, None)

    def dense(self, sol: LoopSolution) -> np.ndarray:
        """The model's visible midline densified, not yet sampled nor smoothed (model units)."""
        if getattr(self, "_dense", (None, None))[0] is not sol:
            self._dense = (sol, smoothed_midline(sol, self.cl.s.size, self.cl.smooth_window, unsmoothed=True))
        return self._dense[1]

    def midline(self, sol: LoopSolution) -> np.ndarray:
        """The model's visible midline smoothed as the reader smoothed this photograph's (model units)."""
        if self._midline[0] is not sol:
            self._midline = (sol, smoothed_midline(sol, self.cl.s.size, self.cl.smooth_window))
        return self._midline[1]

    # parameter vector: delta, [tau], [overhang], log c, angle, tx, ty, [the camera's]
    def camera_params(self, p: np.ndarray) -> np.ndarray:
        """The camera's parameters (empty for a square camera)."""
        k = self.camera.size
        return p[p.size - k:] if k else p[:0]

    def unpack(self, p: np.ndarray) -> tuple[float, float, float, float, float, np.ndarray]:
        i = 0
        delta = p[i]; i += 1  # noqa: E702
        if self.tau_fixed is None:
            tau = p[i]; i += 1  # noqa: E702
        else:
            tau = self.tau_fixed
        if self.has_tail:
            ell = p[i]; i += 1  # noqa: E702
        else:
            ell = 0.0
        return float(delta), float(tau), float(ell), float(math.exp(p[i])), float(p[i + 1]), p[i + 2:i + 4]

    def pack(self, delta, tau, ell, c, angle, t, camera=None) -> np.ndarray:
        p = [delta]
        if self.tau_fixed is None:
            p.append(tau)
        if self.has_tail:
            p.append(ell)
        cam = np.zeros(self.camera.size) if camera is None else np.asarray(camera, float)
        return np.r_[p, math.log(c), angle, t, cam]

    def names(self) -> list[str]:
        return ["delta"] + (["tau"] if self.tau_fixed is None else []) + (["overhang"] if self.has_tail else []) + \
            ["log_scale", "angle", "tx", "ty"] + list(self.camera.names)

    @property
    def physical(self) -> int:
        """Number of the model's own parameters (delta, tau, overhang) at the start of the vector."""
        return 1 + (self.tau_fixed is None) + self.has_tail

    def blocks(self, p: np.ndarray) -> dict[str, np.ndarray]:
        delta, tau, ell, c, angle, t = self.unpack(p)
        sol = self.loops(delta, tau)
        Q = _rotation(angle, self.reflected)
        M, h, c0 = self.camera.map(self.camera_params(p))
        if self.camera.mode == "none":
            model = c * self.midline(sol) @ Q.T + t
        else:
            # through a tilted camera the reader's equal steps and moving average are the photograph's,
            # not the table's (the scale varies by several per cent across the loop): warp, then smooth
            model = resample_smooth(warp(c * self.dense(sol) @ Q.T + t, M, h, c0), self.cl.s.size,
                                    self.cl.smooth_window)
        # the fitted points lie away from the midline's steps (_fit_mask): the nearest 3 vertices suffice
        _, si, fr = _nearest_on_polyline(self.img, model, candidates=3)
        nxt = (si + 1) % model.shape[0]
        seg = model[nxt] - model[si]
        near = model[si] + fr[:, None] * seg
        nrm = np.column_stack([-seg[:, 1], seg[:, 0]]) / np.maximum(np.hypot(*seg.T), 1e-300)[:, None]
        out = {"midline": np.sum((self.img - near) * nrm, axis=1) * self.lpx}
        if self.tau_fixed is None:
            out["thickness"] = self.thick_px - tau * c * self.lpx * across(self.thick_xy, self.thick_n, M, h, c0)
        if self.has_tail:
            root, e = _tail_frame(sol)
            root, e = c * Q @ root + t, Q @ e
            n = np.array([-e[1], e[0]])
            rel = unwarp(self.tail, M, h, c0) - root
            a, b = rel @ e, rel @ n
            dx = a - ell * c - self.end_px / self.lpx
            # the tail's sides at the single layer's traced half thickness: they place the tail, and leave
            # tau to the thickness (a thin strip's traced sides lie outside its faces by what the blur's
            # shape makes them, which would otherwise pass into tau)
            dy = np.abs(b) - 0.5 * self.cl.thickness_px / self.lpx
            sdf = np.hypot(np.maximum(dx, 0), np.maximum(dy, 0)) + np.minimum(np.maximum(dx, dy), 0)
            out["tail"] = sdf * self.lpx
        return out

    def residual(self, p: np.ndarray) -> np.ndarray:
        b = self.blocks(p)
        self.blocks_sizes = {k: v.size for k, v in b.items()}
        return np.concatenate([math.sqrt(self.weights[k]) * v for k, v in b.items()])

    def bounds(self, tau_now: float) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [DELTA_MIN], [max_overlap(TAU_MAX if self.tau_fixed is None else self.tau_fixed)]
        if self.tau_fixed is None:
            lo.append(1e-4)
            hi.append(TAU_MAX)
        if self.has_tail:
            lo.append(0.0)
            hi.append(OVERHANG_MAX)
        clo, chi = self.camera.bounds()
        return np.r_[lo, -np.inf, -np.inf, -np.inf, -np.inf, clo], np.r_[hi, np.inf, np.inf, np.inf, np.inf, chi]

    def scales(self) -> np.ndarray:
        """Typical sizes of the parameters (least squares' x_scale)."""
        return np.r_[[0.01] + ([0.001] if self.tau_fixed is None else []) + ([0.01] if self.has_tail else []),
                     1e-3, 1e-3, 1e-3, 1e-3, self.camera.scales()]

    def steps(self) -> np.ndarray:
        """Central-difference steps of the Jacobian."""
        return np.r_[[1e-4] + ([1e-5] if self.tau_fixed is None else []) + ([1e-4] if self.has_tail else []),
                     1e-5, 1e-5, 1e-5, 1e-5, self.camera.steps()]


def _layered(cl: Centreline) -> np.ndarray:
    """Points one or two layers thick: each layer's traced thickness within THICKNESS_TOLERANCE single
    thicknesses of its own median (not where the overhang D lies on B or a wedge between them opens).

    Each layer against its own median: on a thin strip the traced faces of both layers are widened by
    the same blur, so the overlap is traced less than twice as thick as the single layer.
    """
    from scipy import ndimage

    t_true = cl.thickness_px
    if getattr(cl, "width_resolved", False) and math.isfinite(cl.width_px):
        t_true = cl.width_px
    thick = cl.thickness * cl.length_px
    # smoothed over the centreline's own window: a wedge opening moves the smoothed midline as far
    win = max(3, int(cl.smooth_window) | 1)
    sm = ndimage.median_filter(thick, size=win, mode="wrap")
    bad = np.zeros(thick.size, dtype=bool)
    for k in (1, 2):
        m = cl.layers == k
        if m.any():
            dev = sm[m] - np.median(sm[m])
            spread = 1.4826 * float(np.median(np.abs(dev)))
            bad[m] = np.abs(dev) > max(THICKNESS_TOLERANCE * t_true, 3.0 * spread)
    # and the points the smoothing window reaches from there
    reach = win // 2 + int(round(t_true / cl.step))
    return ~ndimage.binary_dilation(bad, iterations=max(reach, 1)) if bad.any() else ~bad


def tail_limit_px(cl: Centreline) -> float:
    """How far (px) from the inner boundary the outline must lie to be read as the tail (:func:`_tail_points`)."""
    limit = TAIL_DISTANCE * cl.thickness_px
    if np.any(cl.layers == 2):
        # and beyond the thickest overlap seen (a tilted camera magnifies its near side, where the
        # overlap may be traced thicker than 2.2 median single thicknesses)
        limit = max(limit, 1.1 * float(np.percentile(cl.thickness[cl.layers == 2], 95)) * cl.length_px)
    return float(limit)


def shortest_overhang(sol: LoopSolution, L_px: float, limit_px: float, side_px: float, run_px: float) -> float:
    """The shortest overhang D (units of L) that the reader would see on a photograph of ``sol``.

    D continues C from s = 1 along its tangent; its outer face lifts off the
    ring as B curves away under it. The reader sees a tail where the traced
    outline (the outer face, ``side_px`` outside it) lies more than
    ``limit_px`` from the inner boundary, over at least ``run_px`` of outline
    (:func:`_tail_points`): so a tail is seen once it reaches ``run_px``
    beyond the first point of its outer face that is that far out. This
    depends on the loop (how fast B falls away), on the thickness in pixels
    and, through ``side_px`` and the traced thickness in ``limit_px``, on the blur.

    Parameters
    ----------
    sol : LoopSolution
        The fitted loop.
    L_px : float
        L in pixels.
    limit_px, side_px, run_px : float
        As above (px).

    Returns
    -------
    float
        The shortest visible overhang in units of L (:data:`OVERHANG_MAX` if none up to it is seen).
    """
    tau = float(sol.tau)
    th = float(sol.C.theta[-1])
    e = np.array([math.sin(th), math.cos(th)])
    d1 = np.array([math.cos(th), -math.sin(th)])
    A, B = sol.A, sol.B
    inner = np.vstack([np.column_stack([A.x + 0.5 * tau * np.cos(A.theta), A.y - 0.5 * tau * np.sin(A.theta)]),
                       np.column_stack([B.x + 0.5 * tau * np.cos(B.theta), B.y - 0.5 * tau * np.sin(B.theta)])])
    a = np.linspace(0.0, OVERHANG_MAX, 4001)
    face = np.array([sol.C.x[-1], sol.C.y[-1]])[None, :] + a[:, None] * e - 0.5 * tau * d1
    from scipy.spatial import cKDTree

    dist = cKDTree(inner).query(face)[0] * L_px + side_px
    far = np.flatnonzero(dist > limit_px)
    if far.size == 0:
        return float(OVERHANG_MAX)
    return float(min(a[far[0]] + run_px / L_px, OVERHANG_MAX))


def _tail_points(cl: Centreline) -> np.ndarray:
    """Outer-boundary points of the tail, in the photograph's (x, y) units (empty if there is none).

    A point of the outer boundary is at one thickness from the inner boundary
    on the single layer, at two on the overlap, and farther only on the
    tail: the tail's points are those more than :data:`TAIL_DISTANCE`
    thicknesses from the inner boundary, their longest contiguous run along
    the outer boundary if it is at least a thickness long.
    """
    from scipy.spatial import cKDTree

    from atl_ocp.images.contours import runs as _runs

    outer = cl.outer_px
    d, _ = cKDTree(cl.inner_px).query(outer)
    far = d > tail_limit_px(cl)
    if not far.any():
        return np.empty((0, 2))
    start, length = max(_runs(far), key=lambda r: r[1])
    idx = (start + np.arange(length)) % outer.shape[0]
    if np.hypot(*np.diff(outer[idx], axis=0).T).sum() < cl.thickness_px:
        return np.empty((0, 2))
    pts = outer[idx]
    rows = cl.image_shape[0]
    return np.column_stack([pts[:, 0], (rows - 1) - pts[:, 1]]) / cl.length_px


def _solve(prob: _Problem, p0: np.ndarray, free: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Least squares from ``p0``; only the parameters where ``free`` is true move (all by default)."""
    lo, hi = prob.bounds(0.0)
    p0 = np.clip(p0, lo + 1e-9, hi - 1e-9)
    x_scale = prob.scales()
    if free is None:
        free = np.ones(p0.size, dtype=bool)
    base = p0.copy()

    def residual(q):
        full = base.copy()
        full[free] = q
        return prob.residual(full)

    sol = least_squares(residual, p0[free], bounds=(lo[free], hi[free]), x_scale=x_scale[free], diff_step=1e-6,
                        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200)
    out = base.copy()
    out[free] = sol.x
    return out, sol.fun


def _jacobian(prob: _Problem, p: np.ndarray) -> np.ndarray:
    """Central differences of the weighted residuals (steps well above the solver's tolerance)."""
    lo, hi = prob.bounds(0.0)
    steps = prob.steps()
    cols = []
    for j, h in enumerate(steps):
        a, b = p.copy(), p.copy()
        a[j] = min(p[j] + h, hi[j])
        b[j] = max(p[j] - h, lo[j])
        cols.append((prob.residual(a) - prob.residual(b)) / (a[j] - b[j]))
    return np.column_stack(cols)


def _covariance(prob: _Problem, J: np.ndarray, r: np.ndarray, bandwidth: float, systematic: dict | None = None,
                run_thicknesses: float | None = None) -> np.ndarray:
    """Covariance of the parameters: ``H^-1 (sum_k Omega_k + S_k) H^-1`` with ``H = J^T J``.

    ``Omega_k`` is the Newey-West (Bartlett kernel) estimate of the
    covariance of the score ``sum_t J_t r_t`` over block k, with a bandwidth of
    ``bandwidth`` times the block's points: the noise measured on the
    photograph, with its correlation between neighbouring points.

    ``S_k`` is the reader's systematic error, which no residual shows: an
    error of :data:`SYSTEMATIC_PX` pixels (for each block, or ``systematic``)
    common to runs of one thickness along the midline and the thickness and
    to the whole outline of the tail.
    """
    H = J.T @ J
    try:
        Hi = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full(H.shape, np.inf)
    omega = np.zeros_like(H)
    i0 = 0
    e_sys = SYSTEMATIC_PX if systematic is None else systematic
    runs = SYSTEMATIC_RUN if run_thicknesses is None else run_thicknesses
    run = max(1, int(round(runs * prob.cl.thickness_px / prob.cl.step)))
    for k, v in prob.blocks_sizes.items():
        Jk = J[i0:i0 + v]
        g = Jk * r[i0:i0 + v, None]
        i0 += v
        b = max(1, int(bandwidth * v))
        om = g.T @ g
        for lag in range(1, min(b, v)):
            gl = g[:-lag].T @ g[lag:]
            om += (1.0 - lag / b) * (gl + gl.T)
        omega += om
        e_k = e_sys[k] * (pixel_unit(prob.cl) if systematic is None else 1.0)
        if k == "tail" and systematic is None:
            # the traced tip's offset on a thin, blurred strip (end_px) comes from the Gaussian blur of
            # the width's model; the blur's true shape moves it by up to about half
            e_k = math.hypot(e_k, 0.5 * abs(prob.end_px))
        e2 = e_k ** 2 * prob.weights[k]
        step = v if k == "tail" else run  # the tail's outline errs as one (its tip, its sides)
        for a in range(0, v, step):
            col = Jk[a:a + step].sum(axis=0)
            omega += e2 * np.outer(col, col)
        if k == "thickness" and prob.width_common_px > 0:
            # the profile's width is the area over the contrast A_1: A_1's error is common to every point
            col = Jk.sum(axis=0)
            omega += prob.width_common_px ** 2 * prob.weights[k] * np.outer(col, col)
    return Hi @ omega @ Hi


def _local_fit(prob: _Problem, p0: np.ndarray, passes: int = 2) -> tuple[np.ndarray, dict]:
    """Two passes: unit weights, then weights from the measured noise of each block (``passes=1``: the first only)."""
    prob.weights = {k: 1.0 for k in prob.weights}
    if prob.camera.size:
        # a tilted camera: first the placement and the camera, the loop held at the photograph's own
        # estimates (a strong keystone fitted by delta alone leads to another minimum), then all
        pose = np.arange(p0.size) >= prob.physical
        p0, _ = _solve(prob, p0, pose)
    p, _ = _solve(prob, p0)
    noise, corr = _measure_noise(prob, p)
    if passes < 2:
        return p, {"noise": noise, "correlation": corr}
    prob.weights = {k: 1.0 / (noise[k] ** 2 * corr[k]) for k in noise}
    p, _ = _solve(prob, p)
    return p, {"noise": noise, "correlation": corr}


def _measure_noise(prob: _Problem, p: np.ndarray) -> tuple[dict, dict]:
    blocks = prob.blocks(p)
    npar = p.size
    noise, corr = {}, {}
    for k, r in blocks.items():
        dof = max(r.size - npar, 1)
        noise[k] = max(float(np.sqrt(np.sum(r**2) / dof)), 1e-3)
        corr[k] = _autocorrelation_length(r)
    return noise, corr
