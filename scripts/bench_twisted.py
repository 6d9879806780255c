"""Time a 200-point Moebius curve (zero thickness) against the planar curve on the same mesh, per point.

Usage: PYTHONPATH=. python scripts/bench_twisted.py [points] [beta]
Prints milliseconds per point: planar (trace_limit_curve, tau = 0) and Moebius (twisted_curve), the
writhe's own time per loop (the calls of atl_ocp.physics.rod.writhe_gauss timed as they happen: best and
median), the largest |link - 1/2| along the curve (the collocation curve's own closure error and the
quadrature's together), and the quadrature's error alone: the default rule against order 16 on panels
halved once, on every 10th loop of the curve, on the curve each loop carries.
"""

import os
import sys
import time

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.physics import rod
from atl_ocp.solving.loop.continuation import trace_limit_curve
from atl_ocp.solving.twisted import twisted_curve

print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
points = int(sys.argv[1]) if len(sys.argv) > 1 else 200
beta = float(sys.argv[2]) if len(sys.argv) > 2 else 100.0
mesh = Mesh(16, 5)
deltas = np.linspace(0.02, 0.46, points)

spent = []
cpu = []  # CPU time of the calling thread: less affected than the wall time by other processes
quadrature = rod.writhe_gauss


def timed(*args, **kwargs):
    t0, c0 = time.perf_counter(), time.thread_time()
    value = quadrature(*args, **kwargs)
    spent.append(time.perf_counter() - t0)
    cpu.append(time.thread_time() - c0)
    return value


rod.writhe_gauss = timed  # noqa: E305
t = time.perf_counter()
trace_limit_curve(0.0, delta_min=0.02, delta_max=0.46, points=points, mesh=mesh)
planar = (time.perf_counter() - t) / points
t = time.perf_counter()
sols = twisted_curve(deltas, half_twists=1, beta=beta, c=1.0, mesh=mesh)
full = (time.perf_counter() - t) / points
print(f"{points} points, Mesh(16, 5): planar {planar * 1e3:.1f} ms/point, Moebius {full * 1e3:.1f} ms/point, "
      f"of which the writhe {np.min(spent) * 1e3:.2f} ms best, {np.median(spent) * 1e3:.2f} ms median per loop "
      f"({len(spent)} loops; CPU {np.min(cpu) * 1e3:.2f} ms best, {np.median(cpu) * 1e3:.2f} ms median); max |link - 1/2| = {max(abs(s.link - 0.5) for s in sols):.2e}")

from atl_ocp.solving.twisted_thin import _centreline  # noqa: E402

rod.writhe_gauss = quadrature
errors = []
for sol in sols[::10]:
    curve, edges = _centreline(sol.transcription(), sol.w, sol.s1, sol.s2)
    fine = np.sort(np.r_[edges, 0.5 * (edges[1:] + edges[:-1])])
    errors.append(abs(quadrature(curve, edges) - quadrature(curve, fine, order=16, near_order=16)))
print(f"the writhe's quadrature error (default rule against order 16 on halved panels, {len(errors)} loops): "
      f"max {max(errors):.2e}")
