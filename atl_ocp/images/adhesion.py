"""G_c from one photograph of a loop: the fitted ``delta``, ``tau`` and the strip's E, nu, t, w, L.

A loop that opened and settled with an overhang sits on the curve of
limiting equilibria, so (as for ``atl gc``, :mod:`atl_ocp.statespace.adhesion`)::

    G_c = gamma_c(delta_fit, tau_fit) D / L^2,   D = E t^3 / (12 (1 - nu^2)),

per unit area (J/m^2); with the strip's width also ``G_c_per_length = G_c w`` (J/m).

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
from atl_ocp.statespace.inputs import (check_poisson_ratio, check_positive, check_std, per_length, plate_stiffness,
                                      strip_stiffness)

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
        Bending stiffness of the strip ``D w`` (N m^2) and its standard error
        (``nan`` without a width).
    contributions : dict
        Each source's share of the first-order error (J/m^2): ``fit`` (delta
        and tau with their covariance) and each input (the width's is 0).
    criterion : str
    D : float
        Bending stiffness per unit width (N m).
    G_c_per_length, G_c_per_length_std : float
        ``G_c w`` (J/m) and its error (``nan`` without a width).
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
    D: float = math.nan
    G_c_per_length: float = math.nan
    G_c_per_length_std: float = math.nan


def photo_adhesion(
    result: Fit,
    length: float,
    thickness: float,
    width: float | None,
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
    """G_c = gamma_c D / L^2 (J/m^2) from a fit of a photograph and the strip's properties (SI units).

    Parameters
    ----------
    result : Fit
        The fit (:func:`~atl_ocp.images.fit.fit`); its ``delta``, ``tau``, their
        covariance and its solved loop are used.
    length : float
        Strip length inside the loop L (m).
    thickness : float
        Strip thickness t (m), at most 0.2 L.
    width : float or None
        Strip width w (m): with it also ``G_c_per_length`` (J/m) and ``K``.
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
        Bad inputs (t/L above 0.2 among them), or a fit without a value (``delta`` not finite).
    """
    if criterion not in ("paper", "energy"):
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")
    if result.solution is None or not math.isfinite(result.delta):
        raise ValueError("the fit has no fitted loop (see its verdict): G_c cannot be given")
    L = check_positive("length", length)
    t = check_positive("thickness", thickness)
    w = None if width is None else check_positive("width", width)
    E = check_positive("youngs_modulus", youngs_modulus)
    nu = check_poisson_ratio(poisson_ratio)
    sig = {"length": check_std("length_std", length_std), "thickness": check_std("thickness_std", thickness_std),
           "width": check_std("width_std", width_std), "youngs_modulus": check_std("youngs_modulus_std", youngs_modulus_std),
           "poisson_ratio": check_std("poisson_ratio_std", poisson_ratio_std)}
    from atl_ocp.solving.loop.solve import TAU_MAX

    if t / L > TAU_MAX:  # no strip this thick is a loop of the model, whatever the photograph says
        raise ValueError(f"thickness/length must be at most {TAU_MAX:g}, got t/L = {t / L:.6g}")
    if w is None and sig["width"]:
        raise ValueError("width_std needs a width")
    sol = result.solution
    g = sol.gamma(criterion)
    Dw = plate_stiffness(E, t, nu)
    G = g * Dw / L**2
    gd, gt = gamma_partials(result.delta, result.tau, criterion, sol, result.mesh, result.tolerance)
    grad = np.array([gd, gt])
    var_fit = float(grad @ result.covariance_delta_tau @ grad) * (Dw / L**2) ** 2
    dlnG = {"length": -2.0 / L, "thickness": 3.0 / t, "width": 0.0, "youngs_modulus": 1.0 / E,
            "poisson_ratio": 2.0 * nu / (1.0 - nu**2)}
    if tau_from_inputs:
        # d ln G / d t and d L through tau = t / L as well: gamma_tau (tau / t) / gamma and -gamma_tau (tau / L) / gamma
        dlnG["thickness"] += gt * result.tau / (t * g)
        dlnG["length"] -= gt * result.tau / (L * g)
    contrib = {"fit": math.sqrt(max(var_fit, 0.0))}
    contrib.update({n: G * dlnG[n] * sig[n] for n in dlnG})
    G_std = math.sqrt(sum(c * c for c in contrib.values()))
    K, K_std = strip_stiffness(E, w, t, nu, sig)
    G_pl, G_pl_std = per_length(G, G_std, w, sig["width"])
    return PhotoAdhesion(G_c=G, G_c_std=G_std, bound="equal" if result.has_overhang else "lower", gamma_c=g,
                         dgamma_ddelta=gd, dgamma_dtau=gt, K=K, K_std=K_std, contributions=contrib,
                         criterion=criterion, D=Dw, G_c_per_length=G_pl, G_c_per_length_std=G_pl_std)
