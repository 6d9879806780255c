"""Checked inputs of measurements (SI units) and the bending stiffness, shared by the G_c estimates."""

from __future__ import annotations

import math

__all__ = ["bending_stiffness", "plate_stiffness", "per_length", "check_positive", "check_std", "check_poisson_ratio",
           "G_C_UNIT", "G_C_PER_LENGTH_UNIT", "strip_stiffness"]

#: The unit of ``G_c`` everywhere (work of adhesion per unit area): ``G_c = gamma D / L^2``.
G_C_UNIT = "J/m^2"
#: The unit of ``G_c_per_length = G_c w`` (per unit length of the front), given where the strip width is.
G_C_PER_LENGTH_UNIT = "J/m"


def _checked(name: str, value: object, allowed: str, ok) -> float:
    """``float(value)`` if it is a finite number with ``ok(v)``, else ValueError "name must be allowed"."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and ok(v)):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return v


def check_positive(name: str, value: object) -> float:
    """A measured input that must be a positive finite number, as a float.

    Parameters
    ----------
    name : str
        The input's name, for the error message (e.g. ``"thickness"``).
    value : object
        The value given (a number or anything ``float()`` accepts).

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    ValueError
        If it is not a number, not finite or not positive; the message names
        the input and what is allowed.
    """
    return _checked(name, value, "a positive finite number", lambda v: v > 0)


def check_std(name: str, value: object) -> float:
    """A standard error of an input: a finite number >= 0, as a float.

    Parameters
    ----------
    name : str
        Its name, for the error message (e.g. ``"thickness_std"``).
    value : object
        The value given.

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    ValueError
        If it is not a number, not finite or negative.
    """
    return _checked(name, value, "a finite number >= 0", lambda v: v >= 0)


def check_poisson_ratio(value: object) -> float:
    """Poisson's ratio nu of an isotropic solid: a finite number in (-1, 0.5], as a float.

    Parameters
    ----------
    value : object
        The value given.

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    ValueError
        If it is not a number or lies outside (-1, 0.5].
    """
    return _checked("poisson_ratio", value, "a finite number in (-1, 0.5]", lambda v: -1.0 < v <= 0.5)


def bending_stiffness(youngs_modulus: float, width: float, thickness: float, poisson_ratio: float) -> float:
    """``K = E w t^3 / (12 (1 - nu^2))`` in N m^2.

    Parameters
    ----------
    youngs_modulus : float
        E (Pa).
    width : float
        Strip width w (m).
    thickness : float
        Strip thickness t (m).
    poisson_ratio : float
        nu.

    Returns
    -------
    float
        Bending stiffness K (N m^2). NumPy arrays are accepted too and broadcast.
    """
    return youngs_modulus * width * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))


def plate_stiffness(youngs_modulus: float, thickness: float, poisson_ratio: float) -> float:
    """``D = E t^3 / (12 (1 - nu^2))`` in N m: the bending stiffness per unit width.

    ``G_c = gamma D / L^2`` is then the work of adhesion per unit area (J/m^2),
    the unit a materials scientist quotes, whatever the strip's width (the
    paper's ``K = D w`` gives ``gamma K / L^2 = G_c w``, per unit length of
    the front, J/m: :func:`per_length`).

    Parameters
    ----------
    youngs_modulus : float
        E (Pa).
    thickness : float
        Strip thickness t (m).
    poisson_ratio : float
        nu.

    Returns
    -------
    float
        D (N m). NumPy arrays are accepted too and broadcast.
    """
    return bending_stiffness(youngs_modulus, 1.0, thickness, poisson_ratio)


def per_length(G_c: float, G_c_std: float, width: float | None, width_std: float = 0.0) -> tuple[float, float]:
    """``(G_c w, its standard error)`` in J/m, or ``(nan, nan)`` without a width.

    Parameters
    ----------
    G_c, G_c_std : float
        Work of adhesion per unit area (J/m^2) and its standard error
        (which has no share of the width).
    width : float or None
        Strip width w (m).
    width_std : float, optional
        Its standard error, independent of the rest.

    Returns
    -------
    (float, float)
    """
    if width is None:
        return math.nan, math.nan
    return G_c * width, math.hypot(G_c_std * width, G_c * width_std)


def strip_stiffness(youngs_modulus: float, width: float | None, thickness: float, poisson_ratio: float,
                    std: dict) -> tuple[float, float]:
    """The strip's ``K = D w`` (N m^2) and its first-order error, ``(nan, nan)`` without a width.

    Parameters
    ----------
    youngs_modulus, width, thickness, poisson_ratio : float
        E (Pa), w (m, or None), t (m), nu.
    std : dict
        Standard errors by ``youngs_modulus``, ``width``, ``thickness``, ``poisson_ratio``.

    Returns
    -------
    (float, float)
    """
    if width is None:
        return math.nan, math.nan
    nu = poisson_ratio
    K = bending_stiffness(youngs_modulus, width, thickness, nu)
    dlnK = {"thickness": 3.0 / thickness, "width": 1.0 / width, "youngs_modulus": 1.0 / youngs_modulus,
            "poisson_ratio": 2 * nu / (1 - nu**2)}
    return K, K * math.sqrt(sum((dlnK[n] * std.get(n, 0.0)) ** 2 for n in dlnK))
