"""A Ctrl-C (or a time limit) that a solver swallowed, remembered so that the next step does not start.

CasADi checks for signals while IPOPT iterates, turns the exception a Python
signal handler raises into a warning and returns a failed solve, after which
the fallback chain of :func:`~atl_ocp.solving.loop.solve.solve_loop` would go on.
The ``atl`` command's SIGINT and SIGALRM handlers call :func:`note` before
raising; the solver calls :func:`check` after every IPOPT call and raises the
noted exception again. Without such handlers (library use) nothing changes.
"""

from __future__ import annotations

__all__ = ["TimeLimitExceeded", "note", "check", "clear", "die_with_parent"]


class TimeLimitExceeded(Exception):
    """The command ran past its time limit."""


_noted: list = [None]


def note(kind: type[BaseException] = KeyboardInterrupt) -> None:
    """Remember that an interrupt of ``kind`` arrived.

    Parameters
    ----------
    kind : type
        The exception to raise at the next :func:`check`.
    """
    _noted[0] = kind


def clear() -> None:
    """Forget it (a command starts or ends)."""
    _noted[0] = None


def check() -> None:
    """Raise the noted interrupt, if any.

    Raises
    ------
    KeyboardInterrupt or TimeLimitExceeded
        If :func:`note` was called since the last :func:`clear`.
    """
    if _noted[0] is not None:
        raise _noted[0]()


def die_with_parent() -> None:
    """In a worker process: be sent SIGTERM when the process that started it ends, however it ends.

    Linux's ``PR_SET_PDEATHSIG``; nothing elsewhere. Passed as the ``initializer`` of the package's
    process pools, so that their workers cannot outlive a command killed by SIGKILL (a worker
    waiting on its queue's lock does not notice that its parent is gone).
    """
    import os
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))
        except (OSError, AttributeError):
            return
        if os.getppid() == 1:  # the parent ended before the line above
            os._exit(0)
