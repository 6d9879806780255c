"""Stability of an equilibrium: the reduced Hessian of the discretised energy.

An equilibrium is stable (a strict local minimum of the bending energy under
the kinematic constraints) when the Hessian of the Lagrangian of the
discretised problem of :mod:`atl_ocp.analysis.energy`, restricted to the tangent space
of the constraints, is positive definite. Its smallest eigenvalue is reported
in the L2 metric of the angle (node weights h), so it converges with the mesh
to the smallest eigenvalue of the continuous second variation.

A :class:`~atl_ocp.solving.loop.solve.LoopSolution` is first transferred to the energy
discretisation (its angle sampled at the nodes) and polished by Newton's
method on the KKT system, which converges to the nearby stationary point
whether or not it is a minimum. The BVP's equilibria are stationary points of
the energy at fixed inner-layer length s1 (``front="inner"``), which is what
:func:`loop_stability` uses; see the README section "Two adhesion criteria".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from atl_ocp.analysis.energy import EnergyProblem, EnergySolution, energy_problem

if TYPE_CHECKING:  # pragma: no cover
    from typing import Sequence

    from atl_ocp.solving.loop.solve import LoopSolution

#: Elements per region of the energy discretisation used for a LoopSolution.
STABILITY_ELEMENTS = 100

__all__ = ["STABILITY_ELEMENTS", "KKT_TOLERANCE", "Stability", "kkt_floor", "reduced_hessian_eigenvalues", "loop_stability", "energy_stability", "polish_kkt"]


@dataclass(frozen=True)
class Stability:
    """Second-order test of an equilibrium.

    Parameters
    ----------
    stable : bool or None
        Smallest reduced-Hessian eigenvalue > 0; None when the test is
        undetermined (no KKT point of the energy discretisation was found near
        the solution, see ``reason``).
    min_eigenvalue : float
        Smallest eigenvalue of the reduced Hessian (L2 metric of the angle);
        NaN when undetermined.
    n : int
        Elements per region of the energy discretisation used.
    front : str
        What the overlap constraint holds fixed (``"inner"``: s1, ``"interface"``: s_I(s1)).
    kkt_residual : float
        Residual of the KKT system at the point tested.
    kkt_floor : float, optional
        The residual accepted as a KKT point: the larger of 1e-8 and the
        rounding level ``eps max|J| max|x|`` of the KKT system (which grows as
        region B shortens, ``delta -> (1 - tau)/2``). NaN when not computed.
    reason : str, optional
        Why the test is undetermined (empty when it is not).
    """

    stable: bool | None
    min_eigenvalue: float
    n: int
    front: str
    kkt_residual: float
    kkt_floor: float = float("nan")
    reason: str = ""

    @property
    def determined(self) -> bool:
        """Whether the test gave an answer (``stable`` is True or False)."""
        return self.stable is not None


def reduced_hessian_eigenvalues(
    prob: EnergyProblem, x: np.ndarray, lam: np.ndarray, p: Sequence[float] | np.ndarray,
    kkt_jacobian: np.ndarray | None = None,
) -> np.ndarray:
    """Eigenvalues (ascending) of the Lagrangian Hessian on the constraints' tangent space.

    The eigenvalues are those of the pencil ``(Z^T H Z, Z^T M Z)`` with ``Z``
    a basis of the null space of the constraint Jacobian and ``M`` the node
    weights h of the angle (the L2 metric).

    Parameters
    ----------
    prob : EnergyProblem
        The discretised problem.
    x : ndarray, shape (prob.layout.size,)
        Primal point.
    lam : ndarray, shape (4,)
        Multipliers of the constraints.
    p : sequence of 2 floats
        Problem parameters ``[delta, tau]`` (``[s1, tau]`` for
        ``front="inner"``).
    kkt_jacobian : ndarray, optional
        ``prob.kkt``'s Jacobian at exactly ``(x, lam, p)``, if already
        evaluated: ``[[hess_x L, jac_x g^T], [jac_x g, 0]]``, whose blocks are
        used instead of evaluating ``prob.hess_jac``.

    Returns
    -------
    ndarray
        Eigenvalues in ascending order.
    """
    if kkt_jacobian is not None:
        nx = prob.layout.size
        J = np.asarray(kkt_jacobian, dtype=float)
        H, Jg = J[:nx, :nx], J[nx:, :nx]
    else:
        H, Jg = prob.hess_jac(x, lam, p)
        H = np.asarray(H, dtype=float)
        Jg = np.asarray(Jg, dtype=float)
    lay = prob.layout
    s1, s2 = x[lay.s1], x[lay.s2]
    m = np.ones(lay.size)
    m[lay.theta_A] = s1 / lay.n_A
    m[lay.theta_B] = (s2 - s1) / lay.n_B
    Z = _null_space(Jg)
    a = Z.T @ H @ Z
    b = Z.T @ (m[:, None] * Z)
    return _generalised_eigvalsh(0.5 * (a + a.T), 0.5 * (b + b.T))


def _null_space(A: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the null space of ``A`` by SVD (as ``scipy.linalg.null_space``; NumPy only)."""
    u, s, vh = np.linalg.svd(A, full_matrices=True)
    tol = (s.max() if s.size else 0.0) * np.finfo(float).eps * max(A.shape)
    rank = int(np.sum(s > tol))
    return vh[rank:, :].T.conj()


def _generalised_eigvalsh(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending) of the symmetric-definite pencil ``(a, b)``: those of ``L^-1 a L^-T`` with
    ``b = L L^T`` (the reduction of LAPACK's sygvd, which ``scipy.linalg.eigh(a, b)`` calls; NumPy only)."""
    L = np.linalg.cholesky(b)
    c = np.linalg.solve(L, np.linalg.solve(L, a).T)  # L^-1 (L^-1 a)^T = L^-1 a L^-T (a symmetric)
    return np.linalg.eigvalsh(0.5 * (c + c.T))


def polish_kkt(
    prob: EnergyProblem,
    x0: np.ndarray,
    p: Sequence[float] | np.ndarray,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Newton's method on ``grad L = 0, g = 0`` from ``x0``; returns (x, lam, residual).

    The multipliers start from their least-squares values at ``x0``. No
    exception is raised when Newton's method fails: check the residual.

    Parameters
    ----------
    prob : EnergyProblem
        The discretised problem.
    x0 : ndarray, shape (prob.layout.size,)
        Starting primal point.
    p : sequence of 2 floats
        Problem parameters ``[delta, tau]`` (``[s1, tau]`` for
        ``front="inner"``).
    tol : float, optional
        Stop when the largest absolute KKT residual is below this.
    max_iter : int, optional
        Largest number of Newton steps.

    Returns
    -------
    x : ndarray
        Primal point reached.
    lam : ndarray
        Multipliers reached.
    residual : float
        Largest absolute KKT residual at the last evaluation.
    """
    return _polish(prob, x0, p, tol, max_iter)[:3]


def _polish(prob, x0, p, tol, max_iter):
    """:func:`polish_kkt`, also returning the KKT Jacobian of the last evaluation (at the returned point if
    it converged)."""
    nx = prob.layout.size
    x = np.array(x0, dtype=float)
    # least-squares multipliers at the starting point
    F, J = prob.kkt(x, np.zeros(4), p)
    grad_f = np.asarray(F, dtype=float).ravel()[:nx]
    Jg = np.asarray(J, dtype=float)[nx:, :nx]
    lam = -np.linalg.lstsq(Jg.T, grad_f, rcond=None)[0]
    res = np.inf
    at = None  # the Jacobian evaluated at the current (x, lam)
    for _ in range(max_iter):
        F, J = prob.kkt(x, lam, p)
        F = np.asarray(F, dtype=float).ravel()
        J = np.asarray(J, dtype=float)
        at = J
        res = float(np.max(np.abs(F)))
        if res < tol:
            break
        dz = np.linalg.solve(J, -F)
        x = x + dz[:nx]
        lam = lam + dz[nx:]
        at = None
    return x, lam, res, at


#: Tolerance of the KKT residual for a KKT point, when above the rounding level of the KKT system.
KKT_TOLERANCE = 1e-8


def kkt_floor(prob: EnergyProblem, x: np.ndarray, lam: np.ndarray, p: Sequence[float] | np.ndarray) -> float:
    """Rounding level of the KKT residual at ``x``: ``eps max|J| max(1, max|x|)``.

    Near the cap ``delta -> (1 - tau)/2`` region B's elements have length
    ``h_B = (s2 - s1)/n -> 0``; the KKT Jacobian's entries grow like ``1/h_B``
    and Newton's method stalls at a residual of about a tenth of this level
    (measured: 7.6e-10 against 4.4e-9 at delta = 0.4999, 4.4e-7 against
    4.4e-6 at delta = 0.4999999, tau = 0), however many steps it takes.

    Parameters
    ----------
    prob : EnergyProblem
        The discretised problem.
    x, lam : ndarray
        Primal point and multipliers.
    p : sequence of 2 floats
        Problem parameters.

    Returns
    -------
    float
    """
    _, J = prob.kkt(x, lam, p)
    return float(np.finfo(float).eps * np.max(np.abs(np.asarray(J, dtype=float))) * max(1.0, np.max(np.abs(x))))


def loop_stability(sol: "LoopSolution", *, n: int = STABILITY_ELEMENTS) -> Stability:
    """Stability of a BVP equilibrium (at fixed s1, which is what the BVP holds).

    The test is *undetermined* (``stable`` None, ``min_eigenvalue`` NaN, the
    reason in ``reason``) when Newton's method on the KKT system finds no KKT
    point near ``sol``: its residual stays above both :data:`KKT_TOLERANCE`
    and the rounding level :func:`kkt_floor` (which dominates as
    ``delta -> (1 - tau)/2``).

    Parameters
    ----------
    sol : LoopSolution
        A certified collocation solution.
    n : int, optional
        Elements per region of the energy discretisation.

    Returns
    -------
    Stability
        The second-order test, with ``front="inner"``.
    """
    prob = energy_problem(int(n), int(n), "inner")
    thA = lambda s: np.interp(s, sol.A.s, sol.A.theta)  # noqa: E731
    sB, thB_s = sol.B.s, sol.B.theta

    def theta(s):
        return np.where(s <= sol.s1, thA(s), np.interp(s, sB, thB_s))

    x0 = prob.from_profile(sol.s1, sol.s2, theta)
    p = [sol.s1, sol.tau]
    x, lam, res, J = _polish(prob, x0, p, 1e-10, 30)
    floor = math.nan
    if np.all(np.isfinite(x)) and np.all(np.isfinite(lam)):  # the rounding level, from the Jacobian if evaluated
        floor = (float(np.finfo(float).eps * np.max(np.abs(J)) * max(1.0, np.max(np.abs(x)))) if J is not None
                 else kkt_floor(prob, x, lam, p))
    if not res <= max(KKT_TOLERANCE, floor):  # NaN (a diverged Newton) lands here too
        reason = (f"no KKT point of the energy discretisation ({n} elements per region) near the solution: "
                  f"residual {res:.2e} above {max(KKT_TOLERANCE, floor):.2e}")
        return Stability(None, math.nan, int(n), "inner", res, floor, reason)
    ev = reduced_hessian_eigenvalues(prob, x, lam, p, kkt_jacobian=J)  # J None (not converged): evaluated there
    return Stability(bool(ev[0] > 0), float(ev[0]), int(n), "inner", res, floor)


def energy_stability(es: EnergySolution, *, front: str = "interface") -> Stability:
    """Stability of a minimiser found by :func:`atl_ocp.analysis.energy.minimise_energy`.

    Parameters
    ----------
    es : EnergySolution
        The minimiser (its ``x`` and ``lam_g`` are used as they are).
    front : {"interface", "inner"}, optional
        What the overlap constraint holds fixed.

    Returns
    -------
    Stability
        The second-order test at ``es``.
    """
    prob = energy_problem(es.n, es.n, front)
    p = [es.delta, es.tau]
    F, J = prob.kkt(es.x, es.lam_g, p)
    res = float(np.max(np.abs(np.asarray(F, dtype=float))))
    ev = reduced_hessian_eigenvalues(prob, es.x, es.lam_g, p, kkt_jacobian=J)
    return Stability(bool(ev[0] > 0), float(ev[0]), es.n, front, res)
