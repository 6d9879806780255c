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
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.solution import Solution
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems.loop import LoopProblem, loop_problem
from atl_ocp.solving.loop.checks import TAU_MAX, SolveError, check_inputs, max_overlap  # noqa: F401  (their home)

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.analysis.contact import Contact
    from atl_ocp.analysis.stability import Stability

__all__ = ["LoopSolution", "RegionFields", "SolveError", "Tolerance", "check_inputs", "max_overlap", "TAU_MAX",
           "DEFAULT_MESH"]

#: Mesh used when none is given.
DEFAULT_MESH = Mesh()

Criterion = Literal["paper", "energy"]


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
class LoopSolution(Solution):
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
        fields = sample_fields(loop_problem(self.mesh), self.w, self.tau, self.samples)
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

    def transcription(self) -> LoopProblem:
        """The loop problem on this solution's mesh (:meth:`~atl_ocp.ocp.solution.Solution.value` reads it)."""
        return loop_problem(self.mesh)

    def parameter_values(self) -> tuple[float, float]:
        """``(delta, tau)``."""
        return (self.delta, self.tau)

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
            gamma_c = G_c L^2/D of this equilibrium under ``criterion``.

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
# guesses


def sample_fields(problem: LoopProblem, w: np.ndarray, tau: float, samples: int):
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


def loop_start(sol: LoopSolution):
    """A loop solution as the start (:class:`~atl_ocp.ocp.solve.Solved`) of :func:`~atl_ocp.ocp.engine.follow` on the loop problem."""
    from atl_ocp.ocp.solve import Solved

    return Solved(np.asarray(sol.w), (float(sol.delta), float(sol.tau)), float(sol.residual), "", sol.status,
                  int(sol.iterations), sol.tolerance)
