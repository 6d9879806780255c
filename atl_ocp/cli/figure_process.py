"""A command's figure drawn in a second process, while the command computes.

Importing matplotlib (0.47 s of CPU here) and drawing the state space (0.26
s, its mathtext parser built on the way; ``scripts/bench_figure.py``) were
half of ``atl curve --points 225``'s run when the figure was drawn in the
command's own process (``scripts/bench_startup.py``). :class:`FigureProcess` starts
``python -m atl_ocp.plotting.worker`` when the command starts; that process
imports matplotlib while the command solves (on another core), and draws the
figure when :meth:`FigureProcess.draw` hands it the data. :meth:`FigureProcess.wait`
returns when the file is written, or raises the worker's error as the same
kind of exception, so the command line reports it in one line as before.

If the worker cannot start, or ends without an answer (it crashed, or
matplotlib failed to import), the figure is drawn in this process instead,
so that the outcome never depends on the worker. ``ATL_OCP_FIGURE_PROCESS=0``
draws every figure in this process. The worker is killed when the command
ends early (an error, the time limit, Ctrl-C).

Examples
--------
::

    with FigureProcess("state") as fig:
        curves = ...                      # the work; matplotlib is imported meanwhile
        fig.draw("plot_state_space", curves, "state_space.png")
        ...                               # more work while the figure is drawn
        fig.wait()                        # the file is written (or the error raised)
"""

from __future__ import annotations

import importlib
import json
import os
import pickle
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

__all__ = ["FigureProcess", "enabled", "prestart", "stop_all", "take"]

#: The figure processes of this command still running (ended by :func:`stop_all` however it ends).
_LIVE: set = set()
#: Workers started before the command's arguments were parsed, by plotting module (:func:`prestart`).
_EARLY: dict = {}


def stop_all() -> None:
    """Kill every figure worker still running (the command ends)."""
    _EARLY.clear()
    for fig in list(_LIVE):
        fig.close()


def prestart(module: str) -> None:
    """Start the worker of ``module`` now, before the command line is parsed, for :func:`take` to hand out.

    Building the parser imports every command's module (about 0.04 s here); a
    worker started first has imported that much more of matplotlib when the
    data arrives. If the command turns out not to draw, :func:`stop_all` (run
    however the command ends) kills it unused.

    Parameters
    ----------
    module : str
        The plotting module under :mod:`atl_ocp.plotting`.
    """
    if module not in _EARLY and enabled():
        _EARLY[module] = FigureProcess(module)


def take(module: str) -> FigureProcess:
    """The worker :func:`prestart` started for ``module``, or a new one.

    Parameters
    ----------
    module : str

    Returns
    -------
    FigureProcess
    """
    fig = _EARLY.pop(module, None)
    return fig if fig is not None else FigureProcess(module)

#: Longest wait for the worker's answer after the data was sent (s); then the figure is drawn here.
WAIT_LIMIT = 300.0


def enabled() -> bool:
    """Whether figures go to a second process (``ATL_OCP_FIGURE_PROCESS`` unset, or not ``0``).

    Returns
    -------
    bool
    """
    return os.environ.get("ATL_OCP_FIGURE_PROCESS", "1").strip() not in ("0", "no", "false", "off")


class FigureProcess:
    """One figure of a command, drawn by ``atl_ocp.plotting.worker`` in a second process.

    Parameters
    ----------
    module : str
        The plotting module under :mod:`atl_ocp.plotting` (``"state"``, ``"paths"``, ...).
    """

    def __init__(self, module: str) -> None:
        self.module = module
        self._proc: subprocess.Popen | None = None
        self._request: tuple | None = None
        self._thread: threading.Thread | None = None
        self._out: tuple[bytes, bytes] | None = None
        self._failure: BaseException | None = None
        #: where the figure was drawn: "worker", "here" (fallback or disabled), or None before :meth:`wait`
        self.drawn_by: str | None = None
        if enabled():
            env = dict(os.environ, ATL_OCP_FIGURE_PARENT=str(os.getpid()))
            root = _package_root()
            if root is not None:  # this atl_ocp came from a checkout the worker might not find by itself
                env["PYTHONPATH"] = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
            try:
                self._proc = subprocess.Popen([sys.executable, "-m", "atl_ocp.plotting.worker", module],
                                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                              env=env)
            except OSError:
                self._proc = None
            else:
                _LIVE.add(self)

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def draw(self, name: str, *args: Any, **kwargs: Any) -> None:
        """Hand the worker ``atl_ocp.plotting.<module>.<name>(*args, **kwargs)`` and return at once.

        Parameters
        ----------
        name : str
            A public function of the plotting module (it writes the figure).
        *args, **kwargs
            Its arguments (picklable).
        """
        if self._request is not None:
            raise RuntimeError("FigureProcess draws one figure; draw() was already called")
        self._request = (name, args, kwargs)
        if self._proc is None:
            return
        try:
            data = pickle.dumps(self._request, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # not picklable: drawn here by wait()
            self._stop()
            return

        def talk() -> None:  # the pipe may be full until the worker has imported matplotlib
            try:
                self._out = self._proc.communicate(data)
            except BaseException as exc:  # noqa: BLE001 - reported by wait()
                self._failure = exc

        self._thread = threading.Thread(target=talk, name="atl-figure", daemon=True)
        self._thread.start()

    def wait(self) -> None:
        """Return when the figure is written; raise the drawing's error if it failed.

        Raises
        ------
        OSError, ValueError, RuntimeError, ...
            The worker's exception, as the same built-in type with its message
            (other types as RuntimeError), or the exception of drawing here.
        """
        if self._request is None:
            raise RuntimeError("FigureProcess.wait() before draw()")
        reply = None
        if self._thread is not None:
            self._thread.join(WAIT_LIMIT)
            if not self._thread.is_alive() and self._failure is None and self._out is not None:
                reply = _reply(self._out[0])
        if reply is None:  # no worker, or it gave no answer: draw here
            self._stop()
            name, args, kwargs = self._request
            getattr(importlib.import_module(f"atl_ocp.plotting.{self.module}"), name)(*args, **kwargs)
            self.drawn_by = "here"
            return
        self.drawn_by = "worker"
        if not reply.get("ok"):
            raise _exception(reply)

    def _stop(self) -> None:
        _LIVE.discard(self)
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is None:
            proc.terminate()  # SIGTERM: the worker removes a half-written figure's temporary file and ends
            try:
                proc.wait(1.0)
            except subprocess.TimeoutExpired:  # pragma: no cover - stuck in compiled code
                proc.kill()
                try:
                    proc.wait(5.0)
                except subprocess.TimeoutExpired:
                    pass

    def close(self) -> None:
        """End the worker if it still runs (nothing was drawn, or the command stopped early)."""
        self._stop()


def _package_root() -> str | None:
    """The directory holding this ``atl_ocp``, unless it is one of the interpreter's site directories
    (an installed package: the worker finds it there, and putting a site directory first on its path
    could shadow the standard library)."""
    import site
    import sysconfig

    root = Path(__file__).resolve().parents[2]
    sites = {Path(p).resolve() for p in [*getattr(site, "getsitepackages", lambda: [])(),
                                         sysconfig.get_paths().get("purelib", ""),
                                         sysconfig.get_paths().get("platlib", "")] if p}
    return None if root in sites else str(root)


def _reply(stdout: bytes) -> dict | None:
    """The worker's JSON answer (its last line), or None if it gave none."""
    lines = stdout.decode("utf-8", "replace").strip().splitlines()
    if not lines:
        return None
    try:
        reply = json.loads(lines[-1])
    except ValueError:
        return None
    return reply if isinstance(reply, dict) and ("ok" in reply or "error" in reply) else None


def _exception(reply: dict) -> BaseException:
    """The worker's error as an exception of the same built-in type (RuntimeError for others)."""
    import builtins

    kind, message = str(reply.get("error", "RuntimeError")), str(reply.get("message", ""))
    cls = getattr(builtins, kind, None)
    if isinstance(cls, type) and issubclass(cls, OSError):
        if reply.get("errno") is not None:
            return cls(reply["errno"], reply.get("strerror") or message, reply.get("filename"))
        return cls(message)
    if isinstance(cls, type) and issubclass(cls, (ValueError, TypeError, RuntimeError, MemoryError)):
        return cls(message)
    return RuntimeError(f"drawing the figure failed: {kind}: {message}")
