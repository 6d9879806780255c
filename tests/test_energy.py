"""Energy-consistent criterion: tau = 0 identities, limits, peeling-path finite differences,
and the independent energy minimiser."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atl_ocp.analysis.energy_release import energy_sensitivity, gamma_energy, peeling_ratio
from atl_ocp.solving.loop.solve import solve_loop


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
    """gamma_energy(delta, 0) -> pi^2 as delta -> 0 and 16 pi^2 as delta -> 1/2 (MODEL.md), by a cubic
    fit through five solves near each end, extrapolated (as test_solve does for the paper's criterion).

    Measured extrapolation errors: 6.9e-8 (delta -> 0) and 1.8e-8 (delta -> 1/2), both the cubic's
    truncation (a quartic through the same points gives 4e-10), not the solver's. Tolerance 1e-6:
    over ten times the larger, and ten times tighter than the 1e-5 used for the paper's limits.
    """
    ds = np.array([0.002, 0.004, 0.006, 0.008, 0.010])
    g = np.array([gamma_energy(solve_loop(d, 0.0)) for d in ds])
    g0 = np.polyval(np.polyfit(ds, g, 3), 0.0)
    assert abs(g0 / math.pi**2 - 1) < 1e-6
    eps = np.array([2e-4, 4e-4, 6e-4, 8e-4, 10e-4])
    g = np.array([gamma_energy(solve_loop(0.5 - e, 0.0)) for e in eps])
    assert np.all(np.diff(g) < 0)  # rises monotonically towards the limit as eps -> 0
    g_half = np.polyval(np.polyfit(eps, g, 3), 0.0)
    assert abs(g_half / (16 * math.pi**2) - 1) < 1e-6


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

from atl_ocp.analysis.energy import minimise_energy  # noqa: E402
from atl_ocp.solving.loop.solve import SolveError  # noqa: E402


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


@pytest.mark.parametrize("delta, gap_measured", [(0.02, -1.39683e-2), (0.1, -1.67880e-2), (0.3, -5.35554e-3)])
def test_gamma_energy_tau_003_bvp_vs_interface_minimiser(delta, gap_measured):
    """For tau > 0 the two families' criteria differ by a model term, not by discretisation:
    the interface minimiser's gamma_energy (Richardson limit of n = 200, 400) lies below the BVP's by
    1.39683 %, 1.67880 % and 0.535554 % at delta = 0.02, 0.1, 0.3.

    Error budget of the gap (relative to gamma_energy): the minimiser converges as n^-2 (observed
    orders 2.000, 2.000, 2.002 from n = 100, 200, 400); its n = 400 value is off by
    |g400 - g200| / 3 = 0.9e-6, 6.6e-6, 9.4e-6, and the Richardson limit of (200, 400) differs from that
    of (100, 200) by 2e-10, 4e-9, 6e-8 and from that of (400, 800) by 1e-11, 2.5e-10, 6e-9. The BVP's
    own gamma agrees with a 48x6 mesh to 1e-12, and the quoted gaps are rounded to within 2.5e-8.
    Tolerance 1e-6 on the gap: over 10 times the sum of these, yet no more than the smallest uncorrected
    n = 400 error (an extrapolation that stopped working would be caught, and so would a change of the
    model term by 1 part in 5000 of the smallest gap).
    """
    sol = solve_loop(delta, 0.03)
    ge = gamma_energy(sol)
    g0, g1, g2 = (minimise_energy(delta, 0.03, n=k).gamma_energy for k in (100, 200, 400))
    # the extrapolation is justified only if the minimiser is in its n^-2 regime
    assert math.log2(abs(g0 - g1) / abs(g1 - g2)) == pytest.approx(2.0, abs=0.02)
    g_limit = (4 * g2 - g1) / 3
    assert abs(g_limit - (4 * g1 - g0) / 3) < 3e-7 * ge  # two Richardson limits agree (measured <= 6e-8)
    gap = (g_limit - ge) / ge
    assert gap == pytest.approx(gap_measured, abs=1e-6)


def test_minimiser_bad_input():
    with pytest.raises(ValueError, match="n .elements per region"):
        minimise_energy(0.2, 0.0, n=2)
    with pytest.raises(ValueError, match="delta"):
        minimise_energy(0.6, 0.0)
    assert issubclass(SolveError, RuntimeError)
