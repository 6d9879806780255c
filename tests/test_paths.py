"""Opening paths, outcomes, bounding curve and the cached gamma_c(delta, tau) table."""

import json
import math

import numpy as np
import pytest

from atl_ocp import Tolerance, solve_loop
from atl_ocp.cli import main
from atl_ocp.statespace.gamma_table import (CACHE_ENV, TableSpec, build_table, cache_file, default_cache_dir,
                                 gamma_c_zero_overlap, load_table)
from atl_ocp.statespace.paths import (SCALING_Y0, PathOutOfRange, bounding_curve, classify, opening_path, path_state,
                           scaling_relation)

SMALL = TableSpec(tau_max=0.06)


@pytest.fixture(scope="module")
def paper_table(tmp_path_factory):
    return load_table("paper", spec=SMALL, cache_dir=tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def energy_table(tmp_path_factory):
    return load_table("energy", spec=TableSpec(tau_max=0.0), cache_dir=tmp_path_factory.mktemp("cache_e"))


def _direct_gamma(delta, tau, criterion="paper"):
    return solve_loop(delta, tau).gamma(criterion)  # cold: independent of the warm-started chain


# -- paths ---------------------------------------------------------------------


def test_opening_path_formulas():
    p = opening_path(0.3, 50.0, 0.02, samples=51)
    assert p.x[0] == 0 and p.x[-1] == 0.3 and p.delta[0] == 0.3 and p.delta[-1] == 0.0
    np.testing.assert_allclose(p.delta, (0.3 - p.x) / (1 - p.x), atol=1e-15)
    np.testing.assert_allclose(p.gamma, 50.0 * (1 - p.x) ** 2, rtol=1e-15)
    np.testing.assert_allclose(p.tau, 0.02 / (1 - p.x), rtol=1e-15)
    np.testing.assert_allclose(p.gamma * (1 - p.delta) ** 2, p.y0, rtol=1e-13)  # one member of the family
    assert p.x_tau_max == pytest.approx(0.9)


def test_scaling_relation_is_a_path():
    d0 = 0.35
    p = opening_path(d0, SCALING_Y0 / (1 - d0) ** 2)
    np.testing.assert_allclose(scaling_relation(p.delta), p.gamma, rtol=1e-13)
    assert scaling_relation(0.0) == pytest.approx(2 * math.pi**2)


@pytest.mark.parametrize("args", [(0.0, 10, 0), (0.5, 10, 0), (0.46, 10, 0.1), (0.1, 0, 0), (0.1, -1, 0),
                                  (0.1, math.nan, 0), (0.1, 10, 0.25), (0.1, math.inf, 0), ("x", 10, 0)])
def test_bad_imposed_state(args):
    with pytest.raises(ValueError):
        opening_path(*args)
    with pytest.raises(ValueError):
        classify(*args)


# -- outcomes ------------------------------------------------------------------


def test_equilibrium_above_and_overhang_below(paper_table):
    gc = _direct_gamma(0.2, 0.02)
    above = classify(0.2, gc * 1.001, 0.02, table=paper_table)
    assert above.kind == "equilibrium" and above.overhang == 0.0 and above.delta == 0.2
    below = classify(0.2, gc * 0.999, 0.02, table=paper_table)
    assert below.kind == "overhang" and 0 < below.overhang < 0.2


@pytest.mark.parametrize("state", [(0.1, 20.0, 0.0), (0.3, 60.0, 0.03), (0.4, 60.0, 0.03), (0.1, 20.0, 0.01)])
def test_overhang_final_state_on_curve_and_on_path(paper_table, state):
    o = classify(*state, table=paper_table)
    assert o.kind == "overhang" and o.criterion == "paper"
    # exactly on the path
    assert (o.delta, o.gamma, o.tau) == path_state(o.overhang, *state)
    # on the curve, by an independent (cold) solve
    assert abs(o.gamma - _direct_gamma(o.delta, o.tau)) <= 1e-7 * max(1.0, o.gamma)
    # and the path was below the curve before it
    for frac in (0.0, 0.5, 0.9):
        d, g, t = path_state(frac * o.overhang, *state)
        assert g < _direct_gamma(d, t)


def _direct_margins(delta0, gamma0, tau0, n):
    """gamma - gamma_c along the path, by a warm-started sweep of direct solves (independent of classify)."""
    deltas = np.linspace(delta0, 0.005, n)
    xs = (delta0 - deltas) / (1 - deltas)
    out, sol = [], None
    for x in xs:
        d, g, t = path_state(x, delta0, gamma0, tau0)
        sol = solve_loop(d, t, guess=sol)
        out.append(g - sol.gamma_paper)
    return xs, np.array(out)


def test_path_crossing_more_than_once_takes_the_first(paper_table):
    # at tau = 0 the paper's gamma_c (1 - delta)^2 rises to ~34.6 near delta 0.28, dips to ~25.8 near 0.43,
    # and rises again: the path with y0 = 30 from delta0 = 0.47 crosses the curve three times
    delta0, y0 = 0.47, 30.0
    gamma0 = y0 / (1 - delta0) ** 2
    xs, f = _direct_margins(delta0, gamma0, 0.0, 120)
    signs = np.sign(f)
    changes = np.flatnonzero(signs[1:] != signs[:-1])
    assert f[0] < 0 and len(changes) >= 2
    o = classify(delta0, gamma0, table=paper_table)
    assert o.kind == "overhang"
    assert xs[changes[0]] <= o.overhang <= xs[changes[0] + 1]
    assert abs(o.gamma - _direct_gamma(o.delta, 0.0)) <= 1e-7 * o.gamma


def test_bounding_curve_separates_overhang_from_unravel_tau0(paper_table):
    g0, err = gamma_c_zero_overlap(0.0, "paper")
    assert err < 1e-5
    assert g0 == pytest.approx(1.5 * math.pi**2, rel=1e-6)
    for delta0 in (0.2, 0.35):
        gb = bounding_curve(delta0, 0.0, "paper")
        assert gb == pytest.approx(g0 / (1 - delta0) ** 2, rel=1e-12)
        up = classify(delta0, gb * 1.01, table=paper_table)
        down = classify(delta0, gb * 0.99, table=paper_table)
        assert up.kind == "overhang" and down.kind == "unravel"
        assert up.delta < 0.02  # settles at a small overlap, near the curve's delta -> 0 end
        assert down.delta is None and down.overhang is None


def test_bounding_curve_finite_thickness(paper_table):
    delta0, tau0 = 0.2, 0.02
    gb = bounding_curve(delta0, tau0, "paper", table=paper_table)
    t_end = tau0 / (1 - delta0)
    assert gb == pytest.approx(paper_table.gamma_zero(t_end) / (1 - delta0) ** 2, rel=1e-12)
    assert classify(delta0, gb * 1.02, tau0, table=paper_table).kind == "overhang"
    assert classify(delta0, gb * 0.98, tau0, table=paper_table).kind == "unravel"


def test_path_leaving_tau_range_is_reported(paper_table):
    # tau reaches 0.2 at x = 1 - 0.19/0.2 = 0.05, long before delta = 0
    with pytest.raises(PathOutOfRange, match="tau=0.2"):
        classify(0.1, 5.0, 0.19, table=paper_table)


# -- the table -----------------------------------------------------------------


def test_table_error_bound_holds_at_fresh_points(paper_table):
    t = paper_table
    assert t.criterion == "paper" and t.check_error.size > 50
    assert np.isfinite(t.error_bound)
    rng = np.random.default_rng(1)
    for _ in range(12):
        tau = float(rng.uniform(0, 0.06))
        delta = float(rng.uniform(0.001, 0.4))
        g_tab = t.gamma(delta, tau)
        assert abs(g_tab - _direct_gamma(delta, tau)) <= t.error_bound_at(delta, tau)
    assert math.isnan(t.gamma(0.3, 0.1))  # outside the traced rows
    assert t.gamma_zero(0.0) == pytest.approx(1.5 * math.pi**2, rel=1e-6)


def test_cache_roundtrip_and_rebuild(tmp_path):
    spec = TableSpec(tau_max=0.0, delta_step=0.05)
    a = load_table("paper", spec=spec, cache_dir=tmp_path)
    f = cache_file("paper", tmp_path)
    meta = json.loads(f.read_text())["metadata"]
    assert meta["criterion"] == "paper" and meta["mesh"]["intervals"] == a.mesh.intervals
    assert "tolerance" in meta and "version" in meta
    b = load_table("paper", spec=spec, cache_dir=tmp_path)
    assert b.source == str(f) and a.source == "built"
    np.testing.assert_array_equal(b.row_gammas[0], a.row_gammas[0])
    assert b.gamma(0.123, 0.0) == a.gamma(0.123, 0.0)
    # a different tolerance (or mesh, criterion, version) is rebuilt and rewritten
    c = load_table("paper", spec=spec, cache_dir=tmp_path, tolerance=Tolerance(residual=5e-5))
    assert c.source == "built"
    assert json.loads(f.read_text())["metadata"]["tolerance"]["residual"] == 5e-5
    # a corrupt file is rebuilt; no temporary files are left behind
    f.write_text("{not json")
    assert load_table("paper", spec=spec, cache_dir=tmp_path, tolerance=Tolerance(residual=5e-5)).source == "built"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gamma_c_paper.json"]


def test_cache_dir_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert default_cache_dir() == tmp_path / "x" / "atl_ocp"


def test_table_single_row_build_is_checked(tmp_path):
    t = build_table("paper", spec=TableSpec(tau_max=0.0, delta_step=0.05))
    assert t.check_error.size > 0 and np.all(t.check_error <= t.error_bound)


# -- energy criterion ----------------------------------------------------------


def test_energy_criterion_outcomes(energy_table):
    g0, err = gamma_c_zero_overlap(0.0, "energy")
    assert g0 == pytest.approx(math.pi**2, rel=1e-6)  # gamma_energy -> pi^2 as delta -> 0 (MODEL.md)
    assert energy_table.gamma_zero(0.0) == pytest.approx(g0, rel=1e-9)
    o = classify(0.3, 25.0, 0.0, "energy", table=energy_table)
    assert o.kind == "overhang" and o.criterion == "energy"
    assert (o.delta, o.gamma, o.tau) == path_state(o.overhang, 0.3, 25.0, 0.0)
    assert abs(o.gamma - _direct_gamma(o.delta, 0.0, "energy")) <= 1e-7 * o.gamma
    gb = bounding_curve(0.25, 0.0, "energy")
    assert classify(0.25, 1.01 * gb, 0.0, "energy", table=energy_table).kind == "overhang"
    assert classify(0.25, 0.99 * gb, 0.0, "energy", table=energy_table).kind == "unravel"
    gc = _direct_gamma(0.25, 0.0, "energy")
    assert classify(0.25, 1.001 * gc, 0.0, "energy", table=energy_table).kind == "equilibrium"


def test_mismatched_table_is_refused(paper_table):
    with pytest.raises(ValueError, match="table is for criterion"):
        classify(0.3, 10.0, 0.0, "energy", table=paper_table)


# -- command line --------------------------------------------------------------


def test_cli_classify_equilibrium_json(capsys, tmp_path):
    # an equilibrium needs no table: nothing is built
    assert main(["classify", "--delta0", "0.1", "--gamma0", "40", "--json", "--cache-dir", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"kind", "delta", "gamma", "tau", "overhang", "criterion"} <= set(out)
    assert out["kind"] == "equilibrium" and out["criterion"] == "paper" and out["overhang"] == 0.0
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [["classify", "--delta0", "0.6", "--gamma0", "20"],
                                  ["classify", "--delta0", "0.1", "--gamma0", "-2"],
                                  ["classify", "--delta0", "0.1", "--gamma0", "nan"],
                                  ["classify", "--delta0", "0.1", "--gamma0", "20", "--tau0", "0.3"],
                                  ["classify", "--delta0", "0.1", "--gamma0", "20", "--criterion", "x"]])
def test_cli_classify_bad_input(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err


CSV_HEADER = "L_m,t_m,Delta_initial_m,Delta_final_m,outcome\n"


def test_cli_paths_bad_rows_reported_by_line(tmp_path, capsys):
    f = tmp_path / "e.csv"
    f.write_text(CSV_HEADER + "0.05,0.0005,0.01,,equilibrium\n"   # line 2 fine
                 "0.05,abc,0.01,,equilibrium\n"                     # line 3 bad number
                 "0.05,0.0005,0.01,0.02,overhang\n"                 # line 4 final > initial
                 "0.05,0.0005,0.01,,maybe\n"                        # line 5 bad outcome
                 "0.05,0.0005,0.03,,unravel\n")                     # line 6 overlap above (L-t)/2
    rc = main(["paths", str(f), "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5", "--gc", "0.2"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "4 bad row(s)" in err
    for line in (3, 4, 5, 6):
        assert f"line {line}:" in err
    assert "line 2:" not in err


def test_cli_paths_missing_column_and_material(tmp_path, capsys):
    f = tmp_path / "e.csv"
    f.write_text("L_m,t_m,outcome\n0.05,0.0005,unravel\n")
    assert main(["paths", str(f), "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5", "--gc", "0.2"]) == 2
    assert "missing column" in capsys.readouterr().err
    g = tmp_path / "g.csv"
    g.write_text(CSV_HEADER + "0.05,0.0005,0.01,,equilibrium\n")
    assert main(["paths", str(g)]) == 2  # no material given
    assert "line 2" in capsys.readouterr().err
    assert main(["paths", str(tmp_path / "none.csv"), "--gc", "1"]) == 2


@pytest.mark.slow
def test_cli_paths_end_to_end(tmp_path, capsys):
    f = tmp_path / "e.csv"
    f.write_text(CSV_HEADER + "0.06,0.0005,0.004,,equilibrium\n0.06,0.0005,0.02,0.008,overhang\n"
                 "0.04,0.0005,0.008,,unravel\n")
    png = tmp_path / "p.png"
    argv = ["paths", str(f), "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5", "--gc", "0.2",
            "--plot", str(png), "--cache-dir", str(tmp_path / "cache")]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "3 experiments" in out and png.stat().st_size > 10000
    assert "predicted outcome = observed in 3" in out

    # the imposed states, computed here from the SI inputs: K = E w t^3 / (12 (1 - nu^2))
    K = 1e6 * 0.01 * 0.0005**3 / (12 * (1 - 0.5**2))
    rows = [(2, 0.06, 0.004, "equilibrium"), (3, 0.06, 0.02, "overhang"), (4, 0.04, 0.008, "unravel")]
    states = {line: (Di / L, 0.002 * L**2 / K, 0.0005 / L) for line, L, Di, _ in rows}
    # predicted outcome per row, by classify() run directly (same criterion, mesh, tolerance and cache)
    direct = {line: classify(*states[line], "paper", cache_dir=tmp_path / "cache") for line in states}
    assert [direct[line].kind for line, *_ in rows] == [obs for *_, obs in rows]  # all three agree
    printed = {}
    for text in out.splitlines():
        f = text.split()
        if len(f) == 10 and f[0] in ("2", "3", "4"):
            printed[int(f[0])] = f
    assert sorted(printed) == [2, 3, 4], out
    for line, _L, _Di, observed in rows:
        f, o = printed[line], direct[line]
        # the table prints delta0 and tau0 to 4 decimals, gamma0 to 3: half a unit of the last digit
        d0, g0, t0 = states[line]
        assert abs(float(f[1]) - d0) <= 5e-5 and abs(float(f[2]) - g0) <= 5e-4 and abs(float(f[3]) - t0) <= 5e-5
        assert f[4] == observed and f[5] == o.kind
        if o.kind == "unravel":
            assert f[7] == "-" and f[9] == "-"
        else:
            assert abs(float(f[7]) - o.delta) <= 5e-5 and abs(float(f[9]) - o.overhang) <= 5e-5
    # the overhang row's observed final state: X = 0.012, L = 0.048, delta = 0.008 / 0.048, x = X / L0
    assert abs(float(printed[3][6]) - 0.008 / 0.048) <= 5e-5 and abs(float(printed[3][8]) - 0.2) <= 5e-5
    assert 0 < direct[3].overhang < 0.3 and direct[2].overhang == 0.0

    # --json (the table is cached now): full precision, the same numbers as classify()
    assert main([*argv[:-4], "--cache-dir", str(tmp_path / "cache"), "--json"]) == 0
    recs = [json.loads(text) for text in capsys.readouterr().out.splitlines()]
    assert [r["line"] for r in recs] == [2, 3, 4]
    for r in recs:
        o = direct[r["line"]]
        assert (r["delta0"], r["gamma0"], r["tau0"]) == pytest.approx(states[r["line"]], rel=1e-12)
        assert r["predicted"] == o.kind and r["prediction"]["kind"] == o.kind
        for key in ("delta", "gamma", "tau", "overhang"):
            want = getattr(o, key)
            assert r["prediction"][key] == (None if want is None else pytest.approx(want, rel=1e-12, abs=1e-15))


@pytest.mark.slow
def test_energy_criterion_finite_thickness(tmp_path):
    pytest.importorskip("atl_ocp.analysis.energy_release")
    table = load_table("energy", spec=SMALL, cache_dir=tmp_path)
    state = (0.3, 40.0, 0.02)
    o = classify(*state, "energy", table=table)
    assert o.kind == "overhang"
    assert (o.delta, o.gamma, o.tau) == path_state(o.overhang, *state)
    assert abs(o.gamma - _direct_gamma(o.delta, o.tau, "energy")) <= 1e-7 * o.gamma
    gb = bounding_curve(0.2, 0.02, "energy", table=table)
    assert classify(0.2, gb * 1.02, 0.02, "energy", table=table).kind == "overhang"
    assert classify(0.2, gb * 0.98, 0.02, "energy", table=table).kind == "unravel"


def test_table_build_says_what_why_and_where(tmp_path, capsys):
    spec = TableSpec(tau_max=0.0, delta_step=0.05)
    load_table("paper", spec=spec, cache_dir=tmp_path)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "building the gamma_c table of the paper criterion" in err[0]
    assert "not cached yet" in err[0] and str(cache_file("paper", tmp_path)) in err[0]
    load_table("paper", spec=spec, cache_dir=tmp_path)  # read from the cache: silent
    assert capsys.readouterr().err == ""
    load_table("paper", spec=spec, cache_dir=tmp_path, tolerance=Tolerance(residual=5e-5))
    assert "made for another" in capsys.readouterr().err
    cache_file("paper", tmp_path).write_text("{not json")
    load_table("paper", spec=spec, cache_dir=tmp_path, announce=False)
    assert capsys.readouterr().err == ""
