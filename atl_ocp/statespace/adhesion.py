"""The adhesion energy G_c from measurements (SI units).

The critical overlap ``Delta_min`` of a loop of length ``L`` and thickness
``t`` (the overlap at which it is just held; "the smallest overlap that
holds" of MODEL.md) sits on the limiting curve, so (MODEL.md, "Measuring G_c")::

    G_c = gamma_c(Delta_min/L, t/L) K / L^2,   K = E w t^3 / (12 (1 - nu^2)).

:func:`adhesion_energy` computes it with a direct solve and propagates the
standard errors of the six inputs to first order (partial derivatives of
gamma_c by central differences of direct solves) and, optionally, by Monte
Carlo (gamma_c of each sample from the tabulated family of
:mod:`atl_ocp.statespace.gamma_table`). :func:`racquet_adhesion` and
:func:`racquet_measurement` (from :mod:`atl_ocp.statespace.racquet`) are the
racquet test: ``W = c(t/ell) ell`` with ``ell = sqrt(K/G_c)`` and the factor
``c`` solved (Glassmaker and Hui's fixed ``1.25`` reported beside it).
:func:`critical_overlap` goes the other way (the critical overlap for a given
G_c). Note that in the model gamma_c grows with delta, so at a fixed loop
length the overlaps *below* the critical one hold and those above it peel
back (see :func:`critical_overlap`).
"""

from __future__ import annotations

import math
import os
from typing import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.statespace.inputs import bending_stiffness, check_poisson_ratio, check_positive, check_std
from atl_ocp.statespace.racquet import RACQUET_FACTOR, RacquetResult, racquet_adhesion, racquet_measurement
from atl_ocp.statespace.gamma_table import GammaTable, load_table, solve_near
from atl_ocp.solving.loop.solve import DEFAULT_MESH, TAU_MAX, LoopSolution, Tolerance, max_overlap

__all__ = [
    "AdhesionResult",
    "RacquetResult",
    "adhesion_energy",
    "racquet_adhesion",
    "racquet_measurement",
    "bending_stiffness",
    "critical_overlap",
    "RACQUET_FACTOR",
    "gamma_partials",
]

#: Fewest Monte Carlo samples accepted (a standard deviation needs many).
MC_MIN_SAMPLES = 100
#: Largest fraction of Monte Carlo samples that may fall outside the model's range;
#: beyond it the Monte Carlo estimate is truncated, hence biased, and is refused.
MC_MAX_REJECTED = 0.01

#: Step in delta and tau of the central differences of gamma_c.
FD_STEP = 1e-4

_INPUTS = ("length", "thickness", "width", "youngs_modulus", "poisson_ratio", "min_overlap")


def _check_geometry(length: float, thickness: float, min_overlap: float) -> tuple[float, float]:
    tau = thickness / length
    if tau > TAU_MAX:
        raise ValueError(f"thickness/length must be at most {TAU_MAX}, got t/L = {tau:.6g}")
    delta = min_overlap / length
    if not delta < max_overlap(tau):
        raise ValueError(
            f"min_overlap must be below (length - thickness)/2 = {0.5 * (length - thickness):.6g} m "
            f"(overlap below half the loop), got {min_overlap:.6g} m")
    return delta, tau


@dataclass(frozen=True)
class AdhesionResult:
    """G_c deduced from the critical overlap of a loop.

    Attributes
    ----------
    K, K_std : float
        Bending stiffness (N m^2) and its first-order standard error.
    delta, tau : float
        ``Delta_min/L`` and ``t/L``.
    gamma_c : float
        Critical adhesion strength at ``(delta, tau)`` (direct solve).
    dgamma_ddelta, dgamma_dtau : float
        Its partial derivatives (central differences of direct solves).
    G_c, G_c_std : float
        Adhesion energy (J/m^2) and its first-order standard error.
    G_c_std_mc : float
        Monte Carlo standard deviation of G_c (``nan`` if not run).
    G_c_mean_mc : float
        Monte Carlo mean of G_c (``nan`` if not run).
    mc_samples, mc_rejected : int
        Samples drawn; samples outside the valid range (not counted).
    contributions : dict
        Each input's share ``(dG/dx sigma_x)`` of the first-order error.
    criterion : str
    mesh : Mesh
    tolerance : Tolerance
    """

    K: float
    K_std: float
    delta: float
    tau: float
    gamma_c: float
    dgamma_ddelta: float
    dgamma_dtau: float
    G_c: float
    G_c_std: float
    G_c_std_mc: float
    G_c_mean_mc: float
    mc_samples: int
    mc_rejected: int
    contributions: dict = field(repr=False)
    criterion: str = "paper"
    mesh: Mesh = DEFAULT_MESH
    tolerance: Tolerance = Tolerance()

    def to_json(self) -> dict:
        """Plain dict with keys ``K, gamma_c, G_c, G_c_std, criterion`` and the rest.

        Returns
        -------
        dict
            JSON-serialisable; Monte Carlo values are ``None`` when not run.
        """
        return {
            "K": self.K, "gamma_c": self.gamma_c, "G_c": self.G_c, "G_c_std": self.G_c_std,
            "criterion": self.criterion, "K_std": self.K_std, "delta": self.delta, "tau": self.tau,
            "dgamma_ddelta": self.dgamma_ddelta, "dgamma_dtau": self.dgamma_dtau,
            "G_c_std_mc": None if math.isnan(self.G_c_std_mc) else self.G_c_std_mc,
            "G_c_mean_mc": None if math.isnan(self.G_c_mean_mc) else self.G_c_mean_mc,
            "mc_samples": self.mc_samples, "mc_rejected": self.mc_rejected,
            "contributions": dict(self.contributions),
            "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
        }


def gamma_partials(
    delta: float, tau: float, criterion: str, solution: LoopSolution, mesh: Mesh, tolerance: Tolerance
) -> tuple[float, float]:
    """Partial derivatives of gamma_c(delta, tau) by central differences of direct solves.

    The step is :data:`FD_STEP` in each variable (in delta at most half the
    distance to 0 and to the largest overlap). Near the edges of tau's range
    the difference in tau is one-sided, of second order. Each solve is
    warm-started from ``solution``.

    Parameters
    ----------
    delta, tau : float
        The point, inside the model's range.
    criterion : {"paper", "energy"}
        Which gamma_c (:meth:`~atl_ocp.solving.loop.solve.LoopSolution.gamma`).
    solution : LoopSolution
        The loop solved at ``(delta, tau)``.
    mesh : Mesh
    tolerance : Tolerance
        Of the solves.

    Returns
    -------
    (float, float)
        ``d gamma_c / d delta`` and ``d gamma_c / d tau``.

    Raises
    ------
    SolveError
        If a neighbouring loop cannot be solved.
    """
    sol, tol = solution, tolerance
    h = FD_STEP
    hd = min(h, 0.5 * delta, 0.5 * (max_overlap(tau) - delta))
    gp = solve_near(delta + hd, tau, sol, mesh, tol).gamma(criterion)
    gm = solve_near(delta - hd, tau, sol, mesh, tol).gamma(criterion)
    gd = (gp - gm) / (2 * hd)
    g0 = sol.gamma(criterion)
    if h <= tau and tau + h <= TAU_MAX and delta < max_overlap(tau + h):  # central
        gt = (solve_near(delta, tau + h, sol, mesh, tol).gamma(criterion)
              - solve_near(delta, tau - h, sol, mesh, tol).gamma(criterion)) / (2 * h)
    elif tau < h:  # forward, second order (tau = 0 is the edge of the range)
        g1 = solve_near(delta, tau + h, sol, mesh, tol).gamma(criterion)
        g2 = solve_near(delta, tau + 2 * h, sol, mesh, tol).gamma(criterion)
        gt = (-3 * g0 + 4 * g1 - g2) / (2 * h)
    else:  # backward, second order
        g1 = solve_near(delta, tau - h, sol, mesh, tol).gamma(criterion)
        g2 = solve_near(delta, tau - 2 * h, sol, mesh, tol).gamma(criterion)
        gt = (3 * g0 - 4 * g1 + g2) / (2 * h)
    return float(gd), float(gt)


def adhesion_energy(
    length: float,
    thickness: float,
    width: float,
    youngs_modulus: float,
    poisson_ratio: float,
    min_overlap: float,
    criterion: str = "paper",
    *,
    length_std: float = 0.0,
    thickness_std: float = 0.0,
    width_std: float = 0.0,
    youngs_modulus_std: float = 0.0,
    poisson_ratio_std: float = 0.0,
    min_overlap_std: float = 0.0,
    mc_samples: int = 0,
    seed: int = 0,
    table: GammaTable | None = None,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> AdhesionResult:
    """G_c (J/m^2) from the critical overlap of a loop (on the limiting curve).

    Parameters
    ----------
    length : float
        Strip length inside the loop L (m).
    thickness, width : float
        Strip thickness t and width w (m).
    youngs_modulus : float
        E (Pa).
    poisson_ratio : float
        nu in (-1, 0.5].
    min_overlap : float
        Critical overlap Delta_min (m), on the limiting curve, below ``(L - t)/2``.
    criterion : {"paper", "energy"}
        Adhesion criterion.
    length_std, ..., min_overlap_std : float, optional
        Standard errors of the inputs (same units), >= 0.
    mc_samples : int, optional
        Monte Carlo samples (0: none). Inputs are drawn independently and
        normally; gamma_c of each sample comes from the gamma_c table.
    seed : int, optional
        Seed of the Monte Carlo generator.
    table : GammaTable, optional
        Table for the Monte Carlo (default :func:`~atl_ocp.statespace.gamma_table.load_table`).
    mesh, tolerance : optional
        Of the direct solves.
    cache_dir : path, optional
        Cache of the table.
    progress : callable, optional
        Receives one line per table row when the table has to be built.

    Returns
    -------
    AdhesionResult

    Raises
    ------
    ValueError
        If an input is not positive and finite, nu is outside (-1, 0.5],
        t/L > 0.2 or the overlap is not below ``(L - t)/2``.
    """
    if criterion not in ("paper", "energy"):
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")
    L = check_positive("length", length)
    t = check_positive("thickness", thickness)
    w = check_positive("width", width)
    E = check_positive("youngs_modulus", youngs_modulus)
    nu = check_poisson_ratio(poisson_ratio)
    D = check_positive("min_overlap", min_overlap)
    sig = {n: check_std(f"{n}_std", v) for n, v in zip(_INPUTS, (length_std, thickness_std, width_std,
                                                               youngs_modulus_std, poisson_ratio_std, min_overlap_std))}
    if int(mc_samples) < 0 or 0 < int(mc_samples) < MC_MIN_SAMPLES:
        raise ValueError(f"mc_samples must be 0 (no Monte Carlo) or at least {MC_MIN_SAMPLES}, got {mc_samples!r}")
    delta, tau = _check_geometry(L, t, D)
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    sol = solve_near(delta, tau, None, mesh, tol)
    g = sol.gamma(criterion)
    K = bending_stiffness(E, w, t, nu)
    G = g * K / L**2
    gd, gt = gamma_partials(delta, tau, criterion, sol, mesh, tol)
    # first order: d ln G for each input
    dlnG = {
        "length": -2.0 / L + (gd * (-delta / L) + gt * (-tau / L)) / g,
        "thickness": 3.0 / t + gt / (L * g),
        "width": 1.0 / w,
        "youngs_modulus": 1.0 / E,
        "poisson_ratio": 2.0 * nu / (1.0 - nu**2),
        "min_overlap": gd / (L * g),
    }
    contrib = {n: G * dlnG[n] * sig[n] for n in _INPUTS}
    G_std = math.sqrt(sum(c * c for c in contrib.values()))
    dlnK = {"thickness": 3.0 / t, "width": 1.0 / w, "youngs_modulus": 1.0 / E, "poisson_ratio": 2 * nu / (1 - nu**2)}
    K_std = K * math.sqrt(sum((dlnK[n] * sig[n]) ** 2 for n in dlnK))
    mc_std = mc_mean = math.nan
    rejected = 0
    n = int(mc_samples)
    if n > 0:
        rng = np.random.default_rng(seed)
        nominal = dict(zip(_INPUTS, (L, t, w, E, nu, D)))
        s = {k: nominal[k] + sig[k] * rng.standard_normal(n) for k in _INPUTS}
        d_s, t_s = s["min_overlap"] / s["length"], s["thickness"] / s["length"]
        ok = ((s["length"] > 0) & (s["thickness"] > 0) & (s["width"] > 0) & (s["youngs_modulus"] > 0)
              & (np.abs(s["poisson_ratio"]) < 1) & (d_s > 0) & (t_s >= 0) & (t_s <= TAU_MAX)
              & (d_s < 0.5 * (1.0 - t_s)))
        if n - np.count_nonzero(ok) > MC_MAX_REJECTED * n:  # decided before building any table
            rejected = int(n - np.count_nonzero(ok))
            raise ValueError(
                f"Monte Carlo: {rejected} of {n} samples ({100.0 * rejected / n:.1f} %) fall outside the model's range "
                f"(0 < delta < (1 - tau)/2, t/L <= {TAU_MAX:g}): the standard errors are too large to propagate "
                f"(at most {100 * MC_MAX_REJECTED:g} % may be rejected); reduce them or use no Monte Carlo"
            )
        table = table or load_table(criterion, mesh=mesh, tolerance=tol, cache_dir=cache_dir, progress=progress)
        ok &= t_s <= table.taus[-1]
        g_s = np.full(n, np.nan)
        g_s[ok] = table.gamma(d_s[ok], t_s[ok])
        ok &= np.isfinite(g_s)
        rejected = int(n - np.count_nonzero(ok))
        if rejected > MC_MAX_REJECTED * n:
            raise ValueError(
                f"Monte Carlo: {rejected} of {n} samples ({100.0 * rejected / n:.1f} %) fall outside the model's range "
                f"(0 < delta < (1 - tau)/2, t/L <= {table.taus[-1]:g}, a solved gamma_c): the standard errors are too "
                f"large to propagate (at most {100 * MC_MAX_REJECTED:g} % may be rejected); reduce them or use no Monte Carlo"
            )
        K_s = bending_stiffness(s["youngs_modulus"][ok], s["width"][ok], s["thickness"][ok], s["poisson_ratio"][ok])
        G_s = g_s[ok] * K_s / s["length"][ok] ** 2
        if G_s.size >= 2:
            mc_std, mc_mean = float(np.std(G_s, ddof=1)), float(np.mean(G_s))
    return AdhesionResult(
        K=K, K_std=K_std, delta=delta, tau=tau, gamma_c=g, dgamma_ddelta=gd, dgamma_dtau=gt, G_c=G, G_c_std=G_std,
        G_c_std_mc=mc_std, G_c_mean_mc=mc_mean, mc_samples=n, mc_rejected=rejected, contributions=contrib,
        criterion=criterion, mesh=mesh, tolerance=tol,
    )


def critical_overlap(
    G_c: float,
    length: float,
    thickness: float,
    width: float,
    youngs_modulus: float,
    poisson_ratio: float,
    criterion: str = "paper",
    *,
    step: float = 0.005,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
) -> float:
    """The critical overlap (m) for a given G_c: where the limiting curve gamma_c(delta) = G_c L^2/K is first met.

    In the model's state space gamma_c mostly grows with delta from
    gamma_c(0) (a tighter loop pulls harder on its bond), so at fixed L every
    overlap below this one holds and the first ones above it do not; the
    curve is not monotonic (at tau = 0 a local maximum 71.138 near delta =
    0.34 and a minimum 70.902 near 0.37), so for such G_c larger overlaps can
    hold again. This is the overlap
    :func:`adhesion_energy` expects as ``min_overlap`` (the overlap on the
    limiting curve), so the two are inverse to each other. Found by a scan of
    warm-started direct solves at spacing ``step`` from delta = 1e-4 upward
    and :func:`scipy.optimize.brentq` on the first bracket.

    Parameters
    ----------
    G_c : float
        Adhesion energy (J/m^2).
    length : float
        Strip length inside the loop L (m).
    thickness, width : float
        Strip thickness t and width w (m); ``t/L`` at most 0.2.
    youngs_modulus : float
        E (Pa).
    poisson_ratio : float
        nu in (-1, 0.5].
    criterion : {"paper", "energy"}
        Adhesion criterion.
    step : float, optional
        Spacing in delta of the scan for the first bracket.
    mesh, tolerance : optional
        Of the direct solves.

    Returns
    -------
    float
        The critical overlap Delta_min (m).

    Raises
    ------
    ValueError
        Bad input; gamma below gamma_c at delta = 1e-4 (no overlap holds);
        or the curve is not met before (L - t)/2 or the end of the family.
    """
    G = check_positive("G_c", G_c)
    L, t, w, E = (check_positive(n, v) for n, v in (("length", length), ("thickness", thickness), ("width", width),
                                                 ("youngs_modulus", youngs_modulus)))
    nu = check_poisson_ratio(poisson_ratio)
    tau = t / L
    if tau > TAU_MAX:
        raise ValueError(f"thickness/length must be at most {TAU_MAX}, got t/L = {tau:.6g}")
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    gamma = G * L**2 / bending_stiffness(E, w, t, nu)
    sols: dict[float, LoopSolution] = {}

    def f(d: float) -> float:
        if d not in sols:  # once per overlap: brentq re-evaluates the bracket's ends, which must keep their signs
            near = min(sols, key=lambda k: abs(k - d)) if sols else None
            sols[d] = solve_near(d, tau, sols.get(near), mesh, tol)
        return sols[d].gamma(criterion) - gamma

    d_prev = 1e-4
    if f(d_prev) >= 0:
        raise ValueError(f"gamma = G_c L^2/K = {gamma:.6g} is below gamma_c at delta = {d_prev:g}: no overlap holds")
    for d in np.arange(step, max_overlap(tau), step):
        try:
            fd = f(float(d))
        except Exception as exc:  # the family ends: no overlap holds
            raise ValueError(f"gamma = {gamma:.6g} does not meet the limiting curve before the family of loops ends "
                             f"at delta={d:.4g}: {exc}") from None
        if fd >= 0:
            return float(brentq(f, d_prev, float(d), xtol=1e-14, rtol=1e-14)) * L
        d_prev = float(d)
    raise ValueError(f"gamma = G_c L^2/K = {gamma:.6g} does not meet the limiting curve below (L - t)/2")
