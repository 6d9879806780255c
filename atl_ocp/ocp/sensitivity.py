"""Integrals of a transcribed problem and their derivatives in the parameters along its family of solutions.

A problem's square system ``g(w, p) = 0`` defines its solutions ``w(p)``
locally (the implicit function theorem, wherever ``g_w`` is regular). A
functional ``F(w, p)``, here an integral over the phases written with the
same collocation quadrature as
:meth:`~atl_ocp.ocp.collocation.PhaseGrid.quadrature`, then has the total
derivative along the family

    dF/dp = F_p - lam^T g_p,    g_w^T lam = F_w,

one sparse solve with the transposed Jacobian whatever the number of
parameters (the adjoint method; CSparse's LU inside CasADi with one step of
iterative refinement while the residual halves, no SciPy). An energy release rate, for example, is a
combination of such derivatives of a problem's total energy. Nothing here
knows what the integrand means.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import casadi as ca
import numpy as np

from atl_ocp.ocp.declaration import Named
from atl_ocp.ocp.transcription import Transcription

__all__ = ["Integral", "integral_function", "integral_sensitivity"]

#: Most steps of iterative refinement of the adjoint solve.
_REFINE = 8

#: ``integrand(z, q, p)``: the states of a phase at one point (a sequence of SX), the unknown scalars and
#: parameters by name; returns the integrand per unit arc length (an SX scalar).
Integrand = Callable[[Sequence, Named, Named], object]


@dataclass(frozen=True)
class Integral:
    """An integral over a problem's phases and its derivatives along the family ``w(p)``.

    Parameters
    ----------
    value : float
        ``F(w, p)`` by the collocation quadrature, in arc length.
    total : dict of str to float
        ``dF/dp`` along the family of solutions, per parameter name.
    partial : dict of str to float
        ``dF/dp`` at fixed ``w`` (the explicit dependence only).
    """

    value: float
    total: Mapping[str, float]
    partial: Mapping[str, float]


def integral_function(tr: Transcription, name: str, integrands: Mapping[str, Integrand]) -> ca.Function:
    """``(w, p) -> (F, F_w, F_p)`` for ``F = sum over phases of int integrand ds`` on ``tr``'s mesh.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    name : str
        A name for the integral, unique per problem (it keys the function cache).
    integrands : mapping of phase name to callable
        ``integrand(z, q, p)`` per phase (phases left out contribute nothing).

    Returns
    -------
    casadi.Function
        Inputs ``w, p``; outputs ``F`` (scalar), ``F_w`` and ``F_p`` (dense gradients).
    """
    unknown = set(integrands) - set(tr.phases)
    if unknown:
        raise ValueError(f"no phase {sorted(unknown)} in problem {tr.problem.name!r} (phases: {', '.join(tr.phases)})")

    def build() -> ca.Function:
        w, p, _g = tr.symbols()
        q = tr.named_scalars(w)
        pn = Named(tr.problem.parameters, [p[i] for i in range(tr.n_p)])
        total = 0
        for ph in tr.problem.phases:
            if ph.name not in integrands:
                continue
            grid = tr.phases[ph.name]
            N, d = grid.mesh.intervals, grid.mesh.degree
            s = 0
            for k in range(N):
                for j in range(1, d + 1):
                    z = w[grid.point(k, j)]
                    s = s + float(grid.weights[j - 1]) * integrands[ph.name]([z[i] for i in range(grid.nx)], q, pn)
            total = total + ph.length(q, pn) * s / N
        F = ca.SX(total)
        return ca.Function(key, [w, p], [F, ca.gradient(F, w), ca.gradient(F, p)], ["w", "p"], ["F", "F_w", "F_p"])

    key = f"integral_{name}"
    return tr.compiled(key, build)


def integral_sensitivity(tr: Transcription, fn: ca.Function, w: np.ndarray, p: Sequence[float]) -> Integral:
    """Value of an integral of :func:`integral_function` and its derivatives along the family ``w(p)``.

    Parameters
    ----------
    tr : Transcription
        The transcribed problem.
    fn : casadi.Function
        From :func:`integral_function` on ``tr``.
    w : ndarray
        A solution of ``g(w, p) = 0`` (certified by the caller).
    p : sequence of float
        The parameters, in the declaration's order.

    Returns
    -------
    Integral
        The value, the total derivatives and the partial ones.

    Raises
    ------
    ValueError
        If the Jacobian ``g_w`` is singular at ``w`` (a fold of the family
        in the parameters: the derivatives do not exist there).
    """
    pv = np.asarray(p, dtype=float)
    F, F_w, F_p = (np.asarray(x, dtype=float).ravel() for x in fn(w, pv))
    Jw = tr.jac_w(w, pv)
    Jp = np.asarray(ca.densify(tr.jac_p(w, pv)), dtype=float)
    try:  # g_w^T lam = F_w by CSparse's sparse LU inside CasADi, with iterative refinement (without it the
        # ill-conditioned system loses digits; docs/benchmarks.rst has the measured errors)
        lu = ca.Linsol("adjoint", "csparse", Jw.sparsity())
        lu.sfact(Jw)
        lu.nfact(Jw)
        lam = np.asarray(lu.solve(Jw, ca.DM(F_w), True), dtype=float).ravel()
        size = np.inf
        for _ in range(_REFINE):  # while the residual still halves
            r = F_w - np.asarray(ca.mtimes(Jw.T, ca.DM(lam)), dtype=float).ravel()
            if not np.max(np.abs(r)) < 0.5 * size:
                break
            size = np.max(np.abs(r))
            lam = lam + np.asarray(lu.solve(Jw, ca.DM(r), True), dtype=float).ravel()
    except RuntimeError as exc:  # a singular factor
        raise ValueError(f"the Jacobian of problem {tr.problem.name!r} is singular at p = {tuple(pv)}: "
                         f"no derivative along the family there ({exc})") from None
    if not np.all(np.isfinite(lam)):
        raise ValueError(f"the Jacobian of problem {tr.problem.name!r} is singular at p = {tuple(pv)}")
    total = F_p - lam @ Jp
    names = tr.problem.parameters
    return Integral(value=float(F[0]), total=dict(zip(names, map(float, total))),
                    partial=dict(zip(names, map(float, F_p))))
