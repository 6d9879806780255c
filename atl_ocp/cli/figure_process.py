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

``atl curve``'s worker is started before the command line is parsed
(:func:`prestart`) and, on Linux, forked from the command's process once it
has imported numpy (``ATL_OCP_FIGURE_FORK=0`` starts a fresh interpreter
instead): the worker then neither starts an interpreter nor imports numpy
again, work both processes did before.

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
        if _can_fork():
            # the worker is forked from this process with numpy already imported: it skips the
            # interpreter's start and numpy's import (about 0.1 s here), which both processes need
            import numpy  # noqa: F401
        _EARLY[module] = FigureProcess(module, fork=True)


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
    return _switched_on("ATL_OCP_FIGURE_PROCESS")


def _switched_on(name: str) -> bool:
    """An on/off environment switch, on unless set to ``0``, ``no``, ``false`` or ``off``."""
    return os.environ.get(name, "1").strip().lower() not in ("0", "no", "false", "off")


class FigureProcess:
    """One figure of a command, drawn by ``atl_ocp.plotting.worker`` in a second process.

    Parameters
    ----------
    module : str
        The plotting module under :mod:`atl_ocp.plotting` (``"state"``, ``"paths"``, ...).
    fork : bool, optional
        Fork this process for the worker (Linux, only while this process runs
        one thread and ``ATL_OCP_FIGURE_FORK`` is not ``0``), instead of
        starting ``python -m atl_ocp.plotting.worker``. Default False: a fork
        is cheap only at the start of a command, before it holds threads,
        open files or much memory (:func:`prestart`).
    """

    def __init__(self, module: str, *, fork: bool = False) -> None:
        self.module = module
        self._proc: subprocess.Popen | None = None
        self._request: tuple | None = None
        self._thread: threading.Thread | None = None
        self._out: tuple[bytes, bytes] | None = None
        self._failure: BaseException | None = None
        #: where the figure was drawn: "worker", "here" (fallback or disabled), or None before :meth:`wait`
        self.drawn_by: str | None = None
        if enabled() and fork and _can_fork():
            try:
                self._proc = _Forked(module)
            except OSError:
                self._proc = None
            else:
                _LIVE.add(self)
        elif enabled():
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


def _can_fork() -> bool:
    """Whether :class:`FigureProcess` may fork: Linux, one thread, and ``ATL_OCP_FIGURE_FORK`` not ``0``."""
    return (sys.platform.startswith("linux") and hasattr(os, "fork") and threading.active_count() == 1
            and _switched_on("ATL_OCP_FIGURE_FORK"))


class _Forked:
    """The worker as a fork of this process, with the part of :class:`subprocess.Popen`'s interface
    :class:`FigureProcess` uses (``communicate``, ``poll``, ``wait``, ``terminate``, ``kill``).

    The child points its standard input and output at two pipes (its standard
    error at the null device: a worker's warnings are not the command's) and
    runs :func:`atl_ocp.plotting.worker.main`; it leaves by ``os._exit``
    however that ends, so that nothing of this process (its ``atexit``
    handlers, its buffered output) runs or is written twice.
    """

    def __init__(self, module: str) -> None:
        r_req, self._w = os.pipe()
        self._r, w_rep = os.pipe()
        parent = os.getpid()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child (its outcome is tested through the figure it writes)
            status = 1
            try:
                os.close(self._w)
                os.close(self._r)
                os.dup2(r_req, 0)
                os.dup2(w_rep, 1)
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, 2)
                for fd in (r_req, w_rep, null):
                    os.close(fd)
                import io

                sys.stdin = io.TextIOWrapper(io.BufferedReader(io.FileIO(0, "r", closefd=False)))
                sys.stdout = io.TextIOWrapper(io.BufferedWriter(io.FileIO(1, "w", closefd=False)))
                sys.stderr = io.TextIOWrapper(io.BufferedWriter(io.FileIO(2, "w", closefd=False)))
                os.environ["ATL_OCP_FIGURE_PARENT"] = str(parent)
                from atl_ocp.plotting import worker

                status = worker.main([module])
                sys.stdout.flush()
            except BaseException:  # noqa: BLE001 - the command sees no answer and draws the figure itself
                pass
            finally:
                os._exit(status)
        os.close(r_req)
        os.close(w_rep)
        self.pid = pid
        self.returncode: int | None = None
        self._lock = threading.Lock()

    def _take(self) -> tuple[int | None, int | None]:
        """The pipes' ends, handed over once (to :meth:`communicate`, or to be closed)."""
        with self._lock:
            fds, self._w, self._r = (self._w, self._r), None, None
        return fds

    def _close(self) -> None:
        for fd in self._take():  # the ends communicate() holds, it closes itself
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass

    def poll(self) -> int | None:
        with self._lock:
            if self.returncode is None:
                try:
                    pid, status = os.waitpid(self.pid, os.WNOHANG)
                except ChildProcessError:  # reaped elsewhere
                    self.returncode = -1
                else:
                    if pid:
                        self.returncode = os.waitstatus_to_exitcode(status)
            return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        import time

        end = None if timeout is None else time.monotonic() + timeout
        delay = 0.0005
        while self.poll() is None:
            if end is not None and time.monotonic() >= end:
                raise subprocess.TimeoutExpired(f"figure worker {self.pid}", timeout)
            time.sleep(delay)
            delay = min(2 * delay, 0.02)
        return self.returncode

    def _signal(self, signum: int) -> None:
        if self.poll() is None:
            try:
                os.kill(self.pid, signum)
            except ProcessLookupError:
                pass

    def terminate(self) -> None:
        import signal

        self._signal(signal.SIGTERM)
        self._close()

    def kill(self) -> None:
        import signal

        self._signal(signal.SIGKILL)
        self._close()

    def communicate(self, data: bytes) -> tuple[bytes, bytes]:
        """Send ``data``, close the worker's input, read its output to the end and wait for it."""
        w, r = self._take()
        if w is None or r is None:  # already ended (terminate, kill)
            for fd in (w, r):
                if fd is not None:
                    os.close(fd)
            self.wait()
            return b"", b""
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(w, view):]
        except OSError:  # the worker ended early: its (empty) output says so
            pass
        finally:
            os.close(w)
        chunks = []
        try:
            while True:
                chunk = os.read(r, 65536)
                if not chunk:
                    break
                chunks.append(chunk)
        finally:
            os.close(r)
        self.wait()
        return b"".join(chunks), b""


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
