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

Units: ``G_c = D/ell^2`` with ``D = E t^3/(12(1 - nu^2))`` the bending
stiffness per unit width (N m, :func:`~atl_ocp.statespace.inputs.plate_stiffness`)
is the work of adhesion per unit area (J/m^2), as ``G_c = gamma_c D/L^2`` of the
loop; ``ell`` does not depend on the width. With the strip's width ``w`` given,
``G_c_per_length = G_c w`` (J/m, per unit length of the front, the paper's
``K/ell^2`` with ``K = D w``) is reported beside it.

Criterion: by default the energy release rate (``"energy"``, both arms
open), the count that Glassmaker and Hui's 1.25 is (1.236570 at zero
thickness) and the one consistent with the energy of the racquet; the
paper's jump condition (``"paper"``) is computed beside it
(:attr:`RacquetResult.G_c_other`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.solving.racquet import RacquetSolution, RacquetSolveError, racquet_fold, solve_racquet
from atl_ocp.statespace.inputs import check_poisson_ratio, check_positive, check_std, per_length, plate_stiffness

__all__ = ["RACQUET_FACTOR", "WIDTHS", "DEFAULT_CRITERION", "RacquetResult", "racquet_adhesion", "racquet_measurement"]

#: The racquet's default criterion: the energy release rate (energy-consistent; the 1.25's count).
DEFAULT_CRITERION = "energy"

#: Glassmaker and Hui's factor as the paper uses it: W = RACQUET_FACTOR sqrt(K / G_c).
RACQUET_FACTOR = 1.25
#: Which width was measured: between the outer surfaces (a ruler on a photograph) or the centrelines.
WIDTHS = ("outer", "centreline")


@dataclass(frozen=True)
class RacquetResult:
    """G_c from the racquet test.

    Attributes
    ----------
    width_W, D : float
        Racquet width (m) and bending stiffness per unit width (N m).
    G_c, G_c_std : float
        ``D / ell^2`` (J/m^2) with ``ell`` the root of ``c_m(t/ell) ell = W``,
        and its first-order standard error.
    G_c_fixed_factor, G_c_fixed_factor_std : float
        ``D (1.25/W)^2`` (J/m^2, the paper's fixed factor) and its first-order error.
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
    strip_width : float
        w (m; ``nan`` when not given).
    G_c_per_length, G_c_per_length_std : float
        ``G_c w`` (J/m) and its error (``nan`` without a strip width).
    criterion_other, G_c_other, factor_other : str, float, float
        The other criterion, G_c (J/m^2) and factor under it (``nan`` where
        that criterion has no racquet of this ``W/t``).
    """

    width_W: float
    D: float
    G_c: float
    G_c_std: float
    G_c_fixed_factor: float = math.nan
    G_c_fixed_factor_std: float = math.nan
    factor: float = math.nan
    factor_centreline: float = math.nan
    ell_ea: float = math.nan
    t_over_ell: float = 0.0
    thickness: float = 0.0
    criterion: str = DEFAULT_CRITERION
    width_measured: str = "outer"
    contributions: dict = field(default_factory=dict, repr=False)
    mesh: Mesh | None = None
    tolerance: Tolerance | None = None
    residual: float = math.nan
    strip_width: float = math.nan
    G_c_per_length: float = math.nan
    G_c_per_length_std: float = math.nan
    criterion_other: str = ""
    G_c_other: float = math.nan
    factor_other: float = math.nan

    @property
    def K(self) -> float:
        """The strip's bending stiffness ``D w`` (N m^2; ``nan`` without a strip width)."""
        return self.D * self.strip_width

    @property
    def difference(self) -> float:
        """``G_c - G_c_fixed_factor``."""
        return self.G_c - self.G_c_fixed_factor

    @property
    def relative_difference(self) -> float:
        """``G_c / G_c_fixed_factor - 1``."""
        return self.G_c / self.G_c_fixed_factor - 1.0

    def to_json(self) -> dict:
        """Plain dict: ``G_c, G_c_std, G_c_fixed_factor, factor, ell_ea`` first, then the rest (``G_c`` in J/m^2)."""
        def opt(x: float) -> float | None:
            return None if math.isnan(x) else x

        return {
            "G_c": self.G_c, "G_c_std": self.G_c_std, "G_c_fixed_factor": self.G_c_fixed_factor,
            "factor": self.factor, "ell_ea": self.ell_ea, "G_c_fixed_factor_std": self.G_c_fixed_factor_std,
            "difference": self.difference, "relative_difference": self.relative_difference,
            "factor_centreline": self.factor_centreline, "fixed_factor": RACQUET_FACTOR,
            "t_over_ell": self.t_over_ell, "width_W": self.width_W, "thickness": self.thickness, "D": self.D,
            "K": opt(self.K), "G_c_units": "J/m^2", "G_c_per_length": opt(self.G_c_per_length),
            "G_c_per_length_std": opt(self.G_c_per_length_std), "G_c_per_length_units": "J/m",
            "strip_width": opt(self.strip_width), "criterion_other": self.criterion_other,
            "G_c_other": opt(self.G_c_other), "factor_other": opt(self.factor_other),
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


def _other(W: float, D: float, t: float, criterion: str, width_measured: str, mesh, tol) -> tuple[str, float, float]:
    """The other criterion, its G_c (J/m^2) and factor (``nan`` where it has no racquet of this ``W/t``)."""
    other = "paper" if criterion == "energy" else "energy"
    try:
        sol = _factor_root(W, t, other, width_measured, mesh, tol)
    except (ValueError, RacquetSolveError):
        return other, math.nan, math.nan
    c = _measured(sol, width_measured == "outer")[0]
    return other, D * (c / W) ** 2, c


def _result(W: float, D: float, t: float, sol, outer: bool, dlnG: dict, dlnG_fixed: dict, sig: dict,
            criterion: str, width_measured: str, strip_width: float | None, strip_width_std: float,
            other: tuple[str, float, float]) -> RacquetResult:
    c, dc = _measured(sol, outer)
    ell = W / c
    G = D / ell**2
    # the width's and thickness's share through ell: d ln G = -2 (dW - c_m' dt) / (W - t c_m')
    den = W - t * dc
    dlnG = dict(dlnG, width_W=-2.0 / den)
    dlnG["thickness"] = dlnG.get("thickness", 0.0) + 2.0 * dc / den
    contrib = {n: G * dlnG[n] * sig[n] for n in sig}
    G_fixed = D * (RACQUET_FACTOR / W) ** 2
    std_fixed = G_fixed * math.sqrt(sum((dlnG_fixed[n] * sig[n]) ** 2 for n in sig))
    G_std = math.sqrt(sum(v * v for v in contrib.values()))
    G_pl, G_pl_std = per_length(G, G_std, strip_width, strip_width_std)
    return RacquetResult(
        width_W=W, D=D, G_c=G, G_c_std=G_std, G_c_fixed_factor=G_fixed,
        G_c_fixed_factor_std=std_fixed, factor=c, factor_centreline=sol.c, ell_ea=ell, t_over_ell=sol.tau,
        thickness=t, criterion=criterion, width_measured=width_measured, contributions=contrib, mesh=sol.mesh,
        tolerance=sol.tolerance, residual=sol.residual, strip_width=math.nan if strip_width is None else strip_width,
        G_c_per_length=G_pl, G_c_per_length_std=G_pl_std, criterion_other=other[0], G_c_other=other[1],
        factor_other=other[2])


def racquet_adhesion(width_W: float, D: float, *, width_std: float = 0.0, D_std: float = 0.0,
                     thickness: float | None = None, thickness_std: float = 0.0,
                     criterion: str = DEFAULT_CRITERION, width_measured: str = "outer",
                     strip_width: float | None = None, strip_width_std: float = 0.0, mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None) -> RacquetResult:
    """G_c (J/m^2) from a racquet of width ``width_W`` (m) and a strip of stiffness ``D`` per unit width: ``D/ell^2``.

    ``W = c(t/ell) ell``. Without ``thickness`` the zero-thickness factor
    ``c(0)`` of the criterion is used (1.236570 for the energy one, the
    default; 0.874387 for the paper's; :mod:`atl_ocp.physics.racquet`). The
    paper's fixed ``1.25`` is reported beside it
    (:attr:`RacquetResult.G_c_fixed_factor`), and the other criterion's G_c
    (:attr:`RacquetResult.G_c_other`).

    Parameters
    ----------
    width_W : float
        Racquet width (m), positive.
    D : float
        Bending stiffness per unit width ``E t^3/(12(1 - nu^2))`` (N m), positive
        (:func:`~atl_ocp.statespace.inputs.plate_stiffness`).
    width_std, D_std : float, optional
        Standard errors (independent inputs; when ``D`` was computed from
        ``thickness``, use :func:`racquet_measurement`, which counts the
        thickness's share of both once).
    thickness : float, optional
        Strip thickness t (m), ``>= 0``.
    thickness_std : float, optional
        Its standard error.
    criterion : {"energy", "paper"}
        Adhesion criterion at the front (default the energy release rate).
    width_measured : {"outer", "centreline"}
        Which width ``width_W`` is.
    strip_width, strip_width_std : float, optional
        The strip's width w (m) and its error: ``G_c_per_length = G_c w`` (J/m).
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
    Df = check_positive("D", D)
    t = 0.0 if thickness is None else check_std("thickness", thickness)
    w = None if strip_width is None else check_positive("strip_width", strip_width)
    sig = {"width_W": check_std("width_std", width_std), "D": check_std("D_std", D_std),
           "thickness": check_std("thickness_std", thickness_std)}
    sol = _factor_root(W, t, criterion, width_measured, mesh, tolerance)
    return _result(W, Df, t, sol, width_measured == "outer", {"D": 1.0 / Df}, {"width_W": -2.0 / W, "D": 1.0 / Df,
                   "thickness": 0.0}, sig, criterion, width_measured, w, check_std("strip_width_std", strip_width_std),
                   _other(W, Df, t, criterion, width_measured, mesh, tolerance))


def racquet_measurement(width_W: float, thickness: float, youngs_modulus: float, poisson_ratio: float,
                        strip_width: float | None = None, *, width_std: float = 0.0, thickness_std: float = 0.0,
                        youngs_modulus_std: float = 0.0, poisson_ratio_std: float = 0.0,
                        strip_width_std: float = 0.0, criterion: str = DEFAULT_CRITERION,
                        width_measured: str = "outer", mesh: Mesh | None = None,
                        tolerance: Tolerance | None = None) -> RacquetResult:
    """G_c (J/m^2) from a racquet of width ``W`` of a strip of thickness ``t``, Young's modulus ``E``, Poisson ratio ``nu``.

    ``D = E t^3 / (12 (1 - nu^2))`` and ``G_c = D/ell^2`` per unit area
    (J/m^2); with ``strip_width`` also ``G_c_per_length = G_c w`` (J/m, per
    unit length of the front). Then as :func:`racquet_adhesion`, with the
    thickness's share of the error counted through ``D`` and ``ell`` together
    (``d ln G_c/dt = 3/t + 2 c_m'/(W - t c_m')``).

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
        Strip width w (m), for ``G_c_per_length``.
    width_std, thickness_std, youngs_modulus_std, poisson_ratio_std, strip_width_std : float, optional
        Standard errors, >= 0.
    criterion : {"energy", "paper"}
        Adhesion criterion at the front (default the energy release rate).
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
    w = None if strip_width is None else check_positive("strip_width", strip_width)
    if w is None and strip_width_std:
        raise ValueError("strip_width_std needs strip_width")
    sig = {"width_W": check_std("width_std", width_std), "thickness": check_std("thickness_std", thickness_std),
           "youngs_modulus": check_std("youngs_modulus_std", youngs_modulus_std),
           "poisson_ratio": check_std("poisson_ratio_std", poisson_ratio_std)}
    D = plate_stiffness(E, t, nu)
    sol = _factor_root(W, t, criterion, width_measured, mesh, tolerance)
    dlnD = {"thickness": 3.0 / t, "youngs_modulus": 1.0 / E, "poisson_ratio": 2.0 * nu / (1.0 - nu**2)}
    return _result(W, D, t, sol, width_measured == "outer", dlnD, dict(dlnD, width_W=-2.0 / W), sig, criterion,
                   width_measured, w, check_std("strip_width_std", strip_width_std),
                   _other(W, D, t, criterion, width_measured, mesh, tolerance))
