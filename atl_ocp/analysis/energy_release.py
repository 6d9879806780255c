"""Energy release rate of a loop along the peeling path (the ``"energy"`` criterion).

The total bending energy of a loop of length L, overlap Delta and thickness t is
``E = (K/L) e(delta, tau)`` with ``delta = Delta/L``, ``tau = t/L`` and

    e(delta, tau) = int_A [u^2/2 + u^2/(2 (1 + tau u))] ds_A + int_B u^2/2 ds_B.

Peeling a length dx of the outer layer's tip at the front s1 turns that
material into the unloaded overhang D: L drops by dx and the interface overlap
by ``c dx``, ``c = (1 + tau u_A(s1)/2)/(1 + tau u_A(s1))`` (interface length
per length of C at the front). The energy released per unit interface length
is ``G = dE/dDelta + (dE/dL)/c``; with ``dE/dDelta = (K/L^2) e_delta`` and
``dE/dL = -(K/L^2)(e + delta e_delta + tau e_tau)``,

    gamma_energy = G L^2/K = e_delta - (e + delta e_delta + tau e_tau)/c.

The sensitivities ``e_delta`` and ``e_tau`` of the collocation solution come
from the implicit function theorem on the square system ``g(w, p) = 0`` of
:mod:`atl_ocp.problems.loop`: ``de/dp = de/dp|_w - lam^T g_p`` with
``g_w^T lam = de/dw``, one sparse solve with the transposed Jacobian. The
energy is the collocation quadrature of :meth:`PhaseGrid.quadrature` written
symbolically on the same index maps, so ``energy_value`` equals
``LoopSolution.energy``. The derivation is checked independently by the
energy minimiser (:mod:`atl_ocp.analysis.energy`, tests in ``tests/test_energy.py``).
At tau = 0 the result is exactly ``u_A(s1)^2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from atl_ocp.physics import loop as model
from atl_ocp.ocp.collocation import Mesh, PhaseGrid
from atl_ocp.problems.loop import loop_problem

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.solving.solve import LoopSolution

__all__ = ["EnergySensitivity", "energy_sensitivity", "gamma_energy", "peeling_ratio", "gamma_from_sensitivity"]


@dataclass(frozen=True)
class EnergySensitivity:
    """Total bending energy of a loop and its derivatives in (delta, tau).

    Parameters
    ----------
    delta, tau : float
        The loop's overlap and thickness.
    e : float
        Total bending energy (units K/L).
    e_delta, e_tau : float
        ``de/ddelta`` and ``de/dtau`` along the family of equilibria.
    u_A_s1 : float
        Curvature of A at s1 (enters the peeling ratio ``c``).
    gamma_energy : float
        The energy release rate ``G L^2/K`` along the peeling path.
    method : str
        How the sensitivities were obtained.
    """

    delta: float
    tau: float
    e: float
    e_delta: float
    e_tau: float
    u_A_s1: float
    gamma_energy: float
    method: str


def peeling_ratio(u_A_s1: float, tau: float) -> float:
    """Interface length lost per length of outer layer peeled: ``(1 + tau u/2)/(1 + tau u)``.

    Parameters
    ----------
    u_A_s1 : float
        Curvature of A at s1.
    tau : float
        Thickness.

    Returns
    -------
    float
        The peeling ratio ``c``.
    """
    return (1.0 + 0.5 * tau * u_A_s1) / (1.0 + tau * u_A_s1)


def gamma_from_sensitivity(e: float, e_delta: float, e_tau: float, delta: float, tau: float, u_A_s1: float) -> float:
    """``gamma = e_delta - (e + delta e_delta + tau e_tau)/c`` (see the module docstring).

    Parameters
    ----------
    e : float
        Total bending energy (units K/L).
    e_delta, e_tau : float
        ``de/ddelta`` and ``de/dtau`` along the family of equilibria.
    delta, tau : float
        Overlap and thickness.
    u_A_s1 : float
        Curvature of A at s1 (gives the peeling ratio ``c``).

    Returns
    -------
    float
        The energy release rate gamma = ``G L^2/K``.
    """
    c = peeling_ratio(u_A_s1, tau)
    return e_delta - (e + delta * e_delta + tau * e_tau) / c


def _phase_energy(ph: PhaseGrid, w, length, density) -> ca.SX:
    """Collocation quadrature of ``density(u)`` over a phase of given length (symbolic)."""
    N, d = ph.mesh.intervals, ph.mesh.degree
    u_index = 5  # "u" in both STATES_A and STATES_B
    assert model.STATES_A[u_index] == "u" and model.STATES_B[u_index] == "u"
    total = 0
    for k in range(N):
        for j in range(1, d + 1):
            total = total + float(ph.weights[j - 1]) * density(w[ph.point(k, j)][u_index])
    return length * total / N


class _EnergyFunctions:
    """CasADi energy ``e(w, p)`` and its gradients on one mesh's index maps."""

    def __init__(self, mesh: Mesh) -> None:
        from atl_ocp.ocp.cache import FunctionSet

        self.mesh = mesh
        self._set = FunctionSet(f"the loop's energy on the {mesh.intervals} x {mesh.degree} mesh",
                                {"loop_energy": [mesh.intervals, mesh.degree, mesh.scheme]})
        self._graph = None

    def _symbolic(self):
        if self._graph is None:
            prob = loop_problem(self.mesh)
            w = ca.SX.sym("w", prob.n)
            p = ca.SX.sym("p", 2)
            tau = p[1]
            s1, s2 = w[prob.index.s1], w[prob.index.s2]
            e = _phase_energy(prob.A, w, s1, lambda u: model.energy_density_A(u, tau))
            e = e + _phase_energy(prob.B, w, s2 - s1, model.energy_density_B)
            self._graph = (w, p, e)
        return self._graph

    @property
    def energy(self) -> ca.Function:
        """``e(w, p)``: the loop's bending energy."""
        def build():
            w, p, e = self._symbolic()
            return ca.Function("e", [w, p], [e], ["w", "p"], ["e"])

        return self._set.get("e", build)

    @property
    def gradients(self) -> ca.Function:
        """``(w, p) -> (e, e_w, e_p)``."""
        def build():
            w, p, e = self._symbolic()
            return ca.Function("de", [w, p], [e, ca.gradient(e, w), ca.gradient(e, p)], ["w", "p"],
                               ["e", "e_w", "e_p"])

        return self._set.get("de", build)


@lru_cache(maxsize=16)
def _energy_functions(mesh: Mesh) -> _EnergyFunctions:
    return _EnergyFunctions(mesh)


def energy_sensitivity(sol: "LoopSolution") -> EnergySensitivity:
    """Energy of ``sol`` and its parametric sensitivities by the implicit function theorem.

    Parameters
    ----------
    sol : LoopSolution
        A certified collocation solution.

    Returns
    -------
    EnergySensitivity
        Energy, its derivatives in delta and tau, and ``gamma_energy``.

    Raises
    ------
    ValueError
        If the Jacobian of the collocation system is singular at ``sol``
        (a fold of the family of equilibria).
    """
    prob = loop_problem(sol.mesh)
    fns = _energy_functions(sol.mesh)
    p = [sol.delta, sol.tau]
    e, e_w, e_p = fns.gradients(sol.w, p)
    e = float(e)
    e_w = np.asarray(e_w, dtype=float).ravel()
    e_p = np.asarray(e_p, dtype=float).ravel()
    Jw = prob.jac_w(sol.w, p)
    Jp = np.asarray(ca.densify(prob.jac_p(sol.w, p)), dtype=float)
    try:  # g_w^T lam = de/dw by CSparse's sparse LU inside CasADi, with one step of iterative refinement
        # (without it the ill-conditioned system loses digits: at tau = 0, where gamma_energy = u_A(s1)^2,
        # 4.8e-10 relative at delta = 0.01 on Mesh(3, 8); refined 1.6e-14, SciPy's SuperLU 3.4e-14)
        lu = ca.Linsol("energy_release", "csparse", Jw.sparsity())
        lu.sfact(Jw)
        lu.nfact(Jw)
        lam = np.asarray(lu.solve(Jw, ca.DM(e_w), True), dtype=float).ravel()
        r = e_w - np.asarray(ca.mtimes(Jw.T, ca.DM(lam)), dtype=float).ravel()
        lam = lam + np.asarray(lu.solve(Jw, ca.DM(r), True), dtype=float).ravel()
    except RuntimeError as exc:
        raise ValueError(
            f"energy sensitivity undefined at delta={sol.delta:g}, tau={sol.tau:g}: singular Jacobian ({exc})"
        ) from None
    if not np.all(np.isfinite(lam)):
        raise ValueError(f"energy sensitivity undefined at delta={sol.delta:g}, tau={sol.tau:g}: singular Jacobian")
    de = e_p - Jp.T @ lam
    e_delta, e_tau = float(de[0]), float(de[1])
    gam = gamma_from_sensitivity(e, e_delta, e_tau, sol.delta, sol.tau, sol.u_A_s1)
    return EnergySensitivity(
        delta=sol.delta,
        tau=sol.tau,
        e=e,
        e_delta=e_delta,
        e_tau=e_tau,
        u_A_s1=sol.u_A_s1,
        gamma_energy=float(gam),
        method="implicit function theorem on the collocation system",
    )


def gamma_energy(sol: "LoopSolution") -> float:
    """Energy-consistent critical adhesion strength of ``sol``.

    ``gamma_energy = e_delta - (e + delta e_delta + tau e_tau)/c``, the energy
    release rate along the peeling path in units of K/L^2 (see the module
    docstring). At tau = 0 it equals ``u_A(s1)^2``.

    Parameters
    ----------
    sol : LoopSolution
        A certified collocation solution.

    Returns
    -------
    float
        The energy release rate gamma = ``G L^2/K``.

    Raises
    ------
    ValueError
        If the Jacobian of the collocation system is singular at ``sol``.
    """
    return energy_sensitivity(sol).gamma_energy
