"""The discretised energy of the loop: layout, constraints and the CasADi functions (:class:`EnergyProblem`).

See :mod:`atl_ocp.analysis.energy` for the discretisation and the minimiser.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from types import ModuleType
    from typing import Callable

__all__ = ["CONSTRAINT_NAMES", "DEFAULT_ELEMENTS", "FRONTS", "IPOPT_OPTIONS", "EnergyLayout", "EnergyProblem",
           "energy_problem"]

#: Elements per region (A and B each) used when none is given.
DEFAULT_ELEMENTS = 200

#: What the overlap constraint holds fixed: the interface length ``s1 + tau theta_A(s1)/2``
#: (the model's definition of delta) or the inner layer's length ``s1`` (diagnostic).
FRONTS: tuple[str, ...] = ("interface", "inner")

#: Names of the equality constraints, in order.
CONSTRAINT_NAMES: tuple[str, ...] = (
    "x_B(s2) = -tau",
    "y_B(s2) = 0",
    "s1 + s2 + tau theta_A(s1) = 1",
    "s1 + tau theta_A(s1)/2 = delta",
)

#: IPOPT options of the minimiser.
IPOPT_OPTIONS: dict = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-12,
    "constr_viol_tol": 1e-12,
    "acceptable_tol": 1e-10,
    "acceptable_iter": 5,
    "max_iter": 500,
    "mu_strategy": "adaptive",
}


@dataclass(frozen=True)
class EnergyLayout:
    """Named positions in the minimiser's decision vector.

    ``x = [theta_A(nodes 1..n_A) | theta_B(interior nodes 1..n_B-1) | s1 | s2]``;
    ``theta_A(0) = 0`` and ``theta_B(s2) = 2 pi`` are constants, and B's node 0
    is A's node ``n_A``.

    Parameters
    ----------
    n_A, n_B : int
        Number of elements on A and on B.
    """

    n_A: int
    n_B: int

    @property
    def theta_A(self) -> slice:
        """Nodes 1..n_A of A (node n_A sits at s1)."""
        return slice(0, self.n_A)

    @property
    def theta_B(self) -> slice:
        """Interior nodes 1..n_B - 1 of B."""
        return slice(self.n_A, self.n_A + self.n_B - 1)

    @property
    def s1(self) -> int:
        """Position of the free boundary s1."""
        return self.n_A + self.n_B - 1

    @property
    def s2(self) -> int:
        """Position of the free boundary s2."""
        return self.n_A + self.n_B

    @property
    def size(self) -> int:
        """Length of the decision vector."""
        return self.n_A + self.n_B + 1

    def nodes(
        self, x: np.ndarray | ca.SX, *, lib: ModuleType = np
    ) -> tuple[np.ndarray, np.ndarray] | tuple[ca.SX, ca.SX]:
        """Full nodal angle vectors of A (n_A + 1) and B (n_B + 1).

        Parameters
        ----------
        x : ndarray or casadi.SX, shape (size,)
            Decision vector.
        lib : module
            ``numpy`` for numbers, ``casadi`` for a symbolic ``x``.

        Returns
        -------
        theta_A, theta_B : ndarray or casadi.SX
            Angle at every node of A (from s = 0 to s1) and of B (from s1 to
            s2), the constant end values included.
        """
        thA_in = x[self.theta_A]
        thB_in = x[self.theta_B]
        if lib is np:
            thA = np.concatenate([[0.0], np.asarray(thA_in, dtype=float)])
            thB = np.concatenate([[thA[-1]], np.asarray(thB_in, dtype=float), [2 * math.pi]])
            return thA, thB
        thA = ca.vertcat(0, thA_in)
        thB = ca.vertcat(thA_in[self.n_A - 1], thB_in, 2 * math.pi)
        return thA, thB


def _trapezoid_increments(theta, h):
    """Displacement over a region by the trapezoid rule on its nodes (symbolic): (dx, dy)."""
    m = theta.shape[0]
    sn, cs = ca.sin(theta), ca.cos(theta)
    dx = h * (0.5 * sn[0] + 0.5 * sn[m - 1] + ca.sum1(sn[1 : m - 1]))
    dy = h * (0.5 * cs[0] + 0.5 * cs[m - 1] + ca.sum1(cs[1 : m - 1]))
    return dx, dy


def _energy_terms(thA, thB, s1, s2, tau, n_A, n_B):
    """Symbolic energy of A (with C) and of B by the midpoint rule on elements."""
    hA = s1 / n_A
    hB = (s2 - s1) / n_B
    uA = (thA[1:] - thA[:-1]) / hA
    uB = (thB[1:] - thB[:-1]) / hB
    eA = hA * ca.sum1(0.5 * uA**2 + 0.5 * uA**2 / (1 + tau * uA))
    eB = hB * ca.sum1(0.5 * uB**2)
    return eA, eB


class EnergyProblem:
    """The discretised energy minimisation for ``n_A`` and ``n_B`` elements.

    Parameters
    ----------
    n_A, n_B : int
        Number of elements on A and on B.
    front : {"interface", "inner"}
        What the overlap constraint holds fixed (see :data:`FRONTS`).

    Attributes
    ----------
    front : str
        The ``front`` given.
    layout : EnergyLayout
        Positions in the decision vector.
    solver : casadi.Function
        IPOPT instance, parameters ``p = [delta, tau]``.
    f, g : casadi.Function
        Energy ``f(x, p)`` and constraints ``g(x, p)`` (see :data:`CONSTRAINT_NAMES`).
    lagrangian_p : casadi.Function
        ``(x, lam, p) -> d(f + lam^T g)/dp``: the sensitivities of the minimum.
    kkt : casadi.Function
        ``(x, lam, p) -> (F, dF/d(x, lam))`` with ``F = [grad_x L; g]``.
    hess_jac : casadi.Function
        ``(x, lam, p) -> (hess_x L, jac_x g)``.

    Raises
    ------
    ValueError
        If ``front`` is not one of :data:`FRONTS`.
    """

    def __init__(self, n_A: int, n_B: int, front: str = "interface") -> None:
        if front not in FRONTS:
            raise ValueError(f"front must be one of {FRONTS}, got {front!r}")
        from atl_ocp.ocp.cache import FunctionSet, source_fingerprint

        self.front = front
        self.layout = EnergyLayout(n_A, n_B)
        self._graph = None
        self._set = FunctionSet(f"the energy minimisation with {n_A} + {n_B} elements",
                                {"energy": [n_A, n_B, front],
                                 "sources": source_fingerprint((__name__,))})

    def _symbolic(self) -> dict:
        """The SX graph of the energy, constraints and Lagrangian (built once, only when a function is built)."""
        if self._graph is None:
            lay = self.layout
            n_A, n_B = lay.n_A, lay.n_B
            x = ca.SX.sym("x", lay.size)
            p = ca.SX.sym("p", 2)
            lam = ca.SX.sym("lam", len(CONSTRAINT_NAMES))
            tau = p[1]
            s1, s2 = x[lay.s1], x[lay.s2]
            thA, thB = lay.nodes(x, lib=ca)
            eA, eB = _energy_terms(thA, thB, s1, s2, tau, n_A, n_B)
            f = eA + eB
            dxA, dyA = _trapezoid_increments(thA, s1 / n_A)
            dxB, dyB = _trapezoid_increments(thB, (s2 - s1) / n_B)
            th1 = thA[n_A]
            held = s1 + 0.5 * tau * th1 if self.front == "interface" else s1
            g = ca.vertcat(dxA + dxB + tau, dyA + dyB, s1 + s2 + tau * th1 - 1, held - p[0])
            assert g.numel() == len(CONSTRAINT_NAMES)
            L = f + ca.dot(lam, g)
            self._graph = dict(x=x, p=p, lam=lam, f=f, eA=eA, eB=eB, g=g, L=L,
                               F=ca.vertcat(ca.gradient(L, x), g), z=ca.vertcat(x, lam))
        return self._graph

    @property
    def f(self) -> ca.Function:
        """Energy ``f(x, p) -> (f, eA, eB)``."""
        def build():
            G = self._symbolic()
            return ca.Function("f", [G["x"], G["p"]], [G["f"], G["eA"], G["eB"]], ["x", "p"], ["f", "eA", "eB"])

        return self._set.get("f", build)

    @property
    def g(self) -> ca.Function:
        """Constraints ``g(x, p)`` (see :data:`CONSTRAINT_NAMES`)."""
        def build():
            G = self._symbolic()
            return ca.Function("g", [G["x"], G["p"]], [G["g"]], ["x", "p"], ["g"])

        return self._set.get("g", build)

    @property
    def lagrangian_p(self) -> ca.Function:
        """``(x, lam, p) -> d(f + lam^T g)/dp``."""
        def build():
            G = self._symbolic()
            return ca.Function("Lp", [G["x"], G["lam"], G["p"]], [ca.gradient(G["L"], G["p"])],
                               ["x", "lam", "p"], ["Lp"])

        return self._set.get("Lp", build)

    @property
    def kkt(self) -> ca.Function:
        """``(x, lam, p) -> (F, dF/d(x, lam))`` with ``F = [grad_x L; g]``."""
        def build():
            G = self._symbolic()
            return ca.Function("kkt", [G["x"], G["lam"], G["p"]], [G["F"], ca.jacobian(G["F"], G["z"])],
                               ["x", "lam", "p"], ["F", "J"])

        return self._set.get("kkt", build)

    @property
    def hess_jac(self) -> ca.Function:
        """``(x, lam, p) -> (hess_x L, jac_x g)``."""
        def build():
            G = self._symbolic()
            return ca.Function("hj", [G["x"], G["lam"], G["p"]], [ca.hessian(G["L"], G["x"])[0],
                                                                    ca.jacobian(G["g"], G["x"])],
                               ["x", "lam", "p"], ["H", "Jg"])

        return self._set.get("hj", build)

    @property
    def solver(self) -> ca.Function:
        """IPOPT instance, parameters ``p = [delta, tau]``."""
        def build():
            G = self._symbolic()
            nlp = {"x": G["x"], "p": G["p"], "f": G["f"], "g": G["g"]}
            return ca.nlpsol("atl_energy", "ipopt", nlp,
                             {"ipopt": dict(IPOPT_OPTIONS), "print_time": False, "error_on_fail": False})

        return self._set.get("atl_energy", build)

    def initial_guess(self, delta: float, tau: float) -> np.ndarray:
        """A circle of circumference ``1 - delta`` cut at s1 and s2 (no other input).

        Parameters
        ----------
        delta : float
            Overlap.
        tau : float
            Thickness.

        Returns
        -------
        ndarray, shape (layout.size,)
            Decision vector of the circle.
        """
        lay = self.layout
        u0 = 2 * math.pi / (1 - delta)
        s1 = delta / (1 + 0.5 * tau * u0)
        s2 = 1 - s1 * (1 + tau * u0)
        x = np.zeros(lay.size)
        sA = s1 * np.arange(1, lay.n_A + 1) / lay.n_A
        sB = s1 + (s2 - s1) * np.arange(1, lay.n_B) / lay.n_B
        x[lay.theta_A] = u0 * sA
        x[lay.theta_B] = u0 * sB
        x[lay.s1] = s1
        x[lay.s2] = s2
        return x

    def from_profile(
        self, s1: float, s2: float, theta_of_s: Callable[[np.ndarray], np.ndarray]
    ) -> np.ndarray:
        """Decision vector sampling ``theta_of_s(s)`` at this problem's nodes.

        Parameters
        ----------
        s1, s2 : float
            Free boundaries.
        theta_of_s : callable
            Tangent angle as a function of arc length, vectorised over an
            array of ``s`` in (0, s2).

        Returns
        -------
        ndarray, shape (layout.size,)
            Decision vector (e.g. a warm start from a BVP solution).
        """
        lay = self.layout
        x = np.zeros(lay.size)
        x[lay.theta_A] = theta_of_s(s1 * np.arange(1, lay.n_A + 1) / lay.n_A)
        x[lay.theta_B] = theta_of_s(s1 + (s2 - s1) * np.arange(1, lay.n_B) / lay.n_B)
        x[lay.s1] = s1
        x[lay.s2] = s2
        return x


@lru_cache(maxsize=8)
def energy_problem(n_A: int, n_B: int | None = None, front: str = "interface") -> EnergyProblem:
    """The :class:`EnergyProblem` with ``n_A`` (and ``n_B``, default ``n_A``) elements, cached.

    Parameters
    ----------
    n_A : int
        Elements on A.
    n_B : int or None
        Elements on B; ``None`` for ``n_A``.
    front : {"interface", "inner"}
        What the overlap constraint holds fixed.

    Returns
    -------
    EnergyProblem
        The problem, built once per argument set (up to 8 are cached).

    Raises
    ------
    ValueError
        If ``front`` is not one of :data:`FRONTS`.
    """
    return EnergyProblem(int(n_A), int(n_B if n_B is not None else n_A), front)
