"""Print gamma_c(delta) of the zero-thickness Moebius loop (n = 1) for beta in {10, 100, 1000}, with the planar loop.

Usage: PYTHONPATH=. python scripts/twisted_table.py [beta,beta,...]
Each row: delta, planar gamma_paper, then per beta gamma_paper, gamma_energy, writhe, link, solve seconds.
"""

import sys
import time

from atl_ocp.solving.loop.solve import solve_loop
from atl_ocp.solving.twisted import TwistedSolveError, solve_twisted

BETAS = tuple(float(b) for b in sys.argv[1].split(",")) if len(sys.argv) > 1 else (10.0, 100.0, 1000.0)
print("delta  planar_paper | " + " | ".join(f"beta={b:g}: paper energy writhe link s" for b in BETAS))
for delta in (0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.45):
    row = [f"{delta:.2f}", f"{solve_loop(delta, 0.0).gamma('paper'):.6f}"]
    for beta in BETAS:
        t = time.perf_counter()
        try:
            s = solve_twisted(delta, half_twists=1, beta=beta, c=1.0)
            row.append(f"{s.gamma_paper:.6f} {s.gamma_energy:.6f} {s.writhe:.6f} {s.link:.9f} "
                       f"{time.perf_counter() - t:.2f}")
        except TwistedSolveError as e:
            row.append(f"failed ({e.status})")
    print(" | ".join(row), flush=True)
