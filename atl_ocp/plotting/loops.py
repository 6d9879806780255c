"""Figures (matplotlib). The computational core never imports this module."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from atl_ocp.io import atomic_save  # noqa: E402
from atl_ocp.solving.loop.solve import LoopSolution, RegionFields  # noqa: E402
from atl_ocp.plotting.labels import DELTA, GAMMA, TAU, legend_outside  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = ["draw_loop", "plot_loops", "REGION_COLOURS"]

#: Colours of regions A, B and C.
REGION_COLOURS = {"A": "tab:blue", "B": "tab:orange", "C": "tab:green"}


def _band(ax, f: RegionFields, tau: float, colour: str, label: str) -> None:
    """Draw a region as a strip of thickness tau around its centreline."""
    if tau <= 0:  # zero thickness: A and C coincide; C is drawn thinner, above A, so A shows on both sides
        ax.plot(f.x, f.y, color=colour, lw=1.5 if label.startswith("C") else 4, label=label,
                zorder=3 if label.startswith("C") else 2)
        return
    # d1 = (cos th, -sin th); faces at r +- (tau/2) d1
    c, s = np.cos(f.theta), -np.sin(f.theta)
    xi, yi = f.x + 0.5 * tau * c, f.y + 0.5 * tau * s
    xo, yo = f.x - 0.5 * tau * c, f.y - 0.5 * tau * s
    ax.fill(np.r_[xi, xo[::-1]], np.r_[yi, yo[::-1]], color=colour, alpha=0.55, lw=0, label=label)
    ax.plot(f.x, f.y, color="k", lw=0.6)


def draw_loop(ax: Axes, sol: LoopSolution, *, legend: bool = True, title: str | None = None) -> None:
    """Draw one loop: regions A, B and C in distinct colours, thickness to scale.

    A shape flagged non-physical by its ``contact`` test is marked in red.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    sol : LoopSolution
        The loop.
    legend : bool, optional
        Add a legend of the regions and markers, outside the axes (right).
    title : str, optional
        Axes title; default delta, tau, s1, s2 and gamma of the loop.
    """
    _band(ax, sol.A, sol.tau, REGION_COLOURS["A"], "A (inner layer)")
    _band(ax, sol.B, sol.tau, REGION_COLOURS["B"], "B (single layer)")
    _band(ax, sol.C, sol.tau, REGION_COLOURS["C"], "C (outer layer)")
    ax.plot([sol.A.x[-1]], [sol.A.y[-1]], "ko", ms=3, zorder=4, label="$s_1$ (end of A)")
    ax.plot([sol.B.x[-1]], [sol.B.y[-1]], "ks", ms=3, zorder=4, label="$s_2$ (end of B)")
    ax.set_aspect("equal")
    ax.set_xlabel("$x/L$")
    ax.set_ylabel("$y/L$")
    branch = getattr(sol, "branch", "")
    note = f"\nbranch: {branch[:60]}" if branch and branch != "principal" else ""
    ax.set_title(title or (f"{DELTA} = {sol.delta:g}, {TAU} = {sol.tau:g}\n"
                           f"$s_1$ = {sol.s1:.4f}, $s_2$ = {sol.s2:.4f}, {GAMMA} = {sol.gamma_paper:.3f}{note}"),
                 fontsize=9)
    if legend:
        legend_outside(ax, fontsize=7)
    _flag_contact(ax, sol)


def _flag_contact(ax, sol: LoopSolution) -> None:
    """Mark a shape whose single layer touches the overlap or itself as non-physical."""
    contact = getattr(sol, "contact", None)
    if contact is not None and not contact.physical:
        ax.text(0.5, 0.02, "NON-PHYSICAL: " + contact.reason, transform=ax.transAxes, ha="center", va="bottom",
                fontsize=7, color="red", wrap=True)


def plot_loops(solutions: Sequence[LoopSolution], path: str, *, ncols: int = 3) -> None:
    """Write a grid of loop drawings to ``path`` (atomically).

    Parameters
    ----------
    solutions : sequence of LoopSolution
        Loops to draw, one panel each; one legend for all, below the panels.
    path : str
        Output file (PNG or any format matplotlib writes).
    ncols : int, optional
        Largest number of panels per row.
    """
    n = len(solutions)
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.8 * nrows), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i < n:
            draw_loop(ax, solutions[i], legend=False)
        else:
            ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=130))
    finally:
        plt.close(fig)
