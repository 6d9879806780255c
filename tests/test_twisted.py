"""The twisted (Moebius) loop at zero thickness (atl_ocp.problems.twisted, atl_ocp.solving.twisted)."""

import math

import numpy as np
import pytest

from atl_ocp.ocp.transcription import transcribe
from atl_ocp.physics import rod
from atl_ocp.problems import twisted as decl
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solve import solve_loop
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.solve import Tolerance
from atl_ocp.solving.twisted import TwistedSolveError, build_solution, solve_twisted


def _hamiltonian_B_end(sol):
    """n . d3 + W(u) of B at s2: the planar H_C = n3_B(s2) + u_B(s2)^2/2 in 3-D."""
    tr = transcribe(decl.twisted_declaration(sol.half_twists), sol.mesh)
    z = tr.phases["B"].values(sol.w)[-1]
    d3 = np.array(rod.rotation(z[3:7])[2])
    u = decl.phase_curvature(z[None, :], "B", sol.beta, sol.c)[0]
    return float(d3 @ z[7:10] + rod.energy_density(u, sol.beta, sol.c))


@pytest.mark.parametrize("delta, beta", [(0.1, 10.0), (0.3, 1000.0)])
def test_untwisted_is_the_planar_loop(delta, beta):
    sol = solve_twisted(delta, half_twists=0, beta=beta, c=1.3)
    planar = solve_loop(delta, 0.0, mesh=sol.mesh)
    H_C = planar.w[loop_problem(sol.mesh).index.H_C]
    assert sol.residual < 1e-4 and sol.violation < 1e-9
    assert abs(sol.gamma("paper") - planar.gamma("paper")) < 1e-8 * planar.gamma("paper")
    assert abs(sol.gamma("energy") - planar.gamma("energy")) < 1e-8 * planar.gamma("energy")
    assert abs(sol.s1 - planar.s1) < 1e-8 and abs(sol.s2 - planar.s2) < 1e-8
    assert abs(_hamiltonian_B_end(sol) - H_C) < 1e-8 * abs(H_C)
    assert abs(sol.energy - planar.energy) < 1e-8 * planar.energy
    assert sol.max_out_of_plane < 1e-10
    assert abs(sol.twist) < 1e-10 and abs(sol.writhe) < 1e-10


@pytest.mark.parametrize("n, c", [(1, 1.3), pytest.param(2, 0.7, marks=pytest.mark.slow),
                                  pytest.param(3, 1.0, marks=pytest.mark.slow)])
def test_isotropic_twisted_circle(n, c):
    """The uniformly twisted circle satisfies the collocation equations and has the closed-form energy.

    (At beta = 1 without overlap the system is singular, a symmetry, so the circle is checked as given,
    not re-solved.)"""
    odes = []
    for mesh in (Mesh(8, 5), Mesh(16, 5)):
        tr = transcribe(decl.ring_declaration(n), mesh)
        w = tr.guess(0.0, 1.0, c)
        conditions = tr.residual(w, 0.0, 1.0, c)[tr.n_collocation:]
        assert np.max(np.abs(conditions)) < 1e-12  # closure up to n half-turns, exactly
        odes.append(np.max(tr.certify(w, 0.0, 1.0, c)[0]))
    # the equations hold on the circle up to the interpolation error of its derivative, O(h^5) (observed
    # order above 4 between these meshes)
    assert odes[1] < 1e-5 and odes[0] / odes[1] > 2 ** 4
    sol = build_solution(tr, w, 0.0, n, 1.0, c, Tolerance(), "circle")
    assert abs(sol.energy - (2 * math.pi ** 2 + c * (n * math.pi) ** 2 / 2)) < 1e-9
    assert abs(sol.twist - n / 2) < 1e-10 and abs(sol.writhe) < 1e-10


def test_twisted_ring_off_isotropy_keeps_its_link():
    sol = solve_twisted(0.0, half_twists=1, beta=10.0, c=1.0, writhe_points=1200)
    assert sol.residual < 1e-4 and sol.violation < 1e-9
    assert abs(sol.link - 0.5) < 1e-6 and abs(sol.writhe) > 1e-3
    assert sol.energy > 2 * math.pi ** 2  # the anisotropic ring is not the circle


@pytest.mark.parametrize("delta, beta", [(0.05, 10.0), (0.2, 100.0)])
def test_moebius_link_is_one_half(delta, beta):
    sol = solve_twisted(delta, half_twists=1, beta=beta, c=1.0, writhe_points=1200)
    assert sol.residual < 1e-4 and sol.violation < 1e-9
    assert sol.max_out_of_plane > 1e-3  # the Moebius loop leaves the plane
    assert abs(sol.twist - 0.5) > 1e-3 and abs(sol.writhe) > 1e-3  # neither alone carries the topology
    assert abs(sol.link - 0.5) < 1e-6
    tr = transcribe(decl.twisted_declaration(1), sol.mesh)
    assert decl.quaternion_norm_defect(tr, sol.w) < 1e-12


def test_energy_criterion_is_the_peeling_derivative():
    """gamma_energy = W_B - 2 W_A at s1 equals e'(delta)(1 - delta) - e (the peeling path at tau = 0)."""
    delta, h, beta = 0.15, 1e-4, 30.0
    e = [solve_twisted(d, half_twists=1, beta=beta, c=1.0).energy for d in (delta - h, delta + h)]
    sol = solve_twisted(delta, half_twists=1, beta=beta, c=1.0)
    g_fd = (e[1] - e[0]) / (2 * h) * (1 - delta) - sol.energy
    assert abs(g_fd - sol.gamma("energy")) < 1e-6 * sol.gamma("energy")
    assert abs(sol.gamma("paper") / sol.gamma("energy") - 1.5) < 1e-9  # u_B = 2 u_A in every component


def test_writhe_of_a_known_curve_is_mesh_converged_and_zero_when_planar():
    def circle(n):
        t = 2 * math.pi * np.arange(n) / n
        return np.c_[np.cos(t), np.sin(t), 0 * t]

    def trefoil(n):
        t = 2 * math.pi * np.arange(n) / n
        return np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)]

    assert rod.writhe(circle, 200) == 0.0
    w1, w2 = rod.writhe(trefoil, 400), rod.writhe(trefoil, 800)
    assert abs(w1 - w2) < 1e-5 and abs(w2) > 3  # a trefoil's writhe is about 3.4 in magnitude
    mirrored = rod.writhe(lambda n: trefoil(n) * np.array([1, 1, -1]), 400)
    assert abs(mirrored + w1) < 1e-12


def test_quaternion_algebra():
    q = rod.axis_angle((0.0, 0.0, 1.0), 0.7)
    p = rod.axis_angle((1.0, 0.0, 0.0), -0.4)
    R = np.array(rod.rotation(rod.quat_mul(p, q))).T
    Rp, Rq = np.array(rod.rotation(p)).T, np.array(rod.rotation(q)).T
    assert np.allclose(R, Rp @ Rq, atol=1e-15)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.allclose(rod.quat_mul(q, rod.quat_conj(q)), [1, 0, 0, 0], atol=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    (dict(delta=0.6), "delta"), (dict(delta=0.1, tau=-0.01), "tau must"), (dict(delta=0.1, tau=0.2), "tau must"),
    (dict(delta=0.0, tau=0.01), "delta must be positive"),
    (dict(delta=0.1, half_twists=-1), "half_twists"), (dict(delta=0.1, beta=0.0), "beta"),
    (dict(delta=0.1, c=float("nan")), "c must"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        solve_twisted(**kwargs)


def test_defaults_from_the_strip():
    assert rod.default_beta(10.0, 0.5) == pytest.approx(75.0)
    assert rod.default_c(0.5) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="Poisson"):
        rod.default_c(0.7)


@pytest.mark.slow
def test_moebius_link_along_a_curve():
    for beta in (10.0, 1000.0):
        for delta in (0.02, 0.1, 0.2, 0.3, 0.4):
            try:
                sol = solve_twisted(delta, half_twists=1, beta=beta, c=1.0, writhe_points=1200)
            except TwistedSolveError:
                continue  # reported, not a wrong answer
            assert abs(sol.link - 0.5) < 1e-6, (beta, delta, sol.link)


def _force(sol):
    tr = transcribe(decl.twisted_declaration(sol.half_twists), sol.mesh)
    return float(np.linalg.norm(tr.phases["B"].values(sol.w)[0, 7:10]))


@pytest.mark.parametrize("n", [1])
def test_discrete_rod_converges_to_the_collocation_solution(n):
    """An energy minimiser with a rotation per edge (no shared equations) converges at its order 2."""
    from atl_ocp.analysis.twisted_rods import minimise_discrete

    delta, beta = 0.2, 10.0
    sol = solve_twisted(delta, half_twists=n, beta=beta, c=1.0)
    r = [minimise_discrete(delta, n, beta, 1.0, N) for N in (50, 100)]
    err = [x.energy - sol.energy for x in r]
    order = math.log2(err[0] / err[1])
    assert 1.9 < order < 2.1
    extrapolated = (4 * r[1].energy - r[0].energy) / 3
    assert abs(extrapolated - sol.energy) < 1e-4 * sol.energy
    # the closure's multipliers are the internal force
    ferr = [abs(x.force - _force(sol)) for x in r]
    assert ferr[1] < ferr[0] / 3 and ferr[1] < 0.01 * _force(sol)
    assert r[1].min_eigenvalue > 0  # a strict local minimum, out-of-plane modes included


@pytest.mark.slow
def test_discrete_rod_converges_for_the_planar_loop_and_it_is_stable_out_of_plane():
    from atl_ocp.analysis.twisted_rods import minimise_discrete

    sol = solve_twisted(0.3, half_twists=0, beta=100.0, c=1.0)
    r = [minimise_discrete(0.3, 0, 100.0, 1.0, N) for N in (50, 100, 200)]
    err = [x.energy - sol.energy for x in r]
    assert 1.9 < math.log2(err[1] / err[2]) < 2.1
    assert all(x.min_eigenvalue > 0 for x in r)


def test_cli_solve_half_twists(capsys):
    import json

    from atl_ocp.cli import main
    from atl_ocp.cli.twisted import TWISTED_JSON_KEYS

    assert main(["solve", "--delta", "0.1", "--half-twists", "1", "--beta", "30", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert tuple(d) == TWISTED_JSON_KEYS
    assert d["half_twists"] == 1 and d["beta"] == 30.0 and abs(d["link"] - 0.5) < 1e-6
    for argv in (["--beta", "30"], ["--half-twists", "1", "--tau", "0.2"], ["--half-twists", "-1"],
                 ["--half-twists", "1", "--plot", "x.png"]):
        assert main(["solve", "--delta", "0.1", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


def test_twisted_curve_continues_in_delta(tmp_path):
    from atl_ocp.plotting.twisted import plot_ribbon, plot_twisted_curves
    from atl_ocp.solving.twisted import twisted_curve

    deltas = [0.1, 0.15, 0.2]
    sols = twisted_curve(deltas, half_twists=1, beta=100.0, c=1.0, writhe_points=200)
    cold = solve_twisted(0.2, half_twists=1, beta=100.0, c=1.0, writhe_points=200)
    assert [s.delta for s in sols] == deltas
    assert abs(sols[-1].gamma_paper - cold.gamma_paper) < 1e-8 * cold.gamma_paper  # same branch, same point
    plot_twisted_curves({"n = 1": sols}, (deltas, [1.0, 2.0, 3.0]), str(tmp_path / "c.png"))
    plot_ribbon(cold, str(tmp_path / "r.png"))
    assert (tmp_path / "c.png").stat().st_size > 1000 and (tmp_path / "r.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="monotone"):
        twisted_curve([0.2, 0.1, 0.3])


def test_cli_curve_half_twists(tmp_path, capsys):
    from atl_ocp.cli import main
    from atl_ocp.cli.twisted import TWISTED_CSV_KEYS

    out, fig = tmp_path / "t.csv", tmp_path / "t.png"
    assert main(["curve", "--half-twists", "1", "--beta", "100", "--points", "2", "--delta-min", "0.1",
                 "--delta-max", "0.15", "--out", str(out), "--plot", str(fig)]) == 0
    lines = out.read_text().splitlines()
    assert tuple(lines[0].split(",")) == TWISTED_CSV_KEYS and len(lines) == 3
    assert fig.stat().st_size > 1000
    capsys.readouterr()
    assert main(["curve", "--half-twists", "1", "--tau", "0.2", "--out", str(out), "--plot", str(fig)]) == 2
    assert "--tau must be in" in capsys.readouterr().err
    assert main(["curve", "--half-twists", "1", "--tau", "0.01", "0.03", "--out", str(out), "--plot", str(fig)]) == 2
    assert "one --tau" in capsys.readouterr().err


def test_cli_thick_solve_and_curve(tmp_path, capsys):
    import json

    from atl_ocp.cli import main
    from atl_ocp.cli.twisted import TWISTED_CSV_KEYS, TWISTED_JSON_KEYS

    assert main(["solve", "--delta", "0.2", "--half-twists", "1", "--beta", "100", "--tau", "0.01", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert tuple(d) == TWISTED_JSON_KEYS and d["tau"] == 0.01
    assert abs(d["link"] - 0.5) < 1e-6 and 0.5 * d["gamma_paper"] < d["gamma_energy"] < d["gamma_paper"]
    out, fig = tmp_path / "t.csv", tmp_path / "t.png"
    assert main(["curve", "--half-twists", "1", "--beta", "100", "--tau", "0.01", "--points", "2",
                 "--delta-min", "0.15", "--delta-max", "0.2", "--out", str(out), "--plot", str(fig)]) == 0
    lines = out.read_text().splitlines()
    assert tuple(lines[0].split(",")) == TWISTED_CSV_KEYS and len(lines) == 3
    row = dict(zip(TWISTED_CSV_KEYS, lines[2].split(",")))
    assert float(row["tau"]) == 0.01 and abs(float(row["gamma_paper"]) - d["gamma_paper"]) < 1e-7 * d["gamma_paper"]
    assert abs(float(row["gamma_energy"]) - d["gamma_energy"]) < 1e-7 * d["gamma_energy"]


# --- thickness tau > 0 (atl_ocp.problems.twisted_thick, atl_ocp.solving.twisted_thick) -------------------


@pytest.mark.parametrize("delta, tau, beta", [(0.2, 0.01, 10.0), (0.3, 0.03, 1000.0)])
def test_thick_untwisted_is_the_planar_loop_with_thickness(delta, tau, beta):
    """n = 0: the 3-D optimality system with the tilted C frame reproduces the paper's BVP with thickness."""
    sol = solve_twisted(delta, tau, half_twists=0, beta=beta, c=1.3)
    planar = solve_loop(delta, tau, mesh=sol.mesh)
    H_C = planar.w[loop_problem(sol.mesh).index.H_C]
    assert sol.tau == tau and sol.residual < 1e-4 and sol.violation < 1e-9
    assert abs(sol.gamma("paper") - planar.gamma("paper")) < 1e-8 * planar.gamma("paper")
    # the energy criterion: adjoint sensitivities of the 3-D energy against the planar package's
    assert abs(sol.gamma("energy") - planar.gamma("energy")) < 1e-8 * planar.gamma("energy")
    assert abs(sol.energy - planar.energy) < 1e-8 * planar.energy
    assert abs(sol.s1 - planar.s1) < 1e-8 and abs(sol.s2 - planar.s2) < 1e-8
    assert abs(sol.H_C - H_C) < 1e-8 * abs(H_C)
    assert sol.max_out_of_plane < 1e-10 and abs(sol.link) < 1e-10
    assert sol.stationarity < 1e-9


def test_thick_moebius_link_and_the_direct_energy_minimiser():
    """n = 1, tau = 0.03: link 1/2, and minimising the energy itself (no derived condition) converges to it."""
    from atl_ocp.analysis.twisted_thick_direct import minimise_thick_direct

    sol = solve_twisted(0.2, 0.03, half_twists=1, beta=100.0, c=1.0)
    assert abs(sol.link - 0.5) < 1e-6 and abs(sol.writhe) > 1e-3
    assert sol.stationarity < 1e-6 and sol.residual < 1e-4
    d50, d100 = (minimise_thick_direct(sol, n) for n in (50, 100))
    assert d50.status == d100.status == "converged"
    e50, e100 = d50.energy - sol.energy, d100.energy - sol.energy
    assert 1.9 < math.log2(e50 / e100) < 2.1  # second order, towards the collocation energy
    assert abs((4 * d100.energy - d50.energy) / 3 - sol.energy) < 1e-6 * sol.energy
    # s2 (free in the minimisation) and the overlap s_I(s1) (not imposed there) converge to the solution's
    assert abs((4 * d100.s2 - d50.s2) / 3 - sol.s2) < 2e-7
    assert abs((4 * d100.s_I - d50.s_I) / 3 - 0.2) < 2e-7


def test_thick_tends_to_zero_thickness():
    thin = solve_twisted(0.2, 0.0, half_twists=1, beta=1000.0, c=1.0, writhe_points=8)
    a, b = (solve_twisted(0.2, t, half_twists=1, beta=1000.0, c=1.0, writhe_points=8) for t in (0.002, 0.001))
    for name in ("s1", "s2"):  # first order in tau
        da, db = getattr(a, name) - getattr(thin, name), getattr(b, name) - getattr(thin, name)
        assert 1.9 < da / db < 2.1 and abs(db) < 1e-3
    assert abs(b.energy - thin.energy) < abs(a.energy - thin.energy) < 1e-3
    assert abs(b.gamma_paper - thin.gamma_paper) < abs(a.gamma_paper - thin.gamma_paper) < 0.5
    ga, gb = a.gamma_energy - thin.gamma_energy, b.gamma_energy - thin.gamma_energy  # first order in tau
    assert 1.8 < ga / gb < 2.2 and abs(gb) < 0.5


def test_thick_energy_criterion_is_the_derivative_along_the_family():
    """n = 1, tau = 0.03: the adjoint e_delta, e_tau equal central differences of certified energies.

    The neighbours are Newton solves of the same transcription from the solution (h = 1e-4: the
    differences' truncation error is O(h^2), measured 2.5e-7 relative in gamma_energy).
    """
    from atl_ocp.ocp.transcription import transcribe
    from atl_ocp.problems import twisted_thick as decl
    from atl_ocp.solving.twisted import _newton
    from atl_ocp.solving.twisted_thick import build_thick_solution, peeling_ratio

    delta, tau, beta, c, h = 0.2, 0.03, 100.0, 1.0, 1e-4
    sol = solve_twisted(delta, tau, half_twists=1, beta=beta, c=c, writhe_points=8)
    tr = transcribe(decl.thick_declaration(1), sol.mesh)

    def energy(d, t):
        w, why = _newton(tr, sol.w, (d, t, beta, c), sol.tolerance)
        assert w is not None, why
        return build_thick_solution(tr, w, d, t, 1, beta, c, sol.tolerance, "fd", writhe_points=8).energy

    e_d = (energy(delta + h, tau) - energy(delta - h, tau)) / (2 * h)
    e_t = (energy(delta, tau + h) - energy(delta, tau - h)) / (2 * h)
    F = decl.thick_functions()
    u = np.asarray(F["u"](tr.phases["A"].values(sol.w)[-1], sol.H_C, tau, beta, c)).ravel()
    g_fd = e_d - (sol.energy + delta * e_d + tau * e_t) / peeling_ratio(u, tau)
    assert abs(g_fd - sol.gamma("energy")) < 2e-6 * sol.gamma("energy")
    assert abs(u[2]) > 1e-3  # A twists at s1: the peeling ratio's tilt term is exercised


@pytest.mark.slow
def test_thick_energy_criterion_against_the_direct_minimiser():
    """gamma_energy from finite differences of the direct minimiser's energies (no costates, no adjoint).

    The direct transcription imposes s1 and returns s_I(s1) = delta, so e_delta = dE/ds1 / (ddelta/ds1)
    and e_tau at fixed delta = dE/dtau - e_delta ddelta/dtau, by central differences (h = 3e-4), on
    N = 50 and 100 intervals, Richardson-extrapolated (second order). Measured: 23.528087 against the
    collocation's 23.527865 (9e-6 relative: the differences' O(h^2) error; h = 1e-3 gives 5e-5).
    """
    from atl_ocp.analysis.twisted_thick_direct import minimise_thick_direct
    from atl_ocp.ocp.transcription import transcribe
    from atl_ocp.problems import twisted_thick as decl
    from atl_ocp.solving.twisted_thick import peeling_ratio

    delta, tau, beta, c, h = 0.2, 0.03, 100.0, 1.0, 3e-4
    sol = solve_twisted(delta, tau, half_twists=1, beta=beta, c=c, writhe_points=8)
    tr = transcribe(decl.thick_declaration(1), sol.mesh)
    u = np.asarray(decl.thick_functions()["u"](tr.phases["A"].values(sol.w)[-1], sol.H_C, tau, beta, c)).ravel()
    g = []
    for n in (50, 100):
        m, a, b, tp, tm = (minimise_thick_direct(sol, n, **k) for k in (
            {}, {"s1": sol.s1 + h}, {"s1": sol.s1 - h}, {"tau": tau + h}, {"tau": tau - h}))
        assert all(x.status == "converged" for x in (m, a, b, tp, tm))
        e_d = (a.energy - b.energy) / (a.s_I - b.s_I)
        e_t = (tp.energy - tm.energy) / (2 * h) - e_d * (tp.s_I - tm.s_I) / (2 * h)
        e = m.energy + e_d * (delta - m.s_I)
        g.append(e_d - (e + delta * e_d + tau * e_t) / peeling_ratio(u, tau))
    extrapolated = (4 * g[1] - g[0]) / 3
    assert abs(extrapolated - sol.gamma("energy")) < 3e-5 * sol.gamma("energy")


@pytest.mark.slow
def test_thick_moebius_curve_folds_and_keeps_its_link():
    from atl_ocp.solving.twisted_thick import explore_thick

    sols, found = explore_thick(0.1, 0.01, 1, 100.0, 1.0, writhe_points=1200, step=0.2)
    assert "fold" in found.reason and 0.44 < found.value_end < 0.46
    assert max(abs(s.link - 0.5) for s in sols) < 1e-6


def test_thick_start_follows_the_family_from_zero_thickness():
    """delta = 0.02, tau = 0.03, beta = 10: the start is the loop connected to tau = 0 (a fine homotopy's).

    A direct Newton jump from the zero-thickness loop lands here on another equilibrium (gamma_paper
    16.93, energy 37.636, measured); the homotopy in tau at 5 % steps and one at 1 % steps agree.
    """
    from atl_ocp.problems import twisted_thick as thick
    from atl_ocp.solving.twisted import _continue

    delta, tau, beta = 0.02, 0.03, 10.0
    sol = solve_twisted(delta, tau, half_twists=1, beta=beta, c=1.0, writhe_points=8)
    tr = transcribe(thick.thick_declaration(1), sol.mesh)
    start = solve_twisted(delta, 0.002, half_twists=1, beta=beta, c=1.0, writhe_points=8)
    w, why = _continue(tr, start.w, (delta, 0.002, beta, 1.0), (delta, tau, beta, 1.0), sol.tolerance,
                       steps=int(math.log(tau / 0.002) / math.log(1.01)) + 1, log=True, grow=False)
    assert w is not None, why
    assert np.max(np.abs(w - sol.w)) < 1e-7
    assert abs(sol.gamma_paper - 24.0146206) < 1e-6  # the other equilibrium has 16.93


def test_thick_link_at_small_overlap():
    """The closing curve spreads C's offset over the ring: link 1/2 to 1e-6 where A is as short as tau."""
    sol = solve_twisted(0.03, 0.03, half_twists=1, beta=100.0, c=1.0)
    assert abs(sol.link - 0.5) < 1e-6 and abs(sol.writhe) > 1e-3


def test_writhe_by_matrix_products_equals_the_direct_pair_sum():
    """rod.writhe_polygon (Gram and matrix products) against the plain sum over pairs of edge midpoints."""
    def direct(P):
        E = np.roll(P, -1, axis=0) - P
        M = P + 0.5 * E
        d = M[:, None, :] - M[None, :, :]
        r3 = np.sum(d * d, axis=-1) ** 1.5
        np.fill_diagonal(r3, np.inf)
        return float(np.sum(np.sum(np.cross(E[:, None, :], E[None, :, :]) * d, axis=-1) / r3)) / (4 * math.pi)

    rng = np.random.default_rng(7)
    t = 2 * math.pi * np.arange(600) / 600
    trefoil = np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)]
    offset_ring = np.c_[np.cos(t), np.sin(t), 1e-3 * np.sin(3 * t)] + [50.0, -30.0, 10.0]  # far from the origin
    wobbly = np.c_[np.cos(t), np.sin(2 * t), np.sin(3 * t)] + 0.01 * rng.standard_normal((600, 3))
    for P in (trefoil, offset_ring, wobbly):
        # round-off of the Gram form |m_i|^2 + |m_j|^2 - 2 m_i.m_j: eps max|m|^2 / min r^2 relative (centred m)
        M = P - P.mean(axis=0)
        M = M + 0.5 * (np.roll(M, -1, axis=0) - M)
        r2 = np.sum((M[:, None, :] - M[None, :, :]) ** 2, axis=-1)
        np.fill_diagonal(r2, np.inf)
        bound = 8 * np.finfo(float).eps * np.max(np.sum(M * M, axis=1)) / np.min(r2)
        assert abs(rod.writhe_polygon(P, chunk=97) - direct(P)) < bound * max(1.0, abs(direct(P)))


def test_ribbon_with_thickness_draws_C_offset_by_tau_and_tilted(tmp_path):
    from atl_ocp.plotting.twisted import plot_ribbon, ribbon_surface

    sol = solve_twisted(0.2, 0.03, half_twists=1, beta=100.0, c=1.0, writhe_points=8)
    parts = ribbon_surface(sol, width=0.04, samples=400)
    (rA, _), (rC, eC) = parts["A"], parts["C"]
    assert np.allclose(np.linalg.norm(rC - rA, axis=1), 0.03, atol=1e-12)  # C rides tau above A's face
    assert np.allclose(np.linalg.norm(eC, axis=1), 0.02, atol=1e-12)
    tC = np.gradient(rC, axis=0)
    tC /= np.linalg.norm(tC, axis=1)[:, None]
    assert np.max(np.abs(np.sum(tC[1:-1] * eC[1:-1], axis=1))) / 0.02 < 1e-3  # width across C's own tangent
    tA = np.gradient(rA, axis=0)
    tA /= np.linalg.norm(tA, axis=1)[:, None]
    assert np.max(np.abs(np.sum(tA[1:-1] * eC[1:-1], axis=1))) / 0.02 > 1e-3  # ... which A's is not (tilt)
    plot_ribbon(sol, str(tmp_path / "thick.png"))
    assert (tmp_path / "thick.png").stat().st_size > 1000
