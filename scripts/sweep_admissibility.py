"""Random sweep of the (delta, tau) domain: what solve_loop returns, and whether it is physical and principal.

Usage: ``python scripts/sweep_admissibility.py [N] [SEED]`` (default 200 states, seed 0). For every state
drawn uniformly (tau in [0, 0.2], delta in (0, (1 - tau)/2)) it prints one line, then a summary: how many
were returned, refused beyond a fold, or not solved; of those returned, how many are on the principal
branch, labelled unverified, physical, and by which condition the others fail. Each returned solution
is re-tested with four times as many samples per region (``samples=801``); a disagreement between the
two tests is counted.
"""

from __future__ import annotations

import collections
import dataclasses
import signal
import sys
import time

import numpy as np

from atl_ocp.analysis.contact import self_contact
from atl_ocp.solving.loop.solve import SolveError, max_overlap, solve_loop


class _Overtime(BaseException):
    pass


def main(n: int = 200, seed: int = 0, limit: float = 120.0) -> None:
    rng = np.random.default_rng(seed)
    counts: collections.Counter = collections.Counter()
    times = []
    disagreements = []

    def alarm(signum, frame):
        raise _Overtime

    signal.signal(signal.SIGALRM, alarm)
    for i in range(n):
        tau = float(rng.uniform(0.0, 0.2))
        delta = float(rng.uniform(1e-3, max_overlap(tau) - 1e-3))
        t0 = time.perf_counter()
        signal.setitimer(signal.ITIMER_REAL, limit)
        try:
            sol = solve_loop(delta, tau)
            c = sol.contact
            fine = self_contact(dataclasses.replace(sol, samples=801))
            kind = "returned"
        except SolveError as exc:
            kind = "refused beyond a fold" if exc.status == "beyond a fold" else "not solved"
            sol = None
        except _Overtime:
            kind = f"over {limit:g} s"
            sol = None
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        dt = time.perf_counter() - t0
        times.append(dt)
        counts[kind] += 1
        line = f"{i:4d} delta={delta:.4f} tau={tau:.4f} {kind:22s} {dt:6.2f}s"
        if sol is not None:
            counts["branch " + sol.branch.split(" ")[0]] += 1
            counts["physical" if c.physical else "unphysical"] += 1
            for cond in sorted({v.condition for v in c.violations}):
                counts["fails " + cond] += 1
            if fine.physical != c.physical:
                disagreements.append((delta, tau))
            line += f" branch={sol.branch.split(' ')[0]:10s} physical={c.physical}"
            if not c.physical:
                line += " (" + ", ".join(sorted({v.condition for v in c.violations})) + ")"
        print(line, flush=True)
    print()
    print(f"{n} states (seed {seed}):")
    for k, v in sorted(counts.items()):
        print(f"  {k:26s} {v}")
    print(f"  201 vs 801 samples disagree: {len(disagreements)} {disagreements[:5]}")
    print(f"  time per state: median {np.median(times):.2f} s, max {np.max(times):.2f} s")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
