"""The discrete ribbon's shape as a start of the Wunderlich collocation: the stable loop beside an
unstable one (:func:`atl_ocp.solving.ribbon.stable_beside`, the ribbon's counterpart of
:mod:`atl_ocp.solving.twisted_stable`) and the loops no Sadowsky loop leads to (n >= 2).

When the discrete ribbon (:mod:`atl_ocp.analysis.ribbon_discrete`) started on a collocation
solution descends to a lower state, that equilibrium is not a local minimum at fixed overlap
(:func:`atl_ocp.solving.ribbon.label_stability`). The descended discrete shape is mapped to a warm
start of the Wunderlich collocation:

- positions from the edges' tangents, frames interpolated between the edges, the force the
  closure's multiplier (constant, either sign tried);
- ``k``, ``t`` from the joints' curvature-twist, ``eta`` the joints' own, ``v = (w/L) eta'`` from the
  edges. The moment has no pointwise law in this model (only ``A = M2 + M3 eta = kf k (1 + eta^2)^2
  f(v)``, the moment conjugate to ``k``, has one; ``M1`` is the geodesic constraint's reaction): it is
  integrated from Kirchhoff's linear equation ``M' = -u x M + (n.d2, -n.d1, 0)`` along the ring and its
  three constants fitted to A's law by least squares (:func:`_moment`); ``p_eta`` is integrated from its
  equation, its constant fitted to ``(w/L) dW/dv`` where ``|v| < 1.5`` (:func:`_p_eta`). (The Sadowsky
  split ``M3 = 2 A eta/(1 + eta^2)``, where ``p_eta' = 0``, was wrong by the whole of ``M3`` at the
  inflection, and Newton diverged from it.)
- the inflection ``si`` (the free boundary the graded phases close in on) where the discrete ``k`` changes
  sign on B, or, on the declaration with the inflection in the overlap
  (:mod:`atl_ocp.problems.ribbon_wunderlich_a`, for a descent whose sign changes of ``k`` all lie in A), in A.

The collocation is re-converged from it by Newton (no IPOPT: on the Wunderlich loop's 13 phases its
solver is a 3.8 GB CasADi function and took 15 GB of memory), certified at the
solution's own tolerance and labelled by the discrete ribbon again; its link is reported beside
the answer's (n = 2 closes like n = 0: only the link tells them apart).
"""

from __future__ import annotations

import numpy as np

from atl_ocp.analysis.ribbon_discrete import minimise_ribbon
from atl_ocp.analysis.twisted_rods import _edges
from atl_ocp.ocp.errors import NotSolvedError
from atl_ocp.ocp.solve import solve
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import ribbon as phys
from atl_ocp.physics import rod
from atl_ocp.problems import ribbon_wunderlich as wdecl
from atl_ocp.problems import twisted as rodloop
from atl_ocp.problems.ribbon_wunderlich_a import inflection_region, phase_spans, wunderlich_a_declaration

__all__ = ["discrete_to_wunderlich", "inflections", "start_from_discrete", "START_EDGES"]

#: Edges of the discrete ribbon that starts the Wunderlich collocation where no Sadowsky loop does (n >= 2).
START_EDGES = 100


def _joint_fields(d, h: np.ndarray, width: float, half_twists: int) -> dict:
    """The discrete ribbon's frames, ``k``, ``t``, ``eta`` and ``v`` as functions sampled along the ring."""
    q = np.array(d.quaternions, dtype=float)
    N = len(q)
    for i in range(1, N):  # one sign per frame along the ring, for interpolation
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    joints = np.cumsum(h)  # joint i between edges i and i + 1 (the last: the closing joint, s = s2)
    u = np.zeros((N, 3))
    closing = rod.quat_mul(list(q[0]), rod.axis_angle((0.0, 0.0, 1.0), half_twists * np.pi))
    for i in range(N):
        qj = q[i + 1] if i + 1 < N else np.asarray(closing)
        rel = np.asarray(rod.quat_mul(rod.quat_conj(list(q[i])), list(qj)))
        rel = rel if rel[0] >= 0 else -rel
        u[i] = 2.0 * rel[1:] / (0.5 * (h[i] + h[(i + 1) % N]))
    sign = -1.0 if half_twists % 2 else 1.0
    eta = np.asarray(d.eta, dtype=float)
    eta_prev = np.r_[sign * eta[-1], eta[:-1]]  # edge j lies between joints j - 1 and j
    v_edge = width * (eta - eta_prev) / h
    # the ring's samples over [0, s2]: the joints, with s = 0 as the closing joint seen from A (C's values flipped)
    s = np.r_[0.0, joints]
    k = np.r_[sign * u[-1, 1], u[:, 1]]
    t = np.r_[u[-1, 2], u[:, 2]]
    e = np.r_[sign * eta[-1], eta]
    mid = joints - 0.5 * h
    return {"q": q, "mid": mid, "s": s, "k": k, "t": t, "eta": e, "v_edge": v_edge, "u": u}


def inflections(d, h: np.ndarray, s1: float, s2: float) -> dict:
    """Where the discrete ribbon's ``k`` changes sign: ``{"A": [...], "B": [...]}`` (arc lengths, interpolated)."""
    f = _joint_fields(d, h, d.width, d.half_twists)
    s, k = f["s"], f["k"]
    out = {"A": [], "B": []}
    for i in np.where(np.sign(k[1:]) * np.sign(k[:-1]) < 0)[0]:
        x = float(s[i] - k[i] * (s[i + 1] - s[i]) / (k[i + 1] - k[i]))
        out["B" if s1 < x < s2 else "A"].append(x)
    return out


def discrete_to_wunderlich(tr: Transcription, sol, d) -> np.ndarray:
    """A decision vector of the Wunderlich transcription ``tr`` from a discrete ribbon ``d`` (see the module).

    Parameters
    ----------
    tr : Transcription
        The Wunderlich loop's transcription (the solution's declaration and mesh).
    sol : RibbonSolution
        The solution whose overlap, width and free boundaries the start takes.
    d : DiscreteRibbonResult
        The discrete ribbon (its frames, ``eta`` and closure force).

    Returns
    -------
    ndarray
        A start for Newton (not an equilibrium of the collocation).
    """
    width, n = sol.width, sol.half_twists
    N = len(d.quaternions)
    _, h, _ = _edges(sol.delta, N)
    f = _joint_fields(d, h, width, n)
    d3 = np.array([rod.rotation(qi)[2] for qi in f["q"]])
    r = np.r_[np.zeros((1, 3)), np.cumsum(h[:, None] * d3, axis=0)]
    w = np.zeros(tr.n)
    for name in ("s1", "s2"):
        if name in tr.scalar:
            w[tr.scalar[name]] = getattr(sol, name)
    if "si" in tr.scalar:
        # the sign change of k nearest the middle of the region the declaration puts it in (odd n: at least one
        # on the ring; even n: si is B's midpoint)
        region = inflection_region(tr.problem)
        si = 0.5 * (sol.s1 + sol.s2) if region == "B" else 0.5 * sol.s1
        flips = inflections(d, h, sol.s1, sol.s2)[region]
        if flips and n % 2:
            si = min(flips, key=lambda x: abs(x - si))
        w[tr.scalar["si"]] = si
    spans = phase_spans(tr, w, width)
    names = sorted(spans, key=lambda m: spans[m][0])
    pts = [spans[m][0] + spans[m][1] * tr.phases[m].xi_points() for m in names]
    s_all = np.concatenate(pts)
    kf = np.concatenate([np.full(len(p), rodloop.STIFFNESS_FACTOR["A" if m.startswith("A") else "B"])
                         for m, p in zip(names, pts)])
    k = np.interp(s_all, f["s"], f["k"])
    eta = np.interp(s_all, f["s"], f["eta"])
    v = np.clip(np.interp(s_all, f["mid"], f["v_edge"]), -1.9, 1.9)
    c = (1.0 + eta * eta) ** 2
    qs = np.stack([np.interp(s_all, f["mid"], f["q"][:, i]) for i in range(4)], axis=1)
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    force = np.asarray(d.closure_force, dtype=float)
    nb = np.array([np.array(rod.rotation(qi)) @ force for qi in qs])  # the force in the body frame
    M = _moment(s_all, k, eta * k, nb, kf * k * c * phys.wunderlich_factor(v), eta)
    A = M[:, 1] + M[:, 2] * eta
    p_eta = _p_eta(s_all, k, eta, M, A, width * 0.5 * kf * k * k * c * _dfactor(v), np.abs(v) < 1.5)
    pos = 0
    for m, p in zip(names, pts):
        z = np.zeros((len(p), len(wdecl.STATES)))
        sl = slice(pos, pos + len(p))
        for i in range(3):
            z[:, i] = np.interp(p, np.r_[0.0, np.cumsum(h)], r[:, i])
        z[:, 3:7] = qs[sl]
        z[:, 7:10] = force
        z[:, 10:13] = M[sl]
        z[:, 13] = eta[sl]
        z[:, 14] = p_eta[sl]
        w[tr.phases[m].block] = z.ravel()
        pos += len(p)
    return w


def _dfactor(v: np.ndarray) -> np.ndarray:
    """``f'(v)`` of the Wunderlich factor (its series near 0)."""
    safe = np.where(np.abs(v) < 1e-3, 1.0, v)
    full = (0.5 / (1.0 + safe / 2.0) + 0.5 / (1.0 - safe / 2.0)) / safe - phys.wunderlich_factor(safe) / safe
    return np.where(np.abs(v) < 1e-3, v / 6.0, full)


def _moment(s, k, t, nb, A_law, eta) -> np.ndarray:
    """The body moment along ``s`` from Kirchhoff's linear equation ``M' = -u x M + (nb2, -nb1, 0)``, ``u = (0, k, t)``,
    its three constants fitted (least squares) to the constitutive ``A = M2 + M3 eta`` (the moment conjugate to k)."""
    n = len(s)
    Y = np.zeros((n, 3, 4))  # the fundamental matrix and the particular solution from M(s0) = 0
    Y[0, :, :3] = np.eye(3)

    def f(i, Yi):
        ux = np.array([[0.0, -t[i], k[i]], [t[i], 0.0, 0.0], [-k[i], 0.0, 0.0]])  # u x (.)
        out = -ux @ Yi
        out[:, 3] += np.array([nb[i, 1], -nb[i, 0], 0.0])
        return out

    for i in range(n - 1):  # Heun's steps on the stored points
        hs = s[i + 1] - s[i]
        k1 = f(i, Y[i])
        Y[i + 1] = Y[i] + 0.5 * hs * (k1 + f(i + 1, Y[i] + hs * k1))
    rows = Y[:, 1, :] + eta[:, None] * Y[:, 2, :]  # A at every point: rows[:, :3] @ M0 + rows[:, 3]
    M0 = np.linalg.lstsq(rows[:, :3], A_law - rows[:, 3], rcond=None)[0]
    return Y[:, :, :3] @ M0 + Y[:, :, 3]


def _p_eta(s, k, eta, M, A, law, where) -> np.ndarray:
    """``p_eta`` from ``p_eta' = -k (M3 - 2 A eta/(1 + eta^2))``, its constant fitted to ``(w/L) dW/dv`` where ``|v| < 1.5``."""
    rate = -k * (M[:, 2] - 2.0 * A * eta / (1.0 + eta * eta))
    P = np.r_[0.0, np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(s))]
    const = float(np.mean((law - P)[where])) if np.any(where) else 0.0
    return P + const


def _with_force(d, force):
    from dataclasses import replace

    return replace(d, closure_force=np.asarray(force, dtype=float))


def start_from_discrete(tr: Transcription, delta: float, half_twists: int, width: float, tol) -> tuple:
    """``(transcription, w)``: a certified Wunderlich solution started from the discrete ribbon minimised from the
    twisted circle.

    The path where the Sadowsky loop (from the rod's) does not exist (n >= 2: the rod's homotopy in beta
    diverges for n = 2). Both signs of the closure multiplier are tried, as in :func:`stable_beside`; Newton only.
    ``tr`` is the declaration with the inflection on B; for odd n a discrete ribbon whose inflections all lie in
    the overlap A is solved on :func:`~atl_ocp.problems.ribbon_wunderlich_a.wunderlich_a_declaration` instead
    (its transcription is returned).

    Raises
    ------
    NotSolvedError
        If the collocation converges from neither start (the last solver status).
    RuntimeError
        If the discrete ribbon reaches no certified KKT point.
    """
    from types import SimpleNamespace

    d = minimise_ribbon(delta, half_twists, width, edges=START_EDGES)
    sol = SimpleNamespace(delta=delta, width=width, half_twists=half_twists, s1=delta, s2=1.0 - delta)
    where = inflections(d, _edges(delta, START_EDGES)[1], delta, 1.0 - delta)
    if half_twists % 2 and where["A"] and not where["B"]:
        tr = transcribe(wunderlich_a_declaration(half_twists), tr.mesh)
    last = None
    for sign in (-1.0, 1.0):
        w0 = discrete_to_wunderlich(tr, sol, _with_force(d, sign * d.closure_force))
        try:
            return tr, solve(tr, (delta, width), w0, tolerance=tol, ipopt=False).w
        except NotSolvedError as exc:
            last = exc
    raise last
