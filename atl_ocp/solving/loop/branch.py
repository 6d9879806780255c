"""Which branch of the family of equilibria a loop is on.

At a given thickness tau the loops that the curves of limiting equilibria
follow form one family, connected to the circle at small delta
(:func:`principal_family` traces it from delta = :data:`DELTA_START`: by
natural continuation on the compiled Newton steps up to just beyond the
overlap asked about, or, where that fails, by pseudo-arclength, as ``atl
curve`` does to find the end of a family). At some thicknesses it folds:
beyond the fold's delta the family returns with other shapes (for example
region A coiled into a teardrop inside the loop), and a cold solve that
reaches tau by homotopy in thickness can land there.

:func:`select_branch` compares a solution with the traced family: it is on
the principal branch when its s1 matches the family's at its delta. A
solution from the other branch is re-solved from the nearest point of the
family; where the family has ended at a fold below delta, the request is
refused naming the fold, unless the other branch is asked for on purpose
(``branch="other"``). At tau = 0 there is no fold up to delta = 0.499 (the
tau = 0 family is monotone, see tests/test_stability_contact.py) and the
check is skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from atl_ocp.solving.loop.solve import SolveError, loop_problem

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving.loop.solve import LoopSolution, Tolerance

__all__ = ["Family", "principal_family", "select_branch", "label_solution", "from_family", "BRANCHES", "DELTA_START", "S1_MATCH"]

#: Values of ``solve_loop(..., branch=)``.
BRANCHES = ("principal", "other", "any")
#: Overlap the family is traced from (a circle-like loop at every tau).
DELTA_START = 0.01
#: Largest difference in s1 between a solution and the traced family for the same branch.
S1_MATCH = 1e-5


@dataclass(frozen=True)
class Family:
    """The principal family at one thickness, traced by pseudo-arclength.

    Attributes
    ----------
    tau : float
    mesh : Mesh
        Mesh of the trace.
    delta_end : float
        Where the trace ended.
    reason : str
        Why (a fold, loss of convergence or certification, the cap).
    fold : float or None
        The fold's delta if the trace ended at a fold.
    delta, s1 : ndarray
        The traced points (delta increasing).
    complete : bool
        False when the trace was stopped two points beyond the overlap asked
        about (``until`` of :func:`principal_family`); ``delta_end`` and
        ``reason`` then say where.
    """

    tau: float
    mesh: "Mesh"
    delta_end: float
    reason: str
    fold: float | None
    delta: np.ndarray = field(repr=False)
    s1: np.ndarray = field(repr=False)
    w: np.ndarray = field(repr=False)
    complete: bool = True

    def covers(self, delta: float) -> bool:
        """Whether this trace answers :func:`select_branch` at ``delta`` as the whole trace would: it is
        whole, or it has two points beyond ``delta`` (:meth:`s1_at` uses two on either side)."""
        return self.complete or int(np.sum(self.delta > delta)) >= 2

    def s1_at(self, delta: float) -> float:
        """s1 of the family at ``delta`` (cubic through the nearest traced points; NaN outside the trace)."""
        if not self.delta[0] <= delta <= self.delta[-1]:
            return math.nan
        i = int(np.clip(np.searchsorted(self.delta, delta), 2, len(self.delta) - 2))
        lo, hi = max(0, i - 2), min(len(self.delta), i + 2)
        x, y = self.delta[lo:hi], self.s1[lo:hi]
        return float(np.polyval(np.polyfit(x - delta, y, min(3, len(x) - 1)), 0.0))

    def nearest_below(self, delta: float) -> np.ndarray:
        """Decision vector of the traced point nearest below ``delta``."""
        i = max(0, int(np.searchsorted(self.delta, delta)) - 1)
        return self.w[i]


_TRACED: dict = {}


def principal_family(tau: float, mesh: "Mesh", tolerance: "Tolerance", until: float | None = None) -> Family:
    """Trace the family connected to the circle at thickness ``tau`` on ``mesh`` (cached).

    Parameters
    ----------
    tau : float
        Thickness.
    mesh : Mesh
        Discretisation of the trace.
    tolerance : Tolerance
        Certification tolerances.
    until : float, optional
        The trace may stop two points beyond this overlap (all that
        :func:`select_branch` needs at ``delta = until``; the points up to
        there are those of the whole trace). Default: the whole trace.

    Returns
    -------
    Family
        A cached trace if it covers ``until`` (:meth:`Family.covers`).
    """
    key = (tau, mesh, tolerance)
    fam = _TRACED.get(key)
    if fam is not None and (fam.complete or (until is not None and fam.covers(until))):
        return fam
    fam = _trace_family(tau, mesh, tolerance, until)
    if until is not None and not fam.covers(until):  # (not expected: the trace runs upward) the whole trace
        fam = _trace_family(tau, mesh, tolerance, None)
    if len(_TRACED) >= 64:
        _TRACED.pop(next(iter(_TRACED)))
    _TRACED[key] = fam
    return fam


#: Spacing of the points of a natural trace (:func:`_trace_natural`); s1 between them is a cubic's.
NATURAL_SPACING = 0.02
#: A natural step whose Newton correction exceeds this fraction of the step is refused (a jump to another branch).
JUMP_GUARD = 0.5


def _trace_natural(tau: float, mesh: "Mesh", tolerance: "Tolerance", until: float) -> Family | None:
    """The family up to two points beyond ``until`` by natural continuation in delta, or None.

    The compiled Newton steps of :func:`~atl_ocp.solving.loop.continuation.trace_limit_curve` (no IPOPT
    fallback, no SciPy), from :data:`DELTA_START` through points :data:`NATURAL_SPACING` apart, one of
    them ``until`` itself, to ``until + NATURAL_SPACING``. A step whose correction is more than
    :data:`JUMP_GUARD` times the step is refused, as a corrector that may have left the branch. None
    when a step fails after the step control's halvings (a fold below or just beyond ``until``, or a
    jump), or when the points beyond ``until`` pass the cap: the pseudo-arclength trace decides then.
    """
    from atl_ocp.ocp.continuation import ContinuationOptions
    from atl_ocp.solving.loop.continuation import _Natural
    from atl_ocp.solving.loop.solve import max_overlap, solve_loop

    opts = replace(ContinuationOptions(), ipopt_fallback=False)
    beyond = [until + NATURAL_SPACING / 2, until + NATURAL_SPACING]
    if beyond[-1] > max_overlap(tau) - opts.end_margin:
        return None
    below = max(1, math.ceil((until - DELTA_START) / NATURAL_SPACING))
    targets = [float(t) for t in np.linspace(DELTA_START, until, below + 1)[1:]]
    targets[-1] = until
    problem = loop_problem(mesh)
    newton = problem.newton(replace(opts.newton, tol=min(opts.newton.tol, tolerance.constraints)))
    sol = solve_loop(DELTA_START, tau, mesh=mesh, tolerance=tolerance, branch="any", refine=0)
    nat = _Natural(problem, tau, opts, tolerance, newton, jump_guard=JUMP_GUARD)
    points, dw = [sol], None
    try:
        for target in targets + beyond:
            sol, dw, _it, _corr = nat.reach(sol, dw, target)
            points.append(sol)
    except (SolveError, RuntimeError):  # ContinuationError is a SolveError
        return None
    d = np.array([s.delta for s in points])
    return Family(tau, mesh, float(d[-1]), f"stopped at delta={d[-1]:.6g}, two points beyond delta={until:.6g} "
                  f"(natural continuation in delta)", None, d, np.array([s.s1 for s in points]),
                  np.array([s.w for s in points]), complete=False)


def _trace_family(tau: float, mesh: "Mesh", tolerance: "Tolerance", until: float | None,
                  natural: bool = True) -> Family:
    """The family at ``tau``: by :func:`_trace_natural` when it succeeds (``until`` given and ``natural``),
    else by pseudo-arclength."""
    if natural and until is not None and until > DELTA_START:
        fam = _trace_natural(tau, mesh, tolerance, until)
        if fam is not None:
            return fam
    from atl_ocp.ocp.continuation import ContinuationOptions, explore
    from atl_ocp.solving.loop.solve import solve_loop

    problem = loop_problem(mesh)
    opts = ContinuationOptions()
    newton = problem.newton(replace(opts.newton, tol=min(opts.newton.tol, tolerance.constraints)))
    sol0 = solve_loop(DELTA_START, tau, mesh=mesh, tolerance=tolerance, branch="any", refine=0)
    path: list = [np.r_[sol0.w, sol0.delta]]
    ex = explore(problem, newton, sol0.w, (sol0.delta, tau), 0, opts, tolerance, upper=0.5 - opts.end_margin,
                 upper_reason="region B's length 1 - 2 delta tends to zero (delta -> 1/2)", path=path,
                 passing=until)
    X = np.array(path)
    n = problem.n
    d = X[:, n]
    keep = np.r_[True, np.diff(d) > 0]  # the trace runs upward in delta up to the fold
    X, d = X[keep], d[keep]
    fold = ex.value_end if ex.reason.startswith("fold") else None
    complete = until is None or not ex.reason.startswith("stopped")
    return Family(tau, mesh, float(ex.value_end), ex.reason, fold, d, X[:, problem.index.s1], X[:, :n], complete)


def _families(sol: "LoopSolution", mesh: "Mesh"):
    """Families to compare ``sol`` with: on ``mesh`` first, then on the solution's own mesh if finer, then
    on twice as many intervals as the finer of the two (a trace that lost its certificate on a coarse
    mesh before reaching delta may find the fold on a finer one)."""
    meshes = [mesh]
    if sol.mesh.intervals > mesh.intervals:
        meshes.append(sol.mesh)
    meshes.append(meshes[-1].refined(2))
    for m in meshes:
        yield principal_family(sol.tau, m, sol.tolerance, until=sol.delta)


def select_branch(sol: "LoopSolution", branch: str, mesh: "Mesh", samples: int = 201) -> "LoopSolution":
    """Check which branch ``sol`` is on; return it labelled, re-solve it, or refuse.

    Parameters
    ----------
    sol : LoopSolution
        A certified cold-start solution.
    branch : {"principal", "other", "any"}
        What the caller asked for (see :func:`~atl_ocp.solving.loop.solve.solve_loop`).
    mesh : Mesh
        The mesh asked for (the family is traced on it first).
    samples : int, optional
        Field samples of a re-solved loop.

    Returns
    -------
    LoopSolution
        ``sol`` (or its re-solve from the family) with ``branch`` set to
        ``"principal"``, ``"other (beyond the fold at delta=...)"`` or
        ``"unverified (...)"``.

    Raises
    ------
    SolveError
        If the family folds below ``sol.delta`` and ``branch`` is
        ``"principal"``, or ``branch`` is ``"other"`` and the solution is on
        the principal branch.
    """
    from atl_ocp.solving.loop.solve import solve_loop

    if branch == "any" or sol.tau == 0.0:
        return replace(sol, branch="principal" if sol.tau == 0.0 else "unchecked")
    delta, tau = sol.delta, sol.tau
    if delta <= DELTA_START:
        # the family starts here: its first loop is this very cold solve (from the circle, then in tau)
        if branch == "other":
            raise SolveError(delta, tau, "on the principal branch", math.nan,
                             f"at delta <= {DELTA_START:g} the cold solve is the start of the principal family")
        return replace(sol, branch="principal")
    fam = None
    for fam in _families(sol, mesh):
        if fam.fold is not None or fam.delta_end >= delta:
            break
    assert fam is not None
    if fam.fold is not None and delta > fam.fold:
        label = f"other (beyond the fold of the principal family at delta={fam.fold:.8g})"
        if branch == "other":
            return replace(sol, branch=label)
        raise SolveError(delta, tau, "beyond a fold", math.nan,
                         f"the family of loops connected to the circle folds at delta={fam.fold:.8g} for "
                         f"tau={tau:g}; a loop at larger delta is on another branch (ask for it with "
                         f"branch='other' / --branch other)")
    s1_family = fam.s1_at(delta)
    if math.isnan(s1_family):
        label = (f"unverified (the principal family at tau={tau:g} was traced up to delta={fam.delta_end:.6g}: "
                 f"{fam.reason})")
        return replace(sol, branch=label)
    if abs(sol.s1 - s1_family) <= S1_MATCH:
        if branch == "other":
            raise SolveError(delta, tau, "on the principal branch", math.nan,
                             "the solve found the principal loop, not one of another branch")
        return replace(sol, branch="principal")
    if branch == "other":
        return replace(sol, branch=f"other (s1={sol.s1:.6g}; the principal loop has s1={s1_family:.6g})")
    # another branch below the fold: re-solve from the family's nearest point, on the solution's mesh
    from atl_ocp.solving.loop.solve import build_solution

    problem = loop_problem(fam.mesh)
    guess = build_solution(problem, fam.nearest_below(delta), None, float(fam.delta[max(
        0, int(np.searchsorted(fam.delta, delta)) - 1)]), tau, sol.tolerance, "family point", 0, 0.0)
    again = solve_loop(delta, tau, guess=guess, mesh=sol.mesh, tolerance=sol.tolerance, samples=samples,
                       branch="any")
    if abs(again.s1 - s1_family) > 10 * S1_MATCH:
        raise SolveError(delta, tau, "other branch", math.nan,
                         f"the cold solve reached another branch (s1={sol.s1:.6g}) and the solve from the "
                         f"principal family did not return to it (s1={again.s1:.6g}, family {s1_family:.6g})")
    return replace(again, branch="principal", status=again.status + " (re-solved from the principal family)")


def label_solution(sol: "LoopSolution", branch: str, guess: "LoopSolution | None", mesh: "Mesh",
                   samples: int = 201) -> "LoopSolution":
    """The branch label of a solution of :func:`~atl_ocp.solving.loop.solve.solve_loop` (see :func:`select_branch`).

    A warm start keeps its guess's label (``"unchecked"`` if it has none); a cold start is checked.

    Parameters
    ----------
    sol : LoopSolution
        The certified solution.
    branch : {"principal", "other", "any"}
        What was asked for.
    guess : LoopSolution or None
        The warm start, if any.
    mesh : Mesh
        The mesh asked for.
    samples : int, optional
        Field samples.

    Returns
    -------
    LoopSolution
    """
    if guess is not None:
        return replace(sol, branch=guess.branch or "unchecked")
    return select_branch(sol, branch, mesh, samples)


def from_family(delta: float, tau: float, mesh: "Mesh", tolerance: "Tolerance", samples: int = 201) -> "LoopSolution":
    """The principal loop at ``(delta, tau)`` reached along the family, when the homotopy in thickness failed.

    The homotopy in tau at fixed delta can meet a fold in tau (the fold of
    the family in delta passes this overlap at a smaller thickness) although
    the family at ``tau`` itself reaches ``delta``; the loop is then solved
    from the nearest point of the family traced at ``tau`` on ``mesh``.

    Parameters
    ----------
    delta, tau : float
        The request.
    mesh : Mesh
        Mesh of the trace and of the solve.
    tolerance : Tolerance
        Certification tolerances.
    samples : int, optional
        Field samples.

    Returns
    -------
    LoopSolution
        Labelled ``principal``.

    Raises
    ------
    SolveError
        ``"beyond a fold"`` naming the fold if the family folds below
        ``delta``; ``"family ended"`` if its trace ended before ``delta``.
    """
    from atl_ocp.solving.loop.inputs import MAX_INTERVALS
    from atl_ocp.solving.loop.solve import build_solution, solve_loop

    for m in (mesh, mesh.refined(2)):  # a trace that lost its certificate on a coarse mesh may fold on a finer one
        fam = principal_family(tau, m, tolerance)
        if fam.fold is not None or fam.delta_end >= delta or m.intervals * 2 > MAX_INTERVALS:
            break
    if fam.fold is not None and delta > fam.fold:
        raise SolveError(delta, tau, "beyond a fold", math.nan,
                         f"the family of loops connected to the circle folds at delta={fam.fold:.8g} for "
                         f"tau={tau:g}; a loop at larger delta is on another branch (ask for it with "
                         f"branch='other' / --branch other)")
    if fam.delta_end < delta:
        raise SolveError(delta, tau, "family ended", math.nan,
                         f"the homotopy in thickness failed, and the principal family at tau={tau:g} was traced "
                         f"only up to delta={fam.delta_end:.6g} ({fam.reason})")
    i = max(0, int(np.searchsorted(fam.delta, delta)) - 1)
    problem = loop_problem(fam.mesh)
    guess = build_solution(problem, fam.w[i], None, float(fam.delta[i]), tau, tolerance, "family point", 0, 0.0)
    guess = replace(guess, branch="principal")
    sol = solve_loop(delta, tau, guess=guess, mesh=fam.mesh, tolerance=tolerance, samples=samples)
    if fam.mesh != mesh:  # traced on the refined mesh: the result is on the mesh asked for
        sol = solve_loop(delta, tau, guess=sol, mesh=mesh, tolerance=tolerance, samples=samples)
    return replace(sol, status=sol.status + f" (from the principal family at delta={fam.delta[i]:.6g}: the "
                                            f"homotopy in thickness at this overlap failed)")
