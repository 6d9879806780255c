"""Validation of the API's arguments: numbers that are numbers, meshes that are meshes.

Shared by :func:`~atl_ocp.solving.loop.solve.solve_loop`, :class:`~atl_ocp.solving.loop.solve.Tolerance`
and the command line. Strings, bytes, bools and arrays are refused where a number is expected
(``TypeError``); numbers out of range are refused with ``ValueError``; every message names the
argument, what it got and what is allowed.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

__all__ = ["NotANumberError", "as_real", "as_int", "check_tolerance", "check_solve_arguments", "MAX_SAMPLES", "MAX_REFINE",
           "MAX_INTERVALS"]

#: Largest number of field samples per region.
MAX_SAMPLES = 100_000
#: Largest number of mesh doublings.
MAX_REFINE = 4
#: Largest number of collocation intervals per phase (a solve on it takes seconds, not minutes).
MAX_INTERVALS = 200


class NotANumberError(TypeError, ValueError):
    """An argument of the wrong type where a number is expected (a TypeError; also a ValueError, as
    before, so that callers catching bad input with ``except ValueError`` still do)."""


def as_real(value: Any, name: str) -> float:
    """``value`` as a float if it is a real number (not a bool, string, bytes or array).

    Parameters
    ----------
    value : object
        The argument.
    name : str
        Its name, for the message.

    Returns
    -------
    float
        The value (finite or not: the caller checks the range).

    Raises
    ------
    TypeError
        If ``value`` is not a real number.
    ValueError
        If it is too large for a float (e.g. ``10**400``).
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise NotANumberError(f"{name} must be a real number, got {type(value).__name__} {value!r:.60}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name} is too large for a float, got {value!r:.40}") from None


def as_int(value: Any, name: str, lo: int, hi: int) -> int:
    """``value`` as an int in ``[lo, hi]`` (bools and floats refused).

    Parameters
    ----------
    value : object
        The argument.
    name : str
        Its name, for the message.
    lo, hi : int
        Allowed range (inclusive).

    Returns
    -------
    int

    Raises
    ------
    TypeError
        If ``value`` is not an integer.
    ValueError
        If it is out of range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise NotANumberError(f"{name} must be an integer in [{lo}, {hi}], got {type(value).__name__} {value!r:.60}")
    v = int(value)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v}")
    return v


def check_tolerance(tol: Any) -> None:
    """Check a :class:`~atl_ocp.solving.loop.solve.Tolerance`: every field a finite positive number.

    Parameters
    ----------
    tol : Tolerance

    Raises
    ------
    TypeError, ValueError
        Naming the field.
    """
    for name in ("ipopt", "constraints", "residual"):
        v = as_real(getattr(tol, name), f"Tolerance.{name}")
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"Tolerance.{name} must be a finite number > 0, got {v!r}")
        if name == "ipopt" and v < 1e-16:
            raise ValueError(f"Tolerance.ipopt must be at least 1e-16 (IPOPT's tol), got {v!r}")


def check_solve_arguments(*, guess: Any, mesh: Any, tolerance: Any, samples: Any, refine: Any, solver: Any,
                          branch: Any) -> int:
    """Check the keyword arguments of :func:`~atl_ocp.solving.loop.solve.solve_loop`; return ``refine`` resolved.

    Parameters
    ----------
    guess, mesh, tolerance, samples, refine, solver, branch
        As passed to ``solve_loop``.

    Returns
    -------
    int
        ``refine``, with its default (2 without a mesh, 0 with one) filled in.

    Raises
    ------
    TypeError, ValueError
        Naming the argument and what is allowed.
    """
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving.loop.branch import BRANCHES
    from atl_ocp.solving.loop.solve import LoopSolution, Tolerance

    if guess is not None and not isinstance(guess, LoopSolution):
        raise TypeError(f"guess must be a LoopSolution or None, got {type(guess).__name__}")
    if mesh is not None:
        if not isinstance(mesh, Mesh):
            raise TypeError(f"mesh must be a Mesh (e.g. Mesh(24)) or None, got {type(mesh).__name__} {mesh!r:.40}")
        if mesh.intervals > MAX_INTERVALS:
            raise ValueError(f"mesh.intervals must be at most {MAX_INTERVALS}, got {mesh.intervals}")
    if tolerance is not None and not isinstance(tolerance, Tolerance):
        raise TypeError(f"tolerance must be a Tolerance or None, got {type(tolerance).__name__}")
    as_int(samples, "samples", 2, MAX_SAMPLES)
    if solver not in ("auto", "ipopt"):
        raise ValueError(f"solver must be 'auto' or 'ipopt', got {solver!r}")
    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {', '.join(map(repr, BRANCHES))}, got {branch!r}")
    if refine is None:
        return 2 if mesh is None else 0
    return as_int(refine, "refine", 0, MAX_REFINE)
