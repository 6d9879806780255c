"""Solving the Wunderlich ribbon's loop (``w/L > 0``): :func:`solve_wunderlich`, :func:`wunderlich_curve`.

Declaration: :mod:`atl_ocp.problems.ribbon_wunderlich`. Path to a solution:
the corrected Sadowsky loop at the same overlap (:func:`~atl_ocp.solving.ribbon.solve_ribbon`,
the ``w/L -> 0`` limit) gives ``r, q, n, M``; ``eta = t/k`` from it, its jump
at the switch smoothed over the width, ``p_eta = 0``; Newton (IPOPT as the
fallback) at ``w/L = 0.1``, then continuation in the width through
:func:`atl_ocp.solving.ribbon.follow_ribbon` (the one continuation of the ribbon code).
"""

from __future__ import annotations

import math

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.engine import FollowError
from atl_ocp.ocp.solve import ProblemSolveError, solve
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.problems import ribbon_wunderlich as wdecl
from atl_ocp.problems import twisted as rodloop
from atl_ocp.problems.ribbon_wunderlich_a import inflection_region, phase_spans
from atl_ocp.solving import ribbon_sadowsky as sad
from atl_ocp.solving.loop.solve import Tolerance

__all__ = ["solve_wunderlich", "wunderlich_curve", "wunderlich_fields", "WIDTH_START", "DIRECT_WIDTH", "DEFAULT_MESH"]

#: Width at which the path from the Sadowsky loop is first solved.
WIDTH_START = 0.1
#: Widest strip for which Newton is first tried from the Sadowsky loop at the requested width itself (wider:
#: Newton at :data:`WIDTH_START`, then continuation in width). At w/L = 0.4, delta = 0.02 that first Newton step
#: went to states of 1e132 with a finite (clipped) residual, where the Jacobian held inf and NaN and SuperLU
#: crashed the process (B's end phases declared, this session); at w/L <= 0.3 it converges.
DIRECT_WIDTH = 0.3
#: Mesh of each Wunderlich phase when none is given (B is ``2 SIDE`` phases, its ends and nested regions graded
#: towards the inflection, :data:`atl_ocp.problems.ribbon_wunderlich.B_PHASES`).
DEFAULT_MESH = Mesh(16, 5)
#: Tolerance when none is given: the package's own (fine-grid residual 1e-4). With one middle phase of B the
#: residual of the interval holding the inflection (``|v| -> 2``, ``k ~ A / ln(1/|A|)``, not smooth) fell only
#: like the interval's length and the bound had been loosened to 1e-3; the graded phases meet 1e-4.
DEFAULT_TOLERANCE = Tolerance()


def _kf(name: str) -> float:
    return rodloop.STIFFNESS_FACTOR["A" if name.startswith("A") else "B"]


def _guess(tr: Transcription, sol, width: float) -> np.ndarray:
    """The Sadowsky solution ``sol`` on the Wunderlich phases, ``eta = t/k`` smoothed over the width, ``p_eta = 0``."""
    trs = transcribe(sad.declaration_of(sol), sol.mesh)
    ps = sad.parameters_of(trs, delta=sol.delta, beta=sad.ROD_BETA, c=sad.ROD_C, lam=1.0)
    pn = dict(zip(trs.problem.parameters, ps))
    w = np.zeros(tr.n)
    mid = 0.5 * (sol.s1 + sol.s2)
    for name, i in tr.scalar.items():
        w[i] = mid if name == "si" else getattr(sol, name)  # the Sadowsky loop's switch: B's midpoint
    spans = wdecl.phase_spans(tr, w, width)
    for name, ph in tr.phases.items():
        start, length = spans[name]
        # clipped to the Sadowsky region: a phase's last point may pass s1 or s2 by a rounding, where states_at
        # has no phase and returns zeros (M = 0: eta not finite)
        s = np.clip(start + length * ph.xi_points(), *((0.0, sol.s1) if name.startswith("A") else (sol.s1, sol.s2)))
        z = np.zeros((len(s), len(wdecl.STATES)))
        zs = sad.states_at(trs, sol.w, s, "A" if name.startswith("A") else "B")  # B: also past delta*'s flat arc
        u = phys.blended_curvature(zs[:, 10:13].T, _kf(name), pn["beta"], pn["c"], pn["lam"])
        eta = u[2] / np.where(np.abs(u[1]) > 1e-12, u[1], 1e-12)
        if not name.startswith("A"):  # the switch at B's midpoint: eta from +-1 to -+1, spread over the width
            near = np.abs(s - mid) < 2 * width
            eta = np.where(near, eta * np.abs(np.tanh((s - mid) / width)), eta)
        z[:, :13] = zs
        z[:, 13] = eta
        w[ph.block] = z.ravel()
    return w


def _declaration(delta: float, half_twists: int):
    return (wdecl.wunderlich_ring_declaration if delta == 0.0 else wdecl.wunderlich_declaration)(half_twists)


def wunderlich_fields(tr: Transcription, w: np.ndarray, width: float) -> dict:
    """Arc length, ``k``, ``t``, ``eta``, ``v``, the energy density, the Hamiltonian and the phase at the stored points."""
    spans = phase_spans(tr, w, width)
    out = {key: [] for key in ("s", "k", "t", "eta", "v", "density", "H", "phase")}
    for name, ph in tr.phases.items():
        z = ph.values(w)
        cv = wdecl.controls([z[:, i] for i in range(z.shape[1])], _kf(name), width, lib=phys.NUMPY)
        start, length = spans[name]
        d3 = np.array(rod.rotation(z[:, 3:7].T)[2])
        H = (np.sum(d3.T * z[:, 7:10], axis=1) + z[:, 11] * cv["k"] + z[:, 12] * cv["t"]
             + z[:, 14] * cv["v"] / width - cv["density"])
        for key, val in (("s", start + length * ph.xi_points()), ("k", cv["k"]), ("t", cv["t"]),
                         ("eta", z[:, 13]), ("v", cv["v"]), ("density", cv["density"]), ("H", H),
                         ("phase", np.full(len(z), name))):
            out[key].append(val)
    return {key: np.concatenate(v) for key, v in out.items()}


def build_wunderlich_solution(tr: Transcription, w: np.ndarray, delta: float, half_twists: int, width: float,
                              tol: Tolerance, status: str, writhe_points: int | None = None) -> "sad.RibbonSolution":
    """Derived quantities of a certified Wunderlich decision vector ``w``."""
    ode, viol = tr.certify(w, delta, width)
    spans = phase_spans(tr, w, width)
    ring = "s1" not in tr.scalar
    s1, s2 = (0.0, 1.0) if ring else (float(w[tr.scalar["s1"]]), float(w[tr.scalar["s2"]]))
    energy = twist = 0.0
    for name, ph in tr.phases.items():
        def c(z, name=name):
            return wdecl.controls([z[:, i] for i in range(z.shape[1])], _kf(name), width, lib=phys.NUMPY)
        energy += spans[name][1] * ph.quadrature(w, lambda z: c(z)["density"])
        twist += spans[name][1] * ph.quadrature(w, lambda z: c(z)["t"])
    twist /= 2 * math.pi

    wr = sad.centreline_writhe(tr, w, spans, writhe_points)
    f = wunderlich_fields(tr, w, width)
    k = f["k"]
    switches = tuple(float(0.5 * (f["s"][i] + f["s"][i + 1])) for i in np.where(np.sign(k[1:]) * np.sign(k[:-1]) < 0)[0]
                     if f["phase"][i] == f["phase"][i + 1])
    if "si" in tr.scalar and half_twists % 2:  # the declared inflection (A = 0 there, on B or in A), a joint of phases
        si = float(w[tr.scalar["si"]])  # a sign change found beside it is its own, seen across the joint
        switches = tuple(sorted([x for x in switches if abs(x - si) > 1e-3] + [si]))
    if ring:
        gp = ge = float("nan")
    else:
        along = sorted(spans, key=lambda m: spans[m][0])  # the phases in order along the ring
        a_names, b_names = [m for m in along if m.startswith("A")], [m for m in along if m.startswith("B")]
        iA = np.where(f["phase"] == a_names[-1])[0][-1]
        iB = np.where(f["phase"] == b_names[0])[0][0]
        WA, WB = f["density"][iA] / 2.0, f["density"][iB]  # A's own layer: half the bilayer's density
        gp, ge = WB - WA, f["H"][iB] - f["H"][iA]
        # the other front, at s2 = A's free end (s = 0), where B runs into C: equal on a flip-symmetric loop; on an
        # asymmetric one the front with the larger jump opens first (the Hamiltonian's jump is the same at both)
        i0, i2 = np.where(f["phase"] == a_names[0])[0][0], np.where(f["phase"] == b_names[-1])[0][-1]
        gp = max(gp, f["density"][i2] - f["density"][i0] / 2.0)
    return sad.RibbonSolution(
        model="wunderlich", width=float(width), delta=float(delta), half_twists=int(half_twists), s1=s1, s2=s2,
        gamma_paper=float(gp), gamma_energy=float(ge), energy=float(energy), twist=float(twist), writhe=float(wr),
        link=float(twist + wr), min_k=float(np.min(np.abs(k))),
        max_t_over_k=float(np.max(np.abs(f["eta"]))), switches=switches, switch_on_mesh_point=True,
        residual=float(np.max(ode)), violation=float(viol), mesh=tr.mesh, tolerance=tol, status=status, w=w.copy(),
        max_abs_v=float(np.max(np.abs(f["v"]))), inflection_in=inflection_region(tr.problem))


def _solve_at(tr: Transcription, w0: np.ndarray, delta: float, width: float, tol: Tolerance,
              ipopt: bool = False) -> np.ndarray:
    # Newton only by default: IPOPT's solver of this problem is a 3.8 GB CasADi function that took 15 GB of
    # memory to load (docs/ribbon.md); a start Newton cannot finish is reported, not handed to it
    return solve(tr, (delta, width), w0, tolerance=tol, ipopt=ipopt).w


def solve_wunderlich(delta: float, half_twists: int, width: float, mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None, writhe_points: int | None = None) -> "sad.RibbonSolution":
    """The Wunderlich ribbon's loop at overlap ``delta`` and width ``w/L = width > 0`` (see the module docstring).

    Raises
    ------
    RibbonSolveError
        If a step of the path fails (its status says which).
    """
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or DEFAULT_TOLERANCE
    if half_twists >= 2:  # no Sadowsky loop to start from: the discrete ribbon's minimiser
        from atl_ocp.solving.ribbon_stable import START_EDGES, start_from_discrete

        tr = transcribe(_declaration(delta, half_twists), mesh)
        try:
            tr, w = start_from_discrete(tr, delta, half_twists, width, tol)  # odd n: the inflection may be in A
        except (ProblemSolveError, RuntimeError) as exc:
            raise sad.RibbonSolveError(delta, half_twists, width, f"from the discrete ribbon: {exc}") from None
        return build_wunderlich_solution(tr, w, delta, half_twists, width, tol,
                                         f"discrete ribbon ({START_EDGES} edges, from the twisted circle), Newton"
                                         + (", inflection in A" if inflection_region(tr.problem) == "A" else ""),
                                         writhe_points)
    try:
        base = sad.solve_sadowsky(delta, half_twists, writhe_points=8)
        tr = transcribe(_declaration(delta, half_twists), mesh)
        w0 = _guess(tr, base, width if half_twists else WIDTH_START)
        if half_twists == 0:
            w = _solve_at(tr, w0, delta, width, tol)
            status = "planar loop embedded, Newton"
        else:
            try:
                w = _solve_at(tr, w0, delta, width, tol) if width <= DIRECT_WIDTH else None
                status = f"Sadowsky loop, eta smoothed over w/L={width:g}, Newton"
            except ProblemSolveError:
                w = None
            if w is None:
                w = _solve_at(tr, _guess(tr, base, WIDTH_START), delta, WIDTH_START, tol)
                w = sad.follow_ribbon(tr, w, (delta, WIDTH_START), "width", width, tol)
                status = f"Sadowsky loop, Newton at w/L={WIDTH_START:g}, continuation in width"
    except (FollowError, ProblemSolveError) as exc:
        raise sad.RibbonSolveError(delta, half_twists, width, str(exc)) from None
    return build_wunderlich_solution(tr, w, delta, half_twists, width, tol, status, writhe_points)


def wunderlich_curve(deltas, half_twists: int, width: float, mesh: Mesh | None = None,
                     tolerance: Tolerance | None = None, writhe_points: int | None = None) -> list:
    """Wunderlich loops at the monotone overlaps ``deltas``, each continued from the last in delta."""
    first = solve_wunderlich(deltas[0], half_twists, width, mesh=mesh, tolerance=tolerance, writhe_points=writhe_points)
    tol = first.tolerance
    tr = transcribe(_declaration(deltas[0], half_twists), first.mesh)
    try:
        ws = sad.follow_ribbon(tr, first.w, (deltas[0], width), "delta", list(deltas[1:]), tol) if len(deltas) > 1 else []
    except FollowError as exc:
        raise sad.RibbonSolveError(deltas[-1], half_twists, width,
                                   f"continuation in delta from {deltas[0]:.6g}: {exc}") from None
    return [first] + [build_wunderlich_solution(tr, w, d, half_twists, width, tol, "continuation in delta",
                                                writhe_points) for d, w in zip(deltas[1:], ws)]


def continued(sol: "sad.RibbonSolution", delta: float | None = None, width: float | None = None,
              writhe_points: int = 8) -> "sad.RibbonSolution":
    """The Wunderlich solution ``sol`` continued to another overlap and/or width (delta first)."""
    tr = sol.transcription()  # either declaration (the inflection on B or in A)
    w, d, wd = sol.w, sol.delta, sol.width
    try:
        if delta is not None and delta != d:
            w, d = sad.follow_ribbon(tr, w, (d, wd), "delta", float(delta), sol.tolerance), float(delta)
        if width is not None and width != wd:
            w, wd = sad.follow_ribbon(tr, w, (d, wd), "width", float(width), sol.tolerance), float(width)
    except FollowError as exc:
        raise sad.RibbonSolveError(d, sol.half_twists, wd, str(exc)) from None
    return build_wunderlich_solution(tr, w, d, sol.half_twists, wd, sol.tolerance, "continuation", writhe_points)


#: Arc length (over L) within which two points of the centreline are neighbours, not a self-approach.
SELF_DISTANCE_GAP = 0.1


def self_distance(sol: "sad.RibbonSolution", points: int = 400) -> float:
    """The smallest distance (over L) between two points of the ring A + B's centreline (``[0, s2]``) more than
    :data:`SELF_DISTANCE_GAP` apart in arc length (``points`` samples, in [50, 4000]).

    Zero (to the sampling) where the centreline crosses itself: the strip passes through itself (the
    models have no contact) and the link, a writhe through a crossing, is not defined. For n >= 2 the
    ribbon's descents reach such states (docs/ribbon.md, "n >= 2 as a ribbon").
    """
    if not 50 <= int(points) <= 4000:
        raise ValueError(f"points must be in [50, 4000], got {points!r}")
    tr = sol.transcription()
    # Sadowsky: A and B, the ring's B, or A, B1, the flat arc Bs and B2
    spans = phase_spans(tr, sol.w, sol.width) if sol.model == "wunderlich" else sad.sadowsky_spans(tr, sol.w)
    ring = sol.s2 if sol.delta > 0.0 else 1.0  # the ring A + B closes at s2 (C lies on A)
    s = ring * (np.arange(int(points)) + 0.5) / int(points)
    r = np.zeros((len(s), 3))
    for name, (start, length) in spans.items():
        inside = (s >= start) & (s < start + length)
        if np.any(inside):
            r[inside] = tr.phases[name].interpolate(sol.w, (s[inside] - start) / length)[0][:, :3]
    d = np.linalg.norm(r[:, None, :] - r[None, :, :], axis=2)
    gap = np.abs(s[:, None] - s[None, :])
    return float(np.min(d[np.minimum(gap, ring - gap) > SELF_DISTANCE_GAP]))
