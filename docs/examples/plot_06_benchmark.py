"""
Speed and accuracy against scipy's solve_bvp
============================================

A small version of ``scripts/bench_curve.py``, measured while these pages
are built: the ``t/L = 0.03`` curve at 40 points over
:math:`\\Delta/L \\in [0.001, 0.45]` with atl_ocp (Newton continuation on
Mesh(3, 8), the mesh the benchmark tunes to) and with
``scipy.integrate.solve_bvp`` on the same 17-condition BVP (analytic
Jacobians, ``tol = 4e-5``, continued by warm starts with a secant
predictor). The errors are relative errors in :math:`\\gamma` against
atl_ocp on the fine Mesh(36, 6). The full benchmark (200 points, both
methods tuned, fresh processes, best and median of ten runs) is on the
benchmarks page.
"""

import sys
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from atl_ocp import Mesh, solve_loop, trace_limit_curve

try:
    here = Path(__file__).resolve().parent
except NameError:  # sphinx-gallery runs each example in its own directory
    here = Path.cwd()
scripts = here.parents[1] / "scripts"
sys.path.insert(0, str(scripts))
from bench_curve import bvp_curve  # noqa: E402  (the benchmark's solve_bvp continuation)

tau, points, delta_max = 0.03, 40, 0.45
mesh = Mesh(3, 8)

t0 = time.perf_counter()
first = trace_limit_curve(tau, delta_max=delta_max, points=points, mesh=mesh)
t_first = time.perf_counter() - t0  # builds the CasADi functions of this mesh
t0 = time.perf_counter()
curve = trace_limit_curve(tau, delta_max=delta_max, points=points, mesh=mesh)
t_atl = time.perf_counter() - t0

reference = trace_limit_curve(tau, delta_max=delta_max, points=points, mesh=Mesh(36, 6))
start = solve_loop(float(curve.delta[0]), tau, mesh=mesh)
gamma_bvp, t_bvp, info = bvp_curve(curve.delta, tau, start, tol=4e-5)

err_atl = np.max(np.abs(curve.gamma / reference.gamma - 1))
err_bvp = np.max(np.abs(gamma_bvp / reference.gamma - 1))
print(f"atl_ocp, first curve in this process (CasADi build included): {t_first:.3f} s")
print(f"atl_ocp, built: {t_atl:.3f} s, max rel error {err_atl:.1e}")
print(f"solve_bvp: {t_bvp:.3f} s, max rel error {err_bvp:.1e}, nodes {info['nodes']}")
print(f"ratio solve_bvp / atl_ocp: {t_bvp / t_atl:.1f}")

# %%
# Wall time and accuracy of each (both measured just now, on this machine).
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
names = ["atl_ocp\n(first, with build)", "atl_ocp", "solve_bvp"]
ax1.bar(names, [t_first, t_atl, t_bvp], color=["0.6", "tab:blue", "tab:orange"])
ax1.set_ylabel("wall time (s)")
ax1.set_title(f"{points}-point curve, $t/L = {tau}$", fontsize=10)
ax2.bar(names[1:], [err_atl, err_bvp], color=["tab:blue", "tab:orange"])
ax2.set_yscale("log")
ax2.set_ylabel(r"max relative error in $G_c L^2/D$")
fig.tight_layout()
