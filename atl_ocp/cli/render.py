"""``atl render``: a synthetic photograph of a model loop, or frames of a loop opening along its path."""

from __future__ import annotations

import argparse
import json

from .common import bounded_float, bounded_int, finite_float

#: Bounds of the arguments that set the work and the memory of a render (one picture is at most
#: MAX_PIXELS; a blur's kernel grows with its width; every frame is a solve and a picture).
MAX_FRAMES = 1000
MAX_BLUR = 50.0
PX_PER_L = (10.0, 20000.0)
MAX_SIDE = 20000
MAX_PIXELS = 50_000_000


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl render`` (synthetic photographs) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser(
        "render", help="synthetic photograph(s) of a model loop",
        description="Draw a solved loop as a photograph (atl_ocp.images.render), with noise, blur, uneven light, "
                    "any angle and side and an overhang. With --frames N, draw N frames of the loop opening along "
                    "its quasi-static path from (--delta, --tau) to --to-delta: frame k has peeled x_k, overlap "
                    "(delta - x_k)/(1 - x_k), thickness tau/(1 - x_k) and an overhang x_k/(1 - x_k) of its own L, "
                    "all drawn at the first frame's pixels per L; OUT must then contain '{}' or '%d' for the number, or be "
                    "a video (.mkv or .avi: FFV1, lossless; .mp4: H.264 at quantiser 0), written with PyAV (the "
                    "optional extra 'video').")
    p.add_argument("out", help="output PNG/TIFF/JPEG file (with --frames: a pattern such as frame_{:03d}.png, "
                                "or a video file such as opening.mkv)")
    p.add_argument("--delta", type=finite_float, required=True, help="overlap Delta/L (first frame with --frames)")
    p.add_argument("--tau", type=finite_float, default=0.02, help="thickness t/L (default 0.02)")
    p.add_argument("--px-per-L", type=bounded_float(*PX_PER_L), default=2000.0,
                   help="pixels per L, in [%g, %g] (default 2000)" % PX_PER_L)
    p.add_argument("--overhang", type=bounded_float(0.0, 1.0), default=0.0,
                   help="overhang length in L, in [0, 1] (default 0; single picture)")
    p.add_argument("--angle", type=bounded_float(-3600.0, 3600.0), default=0.0,
                   help="rotation in degrees, counter-clockwise, in [-3600, 3600] (default 0)")
    p.add_argument("--mirror", action="store_true", help="draw the loop as seen from the other side")
    p.add_argument("--noise", type=bounded_float(0.0, 1.0), default=0.0,
                   help="white noise per pixel, std of grey level, in [0, 1] (default 0)")
    p.add_argument("--blur", type=bounded_float(0.0, MAX_BLUR), default=0.0,
                   help=f"Gaussian blur in pixels, in [0, {MAX_BLUR:g}] (default 0)")
    p.add_argument("--light", type=bounded_float(0.0, 1.0), default=0.0,
                   help="illumination gradient: light times 1 +- light/2 across the frame, in [0, 1] (default 0)")
    p.add_argument("--light-angle", type=bounded_float(-3600.0, 3600.0), default=0.0,
                   help="direction of the gradient in degrees, in [-3600, 3600]")
    p.add_argument("--vignetting", type=bounded_float(0.0, 1.0), default=0.0,
                   help="light times 1 - v rho^2, v in [0, 1] (default 0)")
    p.add_argument("--tilt", type=bounded_float(0.0, 59.999), default=0.0,
                   help="tilt of the table's plane in degrees, in [0, 60) (default 0: the camera square on)")
    p.add_argument("--tilt-direction", type=bounded_float(-3600.0, 3600.0), default=0.0,
                   help="direction of the tilt's near side, degrees counter-clockwise from +x, in [-3600, 3600] "
                        "(default 0)")
    p.add_argument("--focal-px", type=bounded_float(1.0, 1e6),
                   help="the tilted camera's focal length in pixels, in [1, 1e6] (default 1.2 times the frame's "
                        "larger side)")
    p.add_argument("--colour", action="store_true", help="RGB picture")
    p.add_argument("--seed", type=bounded_int(0, 2**32 - 1 - MAX_FRAMES), default=0,
                   help=f"seed of the noise, 0 to 2^32-{MAX_FRAMES + 1} (default 0; frame k uses seed + k)")
    p.add_argument("--frames", type=bounded_int(1, MAX_FRAMES),
                   help=f"number of frames along the opening path, 1 to {MAX_FRAMES}")
    p.add_argument("--to-delta", type=finite_float, help="overlap of the last frame (with --frames)")
    p.add_argument("--size", type=bounded_int(16, MAX_SIDE), nargs=2, metavar=("ROWS", "COLS"),
                   help=f"image size, 16 to {MAX_SIDE} each and at most {MAX_PIXELS:.0e} pixels (default: the first "
                        f"picture's loop plus a margin, kept for every frame)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


#: File types ``atl render`` writes (those ``atl image`` reads).
IMAGE_TYPES = ("png", "jpg", "jpeg", "tif", "tiff")


def _check_image_name(path: str) -> None:
    from atl_ocp.io import check_output_path

    suffix = path.rsplit(".", 1)[-1].lower() if "." in path.rsplit("/", 1)[-1] else ""
    if suffix not in IMAGE_TYPES:
        raise ValueError(f"cannot write {path}: its name must end in .png, .jpg, .jpeg, .tif or .tiff")
    check_output_path(path)


def _save(path: str, image) -> None:
    """Write grey levels in [0, 1] as an 8-bit image, atomically (the temporary file keeps the extension)."""
    import numpy as np
    from imageio import v3 as iio

    from atl_ocp.io import atomic_save

    data = (np.clip(image, 0, 1) * 255 + 0.5).astype(np.uint8)
    atomic_save(path, lambda p: iio.imwrite(p, data))


def _name(pattern: str, k: int) -> str:
    return pattern.format(k) if "{" in pattern else pattern % k


def frame_names(pattern: str, frames: int) -> list[str]:
    """The frames' file names from a pattern with one frame number: ``{}``, ``{:03d}`` or ``%03d``.

    Parameters
    ----------
    pattern : str
    frames : int

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        If the pattern has no number, more than one, a field other than the
        number (``{0.attr}``, ``{0[i]}``, a conversion), or names two frames alike.
    """
    import re
    import string

    bad = ValueError(f"bad frame name pattern {pattern!r}: use one frame number, e.g. frame_{{:03d}}.png or "
                     f"frame_%03d.png")
    if "{" in pattern:
        try:
            fields = [(f, spec, conv) for _, f, spec, conv in string.Formatter().parse(pattern) if f is not None]
        except ValueError:
            raise bad from None
        if len(fields) != 1 or fields[0][0] not in ("", "0") or fields[0][2] is not None \
                or not re.fullmatch(r"0?\d{0,2}d?", fields[0][1] or ""):
            raise bad
    else:
        if len(re.findall(r"%(?!%)", pattern)) != 1 or not re.search(r"%0?\d{0,2}d", pattern):
            raise bad
    try:
        names = [_name(pattern, k) for k in range(frames)]
    except (IndexError, KeyError, ValueError, TypeError):
        raise bad from None
    if len(set(names)) != len(names):
        raise ValueError(f"frame name pattern {pattern!r} names two of the {frames} frames alike: give it more digits")
    return names


def run(args: argparse.Namespace) -> int:
    """Run ``atl render``: write the picture(s) and print what was drawn.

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
        Bad inputs (out of range, a bad output name or pattern).
    SolveError
        If a loop cannot be solved.
    """
    import numpy as np

    from atl_ocp.images.render import render_loop
    from atl_ocp.solving.loop.solve import check_inputs, solve_loop

    check_inputs(args.delta, args.tau)
    if args.size and args.size[0] * args.size[1] > MAX_PIXELS:
        raise ValueError(f"--size {args.size[0]} {args.size[1]} is {args.size[0] * args.size[1]:.3g} pixels; at most "
                         f"{MAX_PIXELS:.0e}")
    # the loop spans about its own width of px-per-L pixels (1/pi of L across, plus the overhang and margin)
    side = args.px_per_L * (0.45 + args.overhang) + 40
    if side * side > MAX_PIXELS:
        raise ValueError(f"--px-per-L {args.px_per_L:g} with --overhang {args.overhang:g} makes a picture of about "
                         f"{side * side:.3g} pixels; at most {MAX_PIXELS:.0e}")
    photo = dict(noise=args.noise, blur=args.blur, gradient=args.light, gradient_angle=args.light_angle,
                 vignetting=args.vignetting, colour=args.colour)
    if args.frames is None:
        if args.to_delta is not None:
            raise ValueError("--to-delta needs --frames")
        _check_image_name(args.out)
        sol = solve_loop(args.delta, args.tau)
        r = render_loop(sol, px_per_L=args.px_per_L, overhang=args.overhang, rotation=args.angle, mirror=args.mirror,
                        shape=tuple(args.size) if args.size else None, seed=args.seed, tilt=args.tilt,
                        tilt_direction=args.tilt_direction, focal_px=args.focal_px, **photo)
        _save(args.out, r.image)
        out = {"file": args.out, "delta": args.delta, "tau": args.tau, "overhang": args.overhang,
               "px_per_L": args.px_per_L, "shape": list(r.image.shape[:2]), "thickness_px": r.thickness_px}
        print(json.dumps(out) if args.json else
              f"wrote {args.out}: {r.image.shape[0]} x {r.image.shape[1]} px, delta = {args.delta:g}, "
              f"tau = {args.tau:g}, overhang = {args.overhang:g} L, {args.px_per_L:g} px per L")
        return 0
    if args.to_delta is None:
        raise ValueError("--frames needs --to-delta (the overlap of the last frame)")
    if not 0.0 < args.to_delta < args.delta:
        raise ValueError(f"--to-delta must be in (0, --delta = {args.delta:g}), got {args.to_delta:g}")
    from atl_ocp.images.video import WRITE_CODECS, is_video, write_video

    video = is_video(args.out)
    if video:
        if args.out[args.out.rfind("."):].lower() not in WRITE_CODECS:
            raise ValueError(f"cannot write the video {args.out}: its name must end in " + ", ".join(WRITE_CODECS))
        from atl_ocp.io import check_output_path

        check_output_path(args.out)
        names = [f"{args.out}#{k}" for k in range(args.frames)]
    else:
        if "{" not in args.out and "%" not in args.out:
            raise ValueError("with --frames, OUT must contain '{}' (e.g. frame_{:03d}.png) or '%d' for the frame "
                             "number, or be a video file (.mkv, .avi, .mp4)")
        names = frame_names(args.out, args.frames)
        for name in names:  # each frame a regular file or a new name, and each one claimed
            _check_image_name(name)
    d0, t0 = args.delta, args.tau
    x_end = (d0 - args.to_delta) / (1.0 - args.to_delta)
    xs = np.linspace(0.0, x_end, args.frames)
    rows = []
    shape = [tuple(args.size) if args.size else None]

    def pictures():
        sol = None
        for k, (x, name) in enumerate(zip(xs, names)):
            d, t = (d0 - x) / (1 - x), t0 / (1 - x)
            sol = solve_loop(d, t, guess=sol) if sol is not None else solve_loop(d, t)
            r = render_loop(sol, px_per_L=args.px_per_L * (1 - x), overhang=x / (1 - x), rotation=args.angle,
                            mirror=args.mirror, shape=shape[0], margin=20.0 + 0.5 * args.px_per_L * x_end,
                            seed=args.seed + k, tilt=args.tilt, tilt_direction=args.tilt_direction,
                            focal_px=args.focal_px, **photo)
            shape[0] = r.image.shape[:2]
            rows.append({"file": name, "x": float(x), "delta": float(d), "tau": float(t),
                         "overhang": float(x / (1 - x))})
            yield name, r.image

    if video:
        write_video(args.out, (image for _, image in pictures()))
    else:
        for name, image in pictures():
            _save(name, image)
    shape = shape[0]
    if args.json:
        print(json.dumps({"frames": rows, "shape": list(shape)}))
    else:
        where = f"{args.out}" if video else f"{names[0]} ... {names[-1]}"
        print(f"wrote {len(rows)} frames {where} ({shape[0]} x {shape[1]} px): delta "
              f"{rows[0]['delta']:g} -> {rows[-1]['delta']:.4g}, tau {t0:g} -> {rows[-1]['tau']:.4g}")
    return 0
