"""``atl check``: the BVP against the independent energy minimiser, as a table."""

from __future__ import annotations

import argparse

from .common import bounded_float, add_mesh_arguments, bounded_int, finite_float, mesh_from_args

#: Largest --n (the minimiser's elements per region; its cost grows like n^2).
MAX_N = 1000


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl check`` (cross-check against the energy minimiser) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser(
        "check",
        help="cross-check the BVP against the energy minimiser",
        description="Solve one loop by collocation and by energy minimisation and compare them "
        "(s1, s2, energy, centreline distance, curvatures at s1, H_C, gamma_energy), "
        "with the stability and self-contact tests of the BVP solution.",
    )
    p.add_argument("--delta", type=bounded_float(1e-6, 0.5), required=True, help="overlap Delta/L in [1e-6, 0.5), below (1 - tau)/2")
    p.add_argument("--tau", type=finite_float, default=0.0, help="thickness t/L in [0, 0.2] (default 0)")
    p.add_argument("--n", type=bounded_int(4, MAX_N), default=200,
                   help=f"minimiser elements per region, 4 to {MAX_N} (default 200)")
    p.add_argument("--front", choices=("interface", "inner", "both"), default="both",
                   help="what the minimiser holds fixed: the interface overlap (the model's delta), "
                        "the BVP's s1, or both tables (default)")
    add_mesh_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``atl check``: print the cross-check tables, the stability and self-contact tests and gamma.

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
        If ``--n`` is below 4 or ``--delta``, ``--tau`` are out of range.
    SolveError
        If a solve fails.
    """
    from atl_ocp.analysis.crosscheck import cross_check
    from atl_ocp.solving.loop.solve import solve_loop

    if args.n < 4:
        raise ValueError(f"--n must be at least 4, got {args.n}")
    sol = solve_loop(args.delta, args.tau, mesh=mesh_from_args(args, auto=True))
    fronts = ("interface", "inner") if args.front == "both" else (args.front,)
    for i, front in enumerate(fronts):
        if i:
            print()
        print(cross_check(sol.delta, sol.tau, n=args.n, front=front, bvp=sol).table())
    st, ct = sol.stability, sol.contact
    print()
    if st.stable is None:
        print(f"stability (energy at fixed s1, {st.n} elements): undetermined ({st.reason})")
    else:
        print(f"stability (energy at fixed s1, {st.n} elements): {'stable' if st.stable else 'UNSTABLE'}, "
              f"smallest reduced-Hessian eigenvalue {st.min_eigenvalue:.6g}")
    print(f"self-contact: {'physical' if ct.physical else 'NON-PHYSICAL: ' + ct.reason} "
          f"(largest |u| tau/2 {ct.curvature:.4g}; clearance of B to the overlap {ct.clearance_overlap:.4g}, "
          f"of a region to itself {ct.clearance_self:.4g}, tau {sol.tau:g})")
    print(f"branch: {sol.branch or 'not classified'}")
    print(f"gamma: paper {sol.gamma('paper'):.10g}, energy {sol.gamma('energy'):.10g}")
    return 0
