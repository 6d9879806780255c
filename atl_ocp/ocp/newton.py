"""Newton corrector on the collocation residual of a transcribed problem.

The problems of this layer are square: as many conditions ``g(w, p) = 0`` as unknowns ``w``
(:mod:`atl_ocp.ocp.transcription`). Along a continuation path, where every guess is already close,
IPOPT's per-call work (its KKT system is twice the size, its barrier and filter bookkeeping) costs more
than the Newton steps themselves. :class:`NewtonCorrector` runs plain Newton on the same residual ``g``
with its sparse Jacobian ``jac_w``, in two ways:

* :meth:`NewtonCorrector.solve_certified` (the continuation's corrector): every step is one call of the
  compiled :meth:`~atl_ocp.ocp.transcription.Transcription.step_function`, which evaluates the Jacobian
  of the system with the quadrature states eliminated (:mod:`atl_ocp.ocp.reduced`: fewer
  unknowns, the same solutions), factorises it by CasADi's sparse QR
  (structure analysed once), takes the step, returns the tangent ``dw/dp_k`` from the same factorisation
  and certifies the new iterate on the fine grid. From the continuation's predictor nearly every point
  converges in one step, so a point costs about one call (without the tangent once the predictor needs
  none).
* :meth:`NewtonCorrector.solve` (cold solves, pseudo-arclength, tangents): SciPy's sparse LU (SuperLU,
  SciPy imported on first use; natural column order, the fastest here) on the CSC pattern of ``jac_w`` (CasADi's
  column-compressed storage is SciPy's layout), with evaluation buffers set up once so an evaluation
  writes straight into NumPy arrays; a factorisation is kept for the next step while the residual falls
  fast, and the kept LU gives the tangent ``dw/dp`` at one back-substitution.

A converged vector is accepted only by
:meth:`~atl_ocp.ocp.transcription.Transcription.accept` (the certificate and the
declaration's check) before it becomes a solution.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from atl_ocp.ocp.evaluate import BufferedEvaluator
from atl_ocp.ocp.newton_options import CertifiedResult, NewtonOptions, NewtonResult

if TYPE_CHECKING:  # pragma: no cover  (SciPy is imported where the SuperLU path runs)
    import scipy.sparse as sps

    from atl_ocp.ocp.transcription import Transcription
    import scipy.sparse.linalg as spla

__all__ = ["NewtonOptions", "NewtonResult", "CertifiedResult", "NewtonCorrector"]



#: Start of the message of :func:`check_finite`.
NON_FINITE = "non-finite Jacobian"


def check_finite(J) -> None:
    """Raise ``RuntimeError`` if the sparse matrix ``J`` has an infinite or NaN entry.

    SuperLU does not check: from a diverged iterate (states of 1e132 whose residual is still finite) it
    was seen to crash the process (a segmentation fault) instead of raising, so the matrix is checked first.
    """
    data = J.data if hasattr(J, "data") else np.asarray(J)
    if not np.all(np.isfinite(data)):
        raise RuntimeError(f"{NON_FINITE} ({int(np.count_nonzero(~np.isfinite(data)))} entries inf or NaN: the "
                           "iterate diverged); not factorised")


class NewtonCorrector:
    """Sparse Newton solver for ``g(w, p) = 0`` of one :class:`Transcription`.

    Parameters
    ----------
    problem : Transcription
        The transcribed problem (one mesh).
    options : NewtonOptions, optional
        Stopping rules.

    Attributes
    ----------
    problem : Transcription
        The problem given.
    options : NewtonOptions
        Stopping rules in use.
    n : int
        Number of unknowns (and of conditions).
    timings : dict of str to float
        Cumulative wall time (s) per kind of work (``residual``,
        ``jacobian``, ``factorisation``, ``solve`` of the SuperLU path;
        ``certified_step`` of :meth:`solve_certified`), for benchmarks.
    counts : dict of str to int
        Number of calls per kind of work.

    Notes
    -----
    The object keeps evaluation buffers and the last LU factorisation; it is
    not thread-safe (:meth:`~atl_ocp.ocp.transcription.Transcription.newton` keeps one per option set).
    """

    def __init__(self, problem: Transcription, options: NewtonOptions | None = None) -> None:
        self.problem = problem
        self.options = options or NewtonOptions()
        n = problem.n
        self.n = n
        self.n_p = problem.n_p
        self._lu = None
        self._lu_at: tuple | None = None  # (w, p) where the kept LU was factorised
        #: cumulative wall time (s) per kind of work, for benchmarks
        kinds = ("residual", "jacobian", "factorisation", "solve", "certified_step")
        self.timings: dict[str, float] = dict.fromkeys(kinds, 0.0)
        self.counts: dict[str, int] = dict.fromkeys(kinds, 0)
        self._ready = False  # the SuperLU path's evaluators, made on first use (see _setup)

    def __getattr__(self, name: str):
        # the evaluators of g and its Jacobians and the bordered pattern are made on first use: the compiled
        # certified steps (solve_certified) need none of them (nor SciPy), so a command that only takes
        # those never loads g, jac_w and jac_p
        if name.startswith("_") and not self.__dict__.get("_ready", True):
            self._setup()
            return object.__getattribute__(self, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def _setup(self) -> None:
        problem, n = self.problem, self.n
        self._ready = True
        # residual g(w, p)
        self._geval = BufferedEvaluator(problem.g, n)
        # Jacobian in w: CasADi's CCS pattern is SciPy's CSC layout
        sp = problem.jac_w.sparsity_out(0)
        self._J_row = np.asarray(sp.row(), dtype=np.int32)
        self._J_colind = np.asarray(sp.colind(), dtype=np.int32)
        self._Jeval = BufferedEvaluator(problem.jac_w, n)
        # Jacobian in p, dense (n x n_p)
        spp = problem.jac_p.sparsity_out(0)
        self._Jp_row = np.asarray(spp.row(), dtype=np.int64)
        self._Jp_colind = np.asarray(spp.colind(), dtype=np.int64)
        self._Jpeval = BufferedEvaluator(problem.jac_p, n)
        # bordered matrix [[J, dg/dp_k], [c^T, c_n]] of pseudo-arclength:
        # J's pattern with one more row (index n) in every column, and a last
        # dense column; positions of J's values and of the border fixed once
        extra = np.arange(n + 1, dtype=np.int64)
        colind = self._J_colind.astype(np.int64)
        self._B_indptr = np.r_[colind + extra, colind[-1] + n + (n + 1)].astype(np.int32)
        nnzB = int(self._B_indptr[-1])
        self._B_indices = np.empty(nnzB, dtype=np.int32)
        self._B_Jpos = np.empty(sp.nnz(), dtype=np.int64)
        self._B_rowpos = np.empty(n, dtype=np.int64)
        for j in range(n):
            lo, hi = colind[j], colind[j + 1]
            start = self._B_indptr[j]
            self._B_indices[start:start + hi - lo] = self._J_row[lo:hi]
            self._B_Jpos[lo:hi] = np.arange(start, start + hi - lo)
            self._B_indices[start + hi - lo] = n
            self._B_rowpos[j] = start + hi - lo
        last = self._B_indptr[n]
        self._B_indices[last:last + n + 1] = np.arange(n + 1)
        self._B_lastcol = slice(int(last), int(last) + n + 1)

    def reset_timings(self) -> None:
        """Zero :attr:`timings` and :attr:`counts`."""
        for k in self.timings:
            self.timings[k] = 0.0
            self.counts[k] = 0

    # --- evaluations -------------------------------------------------------
    def residual(self, w: np.ndarray, *p: float) -> np.ndarray:
        """``g(w, p)`` as a new array.

        Parameters
        ----------
        w : ndarray, shape (n,)
            Decision vector.
        *p : float
            Parameter values.

        Returns
        -------
        ndarray, shape (n,)
            The conditions (collocation, then the declared conditions).
        """
        t = time.perf_counter()
        (g,) = self._geval(w, *p)
        self.timings["residual"] += time.perf_counter() - t
        self.counts["residual"] += 1
        return g.copy()

    def jacobian(self, w: np.ndarray, *p: float) -> sps.csc_matrix:
        """Sparse ``dg/dw`` at ``(w, p)`` (CSC).

        Parameters
        ----------
        w : ndarray, shape (n,)
            Decision vector.
        *p : float
            Parameter values.

        Returns
        -------
        scipy.sparse.csc_matrix, shape (n, n)
            The Jacobian (its values copied, the pattern shared).
        """
        import scipy.sparse as sps  # here, not at the top: the compiled steps need no SciPy
        t = time.perf_counter()
        (Jnz,) = self._Jeval(w, *p)
        J = sps.csc_matrix((Jnz.copy(), self._J_row, self._J_colind), shape=(self.n, self.n))
        self.timings["jacobian"] += time.perf_counter() - t
        self.counts["jacobian"] += 1
        return J

    def jacobian_p(self, w: np.ndarray, *p: float) -> np.ndarray:
        """Dense ``dg/dp``, shape (n, n_p): one column per parameter.

        Parameters
        ----------
        w : ndarray, shape (n,)
            Decision vector.
        *p : float
            Parameter values.

        Returns
        -------
        ndarray, shape (n, 2)
            ``dg/dp``.
        """
        (Jp,) = self._Jpeval(w, *p)
        out = np.zeros((self.n, self.n_p))
        for c in range(self.n_p):
            lo, hi = self._Jp_colind[c], self._Jp_colind[c + 1]
            out[self._Jp_row[lo:hi], c] = Jp[lo:hi]
        return out

    def bordered(self, w: np.ndarray, p, row: np.ndarray, k: int = 0) -> sps.csc_matrix:
        """The pseudo-arclength matrix ``[[dg/dw, dg/dp_k], [row]]``, shape (n + 1, n + 1).

        Parameters
        ----------
        w : ndarray, shape (n,)
            Decision vector.
        p : sequence of float
            Parameter values.
        row : ndarray, shape (n + 1,)
            Last row (the arclength condition's gradient in ``(w, p_k)``).
        k : int, optional
            The continuation parameter (the last column is ``dg/dp_k``).

        Returns
        -------
        scipy.sparse.csc_matrix, shape (n + 1, n + 1)
            The bordered matrix.
        """
        import scipy.sparse as sps  # here, not at the top: the compiled steps need no SciPy
        t = time.perf_counter()
        n = self.n
        (Jnz,) = self._Jeval(w, *p)
        data = np.empty(len(self._B_indices))
        data[self._B_Jpos] = Jnz
        data[self._B_rowpos] = row[:n]
        col = np.zeros(n + 1)
        (Jp,) = self._Jpeval(w, *p)
        lo, hi = self._Jp_colind[k], self._Jp_colind[k + 1]
        col[self._Jp_row[lo:hi]] = Jp[lo:hi]
        col[n] = row[n]
        data[self._B_lastcol] = col
        B = sps.csc_matrix((data, self._B_indices, self._B_indptr), shape=(n + 1, n + 1))
        self.timings["jacobian"] += time.perf_counter() - t
        self.counts["jacobian"] += 1
        return B

    def factorise(self, J: sps.csc_matrix) -> spla.SuperLU:
        """Sparse LU of ``J`` (SuperLU, natural column order, no supernode relaxation); raises on singular ``J``.

        At this size SuperLU's supernode bookkeeping costs more than the
        arithmetic: ``relax=1, panel_size=1`` factorises the 689-unknown
        Jacobian of ``Mesh(8, 5)`` in 0.28 ms against 0.51 ms with the
        defaults (same factors up to round-off).

        Parameters
        ----------
        J : scipy.sparse.csc_matrix
            Square matrix (a Jacobian or a bordered matrix).

        Returns
        -------
        scipy.sparse.linalg.SuperLU
            The factorisation (``.solve(b)`` solves ``J x = b``).

        Raises
        ------
        RuntimeError
            If ``J`` is exactly singular (SuperLU), or has a non-finite entry (a diverged iterate).
        """
        import scipy.sparse.linalg as spla  # here, not at the top (see jacobian)
        check_finite(J)
        t = time.perf_counter()
        try:
            lu = spla.splu(J, permc_spec="NATURAL", relax=1, panel_size=1, options={"Equil": False})
        finally:
            self.timings["factorisation"] += time.perf_counter() - t
            self.counts["factorisation"] += 1
        return lu

    def _solve(self, lu, b: np.ndarray) -> np.ndarray:
        t = time.perf_counter()
        x = lu.solve(b)
        self.timings["solve"] += time.perf_counter() - t
        self.counts["solve"] += 1
        return x

    # --- Newton ------------------------------------------------------------
    def solve(self, w0: np.ndarray, *p: float) -> NewtonResult:
        """Newton's method on ``g(w, p) = 0`` from ``w0`` (SuperLU).

        A factorisation is kept for the next step while each step cuts
        ``max |g|`` at least ``options.chord_rate``-fold, and refreshed
        otherwise. The LU of the last Jacobian factorised is kept for
        :meth:`tangent` and, with ``options.reuse_lu``, for the first step of
        the next solve (undone if it does not contract that much).

        Parameters
        ----------
        w0 : ndarray
            Initial guess (a predictor).
        *p : float
            Parameter values.

        Returns
        -------
        NewtonResult
            ``converged`` is False (never an exception) when the iteration
            diverges, meets a singular Jacobian or runs out of steps.
        """
        t0 = time.perf_counter()
        opts = self.options
        w = np.array(w0, dtype=float, copy=True)
        g = self.residual(w, *p)
        viol = float(np.max(np.abs(g))) if np.all(np.isfinite(g)) else math.inf
        lu, lu_at = (self._lu, self._lu_at) if opts.reuse_lu else (None, None)
        stale = lu is not None  # the LU of an earlier solve: its step is kept only if it contracts
        it = 0
        nfact = 0
        reason = "max_iter"
        while True:
            if not math.isfinite(viol):
                reason = "non-finite residual"
                break
            if viol <= opts.tol and it > 0:
                reason = "converged"
                break
            if it >= opts.max_iter:
                break
            if lu is None:
                try:
                    lu = self.factorise(self.jacobian(w, *p))
                    lu_at = (w.copy(), p)
                except RuntimeError as exc:  # SuperLU: "Factor is exactly singular", or check_finite
                    reason = str(exc) if NON_FINITE in str(exc) else f"singular Jacobian ({exc})"
                    lu = None
                    break
                nfact += 1
            step = self._solve(lu, g)
            w_new = w - step
            g_new = self.residual(w_new, *p)
            new = float(np.max(np.abs(g_new))) if np.all(np.isfinite(g_new)) else math.inf
            if stale:
                stale = False
                if not (new <= opts.chord_rate * viol or new <= opts.tol):
                    lu = None  # the earlier solve's LU does not contract here: undo its step, factorise at w
                    continue
            it += 1
            if it > 1 and new > opts.max_growth * viol and new > opts.tol:
                w, g, viol = w_new, g_new, new
                reason = "diverging"
                break
            if not new <= opts.chord_rate * viol:
                lu = None  # too slow for a kept LU: refactorise at the next iterate
            w, g, viol = w_new, g_new, new
        if lu is not None:
            self._lu, self._lu_at = lu, lu_at
        converged = reason == "converged"
        return NewtonResult(w, converged, it, viol, reason, time.perf_counter() - t0, nfact)

    def solve_certified(self, w0: np.ndarray, *p: float, tangent: bool = True, k: int = 0) -> CertifiedResult:
        """Newton's method by compiled steps, each certifying its new iterate.

        Every step is one call of :meth:`~atl_ocp.ocp.transcription.Transcription.step_function`
        (Jacobian, sparse QR, the step, the tangent ``dw/dp_k`` and the
        fine-grid certificate of the new iterate, all inside CasADi), so a
        point that converges in one step costs one call. The Jacobian is
        refactorised at every step (no chord steps): from a predictor that is
        accurate to the square root of the tolerance, one step converges.

        Parameters
        ----------
        w0 : ndarray
            Initial guess (a predictor).
        *p : float
            Parameter values.
        tangent : bool, optional
            Return the tangent; without it every step is the cheaper
            tangent-free step.
        k : int, optional
            The parameter of the tangent.

        Returns
        -------
        CertifiedResult
            ``converged`` is False (never an exception) when the iteration
            diverges, meets non-finite values or runs out of steps.
        """
        t0 = time.perf_counter()
        opts = self.options
        want_tangent = tangent
        w = np.array(w0, dtype=float, copy=True)
        tangent = np.zeros(self.n) if want_tangent else None
        ode = np.full(sum(ph.nx for ph in self.problem.phases.values()), math.inf)
        viol, prev = math.inf, math.inf
        it, reason = 0, "max_iter"
        while it < opts.max_iter:
            t = time.perf_counter()
            w_new, tan, ode_new, v = self.problem.certified_step(w, *p, tangent=want_tangent, k=k)
            self.timings["certified_step"] += time.perf_counter() - t
            self.counts["certified_step"] += 1
            it += 1
            if not math.isfinite(v):
                reason = "non-finite residual"
                break
            w, tangent, ode, prev, viol = w_new, tan, ode_new, viol, v
            if viol <= opts.tol:
                reason = "converged"
                break
            if it > 1 and viol > opts.max_growth * prev:
                reason = "diverging"
                break
        return CertifiedResult(w, tangent, ode, viol, reason == "converged", it, reason, time.perf_counter() - t0)

    def tangent(self, w: np.ndarray, *p: float, refactor: bool = False) -> np.ndarray:
        """Tangent ``dw/dp`` of the solution family at ``w``, shape (n, n_p).

        ``J dw = -dg/dp``. Uses the LU kept from the last factorisation of
        :meth:`solve` when it was taken at the same parameters and
        within ``1e-6 max(1, max |w|)`` of ``w`` (one Newton step away, which
        is enough for a predictor), and factorises at ``w`` otherwise or when
        ``refactor``; the corrector may be shared, so an LU of another point
        is never used.

        Parameters
        ----------
        w : ndarray, shape (n,)
            Point of the family (a converged Newton iterate).
        *p : float
            Parameter values at ``w``.
        refactor : bool, optional
            Factorise the Jacobian at ``w`` instead of reusing the kept LU
            (done anyway when none is kept).

        Returns
        -------
        ndarray, shape (n, 2)
            ``dw/dp``, one column per parameter.

        Raises
        ------
        RuntimeError
            If a new factorisation is needed and the Jacobian is singular.
        """
        lu = self._lu
        if not refactor and lu is not None:
            w_lu, p_lu = self._lu_at
            near = np.max(np.abs(w - w_lu)) <= 1e-6 * max(1.0, float(np.max(np.abs(w))))
            if not (p_lu == p and near):
                lu = None
        if lu is None or refactor:
            lu = self.factorise(self.jacobian(w, *p))
            self._lu, self._lu_at = lu, (np.array(w, dtype=float, copy=True), p)
        Jp = self.jacobian_p(w, *p)
        return -self._solve(lu, Jp)
