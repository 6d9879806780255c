"""The loop's fold curve in (delta, tau): where the family of equilibria at each thickness turns back.

:func:`trace_fold_curve` finds the fold of the family in ``delta`` at
``tau_start`` by pseudo-arclength exploration, then continues the fold in
``tau`` with the layer's minimally extended system
(:func:`atl_ocp.ocp.folds.fold_curve`). When a point's fine-grid residual
rises above tolerance (thicker strips curve more sharply near the fold), the
curve is carried on a mesh with twice the intervals, up to ``refine`` times.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.engine import follow
from atl_ocp.ocp.folds import fold_curve
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.physics import loop as model
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solve import DEFAULT_MESH, TAU_MAX, SolveError, check_inputs, max_overlap, solve_loop

__all__ = ["LoopFoldCurve", "trace_fold_curve"]


@dataclass(frozen=True)
class LoopFoldCurve:
    """The fold curve of the loop in the (delta, tau) plane.

    Attributes
    ----------
    delta, tau : ndarray, shape (m,)
        Fold points: at thickness ``tau[i]`` the family of equilibria turns
        back in the overlap at ``delta[i]``.
    gamma : ndarray, shape (m,)
        The paper's gamma_c at each fold (the energy criterion diverges at a fold).
    s1, s2, H_C : ndarray, shape (m,)
        The fold loops' free boundaries and Hamiltonian.
    beyond_cap : ndarray of bool, shape (m,)
        Whether the fold lies at or beyond the public cap ``(1 - tau)/2``.
    residual : ndarray, shape (m,)
        Certificate of each point.
    intervals : ndarray of int, shape (m,)
        Mesh intervals of each point (the mesh is refined along the curve).
    end : str
        Why the curve ends.
    turning_tau : tuple of float
        Thicknesses where the curve turns back in tau (cusps).
    start : int
        Index of the fold found at ``tau_start``; the curve was followed both
        ways from it (the points before it are towards thinner strips).
    mesh : Mesh
        The starting mesh.
    tolerance : Tolerance
        The tolerances every point satisfies.
    elapsed : float
        Wall time in seconds.
    """

    delta: np.ndarray
    tau: np.ndarray
    gamma: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    H_C: np.ndarray
    beyond_cap: np.ndarray
    residual: np.ndarray
    intervals: np.ndarray
    end: str
    turning_tau: tuple
    start: int
    mesh: Mesh
    tolerance: Tolerance
    elapsed: float

    def __len__(self) -> int:
        return len(self.delta)


def _one_way(P, w, p, tol, tau_max, refine, direction):
    """The fold curve from the fold point ``(w, p)`` in one direction of tau, refining the mesh where it is lost.

    Returns ``(rows, turning taus, why it ends)``; each row ``(delta, tau, w, residual, problem)``.
    """
    from atl_ocp.ocp.solve import solve as solve_point

    rows, turns, end = [], [], ""
    for level in range(refine + 1):
        fc = fold_curve(P, w, p, "delta", "tau", j_max=tau_max, j_min=0.0, tolerance=tol, direction=direction)
        first = 1 if rows else 0  # the restart point repeats the last point of the coarser mesh
        for i in range(first, len(fc.values)):
            rows.append((fc.values[i, 0], fc.values[i, 1], fc.w[i], fc.residual[i], P))
        turns += [float(v[1]) for v in fc.turning_values]
        end = fc.end
        # a loss of certification or of convergence may be the mesh's: go on from the last point on a finer one
        if not fc.end.startswith("loss of") or level == refine:
            break
        finer = loop_problem(P.mesh.refined(2))
        w = finer.transfer(P, fc.w[-1])
        p = tuple(fc.values[-1])
        try:
            w = solve_point(finer, p, w, tolerance=tol).w
        except Exception as exc:  # noqa: BLE001  the curve ends where the finer mesh cannot carry it
            end += f"; the refined mesh {finer.mesh.intervals} x {finer.mesh.degree} failed: {exc}"
            break
        P = finer
        if len(fc.values) >= 2:  # go on the way the curve was going
            direction = 1 if fc.values[-1, 1] >= fc.values[-2, 1] else -1
    return rows, turns, end


def trace_fold_curve(tau_start: float = 0.021, tau_max: float = TAU_MAX, *, mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None, refine: int = 2, delta_start: float = 0.3) -> LoopFoldCurve:
    """Trace the loop's fold curve in (delta, tau) both ways from the fold at ``tau_start`` until it ends.

    Parameters
    ----------
    tau_start : float, optional
        Thickness at which the fold is first found (the family must fold
        there before delta = 1/2; at tau = 0 it does not).
    tau_max : float, optional
        Largest thickness (default :data:`~atl_ocp.solving.loop.solve.TAU_MAX`).
    mesh : Mesh, optional
        Starting discretisation.
    tolerance : Tolerance, optional
        Convergence and certification.
    refine : int, optional
        How many times the mesh may be doubled along the curve (0 to 4).
    delta_start : float, optional
        Overlap of the loop solved cold at ``tau_start`` before exploring.

    Returns
    -------
    LoopFoldCurve

    Raises
    ------
    ValueError
        If an input is out of range.
    SolveError
        If the family at ``tau_start`` has no fold.
    """
    delta_start, tau_start = check_inputs(delta_start, tau_start)
    if not (isinstance(refine, int) and 0 <= refine <= 4):
        raise ValueError(f"refine must be an integer in [0, 4], got {refine!r}")
    if not (math.isfinite(tau_max) and tau_start < tau_max <= TAU_MAX):
        raise ValueError(f"tau_max must be in (tau_start, {TAU_MAX}], got {tau_max!r}")
    t0 = time.perf_counter()
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    P = loop_problem(mesh)
    sol = solve_loop(delta_start, tau_start, mesh=mesh, tolerance=tol)
    from atl_ocp.solving.loop.continuation import loop_start

    ex = follow(P, loop_start(sol), "delta", method="arclength", bounds=(-math.inf, 0.5 - 1e-6), tolerance=tol,
                stop_at_fold=True, land=False)
    if not ex.folds:
        why = "no fold before delta = 1/2" if ex.stopped_by == "bounds" else ex.end
        raise SolveError(delta_start, tau_start, "no fold", math.nan,
                         f"the family at tau={tau_start:g} has no fold before delta=1/2 ({why})")
    d, w = ex.folds[0].value, ex.folds[0].w
    # both ways from the start: down in tau (towards delta -> 1/2) and up (through the cusp and on)
    down, _, end_down = _one_way(P, w, (d, tau_start), tol, tau_max, refine, -1)
    up, turns, end = _one_way(P, w, (d, tau_start), tol, tau_max, refine, 1)
    rows = down[:0:-1] + up
    end = f"{end}; towards thinner strips: {end_down}"
    d_arr = np.array([r[0] for r in rows])
    t_arr = np.array([r[1] for r in rows])

    def field(f):
        return np.array([f(r[4], r[2]) for r in rows])

    uA = field(lambda Q, wv: wv[Q.A.last.start + 5])
    uB = field(lambda Q, wv: wv[Q.B.first.start + 5])
    return LoopFoldCurve(
        delta=d_arr, tau=t_arr, gamma=np.asarray(model.gamma_paper(uA, uB), dtype=float),
        s1=field(lambda Q, wv: wv[Q.index.s1]), s2=field(lambda Q, wv: wv[Q.index.s2]),
        H_C=field(lambda Q, wv: wv[Q.index.H_C]),
        beyond_cap=np.array([dd >= max_overlap(tt) for dd, tt in zip(d_arr, t_arr)]),
        residual=np.array([r[3] for r in rows]), intervals=np.array([r[4].mesh.intervals for r in rows]),
        end=end, start=len(down) - 1, turning_tau=tuple(turns), mesh=mesh, tolerance=tol, elapsed=time.perf_counter() - t0)
