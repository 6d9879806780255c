"""Video files as frames for :func:`~atl_ocp.images.batch.track`, and frames written as a video.

Videos are decoded with PyAV (the ``av`` package, the optional ``video`` extra:
``pip install 'atl_ocp[video]'``). Its wheels ship their own FFmpeg, so no
system decoder is needed and nothing is downloaded at run time.

:func:`read_video` yields the frames in order as grey levels in [0, 1],
every ``every``-th frame up to a bound on their number. :func:`write_video`
writes frames as a lossless video: FFV1 in Matroska (``.mkv``) or AVI
(``.avi``), grey or RGB, gives back the 8-bit grey levels exactly; H.264 in
MP4 (``.mp4``) with quantiser 0 is lossless in its YUV colour space, and its
conversion from grey or RGB changes a grey level by at most 1 in 255.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

__all__ = ["VIDEO_SUFFIXES", "is_video", "read_video", "video_frame_count", "write_video"]

#: File name endings read as videos (those PyAV's FFmpeg demuxes and writes here).
VIDEO_SUFFIXES = (".mp4", ".mkv", ".avi", ".mov", ".m4v", ".webm")
#: Endings :func:`write_video` writes, with their codec: lossless FFV1, or H.264 at quantiser 0.
WRITE_CODECS = {".mkv": "ffv1", ".avi": "ffv1", ".mp4": "libx264"}


def is_video(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a video by its ending (:data:`VIDEO_SUFFIXES`).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    bool
    """
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


def _av():
    try:
        import av
    except ImportError:
        raise ValueError("reading or writing a video needs PyAV, which is not installed: "
                         "pip install 'atl_ocp[video]' (or extract the frames to PNG)") from None
    return av


def _open(path: str | os.PathLike):
    av = _av()
    if not Path(path).is_file():
        raise ValueError(f"cannot read video {path}: no such file")
    try:
        container = av.open(str(path))
    except (av.FFmpegError, OSError) as exc:
        raise ValueError(f"cannot read video {path}: {exc}") from None
    if not container.streams.video:
        container.close()
        raise ValueError(f"cannot read video {path}: it has no video stream")
    return av, container


def video_frame_count(path: str | os.PathLike) -> int | None:
    """Number of frames the video's header declares (None when it does not say).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    int or None

    Raises
    ------
    ValueError
        If PyAV is missing or the file is not a readable video.
    """
    _, container = _open(path)
    with container:
        n = int(container.streams.video[0].frames or 0)
    return n if n > 0 else None


def read_video(
    path: str | os.PathLike, *, every: int = 1, max_frames: int | None = None
) -> Iterator[tuple[str, np.ndarray]]:
    """Decode a video's frames in order, as grey levels.

    Parameters
    ----------
    path : str or path-like
        The video file.
    every : int
        Keep every ``every``-th frame (1: all), starting with the first.
    max_frames : int, optional
        Stop after this many kept frames.

    Yields
    ------
    name : str
        ``"PATH#k"``, k the frame's index in the video (from 0).
    image : ndarray, shape (rows, cols)
        Grey levels in [0, 1] (the luma of a colour video).

    Raises
    ------
    ValueError
        If PyAV is missing, ``every`` or ``max_frames`` is below 1, or the
        file is not a readable video (also when a frame cannot be decoded).
    """
    every = int(every)
    if every < 1:
        raise ValueError(f"every must be >= 1 frame, got {every}")
    if max_frames is not None and int(max_frames) < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    av, container = _open(path)
    kept = 0
    with container:
        stream = container.streams.video[0]
        try:
            for k, frame in enumerate(container.decode(stream)):
                if k % every:
                    continue
                yield f"{path}#{k}", frame.to_ndarray(format="gray").astype(float) / 255.0
                kept += 1
                if max_frames is not None and kept >= int(max_frames):
                    break
        except av.FFmpegError as exc:
            raise ValueError(f"cannot decode video {path}: {exc}") from None


def write_video(path: str | os.PathLike, frames: Iterable[np.ndarray], *, fps: int = 10) -> int:
    """Write frames (grey or RGB levels in [0, 1]) as a video, whole or not at all.

    Parameters
    ----------
    path : str or path-like
        ``.mkv`` or ``.avi`` (FFV1, lossless) or ``.mp4`` (H.264 at quantiser 0).
    frames : iterable of ndarray
        All of one shape, (rows, cols) grey or (rows, cols, 3) RGB, in [0, 1].
    fps : int
        Frames per second recorded in the file.

    Returns
    -------
    int
        The number of frames written.

    Raises
    ------
    ValueError
        If PyAV is missing, the ending is not one of :data:`WRITE_CODECS`,
        the frames differ in shape, or there is none.
    """
    from atl_ocp.io import atomic_path

    suffix = Path(path).suffix.lower()
    if suffix not in WRITE_CODECS:
        raise ValueError(f"cannot write the video {path}: its name must end in " + ", ".join(WRITE_CODECS))
    av = _av()
    codec = WRITE_CODECS[suffix]
    count, shape = 0, None
    with atomic_path(path) as tmp:
        with av.open(str(tmp), "w") as container:
            stream = None
            for image in frames:
                a = np.asarray(image, dtype=float)
                if shape is None:
                    shape = a.shape
                    colour = a.ndim == 3
                    stream = container.add_stream(codec, rate=int(fps))
                    # H.264's 4:4:4 profile keeps every pixel; its sizes must be even
                    stream.height, stream.width = a.shape[0] + a.shape[0] % 2, a.shape[1] + a.shape[1] % 2
                    if codec == "ffv1":
                        stream.height, stream.width = a.shape[:2]
                        stream.pix_fmt = "bgr0" if colour else "gray"
                    else:
                        stream.pix_fmt = "yuv444p"
                        stream.options = {"qp": "0"}
                elif a.shape != shape:
                    raise ValueError(f"frame {count} is {a.shape}, the first was {shape}: all frames must be alike")
                data = (np.clip(a, 0.0, 1.0) * 255 + 0.5).astype(np.uint8)
                if codec != "ffv1":
                    pad = ((0, stream.height - a.shape[0]), (0, stream.width - a.shape[1])) + (((0, 0),) if colour else ())
                    data = np.pad(data, pad, mode="edge")
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(data), format="rgb24" if colour else "gray")
                for packet in stream.encode(frame):
                    container.mux(packet)
                count += 1
            if stream is None:
                raise ValueError(f"cannot write the video {path}: no frames")
            for packet in stream.encode():
                container.mux(packet)
    return count
