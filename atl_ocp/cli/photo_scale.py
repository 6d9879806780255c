"""``atl image --ruler`` and ``--points``: the table's scale or homography given by the user (:mod:`atl_ocp.images.calibration`)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.calibration import Ruler

__all__ = ["ruler_arg", "point_arg", "length_line_of"]


def ruler_arg(text: str) -> Ruler:
    """argparse type of ``--ruler`` (:func:`~atl_ocp.images.calibration.parse_ruler`)."""
    from atl_ocp.images.calibration import parse_ruler

    try:
        return parse_ruler(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def point_arg(text: str) -> tuple[float, float, float, float]:
    """argparse type of one ``--points`` value (:func:`~atl_ocp.images.calibration.parse_point`)."""
    from atl_ocp.images.calibration import parse_point

    try:
        return parse_point(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def length_line_of(args: argparse.Namespace, opts: dict, cl, result, out: dict) -> str:
    """L in metres from --ruler or --points, and its text line ("" without them).

    Parameters
    ----------
    args : argparse.Namespace
        ``atl image`` arguments (``--length``, ``--length-std``).
    opts : dict
        :func:`~atl_ocp.cli.image.fit_options` (``ruler``, ``points``).
    cl : Centreline
    result : Fit or None
    out : dict
        The JSON output: ``L_m``, ``L_m_std``, ``L_source`` (and ``length_deviation_sigma``
        with ``--length``) are added.

    Returns
    -------
    str
    """
    import math

    ruler, points = opts.get("ruler"), opts.get("points")
    if result is None or (ruler is None and points is None) or not math.isfinite(result.delta):
        return ""
    from atl_ocp.images.calibration import length_in_metres

    L, L_std = length_in_metres(result, cl, ruler, points)
    source = "--points" if points is not None else "--ruler"
    out.update(L_m=L, L_m_std=L_std, L_source=source)
    line = f"  L         = {L:.6g} +- {L_std:.2g} m (from {source})"
    if args.length is not None:
        dev = (L - args.length) / math.hypot(L_std, args.length_std or 0.0)
        out["length_deviation_sigma"] = dev
        line += f"; --length {args.length:g} m is {abs(dev):.1f} standard errors from it"
    return line
