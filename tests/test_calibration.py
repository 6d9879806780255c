"""A scale or a homography given by the user (--ruler, --points), and the fit's time limit."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from atl_ocp.cli import main
from atl_ocp.images.batch import fit_photo
from atl_ocp.images.calibration import (Points, camera_from_points, length_in_metres, parse_point, parse_ruler,
                                        points_from)
from atl_ocp.images.fit import fit
from atl_ocp.images.reading import extract_centreline
from atl_ocp.images.render import render_loop
from atl_ocp.solving.loop.solve import solve_loop

L_M = 0.1  # the strip's length in the table's plane, metres


@pytest.mark.parametrize("text, needle", [
    ("1,2,3,4", "5 comma-separated"), ("1,2,3,4,x", "5 comma-separated"), ("0,0,10,0,0.01", "at least 50 px"),
    ("0,0,100,0,0", "LENGTH"), ("-5,0,100,0,0.01", "pixel coordinates"), ("0,0,100,0,inf", "finite"),
])
def test_bad_rulers_are_refused(text, needle):
    with pytest.raises(ValueError, match=needle):
        parse_ruler(text)


def test_bad_points_are_refused():
    with pytest.raises(ValueError, match="4 comma-separated"):
        parse_point("1,2,3")
    with pytest.raises(ValueError, match="on one line"):
        points_from([(0, 0, 0, 0), (100, 0, 0.1, 0), (200, 0, 0.2, 0), (0, 100, 0, 0.1)])
    with pytest.raises(ValueError, match="exactly 4"):
        points_from([(0, 0, 0, 0), (100, 0, 0.1, 0), (0, 100, 0, 0.1)])


def _card(r, sol):
    """Four corners of a card in the table's plane around the loop (model units, times L in metres) and
    where the renderer drew them."""
    x = np.r_[sol.A.x, sol.B.x, sol.C.x]
    y = np.r_[sol.A.y, sol.B.y, sol.C.y]
    lo, hi = np.array([x.min(), y.min()]) - 0.03, np.array([x.max(), y.max()]) + 0.03
    model = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    return Points(pixels=r.to_pixels(model), plane=L_M * model)


def test_four_points_fix_a_tilted_camera():
    # the camera tilted 8 degrees (focal length 1500 px): the points' homography is used, not fitted
    sol = solve_loop(0.2, 0.015)
    r = render_loop(sol, px_per_L=1500, overhang=0.07, rotation=50, noise=0.03, blur=1.0, tilt=8.0,
                    tilt_direction=30.0, focal_px=1500.0)
    cl = extract_centreline(r.image)
    pts = _card(r, sol)
    camera, _ = camera_from_points(cl, pts)
    M, h, _ = camera.fixed
    assert abs(np.linalg.det(M) - 1) < 0.01 and np.abs(M - M.T).max() < 1e-9  # a pure stretch at the loop
    f = fit(cl, camera=camera, restarts=False)
    assert f.verdict == "good", f.reason
    assert f.camera == "fixed" and not f.camera_values
    assert abs(f.delta - 0.2) < max(3 * f.delta_std, 0.001)
    assert abs(f.overhang - 0.07) < max(3 * f.overhang_std, 0.001)
    L, L_std = length_in_metres(f, cl, points=pts)
    assert 0 < L_std < 0.01 * L and abs(L - L_M) < 3 * L_std


def test_a_ruler_gives_the_length_in_metres(tmp_path, capsys):
    sol = solve_loop(0.2, 0.015)
    r = render_loop(sol, px_per_L=1500, overhang=0.07, rotation=50, noise=0.03, blur=1.0)
    from skimage import io

    io.imsave(tmp_path / "loop.png", (np.clip(r.image, 0, 1) * 255).astype(np.uint8), check_contrast=False)
    capsys.readouterr()
    ruler = f"10,10,410,10,{400 / (1500 / L_M):.7g}"  # 400 px at 1500 px per L of 0.1 m
    assert main(["image", str(tmp_path / "loop.png"), "--fit", "--square", "--no-restarts", "--ruler", ruler,
                 "--length", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["L_source"] == "--ruler" and 0 < out["L_m_std"] < 0.005 * L_M
    assert abs(out["L_m"] - L_M) < 3 * out["L_m_std"] and abs(out["length_deviation_sigma"]) < 3
    # the wrong ruler (one end 12 px off, 3 %) says --length is many standard errors away
    assert main(["image", str(tmp_path / "loop.png"), "--fit", "--square", "--no-restarts", "--ruler",
                 f"10,10,422,10,{400 / (1500 / L_M):.7g}", "--length", "0.1", "--json"]) == 0
    assert abs(json.loads(capsys.readouterr().out)["length_deviation_sigma"]) > 10


@pytest.mark.parametrize("argv, needle", [
    (["--ruler", "1,2,3"], "--ruler"),
    (["--ruler", "0,0,2000,0,0.1"], "outside the photograph"),
    (["--points", "0,0,0,0", "100,0,0.1,0", "200,0,0.2,0", "0,100,0,0.1"], "on one line"),
    (["--points", "0,0,0,0", "100,0,0.1,0", "0,100,0,0.1"], "--points"),
    (["--points", "10,10,0,0", "100,10,0.1,0", "100,100,0.1,0.1", "10,100,0,0.1", "--square"], "not allowed"),
    (["--time-limit", "0.1"], "--time-limit"),
    (["--length", "0.1"], "missing"),
])
def test_calibration_flags_refused_in_one_line(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    from skimage import io

    r = render_loop(solve_loop(0.2, 0.015), px_per_L=800)
    io.imsave("x.png", (np.clip(r.image, 0, 1) * 255).astype(np.uint8), check_contrast=False)
    capsys.readouterr()
    assert main(["image", "x.png", "--fit"] + argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_the_time_limit_stops_a_fit_with_the_reason():
    r = render_loop(solve_loop(0.2, 0.015), px_per_L=1500, overhang=0.07, rotation=50, noise=0.03, blur=1.0)
    t0 = time.monotonic()
    row, _, f, _ = fit_photo("loop", {"time_limit": 1.5}, image=r.image)
    spent = time.monotonic() - t0
    assert row["verdict"] == "poor" and "time limit 1.5 s" in row["reason"] and f.evaluations > 0
    assert spent < 1.5 + 1.0  # within a solve (and a Jacobian's step) of the limit
    assert fit_photo("loop", {"time_limit": 60.0}, image=r.image)[0]["verdict"] == "good"
