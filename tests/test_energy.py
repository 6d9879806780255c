"""Energy-consistent criterion: tau = 0 identities, limits, peeling-path finite differences,
and the independent energy minimiser."""

from __future__ import annotations

import math

import pytest

from atl_ocp.energy_release import energy_sensitivity, gamma_energy, peeling_ratio
from atl_ocp.solve import solve_loop


def _peeling_fd(sol, h: float = 2e-4) -> float:
    """-dE/dx / c along the peeling path from sol, by a 4-point central difference.

    After peeling x (units of L0 = 1): L = 1 - x, Delta = delta - c x, t = tau, so the state is
    ((delta - c x)/(1 - x), tau/(1 - x)) with energy e/(1 - x) in units of K/L0.
    """
    c = peeling_ratio(sol.u_A_s1, sol.tau)

    def E(x: float) -> float:
        s = solve_loop((sol.delta - c * x) / (1 - x), sol.tau / (1 - x), guess=sol)
        return s.energy / (1 - x)

    dE = (8 * (E(h) - E(-h)) - (E(2 * h) - E(-2 * h))) / (12 * h)
    return -dE / c


@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3, 0.45])
def test_tau0_gamma_energy_is_uA_squared(delta):
    sol = solve_loop(delta, 0.0)
    assert gamma_energy(sol) == pytest.approx(sol.u_A_s1**2, rel=1e-9, abs=1e-9)
    assert sol.gamma("energy") == pytest.approx(sol.u_A_s1**2, rel=1e-9)
    # two thirds of the paper's value at zero thickness (u_B = 2 u_A)
    assert gamma_energy(sol) == pytest.approx(2.0 / 3.0 * sol.gamma_paper, rel=1e-9)


def test_tau0_limits():
    small = solve_loop(1e-3, 0.0)
    assert gamma_energy(small) / math.pi**2 == pytest.approx(1.0, abs=0.01)
    # the energy release rate rises monotonically towards 16 pi^2 as delta -> 1/2
    deltas = (0.45, 0.49, 0.4995, 0.4999)
    values = [gamma_energy(solve_loop(d, 0.0)) / math.pi**2 for d in deltas]
    assert values[0] < values[1] < values[2] < values[3] < 16.0
    # (16 - g) shrinks in proportion to (1/2 - delta): extrapolate linearly to delta = 1/2
    slope = (values[3] - values[2]) / (deltas[3] - deltas[2])
    assert values[3] + slope * (0.5 - deltas[3]) == pytest.approx(16.0, abs=0.01)


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.03])
@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3])
def test_gamma_energy_equals_peeling_finite_difference(delta, tau):
    sol = solve_loop(delta, tau)
    assert gamma_energy(sol) == pytest.approx(_peeling_fd(sol), rel=1e-6)


def test_sensitivity_energy_is_solution_energy():
    sol = solve_loop(0.2, 0.03)
    es = energy_sensitivity(sol)
    assert es.e == pytest.approx(sol.energy, rel=1e-13)
    # e_delta by a direct central difference at fixed tau
    h = 1e-5
    ep = solve_loop(0.2 + h, 0.03, guess=sol).energy
    em = solve_loop(0.2 - h, 0.03, guess=sol).energy
    assert es.e_delta == pytest.approx((ep - em) / (2 * h), rel=1e-7)
    tp = solve_loop(0.2, 0.03 + h, guess=sol).energy
    tm = solve_loop(0.2, 0.03 - h, guess=sol).energy
    assert es.e_tau == pytest.approx((tp - tm) / (2 * h), rel=1e-6)


# --- the independent energy minimiser -------------------------------------------------------

from atl_ocp.energy import minimise_energy  # noqa: E402
from atl_ocp.solve import SolveError  # noqa: E402


def test_minimiser_tau0_kinematics_exact():
    m = minimise_energy(0.2, 0.0, n=100)
    assert m.s1 == pytest.approx(0.2, abs=1e-14)
    assert m.s2 == pytest.approx(0.8, abs=1e-14)
    assert m.criterion == "energy"
    # the jump condition u_B = 2 u_A emerges (second order in 1/n)
    assert m.u_B_s1 == pytest.approx(2 * m.u_A_s1, rel=1e-3)


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.03])
@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3])
def test_minimiser_gamma_equals_peeling_fd_of_its_minimum_energy(delta, tau):
    """The minimiser's multipliers give the energy release rate of its own family to 1e-6."""
    n = 100
    m = minimise_energy(delta, tau, n=n)
    c = peeling_ratio(m.u_A_s1, tau)

    def E(x: float) -> float:
        return minimise_energy((delta - c * x) / (1 - x), tau / (1 - x), n=n, guess=m).energy / (1 - x)

    h = 2e-4
    dE = (8 * (E(h) - E(-h)) - (E(2 * h) - E(-2 * h))) / (12 * h)
    assert m.gamma_energy == pytest.approx(-dE / c, rel=1e-6)


def test_minimiser_gamma_converges_to_bvp_at_tau0():
    sol = solve_loop(0.1, 0.0)
    d1 = abs(minimise_energy(0.1, 0.0, n=100).gamma_energy - gamma_energy(sol))
    d2 = abs(minimise_energy(0.1, 0.0, n=200).gamma_energy - gamma_energy(sol))
    assert math.log2(d1 / d2) == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize("delta", [0.02, 0.1, 0.3])
def test_gamma_energy_tau_003_bvp_vs_interface_minimiser(delta):
    """For tau > 0 the two families' criteria differ by a model term, not by discretisation:
    measured relative gaps are about 1.4 %, 1.7 % and 0.5 % at delta = 0.02, 0.1, 0.3."""
    sol = solve_loop(delta, 0.03)
    g1, g2 = (minimise_energy(delta, 0.03, n=k).gamma_energy for k in (200, 400))
    g_limit = (4 * g2 - g1) / 3
    gap = abs(g_limit - gamma_energy(sol)) / gamma_energy(sol)
    assert 1e-3 < gap < 0.03


def test_minimiser_bad_input():
    with pytest.raises(ValueError, match="n .elements per region"):
        minimise_energy(0.2, 0.0, n=2)
    with pytest.raises(ValueError, match="delta"):
        minimise_energy(0.6, 0.0)
    assert issubclass(SolveError, RuntimeError)
