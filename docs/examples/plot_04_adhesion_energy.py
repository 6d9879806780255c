"""
G_c from a measured overlap and from a racquet
==============================================

A loop of length ``L`` whose smallest holding overlap is ``Delta_min`` sits
on the limiting curve, so :math:`G_c = \\gamma_c(\\Delta_{min}/L, t/L)\\,D/L^2`
(J/m², per unit area) with the bending stiffness per unit width
:math:`D = E t^3 / (12 (1 - \\nu^2))`; with the width ``w``,
``G_c_per_length = G_c w`` (J/m) beside it.
``adhesion_energy`` does this in SI units and propagates the standard errors
of the inputs to first order; ``critical_overlap`` is its inverse. The
racquet test gives :math:`G_c = D (c/W)^2` from the racquet's width ``W``, with the
factor ``c`` solved under the energy release (the paper's fixed 1.25 beside it).
"""

import matplotlib.pyplot as plt
import numpy as np

from atl_ocp.statespace.adhesion import adhesion_energy, critical_overlap, plate_stiffness, racquet_adhesion

strip = dict(length=0.1, thickness=0.0005, width=0.01, youngs_modulus=1e6, poisson_ratio=0.5)
errors = dict(length_std=0.001, thickness_std=2e-5, width_std=2e-4, youngs_modulus_std=5e4,
              min_overlap_std=3e-4)

r = adhesion_energy(min_overlap=0.004, **strip, **errors)
print(f"D = {r.D:.4e} N m, delta = {r.delta:g}, tau = {r.tau:g}, gamma_c = {r.gamma_c:.5f}")
print(f"G_c = {r.G_c:.4e} +- {r.G_c_std:.1e} J/m^2 (first order); G_c w = {r.G_c_per_length:.4e} J/m")
print("share of each input in the error:", {k: f"{v:.1e}" for k, v in r.contributions.items()})

back = critical_overlap(r.G_c, **strip)
print(f"critical_overlap(G_c) = {back:.6e} m (measured 0.004 m)")

D = plate_stiffness(strip["youngs_modulus"], strip["thickness"], strip["poisson_ratio"])
rq = racquet_adhesion(0.01, D, width_std=2e-4, thickness=strip["thickness"])
print(f"racquet W = 1 cm: G_c = {rq.G_c:.4e} +- {rq.G_c_std:.1e} J/m^2 ({rq.criterion}; "
      f"{rq.criterion_other}: {rq.G_c_other:.4e}; fixed 1.25: {rq.G_c_fixed_factor:.4e})")

# %%
# G_c with its first-order error bar for a range of measured overlaps of the
# same strip.
overlaps = np.array([0.002, 0.004, 0.008, 0.015, 0.025])
results = [adhesion_energy(min_overlap=D, **strip, **errors) for D in overlaps]
fig, ax = plt.subplots(figsize=(6, 4))
ax.errorbar(overlaps / strip["length"], [x.G_c for x in results], yerr=[x.G_c_std for x in results],
            fmt="o", capsize=3, label="loop: $G_c$ from the critical overlap")
ax.set_xlabel(r"$\Delta_{min}/L$")
ax.set_ylabel(r"$G_c$ (J/m$^2$)")
ax.legend()
fig.tight_layout()
