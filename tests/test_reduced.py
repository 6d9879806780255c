"""The Newton system without quadrature states: exactly the full system's conditions, same solutions."""

import numpy as np
import pytest

from atl_ocp import Mesh, model, solve_loop
from atl_ocp.problems.loop import loop_problem
from atl_ocp.ocp.reduced import quadrature_states


def test_quadrature_states_are_those_no_derivative_depends_on():
    import casadi as ca

    assert quadrature_states(lambda z: model.rhs_A(z, 0.03, lib=ca), 8) == (0, 1, 6, 7)  # x, y, s_C, s_I
    assert quadrature_states(lambda z: model.rhs_B(z, lib=ca), 6) == (0, 1)  # x, y


@pytest.mark.parametrize("mesh", [Mesh(3, 8), Mesh(5, 4, "radau")])
def test_reduced_conditions_are_the_full_conditions_at_the_expanded_vector(mesh):
    """At any reduced vector (not a solution), the expanded vector satisfies every eliminated defect and the
    reduced conditions are the remaining full conditions, row for row."""
    P = loop_problem(mesh)
    R = P.reduced
    assert R.n == P.n - sum(len(q) * mesh.intervals * mesh.degree for q in R.quadrature.values())
    s = solve_loop(0.25, 0.03, mesh=Mesh(12, 5))
    from atl_ocp.solving.loop.solve import transfer_vector

    w0 = transfer_vector(loop_problem(s.mesh), s.w, P)
    rng = np.random.default_rng(1)
    p = np.array([0.27, 0.04])
    for scale in (0.0, 1e-3, 1e-1):
        v = w0[R.select] * (1 + scale * rng.standard_normal(R.n))
        w, _, g_e = R.expand(v, p, np.zeros(R.n))
        w = np.asarray(w).ravel()
        np.testing.assert_allclose(np.asarray(g_e).ravel(), np.asarray(R.system(v, p)[0]).ravel(), rtol=1e-14, atol=1e-14)
        np.testing.assert_array_equal(w[R.select], v)  # the kept unknowns are copied
        g_full = np.asarray(P.g(w, p)).ravel()
        g_red = np.asarray(R.system(v, p)[0]).ravel()
        # round-off of a condition: 1e-15 of its largest term, |w| |C| / h (the differentiation matrix)
        eps = 1e-15 * np.max(np.abs(w)) * np.abs(P.A.C).sum(axis=0).max() * mesh.intervals
        # the reduced conditions are the full ones at their rows, value for value (sign included) ...
        assert len(set(R.rows.tolist())) == R.n
        np.testing.assert_allclose(g_full[R.rows], g_red, rtol=0, atol=eps)
        # ... and the eliminated ones hold to round-off
        others = np.setdiff1d(np.arange(P.n), R.rows)
        assert len(others) == P.n - R.n and np.max(np.abs(g_full[others])) <= eps


def test_reduced_and_full_newton_steps_reach_the_same_solution():
    P = loop_problem(Mesh(3, 8))
    a = solve_loop(0.30, 0.03, mesh=P.mesh)
    p = np.array([0.32, 0.03])
    ends = []
    for step in (P.newton_step, P.newton_step_full):
        w = a.w.copy()
        for _ in range(6):
            out = step(w, p)
            w = np.asarray(out[0]).ravel()
        assert float(out[3]) < 1e-10
        ends.append((w, np.asarray(out[1]).ravel()))
    (wr, tr), (wf, tf) = ends
    assert np.max(np.abs(wr - wf) / np.maximum(1.0, np.abs(wf))) < 1e-10
    # the tangents at the solution agree: the reduced one is expanded to every entry of w
    assert np.max(np.abs(tr - tf)) <= 1e-8 * np.max(np.abs(tf))
    # and the reduced step is certified on the full system
    ode, viol = P.certify(wr, 0.32, 0.03)
    assert viol < 1e-10 and max(ode) < 1e-4
