"""``atl demo``: a few loops solved, their key numbers and a figure."""

from __future__ import annotations

import argparse
import time


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl demo`` (a few loops solved and drawn) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser("demo", help="solve a few loops and draw them",
                       description="Solve loops at a few overlaps and thicknesses; print s1, s2, H_C, gamma; draw them.")
    p.add_argument("--out", default="demo_loops.png", help="figure file (default demo_loops.png)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``atl demo``: solve six loops, print their key numbers and draw them.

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
        If ``--out`` is not a writable figure file name.
    """
    from atl_ocp.plotting.loops import plot_loops
    from atl_ocp.solving.loop.solve import solve_loop

    from atl_ocp.io import check_output_path

    check_output_path(args.out, figure=True)
    cases = [(0.05, 0.0), (0.2, 0.0), (0.4, 0.0), (0.05, 0.03), (0.2, 0.03), (0.4, 0.03)]
    sols = []
    print(f"{'delta':>6} {'tau':>5} {'s1':>14} {'s2':>14} {'H_C':>14} {'gamma_paper':>14} {'residual':>9} {'ms':>6}")
    for delta, tau in cases:
        t0 = time.perf_counter()
        s = solve_loop(delta, tau)
        ms = 1e3 * (time.perf_counter() - t0)
        sols.append(s)
        print(f"{delta:6.3f} {tau:5.3f} {s.s1:14.10f} {s.s2:14.10f} {s.H_C:14.8f} {s.gamma_paper:14.8f} {s.residual:9.1e} {ms:6.1f}")
    plot_loops(sols, args.out)
    print(f"figure: {args.out}")
    return 0
