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
``g_w^T lam = de/dw``, one sparse solve with the transposed Jacobian: the
problem layer's :func:`~atl_ocp.ocp.sensitivity.integral_sensitivity` of the
integral :data:`ENERGY_INTEGRANDS` (the collocation quadrature of
:meth:`PhaseGrid.quadrature` written symbolically, so its value equals
``LoopSolution.energy``). The derivation is checked independently by the
energy minimiser (:mod:`atl_ocp.analysis.energy`, tests in ``tests/test_energy.py``).
At tau = 0 the result is exactly ``u_A(s1)^2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from atl_ocp.physics import loop as model
from atl_ocp.ocp.sensitivity import integral_function, integral_sensitivity
from atl_ocp.problems.loop import loop_problem

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["EnergySensitivity", "energy_sensitivity", "gamma_energy", "peeling_ratio", "gamma_from_sensitivity",
           "ENERGY_INTEGRANDS"]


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


_U_A, _U_B = model.STATES_A.index("u"), model.STATES_B.index("u")

#: The loop's bending energy per unit arc length in A (with C on it) and in B, for :func:`integral_function`.
ENERGY_INTEGRANDS = {"A": lambda z, q, p: model.energy_density_A(z[_U_A], p.tau),
                     "B": lambda z, q, p: model.energy_density_B(z[_U_B])}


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
    try:
        e = integral_sensitivity(prob, integral_function(prob, "energy", ENERGY_INTEGRANDS), sol.w,
                                 [sol.delta, sol.tau])
    except ValueError as exc:
        raise ValueError(f"energy sensitivity undefined at delta={sol.delta:g}, tau={sol.tau:g}: {exc}") from None
    e, e_delta, e_tau = e.value, e.total["delta"], e.total["tau"]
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
