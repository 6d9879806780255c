"""Figures of racquets (matplotlib): the head and the stem, thickness to scale."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import textwrap  # noqa: E402

from atl_ocp.io import atomic_save  # noqa: E402
from atl_ocp.solving.racquet import RacquetSolution  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = ["head_centreline", "draw_racquet", "draw_racquets", "plot_racquets", "save_figure"]


def head_centreline(sol: RacquetSolution, n: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The head's centreline from the left arm's front over the apex to the right arm's front.

    Parameters
    ----------
    sol : RacquetSolution
        The racquet.
    n : int
        Points per phase of one arm.

    Returns
    -------
    x, y, theta : ndarray
        Position (units of ell) and the angle of the tangent from +y, along the
        strip from the left front to the right front.
    """
    a = sol.arm(n)
    # left arm: the mirror image, traversed from its front to the apex, then the right arm back
    x = np.r_[-a["x"], a["x"][::-1]]
    y = np.r_[a["y"], a["y"][::-1]]
    th = np.r_[-a["theta"], np.pi + a["theta"][::-1]]
    return x, y, th


def draw_racquet(ax: Axes, sol: RacquetSolution, *, scale: float = 1.0, x0: float = 0.0, stem: float = 1.0,
                 colour: str = "tab:blue", label: str | None = None, width_mark: bool = True) -> None:
    """Draw one racquet, the strip as a band of its thickness, the stem below the front.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    sol : RacquetSolution
        The racquet.
    scale : float
        Length of ``ell`` in the figure's units.
    x0 : float
        Position of the axis (figure units).
    stem : float
        Stem length drawn (units of ell).
    colour : str
        Colour of the strip.
    label : str, optional
        Legend entry.
    width_mark : bool
        Mark the width between the outer surfaces at the widest point.
    """
    x, y, th = head_centreline(sol)
    t = sol.tau
    X = lambda v: x0 + scale * np.asarray(v)  # noqa: E731
    if t > 0:  # d1 = (cos th, -sin th): the faces at r +- (t/2) d1
        c, s = np.cos(th), -np.sin(th)
        xi, yi = x + 0.5 * t * c, y + 0.5 * t * s
        xo, yo = x - 0.5 * t * c, y - 0.5 * t * s
        ax.fill(X(np.r_[xi, xo[::-1]]), scale * np.r_[yi, yo[::-1]], color=colour, alpha=0.45, lw=0)
        ax.fill(X([-t, t, t, -t]), scale * np.array([-stem, -stem, 0, 0]), color=colour, alpha=0.45, lw=0)
    ax.plot(X(x), scale * y, color=colour, lw=1.0, label=label)
    for side in (-0.5 * t, 0.5 * t):
        ax.plot(X([side, side]), scale * np.array([-stem, 0.0]), color=colour, lw=1.0)
    if width_mark:
        a = sol.arm(200)
        yw = scale * a["y"][int(np.argmax(a["x"]))]
        half = 0.5 * sol.c_outer
        ax.annotate("", xy=(X(half), yw), xytext=(X(-half), yw),
                    arrowprops={"arrowstyle": "<->", "color": colour, "lw": 0.8})


def draw_racquets(ax: Axes, solutions: Sequence[RacquetSolution], *, scale: float = 1.0, unit: str = "ell",
                  labels: Sequence[str] | None = None, title: str | None = None) -> None:
    """Draw racquets side by side in ``ax``, to scale, with a legend below.

    Parameters
    ----------
    ax : matplotlib Axes
        Where to draw.
    solutions : sequence of RacquetSolution
        The racquets, drawn left to right.
    scale : float
        Length of ``ell`` in ``unit``.
    unit : str
        Axis unit name.
    labels : sequence of str, optional
        One per racquet (default: ``t/ell`` and the two widths).
    title : str, optional
        Axes title.
    """
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    x0 = 0.0
    for i, sol in enumerate(solutions):
        if i:
            x0 += scale * (0.5 * (solutions[i - 1].c_outer + sol.c_outer) + 0.35)
        label = labels[i] if labels else (f"t/ell = {sol.tau:g}: W/ell = {sol.c:.4f} (centreline), "
                                          f"{sol.c_outer:.4f} (outer)")
        # wrapped to about the axes' width: a long line made the figure mostly white beside the racquet
        label = "\n".join(textwrap.wrap(label, max(30, 26 * len(solutions))))
        draw_racquet(ax, sol, scale=scale, x0=x0, colour=colours[i % len(colours)], label=label)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.legend(loc="upper left", fontsize=7, frameon=False, bbox_to_anchor=(0.0, -0.12))
    if title:
        ax.set_title(title, fontsize=9)


def plot_racquets(solutions: Sequence[RacquetSolution], path: str, *, scale: float = 1.0, unit: str = "ell",
                  labels: Sequence[str] | None = None, title: str | None = None) -> None:
    """:func:`draw_racquets` in a figure of its own, saved to ``path`` (written whole or not at all).

    Parameters
    ----------
    solutions : sequence of RacquetSolution
        The racquets, drawn left to right.
    path : str
        A figure file (its extension a format of :data:`atl_ocp.io.FIGURE_FORMATS`).
    scale, unit, labels, title
        As :func:`draw_racquets`.
    """
    fig, ax = plt.subplots(figsize=(2.6 + 2.0 * len(solutions), 4.6))
    draw_racquets(ax, solutions, scale=scale, unit=unit, labels=labels, title=title)
    save_figure(fig, path)


def save_figure(fig, path: str) -> None:
    """Save ``fig`` to ``path`` atomically (150 dpi, tight) and close it."""
    fig.tight_layout()
    atomic_save(path, lambda p: fig.savefig(p, dpi=150, bbox_inches="tight"))
    plt.close(fig)
