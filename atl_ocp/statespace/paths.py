"""Opening paths in the state space and where an imposed loop ends up (paper Fig. 5).

A loop imposed at ``(delta0, gamma0)`` with thickness ``tau0`` (all in units of
its initial length L0) that is not in equilibrium peels quasi-statically from
its outer tip. After an overhang ``x`` (in units of L0) it sits at
(paper eq. ``quasi_static_path``)::

    delta(x) = (delta0 - x)/(1 - x),  gamma(x) = gamma0 (1 - x)^2,  tau(x) = tau0/(1 - x),

for ``x`` in ``[0, delta0]``; ``gamma (1 - delta)^2 = y0 = gamma0 (1 - delta0)^2`` is
constant along it, so at tau0 = 0 every path is a curve ``gamma = y0/(1 - delta)^2``
(:func:`path_family`); the scaling relation ``2 pi^2/(1 - delta)^2`` is the one
with ``y0 = 2 pi^2`` (:func:`scaling_relation`).

:func:`classify` decides the outcome: "equilibrium" if ``gamma0 >= gamma_c(delta0,
tau0)`` (direct solve), else "overhang" at the first ``x`` where the path reaches
the limiting curve ``gamma_c(delta(x), tau(x))`` as the peel advances, else
"unravel" if it reaches ``delta = 0`` first. Candidates come from the tabulated
family (:mod:`atl_ocp.statespace.gamma_table`) with its local error bound; every decision
near the curve and the crossing itself are made with direct solves.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np
from scipy.optimize import brentq

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.statespace.gamma_table import GammaTable, gamma_c_zero_overlap, load_table, solve_near
from atl_ocp.solving.loop.solve import DEFAULT_MESH, TAU_MAX, LoopSolution, SolveError, Tolerance
from atl_ocp.statespace.opening import (SCALING_Y0, Path, PathOutOfRange, _x_of_delta, check_imposed_state,
                                        opening_path, path_family, path_state, scaling_relation)

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

__all__ = [
    "Path",
    "Outcome",
    "PathOutOfRange",
    "opening_path",
    "path_state",
    "classify",
    "bounding_curve",
    "path_family",
    "scaling_relation",
    "SCALING_Y0",
    "check_imposed_state",
]

#: Largest spacing in delta of the scan along a path.
SCAN_STEP = 0.0025
#: Overlaps below the scan grid at which a late crossing is still looked for.
TAIL_DELTAS = (1e-4, 1e-5)
#: Required agreement of the final state with a direct solve of the curve.
CROSSING_TOL = 1e-7



@dataclass(frozen=True)
class Outcome:
    """Where an imposed loop ends up.

    Parameters
    ----------
    kind : {"equilibrium", "overhang", "unravel"}
        Holds as imposed; peels and settles with an overhang; or opens completely.
    delta0, gamma0, tau0 : float
        Imposed state (units of L0).
    delta, gamma, tau : float or None
        Final state in units of the final loop length: the imposed state for
        "equilibrium", the crossing for "overhang" (exactly on the path),
        ``None`` for "unravel".
    overhang : float or None
        Peeled length x in units of L0 (0 for "equilibrium", ``None`` for "unravel").
    gamma_c : float or None
        gamma_c of a direct solve at the final state (for "unravel" ``None``).
    gamma_c_initial : float
        gamma_c of a direct solve at the imposed state.
    criterion : str
        Adhesion criterion.
    mesh : Mesh
        Mesh of the direct solves.
    tolerance : Tolerance
        Tolerances of the direct solves.
    direct_solves : int
        Number of direct solves the decision took.
    """

    kind: str
    delta0: float
    gamma0: float
    tau0: float
    delta: float | None
    gamma: float | None
    tau: float | None
    overhang: float | None
    gamma_c: float | None
    gamma_c_initial: float
    criterion: str
    mesh: Mesh
    tolerance: Tolerance
    direct_solves: int = 0

    def to_json(self) -> dict:
        """Plain dict: ``kind, delta, gamma, tau, overhang, criterion`` and the rest.

        Returns
        -------
        dict
            JSON-serialisable fields; the mesh as a dict, the tolerance left out.
        """
        return {
            "kind": self.kind,
            "delta": self.delta,
            "gamma": self.gamma,
            "tau": self.tau,
            "overhang": self.overhang,
            "criterion": self.criterion,
            "delta0": self.delta0,
            "gamma0": self.gamma0,
            "tau0": self.tau0,
            "gamma_c": self.gamma_c,
            "gamma_c_initial": self.gamma_c_initial,
            "direct_solves": self.direct_solves,
            "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
        }


class _Direct:
    """Direct solves along one path, each warm-started from the nearest previous one."""

    def __init__(self, delta0, gamma0, tau0, criterion, mesh, tol, first: LoopSolution):
        self.delta0, self.gamma0, self.tau0 = delta0, gamma0, tau0
        self.criterion, self.mesh, self.tol = criterion, mesh, tol
        self.sols: dict[float, LoopSolution] = {0.0: first}
        self.margins: dict[float, float] = {0.0: gamma0 - first.gamma(criterion)}
        self.count = 1

    def solution(self, x: float) -> LoopSolution:
        d, _, t = path_state(x, self.delta0, self.gamma0, self.tau0)
        near = min(self.sols, key=lambda k: abs(k - x))
        try:
            sol = solve_near(d, t, self.sols[near], self.mesh, self.tol)
        except (SolveError, ValueError) as exc:
            raise PathOutOfRange(
                f"no certified loop at overhang x={x:.6g} of the path from delta0={self.delta0:g}, "
                f"gamma0={self.gamma0:g}, tau0={self.tau0:g} (delta={d:.6g}, tau={t:.6g}): {exc}"
            ) from None
        self.count += 1
        self.sols[x] = sol
        return sol

    def f(self, x: float) -> float:
        """gamma along the path minus gamma_c there (>= 0: the state holds)."""
        if x not in self.margins:
            _, g, _ = path_state(x, self.delta0, self.gamma0, self.tau0)
            self.margins[x] = g - self.solution(x).gamma(self.criterion)
        return self.margins[x]


def _scan_grid(delta0: float) -> np.ndarray:
    n = max(2, int(math.ceil(delta0 / SCAN_STEP)) + 1)
    d = np.linspace(delta0, 0.0, n)[1:-1]
    return d


def classify(
    delta0: float,
    gamma0: float,
    tau0: float = 0.0,
    criterion: str = "paper",
    *,
    table: GammaTable | None = None,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    cache_dir: str | os.PathLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> Outcome:
    """Where the imposed state ``(delta0, gamma0)`` of thickness ``tau0`` ends up.

    Parameters
    ----------
    delta0, gamma0, tau0 : float
        Imposed state in units of the initial loop length (see :func:`opening_path`).
    criterion : {"paper", "energy"}
        Adhesion criterion.
    table : GammaTable, optional
        Tabulated gamma_c(delta, tau); by default :func:`~atl_ocp.statespace.gamma_table.load_table`
        (cached on disk; ``cache_dir`` overrides where), loaded only if the
        imposed state is not in equilibrium.
    mesh, tolerance : optional
        Of the direct solves; must match the table's.
    cache_dir : str or path-like, optional
        Directory of the on-disk table cache (used only when ``table`` is
        not given).
    progress : callable, optional
        Passed to the table build if one is needed.

    Returns
    -------
    Outcome
        The outcome and the final state.

    Raises
    ------
    ValueError
        Bad input.
    PathOutOfRange
        The path leaves tau <= 0.2 (or the solvable family) before it is decided.
    SolveError
        The imposed state itself cannot be solved.

    Notes
    -----
    The path is scanned from delta0 towards 0 at spacing :data:`SCAN_STEP`
    in delta with the table. A point whose tabulated margin
    ``gamma - gamma_c`` is below minus the table's local error bound is
    below the curve; any other point is checked by a direct solve. The first
    point found at or above the curve brackets the crossing with the last one
    below, and :func:`scipy.optimize.brentq` on direct solves refines it. The
    scan resolves crossings separated by more than its spacing; below its last
    point (delta = SCAN_STEP) it also checks the overlaps :data:`TAIL_DELTAS`.

    Along a path ``delta < max_overlap(tau)`` holds for every x if it holds at
    x = 0 (``2 (delta0 - x) < 1 - x - tau0`` follows from ``2 delta0 < 1 - tau0``),
    so the only way out of the solvable range is ``tau`` reaching 0.2 (or the
    family of solutions ending); both raise :class:`PathOutOfRange` unless the
    crossing came first.
    """
    delta0, gamma0, tau0 = check_imposed_state(delta0, gamma0, tau0)
    if criterion not in ("paper", "energy"):
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")
    mesh = mesh or (table.mesh if table is not None else DEFAULT_MESH)
    tol = tolerance or (table.tolerance if table is not None else Tolerance())
    sol0 = solve_near(delta0, tau0, None, mesh, tol)
    gc0 = sol0.gamma(criterion)
    common = dict(delta0=delta0, gamma0=gamma0, tau0=tau0, criterion=criterion, mesh=mesh, tolerance=tol,
                  gamma_c_initial=gc0)
    if gamma0 >= gc0:
        return Outcome("equilibrium", delta=delta0, gamma=gamma0, tau=tau0, overhang=0.0, gamma_c=gc0,
                       direct_solves=1, **common)
    if table is None:
        table = load_table(criterion, mesh=mesh, tolerance=tol, cache_dir=cache_dir, progress=progress)
    elif table.criterion != criterion or table.mesh != mesh or table.tolerance != tol:
        raise ValueError(
            f"table is for criterion {table.criterion!r}, mesh {table.mesh}, tolerance {table.tolerance}; "
            f"asked for {criterion!r}, {mesh}, {tol}")
    direct = _Direct(delta0, gamma0, tau0, criterion, mesh, tol, sol0)
    x_tau = 1.0 - tau0 / TAU_MAX if tau0 > 0 else math.inf

    deltas = np.concatenate([_scan_grid(delta0), [d for d in TAIL_DELTAS if d < min(delta0, SCAN_STEP)]])
    xs = _x_of_delta(deltas, delta0)
    d_p, g_p, t_p = path_state(xs, delta0, gamma0, tau0)
    g_tab = table.gamma(d_p, t_p)
    bound = table.error_bound_at(d_p, t_p)

    x_neg = 0.0  # last overhang known (direct) or bounded (table) to be below the curve
    x_neg_direct = 0.0
    for k, x in enumerate(xs):
        if x > x_tau:
            raise PathOutOfRange(
                f"the path from delta0={delta0:g}, gamma0={gamma0:g}, tau0={tau0:g} reaches tau=0.2 "
                f"(the solver's limit) at overhang x={x_tau:.6g} before meeting the limiting curve")
        margin = g_p[k] - g_tab[k]
        if np.isfinite(margin) and margin < -max(bound[k], 1e-9) and deltas[k] > min(TAIL_DELTAS):
            x_neg = float(x)
            continue
        fx = direct.f(float(x))
        if fx >= 0.0:
            lo = x_neg
            if lo != x_neg_direct and direct.f(lo) >= 0.0:
                # the table's bound failed between lo and the last direct check: scan that stretch directly
                lo, hi = _first_crossing_direct(direct, x_neg_direct, lo)
            else:
                hi = float(x)
            return _overhang(direct, lo, hi, common)
        x_neg = x_neg_direct = float(x)
    # the path reaches delta = 0 below the curve
    g_end = gamma0 * (1 - delta0) ** 2
    t_end = tau0 / (1 - delta0)
    if t_end > TAU_MAX:
        raise PathOutOfRange(
            f"the path from delta0={delta0:g}, gamma0={gamma0:g}, tau0={tau0:g} reaches tau=0.2 at "
            f"overhang x={x_tau:.6g}; its end (tau={t_end:.4g}) is outside the solvable range")
    g0_end = table.gamma_zero(t_end)
    if np.isfinite(g0_end) and g_end >= g0_end:
        # crossing below the smallest overlap solved: report it at that overlap, where the solve is exact
        raise PathOutOfRange(
            f"the path from delta0={delta0:g}, gamma0={gamma0:g}, tau0={tau0:g} meets the curve below "
            f"delta={min(TAIL_DELTAS):g} (end value {g_end:.9g} vs gamma_c(0)={g0_end:.9g}); not resolved")
    return Outcome("unravel", delta=None, gamma=None, tau=None, overhang=None, gamma_c=None,
                   direct_solves=direct.count, **common)


def _first_crossing_direct(direct: _Direct, a: float, b: float, n: int = 16) -> tuple[float, float]:
    """Bracket of the first sign change of the direct margin on [a, b] (f(a) < 0 <= f(b))."""
    grid = np.linspace(a, b, n + 1)
    prev = a
    for x in grid[1:]:
        if direct.f(float(x)) >= 0.0:
            return prev, float(x)
        prev = float(x)
    return prev, b  # pragma: no cover - f(b) >= 0 was established by the caller


def _overhang(direct: _Direct, lo: float, hi: float, common: dict) -> Outcome:
    if direct.f(lo) >= 0.0:  # pragma: no cover - lo is below the curve by construction
        raise RuntimeError("crossing bracket lost its lower end")
    x_star = brentq(direct.f, lo, hi, xtol=1e-14, rtol=1e-14, maxiter=200)
    d, g, t = path_state(x_star, direct.delta0, direct.gamma0, direct.tau0)
    sol = direct.solution(x_star)
    gc = sol.gamma(direct.criterion)
    if abs(g - gc) > CROSSING_TOL * max(1.0, abs(g)):
        raise SolveError(d, t, "crossing not converged", abs(g - gc),
                         f"path gamma {g:.12g} vs direct gamma_c {gc:.12g}")
    return Outcome("overhang", delta=d, gamma=g, tau=t, overhang=float(x_star), gamma_c=gc,
                   direct_solves=direct.count, **common)


def bounding_curve(
    delta: ArrayLike,
    tau0: float = 0.0,
    criterion: str = "paper",
    *,
    table: GammaTable | None = None,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> float | np.ndarray:
    """The imposed states whose path ends exactly on the limiting curve at delta = 0.

    ``gamma_b(delta0) = gamma_c(0, tau0/(1 - delta0)) / (1 - delta0)^2``: the path
    from ``(delta0, gamma_b)`` reaches delta = 0 (where its thickness is
    ``tau0/(1 - delta0)``) with ``gamma = gamma_c(0, .)``. At tau0 = 0 this is
    ``gamma_c(0)/(1 - delta)^2`` with ``gamma_c(0)`` extrapolated from solves
    (:func:`~atl_ocp.statespace.gamma_table.gamma_c_zero_overlap`); 3 pi^2/2 for the paper's
    criterion. States below it unravel wherever the curve's
    ``gamma_c (1 - delta)^2`` exceeds its delta -> 0 value (check with
    :func:`classify`; at tau = 0 the paper's curve does so on all of (0, 1/2)).

    Parameters
    ----------
    delta : float or array_like
        Imposed overlaps delta0.
    tau0 : float, optional
        Imposed thickness (units of L0).
    criterion : {"paper", "energy"}, optional
        Adhesion criterion.
    table : GammaTable, optional
        Tabulated gamma_c(delta, tau); by default
        :func:`~atl_ocp.statespace.gamma_table.load_table` (not needed at tau0 = 0).
    mesh, tolerance : optional
        Of the solves (and of the table loaded).
    cache_dir : str or path-like, optional
        Directory of the on-disk table cache.

    Returns
    -------
    float or ndarray
        gamma_b at ``delta`` (shape of ``delta``); ``nan`` where
        ``tau0/(1 - delta)`` leaves the table.
    """
    d = np.asarray(delta, float)
    if tau0 == 0.0 and table is None:
        g0, _ = gamma_c_zero_overlap(0.0, criterion, mesh=mesh, tolerance=tolerance)
        out = g0 / (1.0 - d) ** 2
    else:
        table = table or load_table(criterion, mesh=mesh, tolerance=tolerance, cache_dir=cache_dir)
        t_end = tau0 / (1.0 - d)
        g0 = np.array([table.gamma_zero(float(t)) if t <= table.taus[-1] else np.nan for t in np.ravel(t_end)])
        out = g0.reshape(d.shape) / (1.0 - d) ** 2
    return float(out) if np.ndim(out) == 0 else out
