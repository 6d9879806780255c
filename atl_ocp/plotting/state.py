"""The state-space figure (paper's Figure 4). Matplotlib is imported only here.

Curves of limiting equilibria ``gamma(delta)`` for any set of thicknesses and
criteria on a log-linear plot (``gamma`` logarithmic), the scaling model
``2 pi^2/(1 - delta)^2`` and, optionally, experimental points: loops that
stayed in equilibrium (green circles), unravelled (red triangles) or settled
with an overhang (purple squares).
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Sequence

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from atl_ocp.io import atomic_save
from atl_ocp.plotting.views import CurveView, FoldCurveView
from atl_ocp.physics.loop import scaling_gamma
from atl_ocp.plotting.labels import DELTA, GAMMA, TAU, legend_outside, log_axis, tau_label

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from atl_ocp.solving.loop.continuation import LimitCurve
    from atl_ocp.statespace.experiments import Experiments

__all__ = ["draw_state_space", "plot_state_space", "OUTCOME_STYLE", "CurveView", "FoldCurveView", "DATA_MODULES"]

#: Modules of the objects these figures draw (imported ahead by :mod:`atl_ocp.plotting.worker`, which unpickles
#: them): the experiments; curves go as :class:`~atl_ocp.plotting.views.CurveView` and :class:`~atl_ocp.plotting.views.FoldCurveView`.
DATA_MODULES = ("atl_ocp.statespace.experiments",)


#: Marker style of each experimental outcome (as in the paper).
OUTCOME_STYLE: dict[str, dict] = {
    "equilibrium": {"marker": "o", "color": "tab:green", "label": "equilibrium"},
    "unravel": {"marker": "^", "color": "tab:red", "label": "unravels"},
    "overhang": {"marker": "s", "color": "tab:purple", "label": "equilibrium with overhang"},
}


def draw_state_space(ax: Axes, curves: Sequence[LimitCurve], *, experiments: Experiments | None = None,
                     scaling: bool = True) -> None:
    """Draw the state space on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on (its y axis is made logarithmic).
    curves : sequence of LimitCurve
        Curves of limiting equilibria (any thicknesses and criteria).
    experiments : Experiments, optional
        Experimental points.
    scaling : bool, optional
        Draw the scaling model ``2 pi^2/(1 - delta)^2``.
    """
    styles = {"paper": "-", "energy": "--"}
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, c in enumerate(curves):
        colour = colours[k % len(colours)]
        ax.plot(c.delta, c.gamma, styles.get(c.criterion, "-"), color=colour, lw=1.6,
                label=f"{tau_label(c.tau)} ({c.criterion})")
        finite = c.fold & np.isfinite(c.gamma)
        if finite.any():
            ax.plot(c.delta[finite], c.gamma[finite], "x", color=colour, ms=8, mew=2,
                    label=f"fold, {tau_label(c.tau)}")
        for d in c.delta[c.fold & ~np.isfinite(c.gamma)]:
            # the energy criterion diverges at a fold (its value there is NaN): mark where
            ax.axvline(d, color=colour, ls=":", lw=1.2, label=f"fold, {tau_label(c.tau)} ({c.criterion} diverges)")
    if scaling:
        hi = max([0.5] + [float(np.max(c.delta)) for c in curves])
        d = np.linspace(0.0, min(hi, 0.5), 300)
        ax.plot(d, scaling_gamma(d), ":", color="tab:pink", lw=1.6, label=r"scaling $2\pi^2/(1-\Delta/L)^2$")
    if experiments is not None and len(experiments):
        for outcome, style in OUTCOME_STYLE.items():
            m = experiments.mask(outcome)
            if m.any():
                ax.scatter(experiments.delta[m], experiments.gamma[m], s=22, marker=style["marker"],
                           facecolors="none", edgecolors=style["color"], label=style["label"])
    log_axis(ax, "y")
    ax.set_xlim(left=0.0)
    ax.set_xlabel(DELTA)
    ax.set_ylabel(GAMMA)
    ax.grid(True, which="both", alpha=0.25)
    legend_outside(ax, fontsize=8)


def plot_state_space(curves: Sequence[LimitCurve], path: str | os.PathLike, *,
                     experiments: Experiments | None = None, scaling: bool = True,
                     title: str | None = None, fold_curve=None) -> None:
    """Write the state-space figure to ``path`` (atomically).

    Parameters
    ----------
    curves : sequence of LimitCurve or CurveView
        Curves of limiting equilibria (any thicknesses and criteria).
    path : str or path-like
        Output file (PNG or any format matplotlib writes).
    experiments : Experiments, optional
        Experimental points.
    scaling : bool, optional
        Draw the scaling model ``2 pi^2/(1 - delta)^2``.
    title : str, optional
        Figure title; a default one otherwise.
    fold_curve : LoopFoldCurve or FoldCurveView, optional
        The fold curve (:func:`atl_ocp.solving.loop.folds.trace_fold_curve`):
        its fold points drawn in the state space, and a second panel of the
        fold curve in the (delta, tau) plane.
    """
    # a Figure of its own (not pyplot's): no global state, and no import of pyplot (about 0.1 s)
    if fold_curve is None:
        fig = Figure(figsize=(8.6, 4.8))
        ax = fig.subplots()
    else:
        fig = Figure(figsize=(14.5, 4.8))
        ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1]})
    FigureCanvasAgg(fig)
    draw_state_space(ax, curves, experiments=experiments, scaling=scaling)
    if fold_curve is not None:
        fc = fold_curve
        ax.plot(fc.delta, fc.gamma, "k--", lw=1.0,
                label=rf"fold points, $t/L$ = {fc.tau.min():.3g} to {fc.tau.max():.3g}")
        legend_outside(ax, fontsize=8)
        ax2.plot(fc.delta, fc.tau, "k-", lw=1.2, label="fold curve")
        for t in fc.turning_tau:
            i = int(abs(fc.tau - t).argmin())
            ax2.plot(fc.delta[i], fc.tau[i], "ro", ms=5, label=rf"cusp at $t/L$ = {t:.4g}")
        dd = sorted(fc.delta)
        ax2.plot(dd, [1 - 2 * d for d in dd], ":", color="grey", label=r"cap $\Delta/L = (1 - t/L)/2$")
        ax2.set_xlabel(DELTA)
        ax2.set_ylabel(TAU)
        ax2.set_title("Fold curve: the family turns back in the overlap", fontsize=10)
        ax2.grid(True, alpha=0.25)
        ax2.legend(fontsize=8)
    ax.set_title(title or "State space of the adhesive tape loop: limiting equilibria", fontsize=10)
    if fold_curve is not None:  # two panels: space them; one panel: the tight box alone (one layout pass less)
        fig.tight_layout()
    atomic_save(path, lambda p: _save_tight(fig, p, 130))


def _save_tight(fig: Figure, path, dpi: float) -> None:
    """``fig.savefig(path, dpi=dpi, bbox_inches="tight")``, the same pixels, laid out once.

    With ``"tight"``, matplotlib lays the whole figure out once (a draw with
    the renderer's drawing turned off) before it measures the box and draws
    it; the box is measured here without that pass (about 0.025 s of the
    state space's 0.24 s, ``scripts/bench_figure.py``). ``tests/test_plotting.py`` checks the pixels
    against matplotlib's ``"tight"``.
    """
    fig.set_dpi(dpi)
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(matplotlib.rcParams["savefig.pad_inches"])
    fig.savefig(path, dpi=dpi, bbox_inches=box)
