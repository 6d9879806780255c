"""A solved, certified loop: :class:`LoopSolution`, its fields and the input checks.

:func:`atl_ocp.solving.loop.certificate.build_solution` certifies a converged
decision vector and wraps it; solving is :mod:`atl_ocp.solving.loop.solve`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from atl_ocp.physics import loop as model
from atl_ocp.ocp.collocation import Mesh, check_grid
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import BC_NAMES, LoopProblem, loop_problem

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.analysis.contact import Contact
    from atl_ocp.analysis.stability import Stability

__all__ = ["LoopSolution", "RegionFields", "SolveError", "Tolerance", "check_inputs", "max_overlap", "TAU_MAX",
           "DEFAULT_MESH"]

#: Largest thickness accepted.
TAU_MAX = 0.2
#: Mesh used when none is given.
DEFAULT_MESH = Mesh()

Criterion = Literal["paper", "energy"]


class SolveError(RuntimeError):
    """The solver did not return a certified solution.

    Attributes
    ----------
    delta, tau : float
        The requested overlap and thickness.
    status : str
        The solver status (or the name of the check that failed).
    residual : float
        The residual reached (``nan`` if not evaluated).
    mesh : Mesh or None
        The mesh of the failed solve, when known (named in the message).
    """

    def __init__(self, delta: float, tau: float, status: str, residual: float, detail: str = "", *,
                 mesh: Mesh | None = None) -> None:
        """Record the failed request and build the one-line message.

        Parameters
        ----------
        delta, tau : float
            The requested overlap and thickness.
        status : str
            The solver status (or the name of the check that failed).
        residual : float
            The residual reached (``nan`` if not evaluated).
        detail : str, optional
            Why it failed; appended to the message in parentheses if not empty.
        mesh : Mesh, optional
            The mesh of the failed solve.
        """
        self.delta, self.tau, self.status, self.residual, self.mesh = delta, tau, status, residual, mesh
        self.detail = detail
        said_ok = any(w in status.lower() for w in ("converged", "succeeded", "success"))
        shown = status
        for word in ("converged", "Solve_Succeeded"):  # the solver finished, but the answer is not certified
            shown = shown.replace(word, "finished")
        on = f" on the {mesh.intervals} x {mesh.degree} mesh" if mesh is not None else ""
        msg = f"loop not solved for delta={delta:.10g}, tau={tau:.10g}{on}: " + (
            f"status {shown}, but its result failed the check" if said_ok else f"status {status}")
        if math.isfinite(residual):
            msg += f", residual {residual:.3g}"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


@dataclass(frozen=True)
class RegionFields:
    """Fields of one region sampled by arc length.

    Attributes
    ----------
    s : ndarray, shape (n,)
        Arc length of the region's own centreline (A: [0, s1], B: [s1, s2],
        C: [s2, 1]).
    x, y : ndarray, shape (n,)
        Centreline position.
    theta, u : ndarray, shape (n,)
        Tangent angle and curvature.
    n1, n3 : ndarray, shape (n,)
        Internal force on the region's d1, d3. For A these are the forces of
        the equivalent rod (A and C together); for C those of layer C alone.
    moment : ndarray, shape (n,)
        Bending moment. For A the moment of the equivalent rod ``mbar``; for B
        and C the layer's own moment ``u``.
    """

    s: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    n1: np.ndarray = field(repr=False)
    n3: np.ndarray = field(repr=False)
    moment: np.ndarray = field(repr=False)

    def __repr__(self) -> str:
        """Size, arc-length span and curvature range (the arrays are left out)."""
        n = len(self.s)
        if n == 0:
            return "RegionFields(n=0)"
        return (f"RegionFields(n={n}, s=[{self.s[0]:.6g}, {self.s[-1]:.6g}], "
                f"u=[{np.min(self.u):.6g}, {np.max(self.u):.6g}])")


@dataclass(frozen=True)
class LoopSolution:
    """A solved, checked equilibrium of an adhesive tape loop.

    Attributes
    ----------
    delta, tau : float
        Overlap (along the A/C interface) and thickness.
    s1, s2 : float
        Free boundaries.
    H_C : float
        Hamiltonian of region C.
    u_A_s1, u_B_s1 : float
        Curvature on either side of s1.
    gamma_paper : float
        ``(u_B(s1)^2 - u_A(s1)^2)/2``, the paper's critical adhesion strength.
    energy : float
        Total bending energy ``int_A [u^2/2 + u^2/(2(1+tau u))] ds + int_B u^2/2 ds``
        (computed on first use).
    A, B, C : RegionFields
        Sampled fields of the three regions (``samples`` points each, computed
        on first use from ``w``).
    mesh : Mesh
        Discretisation that produced the solution.
    tolerance : Tolerance
        Tolerances it satisfies.
    residual : float
        Largest residual on a fine grid (points of every interval that are
        not collocation points): for each ODE ``|dz/ds - f(z)|`` divided by
        ``max(1, max |f|)`` of that equation, together with the largest
        absolute violation of the boundary and continuity conditions.
    status : str
        How it was solved: ``"Newton: converged"`` (plain Newton on the
        collocation system, the first try of every solve) or IPOPT's return
        status (the fallbacks), or the corrector of a continuation step.
    iterations : int
        Newton steps or IPOPT iterations (summed over an internal homotopy
        and over failed tries).
    solve_time : float
        Wall time of the solve in seconds, excluding the NLP build.
    w, lam_g : ndarray
        Primal solution and constraint multipliers (for IPOPT warm starts;
        zeros when Newton took the last step, which has none).
    samples : int
        Number of arc-length samples of each region's fields.
    branch : str
        Which branch of the family the loop is on (:mod:`atl_ocp.solving.loop.branch`):
        ``"principal"`` (connected to the circle at small delta), ``"other
        (...)"``, ``"unverified (...)"``, ``"unchecked"``; empty when built
        outside :func:`solve_loop`.
    """

    delta: float
    tau: float
    s1: float
    s2: float
    H_C: float
    u_A_s1: float
    u_B_s1: float
    gamma_paper: float
    mesh: Mesh
    tolerance: Tolerance
    residual: float
    status: str
    iterations: int
    solve_time: float
    w: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    samples: int = field(default=201, repr=False)
    branch: str = ""

    @functools.cached_property
    def energy(self) -> float:
        """Total bending energy ``int_A [u^2/2 + u^2/(2(1+tau u))] ds + int_B u^2/2 ds`` (collocation quadrature)."""
        P = loop_problem(self.mesh)
        tau = self.tau
        eA = P.A.quadrature(self.w, lambda z: model.energy_density_A(z[:, 5], tau)) * self.s1
        eB = P.B.quadrature(self.w, lambda z: model.energy_density_B(z[:, 5])) * (self.s2 - self.s1)
        return float(eA + eB)

    @functools.cached_property
    def _fields(self) -> tuple[RegionFields, RegionFields, RegionFields]:
        fields = _sample_fields(loop_problem(self.mesh), self.w, self.tau, self.samples)
        for region in fields:
            for arr in vars(region).values():
                arr.flags.writeable = False  # results are frozen, their arrays too
        return fields

    @property
    def A(self) -> RegionFields:
        """Fields of region A (``samples`` points by arc length), sampled on first use."""
        return self._fields[0]

    @property
    def B(self) -> RegionFields:
        """Fields of region B, sampled on first use."""
        return self._fields[1]

    @property
    def C(self) -> RegionFields:
        """Fields of region C (the outer layer of the overlap), sampled on first use."""
        return self._fields[2]

    def gamma(self, criterion: Criterion = "paper") -> float:
        """Critical adhesion strength under ``criterion``.

        ``"paper"`` is the jump of the inner layer's energy density at s1;
        ``"energy"`` is the energy release rate along the peeling path.

        Parameters
        ----------
        criterion : {"paper", "energy"}, optional
            Adhesion criterion (default ``"paper"``).

        Returns
        -------
        float
            gamma_c = G_c L^2/K of this equilibrium under ``criterion``.

        Raises
        ------
        ValueError
            If ``criterion`` is neither ``"paper"`` nor ``"energy"``.
        """
        if criterion == "paper":
            return self.gamma_paper
        if criterion == "energy":
            from atl_ocp.analysis.energy_release import gamma_energy  # local: optional heavier module

            return gamma_energy(self)
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")

    @functools.cached_property
    def stability(self) -> Stability:
        """Second-order test (:class:`atl_ocp.analysis.stability.Stability`), computed on demand."""
        from atl_ocp.analysis.stability import loop_stability  # local: optional heavier module

        return loop_stability(self)

    @property
    def stable(self) -> bool | None:
        """Whether the equilibrium is a strict local minimum of the energy (reduced Hessian > 0).

        None when the test is undetermined (``stability.reason`` says why: no KKT
        point of the energy discretisation was found near the loop, e.g. when
        region B is too short for its elements as ``delta -> (1 - tau)/2``).
        """
        return self.stability.stable

    @property
    def min_eigenvalue(self) -> float:
        """Smallest eigenvalue of the reduced Hessian of the discretised energy (NaN when undetermined)."""
        return self.stability.min_eigenvalue

    @functools.cached_property
    def contact(self) -> Contact:
        """Self-contact test (:class:`atl_ocp.analysis.contact.Contact`), computed on demand."""
        from atl_ocp.analysis.contact import self_contact  # local

        return self_contact(self)

    @property
    def physical(self) -> bool:
        """Whether the strip's body is admissible (:func:`atl_ocp.analysis.contact.self_contact`).

        False if a face would have a negative radius (``|u| tau/2 >= 1``), the
        centrelines or faces cross, or two layers' bodies overlap;
        ``contact.violations`` says which, where and by how much.
        """
        return self.contact.physical

    def json_extras(self) -> dict:
        """Keys added to ``atl solve --json``: gamma_energy, stability and self-contact.

        Returns
        -------
        dict
            ``gamma_energy``, ``stable``, ``min_eigenvalue`` and ``physical``.
        """
        return {
            "gamma_energy": self.gamma("energy"),
            "stable": self.stable,  # None (null) when undetermined
            "min_eigenvalue": self.min_eigenvalue if math.isfinite(self.min_eigenvalue) else None,
            "physical": self.physical,
            "contact": self.contact.to_json(),
            "branch": self.branch,
        }

    def summary(self) -> dict:
        """The key numbers as a plain dict (JSON-serialisable).

        Returns
        -------
        dict
            delta, tau, s1, s2, H_C, the curvatures at s1, gamma_paper, energy,
            the certificate (residual, iterations, status, solve time), the
            mesh and the tolerance.
        """
        return {
            "delta": self.delta,
            "tau": self.tau,
            "s1": self.s1,
            "s2": self.s2,
            "H_C": self.H_C,
            "u_A_s1": self.u_A_s1,
            "u_B_s1": self.u_B_s1,
            "gamma_paper": self.gamma_paper,
            "energy": self.energy,
            "residual": self.residual,
            "iterations": self.iterations,
            "status": self.status,
            "solve_time": self.solve_time,
            "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
            "tolerance": {
                "ipopt": self.tolerance.ipopt,
                "constraints": self.tolerance.constraints,
                "residual": self.tolerance.residual,
            },
        }


# ---------------------------------------------------------------------------
# input checks


def max_overlap(tau: float) -> float:
    """Largest overlap accepted for thickness ``tau``: ``(1 - tau)/2``.

    Region B has length exactly ``1 - 2 delta`` (``s_I(s1) = delta`` and the
    ``s_C`` conditions give ``2 delta = 2 s1 + tau theta_A(s1)``), so
    ``delta < 1/2`` is the bare limit. B also has to climb from the inner
    layer (it leaves the end of A) to the outer one (it joins C beside the
    start of A), a radial step of ``tau``; a single layer shorter than that
    step cannot make it, hence ``1 - 2 delta > tau``. Whether a solution
    exists right up to this bound depends on tau (the family can end or
    fold earlier); :func:`solve_loop` then raises :class:`SolveError`.

    Parameters
    ----------
    tau : float
        Thickness t/L.

    Returns
    -------
    float
        ``(1 - tau)/2``; overlaps ``delta`` must lie strictly below it.
    """
    return 0.5 * (1.0 - tau)


def check_inputs(delta: float, tau: float) -> tuple[float, float]:
    """Validate ``delta`` and ``tau``; return them as floats.

    Parameters
    ----------
    delta : float
        Overlap Delta/L, in (0, 1/2) and below :func:`max_overlap` ``(tau)``.
    tau : float
        Thickness t/L, in [0, :data:`TAU_MAX`].

    Returns
    -------
    delta, tau : float
        The validated inputs as floats.

    Raises
    ------
    ValueError
        With a one-line message stating what is allowed.
    TypeError
        If either is not a real number (a string, bytes, bool or array).
    """
    from atl_ocp.solving.loop.inputs import as_real

    tau_f = as_real(tau, "tau")
    if not math.isfinite(tau_f) or not 0.0 <= tau_f <= TAU_MAX:
        raise ValueError(f"tau must be finite and in [0, {TAU_MAX}], got {tau!r}")
    delta_f = as_real(delta, "delta")
    dmax = max_overlap(tau_f)
    if not math.isfinite(delta_f) or not 0.0 < delta_f < 0.5:
        raise ValueError(f"delta must be finite and in the open interval (0, 0.5), got {delta!r}")
    if delta_f >= dmax:
        raise ValueError(
            f"delta must be below {dmax:.6g}, the largest overlap a strip of thickness tau={tau_f:g} allows "
            f"((1 - tau)/2: region B, of length 1 - 2 delta, must exceed the thickness), got {delta_f:g}"
        )
    return delta_f, tau_f


# ---------------------------------------------------------------------------
# guesses


def _sample_fields(problem: LoopProblem, w: np.ndarray, tau: float, samples: int):
    ix = problem.index
    s1, s2, H_C = float(w[ix.s1]), float(w[ix.s2]), float(w[ix.H_C])
    xi = np.linspace(0.0, 1.0, samples)
    zA, _ = problem.A.interpolate(w, xi)
    zB, _ = problem.B.interpolate(w, xi)
    xA, yA, thA, n1A, n3A, uA, sC, _sI = zA.T
    A = RegionFields(s1 * xi, xA, yA, thA, uA, n1A, n3A, model.mbar(uA, tau, H_C))
    xB, yB, thB, n1B, n3B, uB = zB.T
    B = RegionFields(s1 + (s2 - s1) * xi, xB, yB, thB, uB, n1B, n3B, uB.copy())
    xC, yC = model.position_C(xA, yA, thA, tau)
    uC = model.curvature_C(uA, tau)
    n1C, n3C = model.force_C(uA, n1A, tau, H_C)
    C = RegionFields(sC, xC, yC, thA.copy(), uC, n1C, n3C, uC.copy())
    return A, B, C


# ---------------------------------------------------------------------------
# solving
