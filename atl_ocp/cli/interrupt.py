"""Ctrl-C, SIGTERM and SIGHUP for the ``atl`` command: status 130, 143, 129 and one line, also inside IPOPT and
while importing; the command's worker processes end with it and its temporary files are removed.

:func:`install` (called first thing when ``atl`` starts) makes a Ctrl-C print
the line and exit with 130 while the command's modules are still imported.
While the command runs (:func:`armed`), the SIGINT handler notes the interrupt
(:mod:`atl_ocp.interrupts`) and raises KeyboardInterrupt; CasADi swallows that
exception inside IPOPT and returns a failed solve, and the solver then finds
the note after the IPOPT call and raises again instead of trying a fallback.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from typing import Iterator

from atl_ocp import interrupts

__all__ = ["install", "armed", "running_as_command", "reap", "leave", "received", "message", "STATUS"]

#: The signals a command ends on like Ctrl-C, with their exit status (128 + the signal's number) and message.
STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}
_MESSAGE = {signal.SIGINT: "atl: interrupted", signal.SIGTERM: "atl: terminated (SIGTERM); no output file was written "
            "after it arrived", signal.SIGHUP: "atl: hung up (SIGHUP); no output file was written after it arrived"}

_received: list = [None]


def received() -> int:
    """The signal that interrupted the command (SIGINT when none was noted).

    Returns
    -------
    int
    """
    return _received[0] or signal.SIGINT


def message(signum: int) -> str:
    """The one line printed when ``signum`` ends the command.

    Parameters
    ----------
    signum : int

    Returns
    -------
    str
    """
    return _MESSAGE.get(signum, "atl: interrupted")


def reap(ending: bool = False) -> None:
    """End every process the command started and remove its temporary files.

    The figure worker (:class:`~atl_ocp.cli.figure_process.FigureProcess`),
    the ``--jobs`` pools' worker processes and multiprocessing's resource
    tracker (when there were workers still running, or ``ending``: the
    process is about to leave); then the temporary files of this process and those the workers
    left beside the command's outputs (the outputs are locked for this
    command, so no one else writes them).
    """
    fp = sys.modules.get("atl_ocp.cli.figure_process")
    if fp is not None:
        fp.stop_all()
    mp = sys.modules.get("multiprocessing")
    if mp is not None:
        _end_children(mp, ending)
    io = sys.modules.get("atl_ocp.io")
    if io is not None:
        io.remove_temporaries()
        for out in io.claimed_outputs():
            for tmp in io.stale_temporaries(out):
                with contextlib.suppress(OSError):
                    os.unlink(tmp)


def _end_children(mp, ending: bool) -> None:
    children = []
    with contextlib.suppress(Exception):
        children = mp.active_children()
    for child in children:
        with contextlib.suppress(Exception):
            child.terminate()
    deadline = time.monotonic() + 1.0
    for child in children:
        with contextlib.suppress(Exception):
            child.join(max(0.0, deadline - time.monotonic()))
            if child.is_alive():
                child.kill()
                child.join(1.0)
    if not (children or ending):
        return
    util = sys.modules.get("multiprocessing.util")
    if util is not None:  # the pools' queues unlink their semaphores (and tell the tracker)
        with contextlib.suppress(Exception):
            util._run_finalizers()
    tracker = getattr(sys.modules.get("multiprocessing.resource_tracker"), "_resource_tracker", None)
    pid, fd = getattr(tracker, "_pid", None), getattr(tracker, "_fd", None)
    if pid is None:
        return
    # the pools' semaphores were unlinked by their finalisers above; the tracker would only report them
    # again (on the command's stderr, after its last line), so it is ended, not asked
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(OSError):
        os.waitpid(pid, 0)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)
        tracker._fd = None
    tracker._pid = None


def leave(signum: int) -> None:  # pragma: no cover - ends the process
    """Print the signal's line, end the command's processes, remove its temporaries, exit with its status."""
    with contextlib.suppress(OSError):
        os.write(2, (message(signum) + "\n").encode())
        devnull = os.open(os.devnull, os.O_WRONLY)  # the line above is the last: no finaliser's noise after it
        os.dup2(devnull, 2)
    with contextlib.suppress(BaseException):
        reap(ending=True)
    with contextlib.suppress(BaseException):
        sys.stdout.flush()
    os._exit(STATUS.get(signum, 130))


def _exit_interrupted(signum, frame) -> None:  # pragma: no cover - timing dependent
    leave(signum)


def _interrupt(signum, frame) -> None:
    _received[0] = signum
    interrupts.note()
    raise KeyboardInterrupt


def _overtime(signum, frame) -> None:
    interrupts.note(interrupts.TimeLimitExceeded)
    raise interrupts.TimeLimitExceeded


def install() -> None:
    """Exit at once on Ctrl-C, SIGTERM or SIGHUP (130, 143, 129) before :func:`armed`; main thread only."""
    if threading.current_thread() is threading.main_thread():
        for signum in STATUS:
            signal.signal(signum, _exit_interrupted)


#: Seconds the main thread has to act on a Ctrl-C or the time limit before the watchdog ends the process.
GRACE = 1.0


def _watchdog(fd: int, time_limit: float | None) -> None:  # pragma: no cover - timing dependent
    """End the process when a signal was not acted on within :data:`GRACE` seconds.

    Python runs its signal handlers only between bytecodes, so a Ctrl-C that arrives while a long
    compiled call runs (building the CasADi functions of a large mesh, a MUMPS factorisation) would
    wait for that call. The signal's number also reaches the wakeup file descriptor at once; this
    thread reads it, gives the main thread its chance, and then exits with the command's status
    (ending the command's processes and removing its temporary files first).
    """
    while True:
        try:
            data = os.read(fd, 64)
        except OSError:
            return
        if not data:
            return
        for signum in data:
            if signum in STATUS or signum == signal.SIGALRM:
                time.sleep(GRACE)
                if signum in STATUS:
                    leave(signum)
                os.write(2, f"atl: error: stopped after the time limit of {time_limit:g} s; no output file was "
                            f"written\n".encode())
                with contextlib.suppress(BaseException):
                    reap(ending=True)
                os._exit(1)


@contextlib.contextmanager
def armed(time_limit: float | None = None) -> Iterator[None]:
    """While inside, a Ctrl-C raises KeyboardInterrupt and is noted for the solver's check after IPOPT.

    Parameters
    ----------
    time_limit : float, optional
        Seconds after which :class:`~atl_ocp.interrupts.TimeLimitExceeded` is raised the same way
        (SIGALRM; main thread only).
    """
    main = threading.current_thread() is threading.main_thread()
    previous = {signum: signal.getsignal(signum) for signum in STATUS} if main else None
    _received[0] = None
    previous_alarm = signal.getsignal(signal.SIGALRM) if main and time_limit else None
    interrupts.clear()
    if main and running_as_command():
        r, w = os.pipe()
        os.set_blocking(w, False)
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
        threading.Thread(target=_watchdog, args=(r, time_limit), daemon=True, name="atl-watchdog").start()
    if main:
        for signum in STATUS:
            signal.signal(signum, _interrupt)
        if time_limit:
            signal.signal(signal.SIGALRM, _overtime)
            signal.setitimer(signal.ITIMER_REAL, time_limit)
    try:
        yield
    finally:
        if main and time_limit:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous_alarm or signal.SIG_DFL)
        interrupts.clear()
        if main and previous is not None:
            for signum, handler in previous.items():
                signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def running_as_command() -> bool:
    """Whether this process is the ``atl`` console script or ``python -m atl_ocp.cli``."""
    arg0 = sys.argv[0] if sys.argv else ""
    if arg0 == "-m":  # python -m atl_ocp.cli while it is being imported
        return "atl_ocp.cli" in sys.orig_argv if hasattr(sys, "orig_argv") else True
    return os.path.basename(arg0) == "atl" or arg0.endswith(os.path.join("atl_ocp", "cli", "__main__.py"))
