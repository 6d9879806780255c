"""Time a 200-point ribbon (Sadowsky) Moebius curve against the planar loop's curve, per point, in one run.

Usage: PYTHONPATH=. python scripts/bench_ribbon.py [points] [width] [delta_max]  (default: both 0.23 and 0.45)
Prints milliseconds per point and their ratio: the planar curve (trace_limit_curve, tau = 0, Mesh(16, 5)) and
the ribbon curve (ribbon_curve, n = 1, delta in [0.02, DELTA_MAX], its cold start included), the latter once with
the writhe reduced to a polygon of 8 vertices (the equilibria alone) and once with the default writhe (the panel
quadrature of the collocation centreline), each by the wall clock and by the process's CPU time (on a shared
machine the CPU time is the steadier of the two), and the load average before and after.
The ribbon's CasADi functions are built (or loaded from the disk cache) before the clock starts.
"""

import os
import sys
import time

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.continuation import trace_limit_curve
from atl_ocp.solving.ribbon import ribbon_curve, solve_ribbon

points = int(sys.argv[1]) if len(sys.argv) > 1 else 200
width = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
mesh = Mesh(16, 5)
# the last overlaps measured: 0.23 (short of delta* = 0.2348, one switch) and 0.45 (past it the Sadowsky loop has
# its flat arc, on a declaration of twice the unknowns), or the one given
DELTA_MAXES = [float(sys.argv[3])] if len(sys.argv) > 3 else [0.23, 0.45]
solve_ribbon(0.2, 1, width, writhe_points=8)  # builds (or loads) the compiled functions
solve_ribbon(0.3, 1, width, writhe_points=8)  # and those of the flat arc (w/L = 0)
trace_limit_curve(0.0, delta_min=0.02, delta_max=0.45, points=10, mesh=mesh)


def timed(run) -> tuple[float, float, object]:
    """``(wall, cpu, result)`` per point of ``run()``."""
    t, c = time.perf_counter(), time.process_time()
    out = run()
    return (time.perf_counter() - t) / points, (time.process_time() - c) / points, out


for dmax in DELTA_MAXES:
    load = os.getloadavg()[0]
    deltas = np.linspace(0.02, dmax, points)
    planar, planar_cpu, _ = timed(lambda: trace_limit_curve(0.0, delta_min=0.02, delta_max=dmax, points=points,
                                                             mesh=mesh))
    bare, bare_cpu, _ = timed(lambda: ribbon_curve(deltas, half_twists=1, width=width, writhe_points=8))
    full, full_cpu, sols = timed(lambda: ribbon_curve(deltas, half_twists=1, width=width))
    print(f"{points} points, w/L = {width:g}, delta 0.02 to {dmax:g}, load average {load:.2f} to "
          f"{os.getloadavg()[0]:.2f}:\n"
          f"  wall: planar {planar * 1e3:.2f} ms/point; ribbon equilibria {bare * 1e3:.2f} (ratio {bare / planar:.1f}); "
          f"with writhe {full * 1e3:.2f} (ratio {full / planar:.1f})\n"
          f"  CPU:  planar {planar_cpu * 1e3:.2f} ms/point; ribbon equilibria {bare_cpu * 1e3:.2f} "
          f"(ratio {bare_cpu / planar_cpu:.1f}); with writhe {full_cpu * 1e3:.2f} (ratio {full_cpu / planar_cpu:.1f})\n"
          f"  max |link - 1/2| = {max(abs(s.link - 0.5) for s in sols):.2e}; gamma_paper {sols[0].gamma_paper:.6g} to "
          f"{sols[-1].gamma_paper:.6g}; {sum(1 for s in sols if s.flat_arc)} points with the flat arc")
