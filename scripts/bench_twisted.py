"""Time a 200-point Moebius curve (zero thickness) against the planar curve on the same mesh, per point.

Usage: PYTHONPATH=. python scripts/bench_twisted.py [points] [beta]
Prints seconds per point: planar (trace_limit_curve, tau = 0), Moebius with the writhe
(twisted_curve, default 1200/2400 writhe vertices) and the Moebius equilibria alone (the
continuation steps, timed by re-running the curve with the writhe reduced to 8 vertices).
"""

import sys
import time

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.continuation import trace_limit_curve
from atl_ocp.solving.twisted import twisted_curve

points = int(sys.argv[1]) if len(sys.argv) > 1 else 200
beta = float(sys.argv[2]) if len(sys.argv) > 2 else 100.0
mesh = Mesh(16, 5)
deltas = np.linspace(0.02, 0.46, points)

t = time.perf_counter()
trace_limit_curve(0.0, delta_min=0.02, delta_max=0.46, points=points, mesh=mesh)
planar = (time.perf_counter() - t) / points
t = time.perf_counter()
twisted_curve(deltas, half_twists=1, beta=beta, c=1.0, mesh=mesh, writhe_points=8)
bare = (time.perf_counter() - t) / points
t = time.perf_counter()
sols = twisted_curve(deltas, half_twists=1, beta=beta, c=1.0, mesh=mesh)
full = (time.perf_counter() - t) / points
print(f"{points} points, Mesh(16, 5): planar {planar * 1e3:.1f} ms/point, Moebius equilibria {bare * 1e3:.1f} ms/point, "
      f"Moebius with writhe {full * 1e3:.1f} ms/point; max |link - 1/2| = {max(abs(s.link - 0.5) for s in sols):.2e}")
