"""The fold continued in two parameters lands on the folds found by one-parameter exploration."""

from __future__ import annotations

import numpy as np
import pytest

from atl_ocp import solve_loop
from atl_ocp.ocp.continuation import ContinuationOptions, explore
from atl_ocp.ocp.folds import fold_curve
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solve import DEFAULT_MESH


def _fold(tau):
    P = loop_problem(DEFAULT_MESH)
    s = solve_loop(0.3, tau)
    ex = explore(P, P.newton(), s.w, (0.3, tau), 0, ContinuationOptions(), Tolerance(), upper=0.4999)
    return P, ex.folds[0]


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
