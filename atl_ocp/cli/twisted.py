"""``atl solve/curve --half-twists N [--tau T]``: the twisted (Moebius) loop (helpers of :mod:`atl_ocp.cli.solve`)."""

from __future__ import annotations

import argparse
import json

__all__ = ["add_twisted_arguments", "check_twisted_arguments", "run_twisted", "run_twisted_curve",
           "TWISTED_JSON_KEYS", "TWISTED_CSV_KEYS"]

#: Keys that ``atl solve --half-twists N --json`` prints, in order.
TWISTED_JSON_KEYS = ("delta", "tau", "half_twists", "beta", "c", "s1", "s2", "gamma_paper", "gamma_energy",
                     "energy", "twist", "writhe", "link", "stable", "smallest_eigenvalue", "residual", "status", "mesh",
                     "stable_state")
#: Keys of the ``stable_state`` object (the state the solver found beside an unstable answer).
STABLE_STATE_KEYS = ("s1", "s2", "gamma_paper", "gamma_energy", "energy", "twist", "writhe", "link", "stable",
                     "smallest_eigenvalue", "residual", "status")
#: Edges of the discrete rod whose second variation labels a zero-thickness answer's stability.
STABILITY_EDGES = 100


def _stability(sol) -> tuple:
    """``(stable, smallest eigenvalue, note)`` at fixed overlap from the discrete rod (tau = 0 only)."""
    if sol.tau > 0:
        return None, None, "not computed at tau > 0"
    from atl_ocp.analysis.ribbon_discrete import rod_stability

    try:
        ev, e = rod_stability(sol, STABILITY_EDGES)
    except RuntimeError as exc:
        return None, None, f"not computed (discrete rod: {str(exc)[:80]})"
    if e < sol.energy * (1 - 2e-2):
        # a minimiser started on this equilibrium descended far below it (its own discretisation error is
        # about 1e-3 relative on 100 edges): the equilibrium is not a local minimum
        return False, None, (f"UNSTABLE at fixed overlap: the discrete rod ({STABILITY_EDGES} edges) started on it "
                             f"descends to another state of energy {e:.6g} ({100 * (1 - e / sol.energy):.1f} % lower)")
    if abs(e - sol.energy) > 2e-2 * sol.energy:
        return None, None, f"not computed (the discrete rod went to another state, energy {e:.6g})"
    return bool(ev > 0), float(ev), (f"{'STABLE' if ev > 0 else 'UNSTABLE'} at fixed overlap (smallest eigenvalue "
                                     f"{ev:.4g}, discrete rod of {STABILITY_EDGES} edges)")


def _stable_beside(sol) -> tuple:
    """``(JSON-ready dict or None, the line the user reads)`` of the stable state the solver looks for beside ``sol``."""
    from atl_ocp.solving.twisted_stable import stable_beside

    try:
        new, _, _, why = stable_beside(sol, STABILITY_EDGES)
    except (RuntimeError, ValueError) as exc:
        return None, f"not found (discrete rod: {str(exc)[:80]})"
    if new is None:
        return None, f"not found ({why})"
    stable, ev, note = _stability(new)
    d = {**new.summary(), "stable": stable, "smallest_eigenvalue": ev}
    link_note = "" if abs(new.link - sol.link) < 1e-3 else f", another link than the answer's {sol.link:.6f}"
    line = (f"energy {new.energy:.9g} ({100 * (1 - new.energy / sol.energy):.1f} % lower), gamma_paper "
            f"{new.gamma_paper:.9g}, gamma_energy {new.gamma_energy:.9g}, link {new.link:.9f}{link_note}; {note}; "
            f"{why}")
    return _json_ready({k: d[k] for k in STABLE_STATE_KEYS}), line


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
    from .ribbon import add_ribbon_arguments

    add_ribbon_arguments(p)


def check_twisted_arguments(args: argparse.Namespace, plot: bool = False) -> bool:
    """Whether the twisted loop was asked for; ``ValueError`` on a bad combination.

    ``plot``: whether the command can draw the twisted loop (``atl curve`` can, ``atl solve`` cannot).
    """
    from .ribbon import wants_ribbon

    wants_ribbon(args)  # a bad --model/--width combination: one line
    if args.half_twists is None:
        if args.beta is not None or args.c is not None:
            raise ValueError("--beta and --c need --half-twists (they are the twisted loop's stiffness ratios)")
        return False
    if not plot and getattr(args, "plot", None):
        raise ValueError("--plot is not available with --half-twists")
    if getattr(args, "branch", "principal") != "principal":
        raise ValueError("--branch other is not available with --half-twists (the twisted loop's family is "
                         "followed from its circle only)")
    if getattr(args, "folds", False):
        raise ValueError("--folds is not available with --half-twists (the fold curve is the planar loop's)")
    return True


def _json_ready(d: dict) -> dict:
    """NaN (gamma_energy exactly at a fold) as JSON null."""
    return {k: (None if isinstance(v, float) and v != v else v) for k, v in d.items()}


def run_twisted(args: argparse.Namespace, mesh) -> int:
    """Solve the twisted loop named by ``args`` on ``mesh`` and print its summary or JSON (exit status 0)."""
    from atl_ocp.solving.twisted import solve_twisted

    from .ribbon import run_ribbon, wants_ribbon

    if wants_ribbon(args):
        return run_ribbon(args, mesh)
    beta = 100.0 if args.beta is None else args.beta
    c = 1.0 if args.c is None else args.c
    sol = solve_twisted(args.delta, args.tau, args.half_twists, beta, c, mesh=mesh)
    stable, ev, note = _stability(sol)
    other, other_line = _stable_beside(sol) if stable is False else (None, "")
    d = _json_ready({**sol.summary(), "stable": stable, "smallest_eigenvalue": ev, "stable_state": other})
    if args.json:
        print(json.dumps({k: d[k] for k in TWISTED_JSON_KEYS}))
        return 0
    lines = [f"twisted tape loop  delta = {sol.delta:.6g}   tau = {sol.tau:.6g}   half-twists = {sol.half_twists}   "
             f"beta = {sol.beta:.6g}   c = {sol.c:.6g}"]
    rows = [("s1", f"{sol.s1:.12f}"), ("s2", f"{sol.s2:.12f}"),
            ("gamma_paper", f"{sol.gamma_paper:.12g}   (G_c L^2/D, jump of inner-layer energy density)"),
            ("gamma_energy", f"{sol.gamma_energy:.12g}   (G_c L^2/D, energy release along the peeling path)"
                             if sol.gamma_energy == sol.gamma_energy else "none: a fold in delta"),
            ("energy", f"{sol.energy:.12g}   (K/L)"), ("twist", f"{sol.twist:.9f}"),
            ("writhe", f"{sol.writhe:.9f}"), ("link", f"{sol.link:.9f}   (twist + writhe; n/2 = {sol.half_twists / 2:g})"),
            ("stability", note)] + ([("stable state", other_line)] if other_line else []) + [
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
#: Default first overlap of a twisted curve with thickness (the thin ring's homotopy in thickness does not
#: converge at 0.001; at 0.02 it does), and the largest step in delta between the points it continues through.
TWISTED_DELTA_MIN_THICK = 0.02
def run_twisted_curve(args: argparse.Namespace, mesh, default_tau: list) -> int:
    """``atl curve --half-twists N [--tau T]``: the twisted loop's curve at one thickness, its CSV and figure."""
    import numpy as np

    from atl_ocp.io import atomic_write_text, check_output_path
    from atl_ocp.solving.loop.continuation import trace_limit_curve
    from atl_ocp.solving.twisted import MAX_TAU, twisted_curve
    from atl_ocp.solving.twisted_thick import thick_curve

    from .ribbon import run_ribbon_curve, wants_ribbon

    if wants_ribbon(args):
        return run_ribbon_curve(args, mesh, default_tau)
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
    delta_min = args.delta_min if args.delta_min is not None else (TWISTED_DELTA_MIN_THICK if tau > 0 else 0.001)
    if not 0.0 < delta_min < delta_max < 0.5:
        raise ValueError(f"need 0 < --delta-min < --delta-max < 0.5, got {delta_min:g}, {delta_max:g}")
    check_output_path(args.out)
    if args.plot is not None:
        check_output_path(args.plot, figure=True)
    beta = 100.0 if args.beta is None else args.beta
    c = 1.0 if args.c is None else args.c
    # the continuation steps at most CURVE_STEPS.max_step in delta whatever --points (a long Newton jump can
    # land on another equilibrium: --points 2 once ended at delta = 0.46 with gamma 331.08 where 200 give 357.88)
    deltas = np.linspace(delta_min, delta_max, args.points)
    end = ""
    if tau == 0.0:
        sols = twisted_curve(deltas, args.half_twists, beta, c, mesh=mesh)
    else:
        from atl_ocp.solving.twisted import TwistedSolveError

        try:
            sols = thick_curve(deltas, tau, args.half_twists, beta, c, mesh=mesh)
        except TwistedSolveError as exc:  # a fold in delta ends the family: keep the points before it
            sols = getattr(exc, "solutions", None) or []
            if len(sols) < 2:
                raise
            end = (f"stopped at delta = {sols[-1].delta:.6g} (the continuation in delta fails before "
                   f"{deltas[len(sols)]:.6g}: a fold in delta of the family there; `atl solve --half-twists` "
                   f"solves single loops, docs/twisted.md has its folds)")
    deltas = deltas[:len(sols)]
    rows = [",".join(TWISTED_CSV_KEYS)]
    for sol in sols:
        d = sol.summary()
        rows.append(",".join(repr(d[k]) if isinstance(d[k], float) else str(d[k]) for k in TWISTED_CSV_KEYS))
    atomic_write_text(args.out, "\n".join(rows) + "\n")
    if args.plot is not None:
        planar = trace_limit_curve(tau, delta_min=delta_min, delta_max=delta_max, points=args.points, mesh=mesh,
                                   criterion=args.criterion[0])
        from atl_ocp.plotting.twisted import plot_twisted_curves

        plot_twisted_curves({f"n = {args.half_twists}, beta = {beta:g}, c = {c:g}": sols},
                            (planar.delta, planar.gamma), args.plot, criterion=args.criterion[0])
    g = [s.gamma(args.criterion[0]) for s in sols]
    print(f"twisted loop n = {args.half_twists}, beta = {beta:g}, c = {c:g}, tau = {tau:g}: {len(sols)} points, "
          f"gamma_{args.criterion[0]} from {g[0]:.10g} (delta={deltas[0]:g}) to {g[-1]:.10g} (delta={deltas[-1]:g}); "
          f"max |link - {args.half_twists / 2:g}| = {max(abs(s.link - args.half_twists / 2) for s in sols):.2e}; "
          f"curves: {args.out}; figure: {args.plot or 'none (--no-plot)'}")
    if end:
        print(f"  end: {end}")
    return 0
