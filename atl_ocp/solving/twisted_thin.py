"""The twisted (Moebius) loop at zero thickness: :func:`solve_twisted_thin`, :class:`TwistedSolution`, its curves.

Zero thickness here (see :mod:`atl_ocp.problems.twisted`); ``tau > 0`` is
:mod:`atl_ocp.solving.twisted_thick`, and :func:`atl_ocp.solving.twisted.solve_twisted`
chooses between them. Paths to a
solution, each step a Newton solve on the collocation system of the layer
(:meth:`~atl_ocp.ocp.transcription.Transcription.newton`), certified on the
fine grid:

- ``half_twists = 0``: the planar loop (:func:`~atl_ocp.solving.loop.solve.solve_loop`)
  embedded in 3-D, corrected at the requested ``beta`` and ``c``.
- ``half_twists >= 1``: the uniformly twisted circle of the isotropic rod
  (``beta = 1``) at a small overlap, then a homotopy in ``beta`` (in
  ``log beta``), then in the overlap ``delta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.curve import piecewise_curve
from atl_ocp.ocp.solution import Solution
from atl_ocp.ocp.newton import NewtonOptions
from atl_ocp.ocp.engine import ContinuationOptions, FollowError, Leg, along, follow
from atl_ocp.ocp.solve import ProblemSolveError, solve, solved
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import rod
from atl_ocp.physics.panel_writhe import writhe_piecewise_polynomial
from atl_ocp.problems import twisted as decl
from atl_ocp.solving.loop.checks import NamedSolveError
from atl_ocp.solving.loop.solve import Tolerance

__all__ = ["TwistedSolution", "TwistedSolveError", "solve_twisted_thin", "twisted_curve", "build_solution",
           "DEFAULT_MESH", "MAX_HALF_TWISTS", "MAX_TAU", "CURVE_STEPS", "homotopy", "newton_at", "check_twisted_inputs"]

#: Mesh used when none is given.
DEFAULT_MESH = Mesh(16, 5)
#: Largest number of half-twists accepted.
MAX_HALF_TWISTS = 4
#: Largest thickness accepted (tau > 0: :mod:`atl_ocp.solving.twisted_thick`).
MAX_TAU = 0.1
#: Overlap at which the twisted circle starts the homotopy for n >= 1.
_DELTA_START = 0.02
_NEWTON = NewtonOptions(tol=1e-10, max_iter=25, max_growth=10.0)
#: Step control of the twisted loops' curves in delta: steps of at most 0.005 whatever the spacing of the points
#: asked for (a longer Newton jump can land on another equilibrium: with two points 0.44 apart the curve of
#: beta = 100, tau = 0.01 once ended at gamma 331.08 where 200 points give 357.88), Newton with sparse LU, no IPOPT.
CURVE_STEPS = ContinuationOptions(initial_step=0.005, max_step=0.005, min_step=1e-7, corrector="newton-lu",
                                  predictor="lagrange", ipopt_fallback=False, newton=_NEWTON)


class TwistedSolveError(NamedSolveError):
    """The twisted loop was not solved: ``delta``, ``half_twists``, ``beta``, ``c`` (``tau = 0``), the step that
    failed and its status (a :class:`~atl_ocp.solving.loop.checks.NamedSolveError`: exit 1)."""

    def __init__(self, delta: float, half_twists: int, beta: float, c: float, status: str, residual: float) -> None:
        super().__init__("twisted loop", {"delta": float(delta), "half_twists": half_twists, "beta": float(beta),
                                          "c": float(c)}, status, residual)


@dataclass(frozen=True)
class TwistedSolution(Solution):
    """An equilibrium of the twisted loop (zero thickness, or ``tau > 0`` from :mod:`atl_ocp.solving.twisted_thick`).

    Attributes
    ----------
    delta, tau : float
        Overlap and thickness.
    half_twists : int
        Number of half-twists ``n``.
    beta, c : float
        In-plane bending and torsional stiffness relative to K.
    s1, s2 : float
        Free boundaries.
    gamma_paper : float
        The paper's criterion: jump of the inner layer's energy density at s1,
        ``W(u_B(s1)) - W(u_A(s1))`` with ``W = (beta u1^2 + u2^2 + c u3^2)/2``.
    gamma_energy : float
        Energy-consistent criterion, the energy release rate along the peeling
        path ``G L^2/K = e_delta - (e + delta e_delta + tau e_tau)/c``. At zero
        thickness it is B's energy density minus the bilayer's at s1,
        ``W(u_B) - 2 W(u_A)``; with thickness it comes from the adjoint
        sensitivities of the total energy
        (:func:`~atl_ocp.solving.twisted_thick.energy_release`; NaN exactly at a
        fold in delta). Checked by finite differences and, with thickness, by
        an independent energy minimiser in ``tests/test_twisted.py``.
    energy : float
        Total elastic energy of A, B and C (C equals A at zero thickness), in K/L.
    twist, writhe, link : float
        Twist ``(1/2 pi) int u3 ds`` of the ring A + B with the face normal d1,
        writhe of its centreline (Gauss double integral,
        :func:`~atl_ocp.physics.rod.writhe`) and ``link = twist + writhe``
        (``n/2`` for a ribbon closed up to ``n`` half-turns).
    max_out_of_plane : float
        Largest ``|z|`` of the centreline, and for ``n = 0`` also of ``|u1|, |u3|``
        (all zero for a planar loop).
    residual : float
        Largest scaled fine-grid ODE residual (:meth:`~atl_ocp.ocp.transcription.Transcription.certify`).
    violation : float
        ``max |g|`` of the collocation system.
    mesh : Mesh
        Discretisation.
    tolerance : Tolerance
        What the solution was required to satisfy.
    status : str
        Which path produced it.
    w : ndarray
        Decision vector.
    H_C : float
        Hamiltonian of region C (``tau > 0`` only; NaN at zero thickness, where it is not an unknown).
    stationarity : float
        ``max |dH/d(u1, u2, nu)|`` at the mesh points of A (``tau > 0``: the control's
        stationarity, imposed at s = 0 and carried by the controls' ODE; 0 at zero thickness).
    """

    delta: float
    tau: float
    half_twists: int
    beta: float
    c: float
    s1: float
    s2: float
    gamma_paper: float
    gamma_energy: float
    energy: float
    twist: float
    writhe: float
    link: float
    max_out_of_plane: float
    residual: float
    violation: float
    mesh: Mesh
    tolerance: Tolerance
    status: str
    w: np.ndarray = field(repr=False)
    H_C: float = float("nan")
    stationarity: float = 0.0

    def transcription(self) -> Transcription:
        """The twisted problem this solution solves (the ring, the zero-thickness or the thick loop)."""
        if self.tau > 0.0:
            from atl_ocp.problems import twisted_thick

            return transcribe(twisted_thick.thick_declaration(self.half_twists), self.mesh)
        if self.delta == 0.0:
            return transcribe(decl.ring_declaration(self.half_twists), self.mesh)
        return transcribe(decl.twisted_declaration(self.half_twists), self.mesh)

    def parameter_values(self) -> tuple[float, ...]:
        """``(delta, beta, c)``, or ``(delta, tau, beta, c)`` with thickness."""
        if self.tau > 0.0:
            return (self.delta, self.tau, self.beta, self.c)
        return (self.delta, self.beta, self.c)

    def gamma(self, criterion: str = "paper") -> float:
        """Limiting adhesion strength ``G_c L^2 / D`` under ``criterion`` ("paper" or "energy")."""
        if criterion == "paper":
            return self.gamma_paper
        if criterion == "energy":
            if self.gamma_energy != self.gamma_energy:
                raise ValueError(f"the energy criterion has no value at delta = {self.delta:.10g}, tau = {self.tau:.10g}: "
                                 "the family of equilibria has a fold in delta there (no derivative along it)")
            return self.gamma_energy
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")

    def summary(self) -> dict:
        """The scalar results as a JSON-ready dict."""
        return {"delta": self.delta, "tau": self.tau, "half_twists": self.half_twists, "beta": self.beta,
                "c": self.c, "s1": self.s1, "s2": self.s2, "gamma_paper": self.gamma_paper,
                "gamma_energy": self.gamma_energy, "energy": self.energy, "twist": self.twist,
                "writhe": self.writhe, "link": self.link, "residual": self.residual,
                "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
                "status": self.status}


def check_twisted_inputs(delta: float, tau: float, half_twists: int, beta: float, c: float) -> None:
    """Raise ``ValueError`` (one line: what is wrong, what is allowed) on bad input."""
    if not (isinstance(half_twists, (int, np.integer)) and not isinstance(half_twists, bool)
            and 0 <= half_twists <= MAX_HALF_TWISTS):
        raise ValueError(f"half_twists must be an integer in [0, {MAX_HALF_TWISTS}], got {half_twists!r}")
    if not (math.isfinite(delta) and 0.0 <= delta < 0.5):
        raise ValueError(f"delta must be in [0, 1/2), got {delta!r}")
    if not (math.isfinite(tau) and 0.0 <= tau <= MAX_TAU):
        raise ValueError(f"tau must be in [0, {MAX_TAU}], got {tau!r}")
    if tau > 0.0 and delta == 0.0:
        raise ValueError("delta must be positive when tau > 0 (the ring without overlap is solved at tau = 0 only)")
    for name, v in (("beta", beta), ("c", c)):
        if not (math.isfinite(v) and 0.0 < v <= 1e6):
            raise ValueError(f"{name} must be positive and at most 1e6, got {v!r}")


def newton_at(tr: Transcription, w0: np.ndarray, p: tuple, tol: Tolerance) -> tuple[np.ndarray | None, str]:
    """Newton from ``w0`` at ``p``, certified and admissible (:func:`atl_ocp.ocp.solve.solve` without IPOPT)."""
    try:
        return solve(tr, p, w0, tolerance=tol, newton=_NEWTON, ipopt=False).w, "converged"
    except ProblemSolveError as exc:
        return None, exc.status


def leg(parameter: str, a: float, b: float, steps: int, *, log: bool = False, grow: bool = True,
        name: str = "") -> Leg:
    """The leg from ``parameter = a`` to ``b`` of the twisted loops' paths.

    ``steps`` sets the first step (``1/steps`` of the way); ``log`` steps
    geometrically in the parameter (a stiffness ratio over decades), each
    step's fraction of the way 1.5 times the last; ``grow=False`` never lets a step exceed ``1/steps`` of the way
    (a long Newton jump can land on another branch of equilibria). Newton
    with SciPy's sparse LU, no IPOPT, predictors from the points' values
    (at ``beta = 1`` the isotropic rod's Jacobian is nearly singular, and a
    tangent there is not to be trusted).
    """
    span = abs(b - a)
    if log:
        # geometric in the parameter, the fraction of the way growing 1.5-fold from 1/steps (with grow) as a
        # stiffness homotopy over decades takes it; each target reached from the last
        fractions, f, h = [], 0.0, 1.0 / steps
        while f < 1.0 - 1e-12:
            f = min(1.0, f + h)
            fractions.append(f)
            h = h * 1.5 if grow else h
        targets = [float(a * (b / a) ** f) for f in fractions]
        first = largest = span
    elif grow:
        targets, first, largest = [b], span / steps, span
    else:
        targets = [float(v) for v in np.linspace(a, b, steps + 1)[1:]]
        first = largest = span / steps
    targets[-1] = b
    opts = ContinuationOptions(initial_step=first, max_step=largest, min_step=min(first, 1e-4 * span / steps),
                               grow=1.5, corrector="newton-lu", predictor="secant", ipopt_fallback=False,
                               log_predictor=log, newton=_NEWTON)
    return Leg(parameter, tuple(targets), opts, name)


def homotopy(tr: Transcription, w: np.ndarray, p0: tuple, p1: tuple, tol: Tolerance, steps: int,
             log: bool = False, grow: bool = True) -> tuple[np.ndarray | None, str]:
    """Continue the solution ``w`` at ``p0`` to ``p1`` (one parameter moves) along one :func:`leg`.

    Returns ``(w, "converged")`` or ``(None, why)``.
    """
    moving = [i for i, (a, b) in enumerate(zip(p0, p1)) if a != b]
    if not moving:
        return w, "converged"
    if len(moving) > 1:
        raise ValueError("one parameter at a time")
    k = moving[0]
    try:
        s = along(tr, solved(tr, w, p0, tol), [leg(tr.problem.parameters[k], float(p0[k]), float(p1[k]), steps,
                                                   log=log, grow=grow)], tolerance=tol)
    except ProblemSolveError as exc:
        return None, f"the start is not a solution: {exc.status}"
    except FollowError as exc:
        return None, exc.status
    return s.w, "converged"


def _planar_start(tr: Transcription, delta: float, beta: float, c: float, tol: Tolerance):
    from atl_ocp.problems.loop import loop_problem
    from atl_ocp.solving.loop.solve import solve_loop

    if delta <= 0.0:
        return None, "the planar loop needs delta > 0"
    planar = solve_loop(delta, 0.0, mesh=tr.mesh)
    w0 = decl.planar_guess(tr, planar, loop_problem(tr.mesh))
    return newton_at(tr, w0, (delta, beta, c), tol)


def solve_twisted_thin(delta: float, tau: float = 0.0, half_twists: int = 1, beta: float = 100.0, c: float = 1.0,
                       mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                       writhe_points: int = 1200) -> TwistedSolution:
    """The twisted loop at zero thickness (:func:`atl_ocp.solving.twisted.solve_twisted` with ``tau = 0``).

    The parameters, return value and errors are :func:`~atl_ocp.solving.twisted.solve_twisted`'s;
    ``tau`` must be 0 (``ValueError`` otherwise).
    """
    delta, tau, beta, c = float(delta), float(tau), float(beta), float(c)
    check_twisted_inputs(delta, tau, half_twists, beta, c)
    if tau > 0.0:
        raise ValueError(f"tau must be 0 here (solve_twisted takes tau > 0 to the thick loop), got {tau!r}")
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    tr = transcribe(decl.twisted_declaration(int(half_twists)), mesh)

    def fail(status: str, w=None) -> TwistedSolveError:
        r = float("nan") if w is None else float(np.max(tr.certify(w, delta, beta, c)[0]))
        return TwistedSolveError(delta, half_twists, beta, c, status, r)

    if delta == 0.0:
        tr = transcribe(decl.ring_declaration(int(half_twists)), mesh)
        # At beta = 1 the ring's system is singular (rotating the ring about its tangent at s = 0 with a
        # uniform counter-rotation of the material frame costs nothing): start just off it.
        b0 = 1.0 if beta == 1.0 else (1.05 if beta > 1.0 else 0.95)
        w, why = newton_at(tr, tr.guess(0.0, 1.0, c), (0.0, b0, c), tol)
        if w is not None and beta != b0:
            w, why = homotopy(tr, w, (0.0, b0, c), (0.0, beta, c), tol, steps=max(2, int(abs(math.log(beta)) * 2)),
                               log=True)
        if w is None:
            raise fail(f"ring without overlap: {why}")
        status = "twisted circle, homotopy in beta, Newton"
    elif half_twists == 0:
        w, why = _planar_start(tr, delta, beta, c, tol)
        status = "planar loop embedded, Newton"
        if w is None:
            raise fail(f"planar start: {why}")
    else:
        d0 = min(delta, _DELTA_START)
        w, why = newton_at(tr, tr.guess(d0, 1.0, c), (d0, 1.0, c), tol)
        if w is None:
            raise fail(f"twisted circle at beta=1, delta={d0:.3g}: {why}")
        # from the isotropic rod at a small overlap: the stiffness ratio over its decades, then the overlap
        legs = [leg("beta", 1.0, beta, max(2, int(abs(math.log(beta)) * 2)), log=True,
                    name=f"homotopy in beta at delta={d0:.3g}")] if beta != 1.0 else []
        if delta != d0:
            legs.append(leg("delta", d0, delta, max(2, int(delta / 0.03)), name="homotopy in delta"))
        try:
            w = along(tr, solved(tr, w, (d0, 1.0, c), tol), legs, tolerance=tol).w
        except FollowError as exc:
            raise fail(exc.status) from None
        status = "twisted circle, homotopy in beta then delta, Newton"
    return build_solution(tr, w, delta, half_twists, beta, c, tol, status, writhe_points)


def _centreline(tr: Transcription, w: np.ndarray, s1: float, s2: float):
    """``(curve, edges)`` of the panel writhe (:mod:`atl_ocp.physics.panel_writhe`): the centreline of A then B by arc length,
    each collocation interval a panel (:func:`atl_ocp.ocp.curve.piecewise_curve`)."""
    pieces = ([(tr.phases["A"], 0.0, s1)] if s1 > 0 else []) + [(tr.phases["B"], s1, s2 - s1)]
    return piecewise_curve(pieces, w)


def build_solution(tr: Transcription, w: np.ndarray, delta: float, half_twists: int, beta: float, c: float,
                   tol: Tolerance, status: str, writhe_points: int = 1200) -> TwistedSolution:
    """Derived quantities of a certified decision vector ``w`` (see :class:`TwistedSolution`)."""
    ode, viol = tr.certify(w, delta, beta, c)
    ring = "s1" not in tr.scalar
    s1, s2 = (0.0, 1.0) if ring else (float(w[tr.scalar["s1"]]), float(w[tr.scalar["s2"]]))
    lengths = {"A": s1, "B": s2 - s1}
    energy = twist = 0.0
    out = 0.0
    for name in tr.phases:
        ph, k = tr.phases[name], decl.STIFFNESS_FACTOR[name]
        energy += lengths[name] * ph.quadrature(
            w, lambda z, name=name, k=k: rod.energy_density(decl.phase_curvature(z, name, beta, c).T, beta, c, k))
        twist += lengths[name] * ph.quadrature(w, lambda z, name=name: decl.phase_curvature(z, name, beta, c)[:, 2])
        vals = ph.values(w)
        u = decl.phase_curvature(vals, name, beta, c)
        out = max(out, float(np.max(np.abs(vals[:, 2]))))
        if half_twists == 0:
            out = max(out, float(np.max(np.abs(u[:, 0]))), float(np.max(np.abs(u[:, 2]))))
    twist /= 2 * math.pi

    # the Gauss integral of the collocation curve itself, by panel quadrature (rod.writhe_gauss's rule, from
    # the polynomials' samples, as the ribbon's): the midpoint sum of a polygon at writhe_points vertices
    # converged at order 1.84 and left |link - 1/2| ~ 3e-7
    curve, edges = _centreline(tr, w, s1, s2)
    wr = writhe_piecewise_polynomial(curve, edges, tr.mesh.degree)
    if ring:
        WA = WB = float("nan")  # no overlap, no front
    else:
        zA = tr.phases["A"].values(w)[-1]
        zB = tr.phases["B"].values(w)[0]
        uA = decl.phase_curvature(zA[None, :], "A", beta, c)[0]
        uB = decl.phase_curvature(zB[None, :], "B", beta, c)[0]
        WA, WB = rod.energy_density(uA, beta, c), rod.energy_density(uB, beta, c)
    return TwistedSolution(delta=delta, tau=0.0, half_twists=int(half_twists), beta=beta, c=c, s1=s1, s2=s2,
                           gamma_paper=float(WB - WA), gamma_energy=float(WB - 2 * WA), energy=float(energy),
                           twist=float(twist), writhe=float(wr), link=float(twist + wr), max_out_of_plane=out,
                           residual=float(np.max(ode)), violation=float(viol), mesh=tr.mesh, tolerance=tol,
                           status=status, w=w.copy())


def twisted_curve(deltas, half_twists: int = 1, beta: float = 100.0, c: float = 1.0, mesh: Mesh | None = None,
                  tolerance: Tolerance | None = None, writhe_points: int = 1200) -> list[TwistedSolution]:
    """Equilibria at increasing or decreasing overlaps ``deltas``, each continued from the last (Newton).

    The first point is :func:`solve_twisted`; each next one is a Newton
    continuation in ``delta`` from the previous solution (secant
    predictor, step halving), every point certified. The path is a
    homotopy in delta, so it cannot pass a fold in delta; it stops there
    with :class:`TwistedSolveError`.

    Parameters
    ----------
    deltas : sequence of float
        Overlaps, monotone, in [0, 1/2) (all positive after the first).
    half_twists, beta, c, mesh, tolerance, writhe_points
        As in :func:`solve_twisted`.

    Returns
    -------
    list of TwistedSolution
    """
    deltas = [float(d) for d in deltas]
    if not deltas or any((b - a) * (deltas[1] - deltas[0]) <= 0 for a, b in zip(deltas, deltas[1:])):
        raise ValueError("deltas must be a non-empty strictly monotone sequence")
    first = solve_twisted_thin(deltas[0], 0.0, half_twists, beta, c, mesh=mesh, tolerance=tolerance,
                          writhe_points=writhe_points)
    out = [first]
    tol = first.tolerance
    for d in deltas[1:]:
        check_twisted_inputs(d, 0.0, half_twists, beta, c)
    if deltas[0] == 0.0 and len(deltas) > 1:  # the ring has its own declaration: the curve starts after it
        return out + twisted_curve(deltas[1:], half_twists, beta, c, mesh=first.mesh, tolerance=tol,
                                   writhe_points=writhe_points)
    if len(deltas) == 1:
        return out
    tr = transcribe(decl.twisted_declaration(int(half_twists)), first.mesh)
    try:
        br = follow(tr, solved(tr, first.w, (deltas[0], beta, c), tol), "delta", to=deltas[1:], options=CURVE_STEPS,
                    tolerance=tol)
    except FollowError as exc:
        err = TwistedSolveError(exc.target, half_twists, beta, c,
                                f"continuation from delta={exc.branch.values[-1]:.6g}: {exc.status}", float("nan"))
        err.solutions = out + [build_solution(tr, w, float(p[0]), half_twists, beta, c, tol,  # the points before
                                              "continuation in delta, Newton", writhe_points)
                               for w, p in zip(exc.branch.w[1:], exc.branch.p[1:])]
        raise err from None
    for w, p in zip(br.w[1:], br.p[1:]):
        out.append(build_solution(tr, w, float(p[0]), half_twists, beta, c, tol, "continuation in delta, Newton",
                                  writhe_points))
    return out
