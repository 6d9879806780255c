"""Single-loop solver: identities, limits, convergence, warm starts, certificate, inputs."""

import math

import numpy as np
import pytest

from atl_ocp import Mesh, SolveError, Tolerance, max_overlap, solve_loop
from atl_ocp.problems.loop import loop_problem
from atl_ocp.physics.loop import STATES_A, STATES_B
from atl_ocp.solving.loop.solve import ode_residual, ode_residual_detail


@pytest.mark.parametrize("delta", [0.001, 0.01, 0.1, 0.25, 0.4, 0.49])
def test_zero_thickness_identities(delta):
    s = solve_loop(delta, 0.0)
    assert abs(s.s1 - delta) < 1e-9
    assert abs(s.s2 - (1 - delta)) < 1e-9
    assert abs(s.u_B_s1 - 2 * s.u_A_s1) < 1e-9 * abs(s.u_B_s1)
    assert s.residual <= s.tolerance.residual
    # the paper's criterion from the fields at s1
    assert s.gamma_paper == pytest.approx(0.5 * (s.u_B_s1**2 - s.u_A_s1**2), rel=1e-14)


def test_cold_start_whole_range_tau0():
    for delta in np.linspace(0.001, 0.49, 12):
        s = solve_loop(float(delta))
        assert s.residual <= s.tolerance.residual
        assert 0 < s.s1 < s.s2 < 1


def test_limit_small_overlap():
    ds = np.array([0.002, 0.004, 0.006, 0.008, 0.010])
    g = np.array([solve_loop(d).gamma_paper for d in ds])
    g0 = np.polyval(np.polyfit(ds, g, 3), 0.0)
    assert abs(g0 / (1.5 * math.pi**2) - 1) < 1e-5


def test_limit_half_overlap():
    eps = np.array([0.0002, 0.0004, 0.0006, 0.0008, 0.0010])
    g = np.array([solve_loop(0.5 - e).gamma_paper for e in eps])
    g0 = np.polyval(np.polyfit(eps, g, 3), 0.0)
    assert abs(g0 / (24 * math.pi**2) - 1) < 1e-5


def test_limit_curvatures():
    # delta -> 0: u_A -> pi, u_B -> 2 pi; delta -> 1/2: 4 pi and 8 pi
    s = solve_loop(1e-4)
    assert s.u_A_s1 == pytest.approx(math.pi, rel=2e-3)
    s = solve_loop(0.5 - 1e-4)
    assert s.u_A_s1 == pytest.approx(4 * math.pi, rel=2e-3)


@pytest.mark.parametrize("scheme,degree", [("legendre", 2), ("legendre", 3), ("radau", 2)])
def test_convergence_order(scheme, degree):
    delta, tau = 0.2, 0.03
    ref = solve_loop(delta, tau, mesh=Mesh(48, 6))
    loose = Tolerance(residual=1.0)  # the coarse meshes are meant to be inaccurate
    errs_g, errs_s1 = [], []
    Ns = [4, 8, 16]
    for N in Ns:
        s = solve_loop(delta, tau, mesh=Mesh(N, degree, scheme), guess=ref, tolerance=loose)
        errs_g.append(abs(s.gamma_paper - ref.gamma_paper) / ref.gamma_paper)
        errs_s1.append(abs(s.s1 - ref.s1))
    expected = Mesh(4, degree, scheme).order
    for errs in (errs_g, errs_s1):
        orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        # the observed order on the finest pair is within 0.6 of the theory
        assert abs(orders[-1] - expected) < 0.6, (errs, orders)


def test_warm_start_same_answer_fewer_iterations():
    cold = solve_loop(0.201, 0.03)
    neighbour = solve_loop(0.2, 0.03)
    warm = solve_loop(0.201, 0.03, guess=neighbour)
    assert warm.iterations < cold.iterations
    assert warm.gamma_paper == pytest.approx(cold.gamma_paper, rel=1e-10)
    assert warm.s1 == pytest.approx(cold.s1, abs=1e-11)
    assert warm.H_C == pytest.approx(cold.H_C, rel=1e-10)


def test_warm_start_across_meshes():
    a = solve_loop(0.3, 0.01)
    b = solve_loop(0.3, 0.01, mesh=Mesh(24, 5), guess=a)
    assert b.gamma_paper == pytest.approx(a.gamma_paper, rel=1e-9)


def test_residual_is_independent_check():
    s = solve_loop(0.2, 0.03)
    P = loop_problem(s.mesh)
    # the certificate is compiled (LoopProblem.certify); the NumPy evaluation agrees to round-off
    assert ode_residual(P, s.w, s.tau) <= s.residual * (1 + 1e-9) and s.residual <= s.tolerance.residual
    # perturbing the solution is seen by the fine-grid residual
    w = s.w.copy()
    w[P.A.point(3, 2)][5] += 1e-3
    assert ode_residual(P, w, s.tau) > 10 * s.residual


@pytest.mark.parametrize("delta, tau", [(0.2, 0.0), (0.45, 0.03)])
def test_compiled_certificate_matches_numpy(delta, tau):
    s = solve_loop(delta, tau, mesh=Mesh(8, 5))
    P = loop_problem(s.mesh)
    rng = np.random.default_rng(1)
    for scale in (0.0, 1e-6, 1e-2):
        w = s.w + scale * rng.standard_normal(P.n)
        ode, viol = P.certify(w, delta, tau)
        ref, where = ode_residual_detail(P, w, tau)
        names = [f"region A, {n}" for n in STATES_A] + [f"region B, {n}" for n in STATES_B]
        assert ode.max() == pytest.approx(ref, rel=1e-9) and names[int(np.argmax(ode))] == where
        assert viol == pytest.approx(np.max(np.abs(P.residual(w, delta, tau))), rel=1e-12)
    w = s.w.copy()
    w[P.B.point(2, 1)][3] = np.nan
    ode, viol = P.certify(w, delta, tau)
    assert np.all(np.isinf(ode)) and np.isinf(viol)


def test_impossible_requests_raise():
    with pytest.raises(SolveError) as ei:
        solve_loop(0.2, 0.0, tolerance=Tolerance(residual=1e-13))
    msg = str(ei.value)
    assert "delta=0.2" in msg and "tau=0" in msg and "status" in msg and "residual" in msg
    with pytest.raises(SolveError):
        solve_loop(0.3, 0.03, mesh=Mesh(1, 1))


@pytest.mark.parametrize(
    "delta,tau",
    [(0.0, 0.0), (0.5, 0.0), (-0.1, 0.0), (0.7, 0.0), (float("nan"), 0.0), (float("inf"), 0.0),
     (0.1, -0.01), (0.1, 0.3), (0.1, float("nan")), ("abc", 0.0), (0.1, None), (0.49, 0.03)],
)
def test_bad_inputs(delta, tau):
    with pytest.raises(ValueError) as ei:
        solve_loop(delta, tau)
    assert "must" in str(ei.value)


def test_max_overlap():
    assert max_overlap(0.0) == 0.5
    assert max_overlap(0.03) == pytest.approx(0.485)


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.03])
@pytest.mark.parametrize("delta", [0.01, 0.1, 0.3, 0.45])
def test_default_mesh_accuracy(delta, tau):
    s = solve_loop(delta, tau)
    f = solve_loop(delta, tau, mesh=s.mesh.refined(2), guess=s)
    assert abs(s.gamma_paper / f.gamma_paper - 1) < 1e-8


def test_fields_and_region_C():
    s = solve_loop(0.2, 0.03)
    # C is parallel to A at distance tau
    dist = np.hypot(s.C.x - s.A.x, s.C.y - s.A.y)
    assert np.allclose(dist, 0.03, atol=1e-12)
    assert s.C.s[0] == pytest.approx(s.s2, abs=1e-9)
    assert s.C.s[-1] == pytest.approx(1.0, abs=1e-9)
    # B starts where A ends and ends at C's start
    assert s.B.x[0] == pytest.approx(s.A.x[-1], abs=1e-9)
    assert (s.B.x[-1], s.B.y[-1]) == pytest.approx((s.C.x[0], s.C.y[0]), abs=1e-9)
    # energy equals an independent trapezoid quadrature of the sampled curvature
    eA = np.trapezoid(0.5 * s.A.u**2 + 0.5 * s.A.u**2 / (1 + s.tau * s.A.u), s.A.s)
    eB = np.trapezoid(0.5 * s.B.u**2, s.B.s)
    assert s.energy == pytest.approx(eA + eB, rel=1e-4)


def test_mesh_refined_when_residual_too_large():
    # a thick loop with a sharply curved region B: the default mesh converges but its
    # fine-grid residual is above tolerance; solve_loop doubles the mesh and says so
    with pytest.raises(SolveError) as ei:
        solve_loop(0.18, 0.2, mesh=Mesh())
    assert "ODE residual" in str(ei.value)
    s = solve_loop(0.18, 0.2)
    assert s.mesh.intervals > Mesh().intervals
    assert s.residual <= s.tolerance.residual


def test_cold_start_fallback_delta_homotopy_reaches_the_same_loop():
    # the fallback used when the circle guess fails: continuation in delta from delta = 0.2
    from atl_ocp.solving.loop.solve import _delta_homotopy

    P = loop_problem(Mesh())
    for delta in (0.001, 0.49):
        w, _lam, _status, _iters, ok, _viol = _delta_homotopy(P, delta, Tolerance())
        assert ok
        direct = solve_loop(delta)
        assert np.max(np.abs(w - direct.w)) < 1e-8


def test_ipopt_cold_newton_continuation_ipopt_fallback(monkeypatch):
    """IPOPT solves from the circle; continuation steps run Newton first, IPOPT when Newton fails; both agree."""
    from atl_ocp import solve as solve_mod
    from atl_ocp.ocp.newton import NewtonOptions

    mesh = Mesh(8, 5)
    cold = solve_loop(0.2, 0.0, mesh=mesh)  # IPOPT from the circle on the small cold mesh, then Newton on this one
    assert cold.status == "Newton: converged (from IPOPT on the 1 x 4 mesh: Solve_Succeeded)"
    direct = solve_loop(0.2, 0.0, mesh=mesh, solver="ipopt")  # IPOPT from the circle on this mesh
    assert direct.status == "Solve_Succeeded"
    assert np.max(np.abs(direct.w - cold.w) / np.maximum(1.0, np.abs(cold.w))) < 1e-9
    thick = solve_loop(0.2, 0.03, mesh=mesh)  # circle by IPOPT, then the homotopy in tau by Newton
    warm = solve_loop(0.21, 0.03, mesh=mesh, guess=thick)
    assert thick.status.startswith("Newton") and warm.status.startswith("Newton")
    only = solve_loop(0.2, 0.03, mesh=mesh, solver="ipopt")
    assert only.status.startswith("Solve_Succeeded")
    assert np.max(np.abs(only.w - thick.w) / np.maximum(1.0, np.abs(thick.w))) < 1e-9
    with pytest.raises(ValueError, match="solver must be"):
        solve_loop(0.2, 0.0, solver="newton")
    monkeypatch.setattr(solve_mod, "_cold_newton_options", lambda tol: NewtonOptions(max_iter=1))
    fallback = solve_loop(0.21, 0.03, mesh=mesh, guess=thick)
    assert fallback.status == "Solve_Succeeded" and fallback.gamma_paper == pytest.approx(warm.gamma_paper, rel=1e-10)
    # Newton failing on this mesh after the small-mesh cold solve: IPOPT from the small mesh's loop
    cold2 = solve_loop(0.2, 0.0, mesh=mesh)
    assert cold2.status == "Solve_Succeeded (from IPOPT on the 1 x 4 mesh: Solve_Succeeded)"
    assert np.max(np.abs(direct.w - cold2.w) / np.maximum(1.0, np.abs(cold2.w))) < 1e-9
    # and the small-mesh cold solve failing: IPOPT from the circle on this mesh
    real = solve_mod._solve_on
    monkeypatch.setattr(solve_mod, "_solve_on", lambda problem, *a, **k: (
        (np.full(problem.n, np.nan), None, "forced failure", 0, False, np.inf) if problem.mesh == solve_mod.COLD_MESH
        else real(problem, *a, **k)))
    cold3 = solve_loop(0.2, 0.0, mesh=mesh)
    assert cold3.status == "Solve_Succeeded"
    assert np.max(np.abs(direct.w - cold3.w) / np.maximum(1.0, np.abs(cold3.w))) < 1e-9
