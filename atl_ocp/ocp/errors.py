"""The one base of the package's solver errors: :class:`NotSolvedError`.

Every error that says a problem was not solved (a solve, a continuation, a
fold curve; the loop's, the racquet's, the twisted loop's) is a
:class:`NotSolvedError`, so ``except NotSolvedError`` catches them all; each
problem's own class keeps its name and attributes. A refusal of bad input is
a ``ValueError`` or ``TypeError`` instead, never one of these.
"""

from __future__ import annotations

__all__ = ["NotSolvedError"]


class NotSolvedError(RuntimeError):
    """A problem was not solved; the message names the inputs and the solver's status.

    Subclasses set ``status`` (what failed: a solver status or the name of a
    check) and ``residual`` (the residual reached, ``nan`` if not evaluated).
    """

    status: str = ""
    residual: float = float("nan")
