"""The corrected Sadowsky ribbon (``w/L -> 0``): :func:`solve_sadowsky`, :func:`sadowsky_curve`, :class:`RibbonSolution`.

Declaration: :mod:`atl_ocp.problems.ribbon` (the Wunderlich ribbon, ``w/L > 0``,
is :mod:`atl_ocp.solving.ribbon_wunderlich`; :mod:`atl_ocp.solving.ribbon` chooses).
Paths to a solution, every step a certified Newton solve of the layer:

- ``half_twists = 0``: the planar loop (:func:`~atl_ocp.solving.loop.solve.solve_loop`)
  embedded in 3-D: it is the Sadowsky ribbon's equilibrium as it stands
  (no twist: the density is the elastica's), corrected by Newton.
- ``half_twists >= 1``: the Kirchhoff rod's twisted loop
  (:func:`~atl_ocp.solving.twisted.solve_twisted`, ``beta = 30``, ``c = 2``,
  the rod that linearises Sadowsky at small ``t/k``) at a small overlap, then
  the homotopy ``lam: 0 -> 1`` from the rod's conjugate energy to the
  ribbon's, then the overlap ``delta``.

Every continuation goes through :func:`follow_ribbon`, the engine's natural method
(:func:`atl_ocp.ocp.follow`) with the ribbons' step control.
"""

from __future__ import annotations

import math

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.curve import piecewise_curve
from atl_ocp.ocp.engine import ContinuationOptions, FollowError, follow
from atl_ocp.ocp.newton_options import NewtonOptions
from atl_ocp.ocp.solve import ProblemSolveError, solved
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.physics.panel_writhe import writhe_piecewise_polynomial
from atl_ocp.problems import ribbon as decl
from atl_ocp.problems import twisted as rodloop
from atl_ocp.solving.loop.solve import SolveError, Tolerance
from atl_ocp.solving.ribbon_solution import (MAX_HALF_TWISTS, ROD_BETA, ROD_C, RibbonSolution,  # noqa: F401
                                             RibbonSolveError, check_ribbon_inputs, declaration_of)

__all__ = ["solve_sadowsky", "sadowsky_curve", "DEFAULT_MESH", "ribbon_fields", "ribbon_surface",
           "build_ribbon_solution"]  # RibbonSolution, its error and checks: atl_ocp.solving.ribbon_solution

#: Mesh used when none is given (an even number of intervals puts B's midpoint, where the
#: Moebius loop's switch ``|t| = |k|`` sits by its flip symmetry, on a mesh point).
DEFAULT_MESH = Mesh(16, 5)
#: The rod's bending anisotropy at which a loop's homotopy starts: the rod is reached from the isotropic
#: rod (beta = 1) in one short leg, where beta = 30 took six; the homotopy in lam then ends on the same
#: ribbon (to 1e-12 in the decision vector at delta = 0.02, n = 1: docs/ribbon.md). ROD_BETA is the fallback.
START_BETA = 1.5
#: The first step of the homotopy in lam from the rod (the whole step diverges from the rod at n = 1).
LAM_FIRST_STEP = 0.5
_DELTA_START = 0.05


#: Newton's stopping rules on the ribbons' paths (SciPy's sparse LU: the compiled certified step of these
#: systems costs several times a factorisation, docs/benchmarks.rst). A point of a curve starts from the
#: last point's LU (``reuse_lu``): one factorisation of the 2524 unknowns of Mesh(16, 5) costs about six
#: chord steps, and from the Lagrange predictor at the curve's steps the chord contracts at once.
_NEWTON = NewtonOptions(tol=1e-10, max_iter=30, max_growth=10.0, reuse_lu=True)


def follow_ribbon(tr: Transcription, w: np.ndarray, p0: tuple, name: str, target, tol: Tolerance,
                  first_step: float | None = None):
    """Continue the certified solution ``w`` at ``p0`` in parameter ``name`` to ``target`` (a value or a list).

    The engine's natural method (:func:`atl_ocp.ocp.follow`): each target in turn from the last, the
    step halved where Newton fails, predictors from the last points' values (the secant, then higher
    degrees), Newton with SciPy's sparse LU and no IPOPT. Returns the decision vector at a single
    target, or one per target for a list.

    Raises
    ------
    FollowError
        If a target is not reached (a :class:`~atl_ocp.ocp.errors.NotSolvedError`).
    """
    single = np.ndim(target) == 0
    out = [x for x, _ in follow_certified(tr, w, p0, name, target, tol, first_step=first_step)]
    return out[-1] if single else out


def follow_certified(tr: Transcription, w: np.ndarray, p0: tuple, name: str, target,
                     tol: Tolerance, callback=None,
                     first_step: float | None = None) -> list[tuple[np.ndarray, tuple[float, float]]]:
    """:func:`follow_ribbon` with each point's certificate: ``[(w, (residual, violation)), ...]``, one per target.

    ``residual`` is the certificate the engine accepted the point by (``max`` of the fine-grid ODE
    residual and ``max |g|``, :func:`atl_ocp.ocp.acceptance.accept`, evaluated on exactly that ``w``),
    ``violation`` its ``max |g|``: a caller need not certify the point again. ``callback(i, point)`` is the
    engine's (:func:`atl_ocp.ocp.follow`), after each accepted point. ``first_step``: the first step's
    size if smaller than the largest gap between targets (the step then grows 1.5-fold after an easy one).
    """
    k = tr.problem.parameter_index(name)
    targets = [float(t) for t in np.atleast_1d(target)]
    gap = float(np.max(np.abs(np.diff([float(p0[k])] + targets)))) if targets else 0.0
    if gap == 0.0:
        ode, viol = tr.certify(w, *p0)
        return [(w, (max(float(np.max(ode)), viol), viol)) for _ in targets]
    first = min(gap, first_step) if first_step else gap
    opts = ContinuationOptions(initial_step=first, max_step=gap, min_step=min(first, 1e-7), grow=1.5,
                               corrector="newton-lu", predictor="lagrange", ipopt_fallback=False, newton=_NEWTON)
    try:
        start = solved(tr, w, p0, tol)
    except ProblemSolveError as exc:
        raise FollowError(f"{tr.problem.name}: the start is not a solution ({exc.status})", None, exc.status) from None
    br = follow(tr, start, k, to=targets, options=opts, tolerance=tol, callback=callback)
    return [(br.w[i + 1].copy(), (float(br.residual[i + 1]), float(br.violation[i + 1])))
            for i in range(len(targets))]


def parameters_of(tr: Transcription, **values) -> tuple:
    return tuple(float(values[n]) for n in tr.problem.parameters)


def _sadowsky_start(delta: float, half_twists: int, mesh: Mesh, tol: Tolerance) -> tuple[Transcription, np.ndarray, str]:
    from atl_ocp.ocp.solve import solve
    from atl_ocp.solving.twisted import solve_twisted

    if half_twists == 0:
        from atl_ocp.problems.loop import loop_problem
        from atl_ocp.solving.loop.solve import solve_loop

        tr = transcribe(decl.sadowsky_declaration(0), mesh)
        planar = solve_loop(delta, 0.0, mesh=mesh)
        w0 = rodloop.planar_guess(tr, planar, loop_problem(mesh))
        p = parameters_of(tr, delta=delta, beta=ROD_BETA, c=ROD_C, lam=1.0)
        return tr, solve(tr, p, w0, tolerance=tol, ipopt=False).w, "planar loop embedded, Newton"
    ring = delta == 0.0
    d0 = 0.0 if ring else min(delta, _DELTA_START)
    tr = transcribe((decl.sadowsky_ring_declaration if ring else decl.sadowsky_declaration)(half_twists), mesh)
    betas = (ROD_BETA,) if ring else (START_BETA, ROD_BETA)
    for i, beta in enumerate(betas):
        try:
            rodsol = solve_twisted(d0, 0.0, half_twists, beta, ROD_C, mesh=mesh, tolerance=tol, writhe_points=8)
            # the whole step lam: 0 -> 1 diverges (n = 1: six factorisations spent, then halved): start at 1/2
            w = follow_ribbon(tr, rodsol.w, parameters_of(tr, delta=d0, beta=beta, c=ROD_C, lam=0.0), "lam", 1.0,
                              tol, first_step=LAM_FIRST_STEP)
            break
        except (FollowError, SolveError):
            if i == len(betas) - 1:  # else the next rod (beta = ROD_BETA, the path before START_BETA)
                raise
    status = f"rod (beta={beta:g}, c={ROD_C:g}) at delta={d0:g}, homotopy rod -> Sadowsky"
    if not ring and delta != d0:
        tr, w, _, how = delta_path(tr, w, d0, [delta], tol, half_twists)[-1]
        status += ", " + how
    return tr, w, status


def _p(delta: float) -> tuple:
    return (float(delta), ROD_BETA, ROD_C, 1.0)  # the Sadowsky declarations' parameters at lam = 1


class _Tangency(Exception):
    """The watch of :func:`delta_path` stops the one-switch continuation before the predicted tangency."""


#: The flat arc's start: the one-switch loop continued to ``ARC_GAP`` below the tangency delta*, the arc
#: solved at ``ARC_GAP`` above it from that loop, its half-length guessed as ``ARC_GROWTH (delta - delta*)``
#: (about what it measures near delta*, docs/ribbon.md; Newton finds it).
ARC_GAP, ARC_GROWTH = 1e-4, 0.27


def arc_guess(tr: Transcription, w: np.ndarray, tra: Transcription, delta: float, half: float) -> np.ndarray:
    """A start on the arc declaration ``tra`` from the one-switch loop ``w`` of ``tr``: B's states interpolated
    onto B1, Bs, B2, the arc ``half`` either side of B's midpoint, A's copied, s1 and s2 at ``delta``."""
    out = np.zeros(tra.n)
    out[tra.phases["A"].block] = w[tr.phases["A"].block]
    s1, s2 = float(w[tr.scalar["s1"]]), float(w[tr.scalar["s2"]])
    mid = 0.5 * (s1 + s2)
    spans = {"B1": (s1, mid - half - s1), "Bs": (mid - half, 2.0 * half), "B2": (mid + half, s2 - mid - half)}
    for name, (start, length) in spans.items():
        ph = tra.phases[name]
        z = tr.phases["B"].interpolate(w, (start + length * ph.xi_points() - s1) / (s2 - s1))[0]
        out[ph.block] = z.ravel()
    for key, v in (("s1", delta), ("s2", 1.0 - delta), ("sigma1", mid - half), ("sigma2", mid + half)):
        out[tra.scalar[key]] = v
    return out


def delta_path(tr: Transcription, w: np.ndarray, d0: float, targets, tol: Tolerance, half_twists: int) -> list[tuple]:
    """The Sadowsky loop continued in delta from ``(d0, w)`` to each of the increasing ``targets``.

    The loop with one switch (:func:`~atl_ocp.problems.ribbon.sadowsky_declaration`) admits a point only
    while its switch is crossed transversally (:func:`~atl_ocp.problems.ribbon.switch_admissible`); where
    the continuation stops on that, delta* (the tangency) is found by the secant of the transversality
    through the last two points, the loop continued to ``ARC_GAP`` below it, and the loop goes on from
    ``ARC_GAP`` above it with the flat arc (:func:`~atl_ocp.problems.ribbon.sadowsky_arc_declaration`,
    started by :func:`arc_guess`).

    Returns
    -------
    list of (Transcription, ndarray, (residual, violation), str)
        Per target: the declaration's transcription, the decision vector, its certificate and how it was reached.

    Raises
    ------
    FollowError, ProblemSolveError
        Where a continuation or the arc's first solve fails.
    """
    from atl_ocp.ocp.solve import solve

    targets = [float(t) for t in targets]
    arc = "sigma1" in tr.scalar
    if arc or not targets:
        return [(tr, x, c, "continuation in delta" + (" (flat arc)" if arc else ""))
                for x, c in follow_certified(tr, w, _p(d0), "delta", targets, tol)]
    k = tr.problem.parameter_index("delta")
    seen = [(d0, np.asarray(w, dtype=float), None)]  # the points reached: (delta, w, certificate)
    crossing = [decl.crossing_transversality(tr, seen[0][1])]  # the transversality of each point of seen

    def watch(i: int, point) -> None:
        # stop before a target past the tangency the transversality's secant predicts (the declaration's
        # admissibility would refuse it, but only after the steps have been halved to their smallest)
        if i == 0:
            return
        seen.append((float(point.p[k]), point.w, (point.residual, point.violation)))
        crossing.append(decl.crossing_transversality(tr, point.w))
        if i < len(targets):
            (da, _, _), (db, _, _) = seen[-1], seen[-2]
            ta, tb = crossing[-1], crossing[-2]
            if ta and tb and min(ta) != min(tb):
                d_star = da + min(ta) * (db - da) / (min(ta) - min(tb))
                if da < d_star <= targets[i]:
                    raise _Tangency

    try:
        return [(tr, x, c, "continuation in delta")
                for x, c in follow_certified(tr, w, _p(d0), "delta", targets, tol, callback=watch)]
    except _Tangency:
        pass
    except FollowError as exc:
        if decl.NOT_TRANSVERSAL not in str(exc):
            raise
    done = len(seen) - 1
    one = [(tr, x.copy(), c, "continuation in delta") for _, x, c in seen[1:]]
    d_a, w_a = seen[-1][:2]
    d_b = max(0.5 * d_a, d_a - 1e-3) if done == 0 else seen[-2][0]  # a second point for the secant
    w_b = follow_ribbon(tr, w_a, _p(d_a), "delta", d_b, tol) if done == 0 else seen[-2][1]
    hi = targets[done]  # delta* lies below the next target (predicted, or the continuation could not reach it)
    for _ in range(30):
        # the secant of the (nearly linear) transversality, kept below what is known to be past delta*; each
        # step goes halfway to it, so the points approach delta* from the side where they are admitted
        tau_a, tau_b = min(decl.crossing_transversality(tr, w_a)), min(decl.crossing_transversality(tr, w_b))
        secant = d_a + tau_a * (d_b - d_a) / (tau_a - tau_b) if tau_a != tau_b else math.inf
        # far from delta* the transversality need not fall yet: then bisect between the last point and the bound
        d_star = secant if d_a < secant < hi else (hi if hi - d_a > 2.0 * ARC_GAP else 0.5 * (d_a + hi))
        if d_star - d_a <= 2.0 * ARC_GAP:
            break
        nxt = d_a + 0.5 * (d_star - d_a)
        try:
            w_n = follow_ribbon(tr, w_a, _p(d_a), "delta", nxt, tol)
        except FollowError as again:
            if decl.NOT_TRANSVERSAL not in str(again):
                raise
            hi = nxt
            continue
        w_b, d_b, w_a, d_a = w_a, d_a, w_n, nxt
    else:
        raise FollowError(f"{tr.problem.name}: the tangency of the switch was not bracketed below delta={hi:.7g}",
                          None, "tangency not located")
    below = [t for t in targets[done:] if t < d_star]  # short of the tangency: still one transversal switch
    one += [(tr, x, c, "continuation in delta") for x, c in follow_certified(tr, w_a, _p(d_a), "delta", below, tol)]
    above = targets[done + len(below):]
    if not above:
        return one
    tra = transcribe(decl.sadowsky_arc_declaration(int(half_twists)), tr.mesh)
    d1 = d_star + ARC_GAP
    start = solve(tra, _p(d1), arc_guess(tr, w_a, tra, d1, ARC_GROWTH * (d1 - d_star)), tolerance=tol,
                  ipopt=False, newton=_NEWTON)
    how = f"continuation in delta; flat arc from delta* = {d_star:.7g} (the switch's crossing tangential there)"
    rest = follow_certified(tra, start.w, _p(d1), "delta", above, tol)
    return one + [(tra, x, c, how) for x, c in rest]


def sadowsky_spans(tr: Transcription, w: np.ndarray) -> dict:
    """``{phase: (start, length)}`` in arc length along the ring of a Sadowsky solution (loop, ring or arc)."""
    if "s1" not in tr.scalar:
        return {"B": (0.0, 1.0)}
    s1, s2 = float(w[tr.scalar["s1"]]), float(w[tr.scalar["s2"]])
    if "sigma1" not in tr.scalar:
        return {"A": (0.0, s1), "B": (s1, s2 - s1)}
    a, b = float(w[tr.scalar["sigma1"]]), float(w[tr.scalar["sigma2"]])
    return {"A": (0.0, s1), "B1": (s1, a - s1), "Bs": (a, b - a), "B2": (b, s2 - b)}


def states_at(tr: Transcription, w: np.ndarray, s: np.ndarray, region: str) -> np.ndarray:
    """The states (rows) of a Sadowsky solution at arc lengths ``s`` of region ``region`` ("A" or "B"),
    from whichever of its phases holds each (B may be B1, the flat arc Bs and B2)."""
    s = np.asarray(s, dtype=float)
    out = np.zeros((len(s), len(phys.STATES)))
    spans = sadowsky_spans(tr, w)
    names = [n for n in spans if (n == "A") == (region == "A")]
    for i, name in enumerate(names):
        start, length = spans[name]
        last = i == len(names) - 1
        inside = (s >= start) & ((s <= start + length) if last else (s < start + length))
        if np.any(inside):
            out[inside] = tr.phases[name].interpolate(w, (s[inside] - start) / length)[0]
    return out


def phase_law(name: str, z: np.ndarray, pn: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(k, t, density)`` of a Sadowsky phase's states ``z`` (rows of points): the blended conjugate's
    gradient, or on the flat arc ``Bs`` its singular control, ``t = M3/4`` and ``W = 2 t^2``."""
    if name == "Bs":
        _, k, t = phys.sadowsky_arc_curvature([z[:, i] for i in range(z.shape[1])])
        return k, t, 2.0 * t * t
    kf = rodloop.STIFFNESS_FACTOR["A" if name == "A" else "B"]
    M = z[:, 10:13].T
    u = phys.blended_curvature(M, kf, pn["beta"], pn["c"], pn["lam"])
    return u[1], u[2], phys.blended_conjugate(M, kf, pn["beta"], pn["c"], pn["lam"])


def ribbon_fields(tr: Transcription, w: np.ndarray, p: tuple) -> dict:
    """Arc length, ``k``, ``t``, ``M2`` and the energy density along the ring A + B of a Sadowsky solution.

    Returns a dict of arrays ``s, k, t, M2, density, phase`` at the stored points (A then B, or B's phases).
    """
    pn = dict(zip(tr.problem.parameters, p))
    spans = sadowsky_spans(tr, w)
    out = {key: [] for key in ("s", "k", "t", "M2", "density", "phase")}
    for name, ph in tr.phases.items():
        z = ph.values(w)
        start, length = spans[name]
        k, t, density = phase_law(name, z, pn)
        out["s"].append(start + length * ph.xi_points())
        out["k"].append(k)
        out["t"].append(t)
        out["M2"].append(z[:, 11])
        out["density"].append(density)
        out["phase"].append(np.full(len(z), name))
    return {key: np.concatenate(v) for key, v in out.items()}


def _switches(tr: Transcription, w: np.ndarray, f: dict) -> tuple[tuple, bool]:
    """Sign changes of M2 within each phase: their arc length and whether each is at a mesh point."""
    out, on_mesh = [], True
    offset = 0
    for name, ph in tr.phases.items():
        if name == "Bs":  # M2 = 0 along the flat arc (its round-off signs are no switches)
            offset += ph.n_points
            continue
        m2 = f["M2"][offset:offset + ph.n_points]
        s = f["s"][offset:offset + ph.n_points]
        scale = max(1.0, float(np.max(np.abs(m2))))
        for i in np.where(np.sign(m2[1:]) * np.sign(m2[:-1]) < 0)[0]:
            # a zero at a stored point (the flip symmetry puts it on B's midpoint) is reported there: its
            # round-off sign says only on which side of it the change is seen
            j = i if abs(m2[i]) <= abs(m2[i + 1]) else i + 1
            out.append(float(s[j]) if abs(m2[j]) < 1e-8 * scale else float(0.5 * (s[i] + s[i + 1])))
            if not any(abs(m2[j]) < 1e-8 * scale for j in (i - 1, i, i + 1, i + 2) if 0 <= j < len(m2)):
                on_mesh = False
        offset += ph.n_points
    return tuple(out), on_mesh


def build_ribbon_solution(tr: Transcription, w: np.ndarray, p: tuple, delta: float, half_twists: int,
                          tol: Tolerance, status: str, writhe_points: int | None = None,
                          certificate: tuple[float, float] | None = None) -> RibbonSolution:
    """Derived quantities of a certified Sadowsky decision vector ``w`` (see :class:`RibbonSolution`).

    ``certificate``: ``(residual, violation)`` of exactly this ``w`` and ``p`` where the continuation that
    accepted it has them (:func:`follow_certified`); evaluated here otherwise.
    """
    if certificate is None:
        ode, viol = tr.certify(w, *p)
        certificate = (max(float(np.max(ode)), viol), viol)
    residual, viol = certificate
    pn = dict(zip(tr.problem.parameters, p))
    ring = "s1" not in tr.scalar
    s1, s2 = (0.0, 1.0) if ring else (float(w[tr.scalar["s1"]]), float(w[tr.scalar["s2"]]))
    spans = sadowsky_spans(tr, w)
    energy = twist = 0.0
    for name, ph in tr.phases.items():
        length = spans[name][1]
        law: list = []  # the law at the roots, evaluated once for both integrals
        energy += length * ph.quadrature(w, lambda z, name=name: law.append(phase_law(name, z, pn)) or law[0][2])
        twist += length * ph.quadrature(w, lambda z: law[0][1])
    twist /= 2 * math.pi
    wr = centreline_writhe(tr, w, spans, writhe_points)
    f = ribbon_fields(tr, w, p)
    switches, on_mesh = _switches(tr, w, f)
    arc = (spans["Bs"][0], spans["Bs"][0] + spans["Bs"][1]) if "Bs" in spans else ()
    # the arc's ends are where the density enters and leaves |t| > |k| (M2 = 0 there: a round-off sign of M2 at
    # B1's last or B2's first point is the same point, not another switch)
    switches = tuple(sorted([x for x in switches if not any(abs(x - e) < 1e-9 for e in arc)] + list(arc)))
    absk = np.abs(f["k"])
    if ring:
        gp = ge = float("nan")
    else:
        MA = tr.phases["A"].values(w)[-1, 10:13]
        MB = tr.phases["B1" if arc else "B"].values(w)[0, 10:13]
        # A's own layer at A's curvature: its density is the single layer's at moment M_A / 2
        WA = float(phys.blended_conjugate(MA / 2.0, 1.0, pn["beta"], pn["c"], pn["lam"]))
        WB = float(phys.blended_conjugate(MB, 1.0, pn["beta"], pn["c"], pn["lam"]))
        gp, ge = WB - WA, WB - 2.0 * WA
    return RibbonSolution(
        model="sadowsky", width=0.0, delta=float(delta), half_twists=int(half_twists), s1=s1, s2=s2,
        gamma_paper=gp, gamma_energy=ge, energy=float(energy), twist=float(twist), writhe=float(wr),
        link=float(twist + wr), min_k=float(np.min(absk)),
        max_t_over_k=float(np.max(np.abs(f["t"]) / np.maximum(absk, 1e-300))),
        switches=switches, switch_on_mesh_point=on_mesh, residual=float(residual), violation=float(viol),
        mesh=tr.mesh, tolerance=tol, status=status, w=w.copy(), flat_arc=arc)


def centreline_writhe(tr: Transcription, w: np.ndarray, spans: dict, writhe_points: int | None = None) -> float:
    """The writhe of the ring's centreline (the first three states of the phases ``spans`` names).

    Parameters
    ----------
    tr : Transcription
    w : ndarray
        A decision vector.
    spans : dict
        ``{phase: (start, length)}`` in arc length along the ring (a length of 0: not on it).
    writhe_points : int or None
        None: the Gauss integral of the collocation polynomials themselves by panel quadrature
        (:func:`~atl_ocp.ocp.curve.piecewise_curve`; the intervals are the panels; the rule of
        :func:`~atl_ocp.physics.rod.writhe_gauss`, evaluated from the polynomials' samples by
        :func:`~atl_ocp.physics.panel_writhe.writhe_piecewise_polynomial`). An integer in [8, 100000]:
        the exact polygon formula on that many and twice as many vertices, extrapolated
        (:func:`~atl_ocp.physics.rod.writhe`): an independent check, to O(1/n^4).

    Returns
    -------
    float
    """
    order = sorted((start, name, length) for name, (start, length) in spans.items() if length > 0)
    if writhe_points is None:
        pieces = [(tr.phases[name], start, length) for start, name, length in order]
        curve, edges = piecewise_curve(pieces, w)
        return writhe_piecewise_polynomial(curve, edges, max(ph.mesh.degree for ph, _, _ in pieces))
    if isinstance(writhe_points, bool) or not isinstance(writhe_points, (int, np.integer)) \
            or not 8 <= writhe_points <= 100_000:
        raise ValueError(f"writhe_points must be None or an integer in [8, 100000], got {writhe_points!r}")
    total = sum(length for _, _, length in order)

    def polygon(n: int) -> np.ndarray:
        parts = []
        for _, name, length in order:
            m = max(2, int(round(n * length / total)))
            parts.append(tr.phases[name].interpolate(w, np.arange(m) / m)[0][:, :3])
        return np.concatenate(parts)

    return rod.writhe(polygon, int(writhe_points))


def solve_sadowsky(delta: float, half_twists: int = 1, mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                   writhe_points: int | None = None) -> RibbonSolution:
    """The adhesive loop of the corrected Sadowsky ribbon (``w/L -> 0``; :func:`atl_ocp.solving.ribbon.solve_ribbon`).

    Raises
    ------
    ValueError
        On bad input.
    RibbonSolveError
        If a step of the path fails.
    """
    delta = float(delta)
    check_ribbon_inputs(delta, half_twists, 0.0)
    mesh, tol = mesh or DEFAULT_MESH, tolerance or Tolerance()
    try:
        tr, w, status = _sadowsky_start(delta, int(half_twists), mesh, tol)
    except (FollowError, SolveError, ProblemSolveError, RuntimeError) as exc:
        if isinstance(exc, RibbonSolveError):
            raise
        raise RibbonSolveError(delta, int(half_twists), 0.0, str(exc)) from None
    p = parameters_of(tr, delta=delta, beta=ROD_BETA, c=ROD_C, lam=1.0)
    return build_ribbon_solution(tr, w, p, delta, int(half_twists), tol, status, writhe_points)


def sadowsky_curve(deltas, half_twists: int = 1, mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                   writhe_points: int | None = None) -> list[RibbonSolution]:
    """The Sadowsky ribbon's equilibria at the monotone overlaps ``deltas`` (:func:`atl_ocp.solving.ribbon.ribbon_curve`).

    Continued in increasing delta (a decreasing list is the same points in reverse order), past the tangency
    of the switch with the flat arc (:func:`delta_path`).
    """
    deltas = [float(d) for d in deltas]
    if len(deltas) > 1 and deltas[-1] < deltas[0]:
        return sadowsky_curve(deltas[::-1], half_twists, mesh, tolerance, writhe_points)[::-1]
    first = solve_sadowsky(deltas[0], half_twists, mesh=mesh, tolerance=tolerance, writhe_points=writhe_points)
    tol = first.tolerance
    tr = transcribe(declaration_of(first), first.mesh)
    for d in deltas[1:]:
        check_ribbon_inputs(d, half_twists, 0.0)
    try:
        path = delta_path(tr, first.w, deltas[0], deltas[1:], tol, half_twists) if len(deltas) > 1 else []
    except (FollowError, ProblemSolveError) as exc:
        raise RibbonSolveError(deltas[-1], half_twists, 0.0, f"continuation in delta from {deltas[0]:.6g}: {exc}") from None
    return [first] + [build_ribbon_solution(trd, w, _p(d), d, half_twists, tol, how, writhe_points, certificate=cert)
                      for d, (trd, w, cert, how) in zip(deltas[1:], path)]


def ribbon_surface(sol: RibbonSolution, points: int = 400) -> dict:
    """Samples along the ring A + B for drawing the strip: ``s, r, d2, d3, eta, k, eta_prime`` (rows per sample).

    The developable strip is ``r(s) + x (d2 + eta d3)``, ``|x| <= w/2`` (its rulings); for the
    Sadowsky ribbon ``eta = t/k`` (``w/L -> 0``: draw it at any small width).
    """
    from atl_ocp.problems import ribbon_wunderlich as wdecl
    from atl_ocp.problems.ribbon_wunderlich_a import phase_spans

    tr = transcribe(declaration_of(sol), sol.mesh)
    if sol.model == "wunderlich":
        spans = phase_spans(tr, sol.w, sol.width)
    else:
        spans = sadowsky_spans(tr, sol.w)
    out = {key: [] for key in ("s", "r", "d2", "d3", "eta", "k", "eta_prime")}
    total = sum(length for _, length in spans.values())
    for name, ph in tr.phases.items():
        start, length = spans[name]
        m = max(4, int(round(points * length / total)))
        xi = np.arange(m) / m
        z, dz = ph.interpolate(sol.w, xi)
        R = rod.rotation(z[:, 3:7].T)
        kf = rodloop.STIFFNESS_FACTOR["A" if name.startswith("A") else "B"]
        if sol.model == "wunderlich":
            cv = wdecl.controls([z[:, i] for i in range(z.shape[1])], kf, sol.width, lib=phys.NUMPY)
            k, eta, deta = cv["k"], z[:, 13], cv["v"] / sol.width
        else:
            k, t, _ = phase_law(name, z, {"beta": ROD_BETA, "c": ROD_C, "lam": 1.0})
            eta = t / np.where(np.abs(k) > 1e-300, k, 1e-300)
            deta = np.gradient(eta, start + length * xi) if m > 2 else np.zeros(m)
        for key, val in (("s", start + length * xi), ("r", z[:, :3]), ("d2", np.array(R[1]).T),
                         ("d3", np.array(R[2]).T), ("eta", eta), ("k", k), ("eta_prime", deta)):
            out[key].append(val)
    return {key: np.concatenate(v) for key, v in out.items()}
