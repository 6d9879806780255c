"""``atl solve/curve --half-twists N [--tau T]``: the twisted (Moebius) loop (helpers of :mod:`atl_ocp.cli.solve`)."""

from __future__ import annotations

import argparse
import json

__all__ = ["add_twisted_arguments", "check_twisted_arguments", "run_twisted", "run_twisted_curve",
           "TWISTED_JSON_KEYS", "TWISTED_CSV_KEYS"]

#: Keys that ``atl solve --half-twists N --json`` prints, in order.
TWISTED_JSON_KEYS = ("delta", "tau", "half_twists", "beta", "c", "s1", "s2", "gamma_paper", "gamma_energy",
                     "energy", "twist", "writhe", "link", "residual", "status", "mesh")


def _half_twists(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer number of half-twists, got {text!r}") from None
    return value


def add_twisted_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--half-twists``, ``--beta`` and ``--c`` to a command's parser."""
    from .common import finite_float

    p.add_argument("--half-twists", type=_half_twists, default=None,
                   help="solve the twisted loop with this many half-twists (1: Moebius; --tau in [0, 0.1])")
    p.add_argument("--beta", type=finite_float, default=None,
                   help="in-plane to out-of-plane bending stiffness, (w/t)^2 (1 - nu^2) (with --half-twists; default 100)")
    p.add_argument("--c", type=finite_float, default=None,
                   help="torsional to bending stiffness, 2 (1 - nu) (with --half-twists; default 1)")


def check_twisted_arguments(args: argparse.Namespace, plot: bool = False) -> bool:
    """Whether the twisted loop was asked for; ``ValueError`` on a bad combination.

    ``plot``: whether the command can draw the twisted loop (``atl curve`` can, ``atl solve`` cannot).
    """
    if args.half_twists is None:
        if args.beta is not None or args.c is not None:
            raise ValueError("--beta and --c need --half-twists (they are the twisted loop's stiffness ratios)")
        return False
    if not plot and getattr(args, "plot", None):
        raise ValueError("--plot is not available with --half-twists")
    return True


def _json_ready(d: dict) -> dict:
    """NaN (gamma_energy exactly at a fold) as JSON null."""
    return {k: (None if isinstance(v, float) and v != v else v) for k, v in d.items()}


def run_twisted(args: argparse.Namespace, mesh) -> int:
    """Solve the twisted loop named by ``args`` on ``mesh`` and print its summary or JSON (exit status 0)."""
    from atl_ocp.solving.twisted import solve_twisted

    beta = 100.0 if args.beta is None else args.beta
    c = 1.0 if args.c is None else args.c
    sol = solve_twisted(args.delta, args.tau, args.half_twists, beta, c, mesh=mesh)
    d = _json_ready(sol.summary())
    if args.json:
        print(json.dumps({k: d[k] for k in TWISTED_JSON_KEYS}))
        return 0
    lines = [f"twisted tape loop  delta = {sol.delta:.6g}   tau = {sol.tau:.6g}   half-twists = {sol.half_twists}   "
             f"beta = {sol.beta:.6g}   c = {sol.c:.6g}"]
    rows = [("s1", f"{sol.s1:.12f}"), ("s2", f"{sol.s2:.12f}"),
            ("gamma_paper", f"{sol.gamma_paper:.12g}   (G_c L^2/K, jump of inner-layer energy density)"),
            ("gamma_energy", f"{sol.gamma_energy:.12g}   (G_c L^2/K, energy release along the peeling path)"
                             if sol.gamma_energy == sol.gamma_energy else "none: a fold in delta"),
            ("energy", f"{sol.energy:.12g}   (K/L)"), ("twist", f"{sol.twist:.9f}"),
            ("writhe", f"{sol.writhe:.9f}"), ("link", f"{sol.link:.9f}   (twist + writhe; n/2 = {sol.half_twists / 2:g})"),
            ("residual", f"{sol.residual:.2e}   (tolerance {sol.tolerance.residual:.0e}, fine grid)"),
            ("solver", sol.status),
            ("mesh", f"{sol.mesh.intervals} intervals x degree {sol.mesh.degree} ({sol.mesh.scheme}) per phase")]
    lines += [f"  {name:<12} : {value}" for name, value in rows]
    print("\n".join(lines))
    return 0


#: Columns of ``atl curve --half-twists N``'s CSV, in order.
TWISTED_CSV_KEYS = ("delta", "tau", "half_twists", "beta", "c", "s1", "s2", "gamma_paper", "gamma_energy",
                    "energy", "twist", "writhe", "link", "residual")

#: Default last overlap of a twisted curve.
TWISTED_DELTA_MAX = 0.46


def run_twisted_curve(args: argparse.Namespace, mesh, default_tau: list) -> int:
    """``atl curve --half-twists N [--tau T]``: the twisted loop's curve at one thickness, its CSV and figure."""
    import numpy as np

    from atl_ocp.io import atomic_write_text, check_output_path
    from atl_ocp.solving.loop.continuation import trace_limit_curve
    from atl_ocp.solving.twisted import MAX_TAU, twisted_curve
    from atl_ocp.solving.twisted_thick import thick_curve

    tau = 0.0 if args.tau == default_tau else args.tau[0]
    if args.tau != default_tau and len(args.tau) != 1:
        raise ValueError(f"--half-twists takes one --tau, got --tau {' '.join(map(str, args.tau))}")
    if not 0.0 <= tau <= MAX_TAU:
        raise ValueError(f"--tau must be in [0, {MAX_TAU}] with --half-twists, got {tau!r}")
    if len(args.criterion) != 1:
        raise ValueError("--half-twists takes one --criterion")
    if args.data:
        raise ValueError("--data is not available with --half-twists")
    if args.points < 2:
        raise ValueError(f"--points must be at least 2, got {args.points}")
    delta_max = TWISTED_DELTA_MAX if args.delta_max is None else args.delta_max
    if not 0.0 < args.delta_min < delta_max < 0.5:
        raise ValueError(f"need 0 < --delta-min < --delta-max < 0.5, got {args.delta_min:g}, {delta_max:g}")
    check_output_path(args.out)
    check_output_path(args.plot, figure=True)
    beta = 100.0 if args.beta is None else args.beta
    c = 1.0 if args.c is None else args.c
    deltas = np.linspace(args.delta_min, delta_max, args.points)
    if tau == 0.0:
        sols = twisted_curve(deltas, args.half_twists, beta, c, mesh=mesh)
    else:
        sols = thick_curve(deltas, tau, args.half_twists, beta, c, mesh=mesh)
    rows = [",".join(TWISTED_CSV_KEYS)]
    for sol in sols:
        d = sol.summary()
        rows.append(",".join(repr(d[k]) if isinstance(d[k], float) else str(d[k]) for k in TWISTED_CSV_KEYS))
    atomic_write_text(args.out, "\n".join(rows) + "\n")
    planar = trace_limit_curve(tau, delta_min=args.delta_min, delta_max=delta_max, points=args.points, mesh=mesh,
                               criterion=args.criterion[0])
    from atl_ocp.plotting.twisted import plot_twisted_curves

    plot_twisted_curves({f"n = {args.half_twists}, beta = {beta:g}, c = {c:g}": sols},
                        (planar.delta, planar.gamma), args.plot, criterion=args.criterion[0])
    g = [s.gamma(args.criterion[0]) for s in sols]
    print(f"twisted loop n = {args.half_twists}, beta = {beta:g}, c = {c:g}, tau = {tau:g}: {len(sols)} points, "
          f"gamma_{args.criterion[0]} from {g[0]:.10g} (delta={deltas[0]:g}) to {g[-1]:.10g} (delta={deltas[-1]:g}); "
          f"max |link - {args.half_twists / 2:g}| = {max(abs(s.link - args.half_twists / 2) for s in sols):.2e}; "
          f"curves: {args.out}; figure: {args.plot}")
    return 0
