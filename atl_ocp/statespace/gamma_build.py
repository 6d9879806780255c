"""Building the gamma_c(delta, tau) table: warm-started sweeps of solve_loop per thickness row.

See :mod:`atl_ocp.statespace.gamma_table` for what the table is and how it is cached.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.solve import DEFAULT_MESH, LoopSolution, SolveError, Tolerance, solve_loop
from atl_ocp.statespace.gamma_data import GammaTable, TableSpec, _check_criterion

__all__ = ["build_table", "gamma_c_zero_overlap", "solve_near", "ZERO_LIMIT_DELTAS"]

#: Overlaps at which a row's limit delta -> 0 is extrapolated (cubic through the four).
ZERO_LIMIT_DELTAS = (0.00025, 0.0005, 0.001, 0.002)


def solve_near(delta: float, tau: float, guess: LoopSolution | None, mesh: Mesh, tolerance: Tolerance) -> LoopSolution:
    """Solve at ``(delta, tau)`` warm-started from ``guess``; cold start if that fails.

    Parameters
    ----------
    delta, tau : float
        Overlap and thickness.
    guess : LoopSolution or None
        Warm start; ``None`` for a cold start only.
    mesh : Mesh
        Discretisation.
    tolerance : Tolerance
        Convergence and certification tolerances.

    Returns
    -------
    LoopSolution

    Raises
    ------
    SolveError
        If the cold start fails too.
    """
    if guess is not None:
        try:
            return solve_loop(delta, tau, guess=guess, mesh=mesh, tolerance=tolerance)
        except SolveError:
            pass
    return solve_loop(delta, tau, mesh=mesh, tolerance=tolerance)


def gamma_c_zero_overlap(
    tau: float = 0.0,
    criterion: str = "paper",
    *,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    guess: LoopSolution | None = None,
) -> tuple[float, float]:
    """The limit of gamma_c(delta, tau) as delta -> 0, extrapolated from solves.

    Solves at the overlaps :data:`ZERO_LIMIT_DELTAS` and evaluates at 0 the
    cubic through them. The error estimate is the difference from the
    quadratic through the first three.

    Parameters
    ----------
    tau : float, optional
        Thickness.
    criterion : {"paper", "energy"}, optional
        Adhesion criterion.
    mesh, tolerance : optional
        Of the solves (defaults :data:`~atl_ocp.solving.loop.solve.DEFAULT_MESH` and
        :class:`~atl_ocp.solving.loop.solve.Tolerance` ``()``).
    guess : LoopSolution, optional
        Warm start of the first solve (at the largest of the overlaps).

    Returns
    -------
    gamma0 : float
        The extrapolated gamma_c(0, tau).
    error : float
        Its error estimate.

    Raises
    ------
    SolveError
        If a solve fails.
    """
    mesh = mesh or DEFAULT_MESH
    tolerance = tolerance or Tolerance()
    d = np.asarray(ZERO_LIMIT_DELTAS)
    g = np.empty(len(d))
    sol = guess
    for i in range(len(d) - 1, -1, -1):
        sol = solve_near(float(d[i]), tau, sol, mesh, tolerance)
        g[i] = sol.gamma(criterion)
    cubic = float(np.polyval(np.polyfit(d, g, 3), 0.0))
    quad = float(np.polyval(np.polyfit(d[:3], g[:3], 2), 0.0))
    return cubic, abs(cubic - quad)



def _sweep_row(tau, nodes, start_guess, criterion, mesh, tol):
    """Solve a row of nodes upward from a start index; returns (solved deltas, gammas, sols)."""
    # start near delta = 0.05, sweep up to the end of the family, then down
    i0 = int(np.argmin(np.abs(nodes - 0.05)))
    sol0 = solve_near(float(nodes[i0]), tau, start_guess, mesh, tol)
    found = {i0: sol0}
    prev = sol0
    for i in range(i0 + 1, len(nodes)):
        sol = _advance(prev, float(nodes[i]), tau, mesh, tol)
        if sol is None:
            break
        found[i] = prev = sol
    prev = sol0
    for i in range(i0 - 1, -1, -1):
        sol = _advance(prev, float(nodes[i]), tau, mesh, tol)
        if sol is None:
            raise SolveError(float(nodes[i]), tau, "sweep failed", math.nan, "gamma table: small-overlap sweep")
        found[i] = prev = sol
    keys = sorted(found)
    if keys != list(range(keys[0], keys[-1] + 1)):  # pragma: no cover - sweeps are contiguous
        raise RuntimeError("gamma table: non-contiguous row")
    d = np.array([nodes[k] for k in keys])
    g = np.array([found[k].gamma(criterion) for k in keys])
    return d, g, found[i0]


def _advance(prev: LoopSolution, delta: float, tau: float, mesh: Mesh, tol: Tolerance) -> LoopSolution | None:
    """Warm-started step to ``delta``, halving the step up to three times; ``None`` if it fails."""
    for parts in (1, 2, 4, 8):
        sol, ok = prev, True
        for k in range(1, parts + 1):
            d = prev.delta + (delta - prev.delta) * k / parts
            try:
                sol = solve_loop(d, tau, guess=sol, mesh=mesh, tolerance=tol)
            except (SolveError, ValueError):
                ok = False
                break
        if ok:
            return sol
    return None


def build_table(
    criterion: str = "paper",
    *,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    spec: TableSpec | None = None,
    progress: Callable[[str], None] | None = None,
) -> GammaTable:
    """Trace gamma_c(delta, tau) on the grid of ``spec`` and check it against direct solves.

    Parameters
    ----------
    criterion : {"paper", "energy"}
        Adhesion criterion (:meth:`~atl_ocp.solving.loop.solve.LoopSolution.gamma`).
    mesh, tolerance : optional
        Passed to every :func:`~atl_ocp.solving.loop.solve.solve_loop`.
    spec : TableSpec, optional
        Grid; the default covers tau in [0, 0.2].
    progress : callable, optional
        Called with a short message after each row.

    Returns
    -------
    GammaTable

    Raises
    ------
    ValueError
        If ``criterion`` is neither ``"paper"`` nor ``"energy"``.
    SolveError
        If a row cannot be solved down to its smallest overlap.
    """
    from atl_ocp import __version__

    criterion = _check_criterion(criterion)
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    spec = spec or TableSpec()
    t0 = time.perf_counter()
    taus = spec.taus()
    row_d, row_g, g0_err, dmax = [], [], [], []
    guess = None
    for tau in taus:
        nodes = spec.deltas(float(tau))
        d, g, guess = _sweep_row(float(tau), nodes, guess, criterion, mesh, tol)
        g0, e0 = gamma_c_zero_overlap(float(tau), criterion, mesh=mesh, tolerance=tol, guess=guess)
        row_d.append(np.concatenate([[0.0], d]))
        row_g.append(np.concatenate([[g0], g]))
        g0_err.append(e0)
        dmax.append(float(d[-1]))
        if progress:
            progress(f"tau={tau:g}: {len(d)} solves, delta up to {d[-1]:g}")
    table = GammaTable(
        criterion=criterion, mesh=mesh, tolerance=tol, version=__version__, spec=spec, taus=taus,
        row_deltas=tuple(row_d), row_gammas=tuple(row_g), gamma0_error=np.asarray(g0_err),
        delta_max=np.asarray(dmax), check_delta=np.array([]), check_tau=np.array([]),
        check_error=np.array([]), error_bound=math.nan,
    )
    cd, ct, ce = _check(table, mesh, tol)
    bound = 2.0 * float(np.max(ce)) if ce.size else math.nan
    return GammaTable(
        criterion=criterion, mesh=mesh, tolerance=tol, version=__version__, spec=spec, taus=taus,
        row_deltas=tuple(row_d), row_gammas=tuple(row_g), gamma0_error=np.asarray(g0_err),
        delta_max=np.asarray(dmax), check_delta=cd, check_tau=ct, check_error=ce, error_bound=bound,
        build_time=time.perf_counter() - t0,
    )


def _check_points(table: GammaTable) -> list[tuple[float, np.ndarray]]:
    """Check rows (tau midway between rows, or the single row) and their deltas."""
    taus = table.taus
    rows = [float(0.5 * (a + b)) for a, b in zip(taus[:-1], taus[1:])] if len(taus) > 1 else [float(taus[0])]
    out = []
    for tau in rows:
        top = table.delta_limit(tau)
        nodes = table.spec.deltas(tau)
        nodes = nodes[nodes <= top]
        mids = 0.5 * (nodes[:-1] + nodes[1:])
        small = mids[mids < table.spec.delta_step]
        regular = mids[mids >= table.spec.delta_step][::2]
        out.append((tau, np.concatenate([small, regular])))
    return out


def _check(table: GammaTable, mesh: Mesh, tol: Tolerance):
    cd, ct, ce = [], [], []
    for tau, deltas in _check_points(table):
        if deltas.size == 0:
            continue
        i0 = int(np.argmin(np.abs(deltas - 0.05)))  # start near 0.05 as the rows do
        done = {i0: solve_near(float(deltas[i0]), tau, None, mesh, tol)}
        for rng in (range(i0 + 1, len(deltas)), range(i0 - 1, -1, -1)):
            prev = done[i0]
            for i in rng:
                s = _advance(prev, float(deltas[i]), tau, mesh, tol)
                if s is None:
                    break
                done[i] = prev = s
        for i, s in done.items():
            g_tab = table.gamma(float(deltas[i]), tau)
            if np.isfinite(g_tab):
                cd.append(float(deltas[i]))
                ct.append(tau)
                ce.append(abs(g_tab - s.gamma(table.criterion)))
    return np.asarray(cd), np.asarray(ct), np.asarray(ce)

