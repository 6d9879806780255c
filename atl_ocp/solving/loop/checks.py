"""The loop's input checks and its error type: a leaf module that the solvers and the analyses share.

:class:`SolveError` (a loop was not solved, in one line), :func:`check_inputs`
(``delta`` and ``tau`` in range), :func:`max_overlap` and :data:`TAU_MAX`.
It imports nothing of the solvers, so an analysis can raise and check like
them without importing them.
"""

from __future__ import annotations

import math

from atl_ocp.ocp.errors import NotSolvedError
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.inputs import as_real

__all__ = ["SolveError", "NamedSolveError", "check_inputs", "max_overlap", "TAU_MAX", "BRANCHES"]

#: Largest thickness accepted.
TAU_MAX = 0.2
#: Values of ``solve_loop(..., branch=)``.
BRANCHES = ("principal", "other", "any")


class SolveError(NotSolvedError):
    """The solver did not return a certified solution.

    Attributes
    ----------
    delta, tau : float
        The requested overlap and thickness.
    status : str
        The solver status (or the name of the check that failed).
    residual : float
        The residual reached (``nan`` if not evaluated).
    mesh : Mesh or None
        The mesh of the failed solve, when known (named in the message).
    """

    def __init__(self, delta: float, tau: float, status: str, residual: float, detail: str = "", *,
                 mesh: Mesh | None = None) -> None:
        """Record the failed request and build the one-line message.

        Parameters
        ----------
        delta, tau : float
            The requested overlap and thickness.
        status : str
            The solver status (or the name of the check that failed).
        residual : float
            The residual reached (``nan`` if not evaluated).
        detail : str, optional
            Why it failed; appended to the message in parentheses if not empty.
        mesh : Mesh, optional
            The mesh of the failed solve.
        """
        self.delta, self.tau, self.status, self.residual, self.mesh = delta, tau, status, residual, mesh
        self.detail = detail
        said_ok = any(w in status.lower() for w in ("converged", "succeeded", "success"))
        shown = status
        for word in ("converged", "Solve_Succeeded"):  # the solver finished, but the answer is not certified
            shown = shown.replace(word, "finished")
        on = f" on the {mesh.intervals} x {mesh.degree} mesh" if mesh is not None else ""
        msg = f"loop not solved for delta={delta:.10g}, tau={tau:.10g}{on}: " + (
            f"status {shown}, but its result failed the check" if said_ok else f"status {status}")
        if math.isfinite(residual):
            msg += f", residual {residual:.3g}"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


class NamedSolveError(SolveError):
    """A problem beside the planar loop was not solved: its name and inputs, the status and the residual.

    A :class:`SolveError` (the command line reports it in one line, exit 1) whose attributes are the
    problem's own inputs (``tau`` 0 unless given) besides ``status`` and ``residual``; the message is
    ``"{what} not solved for name=value, ...: {status}, residual {residual}"``.

    Parameters
    ----------
    what : str
        The problem (``"twisted loop"``, ``"ribbon loop"``).
    inputs : dict
        Its inputs by name, in the order the message shows them (floats to 10 digits).
    status : str
        The step that failed and its status.
    residual : float, optional
        The residual reached (``nan`` if not evaluated).
    """

    def __init__(self, what: str, inputs: dict, status: str, residual: float = math.nan) -> None:
        self.tau, self.mesh, self.detail = 0.0, None, ""
        for name, value in inputs.items():
            setattr(self, name, value)
        self.status, self.residual = status, residual
        shown = ", ".join(f"{k}={v:.10g}" if isinstance(v, float) else f"{k}={v}" for k, v in inputs.items())
        RuntimeError.__init__(self, f"{what} not solved for {shown}: {status}, residual {residual:.3g}")


# ---------------------------------------------------------------------------
# input checks


def max_overlap(tau: float) -> float:
    """Largest overlap accepted for thickness ``tau``: ``(1 - tau)/2``.

    Region B has length exactly ``1 - 2 delta`` (``s_I(s1) = delta`` and the
    ``s_C`` conditions give ``2 delta = 2 s1 + tau theta_A(s1)``), so
    ``delta < 1/2`` is the bare limit. B also has to climb from the inner
    layer (it leaves the end of A) to the outer one (it joins C beside the
    start of A), a radial step of ``tau``; a single layer shorter than that
    step cannot make it, hence ``1 - 2 delta > tau``. Whether a solution
    exists right up to this bound depends on tau (the family can end or
    fold earlier); :func:`solve_loop` then raises :class:`SolveError`.

    Parameters
    ----------
    tau : float
        Thickness t/L.

    Returns
    -------
    float
        ``(1 - tau)/2``; overlaps ``delta`` must lie strictly below it.
    """
    return 0.5 * (1.0 - tau)


def check_inputs(delta: float, tau: float) -> tuple[float, float]:
    """Validate ``delta`` and ``tau``; return them as floats.

    Parameters
    ----------
    delta : float
        Overlap Delta/L, in (0, 1/2) and below :func:`max_overlap` ``(tau)``.
    tau : float
        Thickness t/L, in [0, :data:`TAU_MAX`].

    Returns
    -------
    delta, tau : float
        The validated inputs as floats.

    Raises
    ------
    ValueError
        With a one-line message stating what is allowed.
    TypeError
        If either is not a real number (a string, bytes, bool or array).
    """
    tau_f = as_real(tau, "tau")
    if not math.isfinite(tau_f) or not 0.0 <= tau_f <= TAU_MAX:
        raise ValueError(f"tau must be finite and in [0, {TAU_MAX}], got {tau!r}")
    delta_f = as_real(delta, "delta")
    dmax = max_overlap(tau_f)
    if not math.isfinite(delta_f) or not 0.0 < delta_f < 0.5:
        raise ValueError(f"delta must be finite and in the open interval (0, 0.5), got {delta!r}")
    if delta_f >= dmax:
        raise ValueError(
            f"delta must be below {dmax:.6g}, the largest overlap a strip of thickness tau={tau_f:g} allows "
            f"((1 - tau)/2: region B, of length 1 - 2 delta, must exceed the thickness), got {delta_f:g}"
        )
    return delta_f, tau_f
