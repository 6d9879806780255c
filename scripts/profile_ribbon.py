"""Where the 200-point Sadowsky Moebius curve's time goes: CPU milliseconds per point by part.

Usage: OPENBLAS_NUM_THREADS=1 PYTHONPATH=. python scripts/profile_ribbon.py [delta_max] [writhe_points]
(default 0.45 and the default writhe; ``8`` for the 8-vertex polygon). The curve is ribbon_curve(linspace(0.02,
delta_max, 200), n = 1, w/L = 0) after a warm-up that builds or loads its CasADi functions; each part is timed by
the process's CPU clock around its calls (nested parts indented: Newton's factorisations, residuals and LU
solves; the certificate inside the acceptance; the writhe and the fields inside the solution building).
"""

import collections
import sys
import time

import numpy as np

import atl_ocp.problems.ribbon as decl
import atl_ocp.solving.ribbon_sadowsky as sad
from atl_ocp.ocp import newton, transcription
from atl_ocp.solving.ribbon import ribbon_curve, solve_ribbon

delta_max = float(sys.argv[1]) if len(sys.argv) > 1 else 0.45
writhe_points = int(sys.argv[2]) if len(sys.argv) > 2 else None
POINTS = 200
solve_ribbon(0.2, 1, writhe_points=8)
solve_ribbon(0.3, 1, writhe_points=8)
spent, calls = collections.defaultdict(float), collections.Counter()


def timed(owner, name: str, label: str) -> None:
    inner = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t = time.process_time()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[label] += time.process_time() - t
            calls[label] += 1

    setattr(owner, name, wrapper)


for owner, name, label in ((newton.NewtonCorrector, "solve", "Newton"),
                           (newton.NewtonCorrector, "factorise", "  factorisations"),
                           (newton.NewtonCorrector, "residual", "  residuals"),
                           (newton.NewtonCorrector, "_solve", "  LU solves"),
                           (transcription.Transcription, "accept", "acceptance"),
                           (transcription.Transcription, "certify", "  certificate"),
                           (decl, "crossing_transversality", "switch transversality"),
                           (sad, "build_ribbon_solution", "solution building"),
                           (sad, "centreline_writhe", "  writhe"),
                           (sad, "ribbon_fields", "  fields"),
                           (sad, "solve_sadowsky", "cold start")):
    timed(owner, name, label)
t = time.process_time()
ribbon_curve(np.linspace(0.02, delta_max, POINTS), 1, writhe_points=writhe_points)
total = time.process_time() - t
print(f"{POINTS} points to delta = {delta_max:g}, writhe {writhe_points or 'panel quadrature'}: {total * 1e3 / POINTS:.2f} "
      "ms of CPU per point")
for label in spent:
    print(f"  {label:26s} {spent[label] * 1e3 / POINTS:6.2f} ms/point ({calls[label]} calls)")
