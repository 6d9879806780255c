"""BVP against the independent energy minimiser."""

from __future__ import annotations

import pytest

from atl_ocp.cli import main
from atl_ocp.analysis.crosscheck import cross_check, observed_orders
from atl_ocp.analysis.energy import minimise_energy
from atl_ocp.solving.loop.solve import solve_loop


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.03])
@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3])
def test_bvp_is_the_energy_minimiser_at_fixed_s1_second_order(delta, tau):
    """The BVP equilibrium is the constrained energy minimum with s1 held; the gap closes as n^-2."""
    orders = observed_orders(delta, tau, ns=(100, 200, 400), front="inner")
    for name in ("energy", "max centreline distance", "u_A(s1)", "u_B(s1)", "H_C vs length multiplier"):
        assert name in orders
        for p in orders[name]:
            assert 1.85 < p < 2.15, (name, orders[name])
    if tau > 0:
        assert all(1.85 < p < 2.15 for p in orders["s2"])
    cc = cross_check(delta, tau, n=400, front="inner")
    assert abs(cc.row("energy").difference) < 1e-4 * cc.row("energy").bvp
    assert cc.row("max centreline distance").difference < 1e-4
    assert abs(cc.row("H_C vs length multiplier").difference) < 1e-4 * cc.row("H_C vs length multiplier").bvp


@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3])
def test_tau0_interface_minimiser_matches_bvp_second_order(delta):
    orders = observed_orders(delta, 0.0, ns=(100, 200, 400), front="interface")
    for name in ("energy", "max centreline distance", "u_A(s1)", "u_B(s1)", "H_C vs length multiplier", "gamma_energy"):
        assert all(1.85 < p < 2.15 for p in orders[name]), (name, orders[name])
    cc = cross_check(delta, 0.0, n=200)
    assert cc.row("s1").difference == pytest.approx(0.0, abs=1e-13)  # s1 = delta in both
    assert cc.row("s2").difference == pytest.approx(0.0, abs=1e-13)  # s2 = 1 - delta in both


@pytest.mark.parametrize("tau", [0.01, 0.03])
@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3])
def test_interface_minimiser_differs_from_bvp_by_a_model_term(delta, tau):
    """At fixed interface overlap the minimum lies below the BVP energy by much more than the
    discretisation error, and the minimiser's own moment jump carries the overlap reaction tau nu/2."""
    sol = solve_loop(delta, tau)
    m1, m2 = minimise_energy(delta, tau, n=200), minimise_energy(delta, tau, n=400)
    e_limit = (4 * m2.energy - m1.energy) / 3  # Richardson, order 2
    disc = abs(m2.energy - m1.energy)
    assert sol.energy - e_limit > 20 * disc
    # natural jump at s1 of the interface-constrained problem
    uA = m2.u_A_s1
    uC = uA / (1 + tau * uA)
    jump = m2.u_B_s1 - (uA + uC - 0.5 * tau * uC**2)
    assert jump == pytest.approx(tau * (m2.length_multiplier + 0.5 * m2.overlap_multiplier), rel=5e-3)
    # the Hamiltonian jump at s1 that the free s1 produces: H_A - H_B = mu + nu
    W = uA**2 / 2 + uA**2 / (2 * (1 + tau * uA))
    dW = uA + uC - 0.5 * tau * uC**2
    assert uA * dW - W - m2.u_B_s1**2 / 2 == pytest.approx(m2.length_multiplier + m2.overlap_multiplier, rel=1e-3)
    # ...and the BVP's jump is tau H_C, with H_C the length multiplier of the fixed-s1 problem
    bvp_jump = sol.u_B_s1 - (sol.u_A_s1 + sol.u_A_s1 / (1 + tau * sol.u_A_s1)
                              - 0.5 * tau * (sol.u_A_s1 / (1 + tau * sol.u_A_s1)) ** 2)
    assert bvp_jump == pytest.approx(tau * sol.H_C, rel=1e-6)


def test_cli_check_prints_table(capsys):
    assert main(["check", "--delta", "0.2", "--tau", "0.03", "--n", "100"]) == 0
    out = capsys.readouterr().out
    for name in ("s1", "s2", "energy", "max centreline distance", "u_A(s1)", "u_B(s1)", "H_C vs length multiplier",
                 "gamma_energy", "front held: interface", "front held: inner", "stability", "self-contact"):
        assert name in out
    # the numbers: each table's rows against cross_check() run directly (its own cold BVP solve and
    # minimisation, deterministic), and the BVP column against solve_loop()
    sections = out.split("front held: ")
    assert len(sections) == 3
    sol = solve_loop(0.2, 0.03)
    for text in sections[1:]:
        front = text.split(")")[0].strip()
        cc = cross_check(0.2, 0.03, n=100, front=front)
        printed = {}
        for line in text.splitlines():
            for name in ("s1", "s2", "energy", "u_A(s1)", "u_B(s1)", "gamma_energy"):
                fields = line.split()
                if fields and fields[0] == name:
                    printed[name] = [float(v) for v in fields[1:]]
        assert {"s1", "energy", "u_A(s1)"} <= printed.keys(), (front, text)
        for name, (bvp, mini, diff) in printed.items():
            row = cc.row(name)
            # values printed to 12 significant digits, the difference to 4
            assert bvp == pytest.approx(row.bvp, rel=1e-11) and mini == pytest.approx(row.minimiser, rel=1e-11)
            assert diff == pytest.approx(row.difference, rel=1e-3, abs=1e-15)
            assert diff == pytest.approx(mini - bvp, rel=1e-3, abs=1e-11)
        assert printed["s1"][0] == pytest.approx(sol.s1, rel=1e-11)
        assert printed["energy"][0] == pytest.approx(sol.energy, rel=1e-11)
        assert printed["u_A(s1)"][0] == pytest.approx(sol.u_A_s1, rel=1e-11)
        if front == "inner":  # the minimiser holds the BVP's s1
            assert printed["s1"][1] == pytest.approx(sol.s1, rel=1e-11)
        else:  # the interface overlap is held instead; the BVP's gamma_energy is the solution's
            assert printed["gamma_energy"][0] == pytest.approx(sol.gamma("energy"), rel=1e-11)


@pytest.mark.parametrize("argv", [["check", "--delta", "0.7"], ["check", "--delta", "0.2", "--n", "2"],
                                  ["check", "--delta", "nan"]])
def test_cli_check_bad_input(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
