"""gamma_c(delta) of the Moebius ribbon loop against width, both criteria, with stability; the rod beside it.

Usage: PYTHONPATH=. python scripts/ribbon_table.py [widths, comma-separated] [edges for stability] [deltas, comma-separated]
Defaults: widths 0,0.02,0.05,0.1,0.2,0.3,0.4,0.5 (Sadowsky past delta* = 0.2348 with its flat arc); stability from the
discrete ribbon on 100 edges.
For each width: the curve in delta (ribbon_curve, continuation in delta) at the overlaps below; where a
curve stops, the failure is printed and the next width is tried. Prints markdown rows.
"""

import sys
import time

from atl_ocp.solving.ribbon import RibbonSolveError, label_stability, ribbon_curve
from atl_ocp.solving.twisted import twisted_curve

widths = [float(x) for x in sys.argv[1].split(",")] if len(sys.argv) > 1 else [0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5]
edges = int(sys.argv[2]) if len(sys.argv) > 2 else 100
deltas = [float(x) for x in sys.argv[3].split(",")] if len(sys.argv) > 3 else [0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.45]

print("| w/L | delta | gamma_paper | gamma_energy | energy | link | min |k| | max |t/k| | max |v| | residual | "
      "smallest eigenvalue (stable) |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for w in widths:
    t0 = time.time()
    ds = deltas if w > 0 else [d for d in deltas if d <= 0.2] + [0.23] + [d for d in deltas if d > 0.23]
    try:
        sols = ribbon_curve(ds, half_twists=1, width=w)
    except RibbonSolveError as exc:
        print(f"| {w:g} | curve failed: {exc} |", flush=True)
        continue
    for s in sols:
        try:
            s = label_stability(s, edges)
            stab = (f"{s.smallest_eigenvalue:.4g} ({'stable' if s.stable else 'UNSTABLE'})" if s.stable is not None
                    and s.smallest_eigenvalue == s.smallest_eigenvalue else s.stability_note)
            if s.stable is False:  # the state found beside it (solving/ribbon_stable.py), or why not
                o = s.stable_state
                stab += ("; stable state not found: " + s.stable_state_note if o is None else
                         f"; beside it: energy {o.energy:.6f}, gamma_paper {o.gamma_paper:.6f}, gamma_energy "
                         f"{o.gamma_energy:.6f}, inflection at s = {', '.join(f'{x:.4f}' for x in o.switches)} (in "
                         f"{'the overlap A' if o.inflection_in == 'A' else 'B'}), residual {o.residual:.1e}, "
                         f"{o.stability_note}")
        except RuntimeError as exc:
            stab = f"not computed ({str(exc)[:60]})"
        print(f"| {w:g} | {s.delta:g} | {s.gamma_paper:.6f} | {s.gamma_energy:.6f} | {s.energy:.6f} | {s.link:.7f} | "
              f"{s.min_k:.3g} | {s.max_t_over_k:.4f} | {s.max_abs_v:.6f} | {s.residual:.1e} | {stab} |", flush=True)
    print(f"<!-- w/L = {w:g}: {time.time() - t0:.0f} s -->", flush=True)

if len(sys.argv) > 3:  # a re-run of some rows: the rod is not re-run
    sys.exit(0)
print("\nrod beside it (Kirchhoff, zero thickness):")
for beta, c in ((100.0, 1.0), (1000.0, 2.0)):
    sols = twisted_curve(deltas, half_twists=1, beta=beta, c=c, writhe_points=200)
    print(f"| rod beta={beta:g}, c={c:g} | " + " | ".join(f"{s.delta:g}: {s.gamma_paper:.4f} / {s.gamma_energy:.4f}"
                                                      for s in sols) + " |", flush=True)
