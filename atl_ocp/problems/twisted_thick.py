"""The twisted loop with thickness ``tau > 0``: the optimality system derived symbolically (Pontryagin).

Region C's centreline is ``r_C = r_A - tau d1_A``; with ``d1' = -u2 d3 + u3 d2``
its tangent is ``r_C' = (1 + tau u2) d3 - tau u3 d2``: tilted in the face plane
by ``phi`` with ``tan phi = tau u3 / (1 + tau u2)``, and ``ds_C/ds_A = sigma =
|r_C'|``. C's frame is ``R_C = R_A E1(phi) E3(n pi)`` (E1, E3 rotations about
the body axes e1, e3), so C's angular velocity per unit ``s_A`` in its own
body frame is ``E^T (u + phi' e1)`` and its curvature per unit ``s_C`` that
divided by ``sigma``: C's energy involves ``phi'``, a derivative of A's
curvatures.

Optimal-control form used here (one regular choice among several; the
literal "all of u as states, u' as controls" makes the Hamiltonian depend on
u' only through ``phi'``, a singular control problem):

- states of A: ``r, q``, the scaled tilt ``chi = u3 / (1 + tau u2)`` (so
  ``tan phi = tau chi``), ``s_C``, ``s_I``; controls ``u1, u2`` and
  ``nu = chi'``; A's twist is ``u3 = (1 + tau u2) chi``;
- Lagrange term per unit ``s_A``: ``W(u) + W(b) / sigma`` with
  ``b = E1(phi)^T (u1 + phi', u2, u3)``, ``sigma = (1 + tau u2) sqrt(1 + tau^2 chi^2)``,
  ``W(x) = (beta x1^2 + x2^2 + c x3^2) / 2``;
- Hamiltonian ``H = n . d3 + M . u + p_chi nu - H_C sigma - L``: the costate
  of r is the force n, that of the rotation the body moment M (Kirchhoff's
  ``M' = -u x M - e3 x R^T n``), that of ``s_C`` is ``-H_C`` (the constant
  Hamiltonian of C, as in the paper's equivalent rod: at n = 0
  ``M2 = dL/du2 + H_C tau`` is the paper's ``mbar``), that of ``s_I`` zero
  (s_I only selects s1 through ``s_I(s1) = delta``, as in the paper's BVP);
- ``dH/d(u1, u2, nu) = 0`` is imposed at ``s_A = 0`` and carried along by the
  controls' own ODE, ``ctrl' = -H_cc^{-1} H_cy y'`` (the derivative of the
  stationarity condition; ``H_cc`` and ``H_cy`` by ``ca.jacobian``).

Boundary conditions (36 for 36 unknowns: A 20 states, B 13, s1, s2, H_C):
``r_A(0) = 0``, ``q_A(0) = Q_START``, ``s_C(0) = s2``, ``s_I(0) = 0``,
``dH/dctrl(0) = 0``; r, q, n, M continuous at s1 (M of the bilayer equals B's),
``p_chi(s1) = 0`` (chi free there), ``s_C(s1) = 1``, ``s_I(s1) = delta``;
``r_B(s2) = r_A(0) - tau d1_A(0)``, ``R_B(s2) = R_A(0) E1(phi(0)) E3(n pi)``;
``p_chi(0) = (dphi/dchi)(0) m_B(s2) . d1_A(0)`` (transversality: turning C's
start by ``dphi`` about ``d1_A`` turns B's end with it and costs
``m_B . d1_A dphi``); ``H_C = n . d3_B + M_B . u_B - W(u_B)`` at s2 (the
paper's Hamiltonian continuity at s2).

Parameters ``p = (delta, tau, beta, c)``, unknown scalars ``s1, s2, H_C``.
"""

from __future__ import annotations

import math
from functools import lru_cache

import casadi as ca
import numpy as np

from atl_ocp.ocp.declaration import FreeBoundaryProblem, Phase
from atl_ocp.ocp.transcription import Transcription
from atl_ocp.physics import rod

__all__ = ["STATES_A", "thick_declaration", "thick_functions", "planar_thick_guess", "thin_to_thick_guess"]

#: States of region A (the bilayer on A's centreline): rod states, tilt and its costate, arc lengths, controls.
STATES_A: tuple[str, ...] = rod.STATES + ("chi", "p_chi", "s_C", "s_I", "u1", "u2", "nu")
_NY = 17  # states before the controls


def _W(x, beta, c):
    return 0.5 * (beta * x[0] ** 2 + x[1] ** 2 + c * x[2] ** 2)


@lru_cache(maxsize=1)
def thick_functions() -> dict[str, ca.Function]:
    """CasADi functions of the bilayer: ``rhs(z, H_C, tau, beta, c)``, ``Hc`` (``dH/dctrl``), ``u``, ``L``, ``H``.

    ``z`` is the state of :data:`STATES_A`. ``u`` returns A's curvature-twist
    ``(u1, u2, u3)``, ``L`` the energy of A and C per unit ``s_A``, ``WA`` A's
    own density, ``sigma`` and ``phi``.
    """
    z = ca.SX.sym("z", len(STATES_A))
    H_C, tau, beta, c = (ca.SX.sym(s) for s in ("H_C", "tau", "beta", "c"))
    q, n, M = [z[3 + i] for i in range(4)], z[7:10], z[10:13]
    chi, p_chi, u1, u2, nu = z[13], z[14], z[17], z[18], z[19]
    u3 = (1 + tau * u2) * chi
    u = ca.vertcat(u1, u2, u3)
    phi = ca.atan(tau * chi)
    dphi = tau * nu / (1 + (tau * chi) ** 2)
    sigma = (1 + tau * u2) * ca.sqrt(1 + (tau * chi) ** 2)
    a1, a2, a3 = u1 + dphi, u2, u3
    b = ca.vertcat(a1, ca.cos(phi) * a2 + ca.sin(phi) * a3, -ca.sin(phi) * a2 + ca.cos(phi) * a3)
    WA = _W(u, beta, c)
    L = WA + _W(b, beta, c) / sigma
    d1, d2, d3 = (ca.vertcat(*d) for d in rod.rotation(q))
    H = ca.dot(n, d3) + ca.dot(M, u) + p_chi * nu - H_C * sigma - L
    ctrl = z[_NY:]
    y = z[:_NY]
    qdot = rod.quat_mul(q, [0.0, u1, u2, u3])
    Rt_n = ca.vertcat(ca.dot(d1, n), ca.dot(d2, n), ca.dot(d3, n))
    Mdot = -ca.cross(u, M) - ca.cross(ca.DM([0, 0, 1]), Rt_n)
    s_I_rate = ca.sqrt((1 + 0.5 * tau * u2) ** 2 + (0.5 * tau * u3) ** 2)
    ydot = ca.vertcat(d3, 0.5 * ca.vertcat(*qdot), ca.DM.zeros(3), Mdot, nu, -ca.gradient(H, chi), sigma, s_I_rate)
    Hc = ca.gradient(H, ctrl)
    cdot = -ca.solve(ca.jacobian(Hc, ctrl), ca.mtimes(ca.jacobian(Hc, y), ydot))
    args = [z, H_C, tau, beta, c]
    names = ["z", "H_C", "tau", "beta", "c"]
    return {
        "rhs": ca.Function("thick_rhs", args, [ca.vertcat(ydot, cdot)], names, ["dz"]),
        "Hc": ca.Function("thick_Hc", args, [Hc], names, ["Hc"]),
        "H": ca.Function("thick_H", args, [H], names, ["H"]),
        "u": ca.Function("thick_u", args, [u], names, ["u"]),
        "L": ca.Function("thick_L", args, [L], names, ["L"]),
        "WA": ca.Function("thick_WA", args, [WA], names, ["WA"]),
        "phi": ca.Function("thick_phi", args, [phi, sigma], names, ["phi", "sigma"]),
    }


def _rhs_A(z, q, p):
    out = thick_functions()["rhs"](ca.vertcat(*z), q.H_C, p.tau, p.beta, p.c)
    return [out[i, :] for i in range(len(STATES_A))]


def _conditions_for(half_twists: int):
    e3n = rod.axis_angle((0.0, 0.0, 1.0), half_twists * math.pi)
    F = thick_functions()

    def conditions(ends, q, p) -> list:
        a0, a1, b0, b1 = ends.A.start, ends.A.end, ends.B.start, ends.B.end
        za0 = ca.vertcat(*a0)
        out = [(f"{s}_A(0) = 0", getattr(a0, s)) for s in ("x", "y", "z")]
        out += [(f"{s}_A(0) = {v:.6g}", getattr(a0, s) - v) for s, v in zip(("q0", "q1", "q2", "q3"), rod.Q_START)]
        out += [("s_C(0) = s2", a0.s_C - q.s2), ("s_I(0) = 0", a0.s_I)]
        hc = F["Hc"](za0, q.H_C, p.tau, p.beta, p.c)
        out += [(f"dH/d{s}(0) = 0", hc[i]) for i, s in enumerate(("u1", "u2", "nu"))]
        out += [(f"[{s}]_s1 = 0", getattr(a1, s) - getattr(b0, s)) for s in rod.STATES]
        out += [("p_chi(s1) = 0", a1.p_chi), ("s_C(s1) = 1", a1.s_C - 1.0), ("s_I(s1) = delta", a1.s_I - p.delta)]
        qa0 = [getattr(a0, s) for s in ("q0", "q1", "q2", "q3")]
        d1a = rod.rotation(qa0)[0]
        out += [(f"{s}_B(s2) = {s}_A(0) - tau d1_A(0)", getattr(b1, s) - getattr(a0, s) + p.tau * d1a[i])
                for i, s in enumerate(("x", "y", "z"))]
        phi0 = ca.atan(p.tau * a0.chi)
        target = rod.quat_mul(rod.quat_mul(qa0, [ca.cos(phi0 / 2), ca.sin(phi0 / 2), 0.0, 0.0]), e3n)
        qb1 = [getattr(b1, s) for s in ("q0", "q1", "q2", "q3")]
        rel = rod.quat_mul(rod.quat_conj(target), qb1)
        out += [(f"frame_B(s2) = frame_C(start), {i}", rel[i]) for i in (1, 2, 3)]
        dB = rod.rotation(qb1)
        mB = [sum(dB[k][i] * getattr(b1, f"m{k + 1}") for k in range(3)) for i in range(3)]
        dphi_dchi = p.tau / (1 + (p.tau * a0.chi) ** 2)
        out += [("p_chi(0) = phi_chi m_B(s2) . d1_A(0)",
                 a0.p_chi - dphi_dchi * sum(mB[i] * d1a[i] for i in range(3)))]
        uB = rod.curvature([b1.m1, b1.m2, b1.m3], p.beta, p.c)
        dB3 = dB[2]
        HB = sum(b1[7 + i] * dB3[i] for i in range(3)) + sum(
            [b1.m1, b1.m2, b1.m3][i] * uB[i] for i in range(3)) - rod.energy_density(uB, p.beta, p.c)
        out += [("H_C = H_B(s2)", q.H_C - HB)]
        return out

    return conditions


def _admissible(tr: Transcription, w: np.ndarray, p) -> str:
    s1, s2 = w[tr.scalar["s1"]], w[tr.scalar["s2"]]
    if not (0.0 < s1 < s2 < 1.0):
        return f"free boundaries out of order (s1={s1:.6g}, s2={s2:.6g})"
    return ""


@lru_cache(maxsize=8)
def thick_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The declaration of the loop with thickness and ``half_twists`` half-twists (cached).

    Parameters
    ----------
    half_twists : int
        Number ``n`` of half-twists (0: the planar loop with thickness in 3-D).
    """
    return FreeBoundaryProblem(
        name=f"twisted_thick{half_twists}",
        phases=(
            Phase("A", STATES_A, _rhs_A, lambda q, p: q.s1),
            Phase("B", rod.STATES, lambda z, q, p: rod.rhs(z, p.beta, p.c, 1.0), lambda q, p: q.s2 - q.s1),
        ),
        unknowns=("s1", "s2", "H_C"),
        parameters=("delta", "tau", "beta", "c"),
        conditions=_conditions_for(half_twists),
        admissible=_admissible,
    )


def planar_thick_guess(tr: Transcription, planar, planar_tr: Transcription) -> np.ndarray:
    """The planar loop with thickness ``planar`` (a :class:`~atl_ocp.solving.loop.solve.LoopSolution`) embedded in 3-D."""
    from atl_ocp.physics.loop import mbar

    H_C = float(planar.w[planar_tr.scalar["H_C"]])
    w = np.zeros(tr.n)
    for name in ("A", "B"):
        z2, _ = planar_tr.phases[name].interpolate(planar.w, tr.phases[name].xi_points())
        x, y, th, n1, n3, u = (z2[:, i] for i in range(6))
        z = np.zeros((len(x), tr.phases[name].nx))
        z[:, 0], z[:, 1] = x, y
        for i in range(len(x)):
            z[i, 3:7] = rod.quat_mul(list(rod.Q_START), rod.axis_angle((0, 1, 0), th[i]))
        z[:, 7] = n1 * np.cos(th) + n3 * np.sin(th)
        z[:, 8] = -n1 * np.sin(th) + n3 * np.cos(th)
        if name == "A":
            z[:, 11] = mbar(u, planar.tau, H_C)
            z[:, 15], z[:, 16] = z2[:, 6], z2[:, 7]
            z[:, 18] = u
        else:
            z[:, 11] = u
        w[tr.phases[name].block] = z.ravel()
    for s in ("s1", "s2", "H_C"):
        w[tr.scalar[s]] = planar.w[planar_tr.scalar[s]]
    return w


def thin_to_thick_guess(tr: Transcription, thin_tr: Transcription, w_thin: np.ndarray,
                        beta: float, c: float) -> np.ndarray:
    """A zero-thickness twisted solution (:func:`~atl_ocp.problems.twisted.twisted_declaration`) as a start.

    A's curvature is the bilayer's ``M / 2`` in stiffness units, ``chi = u3``,
    ``p_chi = 0``, ``s_C = s2 + s``, ``s_I = s``, ``nu`` the derivative of
    ``u3`` (from the collocation polynomial), ``H_C`` the Hamiltonian of B at s2.
    """
    w = np.zeros(tr.n)
    s1, s2 = float(w_thin[thin_tr.scalar["s1"]]), float(w_thin[thin_tr.scalar["s2"]])
    for name in ("A", "B"):
        xi = tr.phases[name].xi_points()
        zt, dzt = thin_tr.phases[name].interpolate(w_thin, xi)
        z = np.zeros((len(xi), tr.phases[name].nx))
        z[:, :13] = zt
        if name == "A":
            u = np.stack(rod.curvature(zt[:, 10:13].T, beta, c, 2.0), axis=1)
            du3 = dzt[:, 12] / (2.0 * c) / s1  # d/dxi -> d/ds
            z[:, 13] = u[:, 2]
            z[:, 15], z[:, 16] = s2 + s1 * xi, s1 * xi
            z[:, 17], z[:, 18], z[:, 19] = u[:, 0], u[:, 1], du3
        w[tr.phases[name].block] = z.ravel()
    zb = thin_tr.phases["B"].values(w_thin)[-1]
    uB = rod.curvature(zb[10:13], beta, c)
    d3 = rod.rotation(zb[3:7])[2]
    HB = float(np.dot(zb[7:10], d3) + np.dot(zb[10:13], uB) - rod.energy_density(uB, beta, c))
    w[tr.scalar["s1"]], w[tr.scalar["s2"]], w[tr.scalar["H_C"]] = s1, s2, HB
    return w
