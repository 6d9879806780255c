"""The loop as a minimiser of its total bending energy: an independent discretisation.

Nothing here shares code with the collocation of :mod:`atl_ocp.problems.loop`. The
unknowns are the tangent angle at the nodes of ``n`` uniform elements on A
(``[0, s1]``) and ``n`` on B (``[s1, s2]``), and the free lengths s1 and s2.
Within an element the angle is linear, so the curvature is constant,
``u_i = (theta_{i+1} - theta_i)/h``, and the energy

    e = sum_A h_A [u_i^2/2 + u_i^2/(2 (1 + tau u_i))] + sum_B h_B u_i^2/2

is the midpoint rule (exact for this interpolant). Positions follow by the
trapezoid rule, ``r_{i+1} = r_i + h (t_i + t_{i+1})/2``, ``t = (sin th, cos th)``.

Only kinematic constraints are imposed (named in :data:`CONSTRAINT_NAMES`):

- ``theta_A(0) = 0`` and position r_A(0) = 0 (eliminated: the loop starts at
  the origin heading +y), tangent and position continuous at s1 (A's last node
  is B's first), ``theta_B(s2) = 2 pi`` (eliminated);
- closure: ``r_B(s2) = (-tau, 0)``, i.e. B ends on C's start ``r_A(0) - tau d1_A(0)``;
- total strip length 1: ``s1 + (s2 - s1) + (1 - s2) = 1`` with C's length
  ``1 - s2 = s1 + tau theta_A(s1)`` (exact: ``ds_C = (1 + tau u) ds_A``), i.e.
  ``s1 + s2 + tau theta_A(s1) = 1``;
- interface overlap: ``delta = s1 + tau theta_A(s1)/2`` (exact:
  ``ds_I = (1 + tau u/2) ds_A``).

No Hamiltonian or jump condition is imposed; they come out of the
minimisation (:mod:`atl_ocp.analysis.crosscheck` compares them with the BVP). The
multiplier of the strip-length constraint plays the role of H_C (the
Hamiltonian of B, which equals H_C) and the overlap multiplier gives
``de/ddelta``. Sensitivities of the minimum energy follow from the envelope
theorem: ``de/dp = dLagrangian/dp`` at the optimum.

The discretisation converges at second order in ``1/n``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from atl_ocp.analysis.energy_problem import (  # noqa: F401  (re-exported: their old home)
    CONSTRAINT_NAMES,
    DEFAULT_ELEMENTS,
    FRONTS,
    IPOPT_OPTIONS,
    EnergyLayout,
    EnergyProblem,
    _energy_terms,
    _trapezoid_increments,
    energy_problem,
)
from atl_ocp.solving.loop.solve import SolveError, check_inputs

__all__ = [
    "CONSTRAINT_NAMES",
    "EnergyLayout",
    "EnergyProblem",
    "EnergySolution",
    "energy_problem",
    "minimise_energy",
    "DEFAULT_ELEMENTS",
]

@dataclass(frozen=True)
class EnergySolution:
    """A minimiser of the discretised total bending energy.

    Parameters
    ----------
    delta, tau : float
        Overlap and thickness.
    n : int
        Elements per region (A and B each); the discretisation is the one of
        this module (midpoint energy, trapezoid positions), order 2.
    s1, s2 : float
        Free boundaries found by the minimisation.
    energy : float
        Minimum of the discretised energy (units K/L).
    u_A_s1, u_B_s1 : float
        Curvature at s1 on A's and B's side, extrapolated linearly from the
        two elements next to s1 (second order).
    force_x, force_y : float
        Multipliers of the closure constraints (a constant force in the loop).
    length_multiplier : float
        Multiplier of the strip-length constraint; it plays the role of H_C.
    overlap_multiplier : float
        Multiplier of the overlap constraint (``-de/ddelta``).
    e_delta, e_tau : float
        Sensitivities of the minimum energy (envelope theorem).
    gamma_energy : float
        ``e_delta - (e + delta e_delta + tau e_tau)/c``, c from ``u_A_s1``.
    s_A, theta_A, x_A, y_A : ndarray, shape (n + 1,)
        Nodes of A: arc length, angle and position.
    s_B, theta_B, x_B, y_B : ndarray, shape (n + 1,)
        Nodes of B.
    status : str
        IPOPT return status.
    iterations : int
        IPOPT iterations.
    solve_time : float
        Seconds.
    x, lam_g : ndarray
        Primal solution and multipliers (warm starts).
    """

    delta: float
    tau: float
    n: int
    s1: float
    s2: float
    energy: float
    u_A_s1: float
    u_B_s1: float
    force_x: float
    force_y: float
    length_multiplier: float
    overlap_multiplier: float
    e_delta: float
    e_tau: float
    gamma_energy: float
    s_A: np.ndarray = field(repr=False)
    theta_A: np.ndarray = field(repr=False)
    x_A: np.ndarray = field(repr=False)
    y_A: np.ndarray = field(repr=False)
    s_B: np.ndarray = field(repr=False)
    theta_B: np.ndarray = field(repr=False)
    x_B: np.ndarray = field(repr=False)
    y_B: np.ndarray = field(repr=False)
    status: str = ""
    iterations: int = 0
    solve_time: float = 0.0
    x: np.ndarray = field(repr=False, default=None)
    lam_g: np.ndarray = field(repr=False, default=None)

    @property
    def criterion(self) -> str:
        """The adhesion criterion of :attr:`gamma_energy`."""
        return "energy"


def _positions(theta: np.ndarray, h: float, x0: float, y0: float) -> tuple[np.ndarray, np.ndarray]:
    s, c = np.sin(theta), np.cos(theta)
    x = x0 + np.concatenate([[0.0], np.cumsum(0.5 * h * (s[1:] + s[:-1]))])
    y = y0 + np.concatenate([[0.0], np.cumsum(0.5 * h * (c[1:] + c[:-1]))])
    return x, y


def _end_curvature(theta: np.ndarray, h: float, at_start: bool) -> float:
    """Curvature at a region's end, extrapolated from the two adjacent element midpoints."""
    u = np.diff(theta) / h
    if at_start:
        return float(1.5 * u[0] - 0.5 * u[1])
    return float(1.5 * u[-1] - 0.5 * u[-2])


def solution_from(prob: EnergyProblem, x: np.ndarray, lam: np.ndarray, delta: float, tau: float,
                  status: str, iters: int, elapsed: float) -> EnergySolution:
    """Wrap a KKT point of ``prob`` as an :class:`EnergySolution`.

    Parameters
    ----------
    prob : EnergyProblem
        The problem solved.
    x : ndarray
        Primal solution.
    lam : ndarray
        Multipliers of the constraints (see :data:`CONSTRAINT_NAMES`).
    delta, tau : float
        Overlap and thickness.
    status : str
        Solver return status.
    iters : int
        Iterations taken.
    elapsed : float
        Wall time in seconds.

    Returns
    -------
    EnergySolution
        Fields, multipliers and sensitivities at the KKT point.
    """
    from atl_ocp.analysis.energy_release import gamma_from_sensitivity

    lay = prob.layout
    p = [delta, tau]
    thA, thB = lay.nodes(x)
    s1, s2 = float(x[lay.s1]), float(x[lay.s2])
    hA, hB = s1 / lay.n_A, (s2 - s1) / lay.n_B
    xA, yA = _positions(thA, hA, 0.0, 0.0)
    xB, yB = _positions(thB, hB, xA[-1], yA[-1])
    energy = float(prob.f(x, p)[0])
    Lp = np.asarray(prob.lagrangian_p(x, lam, p), dtype=float).ravel()
    uA1 = _end_curvature(thA, hA, at_start=False)
    uB1 = _end_curvature(thB, hB, at_start=True)
    gam = gamma_from_sensitivity(energy, float(Lp[0]), float(Lp[1]), delta, tau, uA1)
    return EnergySolution(
        delta=delta, tau=tau, n=lay.n_A, s1=s1, s2=s2, energy=energy, u_A_s1=uA1, u_B_s1=uB1,
        force_x=float(lam[0]), force_y=float(lam[1]), length_multiplier=float(lam[2]),
        overlap_multiplier=float(lam[3]), e_delta=float(Lp[0]), e_tau=float(Lp[1]), gamma_energy=float(gam),
        s_A=hA * np.arange(lay.n_A + 1), theta_A=thA, x_A=xA, y_A=yA,
        s_B=s1 + hB * np.arange(lay.n_B + 1), theta_B=thB, x_B=xB, y_B=yB,
        status=status, iterations=iters, solve_time=elapsed, x=np.array(x, copy=True), lam_g=np.array(lam, copy=True),
    )


def minimise_energy(
    delta: float,
    tau: float = 0.0,
    *,
    n: int = DEFAULT_ELEMENTS,
    guess: EnergySolution | None = None,
) -> EnergySolution:
    """Minimise the total bending energy of the loop under the kinematic constraints.

    Parameters
    ----------
    delta : float
        Overlap along the A/C interface (same range as :func:`atl_ocp.solving.loop.solve.solve_loop`).
    tau : float, optional
        Thickness.
    n : int, optional
        Elements per region (A and B each), at least 4.
    guess : EnergySolution, optional
        Warm start (same ``n``); otherwise a circle.

    Returns
    -------
    EnergySolution
        The minimiser.

    Raises
    ------
    ValueError
        Bad ``delta``, ``tau`` or ``n``.
    SolveError
        IPOPT did not converge, or converged outside ``0 < s1 < s2 < 1``.
    """
    delta, tau = check_inputs(delta, tau)
    if not isinstance(n, (int, np.integer)) or n < 4:
        raise ValueError(f"n (elements per region) must be an integer >= 4, got {n!r}")
    prob = energy_problem(int(n))
    t0 = time.perf_counter()
    x0 = guess.x if guess is not None and guess.n == n else prob.initial_guess(delta, tau)
    lam0 = guess.lam_g if guess is not None and guess.n == n else None
    x, lam, status, iters, ok = _ipopt(prob, x0, lam0, delta, tau)
    if not ok and tau > 0:
        # homotopy in thickness from the zero-thickness minimiser
        x, lam, status, iters, ok = _ipopt(prob, prob.initial_guess(delta, 0.0), None, delta, 0.0)
        for t in tau * np.linspace(0.25, 1.0, 4):
            if not ok:
                break
            x, lam, status, it, ok = _ipopt(prob, x, lam, delta, float(t))
            iters += it
    elapsed = time.perf_counter() - t0
    viol = float(np.max(np.abs(np.asarray(prob.g(x, [delta, tau])).ravel())))
    lay = prob.layout
    s1, s2 = x[lay.s1], x[lay.s2]
    if not ok or viol > 1e-9:
        raise SolveError(delta, tau, status, viol, f"energy minimiser with n={n} did not converge")
    if not 0.0 < s1 < s2 < 1.0:
        raise SolveError(delta, tau, status, viol, f"energy minimiser found s1={s1:.6g}, s2={s2:.6g} out of order")
    return solution_from(prob, x, lam, delta, tau, status, iters, elapsed)


def _ipopt(prob: EnergyProblem, x0, lam0, delta: float, tau: float):
    args = {"x0": x0, "p": [delta, tau], "lbg": 0.0, "ubg": 0.0}
    if lam0 is not None:
        args["lam_g0"] = lam0
    res = prob.solver(**args)
    st = prob.solver.stats()
    x = np.asarray(res["x"], dtype=float).ravel()
    lam = np.asarray(res["lam_g"], dtype=float).ravel()
    ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(x)))
    return x, lam, str(st.get("return_status", "unknown")), int(st.get("iter_count", 0)), ok
