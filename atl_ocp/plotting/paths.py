"""State-space figure like the paper's Fig. 5: imposed states, opening paths, final states.

The computational core never imports this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from atl_ocp.statespace.gamma_table import GammaTable  # noqa: E402
from atl_ocp.io import atomic_save  # noqa: E402
from atl_ocp.statespace.paths import bounding_curve, opening_path, scaling_relation  # noqa: E402
from atl_ocp.plotting.labels import DELTA, GAMMA, Once, legend_outside, log_axis, tau_label  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from atl_ocp.cli.paths import Experiment
    from atl_ocp.statespace.paths import Outcome

__all__ = ["plot_paths", "draw_paths", "draw_state_space"]


def draw_state_space(ax: Axes, table: GammaTable, taus: Sequence[float] = (0.0,)) -> None:
    """Limiting curves gamma_c(delta, tau) for ``taus``, the tau = 0 bounding curve and the scaling relation.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    table : GammaTable
        Tabulated gamma_c(delta, tau) (its criterion labels the curves).
    taus : sequence of float, optional
        Thicknesses of the limiting curves drawn.
    """
    styles = ["--", "-", "-.", ":"]
    for i, tau in enumerate(taus):
        top = table.delta_limit(float(tau))
        d = np.linspace(1e-3, top, 400)
        ax.plot(d, table.gamma(d, float(tau)), color="tab:blue", ls=styles[i % len(styles)], lw=1.4,
                label=f"limiting equilibria, {tau_label(tau)} ({table.criterion})")
    d = np.linspace(0.0, 0.49, 200)
    ax.plot(d, bounding_curve(d, 0.0, table.criterion, table=table), "k:", lw=1.2,
            label=rf"bounding path $\gamma_c(0)/(1-\Delta/L)^2$, $\gamma_c(0)$ = {table.gamma_zero(0.0):.4f}")
    ax.plot(d, scaling_relation(d), color="m", ls="--", lw=1.0, label=r"scaling $2\pi^2/(1-\Delta/L)^2$")


def draw_paths(ax: Axes, experiments: Sequence[Experiment], outcomes: Sequence[Outcome | str],
               table: GammaTable) -> None:
    """Draw the figure of ``atl paths`` on ``ax``; its legend goes outside the axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    experiments : sequence of :class:`~atl_ocp.cli.paths.Experiment`
        Imposed states and observed outcomes.
    outcomes : sequence of :class:`~atl_ocp.statespace.paths.Outcome` or str
        Predictions (a string: undecided, with the reason), one per experiment.
    table : GammaTable
        Tabulated gamma_c(delta, tau) for the limiting curves.
    """
    tau_max = max([e.tau0 for e in experiments] + [0.0])
    taus = (0.0,) if tau_max == 0 else (0.0, float(min(tau_max, table.taus[-1])))
    draw_state_space(ax, table, taus)
    once = Once()
    for e, o in zip(experiments, outcomes):
        p = opening_path(e.delta0, e.gamma0, e.tau0, samples=300)
        if isinstance(o, str):
            keep = p.tau <= 0.2
            ax.plot(p.delta[keep], p.gamma[keep], color="0.6", lw=0.8, label=once("path, outcome undecided"))
        elif o.kind == "overhang":
            keep = p.x <= o.overhang
            ax.plot(np.r_[p.delta[keep], o.delta], np.r_[p.gamma[keep], o.gamma], "k-", lw=0.9,
                    label=once("predicted path to an overhang"))
            ax.plot(o.delta, o.gamma, "s", mfc="none", mec="purple", ms=7, label=once("predicted final state"))
        elif o.kind == "unravel":
            keep = p.tau <= 0.2
            ax.plot(p.delta[keep], p.gamma[keep], color="k", lw=0.6, ls="--", label=once("predicted path: unravels"))
        ax.plot(e.delta0, e.gamma0, "D", color="orange", ms=5, label=once("imposed state"))
        if e.outcome == "overhang":
            ax.plot(e.delta_obs, e.gamma_obs, "s", color="purple", ms=5, label=once("observed final (overhang)"))
        elif e.outcome == "equilibrium":
            ax.plot(e.delta0, e.gamma0, "o", mfc="none", mec="green", ms=9, label=once("observed: equilibrium"))
        else:
            ax.plot(e.delta0, e.gamma0, "^", mfc="none", mec="red", ms=9, label=once("observed: unravel"))
    log_axis(ax, "y")
    ax.set_xlim(0, 0.5)
    ax.set_xlabel(DELTA)
    ax.set_ylabel(GAMMA)
    legend_outside(ax, fontsize=7)
    ax.set_title(r"Opening paths $((\delta_0 - x)/(1 - x),\ \gamma_0 (1 - x)^2)$", fontsize=9)


def plot_paths(
    experiments: Sequence[Experiment], outcomes: Sequence[Outcome | str], table: GammaTable, path: str
) -> None:
    """Write the figure of ``atl paths`` to ``path`` (atomically).

    Parameters
    ----------
    experiments, outcomes, table
        As for :func:`draw_paths`.
    path : str
        Output file (PNG or any format matplotlib writes).
    """
    fig, ax = plt.subplots(figsize=(10.0, 5.5))
    draw_paths(ax, experiments, outcomes, table)
    fig.tight_layout()
    try:
        atomic_save(path, lambda q: fig.savefig(q, dpi=130, bbox_inches="tight"))
    finally:
        plt.close(fig)
