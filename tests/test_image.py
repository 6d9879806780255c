"""Image analysis (paper Appendix A) on synthetic photographs with a known answer.

Every tolerance below is derived in the test from quantities it measures or
knows (the pixel size, the smoothing windows, the traced boundaries' error
against the drawn ones, the model's curvature), then asserted; the headline
fractions (0.1 of the thickness for the centreline, 3 % of the largest
curvature of B) are asserted to hold for that derived bound too.

Two facts about the smoothing used in the bounds:

* A closed curve smoothed by a moving average of W points of arc length
  keeps its shape up to ``W^2 / 24`` times its second derivative: a circle of
  curvature k shrinks by ``W^2 k / 24`` and its curvature grows by
  ``W^2 k^3 / 24``; a curvature profile averaged over Wk changes by at most
  ``Wk^2 max|k''| / 24``.
* A normal perturbation ``e`` of a curve changes its curvature by
  ``e'' + k^2 e``. A moving average of W multiplies a wave of wavenumber q by
  ``|sin(qW/2)/(qW/2)| <= min(1, 2/(qW))``, so after the two moving averages
  (positions over W, curvature over Wk) the gain from ``e`` to the curvature
  is ``q^2 min(1, 2/(qW)) min(1, 2/(q Wk)) <= 4 / (W Wk)`` for every q. By
  Parseval the RMS curvature error is at most ``4 e_rms / (W Wk) + k^2 e_rms``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from atl_ocp import solve_loop
from atl_ocp.images.reading import (
    ImageError,
    _nearest_on_polyline,
    compare,
    discrete_curvature,
    extract_centreline,
    moving_average,
    visible_midline,
)
from atl_ocp.images.render import drawn_solution, render_bands, render_loop
from atl_ocp.images.ring import render_ring


# ---------------------------------------------------------------------------
# Appendix A formulas


def test_curvature_of_a_regular_polygon_is_exact():
    # chords of a regular N-gon inscribed in a circle of radius R: |c_{i+1} - c_i| = 2 sin(pi/N),
    # |x_{i+1} - x_i| = 2 R sin(pi/N), so Appendix A's curvature is exactly 1/R
    R, N = 3.7, 50
    phi = np.linspace(0, 2 * np.pi, N, endpoint=False)
    pts = np.column_stack([1.0 + R * np.cos(phi), -2.0 + R * np.sin(phi)])
    tangent, kappa = discrete_curvature(pts)
    np.testing.assert_allclose(kappa, 1 / R, rtol=1e-12)
    # counter-clockwise is positive; the reversed curve turns the other way
    _, k_rev = discrete_curvature(pts[::-1])
    np.testing.assert_allclose(k_rev, -1 / R, rtol=1e-12)
    # the tangent at x_i is the mean of the chord unit vectors meeting there
    c = np.diff(np.vstack([pts, pts[:1]]), axis=0)
    c /= np.hypot(*c.T)[:, None]
    np.testing.assert_allclose(tangent[1], 0.5 * (c[0] + c[1]), atol=1e-15)
    # smoothing a constant changes nothing; an open arc gives the same interior values
    _, k_smooth = discrete_curvature(pts, window=7)
    np.testing.assert_allclose(k_smooth, 1 / R, rtol=1e-12)
    _, k_open = discrete_curvature(pts[:20], closed=False)
    np.testing.assert_allclose(k_open, 1 / R, rtol=1e-12)


def test_moving_average_and_bad_arguments():
    v = np.arange(10.0)
    np.testing.assert_allclose(moving_average(v, 3)[1:-1], v[1:-1])
    assert moving_average(v, 3)[0] == pytest.approx((9 + 0 + 1) / 3)  # wraps on a closed curve
    with pytest.raises(ValueError, match="window"):
        moving_average(v, 0)
    with pytest.raises(ValueError, match="repeated"):
        discrete_curvature(np.array([[0, 0], [1, 0], [1, 0], [0, 1.0]]))


# ---------------------------------------------------------------------------
# a circle of known radius


def _radial_errors(points, centre, radius):
    return np.hypot(*(points - centre).T) - radius


def _paired_rms(e_out: np.ndarray, t: float, spacing: float = 0.25) -> float:
    """RMS bound on the normal error of the outer point paired with an inner one.

    The nearest outer point lies within a tangential offset ``a`` of the
    normal foot only if its own error exceeds the foot's by ``a^2 / (2 t)``,
    so ``a <= sqrt(4 t max|e|)``: the paired error is at most the largest
    ``|e|`` within ``a`` of the foot (``e_out`` ordered along the contour at
    ``spacing`` pixels).
    """
    from scipy.ndimage import maximum_filter1d

    a = np.sqrt(4 * t * np.abs(e_out).max())
    local = maximum_filter1d(np.abs(e_out), size=2 * int(np.ceil(a / spacing)) + 1, mode="wrap")
    return float(np.sqrt(np.mean(local**2)))


@pytest.mark.parametrize(
    "radius, thickness, photo, windows",
    [
        (150.0, 12.0, {}, {}),
        # noise 0.05 of a contrast of 0.6: edges wander by ~0.15 px rms; windows of 5 % and 10 % of the
        # circumference keep the Parseval bound below 10 % (the default windows would give ~30 %)
        (100.0, 10.0, {"noise": 0.05, "blur": 1.0, "seed": 4}, {"smooth_window": 31, "curvature_window": 61}),
    ],
)
def test_ring_of_known_radius(radius, thickness, photo, windows):
    centre = np.array([radius + thickness + 20.37, radius + thickness + 23.81])  # off the pixel grid
    side = int(2 * (radius + thickness) + 50)
    r = render_ring(radius, thickness, shape=(side, side), centre=tuple(centre), **photo)
    c = extract_centreline(r.image, **windows)
    W, Wk = c.smooth_window * c.step, c.curvature_window * c.step  # windows in pixels

    # measured error of the traced boundaries against the drawn circles (px)
    e_in = _radial_errors(c.inner_px, centre, radius - thickness / 2)
    e_out = _radial_errors(c.outer_px, centre, radius + thickness / 2)
    e_max = 0.5 * (np.abs(e_in).max() + np.abs(e_out).max())
    e_rms = 0.5 * (np.sqrt(np.mean(e_in**2)) + _paired_rms(e_out, thickness))
    print(f"edge errors: inner rms {np.sqrt(np.mean(e_in**2)):.3f} max {np.abs(e_in).max():.3f}, outer max "
          f"{np.abs(e_out).max():.3f} paired rms {_paired_rms(e_out, thickness):.3f} px; W={W:g} Wk={Wk:g}")

    # centreline: within the boundaries' error plus the moving average's shrinkage
    e_mid = _radial_errors(c.points_px, centre, radius)
    bound = e_max + W**2 / (24 * radius)
    assert np.abs(e_mid).max() <= bound
    assert bound <= 0.1 * thickness

    # length 2 pi R, up to the same radial error
    assert abs(c.length_px / (2 * np.pi * radius) - 1) <= bound / radius

    # curvature 1/R pointwise (px^-1): Parseval bound on the RMS, plus shrinkage and radius error
    k = c.curvature / c.length_px
    k_bound = 4 * e_rms / (W * Wk) + e_rms / radius**2 + W**2 / (24 * radius**3) + bound / radius**2
    print(f"curvature rms error {np.sqrt(np.mean((k - 1 / radius) ** 2)) * radius:.4f}/R, bound {k_bound * radius:.4f}/R")
    assert np.sqrt(np.mean((k - 1 / radius) ** 2)) <= k_bound
    assert k_bound <= 0.1 / radius
    assert c.overlap_fraction == 0.0 and np.all(c.layers == 1)
    assert c.thickness_px == pytest.approx(thickness, abs=2 * e_max)


# ---------------------------------------------------------------------------
# rendered loops


@pytest.fixture(scope="module")
def solutions():
    return {key: solve_loop(*key) for key in [(0.2, 0.03), (0.1, 0.02), (0.3, 0.01), (0.06, 0.015)]}


# Noisy photographs: edges wander by 0.07-0.2 px rms, and the Parseval bound 4 e_rms / (W Wk)
# needs W Wk of a few thousand px^2 to stay within a few per cent of u_B; the noisy cases use
# windows of about 3 % and 7 % of the ~1000-px centreline (31 and 71 points), the clean one the
# defaults.
NOISY = {"smooth_window": 31, "curvature_window": 71}
LOOPS = [
    # (delta, tau), px per L, render options, extraction windows
    pytest.param((0.2, 0.03), 1000.0, {}, {}, id="clean"),
    pytest.param((0.1, 0.02), 1000.0, {"overhang": 0.08, "rotation": 37.0, "mirror": True, "noise": 0.05,
                                       "blur": 1.0, "texture": 0.03, "position": (0.3, 0.7), "shape": (480, 520)},
                 NOISY, id="overhang-mirror-noise-texture"),
    pytest.param((0.3, 0.01), 1400.0, {"rotation": 200.0, "mirror": True, "noise": 0.04, "blur": 1.0, "colour": True,
                                       "foreground": 0.85, "background": 0.25}, NOISY, id="thin-colour-light-on-dark"),
    pytest.param((0.06, 0.015), 1000.0, {"overhang": 0.04, "rotation": -75.0, "noise": 0.03, "blur": 0.7},
                 NOISY, id="small-overlap-overhang"),
]


def _truth(sol, r: "object", t_px: float):
    """The drawn faces and midline in pixels, per region, with model arc length."""
    A, B, tau = sol.A, sol.B, sol.tau
    def px(x, y):
        return r.to_pixels(np.column_stack([x, y]))
    cA, sA = np.cos(A.theta), -np.sin(A.theta)
    cB, sB = np.cos(B.theta), -np.sin(B.theta)
    overlap = dict(
        inner=px(A.x + tau / 2 * cA, A.y + tau / 2 * sA),          # inner face of A
        outer=px(A.x - 1.5 * tau * cA, A.y - 1.5 * tau * sA),      # outer face of C
        mid=px(A.x - tau / 2 * cA, A.y - tau / 2 * sA), s=A.s)     # the A/C interface
    single = dict(inner=px(B.x + tau / 2 * cB, B.y + tau / 2 * sB),
                  outer=px(B.x - tau / 2 * cB, B.y - tau / 2 * sB), mid=px(B.x, B.y), s=B.s)
    return overlap, single


def _wedge_length(sol, overhang: float, px_per_L: float, gap_px: float = 2.0) -> float:
    """Arc length beyond s1 over which the overhang D lies within gap_px of B (unresolved)."""
    if overhang <= 0:
        return 0.0
    tau, C, B = sol.tau, sol.C, sol.B
    th = C.theta[-1]
    e = np.array([np.sin(th), np.cos(th)])
    q0 = np.array([C.x[-1], C.y[-1]]) + tau / 2 * np.array([np.cos(th), -np.sin(th)])
    b = np.column_stack([B.x - tau / 2 * np.cos(B.theta), B.y + tau / 2 * np.sin(B.theta)])
    rel = b - q0
    along = rel @ e
    gap = np.abs(rel[:, 0] * e[1] - rel[:, 1] * e[0])
    closed = (gap < gap_px / px_per_L) & (along <= overhang)
    last = np.flatnonzero(~closed)
    end = B.s[last[0]] if last.size else B.s[-1]
    return float(end - sol.s1)


def _signed(points, face, mid):
    """Signed normal error of traced points from a drawn face (towards the other face positive)."""
    d, i, f = _nearest_on_polyline(points, face, closed=False)
    j = np.clip(i + (f > 0.5), 0, face.shape[0] - 1)
    q = face[i] + f[:, None] * (face[np.minimum(i + 1, face.shape[0] - 1)] - face[i])
    n = mid[j] - face[j]
    n /= np.hypot(*n.T)[:, None]
    return np.sum((points - q) * n, axis=1), d, j


@pytest.mark.parametrize("key, px_per_L, photo, windows", LOOPS)
def test_rendered_loop(solutions, key, px_per_L, photo, windows):
    sol = solutions[key]
    r = render_loop(sol, px_per_L=px_per_L, **photo)
    c = extract_centreline(r.image, **windows)
    _check_loop(sol, r, c, px_per_L, photo)


def _check_loop(sol, r, c, px_per_L, photo, common_offset=False):
    """The checks of :func:`test_rendered_loop` on an extracted centreline ``c`` of rendering ``r``.

    ``common_offset``: the traced faces may both be offset outwards by one common
    distance ``d`` (the edge route traces the outer flanks of the edge lines). A
    midpoint moves by half the difference of its two faces' signed errors, so ``d``
    cancels in it: ``d`` is measured (``-(median e_in + median e_out) / 2`` on B),
    removed from both errors before they enter the bounds, and the thickness is
    expected to be ``t + 2 d``. Without it (``d = 0``) every check is the original.
    """
    t = r.thickness_px
    W, Wk = c.smooth_window * c.step, c.curvature_window * c.step
    L = px_per_L
    overhang = photo.get("overhang", 0.0)
    wedge = _wedge_length(sol, overhang, L)

    # Zones that are away from the ends of the overlap. At s = 0 / s2 the midline steps by
    # t/2 within one thickness; at s1 the image sees a double band until C ends (no overhang:
    # the thickness falls from 2t to t over ~1.1 t before C's end) or until the overhang D
    # lifts more than 2 px off B (the wedge). Add half the centreline window.
    m0 = (2 * t + W / 2) / L
    m1 = m0 + wedge
    ov, sg = _truth(sol, r, t)

    # boundary errors measured on the interior of B (px)
    keepB = lambda s: (s > sol.s1 + m1) & (s < sol.s2 - m0)  # noqa: E731
    e_in, d_in, j_in = _signed(c.inner_px, sg["inner"], sg["mid"])
    e_out, d_out, j_out = _signed(c.outer_px, sg["outer"], sg["mid"])
    near_in = keepB(sg["s"][j_in]) & (d_in < t / 2)
    near_out = keepB(sg["s"][j_out]) & (d_out < t / 2)
    e_in, e_out = e_in[near_in], e_out[near_out]
    assert e_in.size > 100 and e_out.size > 100
    d_off = -0.5 * (np.median(e_in) + np.median(e_out)) if common_offset else 0.0
    if common_offset:
        print(f"common outward offset of the traced faces: {d_off:.3f} px = {d_off / t:.4f} t")
    e_in, e_out = e_in + d_off, e_out + d_off
    e_out_all = _signed(c.outer_px, sg["outer"], sg["mid"])[0] + d_off

    # thickness, layers, orientation, start
    assert c.thickness_px == pytest.approx(t + 2 * d_off, abs=np.abs(e_in).max() + np.abs(e_out).max())
    assert c.orientation == ("counterclockwise" if photo.get("mirror") else "clockwise")
    start_true = r.midline_px[0]  # interface at the inner free end, s = 0
    assert np.hypot(*(c.points_px[0] - start_true)) <= t  # the step there is one thickness wide
    overlap_true_px = sol.delta * L  # the interface's length
    overlap_px = c.overlap_fraction * c.length_px
    assert abs(overlap_px - overlap_true_px) <= 1.2 * t + wedge * L + 2 * c.step
    assert np.all(c.layers[: int(0.5 * overlap_true_px / c.step)] == 2)

    # centreline against the true midline (interface on the overlap, B's centreline elsewhere)
    kmax_px = max(np.abs(sol.B.u).max(), np.abs(sol.A.u).max()) / L
    bound = 0.5 * (np.abs(e_in).max() + np.abs(e_out).max()) + W**2 * kmax_px / 24
    assert bound <= 0.1 * t
    for zone, keep in ((sg, keepB), (ov, lambda s: (s > m0) & (s < sol.s1 - m1))):
        d, i, _ = _nearest_on_polyline(c.points_px, zone["mid"], closed=False)
        sel = keep(zone["s"][i]) & (d < t)
        if zone is sg:
            assert sel.sum() * c.step > 0.3 * (sol.s2 - sol.s1) * L
        assert np.all(d[sel] <= bound), (zone is sg, d[sel].max() / t, bound / t)
        if sel.any():  # (the overlap may be too short to have an interior)
            print(f"centreline on {'B' if zone is sg else 'the overlap'}: max distance {d[sel].max() / t:.4f} t, "
                  f"bound {bound / t:.4f} t (t = {t:g} px)")
    # everywhere, including the steps: within half a thickness (the step) plus the same bound,
    # except where the overhang hides B (there the image shows D lying on B as a double band).
    # Before the end of C the nearest outer point is C's end corner (or the wedge's tip) once it
    # is nearer than C's outer face, i.e. from sqrt(3) t before it: the midpoint is then half
    # that tangential offset off the curve, which bends away by (sqrt(3) t / 2)^2 k / 2.
    d_all, i_all, _ = _nearest_on_polyline(c.points_px, r.midline_px)
    vm = visible_midline(drawn_solution(sol, px_per_L))  # the midline the render drew, point for point
    assert len(vm.x) == len(r.midline_px)
    hidden = (vm.region[i_all] == "B") & (vm.s_model[i_all] < sol.s1 + wedge + m0)
    corner = 0.375 * t**2 * kmax_px
    assert np.all(d_all[~hidden] <= 0.5 * t + bound + corner + W**2 * kmax_px / 24)

    # comparison with the model: alignment and curvature of B
    cmp = compare(c, sol)
    assert cmp.reflected == bool(photo.get("mirror", False))
    # The scale: 1 L is px_per_L pixels, i.e. px_per_L / length_px measured lengths; the fit
    # leaves out the points near the changes of layers, so what is left is matched to within
    # the radial error `bound` over the mean radius R (in scale and, in radians, in angle),
    # apart from the hidden wedge's share of points near s1, off by up to t/2.
    scale_err = abs(cmp.scale * c.length_px / L - 1)
    R_mean = c.length_px / (2 * np.pi)
    hidden_share = wedge * L / c.length_px
    tilt_bound = (bound + hidden_share * t / 2) / R_mean
    print(f"scale error {scale_err:.4f}, bound {tilt_bound:.4f}")
    assert scale_err <= tilt_bound
    # the least-squares fit is at least as close as the true placement
    fitted = cmp.fitted
    assert fitted.mean() > 1 / 3  # compare() fits to all points otherwise
    truth_rms = np.sqrt(np.mean(d_all[fitted] ** 2)) / L
    assert np.sqrt(np.mean(cmp.point_distance[fitted] ** 2)) <= truth_rms * 1.001 + 1e-12
    assert cmp.distance == pytest.approx(np.sqrt(np.mean(cmp.point_distance**2)))
    # the renderer maps model (x, y) by R(rotation) (times diag(-1, 1) when mirrored)
    rot = cmp.rotation @ np.diag([-1.0, 1.0]) if cmp.reflected else cmp.rotation
    angle = np.degrees(np.arctan2(rot[1, 0], rot[0, 0]))
    diff = (angle - photo.get("rotation", 0.0) + 180) % 360 - 180
    print(f"rotation error {diff:.3f} deg, bound {np.degrees(tilt_bound):.3f}")
    assert abs(np.radians(diff)) <= tilt_bound

    # curvature of B (1/L) away from s1, s2: Parseval noise bound + smoothing biases + scale error
    uB, sB = sol.B.u, sol.B.s
    upp = np.abs(np.gradient(np.gradient(uB, sB), sB))
    interior = (sB > sol.s1 + m1) & (sB < sol.s2 - m0)
    e_rms = 0.5 * (np.sqrt(np.mean(e_in**2)) + _paired_rms(e_out_all[near_out], t))
    WL, WkL = W / L, Wk / L
    k_bound = (4 * e_rms / (W * Wk) * L + uB.max() ** 2 * e_rms / L
               + WL**2 / 24 * (upp[interior].max() + uB.max() ** 3) + WkL**2 / 24 * upp[interior].max()
               + scale_err * uB.max())
    assert np.isfinite(cmp.curvature_error_B)
    print(f"curvature of B: rms error {cmp.curvature_error_B:.4f}, bound {k_bound:.4f}, max u_B {uB.max():.3f}; "
          f"e_rms {e_rms:.3f} px, W {W:g}, Wk {Wk:g}")
    assert cmp.curvature_error_B <= k_bound, (cmp.curvature_error_B, k_bound)
    assert k_bound <= 0.05 * uB.max()


def test_zero_thickness_solution_drawn_with_a_thickness():
    sol = solve_loop(0.15, 0.0)
    with pytest.raises(ValueError, match="thickness"):
        render_loop(sol)
    r = render_loop(sol, thickness=0.015)
    c = extract_centreline(r.image)
    # tau = 0: C coincides with A, so the photograph shows one layer all round
    assert c.overlap_fraction == 0.0
    cmp = compare(c, sol)
    assert cmp.distance < 0.1 * 0.015


# ---------------------------------------------------------------------------
# bad images


def _blank(shape=(200, 200), value=0.8):
    return np.full(shape, value)


def _ring_image(centre, radius=40.0, t=8.0, shape=(200, 300)):
    phi = np.linspace(0, 2 * np.pi, 512, endpoint=False)
    cx, cy = centre
    inner = np.column_stack([cx + (radius - t / 2) * np.cos(phi), cy + (radius - t / 2) * np.sin(phi)])
    outer = np.column_stack([cx + (radius + t / 2) * np.cos(phi), cy + (radius + t / 2) * np.sin(phi)])
    return [np.array([inner[i - 1], inner[i], outer[i], outer[i - 1]]) for i in range(phi.size)]


def test_bad_images_are_refused(tmp_path):
    with pytest.raises(ImageError, match="no such file"):
        extract_centreline(tmp_path / "missing.png")
    junk = tmp_path / "junk.png"
    junk.write_text("this is not an image\n")
    with pytest.raises(ImageError, match="not a readable PNG, JPEG or TIFF"):
        extract_centreline(junk)
    with pytest.raises(ImageError, match="uniform"):
        extract_centreline(_blank())
    rng = np.random.default_rng(1)
    with pytest.raises(ImageError, match="nothing stands out"):
        extract_centreline(0.5 + 0.1 * rng.standard_normal((200, 200)))
    phi = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    disc = np.column_stack([100 + 40 * np.cos(phi), 100 + 40 * np.sin(phi)])
    with pytest.raises(ImageError, match="no hole"):
        extract_centreline(render_bands([disc], (200, 200)))
    two = _ring_image((80, 100)) + _ring_image((220, 100))
    with pytest.raises(ImageError, match="2 separate objects"):
        extract_centreline(render_bands(two, (200, 300)))
    with pytest.raises(ImageError, match="touches the edge"):
        extract_centreline(render_bands(_ring_image((30, 100)), (200, 300)))
    with pytest.raises(ImageError, match="shape"):
        extract_centreline(np.zeros((50, 50, 7)))
    with pytest.raises(ImageError, match="non-finite"):
        extract_centreline(np.full((50, 50), np.nan))
    figure8 = _ring_image((100, 100)) + _ring_image((172, 100))  # two rings touching: one object, two holes
    with pytest.raises(ImageError, match="several holes"):
        extract_centreline(render_bands(figure8, (200, 300)))


# ---------------------------------------------------------------------------
# command line


def _save(path, image):
    from skimage import io as skio

    skio.imsave(str(path), (np.clip(image, 0, 1) * 255).astype(np.uint8), check_contrast=False)


def test_cli_image(tmp_path, solutions, capsys):
    from atl_ocp.cli import main

    sol = solutions[(0.2, 0.03)]
    r = render_loop(sol, px_per_L=800, overhang=0.05, rotation=25, noise=0.03, blur=0.8)
    photo = tmp_path / "loop.jpg"
    _save(photo, r.image)
    csv, fig = tmp_path / "centreline.csv", tmp_path / "figure.png"
    assert main(["image", str(photo), "--delta", "0.2", "--tau", "0.03", "--out", str(csv),
                 "--plot", str(fig), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"length_px", "overlap_fraction", "curvature_mean", "distance"} <= out.keys()
    assert out["distance"] < 0.2 * sol.tau
    lines = csv.read_text().splitlines()
    assert lines[0] == "s,x,y,curvature"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert rows.shape[1] == 4 and np.all(np.diff(rows[:, 0]) > 0) and rows[0, 0] == 0 and rows[-1, 0] < 1
    # x, y in units of the measured length, which is the closed centreline's summed chords: the chords of
    # the CSV points, closing one included, sum to 1 by construction. Measured 1 + 6e-10 over 653 points
    # (the CSV's 8 decimals, 5e-9 per coordinate, partly cancelling); tolerance 1e-6.
    closed = np.vstack([rows[:, 1:3], rows[:1, 1:3]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    assert seg.sum() == pytest.approx(1.0, rel=1e-6)
    # s is the normalised summed-chord arc length of the same points: measured to 1.5e-8 (rounding of
    # x, y accumulated along the sum); tolerance 2e-7
    np.testing.assert_allclose(rows[1:, 0], np.cumsum(seg[:-1]), rtol=0, atol=2e-7)
    assert fig.stat().st_size > 10_000

    # the printed numbers are finite and those of the CSV written
    assert all(np.isfinite(out[k]) for k in ("length_px", "overlap_fraction", "curvature_mean", "distance"))
    # curvature_mean is the mean of the curvature column, printed to 8 significant digits (rounding
    # <= 5e-9 of each value): measured 4e-10; tolerance 5e-8
    assert out["curvature_mean"] == pytest.approx(rows[:, 3].mean(), rel=5e-8)
    # distance: rms distance (units of L) of the CSV's points from the aligned model midline, recomputed
    # here point-to-segment from the model polyline compare() aligned (scale = measured lengths per L)
    cmp = compare(extract_centreline(photo), sol)
    assert cmp.distance == out["distance"] and cmp.scale == pytest.approx(out["comparison"]["scale"], rel=1e-15)
    m = np.column_stack([cmp.model_x, cmp.model_y])
    a, ab = m, np.roll(m, -1, axis=0) - m
    p = rows[:, None, 1:3]
    f = np.clip(np.sum((p - a) * ab, axis=2) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    d = np.min(np.linalg.norm(p - (a + f[..., None] * ab), axis=2), axis=1) / cmp.scale
    # measured agreement 4.7e-8 (rms) and 2.3e-8 (max) relative: the CSV's rounding of x, y (5e-9)
    # against distances of ~1.8e-3 L; tolerance 1e-6
    assert np.sqrt(np.mean(d**2)) == pytest.approx(out["distance"], rel=1e-6)
    assert d.max() == pytest.approx(out["comparison"]["distance_max"], rel=1e-6)

    # without the model: no distance; a readable summary without --json
    png = tmp_path / "loop.png"
    _save(png, r.image)
    assert main(["image", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "distance" not in out and out["overlap_fraction"] > 0
    assert main(["image", str(png)]) == 0
    assert "length" in capsys.readouterr().out


@pytest.mark.parametrize("content, message", [
    (None, "no such file"),
    ("text", "not a readable PNG"),
    ("blank", "no loop"),
    ("two", "separate objects"),
])
def test_cli_image_bad_input(tmp_path, capsys, content, message):
    from atl_ocp.cli import main

    path = tmp_path / "photo.png"
    if content == "text":
        path.write_text("hello")
    elif content == "blank":
        _save(path, _blank())
    elif content == "two":
        _save(path, render_bands(_ring_image((80, 100)) + _ring_image((220, 100)), (200, 300)))
    assert main(["image", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err


def test_cli_image_tau_without_delta(tmp_path, capsys):
    from atl_ocp.cli import main

    path = tmp_path / "photo.png"
    _save(path, _blank())
    assert main(["image", str(path), "--tau", "0.03"]) == 2
    assert "--delta" in capsys.readouterr().err


def test_file_formats_give_the_same_centreline(tmp_path):
    r = render_ring(60.0, 8.0, noise=0.0, blur=0.8)
    grey8 = (r.image * 255).astype(np.uint8)
    rgba = np.dstack([grey8, grey8, grey8, np.full_like(grey8, 255)])
    from skimage import io as skio

    lengths = {}
    for name, data in (("ring.tif", grey8), ("ring.png", rgba), ("ring16.tif", (r.image * 65535).astype(np.uint16))):
        skio.imsave(str(tmp_path / name), data, check_contrast=False)
        lengths[name] = extract_centreline(tmp_path / name).length_px
    # 8-bit quantisation moves edges by < 1/255 of the contrast's width: far below 0.1 px
    assert max(lengths.values()) - min(lengths.values()) < 2 * np.pi * 0.1
    # length 2 pi R up to the moving average's shrinkage W^2 / (24 R^2) (W = 9 px: 1e-3) and
    # sub-pixel edge errors (< 0.1 px, i.e. < 2e-3 of R)
    assert lengths["ring.tif"] == pytest.approx(2 * np.pi * 60.0, rel=0.003)


def _sweep_cases():
    """Nine (delta, tau) at two resolutions with random pose, side, overhang and noise seed.

    The domain of the claims: strips at least 10 px thick (so that sub-pixel edge errors are
    below a tenth of a thickness) and overlaps of at least three thicknesses (shorter ones
    cannot be told from the steps at their ends).
    """
    rng = np.random.default_rng(11)
    cases = []
    for delta in (0.1, 0.2, 0.3):
        for tau in (0.01, 0.02, 0.03):
            for px in (1000.0, 1400.0):
                photo = {"rotation": float(rng.uniform(-180, 180)), "mirror": bool(rng.integers(2)), "noise": 0.03,
                         "blur": 1.0, "overhang": float(rng.choice([0.0, 0.05])), "seed": int(rng.integers(1000))}
                cases.append(pytest.param((delta, tau), px, photo, id=f"d{delta}-t{tau}-px{px:g}"))
    return cases


@pytest.mark.slow
@pytest.mark.parametrize("key, px_per_L, photo", _sweep_cases())
def test_rendered_loop_sweep(key, px_per_L, photo):
    sol = solve_loop(*key)
    test_rendered_loop({key: sol}, key, px_per_L, photo, NOISY)


# ---------------------------------------------------------------------------
# photographic conditions: uneven light, a translucent strip, JPEG of a textured table
#
# Each case goes through the same derived checks as the rendered loops above
# (:func:`_check_loop`): centreline within the bound derived from the traced faces' measured
# errors, which must be <= 0.1 t; curvature of B within the Parseval + smoothing bound, which
# must be <= 5 % of max u_B. The conditions are made strong enough that the plain global
# Otsu threshold on the raw picture fails (asserted), so each case exercises the new route.


def _raw_threshold_fails(image) -> bool:
    from atl_ocp.images.reading import _segment_threshold, load_image

    g = load_image(image)
    try:
        _segment_threshold(g, "raw", multilevel=False)  # Otsu's one threshold, on the photograph as it is
    except ImageError:
        return True
    return False


def test_strong_illumination_gradient(solutions):
    # the light varies 4:1 across the frame (1 +- 0.6) times a vignetting of 40 % in the corners:
    # the table on the dark side is darker than the strip on the bright side
    sol = solutions[(0.2, 0.03)]
    photo = {"gradient": 1.2, "gradient_angle": 30.0, "vignetting": 0.4, "noise": 0.03, "blur": 1.0,
             "rotation": 20.0}
    r = render_loop(sol, px_per_L=1000.0, **photo)
    assert _raw_threshold_fails(r.image)
    c = extract_centreline(r.image, **NOISY)
    _check_loop(sol, r, c, 1000.0, photo)


def test_translucent_strip_read_by_its_edges(solutions):
    # interior only 0.04 darker than the table (noise 0.02), dark edge lines (-0.35, sigma 1.2 px)
    # along the outline, under a gradient and vignetting: Otsu picks out the edge lines (several
    # objects), the edge route reads the loop. Its traced faces are the outer flanks of the
    # lines, offset outwards on both faces alike; that common offset cancels in the midpoint.
    sol = solutions[(0.2, 0.03)]
    photo = {"foreground": 0.76, "background": 0.8, "edge": -0.35, "edge_width": 1.2, "noise": 0.02,
             "blur": 1.0, "gradient": 0.5, "vignetting": 0.3, "rotation": 20.0}
    r = render_loop(sol, px_per_L=1000.0, **photo)
    assert _raw_threshold_fails(r.image)
    c = extract_centreline(r.image, **NOISY)
    _check_loop(sol, r, c, 1000.0, photo, common_offset=True)


@pytest.mark.parametrize("key", [(0.2, 0.03), (0.1, 0.02)])
def test_jpeg_of_a_textured_table(solutions, tmp_path, key):
    # colour photograph of a textured table (texture 0.03 of a contrast of 0.6, as in the noisy
    # rendered loop above) under a gradient, saved as JPEG at quality 75 (8x8 block artefacts,
    # harsher than a camera's usual 85-95) and read back from the file. Measured: JPEG at 75 adds
    # < 0.01 px to the edges' scatter; the texture sets it (0.16 px at 0.03, 0.27 px at 0.05, where
    # the derived curvature bound would exceed 5 % of u_B although the error measured is 1.4 %).
    from PIL import Image

    sol = solutions[key]
    photo = {"texture": 0.03, "noise": 0.03, "blur": 1.0, "colour": True, "gradient": 0.8,
             "vignetting": 0.3, "rotation": -40.0, "overhang": 0.05, "mirror": True}
    r = render_loop(sol, px_per_L=1000.0, **photo)
    path = tmp_path / "loop.jpg"
    Image.fromarray((np.clip(r.image, 0, 1) * 255).round().astype(np.uint8)).save(path, quality=75)
    assert _raw_threshold_fails(path)
    c = extract_centreline(path, **NOISY)
    _check_loop(sol, r, c, 1000.0, photo)


def test_edge_route_keeps_the_refusals():
    # two translucent rings: two objects for the edge route too; the threshold route's message
    # (it sees the four edge lines) is kept. (A translucent disc's outline alone is a dark line
    # round a hole: a thin ring, read as such by the threshold route, as before.)
    glass = {"foreground": 0.78, "background": 0.8, "edge": -0.35, "edge_width": 1.2, "noise": 0.02, "blur": 1.0}
    two = _ring_image((80, 100), t=12.0) + _ring_image((220, 100), t=12.0)
    with pytest.raises(ImageError, match="separate objects"):
        extract_centreline(render_bands(two, (200, 300), **glass))
    # one translucent ring is read, by its edges, with the centreline on the circle: the faces'
    # common offset cancels; the bound is the measured scatter of the two faces about their own
    # mean radii (half their sum) plus the moving average's shrinkage W^2 / (24 R)
    centre = np.array([110.3, 108.7])
    r = render_ring(80.0, 12.0, shape=(220, 220), centre=tuple(centre), **glass)
    c = extract_centreline(r.image)
    e_in = _radial_errors(c.inner_px, centre, 80.0 - 6.0)
    e_out = _radial_errors(c.outer_px, centre, 80.0 + 6.0)
    W = c.smooth_window * c.step
    scatter = 0.5 * (np.abs(e_in - np.median(e_in)).max() + np.abs(e_out - np.median(e_out)).max())
    bound = abs(0.5 * (np.median(e_in) + np.median(e_out))) + scatter + W**2 / (24 * 80.0)
    e_mid = _radial_errors(c.points_px, centre, 80.0)
    print(f"translucent ring: faces offset {np.median(e_in):.2f} / {np.median(e_out):.2f} px, centreline max "
          f"{np.abs(e_mid).max():.3f} px, bound {bound:.3f} px")
    assert np.abs(e_mid).max() <= bound
    assert bound <= 0.1 * 12.0
