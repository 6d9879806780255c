"""A Ctrl-C (or a time limit) that a solver swallowed, remembered so that the next step does not start.

CasADi checks for signals while IPOPT iterates, turns the exception a Python
signal handler raises into a warning and returns a failed solve, after which
the fallback chain of :func:`~atl_ocp.solving.loop.solve.solve_loop` would go on.
The ``atl`` command's SIGINT and SIGALRM handlers call :func:`note` before
raising; the solver calls :func:`check` after every IPOPT call and raises the
noted exception again. Without such handlers (library use) nothing changes.
"""

from __future__ import annotations

__all__ = ["TimeLimitExceeded", "note", "check", "clear"]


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
