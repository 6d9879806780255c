"""Command line: summaries, JSON, plots, and one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest

from atl_ocp.cli import main

JSON_KEYS = {"delta", "tau", "s1", "s2", "H_C", "u_A_s1", "u_B_s1", "gamma_paper", "energy",
             "residual", "iterations", "status"}


def test_solve_json(capsys):
    assert main(["solve", "--delta", "0.1", "--tau", "0.03", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert JSON_KEYS <= set(out)
    assert out["delta"] == 0.1 and out["tau"] == 0.03
    assert 0 < out["s1"] < out["s2"] < 1


def test_solve_summary_and_plot(tmp_path, capsys):
    png = tmp_path / "loop.png"
    assert main(["solve", "--delta", "0.2", "--plot", str(png)]) == 0
    assert "gamma_paper" in capsys.readouterr().out
    assert png.stat().st_size > 1000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp file left


@pytest.mark.parametrize(
    "argv",
    [["solve", "--delta", "0.7"], ["solve", "--delta", "nan"], ["solve"], ["solve", "--delta", "x"],
     ["solve", "--delta", "0.1", "--tau", "0.5"], ["nosuchcommand"], ["solve", "--delta", "0.1", "--intervals", "0"]],
)
def test_bad_arguments_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err


def test_plot_to_missing_directory_exit_2(tmp_path, capsys):
    assert main(["solve", "--delta", "0.2", "--plot", str(tmp_path / "no" / "x.png")]) == 2


def test_console_module_no_traceback():
    r = subprocess.run([sys.executable, "-m", "atl_ocp.cli", "solve", "--delta", "-1"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv,needle",
    [(["demo", "--out", ""], "empty"),
     (["solve", "--delta", "0.1", "--plot", "loopfig"], "must end in"),
     (["solve", "--delta", "0.1", "--plot", "adir/"], "directory"),
     (["curve", "--tau", "0", "--points", "3", "--no-progress", "--plot", "x.txt"], "must end in")],
)
def test_bad_output_names_refused_before_any_work(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "adir").mkdir()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and err.startswith("atl: error:")
    # nothing written: neither the figure, nor the CSV, nor a temporary file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"]


def test_results_are_read_only():
    from atl_ocp import solve_loop

    s = solve_loop(0.1, 0.0)
    with pytest.raises(ValueError):
        s.A.x[0] = 1.0
    with pytest.raises(ValueError):
        s.w[0] = 1.0


def test_no_solution_message_names_the_thickness_reached(capsys):
    # beyond the end of the tau = 0.2 family: a clear one-line error, exit status 1
    assert main(["solve", "--delta", "0.3", "--tau", "0.2"]) == 1
    # the error is one line; a first use of a mesh may print its "building" notices before it (on purpose)
    lines = [x for x in capsys.readouterr().err.strip().splitlines() if not x.startswith("atl_ocp: building")]
    assert len(lines) == 1 and "homotopy in thickness" in lines[0]


def test_gc_monte_carlo_refuses_too_few_or_truncated_samples(capsys):
    base = ["gc", "--length", "0.1", "--thickness", "0.0005", "--width", "0.01", "--youngs", "1e6",
            "--poisson", "0.5", "--min-overlap", "0.004"]
    assert main(base + ["--mc", "1", "--length-std", "0.001"]) == 2
    assert "at least" in capsys.readouterr().err
    # a standard error of the overlap larger than the overlap: most samples leave the model's range
    assert main(base + ["--mc", "1000", "--min-overlap-std", "0.05"]) == 2
    assert "outside the model's range" in capsys.readouterr().err


def test_cache_dir_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["classify", "--delta0", "0.1", "--gamma0", "20", "--cache-dir", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_paths_csv_column_names_with_units_or_without(tmp_path):
    from atl_ocp.cli.paths import read_experiments

    rows = "0.1,0.0005,0.004,,equilibrium\n0.1,0.0005,0.01,0.006,overhang\n"
    material = {"width": 0.01, "youngs": 1e6, "poisson": 0.5, "gc": 0.2}
    got = []
    for header in ("L_m,t_m,Delta_initial_m,Delta_final_m,outcome", "L,t,Delta_initial,Delta_final,outcome",
                   "L (m),t [m],Delta_initial (m),Delta_final (m),Outcome"):
        f = tmp_path / "e.csv"
        f.write_text(header + "\n" + rows)
        got.append(read_experiments(str(f), material))
    assert got[0] == got[1] == got[2]
    assert got[0][1].delta0 == pytest.approx(0.1) and got[0][1].outcome == "overhang"


@pytest.mark.parametrize(
    "argv",
    [["curve", "--no-progress", "--points", "3", "--out", "c.csv", "--plot", "/proc/x.png"],
     ["solve", "--delta", "0.1", "--plot", ""],
     ["curve", "--no-progress", "--delta-min", "0.3", "--delta-max", "0.2", "--points", "3"]],
)
def test_unwritable_or_empty_outputs_and_bad_ranges_fail_first(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # nothing was computed and printed before the error
    err = captured.err.strip()
    assert err.startswith("atl: error:") and "\n" not in err and ".atl" not in err  # names the user's path
    assert list(tmp_path.iterdir()) == []
