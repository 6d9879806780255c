"""An independent discretisation of the twisted loop: a discrete rod of rotations per edge, by energy minimisation.

A check on the collocation solution (:mod:`atl_ocp.solving.twisted`) that
shares none of its equations: the ring A + B (zero thickness) is cut into
``N`` straight edges, edge ``i`` carrying a unit quaternion ``q_i`` (its
material frame, as the twist angle per edge of discrete elastic rods carries
it about the tangent); positions follow as ``r_{i+1} = r_i + h_i d3(q_i)``.
At the joint between edges ``i`` and ``j`` the discrete curvature-twist is
``u = 2 vec(q_i^* q_j) / l`` (``l`` the joint's Voronoi length), its energy
``l k W(u)`` with ``k`` the series (harmonic) stiffness of the two half-edges
(2 in the bilayer A, 1 in B). The closing joint joins B's last edge to C's
first, whose frame is ``q_0 e3(n pi)``. IPOPT minimises the energy subject to
``|q_i| = 1``, closure ``sum h_i d3(q_i) = 0`` and ``q_0`` fixed (the rigid
rotation); the multipliers of the closure are the internal force.

:func:`minimise_discrete` returns the energy, ``|n|`` and the smallest
eigenvalue of the reduced Hessian of the Lagrangian on the constraints'
tangent space: every mode, in plane and out of it, at fixed overlap (a
positive value: a strict local minimum of the discrete energy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

from atl_ocp.physics import rod
from atl_ocp.problems import twisted as decl

__all__ = ["DiscreteRodResult", "minimise_discrete"]


@dataclass(frozen=True)
class DiscreteRodResult:
    """A minimiser of the discrete twisted-loop energy.

    Attributes
    ----------
    delta, beta, c : float
        Overlap and stiffness ratios.
    half_twists : int
        Half-twists ``n``.
    edges : int
        Number of edges ``N``.
    energy : float
        Discrete elastic energy of A, B and C (K/L).
    force : float
        ``|n|`` from the closure multipliers (K/L^2).
    min_eigenvalue : float
        Smallest eigenvalue of the reduced Hessian (all modes at fixed overlap)
        divided by the mean edge length (the discrete L2 metric of the
        rotations), so that it converges as the edges are refined.
    status : str
        IPOPT's return status (the KKT conditions are checked independently:
        scaled stationarity below 1e-8, constraints below 1e-10).
    quaternions : ndarray, shape (edges, 4), optional
        The minimiser's frames, one per edge (a start for the collocation).
    closure_force : ndarray, shape (3,), optional
        The multipliers of the closure ``sum h_i d3(q_i) = 0`` (the internal force, up to its sign).
    """

    delta: float
    beta: float
    c: float
    half_twists: int
    edges: int
    energy: float
    force: float
    min_eigenvalue: float
    status: str
    quaternions: np.ndarray | None = None
    closure_force: np.ndarray | None = None


def _edges(delta: float, N: int) -> tuple[int, np.ndarray, np.ndarray]:
    nA = int(round(N * delta / (1.0 - delta))) if delta > 0 else 0
    if delta > 0 and nA < 2:
        raise ValueError(f"{N} edges leave fewer than 2 in the overlap delta={delta}")
    nB = N - nA
    h = np.r_[np.full(nA, delta / max(nA, 1)), np.full(nB, (1.0 - 2.0 * delta) / nB)]
    k = np.r_[np.full(nA, decl.STIFFNESS_FACTOR["A"]), np.full(nB, decl.STIFFNESS_FACTOR["B"])]
    return nA, h, k


def minimise_discrete(delta: float, half_twists: int, beta: float, c: float, edges: int = 200,
                      start: np.ndarray | None = None) -> DiscreteRodResult:
    """Minimise the discrete energy of the twisted loop on ``edges`` edges.

    Parameters
    ----------
    delta : float
        Overlap (zero thickness).
    half_twists : int
        Half-twists ``n``.
    beta, c : float
        In-plane bending and torsional stiffness relative to K.
    edges : int
        Number of edges of the ring A + B.
    start : ndarray, shape (edges, 4), optional
        Starting quaternions (default: the uniformly twisted circle).

    Returns
    -------
    DiscreteRodResult

    Raises
    ------
    RuntimeError
        If IPOPT does not converge.
    """
    N = int(edges)
    nA, h, k = _edges(delta, N)
    Q = ca.SX.sym("Q", 4, N)
    qs = [[Q[j, i] for j in range(4)] for i in range(N)]
    E = 0
    for i in range(N):
        j = (i + 1) % N
        qj = qs[j] if j else rod.quat_mul(qs[0], rod.axis_angle((0.0, 0.0, 1.0), half_twists * math.pi))
        rel = rod.quat_mul(rod.quat_conj(qs[i]), qj)
        hi, hj = h[i], h[j]
        length = 0.5 * (hi + hj)
        k_eff = (hi + hj) / (hi / k[i] + hj / k[j])
        u = [2.0 * rel[m] / length for m in (1, 2, 3)]
        E += length * rod.energy_density(u, beta, c, k_eff)
    d3 = [rod.rotation(q)[2] for q in qs]
    closure = [sum(h[i] * d3[i][m] for i in range(N)) for m in range(3)]
    x0 = _circle(h, half_twists) if start is None else np.asarray(start, float).T  # (4, N)
    g = [Q[m, 0] - float(x0[m, 0]) for m in range(4)] + closure  # q_0 fixed: the rigid rotation
    g += [ca.dot(Q[:, i], Q[:, i]) - 1.0 for i in range(1, N)]
    x = ca.vec(Q)
    gv = ca.vertcat(*g)
    solver = ca.nlpsol("der", "ipopt", {"x": x, "f": E, "g": gv},
                       {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-11, "acceptable_tol": 1e-9, "max_iter": 500},
                        "print_time": False, "error_on_fail": False})
    res = solver(x0=x0.T.ravel(), lbg=0, ubg=0)
    status = solver.stats()["return_status"]
    xs, lam = np.array(res["x"]).ravel(), np.array(res["lam_g"]).ravel()
    # certify the KKT point ourselves (IPOPT may stop at round-off with "search direction too small")
    grad = np.array(ca.Function("gf", [x], [ca.gradient(E, x)])(xs)).ravel()
    Jx = np.array(ca.Function("J", [x], [ca.jacobian(gv, x)])(xs))
    stationarity = float(np.max(np.abs(grad + Jx.T @ lam))) / max(1.0, float(np.max(np.abs(grad))))
    feasibility = float(np.max(np.abs(np.array(ca.Function("g", [x], [gv])(xs)))))
    if not (stationarity < 1e-8 and feasibility < 1e-10):
        raise RuntimeError(f"discrete twisted loop not minimised for delta={delta}, half_twists={half_twists}, "
                           f"beta={beta}, c={c}, edges={N}: IPOPT {status}, stationarity {stationarity:.3g}, "
                           f"feasibility {feasibility:.3g}")
    force = float(np.linalg.norm(lam[4:7]))
    lag = E + ca.dot(ca.DM(lam), gv)
    H = np.array(ca.Function("H", [x], [ca.hessian(lag, x)[0]])(xs))
    J = Jx
    Qf, _ = np.linalg.qr(J.T, mode="complete")  # J has full row rank: its first rows span J^T
    Z = Qf[:, J.shape[0]:]
    ev = sla.eigh(Z.T @ H @ Z, eigvals_only=True, subset_by_index=[0, 0]) / float(np.mean(h))
    return DiscreteRodResult(delta=float(delta), beta=float(beta), c=float(c), half_twists=int(half_twists),
                             edges=N, energy=float(res["f"]), force=force, min_eigenvalue=float(ev[0]), status=status,
                             quaternions=xs.reshape(N, 4).copy(), closure_force=lam[4:7].copy())


def _circle(h: np.ndarray, half_twists: int) -> np.ndarray:
    """Quaternions (4, N) of the uniformly twisted circle at the edge midpoints."""
    s = np.cumsum(h) - 0.5 * h
    ring = float(np.sum(h))
    out = np.zeros((4, len(h)))
    for i, si in enumerate(s):
        th, psi = 2 * math.pi * si / ring, half_twists * math.pi * si / ring
        out[:, i] = rod.quat_mul(rod.quat_mul(list(rod.Q_START), rod.axis_angle((0, 1, 0), th)),
                                 rod.axis_angle((0, 0, 1), psi))
    return out
