"""The racquet on the problem layer: convergence, an independent quadrature, the criteria, thickness, G_c, CLI."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad
from scipy.optimize import brentq

from atl_ocp.cli import main
from atl_ocp.ocp import FreeBoundaryProblem, Mesh, Tolerance, transcribe
from atl_ocp.ocp.solve import solve
from atl_ocp.physics.racquet import front_curvature, front_gamma
from atl_ocp.problems.racquet import head_conditions, head_energy, racquet_phases
from atl_ocp.solving.racquet import RacquetSolveError, racquet_factor_curve, racquet_fold, solve_racquet
from atl_ocp.statespace.adhesion import bending_stiffness, plate_stiffness, racquet_adhesion, racquet_measurement

SQRT2 = math.sqrt(2.0)


# --- an independent solution: quadrature of the arm's first integral -----------------------------
def _int(h, a: float, tm: float, u0: float, P: float) -> float:
    """int_a^tm h(t) / sqrt(u0^2 - 2 P sin t) dt, the root singularity at tm removed by t = tm - v^2."""
    def g(v):
        if v == 0.0:
            return 2.0 * h(tm) / math.sqrt(2.0 * P * math.cos(tm))
        t = tm - v * v
        return 2.0 * v * h(t) / math.sqrt(4.0 * P * math.cos(tm - 0.5 * v * v) * math.sin(0.5 * v * v))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IntegrationWarning)
        return quad(g, 0.0, math.sqrt(tm - a), epsabs=1e-14, epsrel=1e-13, limit=200)[0]


def quadrature_racquet(u0: float, tau: float) -> dict:
    """The racquet from the first integral ``u^2 = u0^2 - 2 P sin(theta)`` (no collocation, no ODE solver).

    The arm's force is (P, 0): theta rises from 0 to theta_m (u = 0 there, sin theta_m = u0^2/(2P)),
    then falls to -pi/2 at the apex with u < 0. P is the root of x(apex) = 0:
    int_0^tm sin/|u| + int_{-pi/2}^tm sin/|u| = -tau/2.
    """
    def parts(P):
        tm = math.asin(u0 * u0 / (2.0 * P))
        return tm, _int(math.sin, 0.0, tm, u0, P), _int(math.sin, -0.5 * math.pi, tm, u0, P)

    f = lambda P: parts(P)[1] + parts(P)[2] + 0.5 * tau  # noqa: E731
    grid = 0.5 * u0 * u0 * (1.0 + np.geomspace(1e-6, 40.0, 80))
    vals = [f(P) for P in grid]
    i = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    P = brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15)
    tm, x1, _ = parts(P)
    one = lambda t: 1.0  # noqa: E731
    S = _int(one, 0.0, tm, u0, P) + _int(one, -0.5 * math.pi, tm, u0, P)
    return {"c": tau + 4.0 * x1, "head_length": (u0 + math.sqrt(u0 * u0 + 2.0 * P)) / P, "strip_length": 2.0 * S,
            "force": P}


@pytest.mark.parametrize("criterion", ["paper", "energy"])
@pytest.mark.parametrize("tau", [0.0, 0.05, 0.3])
def test_collocation_agrees_with_the_quadrature_of_the_first_integral(criterion, tau):
    q = quadrature_racquet(front_curvature(criterion), tau)
    s = solve_racquet(tau, criterion)
    for name in ("c", "head_length", "strip_length", "force"):
        assert getattr(s, name) == pytest.approx(q[name], abs=1e-10), name
    assert s.residual < 1e-6
    assert s.c_outer == s.c + tau and s.head_length_outer == s.head_length + 0.5 * tau


def test_zero_thickness_factors():
    """c to 1e-8 against the quadrature; the paper's 1.25 is within 1.1 % of the energy criterion's c only."""
    p, e = solve_racquet(0.0, "paper"), solve_racquet(0.0, "energy")
    assert p.u_front == pytest.approx(SQRT2, abs=1e-12) and e.u_front == pytest.approx(1.0, abs=1e-12)
    assert front_gamma(p.u_front, "paper") == pytest.approx(1.0) and front_gamma(e.u_front, "energy") == pytest.approx(1.0)
    assert p.c == pytest.approx(quadrature_racquet(SQRT2, 0.0)["c"], abs=1e-10)
    assert e.c == pytest.approx(quadrature_racquet(1.0, 0.0)["c"], abs=1e-10)
    assert abs(e.c / 1.25 - 1) < 0.011 and abs(p.c / 1.25 - 1) > 0.3
    # zero thickness: lengths scale as 1/u0, so the paper's racquet is the energy one shrunk by sqrt(2)
    for name in ("c", "head_length", "strip_length"):
        assert getattr(p, name) * SQRT2 == pytest.approx(getattr(e, name), rel=1e-10)  # Newton: |g| < 1e-10
    # the identity E_arm = H S at zero thickness (H = u0^2/2): the head's energy is u0^2/2 times its strip length
    assert p.energy == pytest.approx(0.5 * p.u_front**2 * p.strip_length, rel=1e-12)


@pytest.mark.parametrize("degree,scheme,order", [(2, "legendre", 4), (3, "legendre", 6), (3, "radau", 5)])
def test_zero_thickness_factor_converges_at_the_collocation_order(degree, scheme, order):
    ref = solve_racquet(0.0, "paper")  # Mesh(8, 6): converged to round-off
    loose = Tolerance(residual=0.5)  # coarse meshes: only the order is tested here
    errs = {name: [] for name in ("c", "head_length", "strip_length")}
    for N in (4, 8, 16, 32):
        s = solve_racquet(0.0, "paper", Mesh(N, degree, scheme), loose)
        for name in errs:
            errs[name].append(abs(getattr(s, name) - getattr(ref, name)))
    for name, e in errs.items():
        observed = [math.log2(e[i] / e[i + 1]) for i in range(len(e) - 1)]
        assert all(abs(p - order) < 0.2 for p in observed[1:]), (name, observed)


def _fixed_arm(tau, S, w0):
    """The head with the arm length held (no adhesion criterion): the layer on a variant declaration."""
    problem = FreeBoundaryProblem(name="racquet_fixed_arm", phases=racquet_phases(), unknowns=("s_w", "s_a"),
                                  parameters=("tau", "S"),
                                  conditions=lambda e, q, p: head_conditions(e, q, p) + [("s_a = S", q.s_a - p.S)])
    tr = transcribe(problem, Mesh(8, 6))
    sol = solve(tr, (tau, S), w0)
    return head_energy(tr, sol.w, (tau, S))


@pytest.mark.parametrize("tau", [0.0, 0.1])
def test_energy_release_of_the_head_is_the_energy_criterion(tau):
    """-dE_head/dS (both arms, S the arm length) from energies of solved heads equals u0^2: 1 at the energy
    criterion's racquet, 2 at the paper's (whose criterion counts half of it)."""
    for criterion, release in (("energy", 1.0), ("paper", 2.0)):
        s = solve_racquet(tau, criterion)
        S, h = 0.5 * s.strip_length, 1e-4
        E0 = _fixed_arm(tau, S, s.w)
        assert E0 == pytest.approx(s.energy, rel=1e-10)  # both solved to |g| < 1e-10
        Ep, Em = _fixed_arm(tau, S + h, s.w), _fixed_arm(tau, S - h, s.w)
        dE = (Ep - Em) / (2 * h)
        assert -dE == pytest.approx(release, rel=1e-7)
        assert -dE == pytest.approx(s.u_front**2, rel=1e-7)
        # E_head'' > 0: at the energy criterion's racquet the total energy E_head(S) - G S is a minimum in S
        d2E = (Ep + Em - 2 * E0) / h**2
        assert d2E > 0.1 * abs(dE) / S


def test_criteria_are_one_shape_rescaled_at_every_thickness():
    p = solve_racquet(0.1, "paper")
    e = solve_racquet(0.1 * SQRT2, "energy")
    for name in ("c", "head_length", "strip_length"):
        assert getattr(p, name) * SQRT2 == pytest.approx(getattr(e, name), rel=1e-10)
    assert p.dc_dtau == pytest.approx(e.dc_dtau, rel=1e-8)
    assert racquet_fold("paper") * SQRT2 == pytest.approx(racquet_fold("energy"), rel=1e-6)


def test_thickness_continuation_is_smooth_and_tends_to_zero_thickness():
    taus = np.round(np.arange(0.0, 0.2001, 0.01), 10)
    cv = racquet_factor_curve(taus, "paper")
    s0 = solve_racquet(0.0, "paper")
    assert cv.c[0] == pytest.approx(s0.c, abs=1e-13)
    # near zero thickness c is c(0) + c'(0) tau to second order
    tiny = solve_racquet(1e-5, "paper")
    assert tiny.c - s0.c == pytest.approx(s0.dc_dtau * 1e-5, abs=1e-9)
    # the centred differences of the curve are the tangents' dc/dtau to O(h^2)
    fd = (cv.c[2:] - cv.c[:-2]) / (taus[2:] - taus[:-2])
    assert np.max(np.abs(fd - cv.dc_dtau[1:-1])) < 2e-4
    # the centreline width narrows and the outer width grows, at every step
    assert np.all(np.diff(cv.c) < 0) and np.all(np.diff(cv.c_outer) > 0)
    assert np.all(cv.residual < 1e-6)


def test_the_declaration_module_offers_no_solver():
    """The declaration names no solver (the old re-exports of solving.racquet are gone: no import cycle)."""
    import atl_ocp.problems.racquet as declaration

    with pytest.raises(AttributeError):
        declaration.solve_racquet


def test_bad_inputs_and_the_fold():
    for bad in (-0.1, math.nan, "x"):
        with pytest.raises(ValueError):
            solve_racquet(bad)
    with pytest.raises(ValueError):
        solve_racquet(0.0, "nope")
    with pytest.raises(ValueError):
        racquet_factor_curve([0.1, 0.05])
    with pytest.raises(RacquetSolveError, match="folds at t/ell = 0.5056"):
        solve_racquet(0.6, "paper")


# --- G_c ------------------------------------------------------------------------------------------
E, NU, T, WS = 3e9, 0.4, 50e-6, 0.02


@pytest.mark.parametrize("criterion", ["paper", "energy"])
@pytest.mark.parametrize("measured", ["outer", "centreline"])
def test_racquet_measurement_round_trip(criterion, measured):
    K = plate_stiffness(E, T, NU)  # per unit width: G_c in J/m^2
    G = 2.5
    ell = math.sqrt(K / G)
    s = solve_racquet(T / ell, criterion)
    W = (s.c_outer if measured == "outer" else s.c) * ell
    r = racquet_measurement(W, T, E, NU, WS, criterion=criterion, width_measured=measured)
    assert r.G_c == pytest.approx(G, rel=1e-11)
    assert r.G_c_per_length == pytest.approx(G * WS, rel=1e-11) and r.K == pytest.approx(bending_stiffness(E, WS, T, NU))
    assert r.ell_ea == pytest.approx(ell, rel=1e-11) and r.t_over_ell == pytest.approx(T / ell, rel=1e-11)
    assert r.G_c_fixed_factor == pytest.approx(K * (1.25 / W) ** 2, rel=1e-14)
    assert r.difference == pytest.approx(r.G_c - r.G_c_fixed_factor)
    assert r.criterion == criterion and r.width_measured == measured


def test_racquet_error_propagation_against_solves():
    """The first-order contributions of W and t (through K and ell) against centred differences of root solves."""
    W, sw, st = 0.004, 1e-4, 2e-6
    r = racquet_measurement(W, T, E, NU, width_std=sw, thickness_std=st, youngs_modulus_std=1e8)
    for name, kw, x, sig in (("width_W", "width_W", W, sw), ("thickness", "thickness", T, st)):
        h = 1e-4 * x
        args = {"width_W": W, "thickness": T}
        gp = racquet_measurement(**dict(args, **{kw: x + h}), youngs_modulus=E, poisson_ratio=NU).G_c
        gm = racquet_measurement(**dict(args, **{kw: x - h}), youngs_modulus=E, poisson_ratio=NU).G_c
        assert r.contributions[name] == pytest.approx((gp - gm) / (2 * h) * sig, rel=1e-6), name
    assert r.contributions["youngs_modulus"] == pytest.approx(r.G_c / E * 1e8, rel=1e-12)
    assert r.G_c_std == pytest.approx(math.sqrt(sum(c * c for c in r.contributions.values())), rel=1e-12)
    # K and t independent (racquet_adhesion): the width's share is the same, the thickness's only through ell
    K = plate_stiffness(E, T, NU)
    a = racquet_adhesion(W, K, width_std=sw, thickness=T, thickness_std=st)
    assert a.G_c == pytest.approx(r.G_c, rel=1e-12)
    assert a.contributions["width_W"] == pytest.approx(r.contributions["width_W"], rel=1e-12)
    assert a.contributions["thickness"] == pytest.approx(r.contributions["thickness"] - 3 * r.G_c / T * st, rel=1e-9)


def test_racquet_inputs():
    with pytest.raises(ValueError, match="too small"):
        racquet_measurement(2 * T, T, E, NU)
    for kw in (dict(width_measured="middle"), dict(criterion="nope"), dict(width_std=-1.0)):
        with pytest.raises(ValueError):
            racquet_measurement(0.004, T, E, NU, **kw)
    for bad in ((0.004, T, E, 0.7), (0.004, -T, E, NU), (math.inf, T, E, NU)):
        with pytest.raises(ValueError):
            racquet_measurement(*bad)


def test_cli_racquet(capsys, tmp_path):
    argv = ["racquet", "--width", "0.004", "--thickness", "5e-5", "--youngs", "3e9", "--poisson", "0.4",
            "--width-std", "1e-4", "--criterion", "energy", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out)[:5] == ["G_c", "G_c_std", "G_c_fixed_factor", "factor", "ell_ea"]
    r = racquet_measurement(0.004, 5e-5, 3e9, 0.4, width_std=1e-4, criterion="energy")
    assert out["G_c"] == pytest.approx(r.G_c, rel=1e-12) and out["G_c_std"] == pytest.approx(r.G_c_std, rel=1e-12)
    assert out["ell_ea"] == pytest.approx(math.sqrt(r.D / r.G_c), rel=1e-12) and out["G_c_units"] == "J/m^2"
    assert out["G_c_per_length"] is None and out["criterion_other"] == "paper" and out["G_c_other"] > 0
    png = tmp_path / "racquet.png"
    assert main(argv[:-1] + ["--plot", str(png)]) == 0
    assert png.stat().st_size > 1000 and "G_c" in capsys.readouterr().out
    for extra in (["--poisson", "0.7"], ["--width", "1e-4"], ["--plot", str(tmp_path / "x.txt")],
                  ["--criterion", "nope"], ["--strip-width-std", "1e-3"]):
        assert main(argv[:-1] + extra) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow
def test_racquet_root_near_the_fold():
    """W/t = 2.3, just above the least 2.241: Newton's steps overshoot the fold and are drawn back."""
    r = racquet_measurement(2.3 * T, T, E, NU, criterion="paper")
    s = solve_racquet(r.t_over_ell, "paper")
    assert s.c_outer / s.tau == pytest.approx(2.3, rel=1e-9)
    assert 0.5 < r.t_over_ell < racquet_fold("paper")
