"""Video files: frames written and read with PyAV (the optional extra ``video``), and ``atl track`` on a video."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from atl_ocp.images.video import read_video, video_frame_count, write_video


def _frames(n=5, shape=(41, 60), colour=False, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, shape + ((3,) if colour else ())) / 255.0 for _ in range(n)]


@pytest.mark.parametrize("suffix, colour, worst", [(".mkv", False, 0), (".avi", False, 0), (".mp4", False, 1)])
def test_written_video_reads_back(tmp_path, suffix, colour, worst):
    frames = _frames(colour=colour)
    path = tmp_path / f"movie{suffix}"
    assert write_video(path, frames) == len(frames)
    back = list(read_video(path))
    assert [name for name, _ in back] == [f"{path}#{k}" for k in range(len(frames))]
    for (_, image), truth in zip(back, frames):
        # FFV1 is lossless; H.264 at quantiser 0 pads to even sizes and converts grey to YUV (1 level in 255)
        levels = np.rint(image[: truth.shape[0], : truth.shape[1]] * 255) - np.rint(truth * 255)
        assert np.abs(levels).max() <= worst


def test_every_and_max_frames(tmp_path):
    path = tmp_path / "movie.mkv"
    write_video(path, _frames(7))
    assert video_frame_count(path) in (None, 7)  # Matroska does not declare its count
    names = [name for name, _ in read_video(path, every=3)]
    assert names == [f"{path}#{k}" for k in (0, 3, 6)]
    assert [name for name, _ in read_video(path, every=2, max_frames=2)] == [f"{path}#0", f"{path}#2"]
    with pytest.raises(ValueError, match="every must be"):
        list(read_video(path, every=0))


def test_bad_videos(tmp_path, capsys):
    from atl_ocp.cli import main

    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all")
    with pytest.raises(ValueError, match="cannot read video"):
        list(read_video(junk))
    assert main(["track", str(junk)]) == 2
    err = capsys.readouterr().err
    assert "cannot read video" in err and "Traceback" not in err
    with pytest.raises(ValueError, match="must end in"):
        write_video(tmp_path / "movie.webm", _frames(2))
    with pytest.raises(ValueError, match="all frames must be alike"):
        write_video(tmp_path / "movie.mkv", [np.zeros((10, 12)), np.zeros((10, 14))])
    assert not (tmp_path / "movie.mkv").exists()  # whole or not at all


def test_cli_render_and_track_a_video(tmp_path, capsys):
    from atl_ocp.cli import main

    movie = tmp_path / "opening.mp4"
    assert main(["render", str(movie), "--delta", "0.25", "--tau", "0.012", "--frames", "3", "--to-delta", "0.15",
                 "--noise", "0.04", "--blur", "1", "--light", "0.3", "--angle", "30", "--mirror", "--json"]) == 0
    frames = json.loads(capsys.readouterr().out)["frames"]
    assert [f["file"] for f in frames] == [f"{movie}#{k}" for k in range(3)]
    out = tmp_path / "track.csv"
    assert main(["track", str(movie), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["fitted"] == 3 and summary["left_out"] == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["file"] for r in rows] == [f["file"] for f in frames]
    for row, truth in zip(rows, frames):  # the tolerance of the image-frame test
        assert abs(float(row["delta"]) - truth["delta"]) < 0.005
        assert abs(float(row["x"]) - truth["x"]) < 0.005
    # one video at a time, not mixed with images
    assert main(["track", str(movie), str(movie)]) == 2
    assert "one video file" in capsys.readouterr().err
