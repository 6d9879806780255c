"""Solve one adhesive tape loop and certify the answer.

:func:`solve_loop` poses the paper's BVP on a :class:`~atl_ocp.ocp.collocation.Mesh`
(cached NLP, ``delta`` and ``tau`` as parameters), solves it with IPOPT from a
circle-like guess or a previous solution, and returns a frozen
:class:`~atl_ocp.solving.loop.solution.LoopSolution` that carries its own check:
the residual of the ODEs on a fine grid that is not the collocation grid, and
of the boundary conditions. The result types and the certificate are in
:mod:`atl_ocp.solving.loop.solution` (also importable from here).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Literal


from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.branch import DELTA_START, S1_MATCH, from_family, label_solution
from atl_ocp.solving.loop.certificate import build_solution  # noqa: F401  (used by the solvers built on this one)
from atl_ocp.solving.loop.checks import BRANCHES
from atl_ocp.solving.loop.inputs import MAX_INTERVALS, MAX_REFINE, MAX_SAMPLES, as_int
from atl_ocp.solving.loop.plain import (cold_failure, certify_refining, finer_than_default,  # noqa: F401
                                   transfer, transfer_vector, via_default_mesh, warm_or_cold)
from atl_ocp.solving.loop.solution import (  # noqa: F401  (the loop's types, public beside solve_loop)
    DEFAULT_MESH,
    TAU_MAX,
    LoopSolution,
    RegionFields,
    SolveError,
    check_inputs,
    max_overlap,
)

__all__ = [
    "check_solve_arguments",
    "LoopSolution",
    "RegionFields",
    "SolveError",
    "Tolerance",
    "solve_loop",
    "check_inputs",
    "max_overlap",
    "TAU_MAX",
    "DEFAULT_MESH",
]


#: Statuses of a SolveError that refuse a loop for its branch (a finer mesh does not change them).
BRANCH_REFUSALS = ("beyond a fold", "on the principal branch", "other branch")


def check_solve_arguments(*, guess: Any, mesh: Any, tolerance: Any, samples: Any, refine: Any, solver: Any,
                          branch: Any) -> int:
    """Check the keyword arguments of :func:`~atl_ocp.solving.loop.solve.solve_loop`; return ``refine`` resolved.

    Parameters
    ----------
    guess, mesh, tolerance, samples, refine, solver, branch
        As passed to ``solve_loop``.

    Returns
    -------
    int
        ``refine``, with its default (2 without a mesh, 0 with one) filled in.

    Raises
    ------
    TypeError, ValueError
        Naming the argument and what is allowed.
    """
    if guess is not None and not isinstance(guess, LoopSolution):
        raise TypeError(f"guess must be a LoopSolution or None, got {type(guess).__name__}")
    if mesh is not None:
        if not isinstance(mesh, Mesh):
            raise TypeError(f"mesh must be a Mesh (e.g. Mesh(24)) or None, got {type(mesh).__name__} {mesh!r:.40}")
        if mesh.intervals > MAX_INTERVALS:
            raise ValueError(f"mesh.intervals must be at most {MAX_INTERVALS}, got {mesh.intervals}")
    if tolerance is not None and not isinstance(tolerance, Tolerance):
        raise TypeError(f"tolerance must be a Tolerance or None, got {type(tolerance).__name__}")
    as_int(samples, "samples", 2, MAX_SAMPLES)
    if solver not in ("auto", "ipopt"):
        raise ValueError(f"solver must be 'auto' or 'ipopt', got {solver!r}")
    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {', '.join(map(repr, BRANCHES))}, got {branch!r}")
    if refine is None:
        return 2 if mesh is None else 0
    return as_int(refine, "refine", 0, MAX_REFINE)


def solve_loop(
    delta: float,
    tau: float = 0.0,
    *,
    guess: LoopSolution | None = None,
    mesh: Mesh | None = None,
    tolerance: Tolerance | None = None,
    samples: int = 201,
    refine: int | None = None,
    solver: Literal["auto", "ipopt"] = "auto",
    branch: Literal["principal", "other", "any"] = "principal",
) -> LoopSolution:
    """Solve the equilibrium of an adhesive tape loop.

    Parameters
    ----------
    delta : float
        Overlap Delta/L measured along the A/C interface, in (0, 1/2) and below
        :func:`max_overlap` ``(tau)``.
    tau : float, optional
        Thickness t/L in [0, 0.2].
    guess : LoopSolution, optional
        Warm start (primal and multipliers). Without it the solve starts from
        a circle at tau = 0 and reaches ``tau`` by homotopy in thickness.
    mesh : Mesh, optional
        Discretisation; :data:`DEFAULT_MESH` if omitted. A cold solve on a
        mesh with more collocation points than the default makes the default
        call first (its refinement and branch check included) and carries its
        certified loop over to ``mesh`` by Newton; if the default call fails,
        the cold path runs on ``mesh`` with Newton steps only (IPOPT only on
        the one-interval :data:`COLD_MESH`), so the effort stays bounded: the
        default call's, one carry-over (at most 30 Newton steps and 130 IPOPT
        iterations), or Newton steps (at most 30 per thickness step, about ten
        halvings). docs/robustness.md has the measured times (a 48-interval
        solve of the issue's loop: 7 s where it failed after 377 s).
    refine : int, optional
        How many times the mesh may be doubled when the solve converges but
        the fine-grid residual is above tolerance (sharply curved shapes of
        thick loops). Default 2 when ``mesh`` is omitted and 0 when a mesh is
        given, so an explicit mesh is always the mesh of the result.
    tolerance : Tolerance, optional
        Convergence and certification tolerances.
    samples : int, optional
        Number of arc-length samples of each region's fields.
    solver : {"auto", "ipopt"}, optional
        ``"auto"``: IPOPT solves the loop from the circle (the cold solve)
        on the small :data:`COLD_MESH`, and Newton carries it to ``mesh``
        (IPOPT from the circle on ``mesh`` if that fails); the continuation
        steps after it (the homotopy in thickness, a warm start from
        ``guess``, the re-solve on a refined mesh) run plain Newton on the
        collocation system first (compiled steps, sparse QR;
        :meth:`~atl_ocp.ocp.newton.NewtonCorrector.solve_certified`) with IPOPT
        as the fallback. ``"ipopt"``: IPOPT for every step (every trial step
        accepted, then globalised), for cross-checks. The result's
        ``status`` names the solver of its last step.
    branch : {"principal", "other", "any"}, optional
        Which branch of the family a cold solve (no ``guess``) must return
        (:func:`atl_ocp.solving.loop.branch.select_branch`): ``"principal"`` (the
        family connected to the circle; a loop from beyond a fold is re-solved
        from the family or, past the fold, refused), ``"other"`` (a loop off
        that family, on purpose; labelled), ``"any"`` (no check). A warm
        start keeps the guess's label. The result's ``branch`` says which.

    Returns
    -------
    LoopSolution

    Raises
    ------
    ValueError
        If ``delta`` or ``tau`` is out of range or not finite.
    SolveError
        If IPOPT fails, the certified residual exceeds the tolerance, or the
        family folds below ``delta`` (``branch="principal"``).
    TypeError
        If an argument has the wrong type (a string, bytes, bool or array for a number).
    """
    delta, tau = check_inputs(delta, tau)
    refine = check_solve_arguments(guess=guess, mesh=mesh, tolerance=tolerance, samples=samples, refine=refine,
                                   solver=solver, branch=branch)
    newton_first = solver == "auto"
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    problem = loop_problem(mesh)
    t0 = time.perf_counter()
    carried = None  # the certified loop of the default mesh an explicit fine mesh's solve started from
    if guess is None and newton_first and finer_than_default(mesh):
        coarse, w, lam, status, iters, ok, viol = via_default_mesh(
            problem, delta, tau, tol, lambda: solve_loop(delta, tau, tolerance=tol, samples=samples, branch=branch),
            BRANCH_REFUSALS)
        if ok:
            carried = coarse
    else:
        w, lam, status, iters, ok, viol, reached = warm_or_cold(problem, delta, tau, tol, guess, newton_first)
        if not ok:
            first = SolveError(delta, tau, status, viol, cold_failure(problem, w, tau, reached), mesh=mesh)
            if reached is None or branch == "other" or delta <= DELTA_START:
                raise first
            # the family at tau reaches delta although the homotopy in tau met a fold: solve along it (raises
            # naming the fold, if the family folds below delta)
            return from_family(delta, tau, mesh, tol, samples)
    sol = certify_refining(problem, w, lam, delta, tau, tol, status, iters, t0, samples, refine, newton_first)
    if carried is not None and abs(sol.s1 - carried.s1) <= 10 * S1_MATCH:
        return replace(sol, branch=carried.branch)  # the same loop, checked on the default mesh
    return label_solution(sol, branch, guess, mesh, samples)

