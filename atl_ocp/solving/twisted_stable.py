"""Looking for the stable twisted loop beside an unstable one (zero thickness, the Kirchhoff rod).

When the discrete rod (:mod:`atl_ocp.analysis.twisted_rods`) started on a collocation solution's
frames descends to a lower state, that equilibrium is not a local minimum at fixed overlap. The
descended discrete shape is then mapped to a warm start of the collocation -- positions from
the edges' tangents, frames interpolated between the edges, the body moment from the discrete
curvature-twist at the joints (``M = k (beta u1, u2, c u3)``), the force the closure's multiplier
(constant along a rod without distributed load) -- and the collocation is re-converged from it
(Newton, IPOPT as the fallback). The state returned is certified like any other and labelled by
the discrete rod again; its link is checked (for n = 2 the stable state may close with another
link than the answer it replaces, which only the link tells apart).
"""

from __future__ import annotations

import numpy as np

from atl_ocp.analysis.twisted_rods import _edges, minimise_discrete
from atl_ocp.ocp.errors import NotSolvedError
from atl_ocp.ocp.solve import solve
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import rod
from atl_ocp.problems import twisted as tdecl
from atl_ocp.solving.twisted_thin import TwistedSolution, build_solution

__all__ = ["discrete_to_collocation", "stable_beside"]


def _spans(sol: TwistedSolution) -> dict:
    return {"B": (0.0, 1.0)} if sol.delta == 0.0 else {"A": (0.0, sol.s1), "B": (sol.s1, sol.s2 - sol.s1)}


def discrete_to_collocation(tr: Transcription, sol: TwistedSolution, quaternions: np.ndarray,
                            force: np.ndarray) -> np.ndarray:
    """A decision vector of ``tr`` from a discrete rod's frames (one per edge) and closure force.

    Parameters
    ----------
    tr : Transcription
        The twisted loop's transcription (the solution's declaration and mesh).
    sol : TwistedSolution
        The solution whose overlap, stiffnesses and free boundaries the start takes.
    quaternions : ndarray, shape (N, 4)
        The discrete rod's frames at its edges (edge layout of ``_edges(delta, N)``).
    force : ndarray, shape (3,)
        The internal force (space frame).

    Returns
    -------
    ndarray
        A start for Newton (not an equilibrium of the collocation).
    """
    N = len(quaternions)
    _, h, kf = _edges(sol.delta, N)
    q = np.array(quaternions, dtype=float)
    for i in range(1, N):  # one sign per frame along the rod, for interpolation
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    mid = np.cumsum(h) - 0.5 * h
    joints = np.r_[0.0, np.cumsum(h)]
    d3 = np.array([rod.rotation(qi)[2] for qi in q])
    r = np.r_[np.zeros((1, 3)), np.cumsum(h[:, None] * d3, axis=0)]
    # curvature-twist at the inner joints, from the relative rotation of the two edges
    u = np.zeros((N + 1, 3))
    for j in range(1, N):
        rel = rod.quat_mul(rod.quat_conj(list(q[j - 1])), list(q[j]))
        u[j] = 2.0 * np.asarray(rel[1:]) / (0.5 * (h[j - 1] + h[j]))
    u[0], u[N] = u[1], u[N - 1]
    k_joint = np.r_[kf[0], 0.5 * (kf[:-1] + kf[1:]), kf[-1]]
    M = k_joint[:, None] * u * np.array([sol.beta, 1.0, sol.c])
    w = np.zeros(tr.n)
    for name, (start, length) in _spans(sol).items():
        ph = tr.phases[name]
        s = start + length * ph.xi_points()
        z = np.zeros((len(s), len(rod.STATES)))
        for i in range(3):
            z[:, i] = np.interp(s, joints, r[:, i])
            z[:, 10 + i] = np.interp(s, joints, M[:, i])
            z[:, 7 + i] = force[i]
        qs = np.stack([np.interp(s, mid, q[:, i]) for i in range(4)], axis=1)
        z[:, 3:7] = qs / np.linalg.norm(qs, axis=1, keepdims=True)
        w[ph.block] = z.ravel()
    for name in ("s1", "s2"):
        if name in tr.scalar:
            w[tr.scalar[name]] = getattr(sol, name)
    return w


def stable_beside(sol: TwistedSolution, edges: int = 100, margin: float = 2e-2) -> tuple:
    """The state the discrete rod descends to from ``sol``, re-converged by the collocation, and its label.

    Parameters
    ----------
    sol : TwistedSolution
        A zero-thickness twisted loop.
    edges : int
        Edges of the discrete rod.
    margin : float
        Relative energy drop below which the discrete rod is taken to have stayed on ``sol``.

    Returns
    -------
    (TwistedSolution or None, float, float, str)
        The re-converged state (None if the discrete rod stayed on ``sol`` or the collocation did not
        converge from it), the discrete rod's smallest eigenvalue there and its energy, and a
        one-line note of what happened.
    """
    from atl_ocp.analysis.ribbon_discrete import frames_at_edges

    decl = tdecl.ring_declaration if sol.delta == 0.0 else tdecl.twisted_declaration
    tr = transcribe(decl(sol.half_twists), sol.mesh)
    _, h, _ = _edges(sol.delta, int(edges))
    d = minimise_discrete(sol.delta, sol.half_twists, sol.beta, sol.c, edges=int(edges),
                          start=frames_at_edges(tr, sol.w, _spans(sol), h).T)
    if d.energy >= sol.energy * (1.0 - margin):
        return None, d.min_eigenvalue, d.energy, "the discrete rod stays on this state"
    p = (sol.delta, sol.beta, sol.c) if "s1" in tr.scalar else (0.0, sol.beta, sol.c)
    errors = []
    for sign in (-1.0, 1.0):  # the closure multiplier is the force up to the convention's sign
        w0 = discrete_to_collocation(tr, sol, d.quaternions, sign * d.closure_force)
        try:
            w = solve(tr, p, w0, tolerance=sol.tolerance, ipopt=True).w
        except NotSolvedError as exc:
            errors.append(str(getattr(exc, "status", exc))[:80])
            continue
        new = build_solution(tr, w, sol.delta, sol.half_twists, sol.beta, sol.c, sol.tolerance,
                             f"from the discrete rod's descent ({edges} edges) off an unstable state", 1200)
        if new.energy < sol.energy * (1.0 - margin / 2):
            return new, d.min_eigenvalue, d.energy, "re-converged from the discrete rod's descent"
        errors.append(f"converged back to energy {new.energy:.6g}")
    return None, d.min_eigenvalue, d.energy, ("the collocation did not re-converge from the descended shape: "
                                              + "; ".join(errors))
