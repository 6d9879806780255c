"""Fit the model to a photograph: ``delta``, ``tau`` and the overhang from one picture of a loop.

:func:`fit` minimises, by least squares, the distance between a photograph's
:class:`~atl_ocp.images.reading.Centreline` and the model's visible midline
(:func:`~atl_ocp.images.compare.visible_midline`) with its tail, the overhang D,
over the model's ``delta``, ``tau`` and overhang length and over the rotation,
scale and shift that place it on the photograph (the reflection is decided
by :func:`~atl_ocp.images.compare.compare` at the start). Every evaluation
solves the loop (:func:`~atl_ocp.solving.loop.solve.solve_loop`, warm-started from
the nearest loop solved so far); there is no table.

Residuals (all in pixels)
-------------------------
* **midline**: the signed normal distance of each point of the photograph's
  centreline from the aligned model midline, over the points away from
  changes of layer (as in ``compare``). The model midline is smoothed as the
  reader smoothed the photograph's (:func:`~atl_ocp.images.compare.smoothed_midline`):
  the reader's moving average pulls a curve towards its centre of curvature
  by ``kappa h^2 (w^2 - 1)/24``, about 0.2 px, and compared with the unsmoothed
  model this made the fitted delta 2e-4 low and the overhang 2e-4 L long;
* **thickness** (only when ``tau`` is fitted): the single-layer thickness
  measured at each single-layer point minus ``tau`` in pixels, ``tau * L_px``;
* **tail** (only when the photograph has one): the signed distance of each
  point of the photograph's outer boundary that lies more than
  :data:`TAIL_DISTANCE` thicknesses from the inner boundary (the tail's outline)
  from the drawn band of D, a straight band of width ``tau`` continuing C
  from s = 1 along its tangent, ``overhang`` long.

Standard errors
---------------
The noise is measured on the photograph, as the residuals at the optimum:
for each block, its variance ``sigma_k^2`` (sum of squares over the number
of points less the parameters) and its integrated autocorrelation ``n_k`` in
points (neighbouring points of a smoothed centreline are not independent;
``1 + 2 sum rho_j`` over the initial positive autocorrelations). The fit is
repeated with weights ``w_k = 1/(sigma_k^2 n_k)``. With ``J`` the Jacobian
of the weighted residuals (central differences, each a solve) and
``H = J^T J``, the covariance of the parameters is ``H^-1 (Omega + S) H^-1``:
``Omega`` the Newey-West estimate of the covariance of the score ``J^T r``
(Bartlett kernel, bandwidth a quarter of each block's points), which counts
the measured noise with its correlations; ``S`` the reader's systematic
error, which no residual can show: :data:`SYSTEMATIC_PX` pixels (root mean
square) on each block's residuals, common to runs of one thickness along the
midline and the thickness and to the whole outline of the tail (which places
its end). The three values (0.03, 0.08 and 0.075 px) are a calibration:
``scripts/calibrate_fit_errors.py`` picks them on 45 rendered photographs of
other seeds than the slow test's, so that the rates within one and two
standard errors come closest to the normal ones; the slow test in
``tests/test_fit.py`` checks the rates of delta, tau and the overhang on 75
other photographs. On the calibration photographs the noise alone gives
standard errors too small: the errors are a median 1.7 (delta), 1.2 (tau)
and 2.0 (overhang) of them. The cost is ``sum_k w_k r_k^2``.

Camera
------
The model is placed on the photograph by a similarity and, unless
``camera="none"``, seen through a planar homography
(:class:`~atl_ocp.images.residuals.Camera`): any homography near the identity
(``"general"``, the default: four more parameters, a stretch and a keystone)
or a pinhole camera of known focal length tilted by two angles
(``"focal"``). The strip's constant width is foreshortened by the
homography's local scale across it (the thickness residual), the tail is read
in the table's frame. The camera's parameters are fitted with the rest, so
what the photograph cannot tell from delta is in delta's standard error.

Verdict
-------
``"poor"`` with a reason when: no double layer is found (a loop of this
model always shows its overlap), or one that covers nearly all the ring;
the strip's width is not resolved and ``tau`` is not given; the fit needs
more than ``max_solves`` loop solves; a standard error of delta, tau or the
overhang is not finite; the midline departs from the model loop on long
scales (:data:`STRUCTURE_PX`);
the RMS midline distance exceeds the threshold; a parameter ends at a
bound of its range; or a fit from another start (``delta`` 0.08 lower and
higher) ends at a different minimum whose cost exceeds the best one's by
less than the 99 % quantile of chi^2 with as many degrees of freedom as
parameters (the data cannot tell the two apart) and that also passes the
distance test.

The threshold is the smaller of :data:`DISTANCE_THRESHOLD` = 0.1 of a
single-layer thickness and :data:`DISTANCE_THRESHOLD_PX` = 0.5 px. The reader
places the centreline of a photographed model loop within 0.1 of a
thickness of the true midline away from the changes of layer, with faces
traced to about 0.1 px (both tested in ``tests/test_image.py`` on rendered
photographs); so the model at the true parameters is within both bounds,
and the fitted model, which minimises the distance, is closer still (the
fits of the rendered photographs in the tests reach 0.03 px). A best fit
farther than that is not a loop of this model, or a photograph outside the
reader's domain.

Start
-----
From the photograph's own estimates (``delta_estimate``; ``tau`` from the
thickness) and :func:`~atl_ocp.images.compare.compare`'s alignment. If
that fit is poor, it is repeated from an alignment that ignores where the
photograph's arc length starts and which way it runs, then from the
photograph's mirror image (the reader can take the overlap's two ends the
wrong way round); the best is kept.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.stats import chi2

from atl_ocp.images.compare import _fit_mask, compare
from atl_ocp.images.fit_result import Fit
from atl_ocp.images.profile import pixel_unit
from atl_ocp.images.residuals import (
    DELTA_MIN,
    OVERHANG_MAX,
    SYSTEMATIC_PX,
    TAIL_DISTANCE,
    _covariance,
    _jacobian,
    _local_fit,
    _Loops,
    _Problem,
    _rotation,
    _solve,
    _tail_frame,
    Camera,
    SolveBudget,
    MAX_SOLVES,
)
from atl_ocp.solving.loop.solve import DEFAULT_MESH, TAU_MAX, SolveError, Tolerance, max_overlap

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.reading import Centreline
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["Fit", "fit", "DISTANCE_THRESHOLD", "TAIL_DISTANCE", "DELTA_MIN", "OVERHANG_MAX", "SYSTEMATIC_PX",
           "DISTANCE_THRESHOLD_PX"]

#: RMS midline distance, in single-layer thicknesses, above which a fit is poor ...
DISTANCE_THRESHOLD = 0.1
#: ... or in pixels, whichever is smaller.
DISTANCE_THRESHOLD_PX = 0.5

#: A second minimum is as good as the best if its cost exceeds the best one's by less than
#: this quantile of chi^2 with as many degrees of freedom as parameters.
SECOND_MINIMUM_LEVEL = 0.99
#: Two minima are distinct if their deltas differ by more than this (and 5 standard errors).
DISTINCT_DELTA = 0.01
#: Largest rms (px) of the midline's residuals averaged over 1/40 of the ring (and at least the
#: reader's smoothing window) for a good fit: a structure on scales that long is a misfit the model
#: cannot remove (its standard errors would not see it: at the optimum it is orthogonal to the Jacobian).
STRUCTURE_PX = 0.06


def _strip_px(cl: Centreline) -> float:
    """The single layer's thickness in pixels: from the grey-level profile when resolved, else as traced."""
    w = getattr(cl, "width_px", math.nan)
    return float(w) if getattr(cl, "width_resolved", False) and math.isfinite(w) and w > 0 else cl.thickness_px


def _rms(prob: _Problem, p: np.ndarray) -> float:
    """RMS midline distance in pixels."""
    return float(np.sqrt(np.mean(prob.blocks(p)["midline"] ** 2)))


def _mirror(cl: Centreline) -> Centreline:
    """The centreline with x negated (pixel columns too): the photograph's mirror image."""
    import dataclasses

    flip = np.array([-1.0, 1.0])
    return dataclasses.replace(cl, x=-cl.x, tangent=cl.tangent * flip, curvature=-cl.curvature,
                               points_px=cl.points_px * flip, inner_px=cl.inner_px * flip,
                               outer_px=cl.outer_px * flip,
                               orientation="clockwise" if cl.orientation == "counterclockwise" else "counterclockwise")


def _start(cl: Centreline, loops: _Loops, tau: float | None, delta0: float | None, overhang0: float | None,
           ordered: bool = True, passes: int = 2, camera: Camera | None = None):
    """Initial alignment (:func:`compare`) and the two-pass local fit from the photograph's own estimates.

    ``ordered=False``: the alignment ignores where the photograph's s starts
    and which way it runs (compare's search over every shift and both senses).
    """
    import dataclasses

    t_px = _strip_px(cl)
    d0 = float(np.clip(cl.delta_estimate if delta0 is None else delta0, DELTA_MIN + 1e-3, 0.45))
    # tau from the photograph's thickness over L, L = the centreline's length over its length in L (~ 1 - delta)
    t0 = float(np.clip(t_px * (1.0 - d0) / cl.length_px, 1e-3, TAU_MAX)) if tau is None else float(tau)
    d0 = min(d0, 0.98 * max_overlap(t0))
    sol0 = loops(d0, t0)
    cmp0 = compare(cl if ordered else dataclasses.replace(cl, layers=np.ones_like(cl.layers)), sol0)
    c0, Q0, sh0 = cmp0.scale, cmp0.rotation, cmp0.shift
    reflected = bool(cmp0.reflected)
    R0 = Q0 @ np.diag([1.0, -1.0 if reflected else 1.0])
    angle0 = math.atan2(R0[1, 0], R0[0, 0])
    prob = _Problem(cl, loops, None if tau is None else float(tau), reflected, _fresh(camera))
    ell0 = 0.0
    if prob.has_tail:
        if overhang0 is not None:
            ell0 = float(overhang0)
        else:
            root, e = _tail_frame(sol0)
            a = (prob.tail - (c0 * Q0 @ root + sh0)) @ (Q0 @ e)
            ell0 = float(np.clip(a.max() / c0, 0.0, OVERHANG_MAX))
    if tau is None:
        t0 = float(np.median(prob.thick_px)) / (c0 * cl.length_px)
    p0 = prob.pack(d0, t0, ell0, c0, angle0, sh0)
    p, info = _local_fit(prob, p0, passes)
    return prob, p, info


def _fresh(camera: Camera | None) -> Camera:
    """A copy of the camera (each problem attaches its own to its centreline)."""
    if camera is None:
        return Camera("none")
    return Camera(camera.mode, camera.focal_px, camera.fixed)


def fit(
    centreline: Centreline,
    tau: float | None = None,
    *,
    delta0: float | None = None,
    overhang0: float | None = None,
    guess: LoopSolution | None = None,
    restarts: bool = True,
    bandwidth: float = 0.25,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    camera: str | Camera = "general",
    focal_px: float | None = None,
    max_solves: int = MAX_SOLVES,
    time_limit: float | None = None,
    started: float | None = None,
) -> Fit:
    """Fit the model loop to a photograph's centreline (see the module notes).

    Parameters
    ----------
    centreline : Centreline
        The photograph's centreline (:func:`~atl_ocp.images.reading.extract_centreline`).
    tau : float, optional
        Thickness t/L held fixed; fitted when omitted, starting from
        ``thickness_px`` over the length.
    delta0 : float, optional
        Starting overlap; default the centreline's ``delta_estimate``.
    overhang0 : float, optional
        Starting overhang (units of L); default from the tail's extent.
    guess : LoopSolution, optional
        A loop to warm-start the first solve from (e.g. the previous frame's).
    restarts : bool
        Look for a second minimum from other starting overlaps (the verdict
        is then ``"poor"`` if one also fits within the threshold).
    bandwidth : float
        Bandwidth of the Newey-West estimate of the residuals' covariance, as
        a fraction of each block's points.
    mesh, tolerance : optional
        Of the solves (defaults of :func:`~atl_ocp.solving.loop.solve.solve_loop`).
    camera : {"none", "general", "focal"}
        How the table is seen (:class:`~atl_ocp.images.residuals.Camera`):
        square on; through any homography near the identity (four more
        parameters); or a pinhole camera of focal length ``focal_px`` whose
        principal point is the photograph's centre, tilted by two angles.
        The camera's parameters are fitted with the rest, so what the
        photograph cannot tell from delta widens delta's standard error.
        Or a :class:`~atl_ocp.images.residuals.Camera` itself, e.g. a
        ``"fixed"`` one from four known points
        (:func:`~atl_ocp.images.calibration.camera_from_points`).
    focal_px : float, optional
        The focal length in pixels, for ``camera="focal"``.
    max_solves : int
        Most loops solved (:data:`~atl_ocp.images.residuals.MAX_SOLVES`); a fit
        that needs more is ``"poor"``, "not fitted within the budget".
    time_limit : float, optional
        Wall-clock seconds the fit may take, from ``started`` (none by
        default; ``atl image`` gives 30 s from the start of the reading): no
        loop is solved after it, and the fit is ``"poor"`` with the time spent
        and the solves as the reason. Checked before each solve, so a fit ends
        within one solve (tens of milliseconds) of the limit.
    started : float, optional
        ``time.monotonic()`` at which the time limit began (default: the call).

    Returns
    -------
    Fit

    Raises
    ------
    ValueError
        If ``tau`` is outside [0, 0.2].
    SolveError
        If a model loop cannot be solved.
    """
    if tau is not None and not (math.isfinite(tau) and 0.0 <= tau <= TAU_MAX):
        raise ValueError(f"tau must be in [0, {TAU_MAX}], got {tau!r}")
    cl = centreline
    cam = camera if isinstance(camera, Camera) else Camera(camera, focal_px)
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit >= 0):
        raise ValueError(f"time_limit must be a number of seconds >= 0, got {time_limit!r}")
    loops = _Loops(mesh, tolerance, guess, max_solves, time_limit, started)
    mesh_used = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    t_px = _strip_px(cl)
    threshold_px = min(DISTANCE_THRESHOLD * t_px, DISTANCE_THRESHOLD_PX * pixel_unit(cl))
    reason = ""
    if not np.any(cl.layers == 2):
        reason = "no double layer (overlap) found on the photograph: a loop of this model always shows its overlap"
    elif cl.delta_estimate >= 0.45 or np.count_nonzero((cl.layers == 1) & _fit_mask(cl)) < 0.1 * cl.s.size:
        reason = (f"the double layer covers {cl.overlap_fraction:.0%} of the ring: more than the overlap of a loop "
                  "of this model can (delta < 1/2)")
    elif tau is None and not getattr(cl, "width_resolved", True) and cl.width_reason:
        reason = cl.width_reason
    if not reason:
        try:
            return _fit(cl, tau, delta0, overhang0, restarts, bandwidth, mesh_used, tol, cam, loops, t_px,
                        threshold_px, focal_px)
        except SolveBudget as exc:
            reason = (f"{exc}: not fitted within the time limit (a longer --time-limit, or the photograph is not "
                      "a loop of this model)" if exc.timed_out else
                      f"{exc}: the photograph is not fitted by a loop of this model within the budget "
                      f"(the model cannot explain it)")
    if reason:
        return Fit(delta=math.nan, delta_std=math.nan, tau=math.nan if tau is None else float(tau), tau_std=math.nan,
                   overhang=math.nan, overhang_std=math.nan, tau_fixed=tau is not None, has_overhang=False,
                   scale=math.nan, L_px=math.nan, angle=math.nan, reflected=False, shift=np.full(2, np.nan),
                   verdict="poor", reason=reason, mesh=mesh_used, tolerance=tol, evaluations=loops.solves,
                   camera=cam.mode, focal_px=focal_px)


def _fit(cl, tau, delta0, overhang0, restarts, bandwidth, mesh_used, tol, cam, loops, t_px, threshold_px,
         focal_px) -> Fit:
    """The fit proper (see :func:`fit`)."""
    prob, p, info = _start(cl, loops, tau, delta0, overhang0, camera=cam)
    mirrored = False
    # The reader may have taken the overlap's ends the wrong way round (then compare pairs the curves
    # from the wrong end, in the wrong sense): if the fit is poor, start from an alignment that does
    # not use the photograph's s, then from the mirror image; keep the best.
    for mirror, ordered in ((False, False), (True, True), (True, False)):
        if _rms(prob, p) <= threshold_px:
            break
        trial = _start(_mirror(cl) if mirror else cl, loops, tau, delta0, overhang0, ordered, passes=1, camera=cam)
        if _rms(trial[0], trial[1]) < _rms(prob, p):
            prob, mirrored = trial[0], mirror
            p, info = _local_fit(prob, trial[1])  # the weighted pass from there
    second = None
    if restarts:
        best_cost = float(np.sum(prob.residual(p) ** 2))
        chi2_limit = float(chi2.ppf(SECOND_MINIMUM_LEVEL, p.size))
        found = []
        for dd in (-0.08, 0.08):
            delta_s = prob.unpack(p)[0] + dd
            _, tau_s, ell_s, c_s, a_s, t_s = prob.unpack(p)
            if not (DELTA_MIN + 0.005 < delta_s < 0.95 * max_overlap(tau_s)):
                continue
            # the other start with the camera held where the best fit put it (cheaper; the minimum it
            # finds is then taken up with the camera free, below, only if it is clearly better)
            held = Camera("fixed", fixed=prob.camera.map(prob.camera_params(p)))
            trial = _Problem(prob.cl, loops, prob.tau_fixed, prob.reflected, held)
            trial.weights = dict(prob.weights)
            try:
                q, _ = _solve(trial, trial.pack(delta_s, tau_s, ell_s, c_s, a_s, t_s))
                q = np.r_[q, prob.camera_params(p)]
            except SolveError:
                continue
            found.append((float(np.sum(trial.residual(q) ** 2)), q))
        for cost_q, q in found:
            if cost_q < best_cost - chi2_limit and abs(prob.unpack(q)[0] - prob.unpack(p)[0]) > DISTINCT_DELTA:
                p, info = _local_fit(prob, q)  # a clearly better minimum: take it (noise re-measured)
                best_cost = float(np.sum(prob.residual(p) ** 2))
        others = [(cq, q) for cq, q in found if abs(prob.unpack(q)[0] - prob.unpack(p)[0]) > DISTINCT_DELTA]
    J = _jacobian(prob, p)
    r = prob.residual(p)
    cov = _covariance(prob, J, r, bandwidth)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    names = prob.names()
    sd = dict(zip(names, std))
    delta_f, tau_f, ell_f, c_f, ang_f, sh_f = prob.unpack(p)
    reflected = prob.reflected
    if mirrored:  # back to the photograph: x = F (c Q_m m + t_m), F = diag(-1, 1)
        F = np.diag([-1.0, 1.0])
        reflected = not reflected
        R = F @ _rotation(ang_f, prob.reflected) @ np.diag([1.0, -1.0 if reflected else 1.0])
        ang_f, sh_f = math.atan2(R[1, 0], R[0, 0]), F @ np.asarray(sh_f)
    camera_values = {}
    flip = {"tilt_x", "e2", "g1"} if mirrored else set()
    for name, v in zip(prob.camera.names, prob.camera_params(p)):
        camera_values[name] = ((-1.0 if name in flip else 1.0) * float(v), float(sd[name]))
    blocks = prob.blocks(p)
    dist_px = float(np.sqrt(np.mean(blocks["midline"] ** 2)))
    L_px = c_f * cl.length_px
    verdict, reason = "good", ""
    lo, hi = prob.bounds(0.0)
    for j, name in enumerate(names[: prob.physical]):
        span = hi[j] - lo[j]
        at_lo = p[j] - lo[j] < 1e-4 * span
        if at_lo and name == "overhang":
            continue  # a tail shorter than its root's hidden part: no bound of the model
        if at_lo or hi[j] - p[j] < 1e-4 * span:
            verdict, reason = "poor", f"{name} at the bound {lo[j] if at_lo else hi[j]:.4g} of its range"
    for name in names[: prob.physical]:
        if not (math.isfinite(sd[name]) and sd[name] > 0):
            verdict, reason = "poor", f"the photograph does not determine {name} (its standard error is {sd[name]:.3g})"
    mid = blocks["midline"]
    from scipy import ndimage

    window = min(max(3, int(cl.smooth_window), mid.size // 40), mid.size)
    structure_px = float(np.sqrt(np.mean(ndimage.uniform_filter1d(mid, window, mode="wrap") ** 2)))
    structure_max = STRUCTURE_PX * pixel_unit(cl)
    if structure_px > structure_max:
        verdict, reason = "poor", (f"the photograph's midline departs from the best model loop by {structure_px:.2f} px "
                                   f"rms over runs of {window} points (more than {structure_max:.2g} px): a misfit the "
                                   "model does not explain")
    if dist_px > threshold_px:
        verdict, reason = "poor", (f"the photograph's midline is {dist_px:.2f} px rms from the best model loop, more than "
                                   f"the threshold {threshold_px:.2f} px: not a loop of this model")
    if restarts:
        best_cost = float(r @ r)
        for cq, q in others:
            dq = prob.unpack(q)[0]
            dpx = float(np.sqrt(np.mean(prob.blocks(q)["midline"] ** 2)))
            if cq - best_cost <= chi2_limit and dpx <= threshold_px and abs(dq - delta_f) > 5 * sd["delta"]:
                second = (dq, prob.unpack(q)[1], prob.unpack(q)[2], dpx / L_px)
                if verdict == "good":
                    verdict, reason = "poor", (f"a second minimum at delta = {dq:.4f} fits as well "
                                               f"(cost {cq:.1f} against {best_cost:.1f}, {dpx:.2f} px rms): the photograph does not decide delta")
    below = math.nan
    if not prob.has_tail:
        from atl_ocp.images.residuals import shortest_overhang, tail_limit_px

        below = shortest_overhang(loops(delta_f, tau_f), L_px, tail_limit_px(cl), prob.side_px, cl.thickness_px)
    return Fit(
        overhang_below=below,
        delta=delta_f, delta_std=float(sd["delta"]), tau=tau_f, tau_std=float(sd.get("tau", 0.0)),
        overhang=ell_f, overhang_std=float(sd.get("overhang", 0.0)), tau_fixed=tau is not None,
        has_overhang=prob.has_tail, scale=c_f, L_px=L_px, angle=ang_f, reflected=reflected,
        shift=np.asarray(sh_f, float).copy(), distance=dist_px / L_px, distance_px=dist_px,
        threshold=threshold_px / L_px, cost=float(r @ r), noise_px=info["noise"], correlation=info["correlation"],
        points={k: int(v.size) for k, v in blocks.items()}, verdict=verdict, reason=reason, second=second,
        evaluations=loops.solves, solution=loops(delta_f, tau_f), parameters=tuple(names), covariance=cov,
        mesh=mesh_used, tolerance=tol, camera=cam.mode, camera_values=camera_values, focal_px=focal_px,
    )
