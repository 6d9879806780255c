"""The main job's curve on this checkout against an earlier commit, alternating in one run.

Usage::

    OMP_NUM_THREADS=1 python scripts/bench_refactor.py [--base 63b5420] [--runs 5] [--points 225]

Checks out ``--base`` (default: the last commit before the path-following
engine) into a temporary git worktree, then times, in fresh processes with the
two alternating, (a) the in-process trace of the ``t/L = 0.03`` curve at
``--points`` overlaps in [0.002, 0.45] after a first trace built everything
(what ``scripts/bench_curve.py`` times for atl_ocp) and (b) the whole command
``atl curve --tau 0.03 --delta-min 0.002 --delta-max 0.45 --points N
--no-progress`` (what ``scripts/bench_auto.py`` times against AUTO-07p), and
prints best and median of each with the ratio new/old, and the largest
difference in gamma between the two. Not a test: it asserts nothing. Needs
git; the worktree is removed at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TRACE = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
from atl_ocp import trace_limit_curve
n = int(sys.argv[2])
trace_limit_curve(0.03, delta_min=0.002, delta_max=0.45, points=n)
t = time.perf_counter()
c = trace_limit_curve(0.03, delta_min=0.002, delta_max=0.45, points=n)
print(json.dumps({"t": time.perf_counter() - t, "gamma": c.gamma.tolist()}))
"""


def trace(tree: Path, points: int) -> tuple[float, list]:
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", TRACE, str(tree), str(points)], capture_output=True, text=True,
                         env=env, check=True, cwd=tempfile.gettempdir())
    d = json.loads(out.stdout.strip().splitlines()[-1])
    return d["t"], d["gamma"]


def command(tree: Path, points: int) -> float:
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(tree), ATL_OCP_FIGURE_PROCESS="1")
    with tempfile.TemporaryDirectory() as work:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "atl_ocp.cli", "curve", "--tau", "0.03", "--delta-min", "0.002",
                        "--delta-max", "0.45", "--points", str(points), "--no-progress"], cwd=work, env=env,
                       check=True, capture_output=True)
        return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="63b5420", help="the earlier commit (default 63b5420)")
    ap.add_argument("--runs", type=int, default=5, help="fresh processes per tree and kind, 1 to 50 (default 5)")
    ap.add_argument("--points", type=int, default=225, help="overlaps on the curve, 2 to 2000 (default 225)")
    args = ap.parse_args()
    if not 1 <= args.runs <= 50 or not 2 <= args.points <= 2000:
        sys.exit("bench_refactor: --runs must be in [1, 50] and --points in [2, 2000]")
    if shutil.which("git") is None:
        print("bench_refactor: git is not installed; skipped")
        return
    print(f"load average {os.getloadavg()[0]:.2f}; base {args.base}; {args.points} points; {args.runs} runs")
    old = Path(tempfile.mkdtemp(prefix="atl_base_"))
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), args.base], check=True,
                   capture_output=True)
    try:
        trees = {"new": ROOT, "old": old}
        for tree in trees.values():  # build the CasADi functions of both once
            trace(tree, 4)
        t = {k: [] for k in trees}
        c = {k: [] for k in trees}
        g = {}
        for _ in range(args.runs):
            for k, tree in trees.items():
                el, g[k] = trace(tree, args.points)
                t[k].append(el)
                c[k].append(command(tree, args.points))
        diff = max(abs(a - b) / max(1.0, abs(b)) for a, b in zip(g["new"], g["old"]))
        for label, d in (("in-process trace", t), ("atl curve command", c)):
            bn, bo = min(d["new"]), min(d["old"])
            mn, mo = statistics.median(d["new"]), statistics.median(d["old"])
            print(f"{label:18s}: new best {bn:.3f} s median {mn:.3f} s; old best {bo:.3f} s median {mo:.3f} s; "
                  f"new/old {bn / bo:.3f} (best), {mn / mo:.3f} (median)")
        print(f"largest relative difference in gamma, new against old: {diff:.2e}")
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True)


if __name__ == "__main__":
    main()
