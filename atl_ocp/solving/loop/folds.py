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
from atl_ocp.ocp.continuation import ContinuationOptions, explore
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
    mesh: Mesh
    tolerance: Tolerance
    elapsed: float

    def __len__(self) -> int:
        return len(self.delta)


def trace_fold_curve(tau_start: float = 0.021, tau_max: float = TAU_MAX, *, mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None, refine: int = 2, delta_start: float = 0.3) -> LoopFoldCurve:
    """Trace the loop's fold curve in (delta, tau) from ``tau_start`` until it ends.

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
    ex = explore(P, P.newton(), sol.w, (sol.delta, tau_start), 0, ContinuationOptions(), tol, upper=0.5 - 1e-6,
                 upper_reason="no fold before delta = 1/2")
    if not ex.folds:
        raise SolveError(delta_start, tau_start, "no fold", math.nan,
                         f"the family at tau={tau_start:g} has no fold before delta=1/2 ({ex.reason})")
    d, w = ex.folds[0]
    p = (d, tau_start)
    rows, turns = [], []
    end = ""
    for level in range(refine + 1):
        fc = fold_curve(P, w, p, "delta", "tau", j_max=tau_max, tolerance=tol)
        first = 1 if rows else 0  # the restart point repeats the last point of the coarser mesh
        for i in range(first, len(fc.values)):
            rows.append((fc.values[i, 0], fc.values[i, 1], fc.w[i], fc.residual[i], P))
        turns += [float(fc.values[i, 1]) for i in fc.turning_points]
        end = fc.end
        if "certification" not in fc.end or level == refine:
            break
        finer = loop_problem(P.mesh.refined(2))
        w = finer.transfer(P, fc.w[-1])
        from atl_ocp.ocp.solve import solve as solve_point

        p = tuple(fc.values[-1])
        try:
            w = solve_point(finer, p, w, tolerance=tol).w
        except Exception as exc:  # noqa: BLE001  the curve ends where the finer mesh cannot carry it
            end += f"; the refined mesh {finer.mesh.intervals} x {finer.mesh.degree} failed: {exc}"
            break
        P = finer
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
        end=end, turning_tau=tuple(turns), mesh=mesh, tolerance=tol, elapsed=time.perf_counter() - t0)
