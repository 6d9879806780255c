"""G_c from measurements: dimensional round trip, error propagation vs Monte Carlo, racquet, input checks."""

import json
import math

import pytest

from atl_ocp import solve_loop
from atl_ocp.solving.racquet import solve_racquet
from atl_ocp.statespace.adhesion import (adhesion_energy, bending_stiffness, critical_overlap, plate_stiffness,
                                        racquet_adhesion, racquet_measurement)
from atl_ocp.cli import main
from atl_ocp.statespace.gamma_table import TableSpec, load_table

# a PVS-like strip: 10 mm wide, 0.5 mm thick, E = 1 MPa, nu = 0.5
W, T, E, NU = 0.01, 0.0005, 1.0e6, 0.5


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return load_table("paper", spec=TableSpec(tau_max=0.03), cache_dir=tmp_path_factory.mktemp("cache"))


def test_bending_stiffness():
    assert bending_stiffness(E, W, T, NU) == pytest.approx(E * W * T**3 / (12 * 0.75), rel=1e-15)
    assert plate_stiffness(E, T, NU) == pytest.approx(E * T**3 / (12 * 0.75), rel=1e-15)


@pytest.mark.parametrize("G_c, L", [(0.2, 0.05), (0.4, 0.06), (0.05, 0.1)])
def test_dimensional_round_trip(G_c, L):
    """G_c in J/m^2 (gamma D/L^2, no width), G_c w in J/m beside it."""
    Dw = plate_stiffness(E, T, NU)
    D = critical_overlap(G_c, L, T, W, E, NU)
    assert D == critical_overlap(G_c, L, T, None, E, NU)  # the width does not enter
    assert 0 < D < 0.5 * (L - T)
    # the critical overlap sits on the limiting curve ...
    assert solve_loop(D / L, T / L).gamma_paper == pytest.approx(G_c * L**2 / Dw, rel=1e-9)
    # ... and G_c comes back from it
    r = adhesion_energy(L, T, W, E, NU, D)
    assert r.G_c == pytest.approx(G_c, rel=1e-9)
    assert r.G_c_per_length == pytest.approx(G_c * W, rel=1e-9)
    assert r.K == pytest.approx(Dw * W, rel=1e-15) and r.D == pytest.approx(Dw, rel=1e-15)
    assert r.gamma_c == pytest.approx(G_c * L**2 / Dw, rel=1e-9)
    bare = adhesion_energy(L, T, None, E, NU, D)
    assert bare.G_c == r.G_c and math.isnan(bare.G_c_per_length) and math.isnan(bare.K)
    assert r.delta == D / L and r.tau == T / L and r.criterion == "paper"
    assert r.G_c_std == 0.0 and math.isnan(r.G_c_std_mc)


def test_partials_by_finite_differences():
    r = adhesion_energy(0.05, T, W, E, NU, 0.01)
    h = 1e-3
    gp, gm = solve_loop(0.2 + h, 0.01).gamma_paper, solve_loop(0.2 - h, 0.01).gamma_paper
    assert r.dgamma_ddelta == pytest.approx((gp - gm) / (2 * h), rel=1e-4)
    gp, gm = solve_loop(0.2, 0.01 + h).gamma_paper, solve_loop(0.2, 0.01 - h).gamma_paper
    assert r.dgamma_dtau == pytest.approx((gp - gm) / (2 * h), rel=1e-3)


# the second case (another length and overlap, the same code path) runs with -m slow: the default run keeps one
# Monte Carlo check of the first-order error bar and stays within its time
@pytest.mark.parametrize("L, D", [pytest.param(0.05, 0.01, marks=pytest.mark.slow), (0.1, 0.004)])
def test_first_order_error_matches_monte_carlo(table, L, D):
    std = dict(length_std=0.01 * L, thickness_std=0.02 * T, width_std=0.01 * W, youngs_modulus_std=0.03 * E,
               poisson_ratio_std=0.01, min_overlap_std=0.02 * D)
    r = adhesion_energy(L, T, W, E, 0.45, D, **std, mc_samples=40000, seed=3, table=table)
    assert r.mc_rejected == 0
    assert r.G_c_std > 0
    assert r.G_c_std_mc == pytest.approx(r.G_c_std, rel=0.05)
    assert r.G_c_mean_mc == pytest.approx(r.G_c, rel=0.02)
    # every input but the width contributes to G_c (per unit area), and the contributions add in quadrature
    assert all(abs(c) > 0 for n, c in r.contributions.items() if n != "width") and r.contributions["width"] == 0
    assert r.G_c_per_length_std == pytest.approx(math.hypot(r.G_c_std * W, r.G_c * 0.01 * W), rel=1e-12)
    assert math.sqrt(sum(c * c for c in r.contributions.values())) == pytest.approx(r.G_c_std, rel=1e-12)


def test_racquet():
    """No thickness: the solved zero-thickness factor (energy release by default), the paper's jump and 1.25 beside it."""
    K = plate_stiffness(E, T, NU)
    G = 0.2
    W_r = 1.25 * math.sqrt(K / G)
    r = racquet_adhesion(W_r, K, width_std=0.01 * W_r, D_std=0.05 * K, strip_width=W)
    assert r.G_c_fixed_factor == pytest.approx(G, rel=1e-14)
    assert r.G_c_fixed_factor_std == pytest.approx(G * math.hypot(0.02, 0.05), rel=1e-12)
    c0 = solve_racquet(0.0, "energy").c
    assert r.criterion == "energy" and r.factor == c0 and r.t_over_ell == 0.0
    assert r.G_c == pytest.approx(K * (c0 / W_r) ** 2, rel=1e-14)
    assert r.G_c_std == pytest.approx(r.G_c * math.hypot(0.02, 0.05), rel=1e-12)
    assert r.G_c_per_length == pytest.approx(r.G_c * W, rel=1e-14)
    assert r.criterion_other == "paper"
    assert r.G_c_other == pytest.approx(K * (solve_racquet(0.0, "paper").c / W_r) ** 2, rel=1e-12)
    for bad in ((0.0, K), (W_r, -1.0), (math.nan, K), (W_r, math.inf)):
        with pytest.raises(ValueError):
            racquet_adhesion(*bad)


@pytest.mark.parametrize("kw", [dict(length=-0.05), dict(length=math.nan), dict(thickness=0.0), dict(width=math.inf),
                                dict(youngs_modulus=-1.0), dict(poisson_ratio=0.6), dict(poisson_ratio=-1.0),
                                dict(min_overlap=0.0), dict(min_overlap=0.025), dict(thickness=0.011),
                                dict(length_std=-1.0), dict(criterion="nope"), dict(min_overlap="a")])
def test_adhesion_input_checks(kw):
    args = dict(length=0.05, thickness=T, width=W, youngs_modulus=E, poisson_ratio=NU, min_overlap=0.01)
    args.update(kw)
    with pytest.raises(ValueError):
        adhesion_energy(**args)


def test_cli_gc_json(capsys):
    argv = ["gc", "--length", "0.1", "--thickness", "0.0005", "--width", "0.01", "--youngs", "1e6",
            "--poisson", "0.5", "--min-overlap", "0.004", "--json", "--racquet-width", "0.01"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"K", "gamma_c", "G_c", "G_c_std", "criterion"} <= set(out)
    assert out["criterion"] == "paper" and out["G_c_units"] == "J/m^2" and out["G_c_per_length_units"] == "J/m"
    assert out["G_c"] == pytest.approx(out["gamma_c"] * out["D"] / 0.1**2, rel=1e-12)
    assert out["G_c_per_length"] == pytest.approx(out["G_c"] * 0.01, rel=1e-12)
    assert out["criterion_other"] == "energy" and out["energy_consistent"] == "energy"
    rq = out["racquet"]
    assert rq["G_c_fixed_factor"] == pytest.approx(out["D"] * (1.25 / 0.01) ** 2, rel=1e-12)
    # the same racquet as `atl racquet` (the loop's criterion)
    r = racquet_measurement(0.01, 0.0005, 1e6, 0.5, 0.01, criterion=out["criterion"])
    assert rq["G_c"] == pytest.approx(r.G_c, rel=1e-12) and rq["factor"] == pytest.approx(r.factor, rel=1e-12)
    assert rq["G_c"] == pytest.approx(out["D"] / rq["ell_ea"] ** 2, rel=1e-12)


@pytest.mark.parametrize("extra", [["--min-overlap", "0.06"], ["--poisson", "0.7"], ["--length", "-1"],
                                   ["--thickness", "0.05"], ["--length-std", "-0.1"]])
def test_cli_gc_bad_input(extra, capsys):
    base = {"--length": "0.1", "--thickness": "0.0005", "--width": "0.01", "--youngs": "1e6", "--poisson": "0.5",
            "--min-overlap": "0.004"}
    base.update(dict(zip(extra[::2], extra[1::2])))
    argv = ["gc"] + [a for kv in base.items() for a in kv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err


def test_energy_criterion_round_trip():
    pytest.importorskip("atl_ocp.analysis.energy_release")
    L, G = 0.05, 0.2
    D = critical_overlap(G, L, T, W, E, NU, criterion="energy")
    r = adhesion_energy(L, T, W, E, NU, D, criterion="energy")
    assert r.criterion == "energy" and r.G_c == pytest.approx(G, rel=1e-9)
    # the two criteria give different adhesion energies from the same measurement
    assert adhesion_energy(L, T, W, E, NU, D).G_c > r.G_c


def test_critical_overlap_on_the_scan_grid():
    """An overlap on the scan's grid (delta = 0.04): the bracket's ends keep their signs when re-evaluated."""
    from atl_ocp.statespace.adhesion import adhesion_energy, critical_overlap

    strip = dict(length=0.1, thickness=0.0005, width=0.01, youngs_modulus=1e6, poisson_ratio=0.5)
    r = adhesion_energy(min_overlap=0.004, **strip)
    assert abs(critical_overlap(r.G_c, **strip) - 0.004) < 1e-12
