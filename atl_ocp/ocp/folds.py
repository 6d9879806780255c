"""A fold continued in two parameters: the minimally extended system.

At a fold of the family ``g(w, p) = 0`` in parameter ``p_k`` the Jacobian
``J = dg/dw`` is singular. With fixed vectors ``b`` and ``c`` (approximate
left and right null vectors of ``J``) the bordered system

    [ J    b ] [ v ]   [ 0 ]
    [ c^T  0 ] [ G ] = [ 1 ]

defines a scalar ``G(w, p)`` that vanishes exactly where ``J`` is singular
(Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria*,
SIAM 2000, ch. 4; the same test function as MATCONT's and AUTO-07p's
two-parameter fold continuation). The fold curve is the solution set of the
``n + 1`` equations ``g = 0, G = 0`` in the ``n + 2`` unknowns
``(w, p_k, p_j)`` (:class:`FoldSystem`); the engine's pseudo-arclength
method (:mod:`atl_ocp.ocp.engine`, the one stepping loop and corrector)
follows it, so it passes turning points in either parameter. The derivative of ``G`` is
``dG/dz = -psi^T (dJ/dz) v`` with ``psi`` from the transposed bordered
system, one Hessian-vector product evaluated by CasADi. ``b`` and ``c`` are
refreshed to the current null vectors after every accepted step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import casadi as ca
import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from atl_ocp.ocp.arclength import Arclength, correct, scaled_weights, tangent as arc_tangent
from atl_ocp.ocp.engine import ContinuationOptions, run
from atl_ocp.ocp.newton import check_finite
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription

__all__ = ["FoldCurve", "FoldSystem", "fold_curve", "fold_test_function"]


def _second_derivative(tr: Transcription) -> ca.Function:
    """``(w, p, v, psi) -> d(psi^T J(w, p) v)/d(w, p)`` (one of the transcription's compiled functions)."""
    def build() -> ca.Function:
        w, p, g = tr.symbols()
        v, psi = ca.SX.sym("v", tr.n), ca.SX.sym("psi", tr.n)
        phi = ca.dot(psi, ca.jtimes(g, w, v))
        grad = ca.gradient(phi, ca.vertcat(w, p))
        return ca.Function("fold_second_derivative", [w, p, v, psi], [grad])

    return tr.compiled("fold_second_derivative", build)


class Border:
    """``[[J, C], [R, D]]`` in CSC for one sparsity pattern of ``J`` (n x n), dense ``C`` (n x q), ``R`` (r x n), ``D``.

    The positions of every entry are laid out once; each matrix then costs
    one fill of its data array (SciPy's block constructors cost as much as the
    factorisation at this size).
    """

    def __init__(self, J: sps.csc_matrix, q: int, r: int) -> None:
        n = J.shape[0]
        self.n, self.q, self.r = n, q, r
        self.pattern = (J.indptr.copy(), J.indices.copy())
        nnz = np.diff(J.indptr)
        starts = J.indptr[:-1] + r * np.arange(n)
        tail = J.indptr[-1] + r * n
        self.indptr = np.r_[starts, tail + (n + r) * np.arange(q + 1)].astype(np.int32)
        total = int(self.indptr[-1])
        self.indices = np.empty(total, dtype=np.int32)
        self.pos_J = np.arange(J.indptr[-1]) + np.repeat(r * np.arange(n), nnz)
        self.indices[self.pos_J] = J.indices
        self.pos_R = (J.indptr[1:] + r * np.arange(n))[None, :] + np.arange(r)[:, None]  # (r, n)
        self.indices[self.pos_R.ravel()] = np.repeat(n + np.arange(r), n)
        self.pos_C = tail + (n + r) * np.arange(q)[:, None] + np.arange(n + r)[None, :]  # (q, n + r)
        self.indices[self.pos_C.ravel()] = np.tile(np.arange(n + r), q)

    def fits(self, J: sps.csc_matrix) -> bool:
        """Whether ``J`` has the pattern this layout was made for."""
        return np.array_equal(J.indptr, self.pattern[0]) and np.array_equal(J.indices, self.pattern[1])

    def matrix(self, J: sps.csc_matrix, C: np.ndarray, R: np.ndarray, D: np.ndarray) -> sps.csc_matrix:
        """The bordered matrix with these blocks."""
        data = np.empty(len(self.indices))
        data[self.pos_J] = J.data
        data[self.pos_R] = R
        data[self.pos_C] = np.vstack([C, np.asarray(D, dtype=float).reshape(self.r, self.q)]).T
        N = self.n + self.r
        return sps.csc_matrix((data, self.indices, self.indptr), shape=(N, self.n + self.q))


_BORDERS: dict = {}


def bordered(J: sps.csc_matrix, C: np.ndarray, R: np.ndarray, D: np.ndarray) -> sps.csc_matrix:
    """``[[J, C], [R, D]]`` as CSC (layouts cached by ``J``'s pattern and the border's size)."""
    C, R = np.asarray(C, dtype=float).reshape(J.shape[0], -1), np.asarray(R, dtype=float).reshape(-1, J.shape[0])
    key = (J.shape[0], J.nnz, C.shape[1], R.shape[0])
    lay = _BORDERS.get(key)
    if lay is None or not lay.fits(J):
        lay = _BORDERS[key] = Border(J, C.shape[1], R.shape[0])
    return lay.matrix(J, C, R, D)


def fold_test_function(tr: Transcription, w: np.ndarray, p: Sequence[float], b: np.ndarray, c: np.ndarray,
                       J: sps.csc_matrix | None = None):
    """The test function ``G``, the null vectors ``v`` and ``psi``, and the gradient of ``G`` in ``(w, p)``.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    w, p : ndarray, sequence
        Where to evaluate.
    b, c : ndarray, shape (n,)
        The bordering vectors.
    J : scipy.sparse.csc_matrix, optional
        ``dg/dw`` at ``(w, p)`` if already evaluated.

    Returns
    -------
    G : float
    v, psi : ndarray, shape (n,)
        Right and left (approximate) null vectors of ``J``.
    dG : ndarray, shape (n + n_p,)
        ``dG/d(w, p)``.
    """
    nc = tr.newton()
    n = tr.n
    M = bordered(nc.jacobian(w, *p) if J is None else J, b, c, [[0.0]])
    lu = _factorise(M)
    e = np.zeros(n + 1)
    e[n] = 1.0
    x = lu.solve(e)
    y = lu.solve(e, trans="T")
    v, G, psi = x[:n], float(x[n]), y[:n]
    dG = -np.asarray(_second_derivative(tr)(w, list(p), v, psi)).ravel()
    return G, v, psi, dG


@dataclass(frozen=True)
class FoldCurve:
    """A fold of a family continued in a second parameter.

    Attributes
    ----------
    parameters : tuple of str
        ``(p_k, p_j)``: the family's parameter and the second one.
    values : ndarray, shape (m, 2)
        ``(p_k, p_j)`` at each point of the fold curve.
    w : ndarray, shape (m, n)
        The decision vectors (each a fold point of the family in ``p_k``).
    residual : ndarray, shape (m,)
        Each point's certificate (fine-grid ODE residual with ``max |g|``).
    test_function : ndarray, shape (m,)
        ``|G|`` at each point (zero at a fold, to the tolerance).
    end : str
        Why the curve ends.
    turning_points : tuple of int
        Indices of the first points after each place where the curve turns
        back in ``p_j`` (cusps of the family in ``p_k``).
    tolerance : Tolerance
        The tolerances every point satisfies.
    turning_values : tuple of (float, float)
        ``(p_k, p_j)`` at each turn itself, located between the points where
        the tangent's ``p_j`` component vanishes.
    """

    parameters: tuple
    values: np.ndarray
    w: np.ndarray
    residual: np.ndarray
    test_function: np.ndarray
    end: str
    turning_points: tuple
    tolerance: Tolerance
    turning_values: tuple = ()


def _factorise(A: sps.csc_matrix):
    """SuperLU of a bordered matrix: natural order, threshold pivoting at 0.1 (raises on a singular matrix).

    The dense border rows would otherwise be chosen as pivots and fill the
    factors: about twice the nonzeros and the time with the default full
    partial pivoting (``docs/benchmarks.rst``); a threshold of 0.1 is the
    usual trade of stability for sparsity.
    """
    check_finite(A)  # SuperLU may crash on inf or NaN instead of raising
    return spla.splu(A, permc_spec="NATURAL", relax=1, panel_size=1, diag_pivot_thresh=0.1, options={"Equil": False})


class FoldSystem:
    """The minimally extended system ``g = 0, G = 0`` in ``X = (w, p_k, p_j)`` (a :class:`~atl_ocp.ocp.arclength.System`).

    The followed coordinate is ``p_j``. The bordering vectors ``b, c`` are
    the null vectors at the last accepted point (:meth:`refresh`).
    """

    def __init__(self, tr: Transcription, p0: Sequence[float], k: int, j: int, theta: np.ndarray,
                 tol: Tolerance, b: np.ndarray, c: np.ndarray) -> None:
        self.tr, self.nc, self.p0, self.k, self.j, self.theta, self.tol = tr, tr.newton(), list(p0), k, j, theta, tol
        self.n = tr.n
        self.m, self.follow = tr.n + 1, tr.n + 1
        self.b, self.c = b, c
        self._at: dict | None = None  # what was evaluated at the last X

    def params(self, X: np.ndarray) -> list:
        """The parameter values at ``X``."""
        p = list(self.p0)
        p[self.k], p[self.j] = float(X[self.n]), float(X[self.n + 1])
        return p

    def _point(self, X: np.ndarray) -> dict:
        """``g``, ``J`` and the bordered LU at ``X`` with the right null vector and ``G`` (what a residual needs)."""
        at = self._at
        if at is not None and np.array_equal(at["X"], X):
            return at
        n, p = self.n, self.params(X)
        J = self.nc.jacobian(X[:n], *p)
        lu = _factorise(bordered(J, self.b, self.c, [[0.0]]))
        e = np.zeros(n + 1)
        e[n] = 1.0
        x = lu.solve(e)
        self._at = {"X": X.copy(), "p": p, "F": self.nc.residual(X[:n], *p), "J": J, "lu": lu, "e": e,
                    "v": x[:n], "G": float(x[n])}
        return self._at

    def _jacobian(self, X: np.ndarray) -> dict:
        """:meth:`_point` with the left null vector, ``dG`` and ``dg/dp`` (what a factorisation needs)."""
        at = self._point(X)
        if "dG" not in at:
            n = self.n
            psi = at["lu"].solve(at["e"], trans="T")[:n]
            dG = -np.asarray(_second_derivative(self.tr)(X[:n], at["p"], at["v"], psi)).ravel()
            at.update(psi=psi, dG=dG, Jp=self.nc.jacobian_p(X[:n], *at["p"]))
        return at

    def residual(self, X: np.ndarray) -> np.ndarray:
        """``(g, G)`` at ``X``."""
        at = self._point(X)
        return np.r_[at["F"], at["G"]]

    def factorise(self, X: np.ndarray, row: np.ndarray):
        """LU of ``[[dg/dw, dg/dp_k, dg/dp_j], [dG], [row]]`` at ``X``."""
        at = self._jacobian(X)
        n, k, j, dG = self.n, self.k, self.j, at["dG"]
        return _factorise(bordered(at["J"], at["Jp"][:, [k, j]], np.vstack([dG[:n], row[:n]]),
                                   np.vstack([[dG[n + k], dG[n + j]], row[n:]])))

    def size(self, X: np.ndarray) -> float:
        """The size of the solution, ``max(1, max |w|)``: its conditions' round-off grows with it."""
        return max(1.0, float(np.max(np.abs(X[:self.n]))))

    def residual_scale(self, X: np.ndarray) -> np.ndarray:
        """Scales of the equations for the corrector's convergence: ``g`` by :meth:`size`, ``G`` and the last row by 1.

        Where the unknowns reach O(10^3) an absolute 1e-10 on ``g`` is
        round-off (``docs/layer.md``: the fold curve near its cusp).
        """
        return np.r_[np.full(self.n, self.size(X)), 1.0, 1.0]

    def accept(self, X: np.ndarray) -> tuple[str, float, float]:
        """The transcription's acceptance test at ``X``, the violation measured against :meth:`size`."""
        a = self.tr.accept(X[:self.n], self.params(X), self.tol, scale=self.size(X))
        return a.reason, a.residual, a.violation

    def refresh(self, X: np.ndarray) -> None:
        """Take the null vectors at ``X`` as the bordering vectors of the next steps."""
        at = self._jacobian(X)
        self.last_G = abs(at["G"])
        self.c, self.b = at["v"] / np.linalg.norm(at["v"]), at["psi"] / np.linalg.norm(at["psi"])
        self._at = None  # G depends on b and c


def fold_curve(tr: Transcription, w0: np.ndarray, p0: Sequence[float], k: int | str, j: int | str, *,
               j_max: float, j_min: float = -math.inf, step: float = 0.02, max_step: float = 0.2,
               max_points: int = 400, tolerance: Tolerance | None = None, direction: int = 1,
               stop: Callable[[np.ndarray, tuple], str] | None = None) -> FoldCurve:
    """Continue a fold point ``(w0, p0)`` of the family in ``p_k`` along the second parameter ``p_j``.

    The engine's pseudo-arclength method (:class:`~atl_ocp.ocp.engine.Arclength`
    in the one loop :func:`~atl_ocp.ocp.engine.run`, the one corrector
    :func:`~atl_ocp.ocp.arclength.correct`) on :class:`FoldSystem`.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    w0 : ndarray
        A fold point (for instance from :func:`~atl_ocp.ocp.engine.follow` with ``stop_at_fold``).
    p0 : sequence of float
        Its parameter values.
    k, j : int or str
        The family's parameter and the second parameter.
    j_max, j_min : float
        Range of ``p_j``: the curve ends when it leaves it (the last point
        lands on the bound).
    step, max_step : float
        First and largest pseudo-arclength step (weighted norm, as in
        :func:`~atl_ocp.ocp.arclength.scaled_weights`).
    max_points : int
        Bound on the number of points (the curve ends there, and says so).
    tolerance : Tolerance, optional
        Convergence and certification.
    direction : {1, -1}
        Start towards increasing (1) or decreasing (-1) ``p_j``.
    stop : callable, optional
        ``stop(w, p) -> str``: a reason to end the curve at an admissible
        point (empty to go on).

    Returns
    -------
    FoldCurve

    Raises
    ------
    ValueError
        If ``(w0, p0)`` is not a fold point to the tolerance, or an argument is out of range.
    """
    tol = tolerance or Tolerance()
    k, j = tr.problem.parameter_index(k), tr.problem.parameter_index(j)
    if k == j:
        raise ValueError("the fold's two parameters must differ")
    if direction not in (1, -1):
        raise ValueError(f"direction must be 1 or -1, got {direction!r}")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or not 2 <= max_points <= 100_000:
        raise ValueError(f"max_points must be an integer in [2, 100000], got {max_points!r}")
    n = tr.n
    p0 = [float(x) for x in p0]
    # bordering vectors from the null vectors at the start (random start vectors, fixed seed)
    rng = np.random.default_rng(0)
    b, c = rng.standard_normal(n), rng.standard_normal(n)
    for _ in range(2):
        _G, v, psi, _ = fold_test_function(tr, w0, p0, b, c)
        c, b = v / np.linalg.norm(v), psi / np.linalg.norm(psi)
    theta = np.r_[scaled_weights(w0)[:n], 1.0, 1.0]
    system = FoldSystem(tr, p0, k, j, theta, tol, b, c)
    conv = min(tol.ipopt, tol.constraints)
    X = np.r_[w0, p0[k], p0[j]]
    r0 = system.residual(X)
    if not np.max(np.abs(r0)) <= 1e3 * conv * system.size(X):
        raise ValueError(f"{tr.problem.name}: the start is not a fold point (max |g, G| = {np.max(np.abs(r0)):.3g})")
    # the fold to the tolerance at this p_j (a fold point carried from another mesh is one to its accuracy only)
    Xc, _, _ = correct(system, X, np.zeros(n + 2), 0.0, conv, 10, fix=float(X[n + 1]))
    if Xc is None:
        raise ValueError(f"{tr.problem.name}: the start does not converge to a fold point at {tr.problem.parameters[j]}"
                         f"={X[n + 1]:g}")
    X = Xc
    r0 = system.residual(X)
    t = np.zeros(n + 2)
    t[n + 1] = float(direction)
    t = arc_tangent(system, X, t)
    if t[n + 1] * direction < 0:
        t = -t
    pts, res, Gs = [X.copy()], [system.accept(X)[1]], [abs(float(r0[n]))]

    def record(Y, corr, it, r, viol):
        pts.append(Y.copy())
        res.append(r)
        Gs.append(system.last_G)

    def stop_X(Y):
        if len(pts) >= max_points:
            return f"max_points={max_points} reached"
        return "" if stop is None else stop(Y[:n], tuple(system.params(Y)))

    name_j = tr.problem.parameters[j]
    opts = ContinuationOptions(arclength_step=step, arclength_max_step=max_step, arclength_min_step=min(step, 1e-8),
                               arclength_iterations=10)
    stepper = Arclength(system, X, t, opts, conv, (j_min, j_max), record, stop=stop_X, refine_folds=True,
                        on_accept=system.refresh, describe=lambda v, digits=10: f"{name_j}={v:.{digits}g}")
    end = run(stepper, opts.steps("arclength"), 100 * max_points)
    if stepper.kind == "bounds":
        end = f"{name_j} reached {stepper.bound:g}"
    P = np.array(pts)
    return FoldCurve((tr.problem.parameters[k], name_j), P[:, n:], P[:, :n], np.array(res), np.array(Gs), end,
                     tuple(i + 1 for _, i in stepper.folds), tol,
                     tuple((float(Xf[n]), float(Xf[n + 1])) for Xf, _ in stepper.folds))
