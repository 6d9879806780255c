"""``atl solve/curve --half-twists N --model ribbon --width W``: the ribbon loop (helpers of :mod:`atl_ocp.cli.twisted`)."""

from __future__ import annotations

import argparse
import json

__all__ = ["add_ribbon_arguments", "wants_ribbon", "run_ribbon", "run_ribbon_curve", "RIBBON_JSON_KEYS",
           "RIBBON_CSV_KEYS", "RIBBON_STABLE_STATE_KEYS", "MAX_WIDTH", "STABILITY_EDGES"]

#: Keys that ``atl solve --half-twists N --model ribbon --json`` prints, in order.
RIBBON_JSON_KEYS = ("model", "width", "delta", "half_twists", "s1", "s2", "energy", "gamma_paper", "gamma_energy",
                    "twist", "writhe", "link", "stable", "smallest_eigenvalue", "min_k", "max_t_over_k", "max_abs_v",
                    "switches", "inflection_in", "flat_arc", "residual", "status", "mesh", "ribbon_model", "stability_edges",
                    "self_distance", "crosses_itself", "stable_state")
#: Keys of the ``stable_state`` object (the state found beside an unstable answer; null beside a stable one).
RIBBON_STABLE_STATE_KEYS = ("s1", "s2", "energy", "gamma_paper", "gamma_energy", "twist", "writhe", "link", "stable",
                            "smallest_eigenvalue", "min_k", "max_abs_v", "switches", "inflection_in", "residual",
                            "status")
#: Columns of ``atl curve --model ribbon``'s CSV.
RIBBON_CSV_KEYS = ("width", "delta", "half_twists", "s1", "s2", "gamma_paper", "gamma_energy", "energy", "twist",
                   "writhe", "link", "min_k", "max_t_over_k", "max_abs_v", "residual")
#: Largest accepted ``w/L`` (Starostin & van der Heijden's free Moebius band ends at 1/sqrt(3) = 0.577).
MAX_WIDTH = 0.6
#: Edges of the discrete ribbon whose second variation labels ``atl solve``'s answer.
STABILITY_EDGES = 100
#: Default last overlap of a curve (every width; the Sadowsky loop past delta* = 0.2348 has its flat arc,
#: docs/ribbon.md, "The flat arc").
SADOWSKY_DELTA_MAX = 0.45
#: Most widths ``atl curve`` takes.
MAX_WIDTHS = 8


def add_ribbon_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--model`` and ``--width`` to a command's parser."""
    from .common import finite_float

    p.add_argument("--model", choices=("rod", "ribbon"), default=None,
                   help="with --half-twists: the Kirchhoff rod (default) or the ribbon (Sadowsky at --width 0, "
                        "Wunderlich above)")
    p.add_argument("--width", type=finite_float, nargs="+", default=None,
                   help=f"ribbon width over length w/L in [0, {MAX_WIDTH}] (0: Sadowsky); atl curve takes up to "
                        f"{MAX_WIDTHS}, atl solve one")


def wants_ribbon(args: argparse.Namespace) -> bool:
    """Whether the ribbon was asked for; ``ValueError`` (one line) on a bad combination."""
    model = getattr(args, "model", None)
    width = getattr(args, "width", None)
    if model != "ribbon":
        if width is not None:
            raise ValueError("--width needs --model ribbon")
        return False
    if args.half_twists is None:
        raise ValueError("--model ribbon needs --half-twists")
    if args.beta is not None or args.c is not None:
        raise ValueError("--beta and --c are the rod's; the ribbon has none (use --width)")
    widths = [0.0] if width is None else width
    for w in widths:
        if not 0.0 <= w <= MAX_WIDTH:
            raise ValueError(f"--width must be in [0, {MAX_WIDTH}], got {w!r}")
    if len(widths) > MAX_WIDTHS:
        raise ValueError(f"--width takes at most {MAX_WIDTHS} values, got {len(widths)}")
    return True


def _line(sol) -> list[str]:
    stab = sol.stability_note or "not computed"
    rows = [("s1", f"{sol.s1:.12f}"), ("s2", f"{sol.s2:.12f}"),
            ("gamma_paper", f"{sol.gamma_paper:.12g}   (G_c L^2/K, jump of inner-layer energy density)"),
            ("gamma_energy", f"{sol.gamma_energy:.12g}   (G_c L^2/K, energy release along the peeling path)"),
            ("energy", f"{sol.energy:.12g}   (K/L)"), ("twist", f"{sol.twist:.9f}"), ("writhe", f"{sol.writhe:.9f}"),
            ("link", f"{sol.link:.9f}   (twist + writhe; n/2 = {sol.half_twists / 2:g})"
                     + ("" if abs(sol.link - sol.half_twists / 2) < 1e-3 else
                        f"; NOT n/2: for n = {sol.half_twists} the closure is that of n = "
                        f"{sol.half_twists % 2} turned by {sol.half_twists // 2} x 2 pi, only the link tells them apart")),
            ("self-gap", _self_distance_line(sol)),
            ("stability", stab),
            *([("stable state", _stable_state_line(sol))] if sol.stable is False else []),
            ("min |k|", f"{sol.min_k:.6g}"), ("max |t/k|", f"{sol.max_t_over_k:.6g}"
                                                 + ("   (1: the switch |t| = |k| is reached)" if sol.model == "sadowsky" else "")),
            *([("flat arc", f"s = {sol.flat_arc[0]:.6f} to {sol.flat_arc[1]:.6f}   (|t| > |k|: M2 = 0, t = M3/4, "
                            "k the singular control, 0 at B's midpoint)")] if sol.flat_arc else []),
            ("max |v|", f"{sol.max_abs_v:.9f}   (v = (w/L) eta'; 2 is the edge singularity)"),
            ("residual", f"{sol.residual:.2e}   (tolerance {sol.tolerance.residual:.0e}, fine grid)"),
            ("solver", sol.status),
            ("mesh", f"{sol.mesh.intervals} intervals x degree {sol.mesh.degree} ({sol.mesh.scheme}) per phase")]
    return [f"  {name:<12} : {value}" for name, value in rows]


#: Samples of the centreline for its self-distance (``atl solve``'s answers).
SELF_DISTANCE_POINTS = 400


def _self_distance(sol) -> tuple[float, bool]:
    """``(smallest distance between centreline points more than 0.1 L apart, whether it crosses itself)``."""
    from atl_ocp.solving.ribbon_wunderlich import self_distance

    d = self_distance(sol, SELF_DISTANCE_POINTS)
    return d, d < 1.5 / SELF_DISTANCE_POINTS  # within the samples' spacing (about 1/400 L)


def _self_distance_line(sol) -> str:
    d, crosses = _self_distance(sol)
    return f"{d:.3g}   (centreline, points more than 0.1 L apart" + (
        "; it CROSSES ITSELF: the strip passes through itself (no contact in the model), the link is not defined)"
        if crosses else ")")


def _stable_state_line(sol) -> str:
    """The line the user reads about the state found (or not) beside an unstable answer."""
    new = sol.stable_state
    if new is None:
        why = sol.stable_state_note or "looked for in the Wunderlich model only (w/L > 0)"
        return f"not found ({why})"
    link_note = "" if abs(new.link - sol.link) < 1e-3 else f", another link than the answer's {sol.link:.6f}"
    return (f"energy {new.energy:.9g} ({100 * (1 - new.energy / sol.energy):.1f} % lower), gamma_paper "
            f"{new.gamma_paper:.9g}, gamma_energy {new.gamma_energy:.9g}, link {new.link:.9f}{link_note}, inflection "
            f"at s = {', '.join(f'{x:.4f}' for x in new.switches) or 'none'}"
            f"{' (in the overlap A)' if getattr(new, 'inflection_in', 'B') == 'A' else ''}, residual {new.residual:.1e}; "
            f"{new.stability_note or 'stability not computed'}; {sol.stable_state_note}")


def run_ribbon(args: argparse.Namespace, mesh) -> int:
    """``atl solve --half-twists N --model ribbon --width W``: solve, label its stability, print or JSON (exit 0)."""
    from atl_ocp.solving.ribbon import solve_ribbon

    if args.plot:
        raise ValueError("--plot is not available with --half-twists")
    widths = [0.0] if args.width is None else args.width
    if len(widths) != 1:
        raise ValueError(f"atl solve takes one --width, got {len(widths)}")
    if args.tau != 0.0:
        raise ValueError("the ribbon is solved at zero thickness only (--tau 0)")
    from .common import mesh_from_args

    mesh = mesh_from_args(args, auto=True)  # none given: the ribbon's own default mesh
    sol = solve_ribbon(args.delta, args.half_twists, widths[0], mesh=mesh, stability=STABILITY_EDGES)
    d = sol.summary()
    d["stability_edges"] = STABILITY_EDGES
    d["self_distance"], d["crosses_itself"] = _self_distance(sol)
    other = sol.stable_state.summary() if sol.stable_state is not None else None
    d["stable_state"] = None if other is None else {k: other[k] for k in RIBBON_STABLE_STATE_KEYS}
    if args.json:
        print(json.dumps({k: d[k] for k in RIBBON_JSON_KEYS}))
        return 0
    print("\n".join([f"ribbon tape loop ({sol.model})  delta = {sol.delta:.6g}   w/L = {sol.width:.6g}   "
                     f"half-twists = {sol.half_twists}   tau = 0"] + _line(sol)))
    return 0


def run_ribbon_curve(args: argparse.Namespace, mesh, default_tau: list) -> int:
    """``atl curve --half-twists N --model ribbon --width W ...``: one curve per width, its CSV and figure."""
    import numpy as np

    from atl_ocp.io import atomic_write_text, check_output_path
    from atl_ocp.solving.loop.continuation import trace_limit_curve
    from atl_ocp.solving.ribbon import ribbon_curve

    if args.tau != default_tau and any(t != 0.0 for t in args.tau):
        raise ValueError("the ribbon is solved at zero thickness only (--tau 0)")
    if len(args.criterion) != 1:
        raise ValueError("--model ribbon takes one --criterion")
    if args.data:
        raise ValueError("--data is not available with --half-twists")
    if args.points < 2:
        raise ValueError(f"--points must be at least 2, got {args.points}")
    widths = [0.0] if args.width is None else args.width
    default_max = SADOWSKY_DELTA_MAX
    delta_max = default_max if args.delta_max is None else args.delta_max
    delta_min = 0.001 if args.delta_min is None else args.delta_min
    if not 0.0 < delta_min < delta_max < 0.5:
        raise ValueError(f"need 0 < --delta-min < --delta-max < 0.5, got {delta_min:g}, {delta_max:g}")
    check_output_path(args.out)
    check_output_path(args.plot, figure=True)
    from .common import mesh_from_args

    mesh = mesh_from_args(args, auto=True)  # none given: the ribbon's own default mesh
    widths = [0.0] if args.width is None else args.width
    deltas = np.linspace(delta_min, delta_max, args.points)
    curves = {w: ribbon_curve(deltas, args.half_twists, w, mesh=mesh) for w in widths}
    rows = [",".join(RIBBON_CSV_KEYS)]
    for sols in curves.values():
        for sol in sols:
            d = sol.summary()
            rows.append(",".join("" if d[k] is None else (repr(d[k]) if isinstance(d[k], float) else str(d[k]))
                                 for k in RIBBON_CSV_KEYS))
    atomic_write_text(args.out, "\n".join(rows) + "\n")
    planar = trace_limit_curve(0.0, delta_min=delta_min, delta_max=delta_max, points=args.points, mesh=mesh,
                               criterion=args.criterion[0])
    from atl_ocp.plotting.twisted import plot_twisted_curves

    label = {w: (f"Sadowsky (w/L = 0), n = {args.half_twists}" if w == 0 else f"Wunderlich w/L = {w:g}, n = {args.half_twists}")
             for w in widths}
    plot_twisted_curves({label[w]: s for w, s in curves.items()}, (planar.delta, planar.gamma), args.plot,
                        criterion=args.criterion[0])
    parts = [f"w/L = {w:g}: gamma_{args.criterion[0]} {s[0].gamma(args.criterion[0]):.8g} to "
             f"{s[-1].gamma(args.criterion[0]):.8g}, max |link - {args.half_twists / 2:g}| "
             f"{max(abs(x.link - args.half_twists / 2) for x in s):.1e}" for w, s in curves.items()]
    print(f"ribbon loop n = {args.half_twists}, {len(deltas)} points per width, delta {deltas[0]:g} to {deltas[-1]:g}; "
          + "; ".join(parts) + f"; curves: {args.out}; figure: {args.plot}; stability: not computed along curves "
          "(atl solve labels each answer)")
    if 0.0 in curves:
        print(_sadowsky_end(curves[0.0]))
    return 0


def _sadowsky_end(sols) -> str:
    """Where the Sadowsky curve ``sols`` holds the flat arc on ``|t| > |k|`` (one line)."""
    arcs = [x for x in sols if x.flat_arc]
    if not arcs:
        return ("w/L = 0: one switch |t| = |k| at B's midpoint at every point (the flat arc on |t| > |k| begins "
                "past delta* = 0.2348, docs/ribbon.md)")
    first, last = arcs[0], arcs[-1]
    return (f"w/L = 0: from delta = {first.delta:.6g} on, B holds a flat arc on |t| > |k| (M2 = 0, t = M3/4, k the "
            f"singular control; the one switch's crossing turned tangential before it): length "
            f"{first.flat_arc[1] - first.flat_arc[0]:.4g} there, {last.flat_arc[1] - last.flat_arc[0]:.4g} at delta = "
            f"{last.delta:.6g}")
