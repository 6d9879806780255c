"""The racquet declared on the problem layer: one arm in two phases, the front condition, the factor c.

The physics is :mod:`atl_ocp.physics.racquet` (lengths in ``ell = sqrt(K/G_c)``).
One arm of the head is modelled, from the front (``s = 0``) to the apex on
the axis (``s = s_a``), in two phases split at the widest point ``s_w``
(where ``theta`` returns to 0), so that the half-width is a phase's end value
and converges at the collocation order of the mesh points:

* ``neck``, ``s in [0, s_w]``: from the front, curving away from the axis,
  through the inflection, to the widest point;
* ``crown``, ``s in [s_w, s_a]``: from the widest point over to the apex.

Unknown scalars ``s_w`` and ``s_a`` (half the strip length in the head);
parameters ``tau = t/ell`` and ``chi``, the number of layers the adhesion
criterion counts (1: the paper's jump of the inner layer's energy density;
2: the energy release of both arms; :data:`~atl_ocp.physics.racquet.ARMS_COUNTED`).
The 14 conditions (:func:`head_conditions` and :func:`front_condition`):
the front at ``(tau/2, 0)`` with ``theta = 0`` and no axial force (the stem
is unloaded), the criterion ``chi u(0)^2/2 = 1``, continuity at ``s_w``,
``theta(s_w) = 0``, and the apex on the axis at right angles.

Solving it (:func:`solve_racquet`, :func:`racquet_factor_curve`,
:func:`racquet_fold`, :class:`RacquetSolution`) is
:mod:`atl_ocp.solving.racquet`, as the loop's is :mod:`atl_ocp.solving.loop.solve`;
those names are also importable from here (imported on first use).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from atl_ocp.ocp.declaration import FreeBoundaryProblem, Phase
from atl_ocp.ocp.transcription import Transcription
from atl_ocp.physics import racquet as model

#: Names of :mod:`atl_ocp.solving.racquet` offered here too (imported on first use: no import cycle).
_SOLVING = ("DEFAULT_MESH", "RacquetSolution", "RacquetCurve", "RacquetSolveError", "solve_racquet",
            "racquet_factor_curve", "racquet_fold")

__all__ = ["RACQUET", "head_energy", "head_conditions", "front_condition", "racquet_guess", "racquet_phases",
           *_SOLVING]


def head_conditions(ends, q, p) -> list:
    """The 13 conditions of the head without the adhesion criterion, as ``(name, residual)`` pairs.

    Parameters
    ----------
    ends : Ends
        End states of the phases ``neck`` and ``crown``.
    q : Named
        Unknown scalars (``s_w``, ``s_a``).
    p : Named
        Parameters (``tau``, ...).

    Returns
    -------
    list of (str, expression)
    """
    a0, a1, b0, b1 = ends.neck.start, ends.neck.end, ends.crown.start, ends.crown.end
    out = [
        ("x(0) = tau/2 (offset stem)", a0.x - 0.5 * p.tau),
        ("y(0) = 0", a0.y),
        ("theta(0) = 0 (parallel to the stem)", a0.theta),
        ("n_y(0) = 0 (stem unloaded)", model.axial_force(a0.theta, a0.n1, a0.n3, lib=ca)),
    ]
    out += [(f"[{name}]_s_w = 0", a1[i] - b0[i]) for i, name in enumerate(model.STATES)]
    out += [
        ("theta(s_w) = 0 (widest point)", a1.theta),
        ("x(s_a) = 0 (apex on the axis)", b1.x),
        ("theta(s_a) = -pi/2 (apex across the axis)", b1.theta + 0.5 * math.pi),
    ]
    return out


def front_condition(ends, q, p) -> tuple:
    """The adhesion criterion at the front, ``chi u(0)^2/2 = 1`` (``G_c ell^2/K = 1``).

    Parameters
    ----------
    ends, q, p
        As :func:`head_conditions` (``p.chi``: the layers counted).

    Returns
    -------
    tuple of (str, expression)
    """
    return ("chi u(0)^2/2 = 1 (adhesion at the front)", p.chi * model.energy_density(ends.neck.start.u) - 1.0)


def _conditions(ends, q, p) -> list:
    return head_conditions(ends, q, p) + [front_condition(ends, q, p)]


def racquet_phases() -> tuple[Phase, Phase]:
    """The two phases of an arm, ``neck`` on ``[0, s_w]`` and ``crown`` on ``[s_w, s_a]``.

    Both are the single-layer elastica :func:`~atl_ocp.physics.racquet.rhs_arm`
    with the states :data:`~atl_ocp.physics.racquet.STATES`; their lengths
    read the unknown scalars ``s_w`` and ``s_a``.

    Returns
    -------
    tuple of Phase
    """
    rhs = lambda z, q, p: model.rhs_arm(z, lib=ca)  # noqa: E731
    return (Phase("neck", model.STATES, rhs, lambda q, p: q.s_w),
            Phase("crown", model.STATES, rhs, lambda q, p: q.s_a - q.s_w))


def racquet_guess(tr: Transcription, p) -> np.ndarray:
    """A rough teardrop: the neck's angle a half sine of amplitude 0.6, the crown a quarter circle.

    Lengths scale with ``1/u0`` (``u0 = sqrt(2/chi)``, the front curvature
    of the criterion); the force is ``(u0^2, 0)``. Neither end condition of
    the apex holds; the solver finds the racquet from here.

    Parameters
    ----------
    tr : Transcription
        The racquet's transcription.
    p : sequence of float
        ``(tau, chi, ...)``.

    Returns
    -------
    ndarray, shape (tr.n,)
    """
    tau, chi = float(p[0]), float(p[1])
    u0 = math.sqrt(2.0 / chi)
    s_w, s_c = 2.0 / u0, 1.0 / u0
    w = np.zeros(tr.n)
    start = np.array([0.5 * tau, 0.0])
    for name, length, th_of, dth_of in (
        ("neck", s_w, lambda xi: 0.6 * np.sin(math.pi * xi), lambda xi: 0.6 * math.pi * np.cos(math.pi * xi)),
        ("crown", s_c, lambda xi: -0.5 * math.pi * xi, lambda xi: -0.5 * math.pi + 0 * xi),
    ):
        ph = tr.phases[name]
        fine = np.linspace(0.0, 1.0, 2001)
        th_f = th_of(fine)
        dx = np.r_[0.0, np.cumsum(0.5 * (np.sin(th_f[1:]) + np.sin(th_f[:-1])) * np.diff(fine) * length)]
        dy = np.r_[0.0, np.cumsum(0.5 * (np.cos(th_f[1:]) + np.cos(th_f[:-1])) * np.diff(fine) * length)]
        xi = ph.xi_points()
        th = th_of(xi)
        z = np.zeros((len(xi), ph.nx))
        z[:, 0] = start[0] + np.interp(xi, fine, dx)
        z[:, 1] = start[1] + np.interp(xi, fine, dy)
        z[:, 2] = th
        z[:, 3] = u0**2 * np.cos(th)
        z[:, 4] = u0**2 * np.sin(th)
        z[:, 5] = dth_of(xi) / length
        w[ph.block] = z.ravel()
        start = start + np.array([dx[-1], dy[-1]])
    w[tr.scalar["s_w"]] = s_w
    w[tr.scalar["s_a"]] = s_w + s_c
    return w


def _admissible(tr: Transcription, w: np.ndarray, p) -> str:
    s_w, s_a = w[tr.scalar["s_w"]], w[tr.scalar["s_a"]]
    if not (0.0 < s_w < s_a):
        return f"phases out of order (s_w={s_w:.6g}, s_a={s_a:.6g})"
    # the stored points strictly inside each phase (Radau's last root is the phase's end)
    inner = [(ph.values(w)[m], m) for ph in (tr.phases["neck"], tr.phases["crown"])
             for xi in [ph.xi_points()] for m in [(xi > 0) & (xi < 1)]]
    (neck, _), (crown, _) = inner
    i_th, i_x, i_u = model.STATES.index("theta"), model.STATES.index("x"), model.STATES.index("u")
    u0 = tr.phases["neck"].values(w)[0, i_u]
    if not u0 > 0:
        return f"the arm does not curve away from the axis at the front (u(0)={u0:.6g})"
    if not np.all(neck[:, i_th] > 0):
        return "the neck turns back before the widest point (theta <= 0 inside it)"
    if not np.all((crown[:, i_th] < 0) & (crown[:, i_th] > -math.pi)):
        return "the crown is not a single turn over to the apex (theta outside (-pi, 0) inside it)"
    if not (np.all(neck[:, i_x] > 0) and np.all(crown[:, i_x] > 0)):
        return "the arm crosses the axis before the apex"
    tau = float(p[0])
    if tau > 0:  # the strip's faces at r +- (tau/2) d1, d1 = (cos theta, -sin theta)
        both = np.vstack([neck, crown])
        if not np.all(np.abs(both[:, i_u]) * 0.5 * tau < 1):
            return "the strip is bent tighter than its half-thickness (a face would have a cusp)"
        if not np.all(both[:, i_x] - 0.5 * tau * np.cos(both[:, i_th]) > 0):
            return "the arms' inner faces cross the axis (the two arms would overlap)"
    return ""


def head_energy(tr: Transcription, w: np.ndarray, p) -> float:
    """Bending energy of the head, both arms (``K/ell``), by the collocation quadrature.

    Parameters
    ----------
    tr : Transcription
        A transcription of a problem with the phases of :func:`racquet_phases`.
    w : ndarray
        Its decision vector.
    p : sequence of float
        Its parameter values.

    Returns
    -------
    float
    """
    iu = model.STATES.index("u")
    lengths = tr.lengths(w, p)
    return 2.0 * sum(lengths[name] * tr.phases[name].quadrature(w, lambda z: model.energy_density(z[:, iu]))
                     for name in ("neck", "crown"))


#: The racquet's declaration (one arm; see the module docstring).
RACQUET = FreeBoundaryProblem(
    name="racquet",
    phases=racquet_phases(),
    unknowns=("s_w", "s_a"),
    parameters=("tau", "chi"),
    conditions=_conditions,
    guess=racquet_guess,
    admissible=_admissible,
)


def __getattr__(name: str):
    if name in _SOLVING:
        from atl_ocp.solving import racquet as solving

        return getattr(solving, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
