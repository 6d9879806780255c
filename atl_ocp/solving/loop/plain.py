"""Solving one loop without choosing its branch: the cold path, warm starts, the mesh's refinement.

:func:`solve_unlabelled` is :func:`~atl_ocp.solving.loop.solve.solve_loop` with
``branch="any"`` and no fallback along the family: a warm start, or the cold
path (IPOPT from a circle on a one-interval mesh, Newton to the mesh asked
for, a homotopy in thickness), then the certificate, refining the mesh when
it asks. The branch check (:mod:`atl_ocp.solving.loop.branch`) traces families
with it; :func:`~atl_ocp.solving.loop.solve.solve_loop` adds the check on top. So
neither module imports the other's caller.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import LoopProblem, circle_guess, loop_problem
from atl_ocp.solving.loop.certificate import build_solution
from atl_ocp.solving.loop.checks import SolveError
from atl_ocp.solving.loop.solution import DEFAULT_MESH, LoopSolution

__all__ = ["solve_unlabelled", "certify_refining", "via_default_mesh", "warm_or_cold", "transfer", "transfer_vector",
           "cold_failure", "finer_than_default", "COLD_MESH"]


def transfer(sol: LoopSolution, problem: LoopProblem) -> np.ndarray:
    """Interpolate ``sol`` onto ``problem``'s mesh (for warm starts across meshes).

    Parameters
    ----------
    sol : LoopSolution
        The solution to transfer.
    problem : LoopProblem
        The discretised BVP on the target mesh.

    Returns
    -------
    ndarray, shape (problem.n,)
        Decision vector of ``problem``.
    """
    return transfer_vector(loop_problem(sol.mesh), sol.w, problem)


def transfer_vector(old: LoopProblem, w_old: np.ndarray, problem: LoopProblem) -> np.ndarray:
    """Interpolate a decision vector of ``old``'s mesh onto ``problem``'s mesh.

    Parameters
    ----------
    old : LoopProblem
        The discretised BVP ``w_old`` belongs to.
    w_old : ndarray, shape (old.n,)
        Decision vector of ``old``.
    problem : LoopProblem
        The discretised BVP on the target mesh.

    Returns
    -------
    ndarray, shape (problem.n,)
        Decision vector of ``problem`` (s1, s2 and H_C copied).
    """
    return problem.transfer(old, w_old)


# ---------------------------------------------------------------------------
# the certificate

def _max_violation(problem: LoopProblem, w: np.ndarray, delta: float, tau: float) -> float:
    return float(np.max(np.abs(problem.residual(w, delta, tau))))


def _plausible(problem: LoopProblem, w: np.ndarray) -> str:
    s1, s2 = w[problem.index.s1], w[problem.index.s2]
    if not (0.0 < s1 < s2 < 1.0):
        return f"free boundaries out of order: s1={s1:.6g}, s2={s2:.6g}"
    return ""


def _solve_on(problem, w0, lam0, delta, tau, tol, newton_first=True, ipopt=True):
    """One solve of the collocation system from ``w0``.

    With ``newton_first`` (continuation steps): plain Newton first
    (:meth:`~atl_ocp.ocp.newton.NewtonCorrector.solve_certified`: compiled steps
    with sparse QR; IPOPT with every trial step accepted takes the same steps
    at several times the cost per step). Then, or without it (cold solves),
    IPOPT in that Newton mode, then the globalised IPOPT; with ``ipopt``
    False, Newton only (a continuation step on a fine mesh, where an IPOPT
    iteration costs about a hundred Newton steps; halving the step is the
    cheaper remedy).

    On a mesh finer than :data:`DEFAULT_MESH` (or with ``ipopt`` False)
    Newton's iterate is accepted when its violation is within
    ``tol.constraints`` even if it stopped above its own stopping tolerance
    ``min(tol.ipopt, tol.constraints)`` (on the default mesh and coarser ones
    IPOPT polishes such an iterate, which keeps the recorded reference
    numbers of ``tests/test_reference.py`` to 1e-12): on fine meshes the violation stalls
    at its rounding level between the two, which once sent every such warm
    start on to IPOPT.

    Returns (w, lam, status, iters, ok, violation).
    """
    from atl_ocp.ocp.corrector import correct_point
    from atl_ocp.ocp.engine import ContinuationOptions

    if newton_first and not np.all(np.isfinite(w0)):
        newton_first = False  # nothing for Newton to start from: IPOPT's own start
    opts = ContinuationOptions(corrector="newton" if newton_first else "ipopt", ipopt_fallback=ipopt,
                               accept_stalled=not ipopt or finer_than_default(problem.mesh),  # else IPOPT polishes
                               newton=_cold_newton_options(tol))
    c = correct_point(problem, problem.newton(_cold_newton_options(tol)), w0, w0, (delta, tau), _path(tol), opts,
                      lam0=lam0)
    if c.w is None:
        return c.last, c.lam, c.status, c.iterations, False, c.last_violation
    if c.certificate[2] is not None:  # the compiled step's certificate of exactly this vector
        _CERTIFIED[problem.mesh] = (c.w, delta, tau, c.certificate[2])
    return c.w, (np.zeros(problem.n) if c.lam is None else c.lam), c.status, c.iterations, True, c.certificate[1]


def _path(tol: Tolerance) -> Tolerance:
    """The tolerance of a path's point: the collocation system solved as ``tol`` asks, any finite fine-grid
    residual (the loop returned is certified in full by :func:`certify_refining`)."""
    return Tolerance(ipopt=tol.ipopt, constraints=tol.constraints, residual=_PATH_RESIDUAL)


#: The certificate of the last iterate a compiled Newton step accepted, per mesh: (w, delta, tau, (ode, violation)).
#: The step evaluated it on exactly that vector (the check of Transcription.certify), so build_solution need not
#: evaluate it again (nor load the separate certificate function).
_CERTIFIED: dict = {}


def _certificate_of(problem, w, delta, tau):
    """The step's certificate of ``w`` if ``w`` is the very array it was computed for, else None."""
    got = _CERTIFIED.get(problem.mesh)
    if got is not None and got[0] is w and got[1] == delta and got[2] == tau:
        return got[3]
    return None


@functools.lru_cache(maxsize=8)
def _cold_newton_options(tol: Tolerance):
    """Newton's stopping rules for a continuation step: IPOPT's tolerance (or the constraint tolerance if
    tighter), the step limit of IPOPT's Newton mode."""
    from atl_ocp.ocp.newton import NewtonOptions  # local: newton imports problem, which solve imports

    # The residual may grow in the first steps from a circle (as in IPOPT's Newton mode, which does not
    # stop for that); a step that makes it non-finite or a singular Jacobian ends the try.
    return NewtonOptions(tol=min(tol.ipopt, tol.constraints), max_iter=30, max_growth=math.inf)


#: Mesh of the cold solve from the circle in the ``"auto"`` mode (see :func:`_cold_path`): one interval of
#: degree 4 (87 unknowns): Newton on the meshes used converges from its loop in a few steps to the loop IPOPT
#: finds there from the circle (docs/benchmarks.rst).
COLD_MESH = Mesh(1, 4)


def _cold_path(problem, delta, tau, tol, newton_first=True, ipopt=True):
    """Cold start: circle guess at tau = 0, then homotopy in tau if needed.

    With ``newton_first`` the loop at tau = 0 is solved by IPOPT from the
    circle on :data:`COLD_MESH` and carried to ``problem``'s mesh by Newton
    (by IPOPT from that loop if Newton fails); if that fails too, or the
    solve on :data:`COLD_MESH` does, IPOPT solves from the circle on
    ``problem``'s mesh. With ``ipopt`` False (and ``newton_first``) IPOPT
    runs only on :data:`COLD_MESH`: every step on ``problem``'s mesh is
    Newton's, so the effort is bounded by Newton steps (at most 30 per
    step, about ten halvings of the thickness step).

    Returns (w, lam, status, iterations, ok, violation, tau_reached); ``tau_reached``
    is the last thickness solved when the homotopy in tau stopped short, else None.
    """
    total = 0
    ok = False
    if newton_first and problem.mesh != COLD_MESH:
        # IPOPT from the circle on a small mesh, where its per-iteration work is a third; then Newton on
        # this mesh from that loop (IPOPT from it if Newton fails)
        coarse = loop_problem(COLD_MESH)
        wc, _lam, st_c, it_c, ok_c, _v = _solve_on(coarse, circle_guess(coarse, delta, 0.0), None, delta, 0.0, tol,
                                                   newton_first=False)
        total += it_c
        if ok_c:
            w, lam, status, iters, ok, viol = _solve_on(problem, transfer_vector(coarse, wc, problem), None, delta,
                                                        0.0, tol, newton_first=True, ipopt=ipopt)
            total += iters
            status = f"{status} (from IPOPT on the {COLD_MESH.intervals} x {COLD_MESH.degree} mesh: {st_c})"
    if not ok and not ipopt and newton_first:
        return w, lam, status, total, False, viol, None
    if not ok:
        # the solve from the circle on this mesh (IPOPT's in every mode); the continuation steps after it are
        # Newton's first
        w, lam, status, iters, ok, viol = _solve_on(problem, circle_guess(problem, delta, 0.0), None, delta, 0.0,
                                                    tol, newton_first=False)
        total += iters
    if not ok:
        # homotopy in delta from a moderate overlap where the circle guess is good
        w, lam, status, n, ok, viol = _delta_homotopy(problem, delta, tol, newton_first)
        total += n
    if not ok:
        return w, lam, status, total, ok, viol, None
    if tau == 0.0:
        return w, lam, status, total, ok, viol, None
    cold_status = status
    w, lam, status, n, ok, viol, reached = _homotopy(problem, w, (delta, 0.0), "tau", tau, tol, first=min(tau, 0.01),
                                                     grow=2.0, smallest=1e-3 * tau, newton_first=newton_first,
                                                     ipopt=ipopt)
    total += n
    if not ok:
        return w, lam, status, total, False, viol, reached
    return w, lam, f"{status} (homotopy in tau from the loop at tau=0: {cold_status})", total, True, viol, None


#: Fine-grid residual allowed on a homotopy's way: any finite one (the path's points solve the collocation
#: system; the loop returned is certified in full by the caller).
_PATH_RESIDUAL = 1e300


def _homotopy(problem, w, p0, parameter, target, tol, *, first, grow, smallest, newton_first=True, ipopt=True):
    """From the loop ``w`` at ``p0`` to ``parameter = target`` by the engine's natural method.

    Each step starts from the last loop (no extrapolation: the start is a
    guess's solution, not a point of a traced family), Newton's compiled steps
    first (IPOPT from the same loop if they fail, unless ``ipopt`` is False;
    IPOPT only without ``newton_first``); the step doubles (``grow``) after
    every success and halves after a failure, down to ``smallest``. The path's
    points are solutions of the collocation system (``max |g|`` within
    ``tol.constraints``, the free boundaries in order); the fine-grid
    certificate is the returned loop's, checked by the caller.

    Returns ``(w, lam, status, iterations, ok, violation, reached)``:
    ``reached`` the parameter's last value solved when it stops short.
    """
    from atl_ocp.ocp.engine import ContinuationOptions, FollowError, follow
    from atl_ocp.ocp.solve import Solved

    k = problem.problem.parameter_index(parameter)
    span = abs(target - p0[k])
    opts = ContinuationOptions(initial_step=first, max_step=max(first, span), min_step=smallest, grow=grow,
                               easy_iterations=10**6, slow_iterations=10**6, predictor="last",
                               corrector="newton" if newton_first else "ipopt", ipopt_fallback=ipopt,
                               accept_stalled=not ipopt or finer_than_default(problem.mesh),
                               newton=_cold_newton_options(tol))
    path_tol = _path(tol)
    start = Solved(np.asarray(w, dtype=float), tuple(float(v) for v in p0), 0.0, "", "start", 0, path_tol)
    try:
        br = follow(problem, start, k, to=[target], options=opts, tolerance=path_tol)
    except FollowError as exc:
        last = exc.branch
        if not len(last):  # the start itself was refused
            return w, np.zeros(problem.n), exc.status, 0, False, math.nan, float(p0[k])
        return (last.w[-1], np.zeros(problem.n), exc.status, int(np.sum(last.iterations)), False, math.nan,
                float(last.values[-1]))
    w_end = br.w[-1].copy()
    if br.certificates[-1] is not None:  # the compiled step's certificate of exactly this vector
        _CERTIFIED[problem.mesh] = (w_end, float(br.p[-1][0]), float(br.p[-1][1]), br.certificates[-1])
    return w_end, np.zeros(problem.n), br.status[-1], int(np.sum(br.iterations)), True, float(br.violation[-1]), None


def _delta_homotopy(problem, delta, tol, newton_first=True):
    """Fallback cold start at tau = 0: from the circle at delta = 0.2, continue in delta.

    Returns (w, lam, status, iterations, ok, violation).
    """
    start = 0.2
    w0 = circle_guess(problem, start, 0.0)
    w, lam, status, total, ok, viol = _solve_on(problem, w0, None, start, 0.0, tol, newton_first=False)
    if not ok or delta == start:
        return w, lam, status, total, ok, viol
    w, lam, status, n, ok, viol, _ = _homotopy(problem, w, (start, 0.0), "delta", delta, tol, first=0.05, grow=1.5,
                                               smallest=1e-4, newton_first=newton_first)
    return w, lam, status, total + n, ok, viol


def finer_than_default(mesh: Mesh) -> bool:
    """Whether ``mesh`` has more collocation points per phase than :data:`DEFAULT_MESH`."""
    return mesh.intervals * mesh.degree > DEFAULT_MESH.intervals * DEFAULT_MESH.degree


def _mesh_name(mesh: Mesh) -> str:
    return f"{mesh.intervals} x {mesh.degree}"


def cold_failure(problem, w, tau, reached) -> str:
    """Why a cold path failed, for the message."""
    if reached is not None:
        return (f"the homotopy in thickness from tau=0 stopped at tau={reached:.6g}: the family of "
                f"equilibria at this overlap may end or fold before tau={tau:g} "
                f"(`atl curve --tau {tau:g}` shows where the family at this thickness ends)")
    return _plausible(problem, w) or "cold start from a circle did not converge"


def via_default_mesh(problem, delta, tau, tol, coarse_solve, refusals=()):
    """Cold start for an explicit mesh finer than the default: solve as without a mesh, then carry over.

    The default call (``coarse_solve()``: :data:`DEFAULT_MESH`, refined as its certificate asks, the
    branch checked there by :func:`~atl_ocp.solving.loop.solve.solve_loop`) is solved first and its certified loop carried to
    ``problem``'s mesh by Newton (IPOPT from it if Newton fails). The homotopy
    in thickness at fixed ``delta`` can meet a fold in tau that a fine mesh
    resolves and the coarse one steps over (``solve_loop(0.2479, 0.1662,
    mesh=Mesh(48))``: the homotopy on 48 x 5 stops at tau = 0.0956, where the
    principal family's fold in delta passes this overlap; on 12 x 5 it
    reaches the loop the principal family has at tau = 0.1662). If the
    default call fails, the cold path runs on ``problem``'s mesh with Newton
    only (no IPOPT there), so that its effort stays bounded.

    Returns (coarse, w, lam, status, iterations, ok, violation); ``coarse`` is
    the default call's loop (None if it failed).

    Raises
    ------
    SolveError
        The default call's refusal of a branch (a status in ``refusals``); or when
        both ways fail, naming the mesh and what to try.
    """
    try:
        coarse = coarse_solve()
    except SolveError as exc:
        if exc.status in refusals:
            raise
        coarse, first = None, exc
    if coarse is not None:
        w, lam, status, iters, ok, viol = _solve_on(problem, transfer(coarse, problem), None, delta, tau, tol, True)
        iters += coarse.iterations
        if ok:
            return coarse, w, lam, (f"{status} (carried over from the certified loop on the "
                                    f"{_mesh_name(coarse.mesh)} mesh: {coarse.status})"), iters, True, viol
        first = SolveError(delta, tau, status, viol, f"carrying the certified loop of the {_mesh_name(coarse.mesh)} "
                           f"mesh over to {_mesh_name(problem.mesh)} did not converge", mesh=problem.mesh)
    w, lam, status, iters, ok, viol, reached = _cold_path(problem, delta, tau, tol, True, ipopt=False)
    if ok:
        return None, w, lam, f"{status} (Newton on this mesh; the default call failed)", iters, True, viol
    why = cold_failure(problem, w, tau, reached)
    before = "so did the call without a mesh" if why == first.detail else f"the call without a mesh failed: {first}"
    raise SolveError(delta, tau, status, viol, f"Newton only on this mesh: {why}; {before}; try a warm start "
                     f"(guess=) from a nearby loop", mesh=problem.mesh)


def certify_refining(problem, w, lam, delta, tau, tol, status, iters, t0, samples, refine, newton_first):
    """Certify ``w``; while the fine-grid residual asks for it (up to ``refine`` times), re-solve on twice the intervals.

    Returns
    -------
    LoopSolution
        The certified loop (its ``branch`` not set).

    Raises
    ------
    SolveError
        Naming the mesh, when the certificate fails on the last mesh or a refined solve does not converge.
    """
    for attempt in range(refine + 1):
        try:
            return build_solution(problem, w, lam, delta, tau, tol, status, iters, time.perf_counter() - t0, samples,
                                  certificate=_certificate_of(problem, w, delta, tau))
        except SolveError as exc:
            if attempt == refine or _max_violation(problem, w, delta, tau) > tol.constraints:
                if exc.mesh is None:
                    raise SolveError(exc.delta, exc.tau, exc.status, exc.residual, exc.detail,
                                     mesh=problem.mesh) from None
                raise
        # the fine-grid residual is above tolerance: the mesh is too coarse for this shape
        finer = loop_problem(problem.mesh.refined(2))
        w0 = transfer_vector(problem, w, finer)
        w, lam, status, it, ok, viol = _solve_on(finer, w0, None, delta, tau, tol, newton_first)
        iters += it
        problem = finer
        if not ok:
            raise SolveError(delta, tau, status, viol, f"did not converge on the refined mesh {finer.mesh.intervals} x {finer.mesh.degree}",
                             mesh=finer.mesh)
    raise SolveError(delta, tau, status, math.nan, "mesh refinement exhausted")  # pragma: no cover


def warm_or_cold(problem, delta, tau, tol, guess, newton_first):
    """The warm start from ``guess``, or (None) the cold path: ``(w, lam, status, iterations, ok, violation, reached)``.

    Raises
    ------
    SolveError
        If the warm start does not converge.
    """
    if guess is None:
        return _cold_path(problem, delta, tau, tol, newton_first)
    if guess.mesh == problem.mesh:
        w0, lam0 = guess.w, guess.lam_g
    else:
        w0, lam0 = transfer(guess, problem), None
    w, lam, status, iters, ok, viol = _solve_on(problem, w0, lam0, delta, tau, tol, newton_first)
    if not ok:
        raise SolveError(delta, tau, status, viol, _plausible(problem, w) or "warm start did not converge",
                         mesh=problem.mesh)
    return w, lam, status, iters, ok, viol, None


def solve_unlabelled(delta: float, tau: float, *, guess: LoopSolution | None = None, mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None, samples: int = 201, refine: int | None = None,
                     newton_first: bool = True) -> LoopSolution:
    """One loop as :func:`~atl_ocp.solving.loop.solve.solve_loop` solves it with ``branch="any"`` (inputs already checked).

    The label is the one ``branch="any"`` gives: the guess's for a warm
    start, else ``"principal"`` at zero thickness (one family) and
    ``"unchecked"`` otherwise. A cold path that fails raises (no solve along
    the family).
    """
    from dataclasses import replace

    refine = (2 if mesh is None else 0) if refine is None else refine  # as solve_loop: an explicit mesh is kept
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    problem = loop_problem(mesh)
    t0 = time.perf_counter()
    if guess is None and newton_first and finer_than_default(mesh):
        _coarse, w, lam, status, iters, ok, viol = via_default_mesh(
            problem, delta, tau, tol, lambda: solve_unlabelled(delta, tau, tolerance=tol, samples=samples))
    else:
        w, lam, status, iters, ok, viol, reached = warm_or_cold(problem, delta, tau, tol, guess, newton_first)
        if not ok:
            raise SolveError(delta, tau, status, viol, cold_failure(problem, w, tau, reached), mesh=mesh)
    sol = certify_refining(problem, w, lam, delta, tau, tol, status, iters, t0, samples, refine, newton_first)
    label = (guess.branch or "unchecked") if guess is not None else ("principal" if tau == 0.0 else "unchecked")
    return replace(sol, branch=label)
