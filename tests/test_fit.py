"""Fitting the model to photographs (atl_ocp.images.fit), G_c from a photograph, many photographs, tracking.

The photographs are rendered from solved loops (atl_ocp.images.render) with
noise, blur, an uneven light and a random angle and side, 600-1000 px across;
the truth is the loop they were drawn from.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from atl_ocp.images.adhesion import photo_adhesion
from atl_ocp.images.batch import fit_many, fit_photo, rows_csv
from atl_ocp.images.fit import fit
from atl_ocp.images.reading import extract_centreline
from atl_ocp.images.render import render_bands, render_loop
from atl_ocp.images.ring import render_ring
from atl_ocp.solving.loop.solve import solve_loop
from atl_ocp.statespace.adhesion import plate_stiffness


def _photo(delta, tau, overhang, seed, px_per_L=None):
    """A rendered photograph 600-1000 px across with random pose, side and light."""
    rng = np.random.default_rng(seed)
    sol = solve_loop(delta, tau)
    photo = dict(rotation=float(rng.uniform(-180, 180)), mirror=bool(rng.integers(2)), noise=0.05,
                 blur=float(rng.uniform(0.7, 1.5)), gradient=float(rng.uniform(0.1, 0.5)),
                 gradient_angle=float(rng.uniform(0, 360)), vignetting=0.2, seed=int(rng.integers(10**6)))
    # the drawn loop's size across in L, at this angle: B, the overlap and the overhang, plus a thickness
    th, a = sol.C.theta[-1], np.deg2rad(photo["rotation"])
    tip = np.array([[sol.C.x[-1] + overhang * np.sin(th), sol.C.y[-1] + overhang * np.cos(th)]])
    pts = np.vstack([np.column_stack([sol.B.x, sol.B.y]), np.column_stack([sol.A.x, sol.A.y]), tip])
    pts = pts * np.array([-1.0 if photo["mirror"] else 1.0, 1.0])  # mirrored, then rotated (as render_loop)
    pts = pts @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    extent = float(np.ptp(pts, axis=0).max()) + 2 * sol.tau
    px = float(rng.uniform(640, 960)) / extent if px_per_L is None else px_per_L
    r = render_loop(sol, px_per_L=px, overhang=overhang, **photo)
    assert 600 <= max(r.image.shape[:2]) - 40 <= 1000, r.image.shape  # the loop plus a 20 px margin
    return sol, r


def _save(path, image):
    from skimage import io

    io.imsave(str(path), (np.clip(image, 0, 1) * 255 + 0.5).astype(np.uint8), check_contrast=False)


CASES = [(0.2, 0.015, 0.07, 1), (0.12, 0.02, 0.0, 2), (0.3, 0.01, 0.05, 3)]


@pytest.mark.parametrize("delta, tau, overhang, seed", CASES)
def test_fit_recovers_the_rendered_loop(delta, tau, overhang, seed):
    sol, r = _photo(delta, tau, overhang, seed)
    f = fit(extract_centreline(r.image), restarts=(seed == 1))
    assert f.verdict == "good", f.reason
    assert abs(f.delta - delta) < 0.005
    assert abs(f.tau - tau) < 0.1 * tau
    assert f.has_overhang == (overhang > 0)
    if overhang:
        assert abs(f.overhang - overhang) < 0.005
    assert f.reflected == r.mirror
    assert f.L_px == pytest.approx(r.px_per_L, rel=0.01)
    # the reported errors are finite and positive, the distance is below its threshold
    assert 0 < f.delta_std < 0.005 and 0 < f.tau_std < 0.1 * tau
    assert f.distance < f.threshold
    # the fitted loop is a solved one, at the fitted values
    assert f.solution.delta == pytest.approx(f.delta) and f.solution.tau == pytest.approx(f.tau)


def test_no_bias_on_a_clean_photograph():
    # noise-free, blur-free: the fit must land on the truth far within a pixel. Before the model's midline
    # was smoothed as the reader smooths the photograph's, delta came out 2.1e-4 low and the overhang
    # 2.3e-4 L (0.7 px) long here; now both errors are about 2e-5 (0.03 px)
    sol = solve_loop(0.2, 0.015)
    r = render_loop(sol, px_per_L=3000.0, overhang=0.07, rotation=30.0)
    f = fit(extract_centreline(r.image), restarts=False)
    assert abs(f.delta - 0.2) < 6e-5
    assert abs(f.overhang - 0.07) < 6e-5


def test_fit_with_tau_held_fixed():
    sol, r = _photo(0.2, 0.015, 0.07, 4)
    f = fit(extract_centreline(r.image), tau=0.015, restarts=False)
    assert f.tau == 0.015 and f.tau_std == 0.0 and f.tau_fixed
    assert abs(f.delta - 0.2) < 0.005
    assert "tau" not in f.parameters and "thickness" not in f.points


def test_gc_from_one_photograph_with_exact_inputs():
    delta, tau, L = 0.2, 0.015, 0.1
    sol, r = _photo(delta, tau, 0.07, 5)
    f = fit(extract_centreline(r.image), restarts=False)
    t, w, E, nu = tau * L, 0.02, 4e9, 0.35
    a = photo_adhesion(f, L, t, w, E, nu)
    truth = sol.gamma_paper * plate_stiffness(E, t, nu) / L**2  # J/m^2, whatever the width
    assert a.bound == "equal"
    assert a.G_c == pytest.approx(truth, rel=0.02) and a.G_c_per_length == pytest.approx(a.G_c * w, rel=1e-14)
    assert 0 < a.G_c_std < 0.02 * truth
    # an input's error adds to G_c's: 1 % on t is 3 % on K
    b = photo_adhesion(f, L, t, w, E, nu, thickness_std=0.01 * t)
    assert b.G_c_std == pytest.approx(np.hypot(a.G_c_std, 0.03 * a.G_c), rel=1e-6)
    # without an overhang the same loop only bounds G_c from below
    sol2, r2 = _photo(delta, tau, 0.0, 5)
    f2 = fit(extract_centreline(r2.image), restarts=False)
    assert photo_adhesion(f2, L, t, w, E, nu).bound == "lower"


# ---------------------------------------------------------------------------
# photographs that are not loops of this model


def _ring_pair(offset):
    a = render_ring(150, 14, shape=(420, 700), centre=(200, 210))
    b = render_ring(150, 14, shape=(420, 700), centre=(200 + offset, 210))
    return np.minimum(a.image, b.image)


def _hidden_overlap():
    """A loop whose outer layer C is hidden: only A and B drawn, a ring of one thickness."""
    from atl_ocp.images.render import _Placement, _faces, _quads

    sol = solve_loop(0.2, 0.015)
    A, B = sol.A, sol.B
    t = sol.tau
    bands = [_faces(A.x, A.y, A.theta, t), _faces(B.x, B.y, B.theta, t)]
    place = _Placement(2200.0, 20.0, False)
    shape = place.fit(np.vstack(bands), 20.0, (0.5, 0.5), None)
    polys = [q for b in bands for q in _quads(place(b))]
    return render_bands(polys, shape, noise=0.03, blur=1.0)


@pytest.mark.parametrize("name", ["ring", "figure eight", "two loops", "overlap hidden"])
def test_not_a_loop_gets_a_poor_verdict(tmp_path, name):
    if name == "ring":
        image = render_ring(300, 20, noise=0.03, blur=1.0).image
    elif name == "figure eight":
        image = _ring_pair(300)  # two rings touching: one object with two holes
    elif name == "two loops":
        image = _ring_pair(360)
    else:
        image = _hidden_overlap()
    path = tmp_path / "photo.png"
    _save(path, image)
    row, cl, result, _ = fit_photo(path, {"restarts": False})
    assert row["verdict"] == "poor" and row["reason"]
    assert row["delta"] is None or result.verdict == "poor"


def test_a_stretched_loop_is_not_a_loop_of_the_model_seen_square_on():
    # a model loop stretched by 6 % along one axis of the picture: still one ring with an overlap and
    # a clean outline, but no loop of the model has its shape seen square on (the best fit is far over
    # the threshold); seen through any planar homography it is (a stretch e1 = -0.03 along the rows is
    # the affine part of a camera tilted by about 20 degrees), and the fit finds that stretch
    from skimage.transform import resize

    _, r = _photo(0.2, 0.015, 0.0, 7, px_per_L=2300.0)
    rows, cols = r.image.shape
    stretched = resize(r.image, (int(rows * 1.06), cols), order=1, anti_aliasing=False)
    cl = extract_centreline(stretched)
    f = fit(cl, restarts=False, camera="none")
    assert f.verdict == "poor" and "rms from the best model loop" in f.reason
    assert f.distance > f.threshold
    g = fit(cl, restarts=False, camera="general")
    assert g.verdict == "good", g.reason
    e1, e1_std = g.camera_values["e1"]
    assert abs(e1 - (1 - 1.06) / (1 + 1.06)) < max(3 * e1_std, 2e-3)  # M = I + diag(e1, -e1): rows by (1 - e1)/(1 + e1)
    assert abs(g.delta - 0.2) < 0.005


# ---------------------------------------------------------------------------
# command line


def test_cli_image_fit_json_and_figure(tmp_path, capsys):
    from atl_ocp.cli import main

    sol, r = _photo(0.2, 0.015, 0.07, 6)
    path = tmp_path / "loop.png"
    _save(path, r.image)
    fig = tmp_path / "fit.png"
    L = 0.1
    code = main(["image", str(path), "--fit", "--length", str(L), "--thickness", str(0.015 * L), "--width", "0.02",
                 "--youngs", "4e9", "--poisson", "0.35", "--json", "--plot", str(fig), "--no-restarts"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("delta", "delta_std", "tau", "tau_std", "overhang", "overhang_std", "distance", "G_c", "G_c_std",
                "bound", "criterion", "verdict", "reason"):
        assert key in out
    assert out["bound"] == "equal" and out["criterion"] == "paper" and out["verdict"] == "good"
    assert abs(out["delta"] - 0.2) < 0.005
    assert fig.stat().st_size > 10_000
    assert out["G_c"] == pytest.approx(out["gamma_c"] * out["D"] / L**2, rel=1e-12) and out["G_c_units"] == "J/m^2"
    assert out["G_c_per_length"] == pytest.approx(out["G_c"] * 0.02, rel=1e-12)
    # incomplete strip properties are bad input
    assert main(["image", str(path), "--fit", "--length", "0.1"]) == 2
    assert "missing --thickness" in capsys.readouterr().err
    # a strip thicker than a fifth of its length is no loop of the model: refused before any fit
    assert main(["image", str(path), "--fit", "--length", "0.1", "--thickness", "1.5", "--youngs", "4e9",
                 "--poisson", "0.35"]) == 2
    err = capsys.readouterr().err
    assert "t/L" in err and err.count("\n") == 1


def test_cli_many_photographs_table(tmp_path, capsys):
    from atl_ocp.cli import main

    for k, (d, ov) in enumerate([(0.15, 0.06), (0.25, 0.0)]):
        _, r = _photo(d, 0.015, ov, 10 + k, px_per_L=2300.0)
        _save(tmp_path / f"p{k}.png", r.image)
    (tmp_path / "junk.png").write_bytes(b"not an image")
    out1 = tmp_path / "one.csv"
    assert main(["image", str(tmp_path), "--fit", "--no-restarts", "--out", str(out1)]) == 0
    assert "3 photographs: 2 good, 0 poor, 1 failed" in capsys.readouterr().out
    rows = list(csv.DictReader(out1.open()))
    assert [r["file"].rsplit("/", 1)[-1] for r in rows] == ["junk.png", "p0.png", "p1.png"]
    assert rows[0]["verdict"] == "failed" and "cannot read image" in rows[0]["reason"]
    assert abs(float(rows[1]["delta"]) - 0.15) < 0.005 and abs(float(rows[2]["delta"]) - 0.25) < 0.005
    # the same table from two worker processes and the files in another order
    files = [str(tmp_path / n) for n in ("p1.png", "junk.png", "p0.png")]
    assert rows_csv(fit_many(files, {"restarts": False}, jobs=2)) == out1.read_text()


def test_cli_render_and_track(tmp_path, capsys):
    from atl_ocp.cli import main

    pattern = str(tmp_path / "f_{:02d}.png")
    assert main(["render", pattern, "--delta", "0.25", "--tau", "0.012", "--frames", "3", "--to-delta", "0.15",
                 "--noise", "0.04", "--blur", "1", "--light", "0.3", "--angle", "30", "--mirror", "--json"]) == 0
    frames = json.loads(capsys.readouterr().out)["frames"]
    assert len(frames) == 3 and frames[-1]["delta"] == pytest.approx(0.15)
    out, fig = tmp_path / "track.csv", tmp_path / "track.png"
    assert main(["track", str(tmp_path / "f_*.png"), "--out", str(out), "--plot", str(fig), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["fitted"] == 3
    rows = list(csv.DictReader(out.open()))
    for row, truth in zip(rows, frames):
        assert abs(float(row["delta"]) - truth["delta"]) < 0.005
        assert abs(float(row["x"]) - truth["x"]) < 0.005
    assert fig.stat().st_size > 10_000
    # bad input: one line, status 2
    assert main(["render", str(tmp_path / "x.png"), "--delta", "0.7"]) == 2
    assert main(["render", str(tmp_path / "x.pdf"), "--delta", "0.2"]) == 2
    assert main(["render", str(tmp_path / "x.png"), "--delta", "0.2", "--frames", "3"]) == 2
    assert "--to-delta" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# slow: coverage of the standard errors; a 30-frame opening


def _binomial_bounds(p0, n, k=3.0):
    """The rate of n draws of probability p0 lies within k binomial standard deviations of p0."""
    sd = float(np.sqrt(p0 * (1 - p0) / n))
    return p0 - k * sd, p0 + k * sd


@pytest.mark.slow
def test_standard_errors_cover_the_truth():
    """delta, tau and the overhang lie within 1 and 2 reported standard errors at the normal rates.

    75 photographs, 50 of them with an overhang (seeds not used for the calibration of
    atl_ocp.images.residuals.SYSTEMATIC_PX). Each rate must lie within three binomial standard
    deviations of the normal rate for its number of photographs.
    """
    from scipy.stats import norm

    rng = np.random.default_rng(2024)
    z = {"delta": [], "tau": [], "overhang": []}
    for k in range(75):
        delta, tau = float(rng.uniform(0.1, 0.3)), float(rng.uniform(0.008, 0.02))
        overhang = float(rng.uniform(0.05, 0.1)) if k % 3 else 0.0
        _, r = _photo(delta, tau, overhang, 1000 + k)
        # square on, as these photographs are and as SYSTEMATIC_PX was calibrated; a tilted camera's
        # coverage is tests/test_image_lab.py's
        f = fit(extract_centreline(r.image), restarts=False, camera="none")
        assert f.verdict == "good", f.reason
        assert abs(f.delta - delta) < 0.005 and abs(f.tau - tau) < 0.1 * tau
        z["delta"].append((f.delta - delta) / f.delta_std)
        z["tau"].append((f.tau - tau) / f.tau_std)
        if overhang:
            assert f.has_overhang and abs(f.overhang - overhang) < 0.005
            z["overhang"].append((f.overhang - overhang) / f.overhang_std)
    failures = []
    for name, values in z.items():
        a = np.abs(values)
        for m in (1, 2):
            rate, p0 = float(np.mean(a < m)), float(norm.cdf(m) - norm.cdf(-m))
            lo, hi = _binomial_bounds(p0, a.size)
            print(f"{name}: {a.size} photographs, within {m} sigma {rate:.2f} (normal {p0:.3f}, allowed {lo:.2f}-{hi:.2f})")
            if not lo <= rate <= hi:
                failures.append((name, m, rate, lo, hi))
    assert not failures, failures


@pytest.mark.slow
def test_thirty_frame_opening_sequence(tmp_path):
    from atl_ocp.images.batch import track

    d0, t0, d_end, frames = 0.3, 0.012, 0.12, 30
    x_end = (d0 - d_end) / (1 - d_end)
    xs = np.linspace(0, x_end, frames)
    sol, shape, files = None, None, []
    for k, x in enumerate(xs):
        sol = solve_loop((d0 - x) / (1 - x), t0 / (1 - x), guess=sol)
        r = render_loop(sol, px_per_L=2400 * (1 - x), overhang=x / (1 - x), rotation=-40.0, noise=0.05, blur=1.0,
                        gradient=0.3, shape=shape, margin=20 + 0.5 * 2400 * x_end, seed=k)
        shape = r.image.shape
        files.append(tmp_path / f"frame_{k:02d}.png")
        _save(files[-1], r.image)
    tr = track(files, {"restarts": False})
    truth = (d0 - xs) / (1 - xs)
    assert np.all(np.isfinite(tr.delta))
    assert np.max(np.abs(tr.delta - truth)) < 0.005
    assert np.max(np.abs(tr.x - xs)) < 0.005
    assert tr.path_error < 0.005
