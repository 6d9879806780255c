"""Solving the racquet (:data:`~atl_ocp.problems.racquet.RACQUET`): one thickness, a thickness curve, the fold.

Zero thickness is solved directly from the declaration's guess (the layer's
:func:`~atl_ocp.ocp.solve.solve`: Newton, IPOPT if Newton fails, certified);
a thickness by the layer's natural continuation in ``tau = t/ell`` from there
(:func:`~atl_ocp.ocp.engine.follow`), or by Newton's method from a
racquet at a nearby thickness. The fold of the family in ``tau`` is found by
the layer's pseudo-arclength :func:`~atl_ocp.ocp.engine.follow`.
All lengths are in units of ``ell = sqrt(K/G_c)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.solution import Solution
from atl_ocp.ocp.engine import FollowError, follow
from atl_ocp.ocp.solve import ProblemSolveError, certificate_of, solve, solved
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import racquet as model
from atl_ocp.physics.racquet import ARMS_COUNTED, CRITERIA
from atl_ocp.problems.racquet import RACQUET, head_energy

__all__ = ["DEFAULT_MESH", "RacquetSolution", "RacquetCurve", "RacquetSolveError", "solve_racquet",
           "racquet_factor_curve", "racquet_fold"]


#: Mesh of the racquet's solves: its c agrees with Mesh(16, 8)'s to 1e-13 (``scripts/figure_racquet.py``).
DEFAULT_MESH = Mesh(8, 6)


class RacquetSolveError(ProblemSolveError):
    """A racquet was not solved (the message names the thickness, the criterion and the status)."""


@dataclass(frozen=True, eq=False)
class RacquetSolution(Solution):
    """A certified racquet; every length in units of ``ell = sqrt(K/G_c)``.

    Attributes
    ----------
    tau : float
        Thickness ``t/ell``.
    criterion : str
        Adhesion criterion at the front (``"paper"`` or ``"energy"``).
    c : float
        Width factor ``W/ell`` with ``W`` between the arms' centrelines at the widest point.
    c_outer : float
        ``c + tau``: the width between the outer surfaces (what a ruler on a photograph measures).
    head_length : float
        From the front to the apex, on the centreline.
    head_length_outer : float
        ``head_length + tau/2``: from the front to the apex's outer surface.
    strip_length : float
        Strip length in the head (both arms, ``2 s_a``), on the centreline.
    s_w : float
        Arc length from the front to the widest point.
    force : float
        The arms' force ``P`` (across the axis, in ``K/ell^2``).
    u_front : float
        Curvature at the front (``1/ell``).
    dc_dtau : float
        ``dc/dtau`` (from the tangent of the family); ``dc_outer/dtau = dc_dtau + 1``.
    energy : float
        Bending energy of the head, both arms (``K/ell``).
    mesh : Mesh
    tolerance : Tolerance
    residual : float
        The certificate: ``max(fine-grid ODE residual, max |g|)``.
    w : ndarray
        The decision vector (for :meth:`arm`).
    """

    tau: float
    criterion: str
    c: float
    c_outer: float
    head_length: float
    head_length_outer: float
    strip_length: float
    s_w: float
    force: float
    u_front: float
    dc_dtau: float
    energy: float
    mesh: Mesh
    tolerance: Tolerance
    residual: float
    w: np.ndarray = field(repr=False)

    def transcription(self) -> Transcription:
        """The racquet problem on this solution's mesh."""
        return transcribe(RACQUET, self.mesh)

    def parameter_values(self) -> tuple[float, float]:
        """``(tau, chi)``: the thickness and the number of arms the criterion counts."""
        return (self.tau, float(ARMS_COUNTED[self.criterion]))

    def arm(self, n: int = 200) -> dict[str, np.ndarray]:
        """The right arm sampled from the front to the apex: ``s, x, y, theta, u`` (``n`` points a phase).

        Parameters
        ----------
        n : int
            Points per phase.

        Returns
        -------
        dict of str to ndarray
        """
        tr = transcribe(RACQUET, self.mesh)
        lengths = tr.lengths(self.w, (self.tau, ARMS_COUNTED[self.criterion]))
        out: dict[str, list] = {k: [] for k in ("s", "x", "y", "theta", "u")}
        start = 0.0
        for name in ("neck", "crown"):
            xi = np.linspace(0.0, 1.0, n)
            z, _ = tr.phases[name].interpolate(self.w, xi)
            out["s"].append(start + lengths[name] * xi)
            for k in ("x", "y", "theta", "u"):
                out[k].append(z[:, model.STATES.index(k)])
            start += lengths[name]
        return {k: np.concatenate(v) for k, v in out.items()}

    def to_json(self) -> dict:
        """Plain dict of the scalars (no arrays)."""
        return {"tau": self.tau, "criterion": self.criterion, "c": self.c, "c_outer": self.c_outer,
                "head_length": self.head_length, "head_length_outer": self.head_length_outer,
                "strip_length": self.strip_length, "force": self.force, "u_front": self.u_front,
                "dc_dtau": self.dc_dtau, "residual": self.residual,
                "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme}}


def _check_inputs(t_over_ell, criterion: str) -> float:
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(repr(c) for c in CRITERIA)}, got {criterion!r}")
    try:
        tau = float(t_over_ell)
    except (TypeError, ValueError):
        raise ValueError(f"t_over_ell must be a finite number >= 0, got {t_over_ell!r}") from None
    if not (math.isfinite(tau) and tau >= 0):
        raise ValueError(f"t_over_ell must be a finite number >= 0, got {t_over_ell!r}")
    return tau


def _solution(tr: Transcription, w: np.ndarray, tau: float, criterion: str, tol: Tolerance) -> RacquetSolution:
    chi = ARMS_COUNTED[criterion]
    p = (tau, float(chi))
    res, _, _ = certificate_of(tr, w, p)
    neck, crown = tr.phases["neck"], tr.phases["crown"]
    a0, a1, b1 = neck.values(w)[0], neck.values(w)[-1], crown.values(w)[-1]
    ix, iy, ith, in1, in3, iu = (model.STATES.index(k) for k in ("x", "y", "theta", "n1", "n3", "u"))
    dw = tr.newton().tangent(w, *p, refactor=True)[:, 0]
    energy = head_energy(tr, w, p)
    c = 2.0 * float(a1[ix])
    head = float(b1[iy])
    return RacquetSolution(
        tau=tau, criterion=criterion, c=c, c_outer=c + tau, head_length=head, head_length_outer=head + 0.5 * tau,
        strip_length=2.0 * float(w[tr.scalar["s_a"]]), s_w=float(w[tr.scalar["s_w"]]),
        force=float(model.transverse_force(a0[ith], a0[in1], a0[in3])), u_front=float(a0[iu]),
        dc_dtau=2.0 * float(dw[neck.last.start + ix]), energy=float(energy), mesh=tr.mesh, tolerance=tol,
        residual=res, w=w.copy())


@lru_cache(maxsize=8)
def _zero_thickness(mesh: Mesh, criterion: str, tol: Tolerance) -> np.ndarray:
    tr = transcribe(RACQUET, mesh)
    p = (0.0, float(ARMS_COUNTED[criterion]))
    try:
        return solve(tr, p, tolerance=tol).w
    except ProblemSolveError as exc:
        raise RacquetSolveError("racquet", {"t_over_ell": 0.0}, f"criterion {criterion}: {exc.status}") from None


def _continue(tr: Transcription, criterion: str, taus, tol: Tolerance, start=None) -> np.ndarray:
    """The racquets at ``taus`` by the engine's natural continuation in tau (the start's point dropped)."""
    chi = float(ARMS_COUNTED[criterion])
    tau0, w0 = start if start is not None else (0.0, _zero_thickness(tr.mesh, criterion, tol))
    try:
        br = follow(tr, solved(tr, w0, (tau0, chi), tol), "tau", to=[float(t) for t in taus], tolerance=tol)
        return br.w[1:]
    except (FollowError, ProblemSolveError) as exc:
        fold = racquet_fold(criterion, tr.mesh, tol)
        raise RacquetSolveError("racquet", {"t_over_ell": float(max(taus))},
                                f"criterion {criterion}: {exc} (the family folds at t/ell = {fold:.8g})") from None


def solve_racquet(t_over_ell: float = 0.0, criterion: str = "paper", mesh: Mesh | None = None,
                  tolerance: Tolerance | None = None, *, start: RacquetSolution | None = None) -> RacquetSolution:
    """The racquet at thickness ``t/ell``: its width factor ``c = W/ell``, head length and strip length.

    Zero thickness is solved directly from :func:`racquet_guess`; a thickness
    by natural continuation in ``tau`` from there (the layer's
    :func:`~atl_ocp.ocp.engine.follow`), or by Newton's method from
    ``start`` (a racquet at a nearby thickness) with the continuation from
    ``start`` if that fails.

    Parameters
    ----------
    t_over_ell : float
        Thickness ``t/ell``, ``>= 0`` and below the fold of the family
        (:func:`racquet_fold`: 0.506 for the paper's criterion, 0.716 for the energy one).
    criterion : {"paper", "energy"}
        Adhesion criterion at the front (:mod:`atl_ocp.physics.racquet`).
    mesh : Mesh, optional
        Default :data:`DEFAULT_MESH`.
    tolerance : Tolerance, optional
        Convergence and certification.
    start : RacquetSolution, optional
        A racquet of the same criterion and mesh at a nearby thickness.

    Returns
    -------
    RacquetSolution

    Raises
    ------
    ValueError
        If ``t_over_ell`` is negative or not finite, the criterion unknown or
        ``start`` of another criterion or mesh.
    RacquetSolveError
        If the racquet is not solved (for instance beyond the fold).
    """
    tau = _check_inputs(t_over_ell, criterion)
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    tr = transcribe(RACQUET, mesh)
    if start is not None:
        if start.criterion != criterion or start.mesh != mesh:
            raise ValueError(f"start is a racquet of criterion {start.criterion!r} on {start.mesh}, "
                             f"not {criterion!r} on {mesh}")
        try:
            w = solve(tr, (tau, float(ARMS_COUNTED[criterion])), start.w, tolerance=tol).w
        except ProblemSolveError:
            w = _continue(tr, criterion, [tau], tol, start=(start.tau, start.w))[-1]
    elif tau == 0.0:
        w = _zero_thickness(mesh, criterion, tol)
    else:
        w = _continue(tr, criterion, [tau], tol)[-1]
    return _solution(tr, w, tau, criterion, tol)


@dataclass(frozen=True)
class RacquetCurve:
    """The racquet's factors along a thickness continuation (arrays over ``tau``; lengths in ``ell``).

    Attributes
    ----------
    tau, c, c_outer, head_length, strip_length, dc_dtau, residual : ndarray
        As in :class:`RacquetSolution`, one entry per thickness.
    criterion : str
    mesh : Mesh
    tolerance : Tolerance
    """

    tau: np.ndarray
    c: np.ndarray
    c_outer: np.ndarray
    head_length: np.ndarray
    strip_length: np.ndarray
    dc_dtau: np.ndarray
    residual: np.ndarray
    criterion: str
    mesh: Mesh
    tolerance: Tolerance


def racquet_factor_curve(taus, criterion: str = "paper", mesh: Mesh | None = None,
                         tolerance: Tolerance | None = None) -> RacquetCurve:
    """``c(t/ell)`` and the other factors at increasing thicknesses, by natural continuation from ``tau = 0``.

    Parameters
    ----------
    taus : sequence of float
        Thicknesses ``t/ell``, increasing, ``>= 0``, below the fold.
    criterion : {"paper", "energy"}
        Adhesion criterion.
    mesh : Mesh, optional
        Default :data:`DEFAULT_MESH`.
    tolerance : Tolerance, optional
        Convergence and certification.

    Returns
    -------
    RacquetCurve

    Raises
    ------
    ValueError
        If the thicknesses are not increasing, negative or not finite.
    RacquetSolveError
        If a thickness is not reached.
    """
    taus = [_check_inputs(t, criterion) for t in taus]
    if not taus or any(b <= a for a, b in zip(taus, taus[1:])):
        raise ValueError("taus must be a non-empty increasing sequence")
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    tr = transcribe(RACQUET, mesh)
    ws = _continue(tr, criterion, taus, tol) if taus[-1] > 0 else [_zero_thickness(mesh, criterion, tol)]
    sols = [_solution(tr, w, t, criterion, tol) for t, w in zip(taus, ws)]
    col = lambda name: np.array([getattr(s, name) for s in sols])  # noqa: E731
    return RacquetCurve(np.array(taus), col("c"), col("c_outer"), col("head_length"), col("strip_length"),
                        col("dc_dtau"), col("residual"), criterion, mesh, tol)


@lru_cache(maxsize=8)
def racquet_fold(criterion: str = "paper", mesh: Mesh | None = None, tolerance: Tolerance | None = None) -> float:
    """The thickness ``t/ell`` at which the family of racquets folds (no racquet beyond it).

    Found by the layer's pseudo-arclength :func:`~atl_ocp.ocp.engine.follow`
    from ``tau = 0``. By the scaling of :mod:`atl_ocp.physics.racquet` the
    paper's fold is the energy criterion's divided by ``sqrt(2)``.

    Parameters
    ----------
    criterion : {"paper", "energy"}
    mesh : Mesh, optional
    tolerance : Tolerance, optional

    Returns
    -------
    float

    Raises
    ------
    RacquetSolveError
        If the family ends without a fold.
    """
    _check_inputs(0.0, criterion)
    mesh = mesh or DEFAULT_MESH
    tol = tolerance or Tolerance()
    tr = transcribe(RACQUET, mesh)
    p0 = (0.0, float(ARMS_COUNTED[criterion]))
    w0 = _zero_thickness(mesh, criterion, tol)
    ex = follow(tr, solved(tr, w0, p0, tol), "tau", method="arclength", bounds=(-math.inf, 10.0), tolerance=tol,
                stop_at_fold=True, land=False)
    if not ex.folds:
        raise RacquetSolveError("racquet", {"t_over_ell": float(ex.values[-1])},
                                f"criterion {criterion}: no fold ({ex.end})")
    return float(ex.folds[0].value)
