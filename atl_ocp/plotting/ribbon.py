"""3-D drawing of the ribbon loop coloured by its bending energy density (as Starostin & van der Heijden draw it)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from atl_ocp.io import atomic_save  # noqa: E402

__all__ = ["plot_ribbons_3d"]


def plot_ribbons_3d(items: list, path: str, draw_width: float = 0.05) -> None:
    """One 3-D panel per ``(title, RibbonSolution)``: the strip along its rulings, coloured by energy per area.

    The energy density per unit area of a developable strip at ruling coordinate ``x`` is
    ``k^2 (1 + eta^2)^2 / (2 (1 + x eta')^2)`` (units K/L^3 over the width); a Sadowsky
    solution (``w/L = 0``) is drawn at ``draw_width``. Colours share one logarithmic scale.
    """
    from atl_ocp.solving.ribbon import ribbon_surface

    fig = plt.figure(figsize=(4.2 * len(items), 4.4))
    surfaces = []
    for title, sol in items:
        f = ribbon_surface(sol)
        w = sol.width if sol.width > 0 else draw_width
        x = np.linspace(-w / 2, w / 2, 7)
        ruling = f["d2"] + f["eta"][:, None] * f["d3"]
        P = f["r"][:, None, :] + x[None, :, None] * ruling[:, None, :]
        dens = (f["k"] ** 2 * (1 + f["eta"] ** 2) ** 2)[:, None] / (2 * (1 + x[None, :] * f["eta_prime"][:, None]) ** 2)
        surfaces.append((title, sol, P, dens))
    allv = np.concatenate([d.ravel() for *_, d in surfaces])
    lo, hi = np.log10(max(np.percentile(allv, 1), 1e-3)), np.log10(np.percentile(allv, 99.5))
    cmap = plt.get_cmap("viridis")
    for i, (title, sol, P, dens) in enumerate(surfaces):
        ax = fig.add_subplot(1, len(items), i + 1, projection="3d")
        c = cmap(np.clip((np.log10(np.maximum(dens, 1e-12)) - lo) / (hi - lo), 0, 1))
        ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], facecolors=c, shade=False,
                        linewidth=0, antialiased=False, rstride=1, cstride=1)
        span = np.ptp(P.reshape(-1, 3), axis=0).max() / 2
        mid = P.reshape(-1, 3).mean(axis=0)
        for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
            setter(m - span, m + span)
        ax.set_title(title, fontsize=9)
        ax.set_axis_off()
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(lo, hi))
    fig.colorbar(sm, ax=fig.axes, shrink=0.6, label="log10 energy per area (K/L^3 units)")
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=120, bbox_inches="tight"))
    finally:
        plt.close(fig)
