"""The strip's width read from the grey levels, on atl_ocp.images.render's thin strips (docs/fitting.md).

Prints, for strips 1.5-6 px thick under three blurs, the reader's profile width and the traced
faces' distance over the true width. Usage: PYTHONPATH=. python scripts/thin_widths.py [TAU]
"""

import sys

from atl_ocp.images.reading import extract_centreline
from atl_ocp.images.render import render_loop
from atl_ocp.solving.loop.solve import solve_loop

tau = float(sys.argv[1]) if len(sys.argv) > 1 else 0.002
sol = solve_loop(0.2, tau)
print("t_px blur noise | profile width / t (+- std) | traced / t | blur_px | delta_estimate")
for tpx in [1.5, 2, 3, 4, 6]:
    for blur, noise in [(0.7, 0.01), (1.5, 0.03), (0.0, 0.0)]:
        r = render_loop(sol, px_per_L=tpx / tau, rotation=30, blur=blur, noise=noise, seed=1)
        cl = extract_centreline(r.image)
        print(f"{tpx} {blur} {noise} | {cl.width_px / tpx:.3f} +- {cl.width_std_px / tpx:.3f} | "
              f"{cl.thickness_px / tpx:.2f} | {cl.blur_px:.2f} | {cl.delta_estimate:.4f}")
