"""Checked inputs of measurements (SI units) and the bending stiffness, shared by the G_c estimates."""

from __future__ import annotations

import math

__all__ = ["bending_stiffness", "check_positive", "check_std", "check_poisson_ratio"]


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
