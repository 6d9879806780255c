"""The twisted (Moebius) loop declared on the problem layer, at zero thickness.

A strip given ``n`` half-twists before its ends are overlapped (the paper's
concluding open question and its Figure 7; Suryanarayanan, Croll & Singh,
"Adhesive tape loops", arXiv:2512.15203). Each region is a Kirchhoff rod
(:mod:`atl_ocp.physics.rod`): bending stiffness K = 1 about ``d2``,
``beta`` about ``d1`` (in-plane), torsion ``c``.

Regions as in the planar loop: A = [0, s1] the inner layer of the overlap,
B = [s1, s2] the single layer, C = [s2, 1] the outer layer glued on A. At
zero thickness C's centreline is A's and C's frame is A's rotated by
``n pi`` about the tangent, so C's curvature in its own frame is
``(-1)^n (u1, u2)``, ``u3`` and its energy density equals A's: A and C
together are one rod of doubled stiffnesses on A's centreline (phase A,
``k = 2``), whatever ``n``. The half-twists enter only the closure: B ends
where C starts, ``r_B(s2) = r_A(0)`` and ``q_B(s2) = q_A(0) * e3(n pi)``
(three conditions: the vector part of ``(q_A(0) e3(n pi))^* q_B(s2)``
vanishes). With ``r_A(0) = 0`` and ``q_A(0)`` fixed (rigid motion and
``|q| = 1``; Gauss-Legendre collocation keeps ``|q|`` exactly, a quadratic
invariant), continuity of r, q, n and the moment at s1, and the closure, the
ring's statics at the closure follow (n constant, ``m(end) - m(start) =
-(r(end) - r(start)) x n = 0``). Zero thickness fixes ``s1 = delta`` and
``s2 = 1 - delta``.

Decision vector ``w = [A block | B block | s1, s2]``, parameters
``p = (delta, beta, c)``; one declaration per number of half-twists
(:func:`twisted_declaration`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from atl_ocp.ocp.declaration import FreeBoundaryProblem, Phase
from atl_ocp.ocp.transcription import Transcription
from atl_ocp.physics import rod

__all__ = ["twisted_declaration", "closure_quaternion", "circle_guess", "planar_guess",
           "phase_curvature", "STIFFNESS_FACTOR", "ring_declaration",
           "quaternion_norm_defect"]

#: Stiffness multiplier of each phase at zero thickness (A: the glued bilayer A + C).
STIFFNESS_FACTOR: dict[str, float] = {"A": 2.0, "B": 1.0}


def closure_quaternion(half_twists: int) -> list[float]:
    """``q_A(0) * e3(n pi)``: the frame B must reach at s2 (C's frame at its start)."""
    return rod.quat_mul(list(rod.Q_START), rod.axis_angle((0.0, 0.0, 1.0), half_twists * math.pi))


def _conditions_for(half_twists: int, ring: bool = False):
    target_right = rod.axis_angle((0.0, 0.0, 1.0), half_twists * math.pi)

    def conditions(ends, q, p) -> list:
        b0, b1 = ends.B.start, ends.B.end
        a0, a1 = (b0, None) if ring else (ends.A.start, ends.A.end)
        out = [(f"{s}_A(0) = 0", getattr(a0, s)) for s in ("x", "y", "z")]
        out += [(f"{s}_A(0) = {v:.6g}", getattr(a0, s) - v) for s, v in zip(("q0", "q1", "q2", "q3"), rod.Q_START)]
        if not ring:
            out += [(f"[{s}]_s1 = 0", getattr(a1, s) - getattr(b0, s)) for s in rod.STATES]
        out += [(f"{s}_B(s2) = {s}_A(0)", getattr(b1, s) - getattr(a0, s)) for s in ("x", "y", "z")]
        target = rod.quat_mul([getattr(a0, s) for s in ("q0", "q1", "q2", "q3")], target_right)
        rel = rod.quat_mul(rod.quat_conj(target), [getattr(b1, s) for s in ("q0", "q1", "q2", "q3")])
        out += [(f"frame_B(s2) = frame_A(0) e3({half_twists} pi), {i}", rel[i]) for i in (1, 2, 3)]
        if not ring:
            out += [("s1 = delta", q.s1 - p.delta), ("s2 = 1 - delta", q.s2 - 1.0 + p.delta)]
        return out

    return conditions


def _admissible(tr: Transcription, w: np.ndarray, p) -> str:
    s1, s2 = w[tr.scalar["s1"]], w[tr.scalar["s2"]]
    if not (0.0 <= s1 < s2 <= 1.0):
        return f"free boundaries out of order (s1={s1:.6g}, s2={s2:.6g})"
    return ""


@lru_cache(maxsize=8)
def twisted_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The declaration of the zero-thickness loop with ``half_twists`` half-twists (cached).

    Parameters
    ----------
    half_twists : int
        Number ``n`` of half-twists (0: the planar loop in 3-D; 1: Moebius).
    """
    kA, kB = STIFFNESS_FACTOR["A"], STIFFNESS_FACTOR["B"]
    return FreeBoundaryProblem(
        name=f"twisted{half_twists}",
        phases=(
            Phase("A", rod.STATES, lambda z, q, p: rod.rhs(z, p.beta, p.c, kA), lambda q, p: q.s1),
            Phase("B", rod.STATES, lambda z, q, p: rod.rhs(z, p.beta, p.c, kB), lambda q, p: q.s2 - q.s1),
        ),
        unknowns=("s1", "s2"),
        parameters=("delta", "beta", "c"),
        conditions=_conditions_for(half_twists),
        guess=lambda tr, p: circle_guess(tr, float(p[0]), float(p[1]), float(p[2]), half_twists),
        admissible=_admissible,
    )


@lru_cache(maxsize=8)
def ring_declaration(half_twists: int) -> FreeBoundaryProblem:
    """The closed ring without overlap (``delta = 0``): phase B alone, of length 1, closed up to ``n`` half-turns.

    Its own declaration because a phase A of zero length cannot be
    certified (the fine-grid check divides by the phase length).
    """
    return FreeBoundaryProblem(
        name=f"ring{half_twists}",
        phases=(Phase("B", rod.STATES, lambda z, q, p: rod.rhs(z, p.beta, p.c, 1.0), lambda q, p: 1.0),),
        unknowns=(),
        parameters=("delta", "beta", "c"),
        conditions=_conditions_for(half_twists, ring=True),
        guess=lambda tr, p: circle_guess(tr, 0.0, float(p[1]), float(p[2]), half_twists),
    )


def phase_curvature(z: np.ndarray, phase: str, beta: float, c: float) -> np.ndarray:
    """Body curvature-twist ``u`` (rows) of states ``z`` (rows, :data:`~atl_ocp.physics.rod.STATES`) of a phase."""
    return np.stack(rod.curvature(z[:, 10:13].T, beta, c, STIFFNESS_FACTOR[phase]), axis=1)


def _fill(tr: Transcription, w: np.ndarray, name: str, z: np.ndarray) -> None:
    w[tr.phases[name].block] = z.ravel()


def circle_guess(tr: Transcription, delta: float, beta: float, c: float, half_twists: int) -> np.ndarray:
    """The uniformly twisted circle of circumference ``1 - delta`` (twist ``n pi / (1 - delta)``).

    An exact equilibrium of the isotropic rod (``beta = 1``) without overlap:
    ``u = (kappa sin psi, kappa cos psi, psi')``, the force ``c psi' kappa``
    along the binormal. With an overlap it is a starting guess only (the
    bilayer's moment and curvature are not matched).
    """
    ring = 1.0 - delta
    kappa, twist = 2 * math.pi / ring, half_twists * math.pi / ring
    w = np.zeros(tr.n)
    for name, s0, length in (("A", 0.0, delta), ("B", delta, ring - delta)):
        if name not in tr.phases:
            continue
        k = STIFFNESS_FACTOR[name]
        s = s0 + length * tr.phases[name].xi_points()
        th, psi = kappa * s, twist * s
        z = np.zeros((len(s), len(rod.STATES)))
        z[:, 0] = (1 - np.cos(th)) / kappa
        z[:, 1] = np.sin(th) / kappa
        for i in range(len(s)):
            q = rod.quat_mul(rod.quat_mul(list(rod.Q_START), rod.axis_angle((0, 1, 0), th[i])),
                             rod.axis_angle((0, 0, 1), psi[i]))
            z[i, 3:7] = q
        z[:, 7:10] = c * twist * kappa * np.array([0.0, 0.0, -1.0])  # binormal d2 of the planar circle = -e_z
        z[:, 10] = k * beta * kappa * np.sin(psi)
        z[:, 11] = k * kappa * np.cos(psi)
        z[:, 12] = k * c * twist
        _fill(tr, w, name, z)
    if "s1" in tr.scalar:
        w[tr.scalar["s1"]], w[tr.scalar["s2"]] = delta, 1.0 - delta
    return w


def planar_guess(tr: Transcription, planar, planar_tr: Transcription) -> np.ndarray:
    """The planar loop ``planar`` (a :class:`~atl_ocp.solving.loop.solve.LoopSolution` at tau = 0) embedded in 3-D.

    ``r = (x, y, 0)``, the frame rotated by theta about d2, the force
    ``n1 d1 + n3 d3`` and the body moment ``(0, k u, 0)``; an equilibrium
    of the three-dimensional rod for any ``beta`` and ``c`` (no
    out-of-plane moment), up to the two discretisations' difference.
    """
    w = np.zeros(tr.n)
    for name in ("A", "B"):
        z2, _ = planar_tr.phases[name].interpolate(planar.w, tr.phases[name].xi_points())
        x, y, th, n1, n3, u = (z2[:, i] for i in range(6))
        z = np.zeros((len(x), len(rod.STATES)))
        z[:, 0], z[:, 1] = x, y
        for i in range(len(x)):
            z[i, 3:7] = rod.quat_mul(list(rod.Q_START), rod.axis_angle((0, 1, 0), th[i]))
        # d1 = (cos th, -sin th, 0), d3 = (sin th, cos th, 0)
        z[:, 7] = n1 * np.cos(th) + n3 * np.sin(th)
        z[:, 8] = -n1 * np.sin(th) + n3 * np.cos(th)
        z[:, 11] = STIFFNESS_FACTOR[name] * u
        _fill(tr, w, name, z)
    w[tr.scalar["s1"]] = planar.w[planar_tr.scalar["s1"]]
    w[tr.scalar["s2"]] = planar.w[planar_tr.scalar["s2"]]
    return w


def quaternion_norm_defect(tr: Transcription, w: np.ndarray) -> float:
    """Largest ``| |q| - 1 |`` at the mesh points (interval ends) of every phase.

    Gauss-Legendre collocation preserves the quadratic invariant ``|q|^2``
    at the mesh points exactly (not at the interior collocation roots,
    where it holds to the discretisation error).
    """
    d = tr.mesh.degree
    out = 0.0
    for name, ph in tr.phases.items():
        q = ph.values(w)[::d + 1, 3:7]
        out = max(out, float(np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0))))
    return out

