"""One unit for G_c: every command and function that reports G_c gives the same number, in J/m^2, for one strip.

The strip: L = 0.1 m, t = 0.5 mm, w = 1 cm, E = 1 MPa, nu = 0.5, critical overlap 4 mm.
``G_c = gamma_c D / L^2`` with ``D = E t^3 / (12 (1 - nu^2))`` (per unit area); with the width,
``G_c_per_length = G_c w`` (J/m). The racquet of the same strip is drawn at the width that the
loop's G_c predicts (under the same criterion), so it must give the same G_c back.
"""

from __future__ import annotations

import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from atl_ocp.cli import main
from atl_ocp.solving.racquet import solve_racquet
from atl_ocp.solving.loop.solve import solve_loop
from atl_ocp.statespace.adhesion import adhesion_energy, plate_stiffness, racquet_measurement

L, T, W, E, NU, DMIN = 0.1, 5e-4, 0.01, 1e6, 0.5, 0.004
STRIP = ["--thickness", str(T), "--youngs", str(E), "--poisson", str(NU)]
D = E * T**3 / (12 * (1 - NU**2))


@pytest.fixture(scope="module")
def loop():
    return adhesion_energy(L, T, W, E, NU, DMIN)


def _number(text: str, label: str, unit: str) -> float:
    m = re.search(rf"{re.escape(label)}\s*=\s*([-+0-9.eE]+)(?: \+- [-+0-9.eE]+)? {re.escape(unit)}(?:\s|$)", text)
    assert m, (label, unit, text)
    return float(m.group(1))


def _racquet_width(G_c: float, criterion: str) -> float:
    """The outer width of the racquet of this strip at this G_c (J/m^2): c_outer(t/ell) ell, ell = sqrt(D/G_c)."""
    ell = math.sqrt(D / G_c)
    return solve_racquet(T / ell, criterion).c_outer * ell


def test_the_definition(loop):
    assert plate_stiffness(E, T, NU) == pytest.approx(D, rel=1e-15)
    assert loop.G_c == pytest.approx(solve_loop(DMIN / L, T / L).gamma_paper * D / L**2, rel=1e-9)
    assert loop.G_c_per_length == pytest.approx(loop.G_c * W, rel=1e-15)
    assert adhesion_energy(L, T, None, E, NU, DMIN).G_c == loop.G_c  # the width does not enter


def test_atl_gc(loop, capsys):
    argv = ["gc", "--length", str(L), "--width", str(W), "--min-overlap", str(DMIN)] + STRIP
    assert main(argv + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["G_c"] == pytest.approx(loop.G_c, rel=1e-12) and out["G_c_units"] == "J/m^2"
    assert out["G_c_per_length"] == pytest.approx(loop.G_c_per_length, rel=1e-12) and out["G_c_per_length_units"] == "J/m"
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert _number(text, "G_c", "J/m^2") == pytest.approx(loop.G_c, rel=1e-5)
    assert _number(text, "G_c w", "J/m") == pytest.approx(loop.G_c_per_length, rel=1e-5)
    assert "energy-consistent: criterion energy" in text
    # the other criterion beside it, from the same loop
    other = adhesion_energy(L, T, W, E, NU, DMIN, criterion="energy")
    assert out["G_c_other"] == pytest.approx(other.G_c, rel=1e-12) and out["criterion_other"] == "energy"


@pytest.mark.parametrize("criterion", ["energy", "paper"])
def test_racquet_of_the_same_strip(loop, criterion, capsys):
    G = loop.G_c if criterion == "paper" else adhesion_energy(L, T, W, E, NU, DMIN, criterion="energy").G_c
    Wr = _racquet_width(G, criterion)
    r = racquet_measurement(Wr, T, E, NU, W, criterion=criterion)
    assert r.G_c == pytest.approx(G, rel=1e-9) and r.G_c_per_length == pytest.approx(G * W, rel=1e-9)
    argv = ["racquet", "--width", repr(Wr), "--strip-width", str(W), "--criterion", criterion] + STRIP
    assert main(argv + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["G_c"] == pytest.approx(G, rel=1e-9) and out["G_c_units"] == "J/m^2"
    assert out["G_c_per_length"] == pytest.approx(G * W, rel=1e-9)
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert _number(text, "G_c", "J/m^2") == pytest.approx(G, rel=1e-5)
    assert _number(text, "G_c w", "J/m") == pytest.approx(G * W, rel=1e-5)
    # the same racquet through atl gc --racquet-width, under the loop's criterion
    assert main(["gc", "--length", str(L), "--width", str(W), "--min-overlap", str(DMIN), "--racquet-width", repr(Wr),
                 "--criterion", criterion, "--json"] + STRIP) == 0
    rq = json.loads(capsys.readouterr().out)["racquet"]
    assert rq["G_c"] == pytest.approx(G, rel=1e-9) and rq["G_c_per_length"] == pytest.approx(G * W, rel=1e-9)


def test_default_racquet_criterion_is_the_energy_release():
    r = racquet_measurement(0.004, 5e-5, 3e9, 0.4, 0.01)
    assert r.criterion == "energy" and r.criterion_other == "paper"
    # at zero thickness the energy release gives W = 1.2365700243 ell, the paper's jump 0.8743870496 ell
    assert solve_racquet(0.0, "energy").c == pytest.approx(1.2365700243, abs=1e-10)
    assert r.G_c_other / r.G_c == pytest.approx((r.factor_other / r.factor) ** 2, rel=1e-12)


def test_photograph_and_track(loop):
    """photo_adhesion (atl image --fit) and a tracked frame (atl track) read G_c the same way."""
    from atl_ocp.images.adhesion import photo_adhesion
    from atl_ocp.images.batch import ROW_KEYS, _frame_adhesion

    sol = solve_loop(DMIN / L, T / L)
    fit = SimpleNamespace(solution=sol, delta=DMIN / L, tau=T / L, covariance_delta_tau=np.zeros((2, 2)),
                          mesh=sol.mesh, tolerance=sol.tolerance, has_overhang=True, verdict="good", reason="",
                          delta_std=0.0, tau_std=0.0, overhang=0.0, overhang_std=0.0, distance=0.0)
    a = photo_adhesion(fit, L, T, W, E, NU)
    assert a.G_c == pytest.approx(loop.G_c, rel=1e-12) and a.G_c_per_length == pytest.approx(loop.G_c_per_length,
                                                                                                rel=1e-12)
    # a frame whose loop is 0.8 of the first frame's: its own length 0.8 L, so G_c scales by 1/0.8^2 at one gamma_c
    row = {k: None for k in ROW_KEYS} | {"file": "f.png", "verdict": "good", "reason": "", "delta": DMIN / L}
    physics = dict(length=L / 0.8, thickness=T, width=W, youngs_modulus=E, poisson_ratio=NU, criterion="paper")
    frame = _frame_adhesion(row, fit, physics, 0.8)
    assert frame["G_c"] == pytest.approx(loop.G_c, rel=1e-12)
    assert frame["G_c_per_length"] == pytest.approx(loop.G_c_per_length, rel=1e-12)


def test_paths_reads_G_c_in_J_per_m2(loop, tmp_path, capsys):
    """An experiment imposed at the loop's own G_c sits at gamma0 = gamma_c (no width needed)."""
    f = tmp_path / "e.csv"
    f.write_text(f"L_m,t_m,Delta_initial_m,Delta_final_m,outcome\n{L},{T},{DMIN},,equilibrium\n")
    assert main(["paths", str(f), "--youngs", str(E), "--poisson", str(NU), "--gc", repr(loop.G_c), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out.splitlines()[0])
    assert rec["gamma0"] == pytest.approx(loop.gamma_c, rel=1e-12)


def test_track_frames_own_length_and_bounds(loop, monkeypatch):
    """atl track: each frame's G_c at its own length; a frame after which the loop still peels is an upper bound."""
    import atl_ocp.images.batch as batch

    sol = solve_loop(DMIN / L, T / L)
    sizes = iter([1000.0, 900.0, 800.0, 800.0])

    def fake_fit_photo(name, opts, image=None):
        fit = SimpleNamespace(solution=sol, delta=DMIN / L, tau=T / L, covariance_delta_tau=np.zeros((2, 2)),
                              mesh=sol.mesh, tolerance=sol.tolerance, has_overhang=True, verdict="good", reason="",
                              delta_std=0.0, tau_std=0.0, overhang=0.01, overhang_std=0.0, distance=0.0,
                              L_px=next(sizes))
        return batch.fit_row(fit, None, str(name), None), None, fit, None

    monkeypatch.setattr(batch, "fit_photo", fake_fit_photo)
    physics = dict(length=L, thickness=T, width=W, youngs_modulus=E, poisson_ratio=NU, criterion="paper")
    tr = batch.track(["f0", "f1", "f2", "f3"], {"physics": physics})
    g = [r["G_c"] for r in tr.rows]
    for k, scale in enumerate((1.0, 0.9, 0.8, 0.8)):  # one gamma_c, so G_c grows as 1/L^2 of the frame's own L
        assert g[k] == pytest.approx(loop.G_c / scale**2, rel=1e-12)
    assert [r["bound"] for r in tr.rows] == ["upper", "upper", "equal", "equal"]
