"""Figure of a photograph read by :mod:`atl_ocp.images.reading`, like the paper's Figure 6.

(a) the photograph with the traced inner and outer boundaries, the measured
centreline and, when compared, the aligned model midline; (b) both
centrelines in the photograph's normalised coordinates, the double-layer
part marked; (c) both curvature profiles against the normalised arc length.
The computational core never imports this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from atl_ocp.images.compare import Comparison  # noqa: E402
from atl_ocp.images.reading import Centreline  # noqa: E402
from atl_ocp.io import atomic_save  # noqa: E402
from atl_ocp.plotting.labels import DELTA, GAMMA, TAU, legend_outside  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from atl_ocp.images.fit import Fit
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["plot_image_comparison", "draw_photo", "draw_centrelines", "draw_curvatures"]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    idx = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return list(zip(idx[::2], idx[1::2]))


def draw_photo(ax: Axes, image: np.ndarray, cl: Centreline, comparison: Comparison | None = None,
               tail: np.ndarray | None = None) -> None:
    """Panel (a): the photograph, both boundaries, both centrelines (pixels).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    image : ndarray
        The photograph (grey levels in [0, 1], or RGB).
    cl : Centreline
        Its measured centreline and boundaries.
    comparison : Comparison, optional
        Adds the aligned model midline.
    tail : ndarray, shape (2, 2), optional
        Root and tip of the fitted overhang in the centreline's (x, y) units.
    """
    ax.imshow(image, cmap="gray" if image.ndim == 2 else None, vmin=0, vmax=1)
    ax.plot(*np.vstack([cl.inner_px, cl.inner_px[:1]]).T, color="tab:red", lw=0.8, label="inner boundary")
    ax.plot(*np.vstack([cl.outer_px, cl.outer_px[:1]]).T, color="tab:blue", lw=0.8, label="outer boundary")
    ax.plot(*cl.points_px.T, color="yellow", lw=1.2, label="measured centreline")
    ax.plot(*cl.points_px[0], "o", color="yellow", ms=4, label="$s = 0$ (inner free end)")
    if comparison is not None:
        m = cl.to_pixels(comparison.model_x, comparison.model_y)
        ax.plot(*np.vstack([m, m[:1]]).T, "--", color="tab:green", lw=1.2, label="model (aligned)")
    if tail is not None:
        ax.plot(*cl.to_pixels(tail[:, 0], tail[:, 1]).T, "-", color="tab:purple", lw=1.5, label="model overhang")
    ax.set_axis_off()
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=2)


def draw_centrelines(ax: Axes, cl: Centreline, comparison: Comparison | None = None,
                     tail: np.ndarray | None = None) -> None:
    """Panel (b): centrelines in units of the measured length; double layer in bold.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    cl : Centreline
        The photograph's centreline.
    comparison : Comparison, optional
        Adds the aligned model midline.
    tail : ndarray, shape (2, 2), optional
        Root and tip of the fitted overhang.
    """
    ax.plot(np.r_[cl.x, cl.x[:1]], np.r_[cl.y, cl.y[:1]], color="k", lw=1.0, label="photograph")
    for n, (a, b) in enumerate(_runs(cl.layers == 2)):
        ax.plot(cl.x[a:b], cl.y[a:b], color="k", lw=3.0, alpha=0.5, label="double layer" if n == 0 else None)
    ax.plot(cl.x[0], cl.y[0], "ko", ms=4, label="$s = 0$")
    if comparison is not None:
        ax.plot(np.r_[comparison.model_x, comparison.model_x[:1]], np.r_[comparison.model_y, comparison.model_y[:1]],
                "--", color="tab:green", lw=1.2,
                label=f"model, {DELTA} = {comparison.delta:.4g}, {TAU} = {comparison.tau:.4g}")
    if tail is not None:
        ax.plot(tail[:, 0], tail[:, 1], "-", color="tab:purple", lw=1.5, label="model overhang")
    ax.set_aspect("equal")
    ax.set_xlabel("$x$ / measured length")
    ax.set_ylabel("$y$ / measured length")
    legend_outside(ax, where="below", fontsize=7, ncol=2)


def draw_curvatures(ax: Axes, cl: Centreline, comparison: Comparison | None = None) -> None:
    """Panel (c): curvature against the normalised arc length of the photograph's centreline.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes to draw on.
    cl : Centreline
        The photograph's centreline.
    comparison : Comparison, optional
        Adds the model curvature (then both are in 1/L).
    """
    for a, b in _runs(cl.layers == 2):
        ax.axvspan(cl.s[a], cl.s[min(b, cl.s.size - 1)], color="0.85", lw=0)
    if comparison is None:
        ax.plot(cl.s, cl.curvature, color="k", lw=1.0, label="photograph")
        ax.set_ylabel("curvature (1 / measured length)")
    else:
        ax.plot(cl.s, comparison.image_curvature, color="k", lw=1.0, label="photograph")
        u = np.where(comparison.region == "B", comparison.model_curvature, np.nan)
        ax.plot(cl.s, u, color="tab:orange", lw=1.5, label="model, B")
        v = np.where(comparison.region == "overlap", comparison.model_curvature, np.nan)
        ax.plot(cl.s, v, color="tab:blue", lw=1.5, label="model, A/C interface")
        ax.set_ylabel("curvature ($1/L$)")
    ax.set_xlabel("$s$ (normalised arc length of the measured centreline)")
    ax.set_xlim(0, 1)
    legend_outside(ax, where="below", fontsize=7, ncol=3, title="grey: double layer", title_fontsize=7)


def plot_image_comparison(
    image: np.ndarray,
    cl: Centreline,
    path: str,
    *,
    comparison: Comparison | None = None,
    solution: LoopSolution | None = None,
    tail: np.ndarray | None = None,
    fit: Fit | None = None,
) -> None:
    """Write the three-panel figure to ``path`` (atomically).

    Parameters
    ----------
    image : ndarray
        The photograph (grey levels in [0, 1], or RGB).
    cl : Centreline
        Its measured centreline.
    path : str
        PNG (or any format matplotlib writes) path.
    comparison : Comparison, optional
        Adds the aligned model.
    solution : LoopSolution, optional
        Only used for the title.
    tail : ndarray, shape (2, 2), optional
        Root and tip of a fitted overhang (drawn in panels a and b).
    fit : Fit, optional
        A fit of the model (:func:`atl_ocp.images.fit.fit`): its values and
        verdict go in the title.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), gridspec_kw={"width_ratios": [1.1, 1, 1.3]})
    draw_photo(axes[0], image, cl, comparison, tail)
    draw_centrelines(axes[1], cl, comparison, tail)
    draw_curvatures(axes[2], cl, comparison)
    title = (f"length {cl.length_px:.0f} px, thickness {cl.thickness_px:.1f} px, "
             f"overlap fraction {cl.overlap_fraction:.3f} ({DELTA} estimate {cl.delta_estimate:.3f})")
    if comparison is not None:
        title += (f"; model {DELTA} = {comparison.delta:g}, {TAU} = {comparison.tau:g}: "
                  f"distance {comparison.distance:.2e} L rms")
        if solution is not None:
            title += f", {GAMMA} = {solution.gamma_paper:.3f} (paper)"
    if fit is not None and np.isfinite(fit.delta):
        title += (f"\nfit: {DELTA} = {fit.delta:.4f} +- {fit.delta_std:.4f}, {TAU} = {fit.tau:.4f} +- "
                  f"{fit.tau_std:.4f}, overhang = {fit.overhang:.4f} +- {fit.overhang_std:.4f}; {fit.verdict}"
                  + (f" ({fit.reason})" if fit.reason else ""))
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    try:
        atomic_save(path, lambda p: fig.savefig(p, dpi=110, bbox_inches="tight"))
    finally:
        plt.close(fig)
