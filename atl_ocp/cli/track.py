"""``atl track``: follow a loop as it opens, frame by frame (the paper's Figure 5, measured)."""

from __future__ import annotations

import argparse
import json

from .common import bounded_float, bounded_int
from .image import MAX_SIGMA, MAX_WINDOW, MODULUS, PHYSICS, SI_LENGTH, add_camera_arguments, fit_options, progress_bar


#: Default bound on the number of frames fitted (a fit takes seconds), and the largest --max-frames.
MAX_FRAMES = 300
LARGEST_MAX_FRAMES = 10_000


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``atl track`` (fit every frame of an opening loop) to the ``atl`` parser.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-command parsers of ``atl``.
    """
    p = sub.add_parser(
        "track", help="fit every frame of a loop as it opens; its path in the state space",
        description="Fit the model to every frame (numbered images, in the order given or sorted by name with a "
                    "directory or glob), each warm-started from the previous frame's loop. The camera must not move: "
                    "the peeled length x = 1 - L/L_first comes from the fitted loop length L in pixels. A video file "
                    "(.mp4, .mkv, .avi, .mov, .m4v, .webm) is decoded frame by frame with PyAV, the optional extra "
                    "'video' (pip install 'atl_ocp[video]'), whose wheels bring their own FFmpeg. Writes delta, tau and the overhang per frame (--out) and the measured "
                    "path drawn over opening_path's prediction from the first frame (--plot), as the paper's Figure 5.")
    p.add_argument("frames", nargs="+", help="frames: image files, a directory, a quoted glob pattern, or one video file")
    p.add_argument("--every", type=bounded_int(1, 1_000_000), default=1,
                   help="fit every K-th frame, from the first, K in [1, 1000000] (default 1)")
    p.add_argument("--max-frames", type=bounded_int(1, LARGEST_MAX_FRAMES), default=MAX_FRAMES,
                   help=f"fit at most this many frames, 1 to {LARGEST_MAX_FRAMES} (after --every; default {MAX_FRAMES})")
    p.add_argument("--out", metavar="CSV", help="table: frame, file, x, L_px, delta_path and the fit's columns")
    p.add_argument("--plot", metavar="PNG", help="measured path over the predicted one (delta, gamma) and delta(x)")
    p.add_argument("--gamma", type=bounded_float(1e-6, 1e6, lo_open=False),
                   help="imposed gamma0 = G_c L0^2/D of the first frame, in [1e-06, 1e+06] for the plot's state space (default: from the "
                        "strip's properties and G_c of the last frame if given, else gamma_c of the last frame)")
    for flag, _, text in PHYSICS:
        if flag == "length":
            text = "strip length inside the loop L (m) of the first fitted frame; each frame's own is L L_px/L_px_first"
        lo, hi = {"youngs": MODULUS, "poisson": (-1.0, 0.5)}.get(flag, SI_LENGTH)
        p.add_argument(f"--{flag}", type=bounded_float(lo, hi), help=f"{text}, in [{lo:g}, {hi:g}]")
        p.add_argument(f"--{flag}-std", type=bounded_float(0.0, hi if hi > 0 else 1.0), default=0.0,
                       help=f"standard error of --{flag}")
    p.add_argument("--criterion", choices=("paper", "energy"), default="paper", help="adhesion criterion (default paper)")
    p.add_argument("--step", type=bounded_float(0.25, 100.0), default=1.0,
                   help="centreline point spacing in pixels, in [0.25, 100] (default 1)")
    p.add_argument("--smooth-window", type=bounded_int(1, MAX_WINDOW),
                   help=f"centreline moving average, 1 to {MAX_WINDOW} points (default: auto)")
    p.add_argument("--curvature-window", type=bounded_int(1, MAX_WINDOW),
                   help=f"curvature moving average, 1 to {MAX_WINDOW} points (default: auto)")
    p.add_argument("--sigma", type=bounded_float(0.0, MAX_SIGMA), default=1.0,
                   help=f"pre-blur in pixels, in [0, {MAX_SIGMA:g}] (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_camera_arguments(p)
    p.set_defaults(func=run, no_restarts=True, tau=None)


def track_csv(tr) -> str:
    """CSV text of a :class:`~atl_ocp.images.batch.Track`.

    Parameters
    ----------
    tr : Track

    Returns
    -------
    str
    """
    import csv
    import io

    from atl_ocp.images.batch import CSV_HEADER, ROW_KEYS

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("frame", "x", "L_px", "delta_path") + CSV_HEADER)
    for k, row in enumerate(tr.rows):
        vals = [k, tr.x[k], tr.L_px[k], tr.delta_path[k]] + [row.get(c) for c in ROW_KEYS]
        w.writerow(["" if v is None or (isinstance(v, float) and v != v) else (f"{v:.10g}" if isinstance(v, float) else v)
                    for v in vals])
    return buf.getvalue()


def _limiting_curve(delta0: float, gamma0: float, tau0: float, criterion: str):
    """``(delta, gamma_c)`` at 40 points of the opening path (each at its own thickness), by warm-started solves."""
    import numpy as np

    from atl_ocp.solving.loop.solve import SolveError, solve_loop
    from atl_ocp.statespace.paths import opening_path

    pred = opening_path(float(delta0), float(gamma0), float(tau0), samples=41)
    ds, gs, sol = [], [], None
    for d, t in zip(pred.delta[:-1], pred.tau[:-1]):
        if d < 0.02 or t > 0.2:
            break
        try:
            sol = solve_loop(d, t, guess=sol)
        except SolveError:
            break
        ds.append(d)
        gs.append(sol.gamma(criterion))
    return np.array(ds), np.array(gs)


def run(args: argparse.Namespace) -> int:
    """Run ``atl track``: fit the frames, write the table and the figure, print a summary.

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
        Bad arguments, or no frame can be fitted.
    """
    import math

    import numpy as np

    from atl_ocp.images.batch import expand_photos, track
    from atl_ocp.io import atomic_write_text, check_output_path

    if args.out is not None:
        check_output_path(args.out)
    if args.plot is not None:
        check_output_path(args.plot, figure=True)
    from atl_ocp.images.video import is_video, read_video, video_frame_count

    videos = [spec for spec in args.frames if is_video(spec)]
    more = 0  # frames left out by --max-frames
    if videos:
        if len(args.frames) > 1:
            raise ValueError("give one video file, or image frames, not both or several videos")
        declared = video_frame_count(videos[0])
        kept = None if declared is None else -(-declared // args.every)
        total = args.max_frames if kept is None else min(kept, args.max_frames)
        more = 0 if kept is None else max(kept - args.max_frames, 0)
        frames = read_video(videos[0], every=args.every, max_frames=args.max_frames)
    else:
        files = [f for spec in args.frames for f in expand_photos(spec)][::args.every]
        more = max(len(files) - args.max_frames, 0)
        frames = files = files[:args.max_frames]
        total = len(files)
        if total < 2:
            raise ValueError(f"atl track needs at least two frames, got {total}")
    opts = fit_options(args)
    update, close = progress_bar(total, "frame")
    try:
        tr = track(frames, opts, progress=update)
    finally:
        close()
    files = tr.files
    if len(files) < 2:
        raise ValueError(f"atl track needs at least two frames, got {len(files)} from {videos[0]}")
    ok = np.isfinite(tr.delta)
    if not ok.any():
        raise ValueError("no frame could be fitted: " + "; ".join(sorted({r["reason"] for r in tr.rows}))[:300])
    if args.out:
        atomic_write_text(args.out, track_csv(tr))
    last = int(np.flatnonzero(ok)[-1])
    gamma0 = args.gamma
    if gamma0 is None:  # the last frame sits on the limiting curve: gamma_c there, scaled back to L0
        from atl_ocp.solving.loop.solve import solve_loop

        sol = solve_loop(tr.delta[last], tr.rows[last]["tau"])
        gamma0 = sol.gamma(args.criterion) / (1.0 - tr.x[last]) ** 2
    first = int(np.flatnonzero(ok)[0])
    tau0 = tr.rows[first]["tau"]
    if args.plot:
        from atl_ocp.plotting.track import plot_track

        plot_track(tr, gamma0, tau0, args.plot, limiting=_limiting_curve(tr.delta[first], gamma0, tau0, args.criterion))
    reversed_frames = tr.reversals()
    summary = {"frames": len(files), "fitted": int(ok.sum()), "delta_first": float(tr.delta[first]),
               "delta_last": float(tr.delta[last]), "x_last": float(tr.x[last]), "gamma0": float(gamma0),
               "path_error": tr.path_error, "good": sum(r["verdict"] == "good" for r in tr.rows),
               "left_out": more, "monotone": not reversed_frames,
               "reversed_frames": [files[k] for k in reversed_frames][:20]}
    if args.json:
        print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in summary.items()}))
        return 0
    print(f"{len(files)} frames, {summary['fitted']} fitted ({summary['good']} good): delta {summary['delta_first']:.4f} -> "
          f"{summary['delta_last']:.4f}, peeled x = {summary['x_last']:.4f} of L0; largest |delta - opening path| = "
          f"{summary['path_error']:.4f}; gamma0 = {gamma0:.4g}")
    if reversed_frames:
        print(f"  WARNING: the loop grows at {len(reversed_frames)} frame(s) (first {files[reversed_frames[0]]}, "
              f"x = {tr.x[reversed_frames[0]]:.4f}): peeling only shortens it; are the frames in order?")
    if more:
        print(f"  {more} more frames were left out by --max-frames {args.max_frames}")
    if args.out:
        print(f"  table : {args.out}")
    if args.plot:
        print(f"  figure: {args.plot}")
    return 0
