"""Whether the loop at an overlap and thickness is physical: one line for the commands that report on it."""

from __future__ import annotations

from atl_ocp.analysis.contact import self_contact
from atl_ocp.solving.loop.solve import SolveError, solve_loop

__all__ = ["admissibility_warning"]


def admissibility_warning(delta: float, tau: float, *, overhang: float = 0.0, mesh=None) -> str:
    """Why the loop at ``(delta, tau)`` cannot stand behind a G_c: empty if it is physical and principal.

    Solves the loop (:func:`~atl_ocp.solving.loop.solve.solve_loop`, principal branch) and tests its body
    with the overhang included (:func:`self_contact`).

    Parameters
    ----------
    delta, tau : float
        The state.
    overhang : float, optional
        Overhang D in units of this loop's L.
    mesh : Mesh, optional
        Discretisation (default: the solver's, refined automatically).

    Returns
    -------
    str
        ``""``, or one line saying what is wrong (unphysical, another branch, or no loop).
    """
    try:
        sol = solve_loop(delta, tau, mesh=mesh)
    except SolveError as exc:
        return f"no certified loop on the principal branch at delta={delta:.6g}, tau={tau:.6g}: {exc}"
    c = self_contact(sol, overhang=overhang) if overhang > 0 else sol.contact
    notes = []
    if not c.physical:
        notes.append(f"the loop at delta={delta:.6g}, tau={tau:.6g} is not physical: {c.reason}")
    if sol.branch != "principal":
        notes.append(f"the loop at delta={delta:.6g}, tau={tau:.6g} is on branch {sol.branch}")
    return "; ".join(notes)
