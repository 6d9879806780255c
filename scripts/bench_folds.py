"""atl_ocp's fold curve of the loop in (delta, tau) against AUTO-07p's two-parameter fold continuation (ISW=2).

Usage::

    PYTHONPATH=. OMP_NUM_THREADS=1 python scripts/bench_folds.py [--runs 3] [--ntst 30] [--ncol 4] [--dsmax 200]

Both start from the loop at ``delta = 0.3``, ``tau = 0.021``, find the fold
of that family in delta, and follow the fold in (delta, tau): up in tau
through the cusp (tau ~ 0.05786), back down to the second turn (~ 0.0546)
and on; and down in tau towards delta = 1/2.

- atl_ocp, in process (its CasADi functions built by a first, untimed upward leg):

  - *fold*: the loop solved at delta = 0.3 and followed by pseudo-arclength
    to its first fold (what :func:`~atl_ocp.solving.loop.folds.trace_fold_curve`
    does first);
  - *span*: from that fold up in tau, through the cusp and back down to
    ``tau = 0.056``: trace_fold_curve's own one-way loop (the layer's
    :func:`~atl_ocp.ocp.folds.fold_curve`, the mesh doubled where the curve
    loses certification), with a ``stop`` callback handed to ``fold_curve``
    for the time of the run (trace_fold_curve has no way to stop there);
  - *upward leg*: the same loop without the stop, to where it ends;
  - *whole*: ``trace_fold_curve(0.021)``, the fold and both ways to where
    each ends.

- AUTO-07p: the 17-condition BVP of ``scripts/bench_auto.py`` (analytic
  Jacobians of the BVP; AUTO differentiates its fold system's extra rows by
  finite differences itself), compiled ahead with gfortran; each stage is
  the compiled program fed what AUTO's Python driver piped into it, in a
  fresh process with ``OMP_NUM_THREADS=1``:

  - *lp*: continuation in delta from atl_ocp's loop at delta = 0.3 to the
    first LP (``ILP=1``, ``STOP=['LP1']``);
  - *start*: ``ISW=2`` from that LP: AUTO's five steps generating the null
    vector at fixed tau;
  - *span*: ``ISW=2``, ``ICP=[delta, s1, s2, H_C, tau]`` from there, up in
    tau to the second crossing of tau = 0.056 (``UZR``, ``STOP=['UZ2']``);
  - *up*: the same, on to where it ends (or tau = 0.2);
  - *down*: the other way, to delta = 1/2 (``UZSTOP``) or where it ends.

  The comparable times: atl_ocp's fold against AUTO's lp; its span against
  start + span; its upward leg against start + up (they end at different
  places: both are printed); its whole curve against lp + start + up + down.

Accuracy: the curves are cut where tau turns back into pieces monotone in
tau (before the cusp, cusp to second turn, after it). At each atl_ocp point
of a piece inside the tau range of AUTO's same piece, AUTO's curve is
interpolated (quintic splines of delta, tau and gamma in the chord length
along AUTO's points, each coordinate scaled by its range; ``tau(s) = tau_i``
solved on that piece and the sides of its turns, the nearest solution
taken), giving the largest |delta difference| and relative gamma
difference; then the other way round (atl_ocp's curve at AUTO's points).
The splines' own error shows in the same comparison through every other
point. The turning taus of each curve are the extrema of its spline.

Wall times are the best and median of ``--runs`` runs, the methods
alternating. Skips with a message (exit status 0) when AUTO-07p (Debian
package ``auto-07p``) or gfortran is not installed. Not a test: it asserts
nothing.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_auto  # noqa: E402  (puts the worktree on sys.path too)

DELTA_START, TAU_START = 0.3, 0.021
TAU_SPAN_END = 0.056  # the span: tau_start -> cusp -> back down to this
FOLD_ICP = [1, 3, 4, 5, 2, 6]  # delta, the BVP's free s1, s2, H_C, then tau; gamma (PAR(6)) printed
STAGES = ("lp", "start", "span", "up", "down")
TY = {9: "EP", -9: "MX", 4: "UZ", -4: "UZ", 5: "LP", 2: "LP", 1: "BP", 6: "BP", 0: ""}  # TY mod 10, its sign kept

DRIVER = r"""
import os, shutil, sys
sys.path.insert(0, sys.argv[1])
import auto

def stage(name, *args, **kw):
    os.environ["ATL_AUTO_STDIN"] = os.path.join(os.getcwd(), name, "stdin.txt")
    r = auto.run(*args, **kw)
    shutil.copy("fort.7", os.path.join(name, "fort.7"))
    return r

par, ds = {par!r}, {ds!r}
lp = stage("lp", e="atl", c="atl", PAR=par, ILP=1, STOP=["LP1"], UZR={{}}, UZSTOP={{}})
fold = {{"ISW": 2, "ICP": {icp!r}, "ILP": 0, "NMX": {nmx}}}
start = stage("start", lp("LP1"), **fold)
stage("span", start, DS=-ds, UZR={{2: [{tau_end!r}]}}, STOP=["UZ2"], UZSTOP={{2: {tau_max!r}}}, **fold)
stage("up", start, DS=-ds, UZR={{2: [{tau_end!r}]}}, STOP=[], UZSTOP={{2: {tau_max!r}}}, **fold)
stage("down", start, DS=ds, UZR={{}}, STOP=[], UZSTOP={{1: 0.5}}, **fold)
"""


# ----------------------------------------------------------------------------- atl_ocp

def first_fold(tol):
    """The fold of the family in delta at tau_start, found as trace_fold_curve finds it: ``(P, delta, w, points)``."""
    from atl_ocp.ocp.engine import follow
    from atl_ocp.problems.loop import loop_problem
    from atl_ocp.solving.loop.solution import loop_start
    from atl_ocp.solving.loop.solve import DEFAULT_MESH, solve_loop

    P = loop_problem(DEFAULT_MESH)
    loop = solve_loop(DELTA_START, TAU_START, mesh=DEFAULT_MESH, tolerance=tol)
    branch = follow(P, loop_start(loop), "delta", method="arclength", tolerance=tol,
                    bounds=(-math.inf, 0.5 - 1e-6), stop_at_fold=True, land=False)
    if not branch.folds:
        raise SystemExit(f"bench_folds: atl_ocp found no fold at tau={TAU_START} ({branch.end})")
    return P, branch.folds[0].value, branch.folds[0].w, len(branch.p)


def upward(P, delta, w, tol, *, whole: bool = False):
    """trace_fold_curve's upward leg from the fold, stopped once tau has turned and dropped below TAU_SPAN_END.

    ``whole``: not stopped (the leg as trace_fold_curve follows it). Returns ``(tau values, why it ended)``.
    """
    import atl_ocp.solving.loop.folds as folds
    from atl_ocp.solving.loop.solve import TAU_MAX

    top = [-math.inf]

    def stop(_w, p):
        top[0] = max(top[0], p[1])
        return "tau back below the span's end" if top[0] > p[1] and p[1] < TAU_SPAN_END and not whole else ""

    plain = folds.fold_curve
    folds.fold_curve = functools.partial(plain, stop=stop)  # the one change: a stop (refine=2: trace_fold_curve's)
    try:
        rows, _, end = folds._one_way(P, w, (delta, TAU_START), tol, TAU_MAX, 2, 1)
    finally:
        folds.fold_curve = plain
    return np.array([r[1] for r in rows]), end


def write_start(path: Path) -> dict:
    """atl_ocp's loop at (DELTA_START, TAU_START), sampled on [0, 1], as AUTO's start data; its PAR."""
    from atl_ocp.problems.loop import loop_problem
    from atl_ocp.solving.loop.solve import DEFAULT_MESH, solve_loop

    loop = solve_loop(DELTA_START, TAU_START)
    P, t = loop_problem(DEFAULT_MESH), np.linspace(0.0, 1.0, 201)
    np.savetxt(path, np.column_stack([t, P.A.interpolate(loop.w, t)[0], P.B.interpolate(loop.w, t)[0]]), fmt="%.17e")
    return {1: DELTA_START, 2: TAU_START, 3: float(loop.s1), 4: float(loop.s2), 5: float(loop.H_C)}


# ----------------------------------------------------------------------------- AUTO-07p

def prepare(auto_dir: Path, work: Path, ntst: int, ncol: int, dsmax: float, ds: float) -> None:
    """Compile, run every stage once through AUTO's driver and keep what it piped into the program."""
    (work / "atl.f90").write_text(bench_auto.EQUATIONS)
    par = write_start(work / "atl.dat")
    names = {"s1": par[3], "s2": par[4], "H_C": par[5]}
    (work / "c.atl").write_text(bench_auto.constants(ntst, ncol, names, dsmax))  # PAR, UZR, UZSTOP replaced below
    for name in STAGES:
        (work / name).mkdir(exist_ok=True)
    tee = work / "capture.sh"
    tee.write_text('#!/bin/sh\ntee "$ATL_AUTO_STDIN" | "$@"\n')
    tee.chmod(0o755)
    code = DRIVER.format(par=par, ds=ds, icp=FOLD_ICP, nmx=20000, tau_end=TAU_SPAN_END, tau_max=0.2)
    env = dict(os.environ, AUTO_DIR=str(auto_dir), OMP_NUM_THREADS="1", AUTO_COMMAND_PREFIX=shlex.quote(str(tee)))
    r = subprocess.run([sys.executable, "-c", code, str(auto_dir / "python")], cwd=work, env=env,
                       capture_output=True, text=True)
    missing = [n for n in STAGES if not (work / n / "stdin.txt").exists()]
    if r.returncode != 0 or missing:
        raise SystemExit(f"bench_folds: AUTO setup failed (stages without input: {missing}):\n"
                         f"{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    for name in STAGES:
        for f in ("atl.exe", "atl.dat"):
            (work / name / f).symlink_to(work / f)


def read_fort7(path: Path) -> dict:
    """Every point of an AUTO run's fort.7: arrays PT, delta, tau, gamma and the types TY."""
    cols, rows = None, []
    for line in path.read_text().splitlines():
        f = line.split()
        if "PT" in f and "TY" in f:  # "0    PT  TY  LAB    PAR(1)        L2-NORM       MAX U(1) ...": names 2+ spaces apart
            cols = {name: i for i, name in enumerate(re.split(r"\s{2,}", line.strip()))}
        elif cols and len(f) == len(cols) and f[0] != "0":
            rows.append(f)
    def get(name):  # the lp stage has no tau column (tau is fixed there)
        return np.array([float(r[cols[name]]) if name in cols else math.nan for r in rows])

    return {"PT": get("PT").astype(int), "delta": get("PAR(1)"), "tau": get("PAR(2)"), "gamma": get("PAR(6)"),
            "TY": [TY.get(int(math.copysign(abs(int(r[cols["TY"]])) % 10, int(r[cols["TY"]]))), r[cols["TY"]])
                   for r in rows]}


# ----------------------------------------------------------------------------- comparison

def chords(*xs):
    """Cumulative chord length through the points ``xs``, each coordinate scaled by its range.

    gamma counts as a coordinate: near the cusp the fold loops change fast while (delta, tau) hardly moves.
    """
    steps = np.diff(np.vstack([(x - x.min()) / (np.ptp(x) or 1.0) for x in xs]), axis=1)
    return np.r_[0.0, np.cumsum(np.sqrt((steps ** 2).sum(axis=0)))]


def clean(delta, tau, gamma):
    """Drop the points that all but repeat their predecessor (a step under 1e-3 of the median, in :func:`chords`)."""
    step = np.diff(chords(delta, tau, gamma))
    keep = np.r_[True, step > 1e-3 * np.median(step)]
    return delta[keep], tau[keep], gamma[keep]


def pieces(tau) -> list[tuple[int, int]]:
    """Index ranges ``[i, j]`` (inclusive) where tau is monotone; consecutive pieces share their turning point."""
    sign = np.sign(np.diff(tau))
    cuts = [0] + [i + 1 for i in range(len(sign) - 1) if sign[i] != sign[i + 1]] + [len(tau) - 1]
    return list(zip(cuts[:-1], cuts[1:]))


class Curve:
    """A fold curve's interpolating quintic splines in its chord length, and its monotone pieces."""

    def __init__(self, delta, tau, gamma, every: int = 1):
        from scipy.interpolate import PPoly, make_interp_spline

        delta, tau, gamma = clean(np.asarray(delta), np.asarray(tau), np.asarray(gamma))
        self.cut = pieces(tau)
        sel = np.unique(np.r_[np.arange(0, len(tau), every), [j for _, j in self.cut]])  # keep the turns
        self.s = chords(delta, tau, gamma)
        s = self.s[sel]
        # quintic: cubic splines through AUTO's steps were the comparison's largest error (1e-6 in gamma)
        self.d, self.t, self.g = (PPoly.from_spline(make_interp_spline(s, x[sel], k=5)) for x in (delta, tau, gamma))
        self.delta, self.tau, self.gamma = delta, tau, gamma

    def turns(self) -> list[float]:
        """tau at each turn (the spline's extremum next to the turning point)."""
        out = []
        for _, j in self.cut[:-1]:
            lo, hi = self.s[max(j - 2, 0)], self.s[min(j + 2, len(self.s) - 1)]
            roots = [r for r in self.t.derivative().roots(extrapolate=False) if lo <= r <= hi]
            out.append(float(self.t(roots[0])) if roots else float(self.tau[j]))
        return out

    def at(self, k: int, tau: float) -> list[tuple[float, float]]:
        """(delta, gamma) where tau(s) = ``tau`` on piece ``k`` and its neighbours (beside a turn the two sides are near)."""
        n, (i, j) = len(self.s) - 1, self.cut[k]
        lo = self.s[max(i - 3, 0)] if k > 0 else self.s[i]  # a neighbour: its three steps next to the turn
        hi = self.s[min(j + 3, n)] if k + 1 < len(self.cut) else self.s[j]
        return [(float(self.d(r)), float(self.g(r))) for r in self.t.solve(tau, extrapolate=False) if lo <= r <= hi]


def compare(ref: Curve, mine: Curve) -> list[dict]:
    """Per piece of ``mine``: max |delta - ref| and max |gamma/ref - 1| at its points within ref's tau range.

    At each point, of ref's solutions at that tau on the same piece or a neighbour, the nearest in (delta, gamma).
    """
    scale = np.array([np.ptp(ref.delta), np.ptp(ref.gamma)])
    out = []
    for k, (i, j) in enumerate(mine.cut):
        res = {"piece": k, "tau": (float(mine.tau[i]), float(mine.tau[j])), "n": 0, "outside": 0, "dd": 0.0, "dg": 0.0}
        for d, t, g in zip(mine.delta[i:j + 1], mine.tau[i:j + 1], mine.gamma[i:j + 1]):
            hits = ref.at(k, t) if k < len(ref.cut) else []
            if not hits:
                res["outside"] += 1
                continue
            hd, hg = min(hits, key=lambda h: np.hypot(*((np.array(h) - (d, g)) / scale)))
            res["n"] += 1
            res["dd"] = max(res["dd"], abs(d - hd))
            res["dg"] = max(res["dg"], abs(g / hg - 1.0))
        out.append(res)
    return out


def accuracy(curve, down: dict, up: dict) -> None:
    """Print the comparison of atl_ocp's whole curve with AUTO's down + up runs."""
    print("=== accuracy: atl_ocp's whole curve against AUTO's down + up, piece by piece ===")
    ad, at, ag = (np.r_[down[k][::-1], up[k][1:]] for k in ("delta", "tau", "gamma"))
    ref, half = Curve(ad, at, ag), Curve(ad, at, ag, every=2)  # AUTO's whole curve, tau rising first
    ours, ours_half = Curve(curve.delta, curve.tau, curve.gamma), Curve(curve.delta, curve.tau, curve.gamma, every=2)
    print(f"turning tau: atl_ocp {', '.join(f'{x:.9g}' for x in ours.turns())}; "
          f"AUTO {', '.join(f'{x:.9g}' for x in ref.turns())}")
    for label, (x, y, y2) in (("AUTO interpolated at atl_ocp's points", (ours, ref, half)),
                              ("atl_ocp interpolated at AUTO's points", (ref, ours, ours_half))):
        print(f"{label} (in brackets: the spline through every other point, for its own error):")
        for a, b in zip(compare(y, x), compare(y2, x)):
            print(f"  piece {a['piece']} (tau {a['tau'][0]:.6g} -> {a['tau'][1]:.6g}): {a['n']} points, {a['outside']} "
                  f"outside the other's range; max |delta diff| {a['dd']:.2e} [{b['dd']:.2e}], "
                  f"max rel gamma diff {a['dg']:.2e} [{b['dg']:.2e}]")


# ----------------------------------------------------------------------------- main

def fmt(ts: list[float]) -> str:
    return f"best {min(ts):7.2f} s, median {statistics.median(ts):7.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="timed runs per method, alternating (1 to 20; default 3)")
    parser.add_argument("--ntst", type=int, default=30, help="AUTO mesh intervals (4 to 200; default 30)")
    parser.add_argument("--ncol", type=int, default=4, help="AUTO collocation points (2 to 7; default 4)")
    parser.add_argument("--dsmax", type=float, default=200.0,
                        help="AUTO's largest step (0.1 to 1e4; default 200: the span's steps are then set by "
                             "convergence, not by DSMAX)")
    opts = parser.parse_args()
    for name, lo, hi in (("runs", 1, 20), ("ntst", 4, 200), ("ncol", 2, 7), ("dsmax", 0.1, 1e4)):
        if not lo <= getattr(opts, name) <= hi:
            parser.exit(2, f"bench_folds: --{name} must be in [{lo:g}, {hi:g}], got {getattr(opts, name)!r}\n")
    auto_dir, why = bench_auto.find_auto()
    if auto_dir is None:
        print(f"bench_folds: skipped: {why}")
        return
    from atl_ocp.ocp.tolerance import Tolerance
    from atl_ocp.solving.loop.folds import trace_fold_curve

    tol = Tolerance()
    print(f"{os.cpu_count()} cores; load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    P, d0, w0, _ = first_fold(tol)  # builds or loads the functions: the whole upward leg uses all three meshes
    upward(P, d0, w0, tol, whole=True)
    mine = {k: [] for k in ("fold", "span", "up", "whole")}  # atl_ocp's wall times
    theirs = {k: [] for k in STAGES}  # AUTO's
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        prepare(auto_dir, work, opts.ntst, opts.ncol, opts.dsmax, 0.01)
        if read_fort7(work / "up" / "fort.7")["tau"][1] < TAU_START:
            raise SystemExit("bench_folds: AUTO's 'up' run went down in tau (flip the sign of DS)")
        for _ in range(opts.runs):
            t0 = time.perf_counter()
            curve = trace_fold_curve(TAU_START)
            mine["whole"].append(time.perf_counter() - t0)
            for name in STAGES:
                theirs[name].append(bench_auto.time_auto(work / name)[0])
            t0 = time.perf_counter()
            P, d0, w0, n_fold = first_fold(tol)
            t1 = time.perf_counter()
            span_tau, span_end = upward(P, d0, w0, tol)
            t2 = time.perf_counter()
            up_tau, _ = upward(P, d0, w0, tol, whole=True)
            mine["fold"].append(t1 - t0)
            mine["span"].append(t2 - t1)
            mine["up"].append(time.perf_counter() - t2)
        auto = {name: read_fort7(work / name / "fort.7") for name in STAGES}

    steps = {name: int(auto[name]["PT"][-1]) for name in STAGES}
    for combo, parts in (("start+span", ("start", "span")), ("start+up", ("start", "up")),
                         ("lp+start+up+down", ("lp", "start", "up", "down"))):
        theirs[combo] = [sum(x) for x in zip(*(theirs[p] for p in parts))]
        steps[combo] = sum(steps[p] for p in parts)
    print(f"fold curve of the loop from tau = {TAU_START} (the fold of the family in delta from delta = {DELTA_START});"
          f" span: {TAU_START} -> cusp -> {TAU_SPAN_END}; AUTO NTST={opts.ntst}, NCOL={opts.ncol}, "
          f"DSMAX={opts.dsmax:g}; {opts.runs} runs, alternating")
    print()
    print("=== wall times (atl_ocp in process, functions built; AUTO compiled program, fresh process, OMP_NUM_THREADS=1) ===")
    rows = (("first fold", "fold", "lp", n_fold), ("span", "span", "start+span", len(span_tau)),
            ("upward leg", "up", "start+up", len(up_tau)), ("whole curve", "whole", "lp+start+up+down", len(curve)))
    for label, a, b, n in rows:
        r_best = min(mine[a]) / min(theirs[b])
        r_med = statistics.median(mine[a]) / statistics.median(theirs[b])
        print(f"{label:<11} atl_ocp {fmt(mine[a])} ({n:>3} points) | AUTO {b:<16} {fmt(theirs[b])} "
              f"({steps[b]:>3} steps) | atl_ocp / AUTO: best {r_best:.2f}, median {r_med:.2f}")
    print("AUTO stages: " + "; ".join(f"{n} {fmt(theirs[n])}, {steps[n]} steps" for n in STAGES))
    rest = statistics.median(mine["whole"]) - statistics.median(mine["fold"]) - statistics.median(mine["up"])
    print(f"atl_ocp's downward leg ({curve.start} points), by difference of medians (whole - fold - upward leg): "
          f"{rest:.2f} s")
    print()
    print("=== where each ends ===")
    print(f"atl_ocp span: {len(span_tau)} points, last tau {span_tau[-1]:.6g} ({span_end}); upward leg: "
          f"{len(up_tau)} points, last tau {up_tau[-1]:.6g}")
    print(f"atl_ocp whole: {len(curve)} points (start index {curve.start}); tau {curve.tau.min():.6g} .. "
          f"{curve.tau.max():.6g}; turning tau {', '.join(f'{x:.8g}' for x in curve.turning_tau)}; meshes "
          + ", ".join(f"{m}: {c}" for m, c in zip(*np.unique(curve.intervals, return_counts=True))) + f"; {curve.end}")
    step = np.hypot(np.diff(curve.delta), np.diff(curve.tau))
    print(f"atl_ocp whole: {int(np.sum(step < 1e-6))} steps shorter than 1e-6 in (delta, tau) "
          f"(median step {np.median(step):.2e})")
    for name in ("span", "up", "down"):
        a = auto[name]
        print(f"AUTO {name}: {steps[name]} steps, ends {a['TY'][-1]} at delta {a['delta'][-1]:.8g}, "
              f"tau {a['tau'][-1]:.8g}, gamma {a['gamma'][-1]:.6g}")
    last = int(np.argmax(auto["up"]["tau"] > curve.tau.max()))
    print(f"AUTO up: {steps['up'] - last} of its {steps['up']} steps lie beyond atl_ocp's last tau "
          f"({curve.tau.max():.8g})")

    print()
    accuracy(curve, auto["down"], auto["up"])
    print()
    omp = f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']} " if "OMP_NUM_THREADS" in os.environ else ""
    print(f"reproduce: PYTHONPATH=. {omp}" + " ".join(shlex.quote(x) for x in [sys.executable, *sys.argv]))
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
