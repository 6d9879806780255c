"""Newton correctors: the compiled certified step against the SuperLU path, and the Hermite predictor."""

import numpy as np
import pytest

from atl_ocp import Mesh, solve_loop
from atl_ocp.ocp.predictor import hermite_weights as _hermite_weights
from atl_ocp.ocp.newton import NewtonCorrector, NewtonOptions
from atl_ocp.problems.loop import loop_problem


@pytest.mark.parametrize("delta, tau", [(0.1, 0.0), (0.3, 0.03), (0.44, 0.03)])
def test_certified_step_agrees_with_superlu_newton(delta, tau):
    mesh = Mesh(8, 5)
    P = loop_problem(mesh)
    base = solve_loop(delta - 0.01, tau, mesh=mesh)
    nc = NewtonCorrector(P)
    guess = base.w  # a point 0.01 away in delta: several Newton steps
    a = nc.solve(guess, delta, tau)
    b = nc.solve_certified(guess, delta, tau)
    assert a.converged and b.converged and b.iterations >= 2
    assert np.max(np.abs(a.w - b.w) / np.maximum(1.0, np.abs(a.w))) < 1e-9
    # its certificate is that of the returned iterate
    ode, viol = P.certify(b.w, delta, tau)
    np.testing.assert_allclose(b.ode, ode, rtol=1e-12, atol=0)
    assert b.violation == pytest.approx(viol, rel=1e-9, abs=1e-14) and b.violation <= 1e-10
    # the tangent is dw/d delta of the family at the iterate before the last, one Newton step from the
    # solution: as good as a predictor needs; from the solution itself it is the tangent there
    t = nc.tangent(b.w, delta, tau, refactor=True)[:, 0]
    assert np.max(np.abs(b.tangent - t)) <= 1e-4 * np.max(np.abs(t))
    again = nc.solve_certified(b.w, delta, tau)
    assert again.iterations == 1 and np.max(np.abs(again.tangent - t)) <= 1e-9 * np.max(np.abs(t))
    # and matches a central difference of solved loops
    e = 1e-5
    wp = nc.solve(b.w + e * t, delta + e, tau).w
    wm = nc.solve(b.w - e * t, delta - e, tau).w
    assert np.max(np.abs((wp - wm) / (2 * e) - b.tangent)) <= 1e-5 * np.max(np.abs(t))


def test_certified_newton_reports_failure_without_raising():
    P = loop_problem(Mesh(8, 5))
    s = solve_loop(0.2, 0.0, mesh=P.mesh)
    nc = NewtonCorrector(P, NewtonOptions(max_iter=1))
    r = nc.solve_certified(s.w, 0.45, 0.03)  # far away: one step does not converge
    assert not r.converged and r.reason == "max_iter" and r.iterations == 1
    w = s.w.copy()
    w[3] = np.nan
    r = nc.solve_certified(w, 0.2, 0.0)
    assert not r.converged and r.reason == "non-finite residual"


def test_hermite_predictor_is_exact_for_cubics():
    rng = np.random.default_rng(0)
    c = rng.standard_normal((4, 5))
    f = lambda d: c[0] + c[1] * d + c[2] * d**2 + c[3] * d**3  # noqa: E731
    df = lambda d: c[1] + 2 * c[2] * d + 3 * c[3] * d**2  # noqa: E731
    d0, d1 = 0.2, 0.23
    for d in (0.24, 0.26, 0.3):
        a, b = _hermite_weights([d0, d1], d)
        np.testing.assert_allclose(a[0] * f(d0) + b[0] * df(d0) + a[1] * f(d1) + b[1] * df(d1), f(d), rtol=1e-12,
                                   atol=1e-13)


def test_failed_evaluation_never_returns_the_previous_result():
    """A compiled step whose linear solve fails reports non-finite values, not the last call's buffers."""
    P = loop_problem(Mesh(8, 5))
    s = solve_loop(0.2, 0.0, mesh=P.mesh)
    assert P.certified_step(s.w, 0.2, 0.0)[3] < 1e-10  # a converged call fills the buffers
    for bad in (np.zeros(P.n), s.w * 1e30):  # singular Jacobian; QR fails on huge values
        w_new, t, ode, viol = P.certified_step(bad, 0.3, 0.0)
        assert np.isinf(viol) and np.all(np.isinf(ode)) and np.all(np.isnan(w_new))
        r = NewtonCorrector(P).solve_certified(bad, 0.3, 0.0)
        assert not r.converged and r.reason == "non-finite residual"


def test_tangent_never_uses_another_points_factorisation():
    P = loop_problem(Mesh(8, 5))
    nc = NewtonCorrector(P)
    a = solve_loop(0.11, 0.03, mesh=P.mesh)
    b = solve_loop(0.4, 0.03, mesh=P.mesh)
    fresh = nc.tangent(b.w, 0.4, 0.03, refactor=True)
    r = nc.solve(a.w, 0.115, 0.03)  # a few steps from a: keeps an LU near delta = 0.115
    assert r.converged and r.factorisations >= 1
    np.testing.assert_allclose(nc.tangent(b.w, 0.4, 0.03), fresh, rtol=1e-10, atol=1e-10 * np.max(np.abs(fresh)))


def test_step_without_tangent_is_bitwise_the_tangent_free_function():
    """``certified_step(tangent=False)`` calls the tangent step and drops the tangent: the same numbers as the
    tangent-free compiled step, bit for bit (so a process loads one compiled step)."""
    import numpy as np

    from atl_ocp.solving.loop.solve import DEFAULT_MESH, loop_problem, solve_loop

    problem = loop_problem(DEFAULT_MESH)
    sol = solve_loop(0.2, 0.03)
    w = sol.w + 1e-4 * np.random.default_rng(7).standard_normal(problem.n)
    w_new, t, ode, viol = problem.certified_step(w, 0.2, 0.03, tangent=False)
    assert t is None
    plain = [np.asarray(x, dtype=float).ravel() for x in problem.step_function(0, False)(w, [0.2, 0.03])]
    assert np.array_equal(w_new, plain[0]) and np.array_equal(ode, plain[1]) and viol == plain[2][0]
    w_t, t, ode_t, viol_t = problem.certified_step(w, 0.2, 0.03, tangent=True, k=0)
    assert np.array_equal(w_t, w_new) and t is not None and np.all(np.isfinite(t))


def test_reused_lu_converges_to_the_same_point_or_is_undone():
    # reuse_lu: the first step of a solve uses the last solve's LU (a neighbouring point of a curve); the
    # same stopping rule, so the same solution to within it; a kept LU that does not contract is undone
    mesh = Mesh(8, 5)
    P = loop_problem(mesh)
    base = solve_loop(0.2, 0.0, mesh=mesh)
    fresh = NewtonCorrector(P)
    kept = NewtonCorrector(P, NewtonOptions(reuse_lu=True))
    t = fresh.tangent(base.w, 0.2, 0.0, refactor=True)[:, 0]
    guess = lambda d: base.w + (d - 0.2) * t  # noqa: E731  (the tangent predictor)
    assert kept.solve(guess(0.2001), 0.2001, 0.0).factorisations == 1  # its LU is kept (the step contracted)
    a = fresh.solve(guess(0.2002), 0.2002, 0.0)
    b = kept.solve(guess(0.2002), 0.2002, 0.0)
    assert a.converged and b.converged and a.factorisations == 1 and b.factorisations == 0
    assert np.max(np.abs(a.w - b.w) / np.maximum(1.0, np.abs(a.w))) < 1e-9
    # far away the kept LU does not contract: its step is undone, the Jacobian factorised, and the solution
    # is the fresh corrector's
    far = solve_loop(0.3, 0.0, mesh=mesh)
    c = fresh.solve(far.w, 0.31, 0.0)
    d = kept.solve(far.w, 0.31, 0.0)
    assert c.converged and d.converged and d.factorisations == c.factorisations
    assert np.max(np.abs(c.w - d.w) / np.maximum(1.0, np.abs(c.w))) < 1e-9


def test_a_non_finite_jacobian_is_refused_before_superlu():
    """SuperLU may crash the process on inf or NaN (seen: a segmentation fault from a diverged Wunderlich start);
    the corrector checks the matrix first and reports the failure as a step that did not converge."""
    import scipy.sparse as sps

    from atl_ocp.ocp.newton import NON_FINITE, check_finite

    J = sps.csc_matrix(np.array([[1.0, 0.0], [0.0, 2.0]]))
    check_finite(J)  # a finite matrix passes
    for bad in (np.inf, np.nan):
        J.data[1] = bad
        with pytest.raises(RuntimeError, match=NON_FINITE):
            check_finite(J)
    mesh = Mesh(8, 5)
    nc = NewtonCorrector(loop_problem(mesh))
    w = solve_loop(0.2, 0.0, mesh=mesh).w.copy()
    nc.jacobian = lambda w, *p: sps.csc_matrix(np.full((len(w), len(w)), np.inf))  # a diverged iterate's
    res = nc.solve(w + 1e-3, 0.2, 0.0)
    assert not res.converged and res.reason.startswith(NON_FINITE)
