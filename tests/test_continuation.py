"""Curves of limiting equilibria: agreement with cold solves, limits, step control, folds, CSV, jobs."""

import math

import numpy as np
import pytest

from atl_ocp import Mesh, solve_loop
from atl_ocp.solving.loop.continuation import (
    ContinuationError,
    ContinuationOptions,
    LimitCurve,
    read_curves_csv,
    trace_limit_curve,
    trace_limit_curves,
    write_curves_csv,
)
from atl_ocp.ocp.newton import NewtonCorrector, NewtonOptions
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solve import DEFAULT_MESH, Tolerance, max_overlap


def _assert_matches_cold(curve: LimitCurve, indices=None):
    for i in indices if indices is not None else range(len(curve)):
        cold = solve_loop(float(curve.delta[i]), curve.tau)
        assert curve.gamma[i] == pytest.approx(cold.gamma(curve.criterion), rel=1e-9, abs=0), i
        assert abs(curve.s1[i] - cold.s1) < 1e-9, i
        assert abs(curve.s2[i] - cold.s2) < 1e-9, i
        assert curve.H_C[i] == pytest.approx(cold.H_C, rel=1e-9), i
        assert curve.residual[i] <= curve.tolerance.residual


def test_every_point_matches_cold_solve():
    seen = []
    c = trace_limit_curve(0.03, delta_min=0.001, delta_max=0.45, points=30, callback=lambda i, s: seen.append((i, s.delta)))
    assert len(c) == 30 and c.tau == 0.03 and c.criterion == "paper"
    # every requested overlap is in the result, exactly, in order
    np.testing.assert_array_equal(c.delta, np.linspace(0.001, 0.45, 30))
    assert [i for i, _ in seen] == list(range(30))
    assert c.delta_end == 0.45 and c.delta_end_reason == "requested delta_max"
    assert set(c.corrector[1:]) == {"newton"}
    _assert_matches_cold(c)


def test_curve_to_the_end_of_the_family_matches_cold_solves():
    # tau = 0.03: the family reaches the cap (1 - tau)/2 and folds beyond it
    c = trace_limit_curve(0.03, points=12)
    cap = max_overlap(0.03)
    assert c.delta_end == pytest.approx(cap - 1e-4, abs=1e-15)
    assert "cap" in c.delta_end_reason
    assert len(c.folds) == 1 and c.folds[0].beyond_cap and cap < c.folds[0].delta < 0.5
    assert not c.fold.any()
    _assert_matches_cold(c)


def test_default_curve_every_point_matches_cold_solve():
    # the whole default curve at tau = 0.03: 200 points up to the cap
    c = trace_limit_curve(0.03)
    assert len(c) == 200
    _assert_matches_cold(c)


def test_tau0_curve_ends():
    c = trace_limit_curve(0.0)
    assert len(c) == 200 and c.delta[0] == 0.001 and c.delta_end == pytest.approx(0.5 - 1e-4)
    assert "1/2" in c.delta_end_reason and c.folds == ()
    # cubic through the five points at each end, extrapolated to delta = 0 and delta = 1/2
    g0 = np.polyval(np.polyfit(c.delta[:5], c.gamma[:5], 3), 0.0)
    g_half = np.polyval(np.polyfit(0.5 - c.delta[-5:], c.gamma[-5:], 3), 0.0)
    assert abs(g0 / (1.5 * math.pi**2) - 1) < 1e-5
    assert abs(g_half / (24 * math.pi**2) - 1) < 1e-5
    # gamma_paper(delta) is not monotonic at zero thickness: a local maximum near
    # delta = 0.34 and a minimum near 0.37 (confirmed by cold solves on a finer mesh)
    i_max = int(np.argmax(c.gamma[(c.delta > 0.3) & (c.delta < 0.36)])) + int(np.sum(c.delta <= 0.3))
    assert 0.33 < c.delta[i_max] < 0.35
    assert c.gamma[i_max] > c.gamma[int(np.argmin(np.abs(c.delta - 0.37)))]
    # tau = 0 identities hold along the traced curve
    np.testing.assert_allclose(c.s1, c.delta, atol=1e-9)
    np.testing.assert_allclose(c.s2, 1 - c.delta, atol=1e-9)


def test_too_large_step_halves_and_completes():
    # a single step from 0.001 to 0.45 with a Newton corrector allowed 3 steps and no IPOPT
    # fallback cannot converge: the step must halve until it does, and the curve complete
    opts = ContinuationOptions(initial_step=0.45, max_step=0.45, ipopt_fallback=False,
                               newton=NewtonOptions(max_iter=3))
    c = trace_limit_curve(0.03, delta_max=0.45, points=3, options=opts)
    assert c.failed_steps >= 1
    np.testing.assert_array_equal(c.delta, np.linspace(0.001, 0.45, 3))
    _assert_matches_cold(c)


def test_unreachable_point_raises_naming_where():
    # past the fold at tau = 0.05 (delta ~ 0.4734) natural continuation cannot go on
    with pytest.raises(ContinuationError, match=r"could not reach delta=0\.474"):
        trace_limit_curve(0.05, delta_min=0.47, delta_max=0.474, points=2,
                          options=ContinuationOptions(min_step=1e-5))


def test_fold_before_the_cap_ends_the_curve():
    c = trace_limit_curve(0.05, delta_min=0.3, points=6)
    cap = max_overlap(0.05)
    assert "fold" in c.delta_end_reason
    assert len(c.folds) == 1 and not c.folds[0].beyond_cap
    d_f = c.folds[0].delta
    assert c.delta_end == d_f < cap and c.fold[-1] and not c.fold[:-1].any()
    # the fold is genuine: dg/dw turns singular there, so the tangent dw/d delta blows up
    # (like (d_f - delta)^-1/2) next to it, and no solution exists a little beyond it
    nc = NewtonCorrector(loop_problem(DEFAULT_MESH))
    before = solve_loop(float(c.delta[-2]), 0.05)
    near = solve_loop(d_f - 1e-6, 0.05, guess=before)
    slope = lambda s: abs(nc.tangent(s.w, s.delta, 0.05, refactor=True)[nc.problem.index.H_C, 0])  # noqa: E731
    assert slope(near) > 100 * slope(before)
    r = nc.solve(near.w, d_f + 1e-4, 0.05)
    assert not r.converged
    # gamma steepens towards the fold
    slopes = np.diff(c.gamma) / np.diff(c.delta)
    assert slopes[-1] > 5 * slopes[0]


def test_no_fold_at_small_thickness():
    c = trace_limit_curve(0.01, delta_min=0.3, points=4)
    assert c.folds == () and "cap" in c.delta_end_reason


def test_folds_over_tau_range():
    """Whole range tau in [0, 0.05]: where the family folds (README table)."""
    found = {}
    for tau in np.round(np.arange(0, 0.0501, 0.005), 4):
        c = trace_limit_curve(float(tau), delta_min=0.3, points=3)
        found[float(tau)] = c.folds
        for f in c.folds:
            assert 0.45 < f.delta < 0.5 and f.gamma > c.gamma[0]
    assert all(found[t] == () for t in (0.0, 0.005, 0.01, 0.015, 0.02))
    assert all(len(found[t]) == 1 for t in (0.025, 0.03, 0.035, 0.04, 0.045, 0.05))
    # the fold moves to smaller overlaps as the strip gets thicker
    d = [found[t][0].delta for t in (0.025, 0.03, 0.035, 0.04, 0.045, 0.05)]
    assert np.all(np.diff(d) < 0)


def test_energy_criterion_at_zero_thickness():
    c = trace_limit_curve(0.0, delta_max=0.4, points=5, criterion="energy")
    p = trace_limit_curve(0.0, delta_max=0.4, points=5, criterion="paper")
    assert c.criterion == "energy"
    # at tau = 0, gamma_energy = u_A(s1)^2 = (2/3) gamma_paper
    np.testing.assert_allclose(c.gamma, 2.0 / 3.0 * p.gamma, rtol=1e-8)
    _assert_matches_cold(c, indices=[2, 4])
    t = trace_limit_curve(0.03, delta_max=0.4, points=4, criterion="energy")
    assert t.criterion == "energy"
    _assert_matches_cold(t)


def test_csv_round_trip_is_exact(tmp_path):
    a = trace_limit_curve(0.0, delta_max=0.3, points=5)
    b = trace_limit_curve(0.05, delta_min=0.4, points=4)  # ends at a fold
    path = tmp_path / "c.csv"
    a.to_csv(path)
    r = LimitCurve.from_csv(path)
    for name in ("delta", "gamma", "s1", "s2", "H_C", "residual", "iterations", "fold"):
        np.testing.assert_array_equal(getattr(r, name), getattr(a, name))
    assert r.metadata() == a.metadata() and r.corrector == a.corrector
    text = path.read_text()
    assert "criterion: paper" in text and "G_c L^2/K" in text and "Delta/L" in text
    write_curves_csv([a, b], path)
    ra, rb = read_curves_csv(path)
    assert rb.metadata() == b.metadata() and rb.fold[-1]
    np.testing.assert_array_equal(rb.gamma, b.gamma)
    assert LimitCurve.from_csv(path, tau=0.05).delta_end == b.delta_end
    with pytest.raises(ValueError, match="2 curves matching"):
        LimitCurve.from_csv(path)
    bad = tmp_path / "bad.csv"
    lines = text.splitlines()
    lines[-2] = lines[-2].replace(",", ",x", 1)
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"line {len(lines) - 1}"):
        read_curves_csv(bad)


def test_parallel_jobs_identical_to_serial():
    kw = dict(delta_max=0.2, points=4)
    serial = trace_limit_curves([0.0, 0.03], jobs=1, **kw)
    parallel = trace_limit_curves([0.0, 0.03], jobs=2, **kw)
    for s, p in zip(serial, parallel):
        assert s.tau == p.tau
        for name in ("delta", "gamma", "s1", "s2", "H_C", "residual", "iterations", "fold"):
            np.testing.assert_array_equal(getattr(s, name), getattr(p, name))


def test_other_mesh_and_inputs():
    c = trace_limit_curve(0.02, delta_max=0.2, points=3, mesh=Mesh(10, 5))
    assert c.mesh == Mesh(10, 5)
    for kwargs, msg in [
        (dict(tau=-0.1), "tau"),
        (dict(tau=0.0, points=1), "points"),
        (dict(tau=0.0, delta_min=0.3, delta_max=0.2), "delta_max"),
        (dict(tau=0.03, delta_max=0.49), "delta must be below"),
        (dict(tau=0.0, criterion="bogus"), "criterion"),
        (dict(tau=float("nan")), "tau"),
    ]:
        with pytest.raises(ValueError, match=msg):
            trace_limit_curve(**kwargs)
    with pytest.raises(ValueError, match="jobs"):
        trace_limit_curves([0.0], jobs=0)


def test_cli_curve(tmp_path, capsys):
    from atl_ocp.cli import main

    out, png, data = tmp_path / "c.csv", tmp_path / "s.png", tmp_path / "e.csv"
    data.write_text("delta,gamma,outcome\n0.1,40,equilibrium\n0.2,20,unravel\n0.3,80,overhang\n")
    rc = main(["curve", "--tau", "0", "0.03", "--points", "4", "--delta-max", "0.3", "--out", str(out),
               "--plot", str(png), "--data", str(data), "--no-progress"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "tau=0.03 (paper): end: requested delta_max" in text and "folds: none" in text
    curves = read_curves_csv(out)
    assert [c.tau for c in curves] == [0.0, 0.03] and png.stat().st_size > 1000
    rc = main(["curve", "--tau", "0.01", "--points", "3", "--delta-max", "0.3", "--criterion", "paper", "energy",
               "--out", str(out), "--plot", str(png), "--no-progress"])
    two = read_curves_csv(out)
    assert rc == 0 and [c.criterion for c in two] == ["paper", "energy"]
    assert len(two[0]) == len(two[1]) == 3 and np.all(two[1].gamma < two[0].gamma)
    assert LimitCurve.from_csv(out, tau=0.01, criterion="energy").criterion == "energy"
    capsys.readouterr()
    data.write_text("delta,gamma,outcome\n0.1,40,equilibrium\n0.2,20,exploded\n")
    assert main(["curve", "--points", "4", "--data", str(data), "--out", str(out), "--plot", str(png)]) == 2
    err = capsys.readouterr().err
    assert "row 2 (line 3)" in err and "exploded" in err and "Traceback" not in err
    assert main(["curve", "--tau", "0.3", "--out", str(out), "--plot", str(png)]) == 2
    assert main(["curve", "--points", "1", "--out", str(out), "--plot", str(png)]) == 2
    assert main(["curve", "--out", str(tmp_path / "no" / "c.csv")]) == 2


def test_energy_criterion_is_nan_at_a_fold_and_grows_towards_it():
    # at tau = 0.05 the curve ends at the fold; the energy release rate diverges there
    c = trace_limit_curve(0.05, delta_min=0.44, points=3, criterion="energy")
    assert c.fold[-1] and math.isnan(c.gamma[-1]) and math.isnan(c.folds[0].gamma) and "diverges" in c.folds[0].note
    assert np.all(np.isfinite(c.gamma[:-1])) and np.all(c.gamma[:-1] > 0)
    d_f = c.delta[-1]
    near = [trace_limit_curve(0.05, delta_min=0.44, delta_max=d_f - e, points=2, criterion="energy").gamma[-1]
            for e in (1e-3, 1e-5)]
    assert near[1] > 10 * near[0] > 0  # like (delta_fold - delta)^(-1/2): a factor 10 over 1e-3 -> 1e-5
    p = trace_limit_curve(0.05, delta_min=0.44, points=3, criterion="paper")
    assert np.all(np.isfinite(p.gamma)) and p.fold[-1]
    # the figure marks both folds: an x on the paper's curve, a vertical line where the energy criterion diverges
    import matplotlib.pyplot as plt

    from atl_ocp.plotting.state import draw_state_space

    fig, ax = plt.subplots()
    draw_state_space(ax, [p, c])
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert "fold, $t/L$ = 0.05" in labels and "fold, $t/L$ = 0.05 (energy diverges)" in labels
    vline = ax.get_lines()[labels.index("fold, $t/L$ = 0.05 (energy diverges)")]
    assert vline.get_xdata()[0] == pytest.approx(d_f)
    plt.close(fig)


def test_long_steps_with_halving_match_cold_solves():
    # requested points further apart than max_step: sub-steps, a failed step and halving; the last sub-step
    # must land on the target (no sliver of a step feeding the Hermite predictor) and every point must be
    # the loop of its own delta (regression: a failed compiled step once returned the previous point's loop)
    for lo, hi in ((0.05, 0.19), (0.045, 0.185)):
        c = trace_limit_curve(0.03, delta_min=lo, delta_max=hi, points=3, options=ContinuationOptions(max_step=0.1))
        _assert_matches_cold(c)


def test_newton_respects_a_tighter_constraint_tolerance():
    tol = Tolerance(ipopt=1e-6, constraints=1e-9)
    sol = solve_loop(0.2, 0.03, tolerance=tol)
    for d in np.linspace(0.21, 0.3, 4):
        sol = solve_loop(float(d), 0.03, guess=sol, tolerance=tol)
        assert sol.residual <= tol.residual and np.max(np.abs(loop_problem(sol.mesh).residual(sol.w, d, 0.03))) <= 1e-9


def test_no_sliver_steps_and_hermite_only_for_short_extrapolation(monkeypatch):
    from atl_ocp.solving.loop.continuation import _Natural

    seen = []
    orig = _Natural.step

    def step(self, sol, dw, delta):
        seen.append(delta - sol.delta)
        return orig(self, sol, dw, delta)

    monkeypatch.setattr(_Natural, "step", step)
    trace_limit_curve(0.03, delta_min=0.05, delta_max=0.19, points=3, options=ContinuationOptions(max_step=0.1))
    assert min(seen) > 1e-6, seen  # every sub-step lands on its target, none leaves a sliver behind
    # a predictor built on an interval one rounding step wide falls back on the tangent, not a blown-up cubic
    nat = _Natural.__new__(_Natural)

    class Point:
        delta, w = 0.12, np.zeros(3)

    nat._reset_history()
    nat._push(0.12 - 1e-17, np.ones(3), np.zeros(3))
    nat._push(0.12, np.zeros(3), np.ones(3))
    np.testing.assert_allclose(nat.predict(Point(), np.ones(3), 0.19), 0.07 * np.ones(3))


def test_predictor_is_the_quintic_hermite_on_equal_steps_and_the_cubic_otherwise():
    from atl_ocp.ocp.collocation import lagrange_basis
    from atl_ocp.solving.loop.continuation import _Natural, _hermite_weights

    def cubic(d0, d1, d):  # the cubic Hermite through (d0, d1) of f, at d
        a, b = _hermite_weights([d0, d1], d)
        return a[0] * f(d0) + b[0] * df(d0) + a[1] * f(d1) + b[1] * df(d1)

    rng = np.random.default_rng(2)
    c = rng.standard_normal((6, 4))
    f = lambda d: sum(c[k] * d**k for k in range(6))  # noqa: E731
    df = lambda d: sum(k * c[k] * d ** (k - 1) for k in range(1, 6))  # noqa: E731
    a, b = _hermite_weights([0.1, 0.12, 0.14], 0.16)
    exact = sum(a[i] * f(x) + b[i] * df(x) for i, x in enumerate([0.1, 0.12, 0.14]))
    np.testing.assert_allclose(exact, f(0.16), rtol=1e-11, atol=1e-12)  # exact for quintics

    class Point:
        delta, w = 0.14, f(0.14)

    nat = _Natural.__new__(_Natural)
    nat._reset_history()
    for x in (0.1, 0.12, 0.14):  # three points: the quintic Hermite through them
        nat._push(x, f(x), df(x))
    np.testing.assert_allclose(nat.predict(Point(), df(0.14), 0.16), f(0.16), rtol=1e-10, atol=1e-11)
    assert not nat.tangent_free
    # six points known: the quintic through them, no tangent needed (the tangents pushed are None); nine
    # pushed, so the ring of six has wrapped and its rows are out of order; two steps, each predicted twice
    # (the second time from the cached weights)
    nat._reset_history()
    for x in (-0.02, 0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14):
        nat._push(x, f(x), None)
    assert nat.slots != sorted(nat.slots)
    for target in (0.16, 0.15, 0.16, 0.15):
        np.testing.assert_allclose(nat.predict(Point(), None, target), f(target), rtol=1e-10, atol=1e-11)
        assert nat.tangent_free
    # six points so unevenly spaced that their extrapolation would amplify errors: Hermite instead
    nat._reset_history()
    xs = (0.1, 0.1001, 0.1002, 0.1003, 0.1004, 0.14)
    assert np.sum(np.abs(lagrange_basis(np.array(xs), 0.18)[0][0])) > 256
    for x in xs:
        nat._push(x, f(x), df(x))
    np.testing.assert_allclose(nat.predict(Point(), df(0.14), 0.18), cubic(0.1004, 0.14, 0.18), rtol=1e-13)
    assert not nat.tangent_free
    # unequal steps: the cubic through the last two points
    nat._reset_history()
    for x in (0.05, 0.12, 0.14):
        nat._push(x, f(x), df(x))
    np.testing.assert_allclose(nat.predict(Point(), df(0.14), 0.16), cubic(0.12, 0.14, 0.16), rtol=1e-13)


def test_arclength_and_natural_corrector_meet_the_constraint_tolerance():
    # an IPOPT tolerance looser than the constraint tolerance: the fold point is still certified
    c = trace_limit_curve(0.03, delta_min=0.3, points=3, tolerance=Tolerance(ipopt=1e-6))
    assert c.folds and c.folds[0].gamma == pytest.approx(950.676, rel=1e-5) and c.folds[0].note == ""
    tight = trace_limit_curve(0.03, delta_max=0.45, points=40, tolerance=Tolerance(constraints=1e-11))
    assert all(k == "newton" for k in tight.corrector[1:])  # no point needed the IPOPT fallback


def test_family_ending_at_delta_min_raises():
    with pytest.raises(ContinuationError, match="within"):
        trace_limit_curve(0.05, delta_min=0.4734266, points=3)


def test_ipopt_corrector_agrees_with_newton():
    opts = ContinuationOptions(corrector="ipopt")
    a = trace_limit_curve(0.03, delta_max=0.3, points=6, options=opts)
    b = trace_limit_curve(0.03, delta_max=0.3, points=6)
    assert all(k == "ipopt" for k in a.corrector[1:]) and all(k == "newton" for k in b.corrector[1:])
    np.testing.assert_allclose(a.gamma, b.gamma, rtol=1e-10)
