"""Figures of the ribbon loop: docs/ribbon_3d.png (3-D, coloured by energy per area) and docs/ribbon_curves.png.

Usage: PYTHONPATH=. python scripts/figure_ribbon.py [delta]
The 3-D figure: the Moebius loop at overlap delta (default 0.2) for w/L = 0 (Sadowsky, drawn at w/L = 0.05),
0.1 and 0.3, and the free Moebius band (no overlap) at w/L = 0.1. The curves: gamma_c(delta), paper criterion,
for w/L = 0, 0.05, 0.1, 0.2 with the planar loop (atl curve --model ribbon draws the same).
"""

import sys

import numpy as np

from atl_ocp.plotting.ribbon import plot_ribbons_3d
from atl_ocp.solving.ribbon import ribbon_curve, solve_ribbon

delta = float(sys.argv[1]) if len(sys.argv) > 1 else 0.2
items = [(f"Sadowsky, delta = {delta:g}", solve_ribbon(delta, 1, 0.0, writhe_points=100)),
         (f"w/L = 0.1, delta = {delta:g}", solve_ribbon(delta, 1, 0.1, writhe_points=100)),
         (f"w/L = 0.3, delta = {delta:g}", solve_ribbon(delta, 1, 0.3, writhe_points=100)),
         ("free band, w/L = 0.1", solve_ribbon(0.0, 1, 0.1, writhe_points=100))]
plot_ribbons_3d(items, "docs/ribbon_3d.png")
for title, s in items:
    print(f"{title}: energy {s.energy:.8f}, max |v| {s.max_abs_v:.6f}, min |k| {s.min_k:.3g}")

from atl_ocp.plotting.twisted import plot_twisted_curves  # noqa: E402
from atl_ocp.solving.continuation import trace_limit_curve  # noqa: E402

deltas = np.linspace(0.02, 0.45, 16)
curves = {("Sadowsky (w/L = 0)" if w == 0 else f"Wunderlich w/L = {w:g}"): ribbon_curve(deltas, 1, w, writhe_points=100)
          for w in (0.0, 0.05, 0.1, 0.2)}
planar = trace_limit_curve(0.0, delta_min=0.02, delta_max=0.45, points=16)
plot_twisted_curves(curves, (planar.delta, planar.gamma), "docs/ribbon_curves.png")
for label, sols in curves.items():
    print(label, " ".join(f"{s.delta:.3f}:{s.gamma_paper:.4f}" for s in sols))
