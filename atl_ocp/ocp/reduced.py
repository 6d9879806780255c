"""The Newton system of a transcribed problem with its quadrature states eliminated.

Some states of a phase may enter no right-hand side (for the loop: ``x`` and
``y`` of both regions, and region A's arc lengths ``s_C`` and ``s_I``); they
are found structurally, from the sparsity of the right-hand side's Jacobian. On
one collocation interval such a state's values at the ``d`` roots are fixed
by its own ``d`` defects once its value ``X_k`` at the interval start is
known: with ``C_r`` the rows of the differentiation matrix for the roots,

    X(root r) = X_k + h L [(C_r^T)^-1 F]_r,    F_j = f(z at root j),

(``h = 1/N``, ``L`` the phase length), and the continuity condition becomes
``X_{k+1} = X_k + h L sum_j b_j F_j`` with ``b = D_r (C_r^T)^-1`` (the
quadrature weights of the roots). :class:`ReducedSystem` keeps as unknowns
the other states at every point, the quadrature states at the interval
boundaries only, and the unknown scalars; its conditions are the other
states' defects and continuity, the quadrature states' continuity in that
form, and the declared conditions (which involve boundary values only). The
size of the reduction for each problem is in ``docs/benchmarks.rst``.

The elimination is exact: :meth:`ReducedSystem.expand` maps a reduced vector
to a full decision vector that satisfies every eliminated defect (to
round-off), and the reduced conditions are the remaining conditions of the
full system at that vector. So the solutions of the two systems are the
same, and a point is still certified on the full system
(:attr:`~atl_ocp.ocp.transcription.Transcription.certificate`). Only the Newton iterates
differ: the reduced system's Newton step is not the full system's.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from atl_ocp.ocp.collocation import PhaseGrid
from atl_ocp.ocp.declaration import Named

__all__ = ["ReducedSystem", "quadrature_states"]


def quadrature_states(rhs, nx: int) -> tuple[int, ...]:
    """States on which no right-hand side depends (structurally).

    Parameters
    ----------
    rhs : callable
        ``rhs(z) -> list`` of the ``nx`` derivatives (CasADi expressions).
    nx : int
        Number of states.

    Returns
    -------
    tuple of int
        Indices of the states that no derivative depends on.
    """
    z = ca.SX.sym("z", nx)
    sp = ca.jacobian(ca.vertcat(*rhs([z[i] for i in range(nx)])), z).sparsity()
    return tuple(i for i in range(nx) if sp.colind()[i + 1] == sp.colind()[i])


class ReducedSystem:
    """The collocation system of a :class:`~atl_ocp.ocp.transcription.Transcription` without its quadrature states.

    Parameters
    ----------
    tr : Transcription
        The full transcription (its declaration, mesh and index maps).

    Attributes
    ----------
    select : ndarray of int
        Positions in the full decision vector ``w`` of the reduced unknowns
        ``v = w[select]``: every state but the quadrature states at every
        point, the quadrature states at the interval boundaries, then the
        unknown scalars.
    rows : ndarray of int
        Positions in the full conditions ``g`` of the reduced conditions:
        ``system_for(k)(v, p)[0]`` equals ``g(expand_w(v))[rows]`` up to
        round-off, and the other rows of ``g`` (the eliminated defects) vanish.
    quadrature : dict of str to tuple of int
        The eliminated states of each phase.
    system_gJ : casadi.Function
        ``system_gJ(v, p) -> (g, J)``: the reduced conditions and their sparse
        Jacobian in ``v``.
    expand_w : casadi.Function
        ``expand_w(v, p) -> (w, g)``: the full decision vector of ``v`` and
        the reduced conditions at ``v``.
    n : int
        Number of reduced unknowns (and conditions).
    """

    def __init__(self, tr) -> None:
        self.problem = tr
        decl = tr.problem
        mesh = tr.mesh
        N, d = mesh.intervals, mesh.degree
        h = 1.0 / N
        p = ca.SX.sym("p", tr.n_p)
        pn = Named(decl.parameters, [p[i] for i in range(tr.n_p)])
        qs = ca.SX.sym("q", len(decl.unknowns))
        qn = Named(decl.unknowns, [qs[i] for i in range(len(decl.unknowns))])
        self.quadrature = {ph.name: quadrature_states(lambda z, ph=ph: ph.f(z, qn, pn), len(ph.states))
                           for ph in decl.phases}
        grids = [tr.phases[ph.name] for ph in decl.phases]

        # the reduced unknowns, in the full vector's order
        sel = []
        for ph in grids:
            quad = self.quadrature[ph.name]
            for qpt in range(ph.n_points):
                boundary = qpt % (d + 1) == 0  # an interval start or the final point
                for i in range(ph.nx):
                    if boundary or i not in quad:
                        sel.append(ph.offset + qpt * ph.nx + i)
        sel += [tr.scalar[name] for name in decl.unknowns]
        self.select = np.array(sel, dtype=np.int64)
        self.n = len(sel)
        v = ca.SX.sym("v", self.n)
        full = [ca.SX(0)] * tr.n  # the full vector as expressions of v, filled below
        for r, k in enumerate(sel):
            full[k] = v[r]
        q = Named(decl.unknowns, [full[tr.scalar[name]] for name in decl.unknowns])

        g = []
        for ph, grid in zip(decl.phases, grids):
            g += self._phase(grid, ph.length(q, pn), lambda z, ph=ph: ph.f(z, q, pn), full, h)
        # where each reduced condition sits in the full g: per interval the non-quadrature defects root by
        # root, then the continuity of every state; then the declared conditions
        rows = []
        off = 0
        for ph in grids:
            quad = self.quadrature[ph.name]
            for k in range(N):
                base = off + k * (d + 1) * ph.nx
                rows += [base + (j - 1) * ph.nx + i for j in range(1, d + 1) for i in range(ph.nx) if i not in quad]
                rows += [base + d * ph.nx + i for i in range(ph.nx)]
            off += N * (d + 1) * ph.nx
        rows += list(range(tr.n_collocation, tr.n))
        self.rows = np.array(rows, dtype=np.int64)
        point = lambda ph, i_pt: [full[ph.offset + i_pt * ph.nx + i] for i in range(ph.nx)]  # noqa: E731
        ends = {ph.name: (point(ph, 0), point(ph, ph.n_points - 1)) for ph in grids}
        g += [e for _, e in tr.declared_conditions(ends, q, pn)]
        gv = ca.vertcat(*g)
        assert gv.numel() == self.n, (gv.numel(), self.n)
        self._v, self._p, self._gv = v, p, gv
        self._Jv = ca.jacobian(gv, v)
        self._wv = ca.vertcat(*full)
        self.system_gJ = ca.Function("reduced_system_gJ", [v, p], [gv, self._Jv], ["v", "p"], ["g", "J"])
        self.expand_w = ca.Function("expand_w", [v, p], [self._wv, gv], ["v", "p"], ["w", "g"])
        self._system: dict = {}
        self._expand: dict = {}

    @property
    def system(self) -> ca.Function:
        """``system(v, p) -> (g, J, dg_dp0)``: :meth:`system_for` the first parameter."""
        return self.system_for(0)

    @property
    def expand(self) -> ca.Function:
        """``expand(v, p, dv) -> (w, dw, g)``: :meth:`expand_for` the first parameter."""
        return self.expand_for(0)

    def system_for(self, k: int = 0) -> ca.Function:
        """``system_for(k)(v, p) -> (g, J, dg_dp_k)``: the reduced conditions, their Jacobian in ``v`` and in ``p_k``."""
        fn = self._system.get(k)
        if fn is None:
            fn = self._system[k] = ca.Function("reduced_system", [self._v, self._p],
                                               [self._gv, self._Jv, ca.jacobian(self._gv, self._p)[:, k]],
                                               ["v", "p"], ["g", "J", "dg_dp"])
        return fn

    def expand_for(self, k: int = 0) -> ca.Function:
        """``expand_for(k)(v, p, dv) -> (w, dw, g)``: the full vector of ``v``, the image of a tangent, the reduced conditions.

        ``dw = (dw/dv) dv + dw/dp_k``: the tangent ``dw/dp_k`` of the family
        for ``dv = dv/dp_k`` (the eliminated states depend on ``p`` directly
        when a right-hand side does).
        """
        fn = self._expand.get(k)
        if fn is None:
            dv = ca.SX.sym("dv", self.n)
            e = np.zeros(self._p.numel())
            e[k] = 1.0
            dw = ca.jtimes(self._wv, ca.vertcat(self._v, self._p), ca.vertcat(dv, ca.DM(e)))
            fn = self._expand[k] = ca.Function("expand", [self._v, self._p, dv], [self._wv, dw, self._gv],
                                               ["v", "p", "dv"], ["w", "dw", "g"])
        return fn

    def _phase(self, ph: PhaseGrid, length, rhs, full: list, h: float) -> list:
        """Conditions of one phase; fills ``full`` with the quadrature states at the roots.

        Built from matrix products per interval (a scalar CasADi operation
        from Python costs microseconds, so the loops stay over intervals).
        """
        N, d, nx = ph.mesh.intervals, ph.mesh.degree, ph.nx
        quad = list(self.quadrature[ph.name])
        dyn = [i for i in range(nx) if i not in quad]
        M = np.linalg.inv(ph.C[1:, :].T)  # root values from root derivatives: Y = M (h dX/dxi)
        b = ph.D[1:] @ M  # end value from root derivatives (the quadrature weights)
        Ct, Dend = ca.DM(ph.C.T / h), ca.DM(ph.D[None, :])
        out = []
        for k in range(N):
            base = ph.offset + k * (d + 1) * nx
            # Z: (d + 1) x nx, the states at the interval's points (quadrature entries at roots are 0: unused)
            Z = ca.vertcat(*[ca.horzcat(*full[base + j * nx: base + (j + 1) * nx]) for j in range(d + 1)])
            F = ca.vertcat(*[ca.horzcat(*rhs([Z[j, i] for i in range(nx)])) for j in range(1, d + 1)])  # d x nx
            defects = ca.mtimes(Ct, Z) - length * F  # d x nx: dz/dxi - length f at the roots
            out.append(ca.vec(defects[:, dyn].T))  # root by root, the states in order
            nxt = ca.horzcat(*full[base + (d + 1) * nx: base + (d + 2) * nx])
            end = ca.mtimes(Dend, Z)
            Fq = F[:, quad]  # d x nq
            cont = nxt - end
            cont_q = nxt[0, quad] - Z[0, quad] - h * length * ca.mtimes(ca.DM(b[None, :]), Fq)
            Y = h * length * ca.mtimes(ca.DM(M), Fq)  # d x nq
            for c, i in enumerate(quad):
                for r in range(1, d + 1):
                    full[base + r * nx + i] = Z[0, i] + Y[r - 1, c]
            row = [cont_q[0, quad.index(i)] if i in quad else cont[0, i] for i in range(nx)]
            out.append(ca.vertcat(*row))
        return out
