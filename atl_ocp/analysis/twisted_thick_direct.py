"""Direct check of the thick twisted loop: minimise the energy itself (no costates, no derived conditions).

The optimality system of :mod:`atl_ocp.problems.twisted_thick` was derived by
hand and by CasADi (Pontryagin's costates, the transversality conditions at
s1, s2 and at C's start). This module does not use any of it: it transcribes
the *optimisation* problem directly and lets IPOPT find the minimiser and its
multipliers. Implicit midpoint rule on ``N`` intervals per region (second
order; the quaternion's norm is kept exactly), controls ``u1, u2, nu``
(``u3 = (1 + tau u2) chi``) per interval in A and ``u`` per interval in B, the
Lagrange term of A and C (the same density ``L``) and B's ``W(u)`` by the
midpoint rule; constraints: the kinematics, ``r_A(0) = 0``, ``q_A(0)`` fixed,
``s_C(0) = s2``, ``s_C(s1) = 1`` (C's length), r and q continuous at s1, the
closure ``r_B(s2) = r_A(0) - tau d1_A(0)`` and ``R_B(s2) = R_A(0) E1(phi(0)) E3(n pi)``.
``s1`` is imposed (the solution's), ``s2`` free. If the derived optimality
system is right, the minimiser's energy, ``s2`` and ``s_I(s1)`` converge to
the collocation solution's at second order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

from atl_ocp.physics import rod
from atl_ocp.problems.twisted_thick import thick_functions

__all__ = ["DirectThick", "minimise_thick_direct"]


@dataclass(frozen=True)
class DirectThick:
    """Result of :func:`minimise_thick_direct`: energy, ``s2``, ``s_I(s1)``, intervals per region, IPOPT status.

    ``min_eigenvalue``: smallest eigenvalue of the reduced Hessian of the
    Lagrangian on the constraints' tangent space (every mode, out of plane
    included, at fixed s1, i.e. fixed bonded material), divided by the mean
    step ``(s1 + s2 - s1) / (2 N)``; NaN unless asked for.
    """

    energy: float
    s2: float
    s_I: float
    intervals: int
    status: str
    min_eigenvalue: float = float("nan")


def minimise_thick_direct(sol, intervals: int = 100, stability: bool = False, s1: float | None = None,
                          tau: float | None = None) -> DirectThick:
    """Minimise the energy of the thick twisted loop at the ``s1`` of ``sol`` (a thick ``TwistedSolution``).

    ``sol`` also gives the starting point (its states interpolated) and the
    parameters ``tau, beta, c, half_twists``. ``s1`` and ``tau``, when given,
    replace the solution's (a nearby loop started from ``sol``: finite
    differences of the energy without the collocation system).
    """
    from atl_ocp.ocp.transcription import transcribe
    from atl_ocp.problems.twisted_thick import thick_declaration

    tau = sol.tau if tau is None else float(tau)
    beta, c, n_tw = sol.beta, sol.c, sol.half_twists
    tr = transcribe(thick_declaration(n_tw), sol.mesh)
    N = intervals
    F = thick_functions()
    x = np.linspace(0.0, 1.0, N + 1)
    xm = 0.5 * (x[1:] + x[:-1])
    zA, zAm = tr.phases["A"].interpolate(sol.w, x)[0], tr.phases["A"].interpolate(sol.w, xm)[0]
    zB, zBm = tr.phases["B"].interpolate(sol.w, x)[0], tr.phases["B"].interpolate(sol.w, xm)[0]

    opti = ca.Opti()
    rA, qA, chi, sC, sI = (opti.variable(k, N + 1) for k in (3, 4, 1, 1, 1))
    cA = opti.variable(3, N)  # u1, u2, nu
    rB, qB, uB = opti.variable(3, N + 1), opti.variable(4, N + 1), opti.variable(3, N)
    s2 = opti.variable()
    s1 = sol.s1 if s1 is None else float(s1)
    hA, hB = s1 / N, (s2 - s1) / N
    energy = 0
    for k in range(N):
        qm = 0.5 * (qA[:, k] + qA[:, k + 1])
        chim = 0.5 * (chi[k] + chi[k + 1])
        z = ca.vertcat(ca.DM.zeros(13), chim, 0, 0, 0, cA[:, k])
        u = F["u"](z, 0.0, tau, beta, c)
        phi_sigma = F["phi"](z, 0.0, tau, beta, c)
        d3 = ca.vertcat(*rod.rotation([qm[i] for i in range(4)])[2])
        opti.subject_to(rA[:, k + 1] - rA[:, k] == hA * d3)
        qd = rod.quat_mul([qm[i] for i in range(4)], [0.0, u[0], u[1], u[2]])
        opti.subject_to(qA[:, k + 1] - qA[:, k] == 0.5 * hA * ca.vertcat(*qd))
        opti.subject_to(chi[k + 1] - chi[k] == hA * cA[2, k])
        opti.subject_to(sC[k + 1] - sC[k] == hA * phi_sigma[1])
        sI_rate = ca.sqrt((1 + 0.5 * tau * u[1]) ** 2 + (0.5 * tau * u[2]) ** 2)
        opti.subject_to(sI[k + 1] - sI[k] == hA * sI_rate)
        energy += hA * F["L"](z, 0.0, tau, beta, c)
        qm = 0.5 * (qB[:, k] + qB[:, k + 1])
        d3 = ca.vertcat(*rod.rotation([qm[i] for i in range(4)])[2])
        opti.subject_to(rB[:, k + 1] - rB[:, k] == hB * d3)
        qd = rod.quat_mul([qm[i] for i in range(4)], [0.0, uB[0, k], uB[1, k], uB[2, k]])
        opti.subject_to(qB[:, k + 1] - qB[:, k] == 0.5 * hB * ca.vertcat(*qd))
        energy += hB * rod.energy_density([uB[0, k], uB[1, k], uB[2, k]], beta, c)
    opti.subject_to(rA[:, 0] == 0)
    opti.subject_to(qA[:, 0] == ca.DM(list(rod.Q_START)))
    opti.subject_to(sC[0] == s2)
    opti.subject_to(sC[N] == 1.0)
    opti.subject_to(sI[0] == 0.0)
    opti.subject_to(rB[:, 0] == rA[:, N])
    opti.subject_to(qB[:, 0] == qA[:, N])
    q0 = [qA[i, 0] for i in range(4)]
    d1 = ca.vertcat(*rod.rotation(q0)[0])
    opti.subject_to(rB[:, N] == rA[:, 0] - tau * d1)
    phi0 = ca.atan(tau * chi[0])
    target = rod.quat_mul(rod.quat_mul(q0, [ca.cos(phi0 / 2), ca.sin(phi0 / 2), 0.0, 0.0]),
                          rod.axis_angle((0.0, 0.0, 1.0), n_tw * math.pi))
    rel = rod.quat_mul(rod.quat_conj(target), [qB[i, N] for i in range(4)])
    opti.subject_to(ca.vertcat(rel[1], rel[2], rel[3]) == 0)
    opti.minimize(energy)
    opti.set_initial(rA, zA[:, 0:3].T)
    opti.set_initial(qA, zA[:, 3:7].T)
    opti.set_initial(chi, zA[:, 13][None, :])
    opti.set_initial(sC, zA[:, 15][None, :])
    opti.set_initial(sI, zA[:, 16][None, :])
    opti.set_initial(cA, zAm[:, 17:20].T)
    opti.set_initial(rB, zB[:, 0:3].T)
    opti.set_initial(qB, zB[:, 3:7].T)
    opti.set_initial(uB, np.stack(rod.curvature(zBm[:, 10:13].T, beta, c), axis=0))
    opti.set_initial(s2, sol.s2)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-12, "max_iter": 300})
    try:
        res = opti.solve()
        status = "converged"
    except RuntimeError as exc:  # report, do not hide
        res, status = opti.debug, f"IPOPT failed: {exc}"
    ev = float("nan")
    if stability and status == "converged":
        xs, lam = res.value(opti.x), res.value(opti.lam_g)
        lag = opti.f + ca.dot(ca.DM(lam), opti.g)
        H = np.array(ca.Function("H", [opti.x], [ca.hessian(lag, opti.x)[0]])(xs))
        J = np.array(ca.Function("J", [opti.x], [ca.jacobian(opti.g, opti.x)])(xs))
        Qf, _ = np.linalg.qr(J.T, mode="complete")
        Z = Qf[:, np.linalg.matrix_rank(J):]
        h = 0.5 * float(res.value(s2)) / N
        ev = float(sla.eigh(Z.T @ H @ Z, eigvals_only=True, subset_by_index=[0, 0])[0]) / h
    return DirectThick(energy=float(res.value(energy)), s2=float(res.value(s2)), s_I=float(res.value(sI[N])),
                       intervals=N, status=status, min_eigenvalue=ev)
