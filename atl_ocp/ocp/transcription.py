"""Transcription of a declared problem on one mesh: NLP, IPOPT, compiled Newton steps, certificate.

Decision vector ``w = [phase blocks in declaration order | unknown scalars]``,
parameters ``p`` in the declaration's order, equality constraints
``g(w, p) = 0``: the collocation defects and continuity conditions of every
phase (:class:`~atl_ocp.ocp.collocation.PhaseGrid`), then the declared
conditions. Everything is built once per (problem, mesh) and cached
(:func:`transcribe`).
"""

from __future__ import annotations

import hashlib
import math
from functools import lru_cache
from typing import Sequence

import casadi as ca
import numpy as np

from atl_ocp.ocp.acceptance import Acceptance, accept
from atl_ocp.ocp.collocation import Mesh, PhaseGrid, check_grid
from atl_ocp.ocp.declaration import Ends, FreeBoundaryProblem, Named
from atl_ocp.ocp.evaluate import BufferedEvaluator

__all__ = ["Transcription", "transcribe", "IPOPT_DEFAULTS", "Acceptance"]


#: IPOPT options used unless overridden. The problems are square (as many
#: equality constraints as unknowns, no objective), so IPOPT's steps are Newton
#: steps on g = 0. The exact Hessian is kept: with a quasi-Newton Hessian
#: IPOPT's inertia correction misfires on these KKT matrices and stalls.
IPOPT_DEFAULTS: dict = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-10,
    "constr_viol_tol": 1e-10,
    "acceptable_tol": 1e-9,
    "acceptable_constr_viol_tol": 1e-9,
    "acceptable_iter": 3,
    "max_iter": 200,
    "nlp_scaling_method": "none",
    # MUMPS' scaling and permutation analysis costs more than the whole
    # factorisation at this size; accuracy is unchanged (checked by the tests).
    "mumps_permuting_scaling": 0,
    "mumps_scaling": 0,
    "mu_strategy": "monotone",
    "warm_start_init_point": "yes",
}


class Transcription:
    """A :class:`~atl_ocp.ocp.declaration.FreeBoundaryProblem` transcribed on one mesh.

    Parameters
    ----------
    problem : FreeBoundaryProblem
        The declaration.
    mesh : Mesh
        Discretisation of every phase.

    Attributes
    ----------
    problem : FreeBoundaryProblem
        The declaration.
    mesh : Mesh
        The mesh given.
    phases : dict of str to PhaseGrid
        Index maps of the phases, by name (declaration order).
    scalar : dict of str to int
        Position of each unknown scalar in the decision vector.
    n : int
        Length of the decision vector (equals the number of constraints).
    n_p : int
        Number of parameters.
    n_collocation : int
        Number of collocation and continuity constraints (the first entries
        of ``g``; the declared conditions follow).
    condition_names : tuple of str
        Names of the declared conditions, in order.
    g : casadi.Function
        ``g(w, p) -> residual``.
    jac_w, jac_p : casadi.Function
        Sparse Jacobians of ``g`` with respect to ``w`` and ``p``.
    certificate : casadi.Function
        ``certificate(w, p) -> (ode, violation, probe)``: for every ODE (the
        phases' states in order) the largest scaled residual
        ``max |dz/ds - f(z)| / max(1, max |f|)`` on the check grid
        (:func:`~atl_ocp.ocp.collocation.check_grid`), ``max |g|``, and a sum
        of every evaluated quantity (not finite if any of them is not).
    certificate_ode : casadi.Function
        ``certificate_ode(w, p) -> (ode, probe)``: its ODE part alone.
    """

    def __init__(self, problem: FreeBoundaryProblem, mesh: Mesh) -> None:
        self.problem = problem
        self.mesh = mesh
        self.phases: dict[str, PhaseGrid] = {}
        offset = 0
        for ph in problem.phases:
            grid = PhaseGrid(ph.name, len(ph.states), mesh, offset=offset)
            self.phases[ph.name] = grid
            offset += grid.size
        self.scalar = {name: offset + i for i, name in enumerate(problem.unknowns)}
        self.n = offset + len(problem.unknowns)
        self.n_p = len(problem.parameters)

        d = mesh.degree
        self.n_collocation = sum(mesh.intervals * (d + 1) * grid.nx for grid in self.phases.values())
        # the declared conditions on symbols of the end states only (cheap), for their names and count
        es = {ph.name: (ca.SX.sym("z0", len(ph.states)), ca.SX.sym("z1", len(ph.states))) for ph in problem.phases}
        qs, ps = ca.SX.sym("q", len(problem.unknowns)), ca.SX.sym("p", self.n_p)
        named = self.declared_conditions(
            es, Named(problem.unknowns, [qs[i] for i in range(len(problem.unknowns))]),
            Named(problem.parameters, [ps[i] for i in range(self.n_p)]))
        self.condition_names = tuple(name for name, _ in named)
        if self.n_collocation + len(named) != self.n:
            raise ValueError(f"problem {problem.name!r} is not square on {mesh}: {self.n_collocation + len(named)} "
                             f"conditions for {self.n} unknowns ({len(named)} declared conditions, "
                             f"{len(problem.unknowns)} unknown scalars)")
        self._symbolic_graph = None  # (w, p, g) as SX, built on first need (a cache miss or IPOPT)
        self._function_set = None  # the compiled functions, cached on disk if the problem says so (see _function)
        self._solvers: dict = {}
        self._evals: dict = {}  # buffer-bound evaluators by name (made on first use)
        self._newton: dict = {}  # Newton correctors by options (see newton)
        self._reduced = None  # the system without quadrature states (see reduced)

    # --- the symbolic NLP and the compiled functions ----------------------
    def symbols(self):
        """``(w, p, g)``: the decision vector, parameters and conditions as CasADi SX (built once).

        For functions built on top of the transcription (a fold's test
        function, the adjoint sensitivities); compile them with :meth:`compiled`.
        """
        if self._symbolic_graph is None:
            problem = self.problem
            w = ca.SX.sym("w", self.n)
            p = ca.SX.sym("p", self.n_p)
            q, pn = self.named_scalars(w), Named(problem.parameters, [p[i] for i in range(self.n_p)])
            g = []
            for ph in problem.phases:
                grid = self.phases[ph.name]
                g += grid.constraints(w, ph.length(q, pn), lambda z, ph=ph: ph.f(z, q, pn), ca.vertcat)
            ends = {ph.name: (w[self.phases[ph.name].first], w[self.phases[ph.name].last]) for ph in problem.phases}
            gv = ca.vertcat(*g, *[e for _, e in self.declared_conditions(ends, q, pn)])
            assert gv.numel() == self.n, (gv.numel(), self.n)
            self._symbolic_graph = (w, p, gv)
        return self._symbolic_graph

    @property
    def _w(self):
        return self.symbols()[0]

    @property
    def _p(self):
        return self.symbols()[1]

    @property
    def _g(self):
        return self.symbols()[2]

    def compiled(self, name: str, build, **extra) -> ca.Function:
        """The compiled function ``name``: from memory, the on-disk cache (:mod:`atl_ocp.ocp.cache`), or ``build()``.

        ``extra`` (JSON-serialisable) distinguishes variants of one name in the cache key.
        """
        if self._function_set is None:
            from atl_ocp.ocp.cache import FunctionSet, source_fingerprint

            m = self.mesh
            key = None if self.problem.cache_key is None else {
                "problem": self.problem.cache_key, "mesh": [m.intervals, m.degree, m.scheme],
                "sources": source_fingerprint(tuple(self.problem.sources))}
            self._function_set = FunctionSet(f"the {self.problem.name} problem on the {m.intervals} x {m.degree} "
                                             f"mesh", key)
        return self._function_set.get(name, build, **extra)

    @property
    def g(self) -> ca.Function:
        """``g(w, p) -> residual``."""
        return self.compiled("g", lambda: ca.Function("g", [self._w, self._p], [self._g], ["w", "p"], ["g"]))

    @property
    def jac_w(self) -> ca.Function:
        """Sparse Jacobian of ``g`` with respect to ``w``."""
        return self.compiled("jac_w", lambda: ca.Function("jac_w", [self._w, self._p],
                                                           [ca.jacobian(self._g, self._w)], ["w", "p"], ["J"]))

    @property
    def jac_p(self) -> ca.Function:
        """Sparse Jacobian of ``g`` with respect to ``p``."""
        return self.compiled("jac_p", lambda: ca.Function("jac_p", [self._w, self._p],
                                                           [ca.jacobian(self._g, self._p)], ["w", "p"], ["Jp"]))

    @property
    def certificate_ode(self) -> ca.Function:
        """``certificate_ode(w, p) -> (ode, probe)``: the fine-grid ODE check alone."""
        return self.compiled("certificate_ode", self._certificate_ode_function)

    @property
    def certificate(self) -> ca.Function:
        """``certificate(w, p) -> (ode, violation, probe)`` (see the class docstring)."""
        return self.compiled("certificate", self._certificate_function)

    # --- declaration helpers ---------------------------------------------
    def named_scalars(self, w) -> Named:
        """The unknown scalars of ``w`` (an expression or array) by name."""
        return Named(self.problem.unknowns, [w[self.scalar[n]] for n in self.problem.unknowns])

    def declared_conditions(self, ends: dict, q: Named, p: Named) -> list:
        """The declared conditions at the phases' end states ``ends[name] = (start, end)`` (sequences)."""
        e = Ends({ph.name: (Named(ph.states, [s[i] for i in range(len(ph.states))]),
                            Named(ph.states, [t[i] for i in range(len(ph.states))]))
                  for ph in self.problem.phases for s, t in [ends[ph.name]]})
        out = list(self.problem.conditions(e, q, p))
        for item in out:
            if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str)):
                raise TypeError(f"problem {self.problem.name!r}: conditions must be (name, residual) pairs, got {item!r}")
        return out

    def lengths(self, w: np.ndarray, p: Sequence[float]) -> dict[str, float]:
        """Each phase's arc length at ``w`` and parameter values ``p``."""
        q = Named(self.problem.unknowns, [float(w[self.scalar[n]]) for n in self.problem.unknowns])
        pn = Named(self.problem.parameters, [float(v) for v in p])
        return {ph.name: float(ph.length(q, pn)) for ph in self.problem.phases}

    def state_names(self) -> list[str]:
        """``"phase, state"`` for every ODE, in the certificate's order."""
        return [f"{ph.name}, {s}" for ph in self.problem.phases for s in ph.states]

    def _certificate_ode_function(self) -> ca.Function:
        """The fine-grid ODE check of a solution as one CasADi function: ``(w, p) -> (ode, probe)``.

        Built on MX: the interpolation to the check grid is a sparse matrix
        product and every operation acts on whole vectors, which evaluates
        about three times faster than the same expressions expanded to SX.
        """
        import scipy.sparse as sps  # local: only a build of the certificate needs it

        w, p = ca.MX.sym("w", self.n), ca.MX.sym("p", self.n_p)
        q, pn = self.named_scalars(w), Named(self.problem.parameters, [p[i] for i in range(self.n_p)])
        xi = check_grid(self.mesh)
        ode = []
        probe = ca.MX(0)
        for decl in self.problem.phases:
            ph = self.phases[decl.name]
            length = decl.length(q, pn)
            M, dM = ph._interpolation_matrices(xi)
            V = ca.reshape(w[ph.block], ph.nx, ph.n_points)  # column j: the states at stored point j
            Z = ca.mtimes(V, ca.DM(sps.csc_matrix(M.T)))
            dZ = ca.mtimes(V, ca.DM(sps.csc_matrix(dM.T))) / length
            F = ca.vertcat(*[f if f.numel() > 1 else ca.repmat(f, 1, len(xi))
                             for f in (ca.MX(e) for e in decl.f([Z[i, :] for i in range(ph.nx)], q, pn))])
            R = ca.fabs(dZ - F)
            for i in range(ph.nx):
                ode.append(ca.mmax(R[i, :]) / ca.fmax(1.0, ca.mmax(ca.fabs(F[i, :]))))
            probe += ca.sum2(ca.sum1(F)) + ca.sum2(ca.sum1(dZ))
        return ca.Function("certificate_ode", [w, p], [ca.vertcat(*ode), probe], ["w", "p"], ["ode", "probe"])

    def _certificate_function(self) -> ca.Function:
        """:attr:`certificate_ode` with ``max |g|`` (see the class docstring)."""
        w, p = ca.MX.sym("w", self.n), ca.MX.sym("p", self.n_p)
        ode, probe = self.certificate_ode(w, p)
        gv = self.g(w, p)
        return ca.Function("certificate", [w, p], [ode, ca.mmax(ca.fabs(gv)), probe + ca.sum1(gv)],
                           ["w", "p"], ["ode", "violation", "probe"])

    # --- the reduced system and the compiled steps -------------------------
    @property
    def reduced(self):
        """The Newton system without the quadrature states (:class:`~atl_ocp.ocp.reduced.ReducedSystem`, built on first use)."""
        if self._reduced is None:
            from atl_ocp.ocp.reduced import ReducedSystem

            self._reduced = ReducedSystem(self)
        return self._reduced

    def step_function(self, k: int = 0, tangent: bool = True) -> ca.Function:
        """One certified Newton step as a single CasADi function (built on first use, cached).

        ``(w, p) -> (w_new, dw_dp_k, ode, violation, probe)`` with the tangent,
        ``(w, p) -> (w_new, ode, violation, probe)`` without. The step is
        taken on the :attr:`reduced` system (the quadrature states
        eliminated, exactly): ``v = w[select]``, ``v_new = v - J(v)^-1 g(v)``,
        ``w_new = expand(v_new)``, and the tangent ``dw/dp_k`` is the image of
        ``-J(v)^-1 dg/dp_k`` from the same factorisation. ``J`` is factorised
        by CasADi's sparse QR (its structure analysed once, when the function
        is built). Only the entries ``w[select]`` of the input are read.

        The last three outputs certify ``w_new`` like :attr:`certificate`:
        the fine-grid ODE residuals of all states on the full vector, and the
        violation ``max |g|`` over the reduced conditions at ``v_new`` (equal
        to the full conditions up to round-off; the eliminated defects hold
        by construction of ``expand``).

        Parameters
        ----------
        k : int
            The parameter of the tangent.
        tangent : bool
            Whether the step also returns the tangent (one more right-hand
            side in the QR solve).
        """
        if tangent:
            return self.compiled("newton_step", lambda: self._newton_step_function(k, True), k=k)
        return self.compiled("newton_step_plain", lambda: self._newton_step_function(k, False))

    def _newton_step_function(self, k: int, tangent: bool) -> ca.Function:
        R = self.reduced
        w, p = ca.MX.sym("w", self.n), ca.MX.sym("p", self.n_p)
        v = w[R.select.tolist()]
        if tangent:
            gv, J, gd = R.system_for(k)(v, p)
            X = ca.solve(J, ca.horzcat(gv, gd), "qr")
            w_new, t, g_new = R.expand_for(k)(v - X[:, 0], p, -X[:, 1])
        else:
            gv, J = R.system_gJ(v, p)
            w_new, g_new = R.expand_w(v - ca.solve(J, gv, "qr"), p)
        ode, probe = self.certificate_ode(w_new, p)
        viol = ca.mmax(ca.fabs(g_new))
        probe = probe + ca.sum1(g_new)
        name = self.problem.parameters[k]
        if tangent:
            return ca.Function("newton_step", [w, p], [w_new, t, ode, viol, probe],
                               ["w", "p"], ["w_new", f"dw_d{name}", "ode", "violation", "probe"])
        return ca.Function("newton_step_plain", [w, p], [w_new, ode, viol, probe],
                           ["w", "p"], ["w_new", "ode", "violation", "probe"])

    def full_step_function(self, k: int = 0) -> ca.Function:
        """:meth:`step_function` on the full system (every state a collocation unknown), for comparison."""
        def build():
            w, p = ca.MX.sym("w", self.n), ca.MX.sym("p", self.n_p)
            rhs = ca.horzcat(self.g(w, p), self.jac_p(w, p)[:, k])
            X = ca.solve(self.jac_w(w, p), rhs, "qr")
            w_new = w - X[:, 0]
            ode, viol, probe = self.certificate(w_new, p)
            return ca.Function("newton_step_full", [w, p], [w_new, -X[:, 1], ode, viol, probe],
                               ["w", "p"], ["w_new", "dw_dp", "ode", "violation", "probe"])

        return self.compiled("newton_step_full", build, k=k)

    def _evaluator(self, name: str, fn: ca.Function) -> BufferedEvaluator:
        ev = self._evals.get(name)
        if ev is None:
            ev = self._evals[name] = BufferedEvaluator(fn, self.n, self.n_p)
        return ev

    def certified_step(self, w: np.ndarray, *p: float, tangent: bool = True,
                       k: int = 0) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, float]:
        """One Newton step from ``w`` with the tangent there and the certificate of the new iterate.

        Parameters
        ----------
        w : ndarray, shape (n,)
            Current iterate.
        *p : float
            Parameter values, in the declaration's order.
        tangent : bool, optional
            Also return the tangent ``dw/dp_k``. The step is the same either
            way: the tangent step's function is called and its tangent
            dropped (its iterate, certificate and violation are bitwise those
            of the tangent-free :meth:`step_function` ``(k, False)``, at a
            small cost per step, ``scripts/bench_curve.py``), so that a
            process loads one compiled step, not two (``scripts/bench_cache.py``).
        k : int, optional
            The parameter of the tangent.

        Returns
        -------
        w_new : ndarray, shape (n,)
            The Newton iterate of the reduced system, expanded.
        dw_dp : ndarray, shape (n,), or None
            Tangent at ``w`` from the same factorisation (None without ``tangent``).
        ode : ndarray
            Fine-grid ODE residuals of ``w_new`` (as in :meth:`certify`).
        violation : float
            ``max |g|`` of the reduced conditions at ``w_new`` (``inf`` if
            anything is not finite).
        """
        k = k if tangent else 0
        ev = self._evaluator(f"step{k}", self.step_function(k, True))
        w_new, t, ode, viol, probe = ev(w, *p)
        t = t.copy() if tangent else None
        if not math.isfinite(probe[0]) or not np.isfinite(w_new).all():
            return w_new.copy(), t, np.full(ode.shape, math.inf), math.inf
        return w_new.copy(), t, ode.copy(), float(viol[0])

    def certify(self, w: np.ndarray, *p: float) -> tuple[np.ndarray, float]:
        """Fine-grid ODE residuals and condition violation of ``w`` (one compiled call).

        Parameters
        ----------
        w : ndarray, shape (n,)
            Decision vector.
        *p : float
            Parameter values.

        Returns
        -------
        ode : ndarray
            Largest scaled residual of each ODE on the check grid (the
            phases' states in order); all ``inf`` if anything evaluated is
            not finite.
        violation : float
            ``max |g(w, p)|`` (``inf`` if not finite).
        """
        ode, viol, probe = self._evaluator("certificate", self.certificate)(w, *p)
        if not np.isfinite(probe[0]):
            return np.full(ode.shape, math.inf), math.inf
        return ode.copy(), float(viol[0])

    def residual(self, w: np.ndarray, *p: float) -> np.ndarray:
        """``g(w, p)`` as a NumPy array, evaluated without CasADi's DM conversions."""
        (out,) = self._evaluator("g", self.g)(w, *p)
        return out.copy()

    def newton(self, options=None):
        """The :class:`~atl_ocp.ocp.newton.NewtonCorrector` of this transcription for ``options`` (one per option set).

        Shared by the callers in this process; it keeps evaluation buffers and
        its last LU, so it is not thread-safe.
        """
        from atl_ocp.ocp.newton import NewtonCorrector, NewtonOptions

        options = options or NewtonOptions()
        if options not in self._newton:
            self._newton[options] = NewtonCorrector(self, options)
        return self._newton[options]

    def solver(self, options: dict | None = None) -> ca.Function:
        """IPOPT instance of the square feasibility NLP (cached per option set).

        Parameters
        ----------
        options : dict or None
            IPOPT options that override :data:`IPOPT_DEFAULTS`.

        Returns
        -------
        casadi.Function
            Called with ``x0``, ``p`` and bounds ``lbg = ubg = 0``.
        """
        opts = dict(IPOPT_DEFAULTS)
        if options:
            opts.update(options)
        key = tuple(sorted((k, str(v)) for k, v in opts.items()))
        if key not in self._solvers:
            name = f"atl_{self.problem.name}"

            def build():
                nlp = {"x": self._w, "p": self._p, "f": ca.SX(0), "g": self._g}
                return ca.nlpsol(name, "ipopt", nlp, {"ipopt": opts, "print_time": False, "error_on_fail": False})

            digest = hashlib.sha256(repr(key).encode()).hexdigest()[:16]
            self._solvers[key] = self.compiled(name, build, ipopt=digest)
        return self._solvers[key]

    def guess(self, *p: float) -> np.ndarray:
        """The declaration's starting guess at parameter values ``p``.

        Raises
        ------
        ValueError
            If the problem declares no guess.
        """
        if self.problem.guess is None:
            raise ValueError(f"problem {self.problem.name!r} declares no starting guess")
        return np.asarray(self.problem.guess(self, p), dtype=float)

    def admissible(self, w: np.ndarray, *p: float) -> str:
        """The declaration's admissibility check (empty when it declares none or ``w`` passes)."""
        if self.problem.admissible is None:
            return ""
        return self.problem.admissible(self, w, p)

    def accept(self, w: np.ndarray, p: Sequence[float], tol, certificate: tuple | None = None,
               scale: float = 1.0) -> Acceptance:
        """The one acceptance test of a solution (:func:`atl_ocp.ocp.acceptance.accept` on this transcription)."""
        return accept(self, w, p, tol, certificate, scale)

    def transfer(self, other: "Transcription", w_other: np.ndarray) -> np.ndarray:
        """Interpolate ``w_other``, a decision vector of ``other`` (same problem), onto this mesh."""
        w = np.zeros(self.n)
        for name, ph_new in self.phases.items():
            z, _ = other.phases[name].interpolate(w_other, ph_new.xi_points())
            w[ph_new.block] = z.ravel()
        for name, i in self.scalar.items():
            w[i] = w_other[other.scalar[name]]
        return w


@lru_cache(maxsize=32)
def transcribe(problem: FreeBoundaryProblem, mesh: Mesh) -> Transcription:
    """The :class:`Transcription` of ``problem`` on ``mesh``, built once and cached (up to 32)."""
    return Transcription(problem, mesh)
