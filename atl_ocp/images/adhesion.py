"""G_c from one photograph of a loop: the fitted ``delta``, ``tau`` and the strip's E, nu, t, w, L.

A loop that opened and settled with an overhang sits on the curve of
limiting equilibria, so (as for ``atl gc``, :mod:`atl_ocp.statespace.adhesion`)::

    G_c = gamma_c(delta_fit, tau_fit) K / L^2,   K = E w t^3 / (12 (1 - nu^2)).

Without an overhang the loop holds at its overlap, so it only shows that
G_c is at least that value: a lower bound. The error is propagated to first
order as ``atl gc`` does (partial derivatives of gamma_c by central
differences of direct solves, :func:`atl_ocp.statespace.adhesion.gamma_partials`)
from the fit's covariance of ``(delta, tau)`` and from the standard errors of
L, t, w, E and nu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from atl_ocp.images.fit import Fit
from atl_ocp.statespace.adhesion import gamma_partials
from atl_ocp.statespace.inputs import bending_stiffness, check_poisson_ratio, check_positive, check_std

__all__ = ["PhotoAdhesion", "photo_adhesion"]


@dataclass(frozen=True)
class PhotoAdhesion:
    """G_c from a fitted photograph.

    Parameters
    ----------
    G_c, G_c_std : float
        Adhesion energy (J/m^2) and its first-order standard error.
    bound : str
        ``"equal"`` (an overhang: the loop is at a limiting equilibrium) or
        ``"lower"`` (no overhang: G_c is at least this).
    gamma_c : float
        gamma_c at the fitted (delta, tau).
    dgamma_ddelta, dgamma_dtau : float
        Its partial derivatives.
    K, K_std : float
        Bending stiffness (N m^2) and its standard error.
    contributions : dict
        Each source's share of the first-order error (J/m^2): ``fit`` (delta
        and tau with their covariance) and each input.
    criterion : str
    """

    G_c: float
    G_c_std: float
    bound: str
    gamma_c: float
    dgamma_ddelta: float
    dgamma_dtau: float
    K: float
    K_std: float
    contributions: dict = field(repr=False)
    criterion: str = "paper"


def photo_adhesion(
    result: Fit,
    length: float,
    thickness: float,
    width: float,
    youngs_modulus: float,
    poisson_ratio: float,
    criterion: str = "paper",
    *,
    length_std: float = 0.0,
    thickness_std: float = 0.0,
    width_std: float = 0.0,
    youngs_modulus_std: float = 0.0,
    poisson_ratio_std: float = 0.0,
    tau_from_inputs: bool = False,
) -> PhotoAdhesion:
    """G_c (J/m^2) from a fit of a photograph and the strip's properties (SI units).

    Parameters
    ----------
    result : Fit
        The fit (:func:`~atl_ocp.images.fit.fit`); its ``delta``, ``tau``, their
        covariance and its solved loop are used.
    length : float
        Strip length inside the loop L (m).
    thickness, width : float
        Strip thickness t and width w (m).
    youngs_modulus : float
        E (Pa).
    poisson_ratio : float
        nu in (-1, 0.5].
    criterion : {"paper", "energy"}
        Adhesion criterion.
    length_std, ..., poisson_ratio_std : float, optional
        Standard errors of the inputs, >= 0.
    tau_from_inputs : bool
        The fit held ``tau = thickness / length``: then t and L enter G_c
        through gamma_c(delta, t/L) too, and their errors are propagated
        through both.

    Returns
    -------
    PhotoAdhesion

    Raises
    ------
    ValueError
        Bad inputs, or a fit without a value (``delta`` not finite).
    """
    if criterion not in ("paper", "energy"):
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")
    if result.solution is None or not math.isfinite(result.delta):
        raise ValueError("the fit has no fitted loop (see its verdict): G_c cannot be given")
    L = check_positive("length", length)
    t = check_positive("thickness", thickness)
    w = check_positive("width", width)
    E = check_positive("youngs_modulus", youngs_modulus)
    nu = check_poisson_ratio(poisson_ratio)
    sig = {"length": check_std("length_std", length_std), "thickness": check_std("thickness_std", thickness_std),
           "width": check_std("width_std", width_std), "youngs_modulus": check_std("youngs_modulus_std", youngs_modulus_std),
           "poisson_ratio": check_std("poisson_ratio_std", poisson_ratio_std)}
    sol = result.solution
    g = sol.gamma(criterion)
    K = bending_stiffness(E, w, t, nu)
    G = g * K / L**2
    gd, gt = gamma_partials(result.delta, result.tau, criterion, sol, result.mesh, result.tolerance)
    grad = np.array([gd, gt])
    var_fit = float(grad @ result.covariance_delta_tau @ grad) * (K / L**2) ** 2
    dlnG = {"length": -2.0 / L, "thickness": 3.0 / t, "width": 1.0 / w, "youngs_modulus": 1.0 / E,
            "poisson_ratio": 2.0 * nu / (1.0 - nu**2)}
    if tau_from_inputs:
        # d ln G / d t and d L through tau = t / L as well: gamma_tau (tau / t) / gamma and -gamma_tau (tau / L) / gamma
        dlnG["thickness"] += gt * result.tau / (t * g)
        dlnG["length"] -= gt * result.tau / (L * g)
    contrib = {"fit": math.sqrt(max(var_fit, 0.0))}
    contrib.update({n: G * dlnG[n] * sig[n] for n in dlnG})
    G_std = math.sqrt(sum(c * c for c in contrib.values()))
    dlnK = {"thickness": 3.0 / t, "width": 1.0 / w, "youngs_modulus": 1.0 / E, "poisson_ratio": 2 * nu / (1 - nu**2)}
    K_std = K * math.sqrt(sum((dlnK[n] * sig[n]) ** 2 for n in dlnK))
    return PhotoAdhesion(G_c=G, G_c_std=G_std, bound="equal" if result.has_overhang else "lower", gamma_c=g,
                         dgamma_ddelta=gd, dgamma_dtau=gt, K=K, K_std=K_std, contributions=contrib,
                         criterion=criterion)
