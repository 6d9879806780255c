"""Physics of the adhesive tape loop: pure functions with no grid.

Every function here works on floats, NumPy arrays and CasADi symbols alike:
pass ``lib=casadi`` (or any module with ``sin``/``cos``) for symbolic use.

Glossary (non-dimensional; lengths by L, forces by K/L^2, moments by K/L,
energies by K/L; names follow the paper)

=============  ===========================================================
symbol         meaning
=============  ===========================================================
``s``          arc length from the inner free end (s = 0) to the outer end
``s1``         free boundary: end of the overlap's inner layer A
``s2``         free boundary: start of the overlap's outer layer C
``delta``      overlap Delta/L, measured along the A/C interface
``tau``        thickness t/L
``gamma``      adhesion strength G_c L^2/D
``x, y``       centreline position (r_1, r_3 of the paper), r' = (sin th, cos th)
``theta``      tangent angle (paper's theta), th' = u
``u``          curvature u_2
``n1, n3``     internal force components on d_1 and d_3 (A: equivalent rod)
``H_C``        constant Hamiltonian of region C, n3_C + u_C^2/2
``mbar``       moment of the equivalent rod that replaces A and C together
``s_C, s_I``   arc length of region C and of the A/C interface, on A
=============  ===========================================================

Regions: A = [0, s1] (inner layer of the overlap), B = (s1, s2) (the single
layer loop), C = (s2, 1) (outer layer, parallel to A at distance tau on its
outer side), D = beyond s = 1 (the peeled overhang, unloaded).

State vectors used by the collocation (order matters and is named in
:data:`STATES_A` and :data:`STATES_B`)::

    A: x, y, theta, n1, n3, u, s_C, s_I
    B: x, y, theta, n1, n3, u
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np

__all__ = [
    "STATES_A",
    "STATES_B",
    "mbar",
    "dmbar_du",
    "rhs_A",
    "rhs_B",
    "energy_density_A",
    "energy_density_B",
    "curvature_C",
    "position_C",
    "force_C",
    "gamma_paper",
    "gamma_energy_tau0",
    "hamiltonian_B",
    "scaling_gamma",
]

#: Names of the state components of region A, in the order used everywhere.
STATES_A: tuple[str, ...] = ("x", "y", "theta", "n1", "n3", "u", "s_C", "s_I")
#: Names of the state components of region B, in the order used everywhere.
STATES_B: tuple[str, ...] = ("x", "y", "theta", "n1", "n3", "u")

Num = Any  # float, numpy array or CasADi expression


def mbar(u: Num, tau: Num, H_C: Num) -> Num:
    """Moment of the equivalent rod replacing layers A and C.

    ``mbar(u) = u + u/(1+tau u) - (tau/2) (u/(1+tau u))^2 + H_C tau``
    (paper eq. ``equivalent_moment_constitutive``, non-dimensional).

    Parameters
    ----------
    u : float, array or CasADi expression
        Curvature of A's centreline.
    tau : float or expression
        Thickness t/L.
    H_C : float or expression
        Hamiltonian of region C.

    Returns
    -------
    Same type as ``u``
        The moment ``mbar``.
    """
    uc = u / (1 + tau * u)
    return u + uc - 0.5 * tau * uc * uc + H_C * tau


def dmbar_du(u: Num, tau: Num) -> Num:
    """Derivative of :func:`mbar` with respect to ``u``: ``1 + (1 + tau u)^-3``.

    This is the paper's long denominator of eq. ``bvp_A_u2`` simplified.

    Parameters
    ----------
    u : float, array or CasADi expression
        Curvature of A's centreline.
    tau : float or expression
        Thickness t/L.

    Returns
    -------
    Same type as ``u``
        ``dmbar/du`` at ``u``.
    """
    w = 1 + tau * u
    return 1 + 1 / (w * w * w)


def rhs_A(z: Any, tau: Num, *, lib: ModuleType = np) -> list[Num]:
    """Right-hand side d/ds_A of the state of region A (equivalent rod).

    Parameters
    ----------
    z : sequence of 8
        ``x, y, theta, n1, n3, u, s_C, s_I`` (see :data:`STATES_A`).
    tau : float or expression
        Thickness.
    lib : module
        Provides ``sin`` and ``cos`` (``numpy`` or ``casadi``).

    Returns
    -------
    list of 8 expressions
        Derivatives in the order of :data:`STATES_A`.
    """
    th, n1, n3, u = z[2], z[3], z[4], z[5]
    return [
        lib.sin(th),
        lib.cos(th),
        u,
        -u * n3,
        u * n1,
        -n1 / dmbar_du(u, tau),
        1 + tau * u,
        1 + 0.5 * tau * u,
    ]


def rhs_B(z: Any, *, lib: ModuleType = np) -> list[Num]:
    """Right-hand side d/ds of the state of region B (a plain elastica).

    Parameters
    ----------
    z : sequence of 6
        ``x, y, theta, n1, n3, u`` (see :data:`STATES_B`).
    lib : module
        Provides ``sin`` and ``cos``.

    Returns
    -------
    list of 6 expressions
        ``x', y', theta', n1', n3', u'`` in the order of :data:`STATES_B`.
    """
    th, n1, n3, u = z[2], z[3], z[4], z[5]
    return [lib.sin(th), lib.cos(th), u, -u * n3, u * n1, -n1]


def energy_density_A(u: Num, tau: Num) -> Num:
    """Bending energy of layers A and C per unit arc length of A.

    ``u^2/2 + u^2 / (2 (1 + tau u))``: A's own density plus C's, written on A
    (``u_C = u/(1+tau u)``, ``ds_C = (1+tau u) ds_A``).

    Parameters
    ----------
    u : float, array or CasADi expression
        Curvature of A's centreline.
    tau : float or expression
        Thickness t/L.

    Returns
    -------
    Same type as ``u``
        Energy density per unit arc length of A.
    """
    return 0.5 * u * u + 0.5 * u * u / (1 + tau * u)


def energy_density_B(u: Num) -> Num:
    """Bending energy density of region B, ``u^2/2``.

    Parameters
    ----------
    u : float, array or CasADi expression
        Curvature of B.

    Returns
    -------
    Same type as ``u``
        Energy density per unit arc length.
    """
    return 0.5 * u * u


def curvature_C(u_A: Num, tau: Num) -> Num:
    """Curvature of region C from A's: ``u_C = u_A / (1 + tau u_A)``.

    Parameters
    ----------
    u_A : float, array or CasADi expression
        Curvature of A at the same material section.
    tau : float or expression
        Thickness t/L.

    Returns
    -------
    Same type as ``u_A``
        Curvature ``u_C`` of layer C.
    """
    return u_A / (1 + tau * u_A)


def position_C(x_A: Num, y_A: Num, theta_A: Num, tau: Num, *, lib: ModuleType = np) -> tuple[Num, Num]:
    """Centreline of region C: ``r_C = r_A - tau d1_A``, ``d1 = (cos th, -sin th)``.

    Parameters
    ----------
    x_A, y_A : float, array or CasADi expression
        Position of A's centreline.
    theta_A : float, array or CasADi expression
        Tangent angle of A.
    tau : float or expression
        Thickness t/L.
    lib : module
        Provides ``sin`` and ``cos`` (``numpy`` or ``casadi``).

    Returns
    -------
    x_C, y_C : same type as ``x_A``
        Position of C's centreline.
    """
    return x_A - tau * lib.cos(theta_A), y_A + tau * lib.sin(theta_A)


def force_C(u_A: Num, n1_bar: Num, tau: Num, H_C: Num) -> tuple[Num, Num]:
    """Internal force of layer C (components on its own d1, d3).

    ``n3_C = H_C - u_C^2/2`` (Hamiltonian of C) and ``n1_C = -du_C/ds_C``
    (moment balance of C), with ``du_A/ds_A = -n1_bar / mbar'(u_A)``.

    Parameters
    ----------
    u_A : float, array or CasADi expression
        Curvature of A.
    n1_bar : float, array or CasADi expression
        Force ``n1`` of the equivalent rod (A and C together).
    tau : float or expression
        Thickness t/L.
    H_C : float or expression
        Hamiltonian of region C.

    Returns
    -------
    n1_C, n3_C : same type as ``u_A``
        Force of layer C on its own d1 and d3.
    """
    w = 1 + tau * u_A
    uc = u_A / w
    du_A = -n1_bar / dmbar_du(u_A, tau)
    duc_ds_c = du_A / (w * w) / w
    return -duc_ds_c, H_C - 0.5 * uc * uc


def hamiltonian_B(n3: Num, u: Num) -> Num:
    """Hamiltonian of region B, ``n3 + u^2/2`` (constant along B).

    Parameters
    ----------
    n3 : float, array or CasADi expression
        Force component on d3.
    u : float, array or CasADi expression
        Curvature.

    Returns
    -------
    Same type as ``u``
        The Hamiltonian.
    """
    return n3 + 0.5 * u * u


def gamma_paper(u_A_s1: Num, u_B_s1: Num) -> Num:
    """The paper's adhesion criterion: jump of the inner layer's energy density at s1.

    ``gamma_paper = (u_B(s1)^2 - u_A(s1)^2) / 2``.

    Parameters
    ----------
    u_A_s1 : float, array or CasADi expression
        Curvature of A at s1.
    u_B_s1 : float, array or CasADi expression
        Curvature of B at s1.

    Returns
    -------
    Same type as ``u_A_s1``
        Critical adhesion strength gamma of the paper.
    """
    return 0.5 * (u_B_s1 * u_B_s1 - u_A_s1 * u_A_s1)


def gamma_energy_tau0(u_A_s1: Num) -> Num:
    """Energy-consistent criterion at zero thickness: ``gamma_energy = u_A(s1)^2``.

    Parameters
    ----------
    u_A_s1 : float, array or CasADi expression
        Curvature of A at s1.

    Returns
    -------
    Same type as ``u_A_s1``
        Critical adhesion strength gamma at tau = 0.
    """
    return u_A_s1 * u_A_s1


def scaling_gamma(delta: Num) -> Num:
    """The paper's scaling model, ``gamma = 2 pi^2 / (1 - delta)^2``.

    Parameters
    ----------
    delta : float, array or CasADi expression
        Overlap Delta/L.

    Returns
    -------
    Same type as ``delta``
        Adhesion strength gamma predicted by the scaling model.
    """
    return 2 * math.pi**2 / (1 - delta) ** 2
