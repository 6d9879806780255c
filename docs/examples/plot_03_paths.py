"""
Opening paths and their outcome (Figure 5)
==========================================

A loop imposed at :math:`(\\Delta_0/L_0, G_c L_0^2/D)` below the limiting
curve peels from the outer tip of its overlap. After an overhang ``x`` it sits
at :math:`((\\delta_0 - x)/(1 - x), \\gamma_0 (1 - x)^2)`, a path of the
family :math:`\\gamma (1 - \\delta)^2 = \\mathrm{const}`. ``classify`` follows
the path to where it meets the limiting curve (an overhang) or to
:math:`\\delta = 0` (the loop unravels).

The first ``classify`` that needs the tabulated :math:`\\gamma_c(\\delta, t/L)`
builds it (a few seconds, said on stderr) and caches it on disk.
"""

import matplotlib.pyplot as plt
import numpy as np

from atl_ocp import trace_limit_curve
from atl_ocp.statespace.paths import bounding_curve, classify, opening_path, scaling_relation

imposed = [(0.1, 20.0), (0.2, 22.0), (0.3, 40.0), (0.35, 80.0)]
outcomes = [classify(d0, g0, 0.0) for d0, g0 in imposed]
for (d0, g0), o in zip(imposed, outcomes):
    final = "" if o.kind == "unravel" else f" at delta = {o.delta:.4f}, gamma = {o.gamma:.3f}"
    print(f"imposed ({d0}, {g0}): {o.kind}{final}")

# %%
# The limiting curve at zero thickness, the paths, the bounding path (states
# above it settle with an overhang, below it they unravel) and the scaling
# relation :math:`2\pi^2/(1-\delta)^2`.
curve = trace_limit_curve(0.0, delta_max=0.45, points=60)
fig, ax = plt.subplots(figsize=(6.4, 4.8))
ax.plot(curve.delta, curve.gamma, color="tab:blue", label="limiting equilibria, $t/L = 0$")
d = np.linspace(0.0, 0.45, 200)
ax.plot(d, bounding_curve(d, 0.0), "k:", label="bounding path")
ax.plot(d, scaling_relation(d), "m--", lw=1, label=r"scaling $2\pi^2/(1-\Delta/L)^2$")
labelled = set()


def once(text):
    """The legend label the first time, then None (one entry per kind of marker)."""
    if text in labelled:
        return None
    labelled.add(text)
    return text


for (d0, g0), o in zip(imposed, outcomes):
    p = opening_path(d0, g0, 0.0)
    if o.kind == "overhang":
        keep = p.x <= o.overhang
        ax.plot(p.delta[keep], p.gamma[keep], "k-", lw=0.8, label=once("path to an overhang"))
        ax.plot(o.delta, o.gamma, "s", mfc="none", mec="purple", label=once("final state"))
    elif o.kind == "unravel":
        ax.plot(p.delta, p.gamma, "k--", lw=0.8, label=once("path to unravelling"))
    ax.plot(d0, g0, "D", color="orange", label=once(f"imposed state ({o.kind})" if o.kind == "equilibrium"
                                                     else "imposed state"))
ax.set_yscale("log")
ax.set_xlim(0, 0.5)
ax.set_xlabel(r"$\Delta/L$")
ax.set_ylabel(r"$G_c L^2/D$")
ax.legend(fontsize=8, loc="upper left")
fig.tight_layout()
