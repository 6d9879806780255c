"""Fit many photographs, and follow one loop frame by frame.

:func:`fit_photo` reads and fits one photograph and returns one row (a dict)
that never raises: a photograph that cannot be read or fitted gets its
one-line reason in the row. :func:`fit_many` fits a list of them, in worker
processes if asked; the rows come back sorted by file name and every fit
starts from its own photograph only, so the table depends neither on the
number of workers nor on the order of the files. :func:`track` fits the
frames of an opening loop in order, each warm-started from the previous
frame's loop, and measures the path in the state space (paper Figure 5).
"""

from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

__all__ = ["ROW_KEYS", "expand_photos", "fit_photo", "fit_many", "Track", "track", "IMAGE_SUFFIXES"]

#: Columns of the table of fits, in order.
ROW_KEYS = ("file", "verdict", "reason", "delta", "delta_std", "tau", "tau_std", "overhang", "overhang_std",
            "distance", "G_c", "G_c_std", "G_c_per_length", "G_c_per_length_std", "bound", "criterion", "overhang_below")
#: The CSV header of :data:`ROW_KEYS`: the G_c columns carry their units (per unit area, per unit length).
CSV_HEADER = tuple({"G_c": "G_c_J_m2", "G_c_std": "G_c_std_J_m2", "G_c_per_length": "G_c_per_length_J_m",
                    "G_c_per_length_std": "G_c_per_length_std_J_m"}.get(k, k) for k in ROW_KEYS)
#: File name endings read as photographs when a directory is given.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


def expand_photos(spec: str) -> list[Path]:
    """The photographs named by a file, a directory or a glob pattern, sorted by name.

    Parameters
    ----------
    spec : str
        A file, a directory (its PNG, JPEG and TIFF files) or a pattern with
        ``*``, ``?`` or ``[``.

    Returns
    -------
    list of Path

    Raises
    ------
    ValueError
        If nothing matches.
    """
    p = Path(spec)
    if p.is_dir():
        files = [q for q in p.iterdir() if q.is_file() and q.suffix.lower() in IMAGE_SUFFIXES]
        if not files:
            raise ValueError(f"directory {spec} holds no PNG, JPEG or TIFF file")
    elif any(ch in spec for ch in "*?["):
        files = [Path(q) for q in glob.glob(spec) if Path(q).is_file()]
        if not files:
            raise ValueError(f"no file matches {spec!r}")
    else:
        files = [p]
    return sorted(files, key=lambda q: str(q))


def _fmt(v) -> object:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def fit_row(result, adhesion=None, name: str = "", criterion: str | None = None) -> dict:
    """One row of :data:`ROW_KEYS` from a :class:`~atl_ocp.images.fit.Fit` and optional G_c.

    Parameters
    ----------
    result : Fit
    adhesion : PhotoAdhesion, optional
    name : str
        The photograph's file name.
    criterion : str, optional
        Adhesion criterion (reported even without G_c).

    Returns
    -------
    dict
    """
    row = {"file": name, "verdict": result.verdict, "reason": result.reason}
    for k in ("delta", "delta_std", "tau", "tau_std", "overhang", "overhang_std", "distance"):
        row[k] = _fmt(float(getattr(result, k)))
    for k in ("G_c", "G_c_std", "G_c_per_length", "G_c_per_length_std"):
        row[k] = None if adhesion is None else _fmt(float(getattr(adhesion, k)))
    row["bound"] = None if adhesion is None else adhesion.bound
    row["criterion"] = criterion
    below = float(getattr(result, "overhang_below", math.nan))
    row["overhang_below"] = _fmt(below)
    if math.isfinite(below):  # no tail seen: the overhang is below what the photograph resolves, not 0 +- 0
        row["overhang"] = row["overhang_std"] = None
    return row


def fit_photo(
    path: str | os.PathLike, options: dict | None = None, *, image: np.ndarray | None = None
) -> tuple[dict, object, object, object]:
    """Read and fit one photograph; never raises for a bad photograph.

    Parameters
    ----------
    path : path
        The photograph (with ``image``: only its name, for the row).
    options : dict, optional
        ``tau`` (held fixed), ``physics`` (keyword arguments of
        :func:`~atl_ocp.images.adhesion.photo_adhesion` except the fit),
        ``extract`` (of :func:`~atl_ocp.images.reading.extract_centreline`),
        ``guess`` (a LoopSolution), ``restarts``, ``camera`` and ``focal_px``
        (of :func:`~atl_ocp.images.fit.fit`), ``time_limit`` (seconds for the
        reading and the fit together, from the call), ``points``
        (:class:`~atl_ocp.images.calibration.Points`: the camera fixed by them).
    image : ndarray, optional
        The picture itself (e.g. a video's frame), instead of reading ``path``.

    Returns
    -------
    row : dict
        :data:`ROW_KEYS`; ``verdict`` ``"poor"`` with the reason if the
        photograph does not show one loop of the model, ``"failed"`` with the
        reason if it cannot be read or a solve fails.
    centreline, fit, adhesion : object or None
        The pieces (None where not reached).
    """
    from atl_ocp.images.adhesion import photo_adhesion
    from atl_ocp.images.fit import fit
    from atl_ocp.images.reading import ImageError, extract_centreline, load_image
    from atl_ocp.solving.loop.solve import SolveError

    import time

    started = time.monotonic()
    o = dict(options or {})
    physics = o.get("physics")
    criterion = physics.get("criterion", "paper") if physics else None
    name = str(path)
    empty = {k: None for k in ROW_KEYS}
    empty.update(file=name, criterion=criterion)
    source = path if image is None else image
    try:
        load_image(source)
    except ImageError as exc:
        return {**empty, "verdict": "failed", "reason": str(exc)}, None, None, None
    try:
        cl = extract_centreline(source, **o.get("extract", {}))
    except ImageError as exc:
        return {**empty, "verdict": "poor", "reason": str(exc)}, None, None, None
    camera = o.get("camera", "general")
    if o.get("points") is not None:  # four known points fix the homography: no camera fitted
        from atl_ocp.images.calibration import camera_from_points

        camera = camera_from_points(cl, o["points"])[0]
    try:
        result = fit(cl, o.get("tau"), guess=o.get("guess"), restarts=o.get("restarts", True),
                     camera=camera, focal_px=o.get("focal_px"),
                     time_limit=o.get("time_limit"), started=started)  # the reading's time counts
    except (SolveError, ValueError) as exc:
        return {**empty, "verdict": "failed", "reason": str(exc).splitlines()[0]}, cl, None, None
    adhesion = None
    if physics and result.solution is not None and math.isfinite(result.delta):
        try:
            adhesion = photo_adhesion(result, **physics)
        except SolveError as exc:
            row = fit_row(result, None, name, criterion)
            return {**row, "verdict": "failed", "reason": str(exc).splitlines()[0]}, cl, result, None
    return fit_row(result, adhesion, name, criterion), cl, result, adhesion


def _worker(args: tuple[str, dict]) -> dict:
    return fit_photo(args[0], args[1])[0]


def fit_many(
    paths: Sequence[str | os.PathLike],
    options: dict | None = None,
    *,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
) -> list[dict]:
    """Fit every photograph; rows sorted by file name, independent of ``jobs`` and of the input order.

    Parameters
    ----------
    paths : sequence of path
        The photographs.
    options : dict, optional
        As for :func:`fit_photo` (without ``guess``).
    jobs : int
        Worker processes (1: in this process).
    progress : callable, optional
        Called with 1 after each photograph.

    Returns
    -------
    list of dict
        One row (:data:`ROW_KEYS`) per photograph.
    """
    files = sorted({str(p) for p in paths})
    opts = dict(options or {})
    opts.pop("guess", None)
    rows: dict[str, dict] = {}
    if jobs <= 1 or len(files) <= 1:
        for f in files:
            rows[f] = fit_photo(f, opts)[0]
            if progress:
                progress(1)
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        from atl_ocp.interrupts import die_with_parent

        with ProcessPoolExecutor(max_workers=int(jobs), mp_context=mp.get_context("spawn"),
                                 initializer=die_with_parent) as pool:
            futures = {pool.submit(_worker, (f, opts)): f for f in files}
            for fut in as_completed(futures):
                rows[futures[fut]] = fut.result()
                if progress:
                    progress(1)
    return [rows[f] for f in files]


def rows_csv(rows: Sequence[dict]) -> str:
    """CSV text of rows of :data:`ROW_KEYS` under :data:`CSV_HEADER` (empty cells for missing values).

    Parameters
    ----------
    rows : sequence of dict

    Returns
    -------
    str
    """
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for r in rows:
        w.writerow(["" if r.get(k) is None else (f"{r[k]:.10g}" if isinstance(r[k], float) else r[k]) for k in ROW_KEYS])
    return buf.getvalue()


#: Decrease of the peeled length x between frames (units of the first frame's L) taken as measurement noise.
PEEL_TOLERANCE = 5e-3


@dataclass(frozen=True)
class Track:
    """A loop followed frame by frame.

    Parameters
    ----------
    files : tuple of str
        The frames, in order.
    rows : tuple of dict
        The fit of each frame (:data:`ROW_KEYS`).
    L_px : ndarray
        Loop length L of each frame in pixels (NaN where the fit failed).
    x : ndarray
        Peeled length ``1 - L/L_first`` in units of the first frame's L (the
        camera must not move), the ``x`` of :func:`~atl_ocp.statespace.paths.path_state`.
    delta, overhang : ndarray
        Fitted overlap and overhang (units of each frame's L).
    delta_path : ndarray
        The opening path's overlap at each frame's ``x``, from the first frame:
        ``(delta_1 - x)/(1 - x)``.
    """

    files: tuple
    rows: tuple = field(repr=False)
    L_px: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    delta: np.ndarray = field(repr=False)
    overhang: np.ndarray = field(repr=False)
    delta_path: np.ndarray = field(repr=False)

    def reversals(self, tolerance: float = PEEL_TOLERANCE) -> list[int]:
        """Frames whose loop is longer than the previous fitted frame's by more than ``tolerance`` (of L_first).

        Peeling only shortens the loop, so ``x`` never decreases; a frame
        where it does is out of order (or the fit of it is wrong).

        Parameters
        ----------
        tolerance : float, optional
            Allowed decrease of ``x`` between fitted frames.

        Returns
        -------
        list of int
            The indices of such frames.
        """
        ok = np.flatnonzero(np.isfinite(self.x))
        return [int(k) for j, k in zip(ok[:-1], ok[1:]) if self.x[k] < self.x[j] - tolerance]

    @property
    def path_error(self) -> float:
        """Largest ``|delta - delta_path|`` over the fitted frames."""
        d = np.abs(self.delta - self.delta_path)
        return float(np.nanmax(d)) if np.isfinite(d).any() else math.nan


def track(
    frames: Iterable[str | os.PathLike | tuple[str, np.ndarray]],
    options: dict | None = None,
    *,
    progress: Callable[[int], None] | None = None,
) -> Track:
    """Fit the frames in order, each warm-started from the previous frame's loop.

    Parameters
    ----------
    frames : iterable of path or of (name, image)
        Numbered images of one loop, in order (the camera fixed), or decoded
        frames with their names (:func:`~atl_ocp.images.video.read_video`).
    options : dict, optional
        As for :func:`fit_photo`; its ``physics["length"]`` (and its error)
        is the first fitted frame's L, and each frame's G_c uses its own length
        ``L_first L_px/L_px_first`` (the strip peels, the camera is fixed). A
        frame after which the loop peels further gets ``bound = "upper"``: it was
        still opening, below the limiting curve, so G_c is at most its value;
        only a settled frame (with an overhang: ``"equal"``) gives G_c.
    progress : callable, optional
        Called with 1 after each frame.

    Returns
    -------
    Track

    Raises
    ------
    ValueError
        If there are no frames.
    """
    opts = dict(options or {})
    physics = opts.pop("physics", None)  # G_c once the first frame's L in pixels is known
    rows, L_px, delta, ell, names, results = [], [], [], [], [], []
    guess = None
    for f in frames:
        opts["guess"] = guess
        name, image = f if isinstance(f, tuple) else (f, None)
        names.append(str(name))
        row, _, result, _ = fit_photo(name, opts, image=image)
        results.append(result)
        ok = result is not None and row["verdict"] != "failed" and row["delta"] is not None
        rows.append(row)
        L_px.append(result.L_px if ok else math.nan)
        delta.append(result.delta if ok else math.nan)
        ell.append(result.overhang if ok else math.nan)
        if ok:
            guess = result.solution
        if progress:
            progress(1)
    if not rows:
        raise ValueError("no frames to track")
    L_px, delta, ell = np.array(L_px), np.array(delta), np.array(ell)
    first = int(np.flatnonzero(np.isfinite(L_px))[0]) if np.isfinite(L_px).any() else 0
    x = 1.0 - L_px / L_px[first]
    if physics:
        rows = [_frame_adhesion(rows[k], results[k], physics, 1.0 - x[k]) for k in range(len(rows))]
        # a frame after which the loop still peels was not in equilibrium: its gamma was below gamma_c there,
        # so G_c is at most the value read (only a settled frame, such as the last, gives it)
        later = np.maximum.accumulate(np.where(np.isfinite(x), x, -np.inf)[::-1])[::-1]
        for k, row in enumerate(rows):
            if row.get("G_c") is not None and k + 1 < len(rows) and later[k + 1] > x[k] + PEEL_TOLERANCE:
                rows[k] = {**row, "bound": "upper"}
    d1 = delta[first]
    return Track(files=tuple(names), rows=tuple(rows), L_px=L_px, x=x, delta=delta,
                 overhang=ell, delta_path=(d1 - x) / (1.0 - x))


def _frame_adhesion(row: dict, result, physics: dict, scale: float) -> dict:
    """The frame's row with G_c from its own length ``scale L_first`` (``scale = L_px/L_px_first``)."""
    from atl_ocp.images.adhesion import photo_adhesion
    from atl_ocp.solving.loop.solve import SolveError

    criterion = physics.get("criterion", "paper")
    if result is None or row["verdict"] == "failed" or row["delta"] is None or not math.isfinite(scale):
        return {**row, "criterion": criterion}
    own = dict(physics, length=physics["length"] * scale, length_std=physics.get("length_std", 0.0) * scale)
    try:
        adhesion = photo_adhesion(result, **own)
    except SolveError as exc:
        return {**fit_row(result, None, row["file"], criterion), "verdict": "failed",
                "reason": str(exc).splitlines()[0]}
    return {**fit_row(result, adhesion, row["file"], criterion), "verdict": row["verdict"], "reason": row["reason"]}
