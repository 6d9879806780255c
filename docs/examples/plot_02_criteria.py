"""
Limiting equilibria under both criteria (Figure 4)
==================================================

Trace the curves of limiting equilibria :math:`G_c L^2/D` against
:math:`\\Delta/L` at a few thicknesses, under the paper's criterion (the jump
of the inner layer's energy density at ``s1``) and under the energy release
rate along the peeling path. Forty points per curve keep this fast; the
figure of the paper uses 200 (``atl curve``).
"""

import matplotlib.pyplot as plt

from atl_ocp import trace_limit_curve
from atl_ocp.plotting.state import draw_state_space

curves = [trace_limit_curve(tau, delta_max=0.45, points=40, criterion=criterion)
          for tau in (0.0, 0.03) for criterion in ("paper", "energy")]
for c in curves:
    print(f"t/L = {c.tau:<5g} {c.criterion:<6}: gamma from {c.gamma[0]:.3f} to {c.gamma[-1]:.3f}"
          f" over delta in [{c.delta[0]:g}, {c.delta[-1]:g}]")

# %%
# At zero thickness the energy criterion is exactly two thirds of the
# paper's; with thickness the paper's value rises and the energy release rate
# falls.
fig, ax = plt.subplots(figsize=(6.4, 4.8))
draw_state_space(ax, curves)
ax.set_title("Limiting equilibria: paper (solid) and energy (dashed) criteria", fontsize=10)
fig.tight_layout()
