"""An independent discretisation of the ribbon loop: a discrete developable strip minimised directly.

A check on the collocation (:mod:`atl_ocp.solving.ribbon`) that shares none of
its equations: no moment, no costate, no conjugate energy, no junction
condition. The ring A + B (zero thickness) is cut into ``N`` straight edges,
edge ``i`` carrying a unit quaternion ``q_i`` (its frame ``d1, d2, d3``);
positions follow as ``r_{i+1} = r_i + h_i d3(q_i)``. At the joint between
edges ``i`` and ``j`` the discrete curvature-twist is
``u = 2 vec(q_i^* q_j) / l`` (``l`` the joint's length) and

- the centreline is a geodesic of the strip: ``u1 = 0`` at every joint
  (an equality constraint);
- Sadowsky (``width = 0``): the joint's energy is ``l k_eff W(u2, u3)`` with
  the corrected density written directly in ``(k, t)``
  (:func:`~atl_ocp.physics.ribbon.sadowsky_density`: ``(k^2 + t^2)^2/(2k^2)``
  or ``2 t^2``), ``k_eff`` the series stiffness of the two half-edges
  (2 in the bilayer A, 1 in B);
- Wunderlich (``width > 0``): each joint carries its own ``eta_j`` with the
  constraint ``u3 = eta_j u2``, and the energy of the edge between joints is
  ``h f((w/L) (eta_{j+1} - eta_j)/h)`` times the joints' mean of
  ``k^2 (1 + eta^2)^2 / 2`` (trapezoid rule). The closing joint meets C's
  frame ``q_0 e3(n pi)`` and C's ``eta`` is ``(-1)^n eta_0``.

IPOPT minimises the energy subject to ``|q_i| = 1``, closure
``sum h_i d3(q_i) = 0``, ``q_0`` fixed, and the constraints above; the KKT
point is certified independently. Stability at fixed overlap: the smallest
eigenvalue of the Lagrangian's Hessian on the tangent space of all the
constraints (every mode, out of plane included), divided by the mean edge length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.analysis.twisted_rods import _circle, _edges

__all__ = ["DiscreteRibbonResult", "minimise_ribbon", "minimise_flat_arc", "smoothed_sadowsky_density",
           "frames_at_edges", "rod_stability"]


@dataclass(frozen=True)
class DiscreteRibbonResult:
    """A minimiser of the discrete ribbon loop's energy.

    Attributes
    ----------
    delta, width : float
        Overlap and ``w/L``.
    half_twists, edges : int
    energy : float
        Discrete elastic energy of A, B and C (K/L).
    min_eigenvalue : float
        Smallest eigenvalue of the reduced Hessian (all modes at fixed overlap) over the mean edge length.
    max_t_over_k, min_k : float
        ``max |t/k|`` and ``min |k|`` over the joints.
    quaternions : ndarray, shape (N, 4)
    status : str
        IPOPT's return status.
    max_abs_v : float
        ``max |v|`` over the edges (Wunderlich; 0 for Sadowsky).
    v_at_bound : int
        Edges where ``|v|`` sits at its bound ``2 - 1e-6`` (the edge singularity; their rows join the
        constraints of the KKT check and of the second variation).
    eta : ndarray, shape (N,) or None
        Wunderlich: ``eta`` at the joints (joint ``i`` at ``s = h_0 + ... + h_i``; the last is the closing joint).
    closure_force : ndarray, shape (3,) or None
        The multipliers of the closure ``sum h_i d3(q_i) = 0`` (the internal force, up to its sign).
    smoothing : float
        Sadowsky: the half-width of the window about the switch ``k^2 = t^2`` where the density was made C2
        (:func:`smoothed_sadowsky_density`; 0: not smoothed).
    switch_gap : float
        Sadowsky: ``min |k^2/t^2 - 1|`` over the joints (how near a joint is to the switch).
    one_sided : tuple of float
        With a smoothing: the smallest eigenvalues of the second variation of the unsmoothed density at this
        point (the multipliers the same) with the joints within ``2 smoothing`` of the switch on its flat and
        on its classical side; ``min_eigenvalue`` is the smaller.
    exact_stationarity : float
        With a smoothing: the scaled stationarity of the unsmoothed density (C1: one gradient) at this point.
    """

    delta: float
    width: float
    half_twists: int
    edges: int
    energy: float
    min_eigenvalue: float
    max_t_over_k: float
    min_k: float
    quaternions: np.ndarray
    status: str
    max_abs_v: float = 0.0
    v_at_bound: int = 0
    eta: np.ndarray | None = None
    closure_force: np.ndarray | None = None
    smoothing: float = 0.0
    switch_gap: float = float("nan")
    one_sided: tuple = ()
    exact_stationarity: float = float("nan")


#: The switch's smoothing widths of :func:`minimise_flat_arc`, each minimisation started on the last.
SMOOTHINGS: tuple[float, ...] = (0.1, 0.03, 0.01, 0.003, 0.001, 0.0003)


def _quintic(x0: float, x1: float, left: tuple, right: tuple) -> np.ndarray:
    """Coefficients in ``s = (x - x0)/(x1 - x0)`` of the quintic with value, slope and curvature (in x)
    ``left`` at ``x0`` and ``right`` at ``x1``."""
    H = x1 - x0
    A = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
                  [1, 1, 1, 1, 1, 1], [0, 1, 2, 3, 4, 5], [0, 0, 2, 6, 12, 20]], dtype=float)
    b = np.array([left[0], left[1] * H, left[2] * H * H, right[0], right[1] * H, right[2] * H * H])
    return np.linalg.solve(A, b)


def smoothed_sadowsky_density(k, t, smoothing: float, switch: float = 1.0):
    """The corrected Sadowsky density (CasADi) with its switch made C2: ``t^2 phi(x)``, ``x = k^2/t^2``.

    ``phi = (1 + x)^2/(2x)`` for ``x >= 1`` and 2 below is only C1 at ``x = 1`` (its curvature jumps from
    0 to 1); within ``|x - 1| < smoothing`` it is replaced by the quintic matching value, slope and
    curvature at both ends (:func:`atl_ocp.physics.ribbon.sadowsky_density` outside the window, exactly).
    ``smoothing = 0``: the density itself, its branch chosen at ``x = switch`` (``switch`` above 1 puts the
    joints just past the switch on the flat branch, below 1 on the classical one: the two one-sided second
    variations of a joint at the switch).
    """
    k2, t2 = k * k, t * t
    classical = (k2 + t2) ** 2 / (2.0 * ca.fmax(k2, 1e-300))
    if smoothing <= 0.0:
        return ca.if_else(k2 >= switch * t2, classical, 2.0 * t2)
    x0, x1 = 1.0 - smoothing, 1.0 + smoothing
    c = _quintic(x0, x1, (2.0, 0.0, 0.0), ((1.0 + x1) ** 2 / (2.0 * x1), 0.5 * (1.0 - 1.0 / x1 ** 2), 1.0 / x1 ** 3))
    z = (k2 / ca.fmax(t2, 1e-300) - x0) / (x1 - x0)
    window = t2 * (c[0] + z * (c[1] + z * (c[2] + z * (c[3] + z * (c[4] + z * c[5])))))
    return ca.if_else(k2 >= x1 * t2, classical, ca.if_else(k2 <= x0 * t2, 2.0 * t2, window))


#: Bound on ``|v| = (w/L) |eta'|`` in the discrete Wunderlich problem (the density is singular at 2).
_V_MAX = 2.0 - 1e-6


def _smooth_eta(x0: np.ndarray, us, Q, h: np.ndarray, width: float) -> np.ndarray:
    """A start for the joints' eta: t/k of the start, clipped to [-1, 1] and smoothed over a few widths."""
    U = np.array(ca.Function("u", [ca.vec(Q)], [ca.horzcat(*[ca.vertcat(*u) for u in us])])(x0.T.ravel()))
    k, t = U[1], U[2]
    eta = np.clip(t / np.where(np.abs(k) > 1e-9, k, 1e-9), -1.0, 1.0)
    m = max(1, int(math.ceil(2.0 * width / float(np.mean(h)))))
    if m > 1:
        ext = np.r_[eta[-m:], eta, eta[:m]]  # the ring's neighbours (the sign flip at the closure ignored: a start)
        eta = np.convolve(ext, np.ones(2 * m + 1) / (2 * m + 1), mode="same")[m:-m]
    return eta


def _inside_the_edge(eta: np.ndarray, h: np.ndarray, width: float, sign_n: float) -> np.ndarray:
    """``eta`` at the joints smoothed (three-point means, the ring's closure flip kept) until every ``|v| < 1.9``.

    The collocation's eta reaches ``|v| = 2`` at the inflection; sampled at the joints a step can exceed it,
    where the discrete density's logarithm is undefined (IPOPT stops at its first evaluation): a start only.
    """
    eta = np.array(eta, dtype=float)
    for _ in range(200):
        prev = np.r_[sign_n * eta[-1], eta[:-1]]
        if np.max(np.abs(width * (eta - prev) / h)) < 1.9:
            break
        nxt = np.r_[eta[1:], sign_n * eta[0]]
        eta = 0.25 * prev + 0.5 * eta + 0.25 * nxt
    return eta


def frames_at_edges(tr, w: np.ndarray, spans: dict, h: np.ndarray) -> np.ndarray:
    """Unit quaternions (4, N) of a collocation solution at the midpoints of edges ``h`` along the ring A + B.

    ``spans``: ``{phase: (start, length)}`` in arc length (a start for a discrete minimiser only).
    """
    s = np.cumsum(h) - 0.5 * h
    out = np.zeros((4, len(h)))
    names = list(spans)
    for i, si in enumerate(s):
        name = next((n for n in names if spans[n][0] <= si < spans[n][0] + spans[n][1]), names[-1])
        start, length = spans[name]
        q = tr.phases[name].interpolate(w, np.array([(si - start) / length]))[0][0][3:7]
        out[:, i] = q / np.linalg.norm(q)
    return out


def _start_from_solution(sol, h: np.ndarray) -> np.ndarray:
    """Quaternions (4, N) of a ribbon collocation solution at the edge midpoints (a start only)."""
    from atl_ocp.ocp.transcription import transcribe
    from atl_ocp.problems.ribbon_wunderlich_a import phase_spans
    from atl_ocp.solving.ribbon_sadowsky import declaration_of, sadowsky_spans

    tr = transcribe(declaration_of(sol), sol.mesh)
    if sol.model == "wunderlich":
        spans = phase_spans(tr, sol.w, sol.width)
    else:
        spans = sadowsky_spans(tr, sol.w)  # A and B, the ring's B, or A, B1, the flat arc Bs, B2
    return frames_at_edges(tr, sol.w, spans, h)


def minimise_ribbon(delta: float, half_twists: int, width: float = 0.0, edges: int = 200,
                    start=None, smoothing: float = 0.0) -> DiscreteRibbonResult:
    """Minimise the discrete ribbon loop's energy on ``edges`` edges.

    Parameters
    ----------
    delta : float
        Overlap (zero thickness; 0: the free ring).
    half_twists : int
        Half-twists ``n``.
    width : float
        ``w/L``; 0 the corrected Sadowsky ribbon.
    edges : int
        Edges of the ring A + B.
    start : RibbonSolution or ndarray (edges, 4), optional
        A start: a collocation solution or quaternions (default: the uniformly twisted circle).
    smoothing : float
        Sadowsky only, in [0, 0.5): the density made C2 within ``|k^2/t^2 - 1| < smoothing``
        (:func:`smoothed_sadowsky_density`; 0: the density itself).

    Returns
    -------
    DiscreteRibbonResult

    Raises
    ------
    RuntimeError
        If IPOPT does not reach a certified KKT point.
    """
    N, width = int(edges), phys.check_width(width)
    if not 0.0 <= float(smoothing) < 0.5 or (smoothing and width > 0):
        raise ValueError(f"smoothing must be in [0, 0.5) and only for width 0, got {smoothing!r} at width {width!r}")
    nA, h, kf = _edges(delta, N)
    Q = ca.SX.sym("Q", 4, N)
    qs = [[Q[j, i] for j in range(4)] for i in range(N)]
    sign_n = -1.0 if half_twists % 2 else 1.0
    eta = ca.SX.sym("eta", N) if width > 0 else None
    E = 0
    g = []
    us = []
    dens = []  # (length * k_eff, u) of each joint (Sadowsky), for the one-sided second variations
    for i in range(N):
        j = (i + 1) % N
        qj = qs[j] if j else rod.quat_mul(qs[0], rod.axis_angle((0.0, 0.0, 1.0), half_twists * math.pi))
        rel = rod.quat_mul(rod.quat_conj(qs[i]), qj)
        length = 0.5 * (h[i] + h[j])
        k_eff = (h[i] + h[j]) / (h[i] / kf[i] + h[j] / kf[j])
        u = [2.0 * rel[m] / length for m in (1, 2, 3)]
        us.append(u)
        g.append(u[0])  # geodesic centreline
        if eta is None and smoothing:
            E += length * k_eff * smoothed_sadowsky_density(u[1], u[2], float(smoothing))
            dens.append((length * k_eff, u))
        elif eta is None:
            E += length * k_eff * phys.sadowsky_density(u[1], u[2], lib=ca)
        else:
            g.append(u[2] - eta[i] * u[1])
    ineq = []
    if eta is not None:
        # edge j lies between joints j-1 and j; joint -1 is the closing joint, seen from C: eta_C = (-1)^n eta
        for j in range(N):
            i = j - 1 if j else N - 1
            eta_prev = eta[i] if j else sign_n * eta[N - 1]
            k_prev = us[i][1] if j else sign_n * us[N - 1][1]
            de = (eta[j] - eta_prev) / h[j]
            ineq.append(width * de)  # |v| < 2: the log's domain, kept by IPOPT's interior
            # trapezoid in the joints' k^2 (1 + eta^2)^2 / 2 (a mean of k would let k alternate at no cost)
            sad = 0.5 * (phys.wunderlich_density(us[j][1], eta[j], 0.0, lib=ca)
                         + phys.wunderlich_density(k_prev, eta_prev, 0.0, lib=ca))
            E += h[j] * kf[j] * sad * phys.wunderlich_factor(width * de, lib=ca)
    if start is None:
        x0 = _circle(h, half_twists)
    elif isinstance(start, np.ndarray):
        x0 = np.asarray(start, float).T
    else:
        x0 = _start_from_solution(start, h)
    d3 = [rod.rotation(q)[2] for q in qs]
    closure = [sum(h[i] * d3[i][m] for i in range(N)) for m in range(3)]
    cons = [Q[m, 0] - float(x0[m, 0]) for m in range(4)] + closure
    cons += [ca.dot(Q[:, i], Q[:, i]) - 1.0 for i in range(1, N)] + g
    x = ca.vec(Q) if eta is None else ca.vertcat(ca.vec(Q), eta)
    gv = ca.vertcat(*cons)
    if eta is None:
        xs0 = x0.T.ravel()
    elif getattr(start, "model", None) == "wunderlich":  # the collocation's own eta at the joints
        from atl_ocp.solving.ribbon_sadowsky import ribbon_surface

        f = ribbon_surface(start, points=4 * N)
        xs0 = np.r_[x0.T.ravel(), _inside_the_edge(np.interp(np.cumsum(h), f["s"], f["eta"]), h, width, sign_n)]
    else:
        xs0 = np.r_[x0.T.ravel(), _inside_the_edge(_smooth_eta(x0, us, Q, h, width), h, width, sign_n)]
    ng = gv.shape[0]
    solver = ca.nlpsol("ribbon", "ipopt", {"x": x, "f": E, "g": ca.vertcat(gv, *ineq)},
                       {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-11, "acceptable_tol": 1e-9,
                                  "max_iter": 1000, "bound_relax_factor": 0.0}, "print_time": False, "error_on_fail": False})
    lbg = np.r_[np.zeros(ng), np.full(len(ineq), -_V_MAX)]
    ubg = np.r_[np.zeros(ng), np.full(len(ineq), _V_MAX)]
    res = solver(x0=xs0, lbg=lbg, ubg=ubg)
    status = solver.stats()["return_status"]
    xs, lam = np.array(res["x"]).ravel(), np.array(res["lam_g"]).ravel()
    # |v| at its bound: the edge singularity (a joint with k = 0 across which eta jumps as far as the
    # strip allows); the active rows join the equality constraints for the KKT check and the tangent space
    active = [ng + i for i in np.where(np.abs(lam[ng:]) > 1e-8)[0]] if ineq else []
    rows = list(range(ng)) + active
    gv = ca.vertcat(gv, *[ineq[i - ng] for i in active]) if active else gv
    lam = lam[rows]
    v_all = np.array(ca.Function("v", [x], [ca.vertcat(*ineq)])(xs)).ravel() if ineq else np.zeros(1)
    grad = np.array(ca.Function("gf", [x], [ca.gradient(E, x)])(xs)).ravel()
    J = np.array(ca.Function("J", [x], [ca.jacobian(gv, x)])(xs))
    stationarity = float(np.max(np.abs(grad + J.T @ lam))) / max(1.0, float(np.max(np.abs(grad))))
    gval = np.array(ca.Function("g", [x], [gv])(xs)).ravel()
    feasibility = float(np.max(np.abs(gval[:ng])))  # the active |v| rows sit at their bound to IPOPT's tolerance
    # an active |v| bound leaves IPOPT at its acceptable level (1e-6 scaled stationarity); else 1e-7
    if not (stationarity < (1e-6 if active else 1e-7) and feasibility < 1e-9):
        raise RuntimeError(f"discrete ribbon loop not minimised for delta={delta}, half_twists={half_twists}, "
                           f"width={width}, edges={N}: IPOPT {status}, stationarity {stationarity:.3g}, "
                           f"feasibility {feasibility:.3g}")
    lag = E + ca.dot(ca.DM(lam), gv)
    H = np.array(ca.Function("H", [x], [ca.hessian(lag, x)[0]])(xs))
    Qf, _ = np.linalg.qr(J.T, mode="complete")
    Z = Qf[:, np.linalg.matrix_rank(J):]
    ev = sla.eigh(Z.T @ H @ Z, eigvals_only=True, subset_by_index=[0, 0]) / float(np.mean(h))
    U = np.array(ca.Function("u", [x], [ca.horzcat(*[ca.vertcat(*u) for u in us])])(xs))
    k, t = U[1], U[2]
    extra = {}
    if dens:
        extra = _one_sided(x, xs, dens, gv, lam, J, Z, float(np.mean(h)), float(smoothing))
        extra["switch_gap"] = float(np.min(np.abs(k * k / np.maximum(t * t, 1e-300) - 1.0)))
        ev = [min(extra["one_sided"])]
    return DiscreteRibbonResult(delta=float(delta), width=width, half_twists=int(half_twists), edges=N,
                                energy=float(res["f"]), min_eigenvalue=float(ev[0]),
                                max_t_over_k=float(np.max(np.abs(t) / np.maximum(np.abs(k), 1e-300))),
                                min_k=float(np.min(np.abs(k))), quaternions=xs[:4 * N].reshape(N, 4), status=status,
                                max_abs_v=float(np.max(np.abs(v_all))), v_at_bound=len(active),
                                eta=None if eta is None else xs[4 * N:].copy(), closure_force=lam[4:7].copy(),
                                smoothing=float(smoothing), **extra)


def _one_sided(x, xs, dens, gv, lam, J, Z, mean_h: float, smoothing: float) -> dict:
    """At a minimiser of the smoothed density: the unsmoothed stationarity and the two one-sided second variations
    (joints within ``2 smoothing`` of the switch on its flat, then on its classical side), same multipliers."""
    out = {}
    for switch in (1.0 + 2.0 * smoothing, 1.0 - 2.0 * smoothing):
        E = sum(w * smoothed_sadowsky_density(u[1], u[2], 0.0, switch) for w, u in dens)
        if not out:  # C1: the gradient does not depend on the side
            grad = np.array(ca.Function("gf", [x], [ca.gradient(E, x)])(xs)).ravel()
            out["exact_stationarity"] = float(np.max(np.abs(grad + J.T @ lam))) / max(1.0, float(np.max(np.abs(grad))))
        H = np.array(ca.Function("H", [x], [ca.hessian(E + ca.dot(ca.DM(lam), gv), x)[0]])(xs))
        out.setdefault("one_sided", ())
        out["one_sided"] += (float(sla.eigh(Z.T @ H @ Z, eigvals_only=True, subset_by_index=[0, 0])[0]) / mean_h,)
    return out


def minimise_flat_arc(sol, edges: int = 100, smoothings: tuple = SMOOTHINGS) -> tuple[DiscreteRibbonResult, list]:
    """The discrete Sadowsky ribbon started on a loop with the flat arc, its switch smoothed ever less.

    On the flat arc ``|t| > |k|`` the density ``2 t^2`` does not depend on ``k`` and at its ends it is only C1
    (its curvature in ``k`` jumps from 0 to 4 ``t^2``): IPOPT's Newton steps on the unsmoothed density cycle
    (from the loop at delta = 0.3 on 100 edges: 1000 iterations, stationarity 0.9). Minimised instead with
    the switch made C2 within ``|k^2/t^2 - 1| < smoothing`` (:func:`smoothed_sadowsky_density`), for each of
    ``smoothings`` in turn, each started on the last minimiser (the first on ``sol``), until no joint lies
    within twice the window (``switch_gap > 2 smoothing``): there the smoothed and the unsmoothed discrete
    ribbons are the same function near the point, so it is a KKT point of the unsmoothed one (its
    ``exact_stationarity``: 6e-14 at delta = 0.3 and 0.4 on 100 edges, window 3e-4) and its second variation
    is theirs (both ``one_sided`` values equal). If the window never empties, the last point's two one-sided
    second variations bound the unsmoothed one at a joint on the switch from either side (the smallest
    eigenvalue is concave in that joint's curvature, which lies between them).

    Returns
    -------
    (DiscreteRibbonResult, list of (smoothing, energy, min_eigenvalue))

    Raises
    ------
    RuntimeError
        If a minimisation reaches no certified KKT point.
    """
    start, path = sol, []
    for eps in smoothings:
        d = minimise_ribbon(sol.delta, sol.half_twists, 0.0, edges=int(edges), start=start, smoothing=float(eps))
        path.append((float(eps), d.energy, d.min_eigenvalue))
        start = d.quaternions
        if d.switch_gap > 2.0 * eps:  # no joint within twice the window: the unsmoothed problem near this point
            break
    return d, path


def rod_stability(sol, edges: int = 100) -> tuple[float, float]:
    """``(smallest eigenvalue, discrete energy)`` of the Kirchhoff rod's twisted loop ``sol`` (zero thickness).

    The discrete rod (:func:`atl_ocp.analysis.twisted_rods.minimise_discrete`) is started from the
    collocation solution's frames, so it stays on its equilibrium; the caller compares the energies
    to make sure it did.
    """
    from atl_ocp.analysis.twisted_rods import minimise_discrete
    from atl_ocp.ocp.transcription import transcribe
    from atl_ocp.problems import twisted as tdecl

    decl = tdecl.ring_declaration if sol.delta == 0.0 else tdecl.twisted_declaration
    tr = transcribe(decl(sol.half_twists), sol.mesh)
    spans = {"B": (0.0, 1.0)} if sol.delta == 0.0 else {"A": (0.0, sol.s1), "B": (sol.s1, sol.s2 - sol.s1)}
    _, h, _ = _edges(sol.delta, int(edges))
    start = frames_at_edges(tr, sol.w, spans, h).T
    d = minimise_discrete(sol.delta, sol.half_twists, sol.beta, sol.c, edges=int(edges), start=start)
    return d.min_eigenvalue, d.energy
