"""Photographs as a laboratory takes them: thin strips, a tilted camera, short tails, bounded fits.

Most photographs here come from tests/second_renderer.py, a rendering path
independent of atl_ocp.images.render (spline faces, PIL's rasteriser, a 3-D
camera, defocus/motion kernels, shot noise, PIL's JPEG), so that the reader is
not checked against its own renderer only.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from atl_ocp.images.fit import fit
from atl_ocp.images.profile import bar_profile, traced_offsets
from atl_ocp.images.reading import ImageError, extract_centreline
from atl_ocp.images.render import render_loop
from atl_ocp.solving.loop.solve import solve_loop
from second_renderer import photograph


@pytest.fixture(scope="module")
def thin():
    return {tau: solve_loop(0.22, tau) for tau in (0.002, 0.003)}


@pytest.mark.parametrize("t_px, blur, jpeg, tolerance", [
    (1.5, ("disk", 1.2), None, 0.10),
    (2.0, ("gauss", 1.0), 80, 0.03),
    (3.0, ("gauss", 1.0), 60, 0.03),
    # blurs less Gaussian than the model's: a defocus disk and a motion streak are read 3.1 % thin at
    # 2 px (docs/fitting.md), within their error bars (the blur's shape is in them, WIDTH_SHAPE)
    (2.0, ("disk", 1.0), 80, 0.05),
    (2.0, ("motion", 1.5), 80, 0.05),
])
def test_thin_strip_width_from_the_profile(thin, t_px, blur, jpeg, tolerance):
    # the traced faces of a strip 1.5-3 px thick are 25-80 % too far apart; the profile's width is not
    sol = thin[0.002]
    img, _, _ = photograph(sol, t_px / sol.tau, rotation=47, blur=blur, noise=0.02, jpeg=jpeg, seed=3)
    cl = extract_centreline(img)
    assert cl.width_resolved, cl.width_reason
    assert abs(cl.width_px / t_px - 1) < tolerance
    assert cl.thickness_px / t_px > 1.2  # what the threshold alone would have said
    assert abs(cl.width_px - t_px) < 3 * cl.width_std_px + 0.01 * t_px  # an error bar that holds
    assert abs(cl.delta_estimate - 0.22) < 0.01


def test_an_unresolved_strip_is_refused_with_the_reason():
    # 0.8 px thick under a blur of 2.5 px: its profile is the blur's; a fit of tau is refused, with tau given it runs
    sol = solve_loop(0.22, 0.002)
    img, _, _ = photograph(sol, 0.8 / sol.tau, rotation=20, blur=("gauss", 2.5), noise=0.01, seed=5)
    cl = extract_centreline(img)
    assert not cl.width_resolved and "not resolved" in cl.width_reason
    f = fit(cl, restarts=False, camera="none")
    assert f.verdict == "poor" and "give --tau" in f.reason and not np.isfinite(f.delta)


def test_profile_model_and_traced_offsets():
    d = np.linspace(-10, 10, 2001)
    p = bar_profile(d, 2.0, 1.0, 1.0)
    assert abs(np.trapezoid(p, d) - 2.0) < 1e-6  # the blur keeps the area
    side, end = traced_offsets(30.0, 1.0, 1.0)
    assert abs(side) < 1e-6 and abs(end) < 1e-6  # a sharp, full-contrast strip is traced on its faces
    from scipy.stats import norm

    side, end = traced_offsets(2.0, 1.5, 2.0)
    assert side > 0.3  # a thin strip's traced faces lie outside its true faces
    assert abs(bar_profile(np.array([1.0 + side]), 2.0, 1.5, 2.0)[0] - 0.5) < 1e-9  # where the profile is at 1/2
    peak = bar_profile(np.array([0.0]), 2.0, 1.5, 2.0)[0]
    assert abs(peak * norm.cdf(-end / 1.5) - 0.5) < 1e-9  # and its end where the blurred step is at 1/2


@pytest.mark.parametrize("tilt, camera", [(8.0, "focal"), (6.0, "general")])
def test_tilted_camera(tilt, camera):
    sol = solve_loop(0.22, 0.012)
    img, _, f_px = photograph(sol, 1600.0, overhang=0.06, rotation=-35, tilt=tilt, tilt_direction=70,
                              blur=("disk", 1.5), noise=0.03, seed=11)
    cl = extract_centreline(img)
    square = fit(cl, restarts=False, camera="none")
    f = fit(cl, restarts=False, camera=camera, focal_px=f_px if camera == "focal" else None)
    assert f.verdict == "good", f.reason
    assert abs(f.delta - 0.22) < 3 * f.delta_std and abs(f.delta - 0.22) < 0.005
    assert abs(f.tau - 0.012) < 3 * f.tau_std
    assert abs(f.overhang - 0.06) < 3 * f.overhang_std + 2e-4
    # seen square on, the same photograph is poor, or its delta's error bar (widened by the misfit) still holds
    assert square.verdict == "poor" or abs(square.delta - 0.22) < 3 * square.delta_std
    if camera == "focal":
        t, t_std, direction = f.tilt_deg
        assert abs(t - tilt) < max(3 * t_std, 0.3)
        assert abs((direction - 70 + 180) % 360 - 180) < 5


def test_short_tail_reported_as_a_bound():
    sol = solve_loop(0.2, 0.015)
    r = render_loop(sol, px_per_L=2000.0, rotation=30, blur=1.0, noise=0.03, overhang=0.02, seed=1)
    f = fit(extract_centreline(r.image), restarts=False, camera="none")
    assert f.verdict == "good" and not f.has_overhang
    assert 0.02 < f.overhang_below < 0.06  # the tail drawn is shorter than what shows; about 2.7 t
    r = render_loop(sol, px_per_L=2000.0, rotation=30, blur=1.0, noise=0.03, overhang=1.2 * f.overhang_below, seed=1)
    g = fit(extract_centreline(r.image), restarts=False, camera="none")
    assert g.has_overhang and abs(g.overhang - 1.2 * f.overhang_below) < 0.002


def test_a_fit_stops_at_its_budget_of_solves():
    sol = solve_loop(0.2, 0.015)
    r = render_loop(sol, px_per_L=1500.0, rotation=10, noise=0.02, blur=1.0)
    f = fit(extract_centreline(r.image), restarts=False, camera="none", max_solves=3)
    assert f.verdict == "poor" and "stopped after 3 loop solves" in f.reason
    assert f.evaluations <= 3


def test_cli_tau_from_thickness_and_length(tmp_path, capsys):
    from atl_ocp.cli import main

    sol = solve_loop(0.2, 0.006)
    img, _, _ = photograph(sol, 2.0 / 0.006, rotation=30, blur=("gauss", 0.7), noise=0.01, seed=2)
    from imageio import v3 as iio

    path = tmp_path / "lr.png"
    iio.imwrite(path, (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8))
    code = main(["image", str(path), "--fit", "--square", "--no-restarts", "--length", "0.1", "--thickness", "0.0006",
                 "--width", "0.02", "--youngs", "4e9", "--poisson", "0.35"])
    out = capsys.readouterr().out
    assert code == 0
    assert "held fixed: --thickness/--length" in out and "overhang  <" in out and "not resolved" in out
    code = main(["image", str(path), "--fit", "--square", "--no-restarts", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["verdict"] == "good" and abs(data["tau"] / 0.006 - 1) < 0.03
    assert data["overhang"] is None and data["overhang_below"] > 0


def _binomial_bounds(p0: float, n: int, k: float = 3.0) -> tuple[float, float]:
    sd = float(np.sqrt(p0 * (1 - p0) / n))
    return p0 - k * sd, p0 + k * sd


def _lab_photo(k: int):
    """Photograph k of the coverage set: either renderer, 2-20 px thick, tilted up to 10 degrees, blurred, noisy, JPEG."""
    import io

    from PIL import Image

    rng = np.random.default_rng(5000 + k)
    delta = float(rng.uniform(0.12, 0.3))
    t_px = [2.0, 3.0, 5.0, 10.0, 20.0][k % 5]
    px_per_L = float(rng.uniform(1800, 2400))
    tau = t_px / px_per_L
    overhang = float(rng.uniform(0.05, 0.1)) if k % 3 else 0.0
    tilt = 0.0 if k % 4 == 0 else float(rng.uniform(1, 10))
    direction, rotation = float(rng.uniform(0, 360)), float(rng.uniform(-180, 180))
    sol = solve_loop(delta, tau)
    if k % 2:
        kind = ["disk", "gauss", "motion"][k % 3]
        img, _, _ = photograph(sol, px_per_L, overhang=overhang, rotation=rotation, mirror=bool(k % 4 == 1),
                               tilt=tilt, tilt_direction=direction, blur=(kind, float(rng.uniform(0.7, 1.5))),
                               noise=float(rng.uniform(0.01, 0.04)), jpeg=[None, 90, 70][k % 3],
                               gradient=float(rng.uniform(0, 0.3)), seed=k)
    else:
        r = render_loop(sol, px_per_L=px_per_L, overhang=overhang, rotation=rotation, mirror=bool(k % 4 == 2),
                        tilt=tilt, tilt_direction=direction, blur=float(rng.uniform(0.7, 1.5)),
                        noise=float(rng.uniform(0.01, 0.05)), gradient=float(rng.uniform(0, 0.4)),
                        gradient_angle=float(rng.uniform(0, 360)), seed=k)
        img = r.image
        if k % 3 == 0:  # JPEG at quality 75
            buf = io.BytesIO()
            Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)).save(buf, format="JPEG", quality=75)
            img = np.asarray(Image.open(io.BytesIO(buf.getvalue())), float) / 255.0
    return img, delta, tau, overhang


@pytest.mark.slow
def test_error_bars_hold_on_laboratory_photographs():
    """delta, tau and the overhang within 1 and 2 reported standard errors at the normal rates.

    40 photographs (fixed seeds), half from each renderer, strips 2-20 px thick, two thirds with an
    overhang, three quarters through a camera tilted by 1-10 degrees (fitted as any planar homography:
    the photograph alone), blur, noise, uneven light, JPEG. Each rate must lie within three binomial
    standard deviations of the normal rate; no good fit may be more than 4 standard errors or 0.005 off.
    """
    from scipy.stats import norm

    z = {"delta": [], "tau": [], "overhang": []}
    poor = []
    for k in range(40):
        img, delta, tau, overhang = _lab_photo(k)
        try:
            cl = extract_centreline(img)
        except ImageError as exc:  # a refusal, with its reason, is an honest answer
            poor.append((k, str(exc)))
            continue
        f = fit(cl, restarts=False)
        if f.verdict != "good":
            poor.append((k, f.reason))
            continue
        assert abs(f.delta - delta) < 0.005 and abs(f.tau / tau - 1) < 0.1, k
        z["delta"].append((f.delta - delta) / f.delta_std)
        z["tau"].append((f.tau - tau) / f.tau_std)
        if overhang and f.has_overhang:
            z["overhang"].append((f.overhang - overhang) / f.overhang_std)
        print(k, f"z delta {z['delta'][-1]:+.2f} tau {z['tau'][-1]:+.2f}", f"overhang {z['overhang'][-1]:+.2f}"
              if overhang and f.has_overhang else "", flush=True)
    print("poor:", poor)
    assert len(poor) <= 8, poor
    failures = []
    for name, values in z.items():
        a = np.abs(values)
        assert np.all(a < 4), (name, values)
        for m in (1, 2):
            rate, p0 = float(np.mean(a < m)), float(norm.cdf(m) - norm.cdf(-m))
            lo, hi = _binomial_bounds(p0, a.size)
            print(f"{name}: {a.size} photographs, within {m} sigma {rate:.2f} (normal {p0:.3f}, allowed {lo:.2f}-{hi:.2f})")
            if not lo <= rate <= hi:
                failures.append((name, m, rate, lo, hi))
    assert not failures, failures
