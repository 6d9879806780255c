"""``atl image``: read a photograph of a loop; compare it with the model, or fit the model (and G_c).

With ``--fit`` the model is fitted (:func:`atl_ocp.images.fit.fit`); with the
strip's ``--length --thickness --youngs --poisson`` also G_c (J/m^2; with
``--width`` also ``G_c w`` in J/m; :func:`atl_ocp.images.adhesion.photo_adhesion`). A directory or a glob
pattern fits every photograph into a table (``--out``), in ``--jobs``
worker processes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from typing import TYPE_CHECKING

from .common import MODULUS, SI_LENGTH, bounded_float, bounded_int, distinct_outputs, finite_float
from .photo_scale import length_line_of, point_arg, ruler_arg

#: Largest photograph accepted, in pixels (checked from the file's header before it is decoded).
MAX_PIXELS = 25_000_000
#: Largest pre-blur (pixels) and moving-average windows (points).
MAX_SIGMA = 50.0
MAX_WINDOW = 2001

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.reading import Centreline

#: Keys that ``atl image --json`` always prints (``distance`` too when compared).
JSON_KEYS = ("length_px", "overlap_fraction", "curvature_mean")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl image`` (a loop in a photograph) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser(
        "image", help="centreline and curvature of a loop in a photograph",
        description="Extract the centreline and curvature of a loop from a photograph (paper Appendix A); "
                    "with --delta (and --tau) also align the model loop to it and report the distance. With --fit, fit "
                    "delta, tau and the overhang to it, with standard errors and a verdict (good/poor and why); with "
                    "the strip's --length --thickness --youngs --poisson also G_c = gamma_c(delta, tau) D/L^2 in J/m^2 with "
                    "D = E t^3/(12(1-nu^2)) (and with --width G_c w in J/m): "
                    "equal to it if the loop has an overhang (it sits on the limiting curve), a lower bound if not. "
                    "A directory or a quoted glob pattern with --fit --out TABLE.csv fits every photograph.")
    p.add_argument("photo", help="PNG, JPEG or TIFF image, colour or grey, showing one loop; with --fit also a "
                                 "directory or a quoted glob pattern (one table row per photograph, --out)")
    p.add_argument("--delta", type=finite_float, help="overlap Delta/L of the model loop to compare with")
    p.add_argument("--tau", type=finite_float, help="thickness t/L of the model loop (default 0; needs --delta)")
    p.add_argument("--out", metavar="CSV", help="write the centreline: s,x,y,curvature (with --fit and many "
                                                "photographs: the table, one row per photograph)")
    p.add_argument("--plot", metavar="PNG", help="draw the photograph, centrelines and curvatures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--step", type=bounded_float(0.25, 100.0), default=1.0,
                   help="centreline point spacing in pixels, in [0.25, 100] (default 1)")
    p.add_argument("--smooth-window", type=bounded_int(1, MAX_WINDOW),
                   help=f"centreline moving average, 1 to {MAX_WINDOW} points (default: auto)")
    p.add_argument("--curvature-window", type=bounded_int(1, MAX_WINDOW),
                   help=f"curvature moving average, 1 to {MAX_WINDOW} points (default: auto)")
    p.add_argument("--sigma", type=bounded_float(0.0, MAX_SIGMA), default=1.0,
                   help=f"pre-blur in pixels, in [0, {MAX_SIGMA:g}] (default 1)")
    g = p.add_argument_group("fit and G_c (SI units)")
    g.add_argument("--fit", action="store_true",
                   help="fit delta, tau (held at --tau if given) and the overhang to the photograph")
    for flag, _, text in PHYSICS:
        lo, hi = {"youngs": MODULUS, "poisson": (-1.0, 0.5)}.get(flag, SI_LENGTH)
        g.add_argument(f"--{flag}", type=bounded_float(lo, hi), help=f"{text}, in [{lo:g}, {hi:g}]")
        g.add_argument(f"--{flag}-std", type=bounded_float(0.0, hi if hi > 0 else 1.0), default=0.0,
                       help=f"standard error of --{flag} (default 0)")
    g.add_argument("--criterion", choices=("paper", "energy"), default="paper", help="adhesion criterion (default paper)")
    g.add_argument("--jobs", type=bounded_int(1, 64), default=1,
                   help="worker processes for many photographs, 1 to 64 (default 1)")
    g.add_argument("--no-restarts", action="store_true", help="skip the search for a second minimum (faster)")
    g.add_argument("--time-limit", type=bounded_float(*TIME_LIMIT, unit="s"), default=DEFAULT_TIME_LIMIT, metavar="S",
                   help=f"wall-clock seconds for reading and fitting one photograph, in [{TIME_LIMIT[0]:g}, "
                        f"{TIME_LIMIT[1]:g}] (default {DEFAULT_TIME_LIMIT:g}): after it no loop is solved and the "
                        "verdict is poor, with the time and solves as the reason")
    add_camera_arguments(g, points=True)
    g.add_argument("--ruler", type=ruler_arg, metavar="X1,Y1,X2,Y2,LENGTH",
                   help="two points of the photograph (pixel column, row; in the frame) LENGTH metres apart in the "
                        "table's plane (LENGTH in [1e-6, 1e3], ends at least 50 px apart): the scale, so L in metres "
                        "(and a check of --length); one photograph only")
    p.set_defaults(func=run)


#: Range and default of --time-limit (seconds, per photograph).
TIME_LIMIT = (1.0, 3600.0)
DEFAULT_TIME_LIMIT = 30.0

#: Range of --focal-px (pixels).
FOCAL_PX = (10.0, 1e6)


def add_camera_arguments(g, points: bool = False) -> None:
    """``--focal-px`` and ``--square`` (and ``--points``): how the camera saw the table (shared with ``atl track``).

    Parameters
    ----------
    g : argparse group or parser
    points : bool
        Also ``--points`` (four known points fix the homography).
    """
    c = g.add_mutually_exclusive_group()
    if points:
        c.add_argument("--points", type=point_arg, nargs=4, metavar="C,R,X,Y",
                       help="four points of the photograph (pixel column, row; in the frame) and their positions "
                            "X, Y in the table's plane (metres, within 1e3; e.g. a card's or a checkerboard's corners, "
                            "no three on a line): they fix the homography, so no tilt is fitted, and give L in metres")
    c.add_argument("--focal-px", type=bounded_float(*FOCAL_PX),
                   help=f"the camera's focal length in pixels, in [{FOCAL_PX[0]:g}, {FOCAL_PX[1]:g}] (its principal "
                        "point the photograph's centre): fit the table's tilt as two angles. Default: any tilt, as a "
                        "planar homography of four more parameters (what the photograph cannot tell from delta "
                        "widens delta's error)")
    c.add_argument("--square", action="store_true",
                   help="the camera looked square onto the table: fit no tilt (smaller errors; wrong if it was tilted)")


#: The strip's properties for G_c: flag, keyword of photo_adhesion, help.
PHYSICS = (
    ("length", "length", "strip length inside the loop L (m)"),
    ("thickness", "thickness", "strip thickness t (m)"),
    ("width", "width", "strip width w (m), optional: G_c (J/m^2) does not need it; with it G_c w (J/m) too"),
    ("youngs", "youngs_modulus", "Young's modulus E (Pa)"),
    ("poisson", "poisson_ratio", "Poisson ratio nu in (-1, 0.5]"),
)

#: Keys of ``atl image --fit --json``, first.
FIT_KEYS = ("delta", "delta_std", "tau", "tau_std", "overhang", "overhang_std", "distance", "G_c", "G_c_std",
            "G_c_per_length", "G_c_per_length_std", "bound", "criterion", "verdict", "reason", "overhang_below")


def fit_options(args: argparse.Namespace) -> dict:
    """Options of :func:`atl_ocp.images.batch.fit_photo` from the arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of ``atl image`` or ``atl track``.

    Returns
    -------
    dict

    Raises
    ------
    ValueError
        If only some of the strip's properties are given.
    """
    from atl_ocp.solving.loop.solve import TAU_MAX

    given = [flag for flag, _, _ in PHYSICS if getattr(args, flag) is not None]
    physics = None
    calibrated = getattr(args, "ruler", None) is not None or getattr(args, "points", None) is not None
    if given == ["length"] and calibrated:
        given = []  # --length alone is checked against the ruler's or the points' length, no G_c
    if given:
        missing = [f"--{flag}" for flag, _, _ in PHYSICS if getattr(args, flag) is None and flag != "width"]
        if missing:
            raise ValueError(f"G_c needs all of --length --thickness --youngs --poisson (--width optional); missing "
                             f"{' '.join(missing)}")
        if args.width is None and args.width_std:
            raise ValueError("--width-std needs --width")
        physics = {name: getattr(args, flag) for flag, name, _ in PHYSICS}
        physics.update({f"{name}_std": getattr(args, f"{flag}_std") for flag, name, _ in PHYSICS})
        physics["criterion"] = args.criterion
        from atl_ocp.statespace.inputs import check_poisson_ratio, check_positive, check_std

        for flag, name, _ in PHYSICS:
            if physics[name] is None:
                continue
            if name == "poisson_ratio":
                check_poisson_ratio(physics[name])
            else:
                check_positive(name, physics[name])
            check_std(f"{name}_std", physics[f"{name}_std"])
        if physics["thickness"] / physics["length"] > TAU_MAX:  # before any fit: no such loop exists
            raise ValueError(f"--thickness/--length must be at most {TAU_MAX:g} (t/L), got "
                             f"{physics['thickness'] / physics['length']:.6g}")
    tau, tau_source = args.tau, "--tau" if args.tau is not None else None
    if args.tau is not None:
        if not 0.0 <= args.tau <= TAU_MAX:
            raise ValueError(f"--tau must be in [0, {TAU_MAX}], got {args.tau:g}")
    elif physics is not None:
        # the strip's thickness and length fix tau = t/L: use it (the photograph need not resolve t)
        tau, tau_source = physics["thickness"] / physics["length"], "--thickness/--length"
        if not 0.0 < tau <= TAU_MAX:
            raise ValueError(f"--thickness/--length = {tau:g} is not a thickness t/L in (0, {TAU_MAX}]")
        physics["tau_from_inputs"] = True
    camera = "none" if getattr(args, "square", False) else ("focal" if getattr(args, "focal_px", None) else "general")
    points = None
    if getattr(args, "points", None) is not None:
        from atl_ocp.images.calibration import points_from

        points, camera = points_from(args.points), "fixed"
    return {"tau": tau, "tau_source": tau_source, "physics": physics, "restarts": not args.no_restarts,
            "camera": camera, "focal_px": getattr(args, "focal_px", None),
            "time_limit": getattr(args, "time_limit", None), "points": points,
            "ruler": getattr(args, "ruler", None),
            "extract": {"step": args.step, "smooth_window": args.smooth_window,
                        "curvature_window": args.curvature_window, "sigma": args.sigma}}


def progress_bar(total: int, what: str):
    """A tqdm progress bar on stderr when it is a terminal (none in a log or a pipe); returns ``(update, close)``.

    Parameters
    ----------
    total : int
        Number of items.
    what : str
        Their name.

    Returns
    -------
    update, close : callable
    """
    import sys

    if not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
        return (lambda n=1: None), (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=total, unit=what, file=sys.stderr, leave=False, dynamic_ncols=True)
    return bar.update, bar.close


def centreline_csv(cl: Centreline) -> str:
    """The CSV text of a :class:`~atl_ocp.images.reading.Centreline`: ``s,x,y,curvature``.

    Parameters
    ----------
    cl : Centreline
        The extracted centreline.

    Returns
    -------
    str
        A header row and one row per point, newline-terminated.
    """
    rows = ["s,x,y,curvature"]
    rows += [f"{s:.8f},{x:.8f},{y:.8f},{k:.8g}" for s, x, y, k in zip(cl.s, cl.x, cl.y, cl.curvature)]
    return "\n".join(rows) + "\n"


def _check_image_size(path: str) -> None:
    """Refuse a photograph larger than :data:`MAX_PIXELS` from its header, before decoding it."""
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():  # PIL's own warning for large images: the size is refused below
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                w, h = im.size
    except Image.DecompressionBombError as exc:
        raise ValueError(f"the photograph {path[:80]} is too large: {exc}") from None
    except (OSError, UnidentifiedImageError, ValueError):
        return  # not readable: load_image says why
    if w * h > MAX_PIXELS:
        raise ValueError(f"the photograph {path[:80]} has {w} x {h} pixels; at most {MAX_PIXELS:,} are accepted "
                         f"(scale it down first)")


def run(args: argparse.Namespace) -> int:
    """Run ``atl image``: print the centreline's summary (and the comparison with the model), as text or JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (0).

    Raises
    ------
    ValueError
        If an output name is bad, ``--tau`` is given without ``--delta``, or the
        photograph cannot be read.
    SolveError
        If a solve fails.
    """
    from atl_ocp.images.reading import compare, extract_centreline, load_image
    from atl_ocp.io import atomic_write_text, check_output_path

    distinct_outputs(PHOTO=args.photo, out=args.out, plot=args.plot)
    _check_image_size(args.photo)
    if args.fit:
        return run_fit(args)
    if args.jobs != 1 or any(getattr(args, flag) is not None for flag, _, _ in PHYSICS):
        raise ValueError("--jobs and the strip's properties (--length ...) need --fit")
    if args.out is not None:
        check_output_path(args.out)
    if args.plot is not None:
        check_output_path(args.plot, figure=True)
    if args.tau is not None and args.delta is None:
        raise ValueError("--tau needs --delta (the model loop is given by both)")
    solution = None
    if args.delta is not None:
        from atl_ocp.solving.loop.solve import check_inputs, solve_loop

        check_inputs(args.delta, 0.0 if args.tau is None else args.tau)
    grey = load_image(args.photo)
    cl = extract_centreline(args.photo, step=args.step, smooth_window=args.smooth_window,
                            curvature_window=args.curvature_window, sigma=args.sigma)
    comparison = None
    if args.delta is not None:
        solution = solve_loop(args.delta, 0.0 if args.tau is None else args.tau)
        comparison = compare(cl, solution)
    if args.out:
        atomic_write_text(args.out, centreline_csv(cl))
    if args.plot:
        from atl_ocp.plotting.image import plot_image_comparison

        plot_image_comparison(grey, cl, args.plot, comparison=comparison, solution=solution)
    summary = cl.summary()
    out = {k: summary[k] for k in JSON_KEYS}
    out.update({k: v for k, v in summary.items() if k not in out})
    if comparison is not None:
        out["distance"] = comparison.distance
        out["comparison"] = comparison.summary()
    if args.json:
        print(json.dumps(out))
        return 0
    lines = [
        f"loop in {args.photo}",
        f"  length           = {cl.length_px:.1f} px   (closed centreline, summed chords)",
        f"  thickness        = {cl.thickness_px:.2f} px   (single layer)",
        f"  overlap fraction = {cl.overlap_fraction:.4f}   (double-layer share of the centreline)",
        f"  delta estimate   = {cl.delta_estimate:.4f}   (overlap counted once per layer)",
        f"  curvature mean   = {cl.curvature_mean:.4f}   (1/measured length)",
        f"  orientation      : {cl.orientation}",
    ]
    if comparison is not None:
        c = comparison
        lines += [
            f"  model            : delta = {c.delta:g}, tau = {c.tau:g}",
            f"  distance         = {c.distance:.3e} L rms, {c.distance_max:.3e} L max",
            f"  scale            = {c.scale:.4f} measured lengths per L; reflected: {c.reflected}",
            f"  curvature of B   : rms error {c.curvature_error_B:.3f} (1/L)",
        ]
    if args.out:
        lines.append(f"  centreline       : {args.out}")
    if args.plot:
        lines.append(f"  figure           : {args.plot}")
    print("\n".join(lines))
    return 0


def _strip_px(cl) -> float:
    from atl_ocp.images.fit import _strip_px as strip

    return strip(cl)


def _camera_line(result) -> str:
    """The camera's line of ``atl image --fit``."""
    if result.camera == "none":
        return "square onto the table (--square: no tilt fitted)"
    if result.camera == "fixed":
        return "fixed by --points (the homography of the four known points; no tilt fitted)"
    if result.camera == "focal":
        t, sd, d = result.tilt_deg
        return f"tilted {t:.2f} +- {sd:.2f} deg, near side towards {d:.0f} deg (focal length {result.focal_px:g} px)"
    v = result.camera_values
    return ("any tilt (planar homography): stretch " + ", ".join(f"{k} = {v[k][0]:.2e} +- {v[k][1]:.1e}" for k in ("e1", "e2"))
            + "; keystone " + ", ".join(f"{k} = {v[k][0]:.3g} +- {v[k][1]:.2g}" for k in ("g1", "g2")) + " per length")


def run_fit(args: argparse.Namespace) -> int:
    """``atl image --fit``: one photograph (text or JSON, optional figure) or many (a CSV table).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        0 (a poor fit is a result: its verdict says so); 1 if a model loop
        of a single photograph could not be solved.

    Raises
    ------
    ValueError
        Bad arguments, no photograph, or an unreadable single photograph.
    """
    from atl_ocp.images.batch import expand_photos, fit_many, fit_photo, rows_csv
    from atl_ocp.io import atomic_write_text, check_output_path

    if args.delta is not None:
        raise ValueError("--fit fits delta: give --tau to hold the thickness, not --delta")
    opts = fit_options(args)
    files = expand_photos(args.photo)
    many = len(files) > 1 or Path(args.photo).is_dir() or any(ch in args.photo for ch in "*?[")
    if args.out is not None:
        check_output_path(args.out)
    if args.plot is not None:
        if many:
            raise ValueError("--plot draws one photograph; many photographs give a table (--out)")
        check_output_path(args.plot, figure=True)
    if many:
        if opts.get("ruler") is not None:
            raise ValueError("--ruler marks points on one photograph; many photographs give a table (--out)")
        if args.out is None:
            raise ValueError("many photographs need --out TABLE.csv")
        update, close = progress_bar(len(files), "photo")
        try:
            rows = fit_many(files, opts, jobs=args.jobs, progress=update)
        finally:
            close()
        atomic_write_text(args.out, rows_csv(rows))
        counts = {v: sum(r["verdict"] == v for r in rows) for v in ("good", "poor", "failed")}
        if args.json:
            print(json.dumps({"photos": len(rows), **counts, "table": args.out}))
        else:
            print(f"{len(rows)} photographs: {counts['good']} good, {counts['poor']} poor, {counts['failed']} failed; "
                  f"table {args.out}")
        return 0
    from atl_ocp.images.reading import load_image

    grey = load_image(files[0])  # an unreadable single photograph is bad input
    from atl_ocp.images.calibration import check_in_frame

    check_in_frame(grey.shape, opts.get("ruler"), opts.get("points"))
    row, cl, result, adhesion = fit_photo(files[0], opts)
    if row["verdict"] == "failed":  # the photograph was read: a model loop could not be solved
        import sys

        print(f"atl: error: {row['reason']}", file=sys.stderr)
        return 1
    if args.out and cl is not None:
        atomic_write_text(args.out, centreline_csv(cl))
    if args.plot and cl is not None:
        from atl_ocp.images.compare import compare
        from atl_ocp.plotting.image import plot_image_comparison

        comparison = compare(cl, result.solution) if result is not None and result.solution is not None else None
        tail = result.tail_xy() if result is not None and result.has_overhang else None
        plot_image_comparison(grey, cl, args.plot, comparison=comparison, solution=None if result is None else result.solution,
                              tail=tail, fit=result)
    out = {k: row[k] for k in FIT_KEYS}
    out["tau_source"] = opts.get("tau_source") or "fitted"
    length_line = length_line_of(args, opts, cl, result, out)
    if result is not None:
        out["fit"] = result.summary()
    if adhesion is not None:
        out["gamma_c"] = adhesion.gamma_c
        out["K"] = None if adhesion.K != adhesion.K else adhesion.K
        out["D"] = adhesion.D
        out["G_c_units"], out["G_c_per_length_units"] = "J/m^2", "J/m"
        out["contributions"] = dict(adhesion.contributions)
    if args.json:
        print(json.dumps(out))
        return 0
    lines = [f"fit of {args.photo}: {row['verdict']}" + (f" ({row['reason']})" if row["reason"] else "")]
    if result is not None and row["delta"] is not None:
        lines += [
            f"  delta     = {result.delta:.5f} +- {result.delta_std:.5f}",
            (f"  tau       = {result.tau:.5f}   (held fixed: {opts.get('tau_source') or 'given'})" if result.tau_fixed
             else f"  tau       = {result.tau:.5f} +- {result.tau_std:.5f}"),
            (f"  overhang  = {result.overhang:.5f} +- {result.overhang_std:.5f} L" if result.has_overhang else
             f"  overhang  < {result.overhang_below:.4f} L   (not resolved: no tail on the photograph; a shorter "
             f"one does not show at {_strip_px(cl):.1f} px thick)"),
            f"  distance  = {result.distance_px:.3f} px rms ({result.distance:.2e} L; poor above {result.threshold:.2e} L)",
            f"  L         = {result.L_px:.1f} px; cost {result.cost:.1f}; {result.evaluations} loops solved",
            f"  camera    : {_camera_line(result)}",
        ]
        if length_line:
            lines.append(length_line)
    if adhesion is not None:
        word = "=" if adhesion.bound == "equal" else ">="
        lines.append(f"  G_c      {word} {adhesion.G_c:.6g} +- {adhesion.G_c_std:.2g} J/m^2 (criterion {adhesion.criterion}"
                     + ("; no overhang: a lower bound only)" if adhesion.bound == "lower" else "; overhang: on the limiting curve)"))
        if adhesion.G_c_per_length == adhesion.G_c_per_length:
            lines.append(f"  G_c w    {word} {adhesion.G_c_per_length:.6g} +- {adhesion.G_c_per_length_std:.2g} J/m "
                         f"(per unit length of the front, w = {args.width:g} m)")
    if args.out and cl is not None:
        lines.append(f"  centreline: {args.out}")
    if args.plot:
        lines.append(f"  figure    : {args.plot}")
    print("\n".join(lines))
    return 0
