"""``atl curve``: curves of limiting equilibria, their CSV and the state-space figure."""

from __future__ import annotations

import argparse
import math
import sys
import time

from atl_ocp.io import check_output_path
from .common import add_mesh_arguments, bounded_float, bounded_int, distinct_outputs, mesh_from_args
from .twisted import add_twisted_arguments, check_twisted_arguments, run_twisted_curve

_DEFAULT_TAU = [0.0, 0.03]
#: Largest --points per curve (a curve takes about 1 ms per point at tau = 0.03).
MAX_POINTS = 5000
#: Largest number of --tau values.
MAX_TAUS = 50


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl curve`` (curves of limiting equilibria and the state-space figure) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser(
        "curve", help="trace curves of limiting equilibria and draw the state space",
        description="Trace the curve of limiting equilibria gamma(delta) for each thickness tau by warm-started "
                    "homotopy, write them to a CSV file and draw the state-space figure (log-linear, with the "
                    "scaling model and optional experimental points).")
    p.add_argument("--tau", type=bounded_float(0.0, 0.2), nargs="+", default=_DEFAULT_TAU,
                   help=f"thicknesses t/L in [0, 0.2], at most {MAX_TAUS} (default 0 0.03)")
    p.add_argument("--points", type=bounded_int(2, MAX_POINTS), default=200,
                   help=f"points per curve, 2 to {MAX_POINTS} (default 200)")
    p.add_argument("--delta-min", type=bounded_float(1e-6, 0.5), default=None,
                   help="first overlap, in [1e-6, 0.5) (default 0.001; 0.02 for the twisted loop with thickness)")
    p.add_argument("--delta-max", type=bounded_float(1e-6, 0.5), default=None,
                   help="last overlap (default: the end of the family, found for each tau)")
    p.add_argument("--criterion", choices=("paper", "energy"), nargs="+", default=["paper"],
                   help="adhesion criterion(s) (default paper)")
    p.add_argument("--out", default="curves.csv", help="CSV file of the curves (default curves.csv)")
    p.add_argument("--plot", default="state_space.png", help="state-space figure (default state_space.png)")
    p.add_argument("--data", metavar="CSV", help="experimental points: columns delta, gamma, outcome[, tau]")
    p.add_argument("--jobs", type=bounded_int(1, 16), default=1,
                   help="worker processes, one tau per task, 1 to 16 (default 1; the physical check of the points "
                        "needs 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plot", action="store_true",
                   help="no figure (and no second process for it): the CSV and the summary only, for scripted use")
    p.add_argument("--fold-out", metavar="CSV", default="fold_curve.csv",
                   help="with --folds: the fold curve's CSV (default fold_curve.csv)")
    p.add_argument("--folds", action="store_true",
                   help="also trace the fold curve in (delta, tau) from tau=0.021 to where it ends and draw it in "
                        "the figure (a minute or two on 2 cores: 106 s measured with the load average near 4)")
    add_mesh_arguments(p)
    add_twisted_arguments(p)
    p.set_defaults(func=run)


def _write_fold_csv(fold, path: str) -> None:
    """The fold curve as CSV: a commented header (units, mesh, why it ends), then one row per fold point."""
    import io

    from atl_ocp.io import atomic_write_text

    buf = io.StringIO()
    buf.write("# fold curve of the loop in (delta, tau): at thickness tau the family turns back at delta\n")
    buf.write("# delta = Delta/L, tau = t/L, gamma = G_c L^2/D (paper criterion), s1, s2 (units of L), H_C (K/L^2)\n")
    buf.write(f"# mesh {fold.mesh.intervals} x {fold.mesh.degree} {fold.mesh.scheme} (refined along the curve: "
              f"column intervals); ends: {fold.end}\n")
    buf.write(f"# followed both ways from the fold at tau = {fold.tau[fold.start]:.6g} (row {fold.start + 1} of the "
              f"table): the rows before it are towards thinner strips\n")
    buf.write("delta,tau,gamma,s1,s2,H_C,beyond_cap,residual,intervals\n")
    for k in range(len(fold.delta)):
        buf.write(",".join([repr(float(fold.delta[k])), repr(float(fold.tau[k])), repr(float(fold.gamma[k])),
                            repr(float(fold.s1[k])), repr(float(fold.s2[k])), repr(float(fold.H_C[k])),
                            str(bool(fold.beyond_cap[k])), repr(float(fold.residual[k])), str(int(fold.intervals[k]))])
                  + "\n")
    atomic_write_text(path, buf.getvalue())


class _NoBar:
    """What the curve loop calls on a progress bar, doing nothing (tqdm is not even imported)."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, disable: bool):
    if disable:
        return _NoBar()
    from tqdm import tqdm  # 0.055 s of imports (importlib.metadata): only for a terminal

    return tqdm(total=total, file=sys.stderr, unit="pt", desc="atl curve")


def _fmt_folds(c) -> str:
    if not c.folds:
        return "none"
    def gamma(f) -> str:
        if math.isnan(f.gamma):
            return f"nan ({f.note})" if f.note else "nan"
        return f"{f.gamma:.6g}"

    return "; ".join(f"delta={f.delta:.8g} gamma={gamma(f)}{' (beyond the cap)' if f.beyond_cap else ''}"
                     for f in c.folds)


#: Points of a curve whose body is tested before the search narrows down (see :func:`_first_unphysical`).
CHECKED_POINTS = 25


def _first_unphysical(sols) -> str:
    """Where the points of a curve stop being physical.

    The body test (:func:`atl_ocp.analysis.contact.self_contact`) takes about 11 ms per point at tau = 0.03
    (``scripts/bench_contact.py``),
    so :data:`CHECKED_POINTS` evenly spaced points are tested first; between the last physical and the
    first unphysical of them every point is tested, so the first unphysical point found is exact unless a
    curve goes unphysical and back between two tested points. The line says how many were tested.
    """
    if sols is None:
        return "not checked (--jobs > 1: the points are solved in other processes)"
    n = len(sols)
    if n == 0:
        return "no points"
    import numpy as np

    coarse = sorted(set(np.linspace(0, n - 1, min(n, CHECKED_POINTS)).round().astype(int).tolist()))
    tested = 0
    prev = -1
    for k in coarse:
        tested += 1
        if not sols[k].contact.physical:
            for j in range(prev + 1, k):
                tested += 1
                if not sols[j].contact.physical:
                    k = j
                    break
            s = sols[k]
            return (f"first unphysical point {k} of {n} at delta={s.delta:.8g} ({tested} tested): "
                    f"{s.contact.reason}")
        prev = k
    return f"every tested point ({tested} of {n}, evenly spaced)"


def run(args: argparse.Namespace) -> int:
    """Run ``atl curve``: trace the curves, write the CSV and the figure, print a table of the curves.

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
        If ``--points`` is below 2, an overlap or thickness is out of range, or an
        output name or the experimental data is bad.
    """
    if args.no_plot:
        args.plot = None
    if args.half_twists is not None or args.no_plot:
        return _run(args, None)
    from atl_ocp.cli.figure_process import take

    with take("state") as figure:  # matplotlib is imported in a second process while the curves are traced
        return _run(args, figure)


def _run(args: argparse.Namespace, figure) -> int:
    from atl_ocp.solving.loop.continuation import trace_limit_curve, trace_limit_curves, write_curves_csv
    from atl_ocp.solving.loop.solve import check_inputs

    if len(args.tau) > MAX_TAUS:
        raise ValueError(f"--tau takes at most {MAX_TAUS} thicknesses, got {len(args.tau)}")
    distinct_outputs(out=args.out, plot=args.plot, data=args.data)
    if check_twisted_arguments(args, plot=True):
        return run_twisted_curve(args, mesh_from_args(args), _DEFAULT_TAU)
    if args.delta_min is None:
        args.delta_min = 0.001
    for tau in args.tau:
        check_inputs(args.delta_min, tau)
        if args.delta_max is not None:
            check_inputs(args.delta_max, tau)
    if args.delta_max is not None and not args.delta_max > args.delta_min:
        raise ValueError(f"--delta-max must be above --delta-min, got {args.delta_max:g} <= {args.delta_min:g}")
    check_output_path(args.out)
    if args.plot is not None:
        check_output_path(args.plot, figure=True)
    if args.folds:
        check_output_path(args.fold_out)
    experiments = None
    if args.data:
        from atl_ocp.statespace.experiments import read_experiments

        experiments = read_experiments(args.data)  # bad rows are reported before any work
    mesh = mesh_from_args(args)
    kw = dict(delta_min=args.delta_min, delta_max=args.delta_max, points=args.points, mesh=mesh)

    total = len(args.tau) * len(args.criterion) * args.points
    bar = _progress(total, args.no_progress or not sys.stderr.isatty())
    t0 = time.perf_counter()
    curves = []
    checked: dict = {}  # (tau, criterion) -> solutions of the points, for the physical check
    try:
        for criterion in args.criterion:
            if args.jobs == 1:
                for tau in args.tau:
                    bar.set_postfix_str(f"tau={tau:g} {criterion}")
                    sols = checked.setdefault((tau, criterion), [])
                    curves.append(trace_limit_curve(tau, criterion=criterion,
                                                    callback=lambda i, s, sols=sols: (sols.append(s), bar.update(1)),
                                                    **kw))
            else:
                curves.extend(trace_limit_curves(args.tau, jobs=args.jobs, criterion=criterion,
                                                 on_done=lambda c: bar.update(len(c)), **kw))
    finally:
        bar.close()
    fold = None
    if args.folds:
        from atl_ocp.solving.loop.folds import trace_fold_curve

        print("atl curve: tracing the fold curve in (delta, tau) both ways from tau = 0.021 (a minute or two) ...",
              file=sys.stderr, flush=True)

        fold = trace_fold_curve(0.021, mesh=mesh)
    wall = time.perf_counter() - t0

    from atl_ocp.plotting.views import CurveView, FoldCurveView  # no matplotlib here: the worker imports it

    if figure is not None:
        figure.draw("plot_state_space", [CurveView.of(c) for c in curves], args.plot, experiments=experiments,
                    fold_curve=None if fold is None else FoldCurveView.of(fold))
    write_curves_csv(curves, args.out)
    if fold is not None:
        _write_fold_csv(fold, args.fold_out)
    physical = [_first_unphysical(checked.get((c.tau, c.criterion))) for c in curves]  # while it is drawn
    if figure is not None:
        figure.wait()

    print(f"{'tau':>6} {'criterion':>9} {'points':>6} {'gamma(delta_min)':>17} {'gamma(delta_end)':>17} "
          f"{'delta_end':>10} {'time s':>7}")
    for c in curves:
        print(f"{c.tau:6.3g} {c.criterion:>9} {len(c):6d} {c.gamma[0]:17.10g} {c.gamma[-1]:17.10g} "
              f"{c.delta_end:10.8g} {c.elapsed:7.2f}")
    for c, verdict in zip(curves, physical):
        print(f"tau={c.tau:g} ({c.criterion}): physical: {verdict}")
    for c in curves:
        print(f"tau={c.tau:g} ({c.criterion}): end: {c.delta_end_reason}")
        print(f"tau={c.tau:g} ({c.criterion}): folds: {_fmt_folds(c)}")
    if fold is not None:
        cusps = ", ".join(f"{t:.6g}" for t in fold.turning_tau) or "none"
        print(f"fold curve: {len(fold)} points, tau {fold.tau.min():.6g} to {fold.tau.max():.6g}, "
              f"delta {fold.delta.min():.6g} to {fold.delta.max():.6g}; cusps at tau {cusps}; ends: {fold.end} "
              f"({fold.elapsed:.1f} s); fold curve: {args.fold_out}")
    print(f"total wall time {wall:.2f} s ({args.jobs} process{'es' if args.jobs > 1 else ''}); "
          f"curves: {args.out}" + (f"; figure: {args.plot}" if args.plot else "; no figure (--no-plot)")
          + (f"; {len(experiments)} experimental points" if experiments else ""))
    return 0
