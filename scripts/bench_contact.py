"""Benchmark: the body test (atl_ocp.analysis.contact.self_contact) on the loops ``atl curve`` tests.

Usage: python scripts/bench_contact.py [--tau 0.03] [--repeats 7] [--split]

Traces ``trace_limit_curve(tau, delta_min=0.002, delta_max=0.45, points=225)`` (its requested
delta_max is cut to the family's cap) and keeps every 9th loop (25 loops, as ``atl curve`` tests),
then times ``self_contact`` on each loop, best of ``repeats`` runs, and prints the milliseconds per
loop (mean over the loops of each loop's best) and the strip's size. With ``--split`` it also times
the polyline queries the test makes (basin ends, block bounds, nearest distance outside, crossings)
with a profiler-free wrapper. Not a test: it asserts nothing; the load average is printed first.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from atl_ocp.analysis import contact, polyline  # noqa: E402
from atl_ocp.analysis.contact import _strip, self_contact  # noqa: E402
from atl_ocp.solving.loop.continuation import trace_limit_curve  # noqa: E402


def loops(tau: float):
    sols = []
    delta_max = min(0.45, (1 - tau) / 2 - 0.01)
    trace_limit_curve(tau, delta_min=0.002, delta_max=delta_max, points=225,
                      callback=lambda i, s: sols.append(s) if i % 9 == 0 else None)
    return sols


def best_ms(f, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


def split(sols, repeats: int) -> dict:
    """Time spent per query kind (ms per loop, from the best-of-repeats run of each loop)."""
    spent = defaultdict(float)
    names = [("Segments", "basin_ends"), ("Segments", "block_bounds"), ("Segments", "nearest_outside")]
    originals = {}
    acc = defaultdict(float)

    def wrap(name, f):
        def g(*a, **k):
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                acc[name] += time.perf_counter() - t0
        return g

    for cls, name in names:
        f = getattr(polyline.Segments, name, None)
        if f is not None:
            originals[name] = f
            setattr(polyline.Segments, name, wrap(name, f))
    fc = contact.first_crossing
    contact.first_crossing = wrap("first_crossing", fc)
    try:
        for sol in sols:
            best = None
            for _ in range(repeats):
                acc.clear()
                t0 = time.perf_counter()
                self_contact(sol)
                total = time.perf_counter() - t0
                if best is None or total < best[0]:
                    best = (total, dict(acc))
            for k, v in best[1].items():
                spent[k] += 1e3 * v / len(sols)
    finally:
        for name, f in originals.items():
            setattr(polyline.Segments, name, f)
        contact.first_crossing = fc
    return dict(spent)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tau", type=float, default=0.03)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--split", action="store_true")
    args = ap.parse_args()
    print(f"load average: {os.getloadavg()}")
    sols = loops(args.tau)
    n = len(_strip(sols[0], 0.0)[0])
    for sol in sols:  # warm up
        self_contact(sol)
    per = [best_ms(lambda: self_contact(sol), args.repeats) for sol in sols]
    print(f"tau={args.tau:g}: {len(sols)} loops, {n} strip points; self_contact "
          f"{sum(per) / len(per):.2f} ms per loop (best of {args.repeats}; min {min(per):.2f}, max {max(per):.2f}), "
          f"{sum(per):.0f} ms for all")
    if args.split:
        for k, v in sorted(split(sols, args.repeats).items(), key=lambda kv: -kv[1]):
            print(f"  {k:16s} {v:6.2f} ms per loop")


if __name__ == "__main__":
    main()
