"""``atl solve``: one loop, a summary, JSON or a drawing."""

from __future__ import annotations

import argparse
import json

from typing import TYPE_CHECKING

from .common import add_mesh_arguments, bounded_float, finite_float, mesh_from_args
from .twisted import add_twisted_arguments, check_twisted_arguments, run_twisted

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.solving.loop.solve import LoopSolution

#: Keys that ``atl solve --json`` always prints.
JSON_KEYS = ("delta", "tau", "s1", "s2", "H_C", "u_A_s1", "u_B_s1", "gamma_paper", "energy",
             "residual", "iterations", "status")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl solve`` (one loop) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("solve", help="solve one loop", description="Solve the equilibrium of one adhesive tape loop.")
    p.add_argument("--delta", type=bounded_float(1e-6, 0.5), required=True, help="overlap Delta/L in [1e-6, 0.5), below (1 - tau)/2")
    p.add_argument("--tau", type=finite_float, default=0.0, help="thickness t/L in [0, 0.2] (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="PNG", help="draw the loop to this file")
    p.add_argument("--branch", choices=("principal", "other"), default="principal",
                   help="branch of the family: principal (connected to the circle, default; a loop beyond a fold "
                        "is refused) or other (a loop off that family, on purpose; labelled)")
    add_mesh_arguments(p)
    add_twisted_arguments(p)
    p.set_defaults(func=run)


def solution_json(sol: LoopSolution) -> dict:
    """The JSON object of ``atl solve --json``.

    Parameters
    ----------
    sol : LoopSolution
        The solved loop.

    Returns
    -------
    dict
        :data:`JSON_KEYS` first, then the rest of
        :meth:`~atl_ocp.solving.loop.solve.LoopSolution.summary` and its ``json_extras``.
    """
    d = sol.summary()
    out = {k: d[k] for k in JSON_KEYS}
    out.update({k: v for k, v in d.items() if k not in out})
    extra = getattr(sol, "json_extras", None)
    if callable(extra):
        out.update(extra())
    return out


def format_summary(sol: LoopSolution) -> str:
    """A readable multi-line summary of a :class:`~atl_ocp.solving.loop.solve.LoopSolution`.

    Parameters
    ----------
    sol : LoopSolution
        The solved loop.

    Returns
    -------
    str
        s1, s2, H_C, the curvatures at s1, both criteria, energy, stability,
        self-contact, residual, solver and mesh, one per line.
    """
    m = sol.mesh
    rows = [
        ("s1", "=", f"{sol.s1:.12f}"),
        ("s2", "=", f"{sol.s2:.12f}"),
        ("H_C", "=", f"{sol.H_C:.12g}"),
        ("u_A(s1)", "=", f"{sol.u_A_s1:.12g}"),
        ("u_B(s1)", "=", f"{sol.u_B_s1:.12g}"),
        ("gamma_paper", "=", f"{sol.gamma_paper:.12g}   (G_c L^2/K, jump of inner-layer energy density)"),
        ("gamma_energy", "=", f"{sol.gamma('energy'):.12g}   (G_c L^2/K, energy release rate along the peeling path)"),
        ("energy", "=", f"{sol.energy:.12g}   (K/L)"),
        ("stable", ":", _stability_text(sol)),
        ("physical", ":", contact_text(sol)),
        ("branch", ":", sol.branch or "not classified"),
        ("residual", "=", f"{sol.residual:.2e}   (tolerance {sol.tolerance.residual:.0e}, fine grid)"),
        ("solver", ":", f"{sol.status}, {sol.iterations} iterations, {1e3 * sol.solve_time:.1f} ms"),
        ("mesh", ":", f"{m.intervals} intervals x degree {m.degree} ({m.scheme}) per phase"),
    ]
    lines = [f"adhesive tape loop  delta = {sol.delta:.6g}   tau = {sol.tau:.6g}"]
    lines += [f"  {name:<12} {sep} {value}" for name, sep, value in rows]
    return "\n".join(lines)


def _stability_text(sol: LoopSolution) -> str:
    st = sol.stability
    if st.stable is None:  # no KKT point of the energy discretisation near the loop (delta -> (1 - tau)/2)
        return f"undetermined ({st.reason})"
    return f"{'yes' if st.stable else 'NO'}   (smallest reduced-Hessian eigenvalue {st.min_eigenvalue:.6g})"


def contact_text(sol: LoopSolution) -> str:
    """``yes`` with the margins, or ``NO`` with every failed condition (which, where, by how much).

    Parameters
    ----------
    sol : LoopSolution
        The solved loop.

    Returns
    -------
    str
        One line.
    """
    c = sol.contact
    if c.physical:
        return f"yes   (|u| tau/2 at most {c.curvature:.3g} < 1; no crossing or overlap of the layers)"
    return "NO: " + c.reason


def run(args: argparse.Namespace) -> int:
    """Run ``atl solve``: print the summary or the JSON object of one loop, optionally draw it.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (0).

    Raises
    ------
    ValueError
        If ``--delta``, ``--tau`` or ``--plot`` is bad.
    SolveError
        If a solve fails.
    """
    from atl_ocp.io import check_output_path
    from atl_ocp.solving.loop.solve import solve_loop

    if check_twisted_arguments(args):
        return run_twisted(args, mesh_from_args(args))
    if args.plot is not None:
        check_output_path(args.plot, figure=True)  # before the work, so a bad name costs nothing
    sol = solve_loop(args.delta, args.tau, mesh=mesh_from_args(args, auto=True), branch=args.branch)
    if args.plot:
        from atl_ocp.plotting.loops import plot_loops

        plot_loops([sol], args.plot)
    if args.json:
        print(json.dumps(solution_json(sol)))
    else:
        print(format_summary(sol))
        if args.plot:
            print(f"  figure      : {args.plot}")
    return 0
