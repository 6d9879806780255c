"""Solving the adhesive loop of a ribbon: :func:`solve_ribbon` and :func:`ribbon_curve` choose the model by the width.

``w/L = 0``: the corrected Sadowsky ribbon (:mod:`atl_ocp.solving.ribbon_sadowsky`);
``w/L > 0``: the Wunderlich ribbon (:mod:`atl_ocp.solving.ribbon_wunderlich`).
A solution's stability at fixed overlap comes from the discrete ribbon's
second variation (:func:`label_stability`, :mod:`atl_ocp.analysis.ribbon_discrete`).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from atl_ocp.analysis.ribbon_discrete import _start_from_solution, minimise_flat_arc, minimise_ribbon
from atl_ocp.analysis.twisted_rods import _edges
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.errors import NotSolvedError
from atl_ocp.ocp.solve import solve
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import transcribe
from atl_ocp.physics import ribbon as phys
from atl_ocp.problems.ribbon_wunderlich import wunderlich_declaration
from atl_ocp.problems.ribbon_wunderlich_a import wunderlich_a_declaration
from atl_ocp.solving.ribbon_sadowsky import (  # noqa: F401  (the public names of the ribbon)
    DEFAULT_MESH,
    MAX_HALF_TWISTS,
    RibbonSolution,
    RibbonSolveError,
    check_ribbon_inputs,
    ribbon_fields,
    ribbon_surface,
    sadowsky_curve,
    solve_sadowsky,
)
from atl_ocp.solving.ribbon_stable import _with_force, discrete_to_wunderlich, inflections
from atl_ocp.solving.ribbon_wunderlich import build_wunderlich_solution, solve_wunderlich, wunderlich_curve

__all__ = ["RibbonSolution", "RibbonSolveError", "solve_ribbon", "ribbon_curve", "label_stability", "stable_beside", "ribbon_surface",
           "DEFAULT_MESH", "MAX_HALF_TWISTS"]


def solve_ribbon(delta: float, half_twists: int = 1, width: float = 0.0, mesh: Mesh | None = None,
                 tolerance: Tolerance | None = None, writhe_points: int | None = None,
                 stability: int | None = None) -> RibbonSolution:
    """Solve the adhesive loop of a ribbon (zero thickness).

    Parameters
    ----------
    delta : float
        Overlap in [0, 1/2) (zero: the free ring, a Moebius band for ``half_twists = 1``).
    half_twists : int
        Half-twists ``n`` in [0, :data:`MAX_HALF_TWISTS`].
    width : float
        ``w/L`` in [0, 1): 0 the corrected Sadowsky ribbon, positive the Wunderlich ribbon.
    mesh : Mesh, optional
        Discretisation (:data:`DEFAULT_MESH`).
    tolerance : Tolerance, optional
        Certification tolerances.
    writhe_points : int or None
        None (default): the writhe of the collocation centreline by panel
        quadrature; an integer in [8, 100000]: by the exact polygon formula on
        that many and twice as many vertices, extrapolated (an independent
        check; :func:`atl_ocp.solving.ribbon_sadowsky.centreline_writhe`).
    stability : int, optional
        Edges of the discrete ribbon whose second variation labels the solution
        (:func:`label_stability`); None: not computed.

    Returns
    -------
    RibbonSolution

    Raises
    ------
    ValueError
        On bad input.
    RibbonSolveError
        If a step of the path fails.
    """
    delta, width = float(delta), phys.check_width(width)
    check_ribbon_inputs(delta, half_twists, width)
    with _mesh_on_failure(mesh):
        if width > 0.0:
            sol = solve_wunderlich(delta, int(half_twists), width, mesh=mesh, tolerance=tolerance,
                                   writhe_points=writhe_points)
        else:
            sol = solve_sadowsky(delta, int(half_twists), mesh=mesh, tolerance=tolerance, writhe_points=writhe_points)
    if stability:
        sol = label_stability(sol, int(stability))
    return sol


#: Relative energy drop of the discrete ribbon below the collocation's beyond which it has left the
#: equilibrium it was started on (its own discretisation error on 100 edges: 9e-4 relative on the Sadowsky
#: band, 3e-3 on the w/L = 0.3 loop at delta = 0.2; docs/ribbon.md).
DESCENT_MARGIN = 2e-2
#: Largest change of an edge's frame (unit quaternions, up to sign) between the discrete ribbon's start and its
#: minimiser beyond which it has left the equilibrium whatever its energy: 4e-4 to 1.2e-2 where it stays
#: (Sadowsky and Wunderlich loops, w/L up to 0.4), 0.89 to 1.41 where it goes to another state -- some only
#: 0.4 % lower (w/L = 0.3, delta = 0.02), 1.9 % (0.4, 0.02), below DESCENT_MARGIN (docs/ribbon.md).
SHAPE_MARGIN = 0.1


def _shape_change(sol: RibbonSolution, d) -> float:
    """Largest ``min(|q - q0|, |q + q0|)`` over the edges between the discrete ribbon ``d`` and its start ``sol``."""
    _, h, _ = _edges(sol.delta, d.edges)
    q0, q = _start_from_solution(sol, h).T, d.quaternions
    return float(np.max(np.minimum(np.linalg.norm(q - q0, axis=1), np.linalg.norm(q + q0, axis=1))))


def label_stability(sol: RibbonSolution, edges: int, look_for_stable: bool = True) -> RibbonSolution:
    """``sol`` with ``stable`` and ``smallest_eigenvalue`` from the discrete ribbon's second variation.

    The discrete ribbon is started on ``sol``; if it descends far below it (more than
    :data:`DESCENT_MARGIN` relative), or ends lower with its shape moved away (an edge's frame by more than
    :data:`SHAPE_MARGIN`), the equilibrium is not a local minimum at fixed overlap: ``stable`` is False and
    the eigenvalue (that of the lower state) is not reported; then, for the Wunderlich ribbon and
    ``look_for_stable``, the descended shape is re-converged by the collocation
    (:func:`stable_beside`), labelled in turn and returned as
    ``stable_state`` (None if the collocation did not re-converge: the note says why). If the discrete
    ribbon ends elsewhere (frames moved) and higher, the state it reached is re-converged by the collocation: if
    that is lower, ``sol`` is labelled UNSTABLE beside it, else nothing is concluded; if the discrete minimiser
    fails from it (RuntimeError), neither: ``stable`` is None and the note says why. A Sadowsky loop with the
    flat arc is started with its switch smoothed, the smoothing closed in steps
    (:func:`~atl_ocp.analysis.ribbon_discrete.minimise_flat_arc`: the density is only C1 at the arc's
    ends); its label is the smaller one-sided eigenvalue there.
    """
    how = ""
    try:
        if sol.model == "sadowsky" and sol.flat_arc:  # the density only C1 at the arc's ends: the switch smoothed
            d, path = minimise_flat_arc(sol, edges)
            empty = d.switch_gap > 2.0 * d.smoothing
            how = (f"; the switch smoothed, its window closed to |k^2/t^2 - 1| < {d.smoothing:g}"
                   + (f" and empty (nearest joint {d.switch_gap:.2g}): a KKT point of the unsmoothed discrete ribbon,"
                      f" stationarity {d.exact_stationarity:.2g}" if empty else
                      f" with a joint in it ({d.switch_gap:.2g}): one-sided eigenvalues {d.one_sided[0]:.4g} (flat),"
                      f" {d.one_sided[1]:.4g} (classical), unsmoothed stationarity {d.exact_stationarity:.2g}"))
        else:
            d = minimise_ribbon(sol.delta, sol.half_twists, sol.width, edges=edges, start=sol)
    except RuntimeError as exc:  # the discrete minimiser reached no certified KKT point from sol: no label
        return replace(sol, stable=None, stability_note=f"not computed ({str(exc).split(': ', 1)[-1][:90]})")
    moved = _shape_change(sol, d)
    if d.energy < sol.energy * (1.0 - DESCENT_MARGIN) or (moved > SHAPE_MARGIN and d.energy < sol.energy):
        note = (f"UNSTABLE at fixed overlap: the discrete ribbon ({edges} edges) started on it descends to another "
                f"state of energy {d.energy:.6g} ({100 * (1 - d.energy / sol.energy):.1f} % lower; frames moved by "
                f"up to {moved:.2g})")
        other, why = None, ""
        if look_for_stable and sol.model == "wunderlich":
            other, _, why = stable_beside(sol, edges, 0.0, descended=d)
            if other is not None:
                other = label_stability(other, edges, look_for_stable=False)
        return replace(sol, stable=False, smallest_eigenvalue=float("nan"), stable_state=other,
                       stable_state_note=why, stability_note=note)
    if moved > SHAPE_MARGIN and look_for_stable and sol.model == "wunderlich":
        # it left the state for another, ending above it by less than the discretisations' difference (at
        # w/L = 0.2, delta = 0.2: 0.08 % above); the collocation re-converges that state to compare like with like
        other, _, why = stable_beside(sol, edges, -1.0, descended=d)  # margin < 0: re-converged whatever its energy
        if other is not None:  # lower than sol (stable_beside returns no state that is not)
            return replace(sol, stable=False, smallest_eigenvalue=float("nan"),
                           stable_state=label_stability(other, edges, look_for_stable=False), stable_state_note=why,
                           stability_note=(f"UNSTABLE at fixed overlap: the discrete ribbon ({edges} edges) started on "
                                           f"it leaves it (frames moved by up to {moved:.2g}) for another state, "
                                           f"re-converged {100 * (1 - other.energy / sol.energy):.2g} % lower"))
    if d.energy > sol.energy * (1.0 + DESCENT_MARGIN) or moved > SHAPE_MARGIN:
        return replace(sol, stable=None, stability_note=(
            f"not computed (the discrete ribbon went to another state, energy {d.energy:.6g}, frames moved by up "
            f"to {moved:.2g})"))
    return replace(sol, stable=bool(d.min_eigenvalue > 0), smallest_eigenvalue=float(d.min_eigenvalue),
                   stability_note=(f"{'STABLE' if d.min_eigenvalue > 0 else 'UNSTABLE'} at fixed overlap (smallest "
                                   f"eigenvalue {d.min_eigenvalue:.4g}, discrete ribbon of {edges} edges, energy "
                                   f"{d.energy:.6g}{how})"))


def ribbon_curve(deltas, half_twists: int = 1, width: float = 0.0, mesh: Mesh | None = None,
                 tolerance: Tolerance | None = None, writhe_points: int | None = None) -> list[RibbonSolution]:
    """Equilibria at the monotone overlaps ``deltas``, each continued from the last (the engine's natural method).

    Raises
    ------
    ValueError
        If ``deltas`` is not a strictly monotone sequence of positive overlaps, or the width is out of range.
    RibbonSolveError
        Where the continuation fails (e.g. at a fold in delta).
    """
    deltas = [float(d) for d in deltas]
    if not deltas or any((b - a) * (deltas[-1] - deltas[0]) <= 0 for a, b in zip(deltas, deltas[1:])):
        raise ValueError("deltas must be a non-empty strictly monotone sequence")
    if any(d <= 0 for d in deltas):
        raise ValueError("a ribbon curve needs delta > 0 at every point")
    width = phys.check_width(width)
    with _mesh_on_failure(mesh):
        if width > 0.0:
            return wunderlich_curve(deltas, half_twists, width, mesh=mesh, tolerance=tolerance,
                                    writhe_points=writhe_points)
        return sadowsky_curve(deltas, half_twists, mesh=mesh, tolerance=tolerance, writhe_points=writhe_points)


@contextmanager
def _mesh_on_failure(mesh: Mesh | None):
    """A :class:`RibbonSolveError` leaves with ``fixed_mesh``, the mesh the ribbon used (it does not refine
    it): the command line's hint names that mesh, not the planar loop's default."""
    try:
        yield
    except RibbonSolveError as exc:
        exc.fixed_mesh = mesh or DEFAULT_MESH
        raise


def stable_beside(sol, edges: int = 100, margin: float = 2e-2, descended=None) -> tuple:
    """The state the discrete ribbon descends to from ``sol``, re-converged by the collocation.

    On the declaration with the inflection on B (:mod:`atl_ocp.problems.ribbon_wunderlich`), or, for odd n
    when the descended shape's ``k`` changes sign in the overlap A only, on the one with the inflection in A
    (:mod:`atl_ocp.problems.ribbon_wunderlich_a`; the stable states beside the delta = 0.45 loops).

    Parameters
    ----------
    sol : RibbonSolution
        A Wunderlich loop or ring (``width > 0``).
    edges : int
        Edges of the discrete ribbon, in [20, 1000].
    margin : float
        Relative energy drop below which the discrete ribbon is taken to have stayed on ``sol``; negative: the
        descended shape is re-converged whatever its discrete energy (and returned if the collocation's is lower).
    descended : DiscreteRibbonResult, optional
        The discrete ribbon already minimised from ``sol`` on ``edges`` edges (else it is minimised here).

    Returns
    -------
    (RibbonSolution or None, DiscreteRibbonResult, str)
        The re-converged state (None if the discrete ribbon stayed on ``sol`` or the collocation did not
        converge from it; not yet labelled), the discrete ribbon and a one-line note of what happened.

    Raises
    ------
    ValueError
        If ``sol`` is a Sadowsky solution (``width = 0``: not written) or ``edges`` is out of range.
    RuntimeError
        If the discrete ribbon reaches no certified KKT point.
    """
    if sol.model != "wunderlich":
        raise ValueError("the stable state beside an unstable ribbon is looked for in the Wunderlich model only "
                         f"(width > 0), got {sol.model}")
    if not 20 <= int(edges) <= 1000:
        raise ValueError(f"edges must be in [20, 1000], got {edges!r}")
    d = descended or minimise_ribbon(sol.delta, sol.half_twists, sol.width, edges=int(edges), start=sol)
    if d.energy >= sol.energy * (1.0 - margin):
        return None, d, "the discrete ribbon stays on this state"
    _, h, _ = _edges(sol.delta, int(edges))
    where = inflections(d, h, sol.s1, sol.s2)
    # the declaration the descended shape fits: its inflection on B, or (odd n, none on B) in the overlap A
    region = "A" if sol.half_twists % 2 and where["A"] and not where["B"] else "B"
    if region == sol.inflection_in:
        tr = sol.transcription()
    else:
        tr = transcribe((wunderlich_a_declaration if region == "A" else wunderlich_declaration)(sol.half_twists),
                        sol.mesh)
    found = "re-converged from the discrete ribbon's descent" + (
        f" (its inflection in the overlap A, s = {', '.join(f'{x:.3f}' for x in where['A'])})" if region == "A" else "")
    new, errors = _reconverge(tr, sol, d, margin, int(edges), region)
    if new is None and 2 * int(edges) <= 1000:
        # a coarse descent's shape can lie too far from the state for Newton (w/L = 0.3, delta = 0.05: from 100
        # edges the iterate diverges, from 120-200 it converges to the same state, 88.3714602034): the shape of
        # a discrete ribbon twice as fine, minimised from sol in turn, is mapped once more
        fine = minimise_ribbon(sol.delta, sol.half_twists, sol.width, edges=2 * int(edges), start=sol)
        new, more = _reconverge(tr, sol, fine, margin, 2 * int(edges), region)
        errors += [f"{2 * int(edges)} edges: " + e for e in more]
    if new is not None:
        return new, d, found
    return None, d, "the collocation did not re-converge from the descended shape: " + "; ".join(errors)


def _reconverge(tr, sol, d, margin: float, edges: int, region: str) -> tuple:
    """``(solution or None, errors)``: Newton on ``tr`` from the discrete ribbon ``d``'s shape, mapped."""
    errors = []
    for sign in (-1.0, 1.0):  # the closure multiplier is the force up to the convention's sign
        dd = d if sign > 0 else _with_force(d, -d.closure_force)
        w0 = discrete_to_wunderlich(tr, sol, dd)
        try:
            w = solve(tr, (sol.delta, sol.width), w0, tolerance=sol.tolerance, ipopt=False).w
        except NotSolvedError as exc:
            errors.append(str(getattr(exc, "status", exc))[:80])
            continue
        new = build_wunderlich_solution(tr, w, sol.delta, sol.half_twists, sol.width, sol.tolerance,
                                        f"re-converged from the discrete ribbon's descent ({edges} edges) off an "
                                        "unstable state" + (", inflection in A" if region == "A" else ""))
        if new.energy < sol.energy * (1.0 - max(margin / 2, 1e-6)):  # not the same state converged back
            return new, errors
        errors.append(f"converged back to energy {new.energy:.6g}")
    return None, errors
