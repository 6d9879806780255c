"""Direct collocation of one phase on a normalised interval.

A phase is an ODE ``dz/ds = f(z)`` on ``s in [s_start, s_start + length]``
written on ``xi in [0, 1]`` with ``s = s_start + length * xi``; ``length`` is a
decision variable (a free boundary). The interval [0, 1] is cut into ``N``
equal intervals; on each the state is a polynomial of degree ``d`` through the
interval's start point and ``d`` collocation points (Gauss-Legendre or
Gauss-Radau roots). The physics never sees this module's grid.

Layout of a phase's block of the decision vector: the states at the points
``p = k (d + 1) + j`` (interval ``k``, local point ``j``; ``j = 0`` is the
interval start) and a final point ``p = N (d + 1)`` holding the end state, each
point a contiguous group of ``nx`` values. :meth:`PhaseGrid.point` gives the
slice of a point, so no code strides through the vector by hand.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Literal, Sequence

import numpy as np

if TYPE_CHECKING:
    import casadi as ca

__all__ = ["Mesh", "PhaseGrid", "lagrange_basis", "check_grid"]


#: Largest number of intervals of any Mesh (the solvers accept fewer: MAX_INTERVALS of atl_ocp.solving.loop.inputs).
MESH_MAX_INTERVALS = 10_000


@dataclass(frozen=True)
class Mesh:
    """Discretisation of each phase.

    Parameters
    ----------
    intervals : int
        Number ``N`` of equal intervals per phase on xi in [0, 1].
    degree : int
        Polynomial degree ``d`` (number of collocation points per interval).
    scheme : {"legendre", "radau"}
        Collocation roots. Gauss-Legendre is superconvergent of order ``2 d``
        at the mesh points, Radau IIA of order ``2 d - 1``.

    Raises
    ------
    ValueError
        If ``intervals`` is not an integer in [1, 10000], ``degree`` not an integer
        in [1, 9] or ``scheme`` not one of the two names.
    """

    intervals: int = 12
    degree: int = 5
    scheme: Literal["legendre", "radau"] = "legendre"

    def __post_init__(self) -> None:
        if isinstance(self.intervals, bool) or not isinstance(self.intervals, (int, np.integer)) \
                or not 1 <= self.intervals <= MESH_MAX_INTERVALS:  # its NLP's memory grows with it
            raise ValueError(f"Mesh.intervals must be an integer in [1, {MESH_MAX_INTERVALS}], got {self.intervals!r}")
        if isinstance(self.degree, bool) or not isinstance(self.degree, (int, np.integer)) or not 1 <= self.degree <= 9:
            raise ValueError(f"Mesh.degree must be an integer in [1, 9] (CasADi's collocation points), got {self.degree!r}")
        if self.scheme not in ("legendre", "radau"):
            raise ValueError(f"Mesh.scheme must be 'legendre' or 'radau', got {self.scheme!r}")

    @property
    def order(self) -> int:
        """Expected order of convergence of mesh-point values and parameters."""
        return 2 * self.degree if self.scheme == "legendre" else 2 * self.degree - 1

    def refined(self, factor: int = 2) -> "Mesh":
        """The same mesh with ``factor`` times as many intervals.

        Parameters
        ----------
        factor : int
            Multiplier of the number of intervals.

        Returns
        -------
        Mesh
            Mesh with ``intervals * factor`` intervals, same degree and scheme.
        """
        return Mesh(self.intervals * factor, self.degree, self.scheme)


def check_grid(mesh: Mesh) -> np.ndarray:
    """Points of the fine-grid certificate: ``2 d + 2`` per interval, offset from every collocation node.

    Parameters
    ----------
    mesh : Mesh
        Discretisation.

    Returns
    -------
    ndarray, shape (N (2 d + 2),)
        xi in (0, 1), increasing; none is a mesh or collocation point.
    """
    m = 2 * mesh.degree + 2
    t = (np.arange(m) + 0.5) / m
    N = mesh.intervals
    return ((np.arange(N)[:, None] + t[None, :]) / N).ravel()


def collocation_roots(degree: int, scheme: str) -> np.ndarray:
    """Collocation roots on (0, 1]: Gauss-Legendre, or Radau IIA (right end included).

    Parameters
    ----------
    degree : int
        Number of roots ``d``.
    scheme : {"legendre", "radau"}
        Family of roots.

    Returns
    -------
    ndarray, shape (degree,)
        The roots in increasing order.
    """
    import casadi as ca

    return np.array(ca.collocation_points(int(degree), scheme), dtype=float)


def lagrange_basis(nodes: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and first derivatives of the Lagrange basis on ``nodes`` at ``t``.

    Parameters
    ----------
    nodes : ndarray, shape (m,)
        Distinct interpolation nodes.
    t : ndarray or float
        Evaluation points.

    Returns
    -------
    L, dL : ndarray, shape (len(t), len(nodes))
        ``L[i, j]`` is basis ``j`` at ``t[i]``, ``dL[i, j]`` its derivative.
    """
    nodes = np.asarray(nodes, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = len(nodes)
    L = np.ones((len(t), m))
    dL = np.zeros((len(t), m))
    for j in range(m):
        others = [nodes[k] for k in range(m) if k != j]
        denom = np.prod([nodes[j] - o for o in others]) if others else 1.0
        factors = np.array([t - o for o in others]) if others else np.ones((0, len(t)))
        L[:, j] = np.prod(factors, axis=0) / denom if others else 1.0
        acc = np.zeros(len(t))
        for i in range(len(others)):
            prod = np.ones(len(t))
            for k in range(len(others)):
                if k != i:
                    prod = prod * factors[k]
            acc += prod
        dL[:, j] = acc / denom
    return L, dL


class PhaseGrid:
    """Index map and collocation matrices of one phase.

    Parameters
    ----------
    name : str
        Phase name (``"A"`` or ``"B"``), used in messages.
    nx : int
        Number of states.
    mesh : Mesh
        Discretisation.
    offset : int
        Position of this phase's block in the decision vector.
    """

    def __init__(self, name: str, nx: int, mesh: Mesh, offset: int = 0) -> None:
        self.name = name
        self.nx = nx
        self.mesh = mesh
        self.offset = offset
        d = mesh.degree
        self.roots = collocation_roots(d, mesh.scheme)
        self.nodes = np.concatenate([[0.0], self.roots])
        _, dL = lagrange_basis(self.nodes, self.roots)
        #: C[r, j]: derivative at root j of basis r (on the unit interval)
        self.C = dL.T.copy()
        L1, _ = lagrange_basis(self.nodes, np.array([1.0]))
        #: D[r]: value at the interval end of basis r
        self.D = L1[0].copy()
        #: quadrature weights at the roots
        self.weights = self._quadrature_weights()
        self.n_points = mesh.intervals * (d + 1) + 1
        self.size = self.n_points * nx
        self._interp_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def _quadrature_weights(self) -> np.ndarray:
        # integrate the Lagrange basis on the roots exactly with a fine Gauss rule
        x, w = np.polynomial.legendre.leggauss(2 * self.mesh.degree + 2)
        t = 0.5 * (x + 1.0)
        L, _ = lagrange_basis(self.roots, t)
        return 0.5 * (w @ L)

    # --- index maps -----------------------------------------------------
    def point(self, k: int, j: int) -> slice:
        """Slice of point ``j`` (0 = start, 1..d = roots) of interval ``k``.

        Parameters
        ----------
        k : int
            Interval, 0..N-1 (``k = N`` with ``j = 0`` is the final point).
        j : int
            Local point, 0 (interval start) to d.

        Returns
        -------
        slice
            The ``nx`` entries of that point in the decision vector.
        """
        p = k * (self.mesh.degree + 1) + j
        start = self.offset + p * self.nx
        return slice(start, start + self.nx)

    @property
    def first(self) -> slice:
        """Slice of the phase's initial state (xi = 0)."""
        return self.point(0, 0)

    @property
    def last(self) -> slice:
        """Slice of the phase's final state (xi = 1)."""
        start = self.offset + (self.n_points - 1) * self.nx
        return slice(start, start + self.nx)

    @property
    def block(self) -> slice:
        """Slice of the whole phase block."""
        return slice(self.offset, self.offset + self.size)

    def xi_points(self) -> np.ndarray:
        """xi of every stored point, in storage order.

        Returns
        -------
        ndarray, shape (n_points,)
            xi in [0, 1] of each stored point.
        """
        N, h = self.mesh.intervals, 1.0 / self.mesh.intervals
        xs = [(k + t) * h for k in range(N) for t in self.nodes]
        xs.append(1.0)
        return np.array(xs)

    # --- transcription ----------------------------------------------------
    def constraints(
        self,
        w: ca.SX | ca.MX,
        length: ca.SX | ca.MX | float,
        rhs: Callable[[Sequence], Sequence],
        vertcat: Callable,
    ) -> list:
        """Collocation defects and continuity conditions of the phase.

        Parameters
        ----------
        w : CasADi SX/MX vector
            The full decision vector.
        length : expression
            Length of the phase in arc length (ds = length dxi).
        rhs : callable
            ``rhs(z) -> list`` of ``dz/ds``.
        vertcat : callable
            ``casadi.vertcat``.

        Returns
        -------
        list of expressions
            Defects ``(dz/dxi)/N - length f(z) / N`` scaled to be O(length f)
            per unit xi, and the continuity conditions between intervals.
        """
        N, d = self.mesh.intervals, self.mesh.degree
        h = 1.0 / N
        out = []
        for k in range(N):
            Z = [w[self.point(k, j)] for j in range(d + 1)]
            for j in range(1, d + 1):
                dz = sum(Z[r] * float(self.C[r, j - 1]) for r in range(d + 1))
                out.append(dz / h - length * vertcat(*rhs(Z[j])))
            end = sum(Z[r] * float(self.D[r]) for r in range(d + 1))
            nxt = w[self.point(k + 1, 0)] if k + 1 < N else w[self.last]
            out.append(nxt - end)
        return out

    # --- evaluation of a solution ----------------------------------------
    def values(self, w: np.ndarray) -> np.ndarray:
        """States at every stored point.

        Parameters
        ----------
        w : ndarray
            The full decision vector.

        Returns
        -------
        ndarray, shape (n_points, nx)
            States of this phase, one row per stored point.
        """
        return np.asarray(w[self.block], dtype=float).reshape(self.n_points, self.nx)

    def interpolate(self, w: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Collocation polynomial and its xi-derivative at ``xi``.

        Parameters
        ----------
        w : ndarray
            The full decision vector.
        xi : ndarray or float
            Evaluation points (clipped to [0, 1]).

        Returns
        -------
        z, dz_dxi : ndarray, shape (len(xi), nx)
            State and its derivative with respect to xi.
        """
        xi = np.clip(np.atleast_1d(np.asarray(xi, dtype=float)), 0.0, 1.0)
        M, dM = self._interpolation_matrices(xi)
        vals = self.values(w)
        return M @ vals, dM @ vals

    def _interpolation_matrices(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dense maps from the stored point values to values and xi-derivatives at ``xi``.

        Cached per grid (the check and sampling grids are reused for every solution).
        """
        key = xi.tobytes()
        hit = self._interp_cache.get(key)
        if hit is not None:
            return hit
        N, d = self.mesh.intervals, self.mesh.degree
        k = np.minimum((xi * N).astype(int), N - 1)
        t = xi * N - k
        L, dL = lagrange_basis(self.nodes, t)
        M = np.zeros((len(xi), self.n_points))
        dM = np.zeros((len(xi), self.n_points))
        cols = k[:, None] * (d + 1) + np.arange(d + 1)[None, :]
        rows = np.repeat(np.arange(len(xi))[:, None], d + 1, axis=1)
        M[rows, cols] = L
        dM[rows, cols] = dL * N
        if len(self._interp_cache) >= 16:
            self._interp_cache.pop(next(iter(self._interp_cache)))
        self._interp_cache[key] = (M, dM)
        return M, dM

    def quadrature(self, w: np.ndarray, integrand: Callable[[np.ndarray], np.ndarray]) -> float:
        """Integral over xi in [0, 1] of ``integrand(z)`` by the collocation quadrature.

        Parameters
        ----------
        w : ndarray
            The full decision vector.
        integrand : callable
            Takes the states at the roots, an array of shape (n, nx), and
            returns shape (n,).

        Returns
        -------
        float
            The integral with respect to xi (multiply by the phase length
            for the integral in arc length).
        """
        N, d = self.mesh.intervals, self.mesh.degree
        vals = self.values(w)[:-1].reshape(N, d + 1, self.nx)[:, 1:, :]  # the roots of each interval
        f = np.asarray(integrand(vals.reshape(N * d, self.nx)), dtype=float).reshape(N, d)
        return float(np.sum(f @ self.weights)) / N
