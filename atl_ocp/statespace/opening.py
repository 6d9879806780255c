"""Opening paths in the state space (paper eq. ``quasi_static_path``): where an imposed state peels to.

An imposed state (delta0, gamma0) at loop length L0 peels quasi-statically; after an overhang x (units
of L0) it sits at ``((delta0 - x)/(1 - x), gamma0 (1 - x)^2)`` with thickness ``tau0/(1 - x)``.
:mod:`atl_ocp.statespace.paths` classifies where such a path ends (and re-exports these names).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from atl_ocp.solving.loop.solve import TAU_MAX, max_overlap

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

__all__ = ["Path", "PathOutOfRange", "opening_path", "path_state", "path_family", "scaling_relation",
           "check_imposed_state", "SCALING_Y0"]

#: Intercept at delta = 0 of the scaling relation as a member of the path family.
SCALING_Y0 = 2.0 * math.pi**2


class PathOutOfRange(ValueError):
    """The path leaves the range where loops can be solved before it is decided."""


def check_imposed_state(delta0: float, gamma0: float, tau0: float) -> tuple[float, float, float]:
    """Validate an imposed state; return it as floats.

    Parameters
    ----------
    delta0 : float
        Imposed overlap Delta0/L0.
    gamma0 : float
        Imposed adhesion strength G_c L0^2/K.
    tau0 : float
        Thickness t/L0.

    Returns
    -------
    delta0, gamma0, tau0 : float
        The inputs converted to ``float``.

    Raises
    ------
    ValueError
        One line: ``tau0`` in [0, 0.2], ``delta0`` in (0, (1 - tau0)/2),
        ``gamma0`` positive, all finite.
    """
    vals = []
    for name, v in (("delta0", delta0), ("gamma0", gamma0), ("tau0", tau0)):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a finite number, got {v!r}") from None
        if not math.isfinite(f):
            raise ValueError(f"{name} must be finite, got {v!r}")
        vals.append(f)
    d, g, t = vals
    if not 0.0 <= t <= TAU_MAX:
        raise ValueError(f"tau0 must be in [0, {TAU_MAX}], got {tau0!r}")
    if not 0.0 < d < max_overlap(t):
        raise ValueError(f"delta0 must be in the open interval (0, {max_overlap(t):.6g}) for tau0={t:g}, got {delta0!r}")
    if not g > 0.0:
        raise ValueError(f"gamma0 must be positive, got {gamma0!r}")
    return d, g, t


def path_state(
    x: ArrayLike, delta0: float, gamma0: float, tau0: float = 0.0
) -> tuple[float, float, float] | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State ``(delta, gamma, tau)`` after an overhang ``x`` (exact formulas; arrays allowed).

    Parameters
    ----------
    x : float or array_like
        Overhang in units of L0, in [0, delta0].
    delta0, gamma0, tau0 : float
        Imposed state (units of L0).

    Returns
    -------
    delta, gamma, tau : float or ndarray
        State in units of the current loop length ``1 - x``; floats for a
        scalar ``x``, arrays of the shape of ``x`` otherwise.
    """
    x = np.asarray(x, float)
    one = 1.0 - x
    d, g, t = (delta0 - x) / one, gamma0 * one**2, tau0 / one
    if x.ndim == 0:
        return float(d), float(g), float(t)
    return d, g, t


def _x_of_delta(delta, delta0: float):
    """Overhang at which the path reaches overlap ``delta``."""
    return (delta0 - np.asarray(delta, float)) / (1.0 - np.asarray(delta, float))


@dataclass(frozen=True)
class Path:
    """A sampled opening path.

    Parameters
    ----------
    delta0, gamma0, tau0 : float
        Imposed state.
    x : ndarray
        Overhang in units of L0, from 0 to ``delta0`` (where delta = 0).
    delta, gamma, tau : ndarray
        The state along the path (exact formulas at each ``x``).
    """

    delta0: float
    gamma0: float
    tau0: float
    x: np.ndarray = field(repr=False)
    delta: np.ndarray = field(repr=False)
    gamma: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)

    @property
    def y0(self) -> float:
        """``gamma (1 - delta)^2``, constant along the path: its intercept at delta = 0."""
        return self.gamma0 * (1.0 - self.delta0) ** 2

    @property
    def x_tau_max(self) -> float:
        """Overhang at which ``tau`` reaches the solver's limit 0.2 (``inf`` if never)."""
        return 1.0 - self.tau0 / TAU_MAX if self.tau0 > 0 else math.inf

    def at(self, x: float) -> tuple[float, float, float]:
        """``(delta, gamma, tau)`` at overhang ``x``.

        Parameters
        ----------
        x : float
            Overhang in units of L0.

        Returns
        -------
        delta, gamma, tau : float
            State there (see :func:`path_state`).
        """
        return path_state(x, self.delta0, self.gamma0, self.tau0)


def opening_path(delta0: float, gamma0: float, tau0: float = 0.0, *, samples: int = 201) -> Path:
    """The quasi-static opening path of an imposed state, sampled uniformly in delta.

    Parameters
    ----------
    delta0 : float
        Imposed overlap Delta0/L0, in (0, (1 - tau0)/2).
    gamma0 : float
        Imposed adhesion strength G_c L0^2/K, positive.
    tau0 : float, optional
        Thickness t/L0 in [0, 0.2].
    samples : int, optional
        Number of points, from delta0 down to delta = 0.

    Returns
    -------
    Path
        The path from ``x = 0`` (delta = delta0) to ``x = delta0`` (delta = 0).

    Raises
    ------
    ValueError
        Bad imposed state (see :func:`check_imposed_state`) or ``samples < 2``.
    """
    delta0, gamma0, tau0 = check_imposed_state(delta0, gamma0, tau0)
    if int(samples) < 2:
        raise ValueError(f"samples must be at least 2, got {samples!r}")
    delta = np.linspace(delta0, 0.0, int(samples))
    x = _x_of_delta(delta, delta0)
    x[0], x[-1] = 0.0, delta0
    d, g, t = path_state(x, delta0, gamma0, tau0)
    d[0], d[-1] = delta0, 0.0
    return Path(delta0, gamma0, tau0, x, d, g, t)


def path_family(y0: float, delta: ArrayLike) -> float | np.ndarray:
    """The tau = 0 path through ``(0, y0)``: ``gamma = y0/(1 - delta)^2``.

    Parameters
    ----------
    y0 : float
        Intercept at delta = 0, ``gamma (1 - delta)^2`` of the path.
    delta : float or array_like
        Overlaps.

    Returns
    -------
    float or ndarray
        gamma along the path at ``delta`` (shape of ``delta``).
    """
    return y0 / (1.0 - np.asarray(delta, float)) ** 2


def scaling_relation(delta: ArrayLike) -> float | np.ndarray:
    """The scaling model ``2 pi^2/(1 - delta)^2``: the member ``y0 = 2 pi^2`` of :func:`path_family`.

    Parameters
    ----------
    delta : float or array_like
        Overlaps.

    Returns
    -------
    float or ndarray
        gamma of the scaling model at ``delta`` (shape of ``delta``).
    """
    return path_family(SCALING_Y0, delta)
