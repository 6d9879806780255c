"""The ribbon loop: corrected Sadowsky (w/L = 0) and Wunderlich (w/L > 0) on the problem layer."""

import json
import math

import numpy as np
import pytest

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.curve import piecewise_curve
from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.physics.panel_writhe import writhe_piecewise_polynomial
from atl_ocp.solving.ribbon import ribbon_curve, ribbon_fields, solve_ribbon
from atl_ocp.solving.loop.solve import solve_loop
from atl_ocp.solving.ribbon_sadowsky import sadowsky_spans


def test_sadowsky_moment_inverse_is_the_gradient_of_the_density():
    """(k, t) of a moment M: dW/d(k, t) at them is M, and H*(M) is the density there (degree 2)."""
    rng = np.random.default_rng(1)
    M2, M3 = rng.normal(size=200) * 5, rng.normal(size=200) * 5
    k, t = phys.sadowsky_curvature(M2, M3)
    assert np.all(np.abs(t) <= np.abs(k) * (1 + 1e-12))  # the classical side |t| <= |k|, always
    h = 1e-6
    dk = (phys.sadowsky_density(k + h, t) - phys.sadowsky_density(k - h, t)) / (2 * h)
    dt = (phys.sadowsky_density(k, t + h) - phys.sadowsky_density(k, t - h)) / (2 * h)
    assert np.max(np.abs(dk - M2)) < 1e-6 * 5 and np.max(np.abs(dt - M3)) < 1e-6 * 5
    W = phys.sadowsky_density(k, t)
    assert np.allclose(phys.sadowsky_conjugate(M2, M3), W, rtol=1e-12)
    # continuous at |t| = |k|, and 2 t^2 beyond (where dW/dk = 0: the moment has M2 = 0)
    assert abs(phys.sadowsky_density(1.0, 1.0 - 1e-12) - phys.sadowsky_density(1.0, 1.0 + 1e-12)) < 1e-10
    assert phys.sadowsky_density(0.3, 2.0) == pytest.approx(8.0)


def test_wunderlich_factor_and_the_inverse_of_its_stationarity():
    from atl_ocp.problems import ribbon_wunderlich as W

    v = np.array([-1.9, -0.5, -1e-4, 0.0, 2e-4, 0.7, 1.99])
    f = phys.wunderlich_factor(v)
    assert np.allclose(f[np.abs(v) > 1e-3], np.log((1 + v / 2) / (1 - v / 2))[np.abs(v) > 1e-3] / v[np.abs(v) > 1e-3])
    assert abs(f[3] - 1.0) < 1e-15
    zeta = np.array([-30.0, -5.0, -1.0, -1e-3, 0.0, 1e-4, 0.3, 2.0, 10.0, 39.0])
    S, _ = W._S(zeta, phys.NUMPY)
    assert np.max(np.abs(W.zeta_of_sigma(S, phys.NUMPY) - zeta)) < 1e-12
    # v = 2 tanh(zeta): g = 1/f is tanh(zeta)/zeta, and S = -dg/dv
    z = 0.8
    vv = 2 * math.tanh(z)
    g = lambda x: 1.0 / phys.wunderlich_factor(x)
    assert abs(g(vv) - math.tanh(z) / z) < 1e-12
    assert abs(-(g(vv + 1e-6) - g(vv - 1e-6)) / 2e-6 - W._S(np.array(z), phys.NUMPY)[0]) < 1e-8


@pytest.mark.parametrize("delta", [0.1, 0.3])
def test_untwisted_sadowsky_ribbon_is_the_planar_loop(delta):
    sol = solve_ribbon(delta, half_twists=0, width=0.0)
    planar = solve_loop(delta, 0.0, mesh=sol.mesh)
    assert sol.residual < 1e-4 and sol.violation < 1e-9
    for crit in ("paper", "energy"):
        assert abs(sol.gamma(crit) - planar.gamma(crit)) < 1e-8 * planar.gamma(crit)
    assert abs(sol.s1 - planar.s1) < 1e-8 and abs(sol.s2 - planar.s2) < 1e-8
    assert abs(sol.energy - planar.energy) < 1e-8 * planar.energy
    assert abs(sol.twist) < 1e-10 and abs(sol.writhe) < 1e-10 and sol.max_t_over_k < 1e-10


def test_sadowsky_moebius_loop_link_switch_and_mesh():
    """n = 1: link 1/2; the switch |t| = |k| is crossed once, at B's midpoint (a mesh point); mesh-converged."""
    sol = solve_ribbon(0.2, half_twists=1, width=0.0, writhe_points=1200)
    assert abs(sol.link - 0.5) < 1e-6 and abs(sol.twist - 0.5) > 1e-2
    assert abs(sol.max_t_over_k - 1.0) < 1e-9 and sol.min_k > 1.0
    assert len(sol.switches) == 1 and abs(sol.switches[0] - 0.5) < 0.01 and sol.switch_on_mesh_point
    assert abs(sol.gamma("paper") / sol.gamma("energy") - 1.5) < 1e-9  # u_B = 2 u_A (degree-1 gradient)
    fine = solve_ribbon(0.2, half_twists=1, width=0.0, mesh=Mesh(32, 5), writhe_points=100)
    assert abs(fine.energy - sol.energy) < 1e-8 * sol.energy
    assert abs(fine.gamma("paper") - sol.gamma("paper")) < 1e-8 * sol.gamma("paper")


def test_sadowsky_energy_criterion_is_the_peeling_derivative():
    """gamma_energy = W_B - 2 W_A at s1 equals e'(delta)(1 - delta) - e (finite differences, h = 1e-4)."""
    delta, h = 0.15, 1e-4
    lo, mid, hi = ribbon_curve([delta - h, delta, delta + h], half_twists=1, width=0.0, writhe_points=8)
    g_fd = (hi.energy - lo.energy) / (2 * h) * (1 - delta) - mid.energy
    assert abs(g_fd - mid.gamma("energy")) < 1e-6 * mid.gamma("energy")


def test_sadowsky_loop_past_the_tangency_has_the_flat_arc():
    """Past delta* (the switch's crossing tangential) B holds an arc on |t| > |k|: certified on the fine grid,
    M2 = 0 along it with |k| < |t| (the flat region), M2 of one sign either side, the density continuous
    at its ends (2 t^2 both sides), and the energy criterion the peeling derivative (h = 1e-4)."""
    delta, h = 0.3, 1e-4
    sols = ribbon_curve([0.2, delta - h, delta, delta + h], half_twists=1, width=0.0)
    assert not sols[0].flat_arc and all(s.flat_arc for s in sols[1:])
    lo, mid, hi = sols[1:]
    assert mid.residual < 1e-4 and abs(mid.link - 0.5) < 1e-6 and "delta* = 0.2348" in mid.status
    a, b = mid.flat_arc
    assert 0.48 < a < 0.5 < b < 0.52 and abs(a + b - 1.0) < 1e-9  # about B's midpoint (the flip symmetry)
    tr = mid.transcription()
    f = ribbon_fields(tr, mid.w, mid.parameter_values())
    arc = f["phase"] == "Bs"
    assert np.max(np.abs(f["M2"][arc])) < 1e-9 and np.max(np.abs(f["k"][arc] / f["t"][arc])) < 0.5
    assert np.all(f["M2"][f["phase"] == "B1"][:-1] > 0) and np.all(f["M2"][f["phase"] == "B2"][1:] < 0)
    for left, right in (("B1", "Bs"), ("Bs", "B2")):
        end, start = f["density"][f["phase"] == left][-1], f["density"][f["phase"] == right][0]
        assert abs(end - start) < 1e-8 * start and abs(start - 2.0 * f["t"][f["phase"] == right][0] ** 2) < 1e-8 * start
    g_fd = (hi.energy - lo.energy) / (2 * h) * (1 - delta) - mid.energy
    assert abs(g_fd - mid.gamma("energy")) < 1e-6 * mid.gamma("energy")
    assert abs(mid.gamma("paper") / mid.gamma("energy") - 1.5) < 1e-9
    # the writhe from the polynomials' samples is rod.writhe_gauss's rule to round-off, with and without the arc
    for sol in (sols[0], mid):
        spans = sadowsky_spans(sol.transcription(), sol.w)
        order = sorted((start, name, length) for name, (start, length) in spans.items())
        curve, edges = piecewise_curve([(sol.transcription().phases[n], a, l) for a, n, l in order], sol.w)
        assert abs(sol.writhe - rod.writhe_gauss(curve, edges)) < 1e-13
        assert abs(writhe_piecewise_polynomial(curve, edges, 2) - sol.writhe) > 1e-9  # the test can fail
    with pytest.raises(ValueError, match="degree must be an integer in"):
        writhe_piecewise_polynomial(curve, edges, 0)


def test_discrete_ribbon_converges_to_the_sadowsky_band_and_it_is_stable():
    """The free Moebius band (delta = 0): the discrete minimiser's energy error falls as N^-2; strict minimum."""
    from atl_ocp.analysis.ribbon_discrete import minimise_ribbon

    sol = solve_ribbon(0.0, half_twists=1, width=0.0, writhe_points=100)
    res = [minimise_ribbon(0.0, 1, 0.0, edges=N, start=sol) for N in (50, 100)]
    err = [r.energy - sol.energy for r in res]
    order = math.log(err[0] / err[1], 2)
    assert 1.9 < order < 2.1
    richardson = (4 * res[1].energy - res[0].energy) / 3
    assert abs(richardson - sol.energy) < 1e-4 * sol.energy
    assert all(r.min_eigenvalue > 0 for r in res)


@pytest.mark.parametrize("kwargs, match", [
    (dict(delta=0.2, half_twists=5), "half_twists"), (dict(delta=0.6), "delta"),
    (dict(delta=0.2, width=1.5), "width"), (dict(delta=0.0, half_twists=0), "delta > 0")])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        solve_ribbon(**kwargs)


def _cli(args, capsys):
    from atl_ocp.cli import main

    try:
        rc = main(args)
    except SystemExit as exc:
        rc = exc.code
    return rc, capsys.readouterr()


@pytest.mark.parametrize("args, match", [
    (["solve", "--delta", "0.2", "--width", "0.1"], "--width needs --model ribbon"),
    (["solve", "--delta", "0.2", "--model", "ribbon"], "needs --half-twists"),
    (["solve", "--delta", "0.2", "--half-twists", "1", "--model", "ribbon", "--width", "0.9"], "--width must be in"),
    (["solve", "--delta", "0.2", "--half-twists", "1", "--model", "ribbon", "--beta", "10"], "the rod's"),
    (["solve", "--delta", "0.2", "--half-twists", "1", "--model", "ribbon", "--width", "0", "0.1"], "one --width"),
])
def test_cli_bad_ribbon_arguments_exit_2(args, match, capsys):
    rc, out = _cli(args, capsys)
    assert rc == 2 and match in out.err and "Traceback" not in out.err


def test_cli_solve_ribbon_json(capsys):
    from atl_ocp.cli.ribbon import RIBBON_JSON_KEYS

    rc, out = _cli(["solve", "--half-twists", "1", "--model", "ribbon", "--width", "0", "--delta", "0.2", "--json"],
                   capsys)
    assert rc == 0
    d = json.loads(out.out)
    assert tuple(d) == RIBBON_JSON_KEYS
    for key in ("model", "width", "energy", "gamma_paper", "gamma_energy", "twist", "writhe", "link", "stable",
                "smallest_eigenvalue", "min_k", "max_t_over_k"):
        assert key in d
    assert d["model"] == "ribbon" and d["width"] == 0.0 and d["stable"] is True and d["smallest_eigenvalue"] > 0
    assert abs(d["link"] - 0.5) < 1e-6


# Wunderlich (w/L > 0): the first build of its CasADi functions takes about half a minute, so these are slow.

@pytest.mark.slow
def test_untwisted_wunderlich_ribbon_is_the_planar_loop():
    sol = solve_ribbon(0.2, half_twists=0, width=0.1)
    planar = solve_loop(0.2, 0.0, mesh=Mesh(16, 5))
    assert abs(sol.gamma("paper") - planar.gamma("paper")) < 1e-8 * planar.gamma("paper")
    assert abs(sol.gamma("energy") - planar.gamma("energy")) < 1e-8 * planar.gamma("energy")
    assert abs(sol.energy - planar.energy) < 1e-8 * planar.energy and sol.max_abs_v < 1e-12


@pytest.mark.slow
def test_wunderlich_energy_criterion_is_the_peeling_derivative():
    """The Hamiltonian jump at s1 (gamma_energy) equals e_delta (1 - delta) - e - omega e_omega, omega = w/L.

    Peeling shortens the loop at fixed physical width, so w/L moves with L (as tau does with thickness):
    the energy release is ``dE/dDelta + dE/dL`` with ``E = (K/L) e(Delta/L, w/L)``.
    """
    from atl_ocp.solving.ribbon_wunderlich import continued

    delta, h, width = 0.2, 1e-4, 0.1
    mid = solve_ribbon(delta, half_twists=1, width=width, writhe_points=8)
    e = {key: continued(mid, delta + dd, width + dw).energy
         for key, (dd, dw) in {"d+": (h, 0), "d-": (-h, 0), "w+": (0, h), "w-": (0, -h)}.items()}
    e_delta, e_omega = (e["d+"] - e["d-"]) / (2 * h), (e["w+"] - e["w-"]) / (2 * h)
    g_fd = e_delta * (1 - delta) - mid.energy - width * e_omega
    assert abs(g_fd - mid.gamma("energy")) < 1e-5 * mid.gamma("energy")
    assert mid.max_abs_v > 1.99  # the edge singularity at the inflection


@pytest.mark.slow
def test_discrete_wunderlich_agrees_with_the_collocation():
    from atl_ocp.analysis.ribbon_discrete import minimise_ribbon

    sol = solve_ribbon(0.0, half_twists=1, width=0.1, writhe_points=100)
    start = solve_ribbon(0.0, half_twists=1, width=0.0, writhe_points=8)
    res = [minimise_ribbon(0.0, 1, 0.1, edges=N, start=start) for N in (100, 200)]
    err = [r.energy - sol.energy for r in res]
    assert abs(err[1]) < abs(err[0]) and abs(err[1]) < 1e-3 * sol.energy


def test_rod_answers_carry_their_stability(capsys):
    """The issue's n = 2, beta = 10 loop (energy 71.716) is labelled unstable; the Moebius rod loop stable."""
    rc, out = _cli(["solve", "--half-twists", "2", "--beta", "10", "--delta", "0.2", "--json"], capsys)
    d = json.loads(out.out)
    assert rc == 0 and abs(d["energy"] - 71.716) < 1e-3 and abs(d["link"] - 1.0) < 1e-6
    assert d["stable"] is False and d["smallest_eigenvalue"] is None
    rc, out = _cli(["solve", "--half-twists", "2", "--beta", "10", "--delta", "0.2"], capsys)
    assert "UNSTABLE at fixed overlap" in out.out
    rc, out = _cli(["solve", "--half-twists", "1", "--beta", "100", "--delta", "0.2", "--json"], capsys)
    d = json.loads(out.out)
    assert d["stable"] is True and d["smallest_eigenvalue"] > 0


def test_a_ribbon_solution_answers_in_its_problems_names():
    """A RibbonSolution is a layer Solution: its unknowns, parameters and states by name."""
    from atl_ocp.ocp.solution import Solution

    sol = solve_ribbon(0.2, 1, 0.0, writhe_points=8)
    assert isinstance(sol, Solution)
    assert sol.value("s1") == pytest.approx(sol.s1, abs=1e-15) and sol.value("delta") == 0.2
    assert sol.length() == pytest.approx(sol.s2, rel=1e-12)
    s, x = sol.sample("x", 5)
    assert len(s) == 5 and np.all(np.isfinite(x))


def test_a_failed_ribbon_solve_names_the_mesh_it_used(monkeypatch):
    """The ribbon keeps its own default mesh (16 x 5, not refined): a failure carries it, and the command
    line's hint names it (not the planar loop's 12 x 5) and suggests twice its intervals."""
    import argparse

    from atl_ocp.cli import mesh_hint
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving import ribbon as rib

    def fail(delta, half_twists, **kw):
        raise rib.RibbonSolveError(delta, half_twists, 0.0, "a step failed")

    monkeypatch.setattr(rib, "solve_sadowsky", fail)
    with pytest.raises(rib.RibbonSolveError) as err:
        rib.solve_ribbon(0.2, 1, 0.0)
    assert err.value.fixed_mesh == rib.DEFAULT_MESH == Mesh(16, 5)
    args = argparse.Namespace(intervals=None, degree=None, scheme=None)
    hint = mesh_hint(args, err.value)
    assert "its default mesh 16 x 5" in hint and "--intervals 32" in hint and "12 x 5" not in hint
    with pytest.raises(rib.RibbonSolveError) as err:
        rib.solve_ribbon(0.2, 1, 0.0, mesh=Mesh(24, 5))
    assert err.value.fixed_mesh == Mesh(24, 5)


@pytest.mark.slow
def test_a_flat_arc_loop_is_labelled_with_its_switch_smoothed(capsys):
    """The discrete ribbon on the unsmoothed density cycles from a flat-arc loop (its switch only C1); with the
    switch smoothed and the window closed in steps it converges, stays on the loop (energy within 1e-3 of the
    collocation on 100 edges), ends a KKT point of the unsmoothed problem with a positive second variation;
    the CLI prints the label."""
    from atl_ocp.analysis.ribbon_discrete import minimise_flat_arc, minimise_ribbon

    sol = solve_ribbon(0.3, half_twists=1, width=0.0, writhe_points=8)
    with pytest.raises(RuntimeError, match="not minimised"):
        minimise_ribbon(0.3, 1, 0.0, edges=100, start=sol)
    d, path = minimise_flat_arc(sol, 100)
    assert abs(d.energy / sol.energy - 1.0) < 1e-3 and min(d.one_sided) > 50.0
    assert abs(path[-1][1] - path[-2][1]) < 1e-7 * d.energy  # the energy converged as the window closed
    # the last window holds no joint: a KKT point of the unsmoothed discrete ribbon, its second variation theirs
    assert d.switch_gap > 2 * d.smoothing and d.exact_stationarity < 1e-10 and d.one_sided[0] == d.one_sided[1]
    labelled = solve_ribbon(0.3, half_twists=1, width=0.0, stability=100)
    assert labelled.stable is True and labelled.smallest_eigenvalue == pytest.approx(min(d.one_sided))
    assert "switch smoothed" in labelled.stability_note
    rc, out = _cli(["solve", "--half-twists", "1", "--model", "ribbon", "--width", "0", "--delta", "0.3", "--json"],
                   capsys)  # the flat arc's phases (a KeyError 'B' in the self-distance before)
    d = json.loads(out.out)
    assert rc == 0 and d["stable"] is True and d["flat_arc"] and d["smallest_eigenvalue"] > 50.0
