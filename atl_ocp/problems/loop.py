"""The adhesive tape loop declared on the problem layer: phases A and B, s1, s2, H_C, the 17 conditions.

The paper's BVP (Suryanarayanan, Croll & Singh, "Adhesive tape loops",
arXiv:2512.15203, eq. ``bvp``): region A (the inner layer of the overlap,
carrying the equivalent rod of A and C) on ``[0, s1]`` and region B (the
single layer) on ``[s1, s2]``; the free boundaries ``s1, s2`` and the
Hamiltonian ``H_C`` of region C are unknown scalars; the overlap ``delta``
and thickness ``tau`` are parameters. :data:`LOOP` is the declaration;
:class:`LoopProblem` is its transcription on one mesh with the loop's names
for the index maps (``A``, ``B``, ``index.s1`` ...). Decision vector
``w = [A block | B block | s1, s2, H_C]``, parameters ``p = [delta, tau]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.declaration import FreeBoundaryProblem, Phase
from atl_ocp.ocp.transcription import IPOPT_DEFAULTS, Transcription
from atl_ocp.physics import loop as model

__all__ = ["LOOP", "LoopProblem", "loop_problem", "BC_NAMES", "IPOPT_DEFAULTS", "loop_conditions"]


def loop_conditions(a0, a1, b0, b1, s1, s2, H_C, delta, tau) -> list:
    """The 17 boundary and junction conditions of the loop, in the order of :data:`BC_NAMES`.

    Parameters
    ----------
    a0, a1 : sequence of expressions
        Region A's states (:data:`~atl_ocp.physics.loop.STATES_A`) at its start and end.
    b0, b1 : sequence of expressions
        Region B's states (:data:`~atl_ocp.physics.loop.STATES_B`) at its start and end.
    s1, s2, H_C, delta, tau : expressions
        Free boundaries, Hamiltonian of C, overlap and thickness.

    Returns
    -------
    list of (str, expression)
        Name and residual of each condition.
    """
    return [
        ("x_A(0) = 0", a0[0]),
        ("y_A(0) = 0", a0[1]),
        ("theta_A(0) = 0", a0[2]),
        ("[x]_s1 = 0", a1[0] - b0[0]),
        ("[y]_s1 = 0", a1[1] - b0[1]),
        ("[theta]_s1 = 0", a1[2] - b0[2]),
        ("[n1]_s1 = 0", a1[3] - b0[3]),
        ("[n3]_s1 = 0", a1[4] - b0[4]),
        ("mbar(u_A(s1)) = u_B(s1)", model.mbar(a1[5], tau, H_C) - b0[5]),
        ("x_B(s2) = -tau", b1[0] + tau),
        ("y_B(s2) = 0", b1[1]),
        ("theta_B(s2) = 2 pi", b1[2] - 2 * math.pi),
        ("s_C(0) = s2", a0[6] - s2),
        ("s_C(s1) = 1", a1[6] - 1.0),
        ("s_I(0) = 0", a0[7]),
        ("s_I(s1) = delta", a1[7] - delta),
        ("H_C = n3_B(s2) + u_B(s2)^2/2", H_C - model.hamiltonian_B(b1[4], b1[5])),
    ]


#: Names of the 17 boundary and junction conditions, in order.
BC_NAMES: tuple[str, ...] = tuple(name for name, _ in loop_conditions(*([0.0] * 8,) * 4, 0.0, 0.0, 0.0, 0.0, 0.0))


def _conditions(ends, q, p) -> list:
    return loop_conditions(ends.A.start, ends.A.end, ends.B.start, ends.B.end, q.s1, q.s2, q.H_C, p.delta, p.tau)


def _guess(tr: Transcription, p) -> np.ndarray:
    return circle_guess(tr, float(p[0]), float(p[1]))


def _admissible(tr: Transcription, w: np.ndarray, p) -> str:
    s1, s2 = w[tr.scalar["s1"]], w[tr.scalar["s2"]]
    if not (0.0 < s1 < s2 < 1.0):
        return f"free boundaries out of order (s1={s1:.6g}, s2={s2:.6g})"
    if not (0.0 < p[0] < 0.5):
        return f"delta={p[0]:.6g} left (0, 1/2)"
    return ""


#: The loop's declaration: phases A (equivalent rod on [0, s1]) and B (single layer on [s1, s2]).
LOOP = FreeBoundaryProblem(
    name="loop",
    phases=(
        Phase("A", model.STATES_A, lambda z, q, p: model.rhs_A(z, p.tau, lib=ca), lambda q, p: q.s1),
        Phase("B", model.STATES_B, lambda z, q, p: model.rhs_B(z, lib=ca), lambda q, p: q.s2 - q.s1),
    ),
    unknowns=("s1", "s2", "H_C"),
    parameters=("delta", "tau"),
    conditions=_conditions,
    guess=_guess,
    admissible=_admissible,
    cache_key="loop",
    sources=("atl_ocp.problems.loop", "atl_ocp.physics.loop"),
)


@dataclass(frozen=True)
class ParamIndex:
    """Positions of the global unknowns in the decision vector.

    Parameters
    ----------
    s1, s2 : int
        Positions of the free boundaries s1 and s2.
    H_C : int
        Position of the Hamiltonian H_C of region C.
    """

    s1: int
    s2: int
    H_C: int


class LoopProblem(Transcription):
    """The loop's :class:`~atl_ocp.ocp.transcription.Transcription` on one mesh, with the loop's names.

    Parameters
    ----------
    mesh : Mesh
        Discretisation of both phases.

    Attributes
    ----------
    A, B : PhaseGrid
        Index maps of the two phases.
    index : ParamIndex
        Positions of s1, s2 and H_C.

    See Also
    --------
    loop_problem : cached constructor.
    """

    def __init__(self, mesh: Mesh) -> None:
        super().__init__(LOOP, mesh)
        self.A, self.B = self.phases["A"], self.phases["B"]
        self.index = ParamIndex(**self.scalar)
        assert self.condition_names == BC_NAMES

    @staticmethod
    def conditions(a0, a1, b0, b1, s1, s2, H_C, delta, tau) -> list:
        """The 17 residuals of :data:`BC_NAMES` (see :func:`loop_conditions`)."""
        return [e for _, e in loop_conditions(a0, a1, b0, b1, s1, s2, H_C, delta, tau)]

    @property
    def newton_step(self) -> ca.Function:
        """One certified Newton step with the tangent ``dw/d delta`` (:meth:`~atl_ocp.ocp.transcription.Transcription.step_function`)."""
        return self.step_function(0, tangent=True)

    @property
    def newton_step_full(self) -> ca.Function:
        """:attr:`newton_step` on the full system (every state a collocation unknown), for comparison."""
        return self.full_step_function(0)


def circle_guess(problem: Transcription, delta: float, tau: float) -> np.ndarray:
    """A circle-like initial guess: one circle of circumference ``1 - delta``.

    Parameters
    ----------
    problem : LoopProblem
        The discretised BVP the guess is for.
    delta : float
        Overlap.
    tau : float
        Thickness.

    Returns
    -------
    ndarray, shape (problem.n,)
        Decision vector: states of regions A and B at the mesh points, s1, s2 and H_C.
    """
    u0 = 2 * math.pi / (1 - delta)
    s1 = delta / (1 + 0.5 * tau * u0)
    s2 = 1 - s1 * (1 + tau * u0)
    w = np.zeros(problem.n)
    for ph, s_start, s_len in ((problem.phases["A"], 0.0, s1), (problem.phases["B"], s1, s2 - s1)):
        xi = ph.xi_points()
        s = s_start + s_len * xi
        th = u0 * s
        R = 1 / u0
        z = np.zeros((len(xi), ph.nx))
        z[:, 0] = R * (1 - np.cos(th))
        z[:, 1] = R * np.sin(th)
        z[:, 2] = th
        z[:, 5] = u0
        if ph.nx == 8:
            z[:, 6] = s2 + s * (1 + tau * u0)
            z[:, 7] = s * (1 + 0.5 * tau * u0)
        w[ph.block] = z.ravel()
    w[problem.scalar["s1"]] = s1
    w[problem.scalar["s2"]] = s2
    w[problem.scalar["H_C"]] = 0.5 * u0 * u0
    return w


@lru_cache(maxsize=16)
def loop_problem(mesh: Mesh) -> LoopProblem:
    """The :class:`LoopProblem` of ``mesh``, built once and cached.

    Parameters
    ----------
    mesh : Mesh
        Discretisation (hashable; up to 16 meshes are cached).

    Returns
    -------
    LoopProblem
        The transcribed problem, shared by all callers with an equal mesh.
    """
    return LoopProblem(mesh)
