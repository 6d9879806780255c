"""The fold continued in two parameters lands on the folds found by one-parameter exploration."""

from __future__ import annotations

import numpy as np
import pytest

from atl_ocp import solve_loop
from atl_ocp.ocp.engine import follow
from atl_ocp.solving.loop.continuation import loop_start
from atl_ocp.ocp.folds import fold_curve
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solve import DEFAULT_MESH


def _fold(tau):
    P = loop_problem(DEFAULT_MESH)
    s = solve_loop(0.3, tau)
    ex = follow(P, loop_start(s), "delta", method="arclength", bounds=(0.0, 0.4999), stop_at_fold=True)
    return P, (ex.folds[0].value, ex.folds[0].w)


def test_fold_curve_from_tau_003_reaches_the_fold_at_tau_005():
    P, (d03, w03) = _fold(0.03)
    _, (d05, _) = _fold(0.05)
    fc = fold_curve(P, w03, (d03, 0.03), "delta", "tau", j_max=0.05)
    assert fc.end == "tau reached 0.05"
    assert fc.values[-1, 1] == pytest.approx(0.05, abs=1e-12)
    assert fc.values[-1, 0] == pytest.approx(d05, abs=1e-8)  # the independent one-parameter fold
    assert np.all(fc.test_function <= 1e-8) and np.all(fc.residual <= 1e-4)
    assert np.all(np.diff(fc.values[:, 0]) < 0)  # thicker strips fold at smaller overlaps here


def test_fold_curve_refuses_a_point_that_is_not_a_fold():
    P = loop_problem(DEFAULT_MESH)
    s = solve_loop(0.3, 0.03)
    with pytest.raises(ValueError, match="not a fold point"):
        fold_curve(P, s.w, (0.3, 0.03), "delta", "tau", j_max=0.05)


@pytest.mark.slow
def test_loop_fold_curve_from_0021_has_a_cusp():
    from atl_ocp.solving.loop.folds import trace_fold_curve

    fc = trace_fold_curve(0.021)
    assert fc.tau[0] == pytest.approx(0.021) and len(fc.turning_tau) == 1
    assert 0.055 < fc.turning_tau[0] < 0.06 and fc.delta.min() > 0.46


def test_the_fold_curve_goes_into_the_curves_csv_and_back(tmp_path):
    """``atl curve --folds`` writes the fold curve's points to its CSV (criterion ``fold``); both read back exactly."""
    from atl_ocp.ocp.tolerance import Tolerance as Tol
    from atl_ocp import trace_limit_curve
    from atl_ocp.solving.loop.curves import read_curves_csv, read_fold_curve_csv, write_curves_csv
    from atl_ocp.solving.loop.folds import LoopFoldCurve

    c = trace_limit_curve(0.03, delta_max=0.2, points=4)
    rng = np.random.default_rng(3)
    m = 5
    f = LoopFoldCurve(delta=rng.random(m), tau=np.linspace(0.021, 0.05, m), gamma=rng.random(m) * 1e3,
                      s1=rng.random(m), s2=rng.random(m), H_C=rng.random(m), beyond_cap=np.zeros(m, bool),
                      residual=rng.random(m) * 1e-6, intervals=np.array([12, 12, 24, 24, 48]), end="tau reached 0.05",
                      turning_tau=(0.04,), start=1, mesh=DEFAULT_MESH, tolerance=Tol(), elapsed=1.0)
    path = tmp_path / "c.csv"
    write_curves_csv([c], path, fold_curve=f)
    (back,) = read_curves_csv(path)
    assert np.array_equal(back.delta, c.delta) and np.array_equal(back.gamma, c.gamma)
    got = read_fold_curve_csv(path)
    for k in ("tau", "delta", "gamma", "s1", "s2", "H_C", "residual", "intervals"):
        assert np.array_equal(got[k], getattr(f, k)), k
    assert got["end"] == f.end and got["turning_tau"] == (0.04,) and got["start"] == 1
    write_curves_csv([c], path)
    assert len(read_fold_curve_csv(path)["tau"]) == 0
