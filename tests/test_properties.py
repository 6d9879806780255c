"""Property-based tests (hypothesis): every input gives a certified, physical-or-flagged answer or one clear line.

The default run is derandomised (a fixed sequence of examples) and small; ``-m slow`` runs a larger
random sweep. Each command runs with a wall-clock bound (:data:`TIME_BOUND`: ``atl --time-limit``; a
direct solve, an interval timer that raises a BaseException the solver cannot catch).
"""

from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from atl_ocp.cli import main
from atl_ocp.solving.loop.solve import SolveError, max_overlap, solve_loop

settings.register_profile("atl-default", derandomize=True, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.register_profile("atl-slow", derandomize=False, deadline=None, database=None, max_examples=200,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
settings.load_profile("atl-default")

#: Wall-clock bound of one command in these tests (s).
TIME_BOUND = 60.0


class _Overtime(BaseException):
    """Raised by the interval timer: the command ran past :data:`TIME_BOUND`."""


def _bounded(fn, *a):
    def alarm(signum, frame):
        raise _Overtime
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, TIME_BOUND)
    try:
        return fn(*a)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


# ---------------------------------------------------------------------------
# the solver over the domain


@st.composite
def states(draw):
    tau = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.2), st.sampled_from([0.2, 1e-6])))
    hi = max_overlap(tau)
    delta = draw(st.one_of(st.floats(1e-4, hi - 1e-4), st.sampled_from([1e-4, hi - 1e-4])))
    return delta, tau


def _check_solution(delta, tau):
    try:
        sol = _bounded(solve_loop, delta, tau)
    except SolveError as exc:
        text = str(exc)
        assert f"delta={delta:.10g}" in text and "\n" not in text
        assert "status Newton: converged" not in text and "Solve_Succeeded" not in text
        return None
    assert sol.residual <= sol.tolerance.residual
    assert sol.branch == "principal" or sol.branch.startswith(("unverified", "other"))
    assert not sol.branch.startswith("other")  # never from beyond a fold unless asked for
    c = sol.contact
    u = np.concatenate([np.abs(sol.A.u), np.abs(sol.B.u), np.abs(sol.C.u)])
    if sol.physical:
        assert c.violations == () and c.reason == ""
        assert float(u.max()) * tau / 2 < 1  # both faces keep a positive radius
    else:
        assert c.violations and all(v.message in c.reason for v in c.violations)
    if tau == 0.0:
        assert sol.s1 == pytest.approx(delta, abs=1e-9)
        assert sol.s2 == pytest.approx(1 - delta, abs=1e-9)
        assert sol.u_B_s1 == pytest.approx(2 * sol.u_A_s1, rel=1e-7)
    return sol


@settings(max_examples=6)
@given(states())
def test_random_states_are_certified_and_physical_or_flagged(state):
    _check_solution(*state)


@pytest.mark.slow
@settings(settings.get_profile("atl-slow"), max_examples=150)
@given(states())
def test_random_states_sweep(state):
    _check_solution(*state)


# ---------------------------------------------------------------------------
# the command line: random argument vectors


NUMBERS = st.one_of(
    st.sampled_from(["0", "-1", "-1e6", "1e308", "-1e308", "1e-300", "nan", "inf", "-inf", "abc", "", "1e6", "0.5",
                     "0.1", "0.03", "2", "1000000000", "3.5"]),
    st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
)
SMALL_VALID = {
    "solve": {"--delta": ["0.1", "0.3"], "--tau": ["0", "0.03"], "--intervals": ["6", "12"], "--degree": ["4", "5"]},
    "check": {"--delta": ["0.2"], "--n": ["8", "20"], "--front": ["inner", "interface"]},
    "curve": {"--tau": ["0"], "--points": ["2", "3"], "--delta-max": ["0.2"], "--no-progress": None},
    "gc": {"--length": ["0.1"], "--thickness": ["0.0005"], "--width": ["0.01"], "--youngs": ["1e6"],
           "--poisson": ["0.5"], "--min-overlap": ["0.004"], "--racquet-width": ["0.005"]},
    "classify": {"--delta0": ["0.1"], "--gamma0": ["-1", "0"], "--tau0": ["0"]},
    "paths": {"--youngs": ["-1", "0"], "--width": ["0.01"]},
    "image": {"--step": ["1", "0.1"], "--sigma": ["1", "1e6"], "--smooth-window": ["5", "0"]},
    "demo": {},
}
FLAGS = {cmd: sorted(set(v) | {"--json", "--plot", "--out"}) for cmd, v in SMALL_VALID.items()}


@st.composite
def argvs(draw, tmp):
    cmd = draw(st.sampled_from(sorted(SMALL_VALID)))
    argv = [cmd]
    if cmd == "paths":
        argv.append(str(tmp / "missing.csv") if draw(st.booleans()) else str(tmp / "rows.csv"))
    if cmd == "image":
        argv.append(str(tmp / draw(st.sampled_from(["photo.png", "missing.png", "noise.png"]))))
    valid = SMALL_VALID[cmd]
    for flag in draw(st.lists(st.sampled_from(FLAGS[cmd]), max_size=6)):
        if flag == "--json" or valid.get(flag, ()) is None:
            argv.append(flag)
        elif flag in ("--plot", "--out"):
            argv += [flag, str(tmp / draw(st.sampled_from(["o.png", "o.csv", "o.txt", "a" * 300 + ".png",
                                                          "nodir/x.png"])))]
        elif valid.get(flag) and draw(st.booleans()):
            argv += [flag, draw(st.sampled_from(valid[flag]))]
        else:
            argv += [flag, draw(NUMBERS)]
    # required arguments for commands that must not start long work in the default run
    if cmd in ("classify",) and "--gamma0" not in argv:
        argv += ["--gamma0", "-1"]
    if cmd == "curve" and "--points" not in argv:
        argv += ["--points", "3"]
    for flag in ("--out", "--plot"):  # the default names are written to the working directory: give them here
        if cmd == "curve" and flag not in argv:
            argv += [flag, str(tmp / ("o.csv" if flag == "--out" else "o.png"))]
    if cmd == "demo" and "--out" not in argv:
        argv += ["--out", str(tmp / "demo.txt")]  # not a figure name: refused before the six solves
    return argv


def _fixtures(tmp):
    from PIL import Image

    rng = np.random.default_rng(0)
    Image.fromarray((rng.random((40, 40)) * 255).astype(np.uint8)).save(tmp / "noise.png")
    Image.fromarray(np.zeros((30, 30), np.uint8)).save(tmp / "photo.png")
    (tmp / "rows.csv").write_text("L_m,t_m,Delta_initial_m,Delta_final_m,outcome\n1e308,0.001,0.01,,equilibrium\n")


def _run_argv(argv, tmp, capsys):
    import time

    before = set(os.listdir(tmp))
    t0 = time.perf_counter()
    code = main(["--time-limit", f"{TIME_BOUND:g}", *argv])  # the command's own bound (SIGALRM)
    assert time.perf_counter() - t0 < TIME_BOUND + 5
    out, err = capsys.readouterr()
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err
    if code:
        assert err.startswith("atl: ") and err.count("\n") <= 2, (argv, err)
    new = set(os.listdir(tmp)) - before
    assert not any(f.startswith(".") for f in new), new  # no temporary file left behind
    if code:
        assert not new, (argv, new)  # a failed command writes nothing


def test_random_argument_vectors(tmp_path_factory, capsys, monkeypatch):
    tmp = tmp_path_factory.mktemp("argv")
    monkeypatch.chdir(tmp)
    _fixtures(tmp)

    @settings(max_examples=40)
    @given(argvs(tmp))
    def run(argv):
        _run_argv(argv, tmp, capsys)
        for f in os.listdir(tmp):  # outputs of a successful run are removed for the next example
            if f.startswith("o.") or f == "demo.txt":
                os.unlink(tmp / f)

    run()


# ---------------------------------------------------------------------------
# corrupt files


def test_random_corrupt_images(tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("img")

    @settings(max_examples=15)
    @given(st.one_of(st.binary(max_size=2000),
                     st.binary(min_size=8, max_size=400).map(lambda b: b"\x89PNG\r\n\x1a\n" + b)))
    def run(data):
        path = tmp / "photo.png"
        path.write_bytes(data)
        code = main(["--time-limit", f"{TIME_BOUND:g}", "image", str(path)])
        err = capsys.readouterr().err
        assert code == 2 and "Traceback" not in err and err.count("\n") == 1

    run()


CELLS = st.one_of(st.sampled_from(["", "0", "-1", "1e308", "1e-300", "nan", "inf", "x", "0.1", "0.0005", "0.01",
                                   "equilibrium", "overhang", "unravel", "\"", ",", "1e-9"]),
                  st.floats(allow_nan=True, allow_infinity=True).map(repr))


def test_random_csv_rows(tmp_path_factory):
    from atl_ocp.cli.paths import read_experiments

    tmp = tmp_path_factory.mktemp("csv")
    material = {"width": 0.01, "youngs": 1e6, "poisson": 0.5, "gc": 0.002}

    @settings(max_examples=60)
    @given(st.lists(st.lists(CELLS, min_size=0, max_size=7), min_size=1, max_size=4))
    def run(rows):
        path = tmp / "rows.csv"
        path.write_text("L_m,t_m,Delta_initial_m,Delta_final_m,outcome\n" + "\n".join(",".join(r) for r in rows))
        try:
            exps = read_experiments(str(path), material)
        except ValueError as exc:
            assert "\n" not in str(exc)
            return
        for e in exps:
            assert all(math.isfinite(v) for v in (e.delta0, e.gamma0, e.tau0))
            assert 0 < e.delta0 < 0.5 and 0 <= e.tau0 <= 0.2

    run()
