"""Stability of the Sadowsky Moebius loops with the flat arc (delta > delta* = 0.2348), by the discrete ribbon.

Usage: PYTHONPATH=. python scripts/flat_arc_stability.py [edges] [delta ...]   (default: 100 edges,
delta 0.24 0.3 0.35 0.4 0.42 0.44)
Per overlap: the collocation loop (solve_ribbon, w/L = 0), then the discrete ribbon started on it with the
switch |t| = |k| smoothed and the window closed in steps (atl_ocp.analysis.ribbon_discrete.minimise_flat_arc):
its energy against the collocation's, whether the last window is empty (then the point is a KKT point of the
unsmoothed discrete ribbon: its stationarity), the smallest eigenvalue of the second variation on each side
of the switch, and the path of the smallest eigenvalue as the window closed.
"""

import sys
import time

from atl_ocp.analysis.ribbon_discrete import minimise_flat_arc
from atl_ocp.solving.ribbon import solve_ribbon

edges = int(sys.argv[1]) if len(sys.argv) > 1 else 100
deltas = [float(x) for x in sys.argv[2:]] or [0.24, 0.3, 0.35, 0.4, 0.42, 0.44]
for delta in deltas:
    t = time.perf_counter()
    sol = solve_ribbon(delta, 1, 0.0, writhe_points=8)
    try:
        d, path = minimise_flat_arc(sol, edges)
    except RuntimeError as exc:
        print(f"delta {delta:g}, {edges} edges: not computed ({str(exc).split(': ', 1)[-1]})")
        continue
    empty = d.switch_gap > 2.0 * d.smoothing
    print(f"delta {delta:g}, {edges} edges: energy {d.energy:.9f} (collocation {sol.energy:.9f}, "
          f"{(d.energy - sol.energy) / sol.energy:+.2e}); window {d.smoothing:g}, nearest joint {d.switch_gap:.2g} "
          f"({'empty' if empty else 'NOT empty'}), unsmoothed stationarity {d.exact_stationarity:.2g}; smallest "
          f"eigenvalue flat side {d.one_sided[0]:.4g}, classical side {d.one_sided[1]:.4g}; as the window closed "
          + ", ".join(f"{e:g}: {v:.4g}" for e, _, v in path) + f" ({time.perf_counter() - t:.1f} s)")
