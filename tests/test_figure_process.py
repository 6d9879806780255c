"""The command line's figure drawn in a second process (atl_ocp.cli.figure_process): same file, same errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from atl_ocp.cli.figure_process import FigureProcess, _exception, _reply


@pytest.fixture(scope="module")
def curves():
    from atl_ocp.solving.loop.continuation import trace_limit_curve

    return [trace_limit_curve(0.03, delta_min=0.05, delta_max=0.3, points=12)]


def _pixels(path):
    import matplotlib.image as mpimg

    return mpimg.imread(str(path))


def test_worker_draws_the_same_figure(curves, tmp_path, monkeypatch):
    """The worker, given the curves' views (as ``atl curve`` sends them), draws the figure of the curves."""
    from atl_ocp.plotting.views import CurveView

    monkeypatch.delenv("ATL_OCP_FIGURE_PROCESS", raising=False)
    with FigureProcess("state") as fig:
        assert fig._proc is not None
        fig.draw("plot_state_space", [CurveView.of(c) for c in curves], str(tmp_path / "worker.png"))
        fig.wait()
    assert fig.drawn_by == "worker"
    from atl_ocp.plotting.state import plot_state_space

    plot_state_space(curves, str(tmp_path / "here.png"))
    a, b = _pixels(tmp_path / "worker.png"), _pixels(tmp_path / "here.png")
    assert a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.parametrize("target", ["no such dir/x.png", "a directory.png"])
def test_worker_error_comes_back_as_the_same_exception(curves, tmp_path, target):
    """A figure that cannot be written fails in the worker with the type and message it has here."""
    from atl_ocp.plotting.state import plot_state_space

    path = tmp_path / target
    if target.endswith("directory.png"):
        path.mkdir()
    with pytest.raises(Exception) as here:
        plot_state_space(curves, str(path))
    with FigureProcess("state") as fig:
        fig.draw("plot_state_space", curves, str(path))
        with pytest.raises(Exception) as there:
            fig.wait()
    assert fig.drawn_by == "worker"
    assert type(there.value) is type(here.value) and str(there.value) == str(here.value)
    assert isinstance(there.value, (OSError, ValueError))
    assert path.is_dir() if target.endswith("directory.png") else not path.parent.exists()


def test_worker_refuses_a_private_or_unknown_function(curves, tmp_path):
    with FigureProcess("state") as fig:
        fig.draw("_not_public", curves, str(tmp_path / "x.png"))
        with pytest.raises(ValueError, match="no public figure '_not_public'"):
            fig.wait()


@pytest.mark.parametrize("how", ["disabled", "cannot start", "dies"])
def test_figure_drawn_here_when_the_worker_is_not_there(curves, tmp_path, monkeypatch, how):
    if how == "disabled":
        monkeypatch.setenv("ATL_OCP_FIGURE_PROCESS", "0")
    elif how == "cannot start":
        monkeypatch.setattr(sys, "executable", str(tmp_path / "no-python"))
    fig = FigureProcess("state")
    if how == "dies":
        fig._proc.kill()
        fig._proc.wait()
    else:
        assert fig._proc is None
    fig.draw("plot_state_space", curves, str(tmp_path / "x.png"))
    fig.wait()
    fig.close()
    assert fig.drawn_by == "here" and (tmp_path / "x.png").stat().st_size > 0


def test_worker_ends_quietly_without_a_request():
    r = subprocess.run([sys.executable, "-m", "atl_ocp.plotting.worker", "state"], input=b"",
                       capture_output=True, timeout=120)
    assert (r.returncode, r.stdout, r.stderr) == (0, b"", b"")
    r = subprocess.run([sys.executable, "-m", "atl_ocp.plotting.worker", "not a module"], input=b"",
                       capture_output=True, timeout=120)
    assert r.returncode == 2 and _reply(r.stdout)["error"] == "ValueError"


def test_close_ends_the_worker():
    fig = FigureProcess("state")
    proc = fig._proc
    fig.close()
    assert proc.poll() is not None


def test_one_figure_per_process(curves, tmp_path):
    with FigureProcess("state") as fig:
        with pytest.raises(RuntimeError, match="before draw"):
            fig.wait()
        fig.draw("plot_state_space", curves, str(tmp_path / "x.png"))
        with pytest.raises(RuntimeError, match="one figure"):
            fig.draw("plot_state_space", curves, str(tmp_path / "y.png"))
        fig.wait()


def test_replies_and_exceptions():
    assert _reply(b"") is None and _reply(b"noise\n") is None and _reply(b'{"x": 1}\n') is None
    assert _reply(b'warning\n{"ok": true}\n') == {"ok": True}
    e = _exception({"error": "FileNotFoundError", "message": "m", "errno": 2, "strerror": "No such file",
                    "filename": "a.png"})
    assert isinstance(e, FileNotFoundError) and e.filename == "a.png" and e.strerror == "No such file"
    assert isinstance(_exception({"error": "ValueError", "message": "bad"}), ValueError)
    e = _exception({"error": "KeyError", "message": "k"})
    assert type(e) is RuntimeError and "KeyError: k" in str(e)


def test_worker_imports_no_pyplot_and_the_plotting_package_is_lazy():
    """The state-space figure needs no pyplot (a Figure of its own); ``atl_ocp.plotting`` imports its loop
    drawing on first use."""
    code = ("import sys, atl_ocp.plotting.state as s, atl_ocp.plotting as p; "
            "a = 'matplotlib.pyplot' in sys.modules; b = 'atl_ocp.plotting.loops' in sys.modules; "
            "p.draw_loop; print(a, b, 'atl_ocp.plotting.loops' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.split() == ["False", "False", "True"], r.stderr


def test_views_pickle_without_the_solver(curves):
    """A curve's view unpickles in a process that has imported no solver module (nor CasADi)."""
    import pickle

    from atl_ocp.plotting.views import CurveView, FoldCurveView

    view = CurveView.of(curves[0])
    assert np.array_equal(view.delta, curves[0].delta) and np.array_equal(view.gamma, curves[0].gamma)
    assert view.tau == curves[0].tau and view.criterion == curves[0].criterion
    fold = FoldCurveView.of(type("F", (), {"delta": [0.4], "tau": [0.03], "gamma": [90.0], "turning_tau": [0.1]})())
    data = pickle.dumps((view, fold))
    code = ("import pickle, sys; v, f = pickle.loads(sys.stdin.buffer.read()); "
            "print(len(v.delta), f.turning_tau, any(m.startswith(('casadi', 'atl_ocp.solving')) for m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], input=data, capture_output=True, timeout=120)
    assert r.stdout.decode().split() == [str(len(view.delta)), "(0.1,)", "False"], r.stderr


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
def test_worker_ends_with_the_command():
    """A worker whose command's process has ended is killed (it writes no figure afterwards)."""
    import os
    import time

    # the worker's stdin stays open after the command ends (another process holds the pipe's write end),
    # so only the parent-death signal can end it
    code = ("import os, subprocess, sys, time; r, w = os.pipe(); quiet = subprocess.DEVNULL; "
            "holder = subprocess.Popen(['sleep', '60'], pass_fds=(w,), stdout=quiet, stderr=quiet); "
            "p = subprocess.Popen([sys.executable, '-m', 'atl_ocp.plotting.worker', 'state'], stdin=r, "
            "stdout=quiet, stderr=quiet); "
            "os.close(w); print(p.pid, holder.pid, flush=True); time.sleep(1.5); os._exit(0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    pid, holder = (int(x) for x in r.stdout.split()[:2])
    try:
        for _ in range(100):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
        else:
            os.kill(pid, 9)
            pytest.fail("the worker outlived its command")
    finally:
        try:
            os.kill(holder, 9)
        except ProcessLookupError:
            pass


def test_worker_path_is_set_for_a_checkout_only(monkeypatch):
    """A checkout's package directory goes first on the worker's path; an installed one (a site directory)
    does not (it would go before the standard library)."""
    import site
    from pathlib import Path

    import atl_ocp
    from atl_ocp.cli.figure_process import _package_root

    root = Path(atl_ocp.__file__).resolve().parents[1]
    monkeypatch.setattr(site, "getsitepackages", lambda: [])
    import sysconfig

    paths = dict(sysconfig.get_paths())
    monkeypatch.setattr(sysconfig, "get_paths", lambda: {k: v for k, v in paths.items() if k not in ("purelib", "platlib")})
    assert _package_root() == str(root)
    monkeypatch.setattr(site, "getsitepackages", lambda: [str(root)])
    assert _package_root() is None


def test_a_prestarted_worker_is_handed_out_once_and_ended_with_the_command(monkeypatch, tmp_path):
    """``atl curve`` starts its worker before the parser is built; a command that then fails (here at its
    argument check) ends it unused, and a command that draws nothing starts none."""
    from atl_ocp.cli import figure_process as fp
    from atl_ocp.cli import main

    started = []
    real_init = fp.FigureProcess.__init__

    def init(self, module, **kw):
        real_init(self, module, **kw)
        started.append(self)

    monkeypatch.setattr(fp.FigureProcess, "__init__", init)
    monkeypatch.chdir(tmp_path)
    assert main(["curve", "--points", "1"]) == 2  # refused after the worker was started
    assert len(started) == 1 and started[0]._proc is None and not fp._EARLY and not fp._LIVE
    for argv in (["curve", "--no-plot", "--points", "1"], ["curve", "--half-twists", "1", "--points", "1"],
                 ["solve", "--delta", "-1"], ["curve", "--help"]):
        try:
            main(argv)
        except SystemExit:
            pass
    assert len(started) == 1  # none of them started a worker
    fp.prestart("state")
    early = fp._EARLY["state"]
    assert fp.take("state") is early and fp.take("state") is not early  # handed out once, then a new one
    fp.stop_all()
    assert not fp._LIVE and all(f._proc is None for f in started)


def test_state_figure_has_matplotlibs_tight_pixels(curves, tmp_path, monkeypatch):
    """The state space, laid out once (``_save_tight``), has the pixels of ``savefig(bbox_inches="tight")``,
    also with the fold curve's second panel."""
    from atl_ocp.plotting import state
    from atl_ocp.plotting.views import FoldCurveView

    fold = FoldCurveView.of(type("F", (), {"delta": np.array([0.40, 0.42, 0.45]), "tau": np.array([0.03, 0.05, 0.08]),
                                           "gamma": np.array([90.0, 110.0, 150.0]), "turning_tau": (0.05,)})())
    for kw in ({}, {"fold_curve": fold, "title": "a longer title than the default one, to widen the box"}):
        state.plot_state_space(curves, tmp_path / "once.png", **kw)
        monkeypatch.setattr(state, "_save_tight", lambda fig, p, dpi: fig.savefig(p, dpi=dpi, bbox_inches="tight"))
        state.plot_state_space(curves, tmp_path / "tight.png", **kw)
        monkeypatch.undo()
        a, b = _pixels(tmp_path / "once.png"), _pixels(tmp_path / "tight.png")
        assert a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the worker is forked on Linux only")
def test_prestarted_worker_is_a_fork_that_draws_the_figure_and_ends(tmp_path):
    """``atl curve``'s early worker is a fork of the command (numpy imported first): it draws the same
    figure as this process, reports an error as the same exception, and ends when closed."""
    code = f"""
import os, pickle, sys
from atl_ocp.cli import figure_process as fp
fp.prestart("state")
fig = fp.take("state")
print(type(fig._proc).__name__, flush=True)
curves = pickle.loads(sys.stdin.buffer.read())
fig.draw("plot_state_space", curves, {str(tmp_path / "fork.png")!r})
fig.wait()
print(fig.drawn_by, flush=True)
bad = fp.FigureProcess("state", fork=True)
bad.draw("plot_state_space", curves, {str(tmp_path / "no dir" / "x.png")!r})
try:
    bad.wait()
except Exception as exc:
    print(type(exc).__name__, bad.drawn_by, flush=True)
idle = fp.FigureProcess("state", fork=True)
proc = idle._proc
idle.close()
print(proc.poll() is not None, flush=True)
"""
    from atl_ocp.plotting.state import plot_state_space
    from atl_ocp.plotting.views import CurveView

    import pickle

    data = pickle.dumps([CurveView.of(c) for c in _curves_for_fork()])
    r = subprocess.run([sys.executable, "-c", code], input=data, capture_output=True, timeout=120)
    out = r.stdout.decode().split()
    assert out[:2] == ["_Forked", "worker"], r.stderr.decode()
    assert out[2] in ("FileNotFoundError", "ValueError") and out[3] == "worker" and out[4] == "True", out
    plot_state_space(pickle.loads(data), str(tmp_path / "here.png"))
    a, b = _pixels(tmp_path / "fork.png"), _pixels(tmp_path / "here.png")
    assert a.shape == b.shape and np.array_equal(a, b)


def _curves_for_fork():
    from atl_ocp.solving.loop.continuation import trace_limit_curve

    return [trace_limit_curve(0.0, delta_min=0.05, delta_max=0.3, points=8)]
