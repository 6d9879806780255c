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

import functools
import math
import time
from dataclasses import replace
from typing import Literal

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import LoopProblem, circle_guess, loop_problem
from atl_ocp.solving.loop.certificate import build_solution, ode_residual, ode_residual_detail  # noqa: F401
from atl_ocp.solving.loop.solution import (  # noqa: F401  (re-exported: the old home of these names)
    DEFAULT_MESH,
    TAU_MAX,
    LoopSolution,
    RegionFields,
    SolveError,
    _sample_fields,
    check_inputs,
    max_overlap,
)

__all__ = [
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

def _run_ipopt(problem: LoopProblem, w0, lam0, delta, tau, tol: Tolerance, newton: bool = True):
    # First IPOPT with every trial step accepted: on this square system that is
    # Newton's method, which converges from far better than IPOPT's filter line
    # search (the filter rejects the long first steps of a homotopy). The
    # globalised default is the fallback.
    if newton:
        solver = problem.solver({"tol": tol.ipopt, "accept_every_trial_step": "yes", "max_iter": 30})
    else:
        solver = problem.solver({"tol": tol.ipopt, "max_iter": 100})
    args = {"x0": w0, "p": [delta, tau], "lbg": 0.0, "ubg": 0.0}
    if lam0 is not None:
        args["lam_g0"] = lam0
    res = solver(**args)
    st = solver.stats()
    from atl_ocp import interrupts

    interrupts.check()  # a Ctrl-C (or time limit) CasADi swallowed inside IPOPT: stop, no fallbacks
    if st.get("return_status") in ("User_Requested_Stop", "User_Interrupt"):
        raise KeyboardInterrupt
    return (
        np.asarray(res["x"]).ravel(),
        np.asarray(res["lam_g"]).ravel(),
        str(st.get("return_status", "unknown")),
        int(st.get("iter_count", 0)),
        bool(st.get("success", False)),
    )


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
    iteration costs a hundred Newton steps: measured 0.3-0.4 s against 2 ms
    on 48 x 5; halving the step is the cheaper remedy).

    On a mesh finer than :data:`DEFAULT_MESH` (or with ``ipopt`` False)
    Newton's iterate is accepted when its violation is within
    ``tol.constraints`` even if it stopped above its own stopping tolerance
    ``min(tol.ipopt, tol.constraints)`` (on the default mesh and coarser ones
    IPOPT polishes such an iterate, which keeps the recorded reference
    numbers of ``tests/test_reference.py`` to 1e-12): on fine meshes the violation stalls
    at its rounding level between the two (measured 1.9e-10 on 48 x 5 and
    3.5e-10 on 48 x 7 from a loop of the 24 x 5 mesh), which once sent every
    such warm start on to IPOPT.

    Returns (w, lam, status, iters, ok, violation).
    """
    total = 0
    w, lam, status, ok, viol = w0, lam0, "not started", False, math.inf
    if newton_first and np.all(np.isfinite(w0)):
        r = problem.newton(_cold_newton_options(tol)).solve_certified(w0, delta, tau, tangent=False)
        total += r.iterations
        stalled_ok = not ipopt or _finer_than_default(problem.mesh)  # else IPOPT polishes it, as recorded
        if (r.converged or (stalled_ok and r.violation <= tol.constraints)) and not _plausible(problem, r.w) \
                and r.violation <= tol.constraints:
            status = "Newton: converged" if r.converged else (
                f"Newton: at its rounding level (violation {r.violation:.2g} <= {tol.constraints:g})")
            _CERTIFIED[problem.mesh] = (r.w, delta, tau, (r.ode, r.violation))
            return r.w, np.zeros(problem.n), status, total, True, r.violation
        w, status, viol = r.w, f"Newton: {r.reason}", r.violation
        if not ipopt:
            return w, np.zeros(problem.n), status, total, False, viol
    for newton in (True, False):
        w, lam, status, iters, ok = _run_ipopt(problem, w0, lam0, delta, tau, tol, newton=newton)
        total += iters
        viol = _max_violation(problem, w, delta, tau) if np.all(np.isfinite(w)) else math.inf
        ok = ok and viol <= tol.constraints and not _plausible(problem, w)
        if ok:
            break
    return w, lam, status, total, ok, viol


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
#: degree 4 (87 unknowns). Measured from delta = 0.001 to 0.499 at tau = 0, Newton on Mesh(3, 8), Mesh(12, 5)
#: and Mesh(36, 6) converges from its loop in 3 steps to the loop IPOPT finds on those meshes from the circle.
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
    # homotopy in thickness, halving the step on failure
    t_done, step = 0.0, min(tau, 0.01)
    while t_done < tau:
        t_next = min(tau, t_done + step)
        w1, lam1, st1, it1, ok1, v1 = _solve_on(problem, w, lam, delta, t_next, tol, newton_first, ipopt=ipopt)
        total += it1
        if ok1:
            w, lam, status, viol, t_done = w1, lam1, st1, v1, t_next
            step = min(2 * step, tau)
        else:
            step /= 2
            if step < 1e-3 * tau:  # bounded effort: about ten halvings
                return w1, lam1, st1, total, False, v1, t_done
    return w, lam, f"{status} (homotopy in tau from the loop at tau=0: {cold_status})", total, True, viol, None


def _delta_homotopy(problem, delta, tol, newton_first=True):
    """Fallback cold start at tau = 0: from the circle at delta = 0.2, continue in delta.

    Returns (w, lam, status, iterations, ok, violation).
    """
    start = 0.2
    w0 = circle_guess(problem, start, 0.0)
    w, lam, status, total, ok, viol = _solve_on(problem, w0, None, start, 0.0, tol, newton_first=False)
    if not ok:
        return w, lam, status, total, ok, viol
    d_done, step = start, 0.05 * (1 if delta > start else -1)
    while d_done != delta:
        d_next = d_done + step
        if (step > 0 and d_next > delta) or (step < 0 and d_next < delta):
            d_next = delta
        w1, lam1, st1, it1, ok1, v1 = _solve_on(problem, w, lam, d_next, 0.0, tol, newton_first)
        total += it1
        if ok1:
            w, lam, status, viol, d_done = w1, lam1, st1, v1, d_next
            step *= 1.5
        else:
            step /= 2
            if abs(step) < 1e-4:
                return w1, lam1, st1, total, False, v1
    return w, lam, status, total, True, viol


def _finer_than_default(mesh: Mesh) -> bool:
    """Whether ``mesh`` has more collocation points per phase than :data:`DEFAULT_MESH`."""
    return mesh.intervals * mesh.degree > DEFAULT_MESH.intervals * DEFAULT_MESH.degree


def _mesh_name(mesh: Mesh) -> str:
    return f"{mesh.intervals} x {mesh.degree}"


def _cold_failure(problem, w, tau, reached) -> str:
    """Why a cold path failed, for the message."""
    if reached is not None:
        return (f"the homotopy in thickness from tau=0 stopped at tau={reached:.6g}: the family of "
                f"equilibria at this overlap may end or fold before tau={tau:g} "
                f"(`atl curve --tau {tau:g}` shows where the family at this thickness ends)")
    return _plausible(problem, w) or "cold start from a circle did not converge"


#: Statuses of a SolveError that refuse a loop for its branch (a finer mesh does not change them).
BRANCH_REFUSALS = ("beyond a fold", "on the principal branch", "other branch")


def _via_default_mesh(problem, delta, tau, tol, samples, branch):
    """Cold start for an explicit mesh finer than the default: solve as without a mesh, then carry over.

    The default call (:data:`DEFAULT_MESH`, refined as its certificate asks, the
    branch checked there) is solved first and its certified loop carried to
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
        The default call's refusal of a branch (beyond a fold, ...); or when
        both ways fail, naming the mesh and what to try.
    """
    try:
        coarse = solve_loop(delta, tau, tolerance=tol, samples=samples, branch=branch)
    except SolveError as exc:
        if exc.status in BRANCH_REFUSALS:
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
    why = _cold_failure(problem, w, tau, reached)
    before = "so did the call without a mesh" if why == first.detail else f"the call without a mesh failed: {first}"
    raise SolveError(delta, tau, status, viol, f"Newton only on this mesh: {why}; {before}; try a warm start "
                     f"(guess=) from a nearby loop", mesh=problem.mesh)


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
    from atl_ocp.solving.loop.inputs import check_solve_arguments

    delta, tau = check_inputs(delta, tau)
    refine = check_solve_arguments(guess=guess, mesh=mesh, tolerance=tolerance, samples=samples, refine=refine,
                                   solver=solver, branch=branch)
    newton_first = solver == "auto"
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    problem = loop_problem(mesh)
    t0 = time.perf_counter()
    carried = None  # the certified loop of the default mesh an explicit fine mesh's solve started from
    if guess is not None:
        if guess.mesh == mesh:
            w0, lam0 = guess.w, guess.lam_g
        else:
            w0, lam0 = transfer(guess, problem), None
        w, lam, status, iters, ok, viol = _solve_on(problem, w0, lam0, delta, tau, tol, newton_first)
        if not ok:
            raise SolveError(delta, tau, status, viol, _plausible(problem, w) or "warm start did not converge",
                             mesh=mesh)
    elif newton_first and _finer_than_default(mesh):
        coarse, w, lam, status, iters, ok, viol = _via_default_mesh(problem, delta, tau, tol, samples, branch)
        if ok:
            carried = coarse
    else:
        w, lam, status, iters, ok, viol, reached = _cold_path(problem, delta, tau, tol, newton_first)
        if not ok:
            first = SolveError(delta, tau, status, viol, _cold_failure(problem, w, tau, reached), mesh=mesh)
            if reached is None or branch == "other":
                raise first
            from atl_ocp.solving.loop.branch import DELTA_START, from_family

            if delta <= DELTA_START:
                raise first
            return from_family(delta, tau, mesh, tol, samples)  # raises naming the fold, if the family folds
    for attempt in range(refine + 1):
        try:
            sol = build_solution(problem, w, lam, delta, tau, tol, status, iters, time.perf_counter() - t0, samples,
                                 certificate=_certificate_of(problem, w, delta, tau))
        except SolveError as exc:
            if attempt == refine or _max_violation(problem, w, delta, tau) > tol.constraints:
                if exc.mesh is None:
                    raise SolveError(exc.delta, exc.tau, exc.status, exc.residual, exc.detail,
                                     mesh=problem.mesh) from None
                raise
        else:
            from atl_ocp.solving.loop.branch import S1_MATCH, label_solution

            if carried is not None and abs(sol.s1 - carried.s1) <= 10 * S1_MATCH:
                return replace(sol, branch=carried.branch)  # the same loop, checked on the default mesh
            return label_solution(sol, branch, guess, mesh, samples)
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


