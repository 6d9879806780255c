"""The 3-D figure of the ribbon loop, docs/ribbon_3d.png, coloured by the bending energy per area.

Usage: PYTHONPATH=. python scripts/figure_ribbon.py [delta]
The Moebius loop at overlap delta (default 0.2) for w/L = 0 (Sadowsky, drawn at w/L = 0.05), 0.1 and 0.3,
and the free Moebius band (no overlap) at w/L = 0.1. The curves against width are drawn by
``atl curve --half-twists 1 --model ribbon --width 0 0.05 0.1 --plot docs/ribbon_curves.png``.
"""

import sys

from atl_ocp.plotting.ribbon import plot_ribbons_3d
from atl_ocp.solving.ribbon import solve_ribbon

delta = float(sys.argv[1]) if len(sys.argv) > 1 else 0.2
items = [(f"Sadowsky, delta = {delta:g}", solve_ribbon(delta, 1, 0.0, writhe_points=100)),
         (f"w/L = 0.1, delta = {delta:g}", solve_ribbon(delta, 1, 0.1, writhe_points=100)),
         (f"w/L = 0.3, delta = {delta:g}", solve_ribbon(delta, 1, 0.3, writhe_points=100)),
         ("free band, w/L = 0.1", solve_ribbon(0.0, 1, 0.1, writhe_points=100))]
plot_ribbons_3d(items, "docs/ribbon_3d.png")
for title, s in items:
    print(f"{title}: energy {s.energy:.8f}, max |v| {s.max_abs_v:.6f}, min |k| {s.min_k:.3g}")

