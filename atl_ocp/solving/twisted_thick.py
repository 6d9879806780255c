"""Solving the twisted loop with thickness ``tau > 0`` (:mod:`atl_ocp.problems.twisted_thick`).

Paths, each step a Newton solve of the layer certified on the fine grid:

- ``half_twists = 0``: the planar loop with thickness
  (:func:`~atl_ocp.solving.loop.solve.solve_loop` at the same ``delta, tau``)
  embedded in 3-D and corrected at the requested ``beta`` and ``c``;
- ``half_twists >= 1``: the zero-thickness twisted loop
  (:func:`~atl_ocp.solving.twisted.solve_twisted`) as the start at a small
  thickness, then a homotopy in ``tau``.

Topology with thickness: B ends at C's start ``r_A(0) - tau d1_A(0)``, not at
``r_A(0)``, so the closed curve used for the link is the ring A + B's centreline
moved towards C's start: ``r(s) - tau f(s/s2) v(s)`` on ``[0, s2]`` with the
smoothstep fade ``f(x) = 1 - 3 x^2 + 2 x^3`` (1 at s = 0, 0 at s2, flat at both)
and the direction ``v(s) = d1(0) + g(s) (d1(s) - d1(0))``, ``g`` a smoothstep from
1 at s = 0 to 0 at ``s1/2``. So the curve closes on C's start, its tangent at
s = 0 is C's (``d1'`` enters through ``g = 1, g' = 0``) and at s2 B's, which is
C's too, and it has no corner at s1, where A's and B's curvatures differ
(``v`` is constant there); spreading the offset over the ring keeps it gentle at
small overlap. Its framing is d1 projected normal to the edges. Twist and writhe of that polygon
(:func:`ribbon_twist`, :func:`~atl_ocp.physics.rod.writhe_polygon`), each
Richardson-extrapolated from ``N`` and ``2 N`` vertices.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import rod
from atl_ocp.problems import twisted as thin
from atl_ocp.problems import twisted_thick as decl
from atl_ocp.solving.loop.solve import Tolerance
from atl_ocp.solving.twisted import (DEFAULT_MESH, MAX_TAU, TwistedSolution, TwistedSolveError, _continue, _newton,
                                     check_twisted_inputs)

__all__ = ["solve_twisted_thick", "build_thick_solution", "ribbon_twist", "MAX_TAU", "thick_curve", "energy_release",
           "peeling_ratio"]

#: Thickness at which the homotopy from the zero-thickness loop starts.
_TAU_START = 0.002
#: Fine-grid residual allowed on the homotopy's way (not for the loop returned).
_PATH_RESIDUAL = 1e-2


def ribbon_twist(points: np.ndarray, normals: np.ndarray, closing_sign: float) -> float:
    """Twist of a closed polygon framed by ``normals`` at its vertices (projected normal to the edges), in turns.

    Each vertex's normal is projected normal to the edge leaving it; the
    signed angle between consecutive edge normals, after parallel transport
    of the first onto the second edge's tangent, is summed; the last edge is
    compared with ``closing_sign`` times the first (a ribbon closed up to
    half-turns).
    """
    E = np.roll(points, -1, axis=0) - points
    t = E / np.linalg.norm(E, axis=1)[:, None]
    v = normals - np.sum(normals * t, axis=1)[:, None] * t
    v /= np.linalg.norm(v, axis=1)[:, None]
    t1, v1 = np.roll(t, -1, axis=0), np.roll(v, -1, axis=0)
    v1[-1] *= closing_sign
    # parallel transport of v from t to t1: rotation about t x t1
    k = np.cross(t, t1)
    cos = np.sum(t * t1, axis=1)
    vt = v * cos[:, None] + np.cross(k, v) + k * (np.sum(k * v, axis=1) / (1.0 + cos))[:, None]
    ang = np.arctan2(np.sum(np.cross(vt, v1) * t1, axis=1), np.sum(vt * v1, axis=1))
    return float(np.sum(ang)) / (2.0 * math.pi)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _polygon(tr: Transcription, w: np.ndarray, tau: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The closed curve of the link and its framing (see the module docstring), ``n`` vertices."""
    s1, s2 = float(w[tr.scalar["s1"]]), float(w[tr.scalar["s2"]])
    # vertices by arc length, but at least half of them on B: at large overlap B is short and sharply bent
    # (delta = 0.459, tau = 0.03, beta = 1000: |link - 1/2| 1.1e-6 by arc length, 1.2e-7 so, at 1200 vertices)
    nA = min(max(4, int(round(n * s1 / s2))), n - n // 2)
    xa, xb = np.arange(nA) / nA, np.arange(n - nA) / (n - nA)
    zA = tr.phases["A"].interpolate(w, xa)[0]
    zB = tr.phases["B"].interpolate(w, xb)[0]
    d1 = np.array([rod.rotation(q)[0] for q in np.concatenate([zA[:, 3:7], zB[:, 3:7]])])
    s = np.concatenate([s1 * xa, s1 + (s2 - s1) * xb])
    fade = 1.0 - _smoothstep(s / s2)  # 1 at s = 0, 0 at s2, flat at both
    turn = np.where(s < 0.5 * s1, 1.0 - _smoothstep(2.0 * s / s1), 0.0)  # 1 at s = 0, 0 from s1/2 on, flat
    offset = d1[0] + turn[:, None] * (d1 - d1[0])
    pts = np.concatenate([zA[:, :3], zB[:, :3]]) - tau * fade[:, None] * offset
    return pts, d1


def _topology(tr: Transcription, w: np.ndarray, tau: float, half_twists: int, n: int) -> tuple[float, float]:
    sign = (-1.0) ** half_twists
    tw, wr = [], []
    for m in (n, 2 * n):
        pts, nrm = _polygon(tr, w, tau, m)
        tw.append(ribbon_twist(pts, nrm, sign))
        wr.append(rod.writhe_polygon(pts))
    return (4 * tw[1] - tw[0]) / 3.0, (4 * wr[1] - wr[0]) / 3.0


def _energy_integrands() -> dict:
    F = decl.thick_functions()
    return {"A": lambda z, q, p: F["L"](ca.vertcat(*z), q.H_C, p.tau, p.beta, p.c),
            "B": lambda z, q, p: rod.energy_density(rod.curvature(z[10:13], p.beta, p.c), p.beta, p.c)}


def peeling_ratio(u_A_s1: np.ndarray, tau: float) -> float:
    """Interface length lost per length of C peeled at the front: ``(ds_I/ds_A) / (ds_C/ds_A)`` at s1.

    With A's curvature-twist ``u = (u1, u2, u3)`` at s1, ``ds_I/ds_A =
    |(1 + tau u2/2, tau u3/2)|`` (the mid-interface) and ``ds_C/ds_A = sigma =
    |(1 + tau u2, tau u3)|``; at ``u3 = 0`` this is the planar loop's
    ``(1 + tau u/2)/(1 + tau u)``.

    Parameters
    ----------
    u_A_s1 : ndarray
        ``(u1, u2, u3)`` of A at s1.
    tau : float
        Thickness.

    Returns
    -------
    float
        The peeling ratio.
    """
    u2, u3 = float(u_A_s1[1]), float(u_A_s1[2])
    return math.hypot(1.0 + 0.5 * tau * u2, 0.5 * tau * u3) / math.hypot(1.0 + tau * u2, tau * u3)


def energy_release(tr: Transcription, w: np.ndarray, p: tuple, u_A_s1: np.ndarray) -> float:
    """The energy criterion ``gamma_energy = e_delta - (e + delta e_delta + tau e_tau) / c`` with thickness.

    ``e(delta, tau)`` is the total energy of A, B and C (units K/L) along the
    family of equilibria at fixed ``beta, c`` and half-twists, its derivatives
    by the adjoint of the collocation system
    (:func:`~atl_ocp.ocp.sensitivity.integral_sensitivity`), and ``c`` the
    :func:`peeling_ratio`: peeling a length dx of C's tip shortens L by dx and
    the interface overlap by ``c dx``, so ``G = dE/dDelta + (dE/dL)/c`` with
    ``E = (K/L) e(Delta/L, t/L)``, as for the planar loop
    (:mod:`atl_ocp.analysis.energy_release`; at ``half_twists = 0`` the two agree).

    Parameters
    ----------
    tr : Transcription
        The thick declaration's transcription.
    w : ndarray
        A certified solution.
    p : tuple
        ``(delta, tau, beta, c)``.
    u_A_s1 : ndarray
        A's curvature-twist at s1.

    Returns
    -------
    float
        ``G_c L^2 / K`` under the energy criterion.

    Raises
    ------
    ValueError
        At a fold in delta (singular Jacobian).
    """
    from atl_ocp.ocp.sensitivity import integral_function, integral_sensitivity

    delta, tau = float(p[0]), float(p[1])
    e = integral_sensitivity(tr, integral_function(tr, "energy", _energy_integrands()), w, p)
    e_delta, e_tau = e.total["delta"], e.total["tau"]
    return e_delta - (e.value + delta * e_delta + tau * e_tau) / peeling_ratio(u_A_s1, tau)


def build_thick_solution(tr: Transcription, w: np.ndarray, delta: float, tau: float, half_twists: int,
                         beta: float, c: float, tol: Tolerance, status: str,
                         writhe_points: int = 1200) -> TwistedSolution:
    """Derived quantities of a certified decision vector of the thick declaration (see :class:`TwistedSolution`)."""
    p = (delta, tau, beta, c)
    ode, viol = tr.certify(w, *p)
    F = decl.thick_functions()
    s1, s2, H_C = (float(w[tr.scalar[s]]) for s in ("s1", "s2", "H_C"))
    A, B = tr.phases["A"], tr.phases["B"]
    fA = lambda z, name: np.asarray(F[name].map(z.shape[0])(z.T, H_C, tau, beta, c))  # noqa: E731
    energy = s1 * A.quadrature(w, lambda z: fA(z, "L").ravel())
    energy += (s2 - s1) * B.quadrature(w, lambda z: rod.energy_density(rod.curvature(z[:, 10:13].T, beta, c),
                                                                         beta, c))
    vals_A, vals_B = A.values(w), B.values(w)
    out = float(max(np.max(np.abs(vals_A[:, 2])), np.max(np.abs(vals_B[:, 2]))))
    if half_twists == 0:
        uA = fA(vals_A, "u")
        out = max(out, float(np.max(np.abs(uA[[0, 2], :]))), float(np.max(np.abs(vals_B[:, [10, 12]]))))
    stationarity = float(np.max(np.abs(fA(vals_A, "Hc"))))
    twist, wr = _topology(tr, w, tau, half_twists, writhe_points)
    uA1 = np.asarray(F["u"](vals_A[-1], H_C, tau, beta, c)).ravel()
    uB1 = np.asarray(rod.curvature(vals_B[0, 10:13], beta, c))
    WA, WB = rod.energy_density(uA1, beta, c), rod.energy_density(uB1, beta, c)
    try:
        release = energy_release(tr, w, p, uA1)
    except ValueError:  # at a fold in delta: no derivative along the family
        release = float("nan")
    return TwistedSolution(delta=delta, tau=tau, half_twists=int(half_twists), beta=beta, c=c, s1=s1, s2=s2,
                           gamma_paper=float(WB - WA), gamma_energy=float(release), energy=float(energy),
                           twist=float(twist), writhe=float(wr), link=float(twist + wr), max_out_of_plane=out,
                           residual=float(np.max(ode)), violation=float(viol), mesh=tr.mesh, tolerance=tol,
                           status=status, w=w.copy(), H_C=H_C, stationarity=stationarity)


def solve_twisted_thick(delta: float, tau: float, half_twists: int = 1, beta: float = 100.0, c: float = 1.0,
                        mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                        writhe_points: int = 1200) -> TwistedSolution:
    """Solve the twisted loop with thickness ``tau > 0`` (see :mod:`atl_ocp.problems.twisted_thick`).

    Parameters
    ----------
    delta : float
        Overlap in (0, 1/2), measured along the mid-interface.
    tau : float
        Thickness in (0, :data:`MAX_TAU`].
    half_twists, beta, c, mesh, tolerance, writhe_points
        As in :func:`~atl_ocp.solving.twisted.solve_twisted`.

    Returns
    -------
    TwistedSolution
        ``gamma_energy`` from :func:`energy_release` (NaN exactly at a fold in delta).

    Raises
    ------
    ValueError
        On bad input.
    TwistedSolveError
        If a step of the path fails (the status says which).
    """
    delta, tau, beta, c = float(delta), float(tau), float(beta), float(c)
    check_twisted_inputs(delta, tau, half_twists, beta, c)
    if not tau > 0.0:
        raise ValueError(f"tau must be positive here (tau = 0: solve_twisted), got {tau!r}")
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    tr = transcribe(decl.thick_declaration(int(half_twists)), mesh)

    def fail(status: str) -> TwistedSolveError:
        err = TwistedSolveError(delta, half_twists, beta, c, f"tau={tau:.10g}: {status}", float("nan"))
        err.tau = tau
        return err

    if half_twists == 0:
        from atl_ocp.problems.loop import loop_problem
        from atl_ocp.solving.loop.solve import solve_loop

        planar = solve_loop(delta, tau, mesh=mesh)
        w, why = _newton(tr, decl.planar_thick_guess(tr, planar, loop_problem(mesh)), (delta, tau, beta, c), tol)
        if w is None:
            raise fail(f"planar start: {why}")
        status = "planar loop with thickness embedded, Newton"
    else:
        from atl_ocp.solving.twisted import solve_twisted

        sol0 = solve_twisted(delta, 0.0, half_twists, beta, c, mesh=mesh, tolerance=tol, writhe_points=8)
        thin_tr = transcribe(thin.twisted_declaration(int(half_twists)), mesh)
        w0 = decl.thin_to_thick_guess(tr, thin_tr, sol0.w, beta, c)
        # A homotopy in tau from a thin loop, each step at most 5 % in tau: a direct Newton jump from the
        # zero-thickness loop to tau can land on another branch (measured: delta = 0.02, tau = 0.03,
        # beta = 10 gave gamma_paper 16.93 at energy 37.636, the homotopy 24.01 at 37.475).
        # The path's points are solutions of the collocation system (max |g| as tight as ever); the fine-grid
        # check is loosened on the way only, where A's tilt has a boundary layer of width ~ tau sqrt(beta/c)
        # that the mesh does not resolve at the thinnest tau, and the loop returned is certified in full.
        path_tol = dataclasses.replace(tol, residual=max(tol.residual, _PATH_RESIDUAL))
        t0 = min(tau, _TAU_START)
        w, why = _newton(tr, w0, (delta, t0, beta, c), path_tol)
        if w is not None and t0 < tau:
            w, why = _continue(tr, w, (delta, t0, beta, c), (delta, tau, beta, c), path_tol,
                               steps=max(2, math.ceil(math.log(tau / t0) / math.log(1.05))), log=True, grow=False)
        if w is not None:
            w, why = _newton(tr, w, (delta, tau, beta, c), tol)
        if w is None:
            raise fail(f"start from the zero-thickness loop: {why}")
        status = "zero-thickness twisted loop as the start, Newton homotopy in tau"
    return build_thick_solution(tr, w, delta, tau, half_twists, beta, c, tol, status, writhe_points)


def thick_curve(deltas, tau: float, half_twists: int = 1, beta: float = 100.0, c: float = 1.0,
                mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                writhe_points: int = 1200) -> list[TwistedSolution]:
    """Equilibria with thickness at monotone overlaps ``deltas``, each continued from the last (Newton in delta).

    The ``tau > 0`` counterpart of :func:`~atl_ocp.solving.twisted.twisted_curve` (used by
    ``atl curve``): a homotopy in delta, so it stops with :class:`TwistedSolveError` at a fold;
    :func:`explore_thick` passes folds.
    """
    deltas = [float(d) for d in deltas]
    first = solve_twisted_thick(deltas[0], tau, half_twists, beta, c, mesh=mesh, tolerance=tolerance,
                                writhe_points=writhe_points)
    out, tol = [first], first.tolerance
    tr = transcribe(decl.thick_declaration(int(half_twists)), first.mesh)
    w = first.w
    for d_prev, d in zip(deltas, deltas[1:]):
        check_twisted_inputs(d, tau, half_twists, beta, c)
        w_new, why = _continue(tr, w, (d_prev, tau, beta, c), (d, tau, beta, c), tol, steps=1)
        if w_new is None:
            err = TwistedSolveError(d, half_twists, beta, c,
                                    f"tau={tau:.10g}: continuation from delta={d_prev:.6g}: {why}", float("nan"))
            err.tau = tau
            raise err
        w = w_new
        out.append(build_thick_solution(tr, w, d, tau, half_twists, beta, c, tol, "continuation in delta, Newton",
                                        writhe_points))
    return out


def explore_thick(delta0: float, tau: float, half_twists: int = 1, beta: float = 100.0, c: float = 1.0,
                  upper: float = 0.46, mesh: Mesh | None = None, tolerance: Tolerance | None = None,
                  writhe_points: int = 400, step: float = 0.05):
    """Pseudo-arclength continuation in delta (:func:`atl_ocp.ocp.continuation.explore`) from ``delta0`` to ``upper``.

    Passes and reports folds in delta (the first fold ends it), or says where
    the family ends. Returns ``(solutions along the path, Explored)``.
    """
    from atl_ocp.ocp.continuation import ContinuationOptions, explore

    first = solve_twisted_thick(delta0, tau, half_twists, beta, c, mesh=mesh, tolerance=tolerance,
                                writhe_points=writhe_points)
    tr = transcribe(decl.thick_declaration(int(half_twists)), first.mesh)
    tol = first.tolerance
    path: list = []
    opts = ContinuationOptions(arclength_step=step, arclength_max_step=step)
    found = explore(tr, tr.newton(), first.w, (delta0, tau, beta, c), 0, opts, tol, upper=upper, path=path)
    sols = [first] + [build_thick_solution(tr, X[:tr.n], float(X[tr.n]), tau, half_twists, beta, c, tol,
                                           "pseudo-arclength in delta", writhe_points) for X in path]
    return sols, found
