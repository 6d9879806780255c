"""The 3-D figure of the ribbon loop, docs/ribbon_3d.png, coloured by the bending energy per area.

Usage: PYTHONPATH=. python scripts/figure_ribbon.py [delta]
The Moebius loop at overlap delta (default 0.2) for w/L = 0 (Sadowsky, drawn at w/L = 0.05), 0.1 and 0.3,
and the free Moebius band (no overlap) at w/L = 0.1. Each loop is labelled by the discrete ribbon (100 edges);
an unstable one is replaced by the stable state found beside it (at w/L = 0.3, delta = 0.2 the flip-symmetric
loop is unstable and the asymmetric one is drawn). The curves against width are drawn by
``atl curve --half-twists 1 --model ribbon --width 0 0.05 0.1 --plot docs/ribbon_curves.png``.
"""

import sys

from atl_ocp.plotting.ribbon import plot_ribbons_3d
from atl_ocp.solving.ribbon import solve_ribbon

delta = float(sys.argv[1]) if len(sys.argv) > 1 else 0.2


def stable(title, sol):
    if sol.stable is False and sol.stable_state is not None:
        print(f"{title}: {sol.stability_note}; drawn: the stable state beside it")
        return f"{title} (stable state)", sol.stable_state
    return title, sol


items = [stable(f"Sadowsky, delta = {delta:g}", solve_ribbon(delta, 1, 0.0, stability=100)),
         stable(f"w/L = 0.1, delta = {delta:g}", solve_ribbon(delta, 1, 0.1, stability=100)),
         stable(f"w/L = 0.3, delta = {delta:g}", solve_ribbon(delta, 1, 0.3, stability=100)),
         ("free band, w/L = 0.1", solve_ribbon(0.0, 1, 0.1))]
plot_ribbons_3d(items, "docs/ribbon_3d.png")
for title, s in items:
    print(f"{title}: energy {s.energy:.8f}, residual {s.residual:.1e}, max |v| {s.max_abs_v:.6f}, min |k| "
          f"{s.min_k:.3g}, inflection at s = {', '.join(f'{x:.4f}' for x in s.switches)}, {s.stability_note or ''}")

