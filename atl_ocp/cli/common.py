"""Argument types shared by the commands: finite numbers within documented bounds.

Every bound is stated in the flag's ``--help`` and enforced by argparse, whose
message names the flag (``argument --mc: ...``). The bounds keep every
accepted input within a bounded run time and memory (docs/robustness.md has
the table and the measured worst cases).
"""

from __future__ import annotations

import argparse
import math
import os
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.ocp.collocation import Mesh

__all__ = ["finite_float", "positive_int", "bounded_float", "bounded_int", "add_mesh_arguments", "mesh_from_args",
           "distinct_outputs", "SI_LENGTH", "MODULUS", "MAX_INTERVALS", "DEFAULT_MESH_ARGS"]

#: The default mesh's (intervals, degree, scheme), spelled here so that building
#: the parser imports no solver (``atl --help`` stays fast); a test checks that
#: they equal :data:`atl_ocp.solving.loop.solve.DEFAULT_MESH`.
DEFAULT_MESH_ARGS: tuple[int, int, str] = (12, 5, "legendre")
#: Lengths in metres accepted (a physical range).
SI_LENGTH = (1e-9, 1e3)
#: Young's moduli in pascals accepted (soft gels to diamond).
MODULUS = (1e3, 1e12)
#: Largest --intervals (:data:`atl_ocp.solving.loop.inputs.MAX_INTERVALS`).
MAX_INTERVALS = 200


def finite_float(text: str) -> float:
    """argparse type: a finite real number.

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    float

    Raises
    ------
    argparse.ArgumentTypeError
        If ``text`` is not a number or not finite.
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def bounded_float(lo: float, hi: float, *, lo_open: bool = False, unit: str = "") -> Callable[[str], float]:
    """argparse type factory: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``).

    Parameters
    ----------
    lo, hi : float
        The bounds.
    lo_open : bool, optional
        Exclude ``lo``.
    unit : str, optional
        Unit named in the message.

    Returns
    -------
    callable
        The argparse type.
    """
    u = f" {unit}" if unit else ""
    rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{u}"

    def parse(text: str) -> float:
        value = finite_float(text)
        if not ((lo < value) if lo_open else (lo <= value)) or not value <= hi:
            raise argparse.ArgumentTypeError(f"must be in {rng}, got {text}")
        return value

    parse.__name__ = f"number in {rng}"
    return parse


def bounded_int(lo: int, hi: int) -> Callable[[str], int]:
    """argparse type factory: an integer in ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : int
        The bounds.

    Returns
    -------
    callable
        The argparse type.
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer in [{lo}, {hi}], got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer in [{lo}, {hi}], got {text}")
        return value

    parse.__name__ = f"integer in [{lo}, {hi}]"
    return parse


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1.

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        If ``text`` is not an integer or is below 1.
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def add_mesh_arguments(p: argparse.ArgumentParser) -> None:
    """Add --intervals, --degree and --scheme (none given: the default mesh, refined automatically).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    intervals, degree, scheme = DEFAULT_MESH_ARGS
    p.add_argument("--intervals", type=bounded_int(1, MAX_INTERVALS), default=None,
                   help=f"collocation intervals per phase, 1 to {MAX_INTERVALS} (default {intervals}, "
                        f"doubled up to twice if the certificate asks; a given mesh is used as is)")
    p.add_argument("--degree", type=bounded_int(1, 9), default=None,
                   help=f"collocation degree, 1 to 9 (default {degree})")
    p.add_argument("--scheme", choices=("legendre", "radau"), default=None,
                   help=f"collocation points (default {scheme})")


def mesh_from_args(args: argparse.Namespace, *, auto: bool = False) -> Mesh | None:
    """The :class:`~atl_ocp.ocp.collocation.Mesh` named by the mesh arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments with ``intervals``, ``degree`` and ``scheme``.
    auto : bool, optional
        Return None when none of them was given (the solver then refines its
        default mesh by itself, as the API does).

    Returns
    -------
    Mesh or None
    """
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving.loop.solve import DEFAULT_MESH

    given = (args.intervals, args.degree, args.scheme)
    if auto and all(v is None for v in given):
        return None
    return Mesh(args.intervals or DEFAULT_MESH.intervals, args.degree or DEFAULT_MESH.degree,
                args.scheme or DEFAULT_MESH.scheme)


def distinct_outputs(**outputs: str | None) -> None:
    """Refuse two outputs of one command that name the same file.

    Parameters
    ----------
    **outputs : str or None
        Flag name (``out``, ``plot``, ...; an upper-case name such as ``PHOTO`` for a positional
        argument, shown as is) -> file name; None for an output not asked for.

    Raises
    ------
    ValueError
        Naming both flags.
    """
    seen: dict[str, str] = {}
    for flag, path in outputs.items():
        if path is None:
            continue
        try:
            key = os.path.realpath(path)
        except (OSError, ValueError):
            key = os.path.abspath(path)
        name = flag if flag.isupper() else "--" + flag.replace("_", "-")  # a positional argument as is
        if key in seen:
            raise ValueError(f"{seen[key]} and {name} name the same file {path}: give two different files")
        seen[key] = name
