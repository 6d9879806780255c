"""Axis labels and legend placement shared by every figure.

Every figure labels the state space the same way: :data:`DELTA`
(:math:`\\Delta/L`), :data:`GAMMA` (:math:`G_c L^2/D`) and :data:`TAU`
(:math:`t/L`), as mathtext. Legends go outside the axes
(:func:`legend_outside`), so that no legend hides data, and every marker
drawn carries a legend entry (:class:`Once` gives a label to the first of a
kind only). A logarithmic ``G_c L^2/D`` axis (:func:`log_axis`) labels its
ticks in plain text ("10", "100"), so that the mathtext of a figure is its
axis labels and legend entries only (matplotlib parses every distinct
mathtext string once per process, and a log axis' default tick labels are
mathtext).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.legend import Legend

__all__ = ["DELTA", "GAMMA", "TAU", "tau_label", "legend_outside", "log_axis", "Once"]

#: The overlap axis.
DELTA = r"$\Delta/L$"
#: The adhesion-strength axis.
GAMMA = r"$G_c L^2/D$"
#: The thickness.
TAU = r"$t/L$"


def tau_label(tau: float) -> str:
    """``$t/L$ = tau`` for a legend entry.

    Parameters
    ----------
    tau : float
        Thickness t/L (shown to four significant digits).

    Returns
    -------
    str
    """
    return f"{TAU} = {tau:.4g}"


def legend_outside(ax: Axes, *, where: str = "right", **kwargs: Any) -> Legend:
    """A legend outside the axes (to the right, or below), so that it covers no data.

    Save the figure with ``bbox_inches="tight"`` or lay it out with
    ``tight_layout`` (both count the legend).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes whose labelled artists are listed.
    where : {"right", "below"}
        Beside the axes' right edge, or under the axes (below its x label).
    **kwargs
        Passed to :meth:`matplotlib.axes.Axes.legend` (e.g. ``fontsize``, ``ncol``).

    Returns
    -------
    matplotlib.legend.Legend
    """
    if where == "right":
        place = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0}
    elif where == "below":
        place = {"loc": "upper center", "bbox_to_anchor": (0.5, -0.14), "borderaxespad": 0.0}
    else:
        raise ValueError(f"where must be 'right' or 'below', got {where!r}")
    place.update(kwargs)
    return ax.legend(**place)


def _plain_tick(value: float, _pos=None) -> str:
    """A log axis' tick label in plain text: ``0.5``, ``20``, ``1000``, ``2e+05``."""
    if not value > 0:
        return ""
    return f"{value:.0f}" if 1.0 <= value < 1e5 and value == round(value) else f"{value:.3g}"


def log_axis(ax: Axes, which: str = "y") -> None:
    """Make an axis of ``ax`` logarithmic with plain-text tick labels.

    The decades are labelled ``10``, ``100``, ...; of the minor ticks (2 to 9
    times a decade) those at 2 and 5 times a decade are labelled too, in
    plain text, when the axis spans at most three decades (the state space
    spans two: with its decades alone it showed two numbers).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    which : {"x", "y"}
        The axis.
    """
    import math

    from matplotlib.ticker import FuncFormatter, LogFormatter

    if which not in ("x", "y"):
        raise ValueError(f"which must be 'x' or 'y', got {which!r}")
    axis = ax.yaxis if which == "y" else ax.xaxis
    (ax.set_yscale if which == "y" else ax.set_xscale)("log")
    axis.set_major_formatter(FuncFormatter(_plain_tick))

    class _Minor(LogFormatter):  # 2 and 5 times a decade on an axis of at most three decades, in plain text
        def __call__(self, x, pos=None):
            lo, hi = sorted(axis.get_view_interval())
            if not (x > 0 and lo > 0 and math.log10(hi / lo) <= 3.0):
                return _plain_tick(x) if super().__call__(x, pos) else ""
            m = x / 10.0 ** math.floor(math.log10(x) + 1e-12)
            return _plain_tick(x) if min(abs(m - 2.0), abs(m - 5.0)) < 1e-6 else ""

    axis.set_minor_formatter(_Minor(labelOnlyBase=False))


class Once:
    """Labels for a legend that lists each kind of artist once.

    ``once("imposed state")`` returns the label the first time and ``None``
    (no legend entry) after that.
    """

    def __init__(self) -> None:
        self._seen: set[str] = set()

    def __call__(self, label: str) -> str | None:
        """The label the first time it is asked for, else ``None``.

        Parameters
        ----------
        label : str
            The legend entry.

        Returns
        -------
        str or None
        """
        if label in self._seen:
            return None
        self._seen.add(label)
        return label
