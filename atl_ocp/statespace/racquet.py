"""G_c from the racquet test (SI units): ``W = c(t/ell) ell`` with ``ell = sqrt(K/G_c)`` solved as a scalar root.

The racquet's width in units of the elastoadhesive length ``ell`` is the
factor ``c`` of :func:`~atl_ocp.problems.racquet.solve_racquet`, which
depends on the thickness through ``t/ell``, so ``ell`` is the root of
``c_m(t/ell) ell = W`` (``c_m`` the factor of the width measured: between
the outer surfaces, as a ruler on a photograph, or between the centrelines).
The root is found by Newton's method in ``tau = t/ell`` with ``dc/dtau``
from the tangent of the racquet family, each racquet warm-started from the
last. Glassmaker and Hui's fixed ``W = 1.25 ell`` (the paper's) is reported
beside it.

First-order error propagation of independent inputs, as for the loop: from
``W = c_m(t/ell) ell``, ``d ell = (dW - c_m' dt) / (c_m - tau c_m')``, so with
``G_c = K/ell^2``::

    d ln G_c = d ln K - 2 (dW - c_m' dt) / (W - t c_m').

Units: ``G_c = K/ell^2`` has the units of ``K`` per metre squared: with ``K``
of the whole strip (N m^2, :func:`~atl_ocp.statespace.inputs.bending_stiffness`
with its width) it is the energy per unit length of the front (J/m, the
paper's "per-unit length", as ``G_c = gamma_c K/L^2`` of the loop); with ``K``
per unit width (N m) it is per unit area (J/m^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.solving.racquet import RacquetSolution, RacquetSolveError, racquet_fold, solve_racquet
from atl_ocp.statespace.inputs import bending_stiffness, check_poisson_ratio, check_positive, check_std

__all__ = ["RACQUET_FACTOR", "WIDTHS", "RacquetResult", "racquet_adhesion", "racquet_measurement"]

#: Glassmaker and Hui's factor as the paper uses it: W = RACQUET_FACTOR sqrt(K / G_c).
RACQUET_FACTOR = 1.25
#: Which width was measured: between the outer surfaces (a ruler on a photograph) or the centrelines.
WIDTHS = ("outer", "centreline")


@dataclass(frozen=True)
class RacquetResult:
    """G_c from the racquet test.

    Attributes
    ----------
    width_W, K : float
        Racquet width (m) and bending stiffness (N m^2, or N m per unit width).
    G_c, G_c_std : float
        ``K / ell^2`` with ``ell`` the root of ``c_m(t/ell) ell = W``, and its
        first-order standard error (units: see the module docstring).
    G_c_fixed_factor, G_c_fixed_factor_std : float
        ``K (1.25/W)^2`` (the paper's fixed factor) and its first-order error.
    factor : float
        ``c_m = W/ell`` at the solution (of the width measured).
    factor_centreline : float
        The centreline factor ``c`` there (``factor - t/ell`` for an outer width).
    ell_ea : float
        The elastoadhesive length ``sqrt(K/G_c)`` (m).
    t_over_ell : float
        The thickness ratio at the solution.
    thickness : float
        ``t`` (m; 0 when not given).
    criterion : str
        Adhesion criterion of the racquet.
    width_measured : str
        ``"outer"`` or ``"centreline"``.
    contributions : dict
        Each input's share ``dG/dx sigma_x`` of ``G_c_std``.
    mesh : Mesh or None
    tolerance : Tolerance or None
    residual : float
        Certificate of the racquet solved.
    """

    width_W: float
    K: float
    G_c: float
    G_c_std: float
    G_c_fixed_factor: float = math.nan
    G_c_fixed_factor_std: float = math.nan
    factor: float = math.nan
    factor_centreline: float = math.nan
    ell_ea: float = math.nan
    t_over_ell: float = 0.0
    thickness: float = 0.0
    criterion: str = "paper"
    width_measured: str = "outer"
    contributions: dict = field(default_factory=dict, repr=False)
    mesh: Mesh | None = None
    tolerance: Tolerance | None = None
    residual: float = math.nan

    @property
    def difference(self) -> float:
        """``G_c - G_c_fixed_factor``."""
        return self.G_c - self.G_c_fixed_factor

    @property
    def relative_difference(self) -> float:
        """``G_c / G_c_fixed_factor - 1``."""
        return self.G_c / self.G_c_fixed_factor - 1.0

    def to_json(self) -> dict:
        """Plain dict: ``G_c, G_c_std, G_c_fixed_factor, factor, ell_ea`` first, then the rest."""
        return {
            "G_c": self.G_c, "G_c_std": self.G_c_std, "G_c_fixed_factor": self.G_c_fixed_factor,
            "factor": self.factor, "ell_ea": self.ell_ea, "G_c_fixed_factor_std": self.G_c_fixed_factor_std,
            "difference": self.difference, "relative_difference": self.relative_difference,
            "factor_centreline": self.factor_centreline, "fixed_factor": RACQUET_FACTOR,
            "t_over_ell": self.t_over_ell, "width_W": self.width_W, "thickness": self.thickness, "K": self.K,
            "criterion": self.criterion, "width_measured": self.width_measured,
            "contributions": dict(self.contributions), "residual": self.residual,
            "mesh": None if self.mesh is None else {"intervals": self.mesh.intervals, "degree": self.mesh.degree,
                                                    "scheme": self.mesh.scheme},
        }


def _measured(sol: RacquetSolution, outer: bool) -> tuple[float, float]:
    """``(c_m, dc_m/dtau)`` of the width measured."""
    return (sol.c_outer, sol.dc_dtau + 1.0) if outer else (sol.c, sol.dc_dtau)


@lru_cache(maxsize=8)
def _least_ratio(criterion: str, outer: bool, mesh, tol) -> tuple[float, float]:
    """``(fold, least W/t)``: the thickness of the fold and ``c_m/tau`` just below it (the smallest W/t)."""
    fold = racquet_fold(criterion, mesh, tol)
    edge = solve_racquet(fold * (1 - 1e-6), criterion, mesh, tol)
    return fold, _measured(edge, outer)[0] / edge.tau


def _factor_root(W: float, t: float, criterion: str, width_measured: str, mesh, tol):
    """The racquet with ``c_m(t/ell) ell = W``: Newton's method in ``tau = t/ell``, each racquet warm-started."""
    if width_measured not in WIDTHS:
        raise ValueError(f"width_measured must be one of {', '.join(repr(w) for w in WIDTHS)}, got {width_measured!r}")
    outer = width_measured == "outer"
    sol = solve_racquet(0.0, criterion, mesh, tol)
    if t == 0.0:
        return sol
    ratio = W / t
    tau = _measured(sol, outer)[0] / ratio
    for _ in range(60):
        try:
            new = solve_racquet(tau, criterion, mesh, tol, start=sol)
        except RacquetSolveError:  # beyond the fold: is there a racquet at all? if so back halfway
            fold, least = _least_ratio(criterion, outer, mesh, tol)
            if ratio <= least:
                raise ValueError(f"width/thickness W/t = {ratio:.6g} is too small: the {width_measured} width of a "
                                 f"racquet is at least {least:.6g} t (criterion {criterion}; the family of racquets "
                                 f"folds at t/ell = {fold:.6g})") from None
            if abs(tau - sol.tau) < 1e-12 * tau:
                break
            tau = 0.5 * (tau + sol.tau)
            continue
        sol = new
        c, dc = _measured(sol, outer)
        h = c - tau * ratio
        if abs(h) <= 1e-13 * c:
            return sol
        step = h / (dc - ratio)
        tau = tau - step if tau - step > 0 else 0.5 * tau
    raise RacquetSolveError("racquet", {"W/t": ratio}, f"criterion {criterion}: the factor root did not converge "
                                                       f"(last t/ell = {tau:.10g})")


def _result(W: float, K: float, t: float, sol, outer: bool, dlnG: dict, dlnG_fixed: dict, sig: dict,
            criterion: str, width_measured: str) -> RacquetResult:
    c, dc = _measured(sol, outer)
    ell = W / c
    G = K / ell**2
    # the width's and thickness's share through ell: d ln G = -2 (dW - c_m' dt) / (W - t c_m')
    D = W - t * dc
    dlnG = dict(dlnG, width_W=-2.0 / D)
    dlnG["thickness"] = dlnG.get("thickness", 0.0) + 2.0 * dc / D
    contrib = {n: G * dlnG[n] * sig[n] for n in sig}
    G_fixed = K * (RACQUET_FACTOR / W) ** 2
    std_fixed = G_fixed * math.sqrt(sum((dlnG_fixed[n] * sig[n]) ** 2 for n in sig))
    return RacquetResult(
        width_W=W, K=K, G_c=G, G_c_std=math.sqrt(sum(v * v for v in contrib.values())), G_c_fixed_factor=G_fixed,
        G_c_fixed_factor_std=std_fixed, factor=c, factor_centreline=sol.c, ell_ea=ell, t_over_ell=sol.tau,
        thickness=t, criterion=criterion, width_measured=width_measured, contributions=contrib, mesh=sol.mesh,
        tolerance=sol.tolerance, residual=sol.residual)


def racquet_adhesion(width_W: float, K: float, *, width_std: float = 0.0, K_std: float = 0.0,
                     thickness: float | None = None, thickness_std: float = 0.0, criterion: str = "paper",
                     width_measured: str = "outer", mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None) -> RacquetResult:
    """G_c from a racquet of width ``width_W`` (m) and a strip of stiffness ``K``: ``W = c(t/ell) ell``, ``G_c = K/ell^2``.

    Without ``thickness`` the zero-thickness factor ``c(0)`` of the criterion
    is used (0.874387 for the paper's, 1.236570 for the energy one;
    :mod:`atl_ocp.physics.racquet`). The paper's fixed ``1.25`` is reported
    beside it (:attr:`RacquetResult.G_c_fixed_factor`).

    Parameters
    ----------
    width_W : float
        Racquet width (m), positive.
    K : float
        Bending stiffness, positive (:func:`~atl_ocp.statespace.inputs.bending_stiffness`).
    width_std, K_std : float, optional
        Standard errors (independent inputs; when ``K`` was computed from
        ``thickness``, use :func:`racquet_measurement`, which counts the
        thickness's share of both once).
    thickness : float, optional
        Strip thickness t (m), ``>= 0``.
    thickness_std : float, optional
        Its standard error.
    criterion : {"paper", "energy"}
        Adhesion criterion at the front.
    width_measured : {"outer", "centreline"}
        Which width ``width_W`` is.
    mesh, tolerance : optional
        Of the racquet's solves.

    Returns
    -------
    RacquetResult

    Raises
    ------
    ValueError
        If an input is not positive and finite (``thickness`` may be 0), a
        standard error negative or not finite, or ``W/t`` too small for any
        racquet.
    RacquetSolveError
        If a racquet is not solved.
    """
    W = check_positive("width_W", width_W)
    Kf = check_positive("K", K)
    t = 0.0 if thickness is None else check_std("thickness", thickness)
    sig = {"width_W": check_std("width_std", width_std), "K": check_std("K_std", K_std),
           "thickness": check_std("thickness_std", thickness_std)}
    sol = _factor_root(W, t, criterion, width_measured, mesh, tolerance)
    return _result(W, Kf, t, sol, width_measured == "outer", {"K": 1.0 / Kf}, {"width_W": -2.0 / W, "K": 1.0 / Kf,
                   "thickness": 0.0}, sig, criterion, width_measured)


def racquet_measurement(width_W: float, thickness: float, youngs_modulus: float, poisson_ratio: float,
                        strip_width: float | None = None, *, width_std: float = 0.0, thickness_std: float = 0.0,
                        youngs_modulus_std: float = 0.0, poisson_ratio_std: float = 0.0,
                        strip_width_std: float = 0.0, criterion: str = "paper", width_measured: str = "outer",
                        mesh: Mesh | None = None, tolerance: Tolerance | None = None) -> RacquetResult:
    """G_c from a racquet of width ``W`` of a strip of thickness ``t``, Young's modulus ``E`` and Poisson ratio ``nu``.

    ``K = E w t^3 / (12 (1 - nu^2))``; without ``strip_width`` it is per unit
    width (N m) and ``G_c`` per unit area (J/m^2), with it the strip's
    (N m^2) and ``G_c`` per unit length of the front (J/m). Then as
    :func:`racquet_adhesion`, with the thickness's share of the error counted
    through ``K`` and ``ell`` together (``d ln G_c/dt = 3/t + 2 c_m'/(W - t c_m')``).

    Parameters
    ----------
    width_W : float
        Racquet width (m).
    thickness : float
        Strip thickness t (m).
    youngs_modulus : float
        E (Pa).
    poisson_ratio : float
        nu in (-1, 0.5].
    strip_width : float, optional
        Strip width w (m).
    width_std, thickness_std, youngs_modulus_std, poisson_ratio_std, strip_width_std : float, optional
        Standard errors, >= 0.
    criterion : {"paper", "energy"}
        Adhesion criterion at the front.
    width_measured : {"outer", "centreline"}
        Which width ``width_W`` is.
    mesh, tolerance : optional
        Of the racquet's solves.

    Returns
    -------
    RacquetResult

    Raises
    ------
    ValueError
        Bad input (as :func:`racquet_adhesion`; nu outside (-1, 0.5]).
    RacquetSolveError
        If a racquet is not solved.
    """
    W = check_positive("width_W", width_W)
    t = check_positive("thickness", thickness)
    E = check_positive("youngs_modulus", youngs_modulus)
    nu = check_poisson_ratio(poisson_ratio)
    w = 1.0 if strip_width is None else check_positive("strip_width", strip_width)
    sig = {"width_W": check_std("width_std", width_std), "thickness": check_std("thickness_std", thickness_std),
           "youngs_modulus": check_std("youngs_modulus_std", youngs_modulus_std),
           "poisson_ratio": check_std("poisson_ratio_std", poisson_ratio_std),
           "strip_width": 0.0 if strip_width is None else check_std("strip_width_std", strip_width_std)}
    K = bending_stiffness(E, w, t, nu)
    sol = _factor_root(W, t, criterion, width_measured, mesh, tolerance)
    dlnK = {"thickness": 3.0 / t, "youngs_modulus": 1.0 / E, "poisson_ratio": 2.0 * nu / (1.0 - nu**2),
            "strip_width": 1.0 / w}
    return _result(W, K, t, sol, width_measured == "outer", dlnK, dict(dlnK, width_W=-2.0 / W), sig, criterion,
                   width_measured)
