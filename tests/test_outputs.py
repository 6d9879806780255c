"""Outputs never harm the system: only regular files are replaced, each output is one file of one command,
concurrent runs do not mix, and a command ends with its processes and temporary files on every signal.

Targets are made in a temporary directory (a FIFO, symbolic links to /dev/null, to a directory and to
nothing); /dev files are only ever read (``os.lstat``), never written.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from atl_ocp import io
from atl_ocp.cli import main

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT), ATL_OCP_FIGURE_PROCESS="1")


@pytest.fixture()
def targets(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "adir").mkdir()
    (tmp_path / "to_null").symlink_to("/dev/null")
    (tmp_path / "to_dir").symlink_to(tmp_path / "adir")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "real.csv").write_text("old\n")
    (tmp_path / "to_real.csv").symlink_to(tmp_path / "real.csv")
    return tmp_path


@pytest.mark.parametrize("name, kind", [("fifo", "FIFO"), ("adir", "directory"), ("to_null", "character device"),
                                        ("to_dir", "directory"), ("dangling", "to nothing")])
def test_non_regular_targets_are_refused(targets, name, kind):
    before = {p.name: os.lstat(p) for p in targets.iterdir()}
    with pytest.raises(ValueError, match=kind):
        io.check_output_path(targets / name)
    with pytest.raises(ValueError, match=kind):
        io.atomic_write_text(targets / name, "x\n")
    after = {p.name: os.lstat(p) for p in targets.iterdir()}
    assert before.keys() == after.keys()
    assert all((before[n].st_mode, before[n].st_ino) == (after[n].st_mode, after[n].st_ino) for n in before)


def test_devices_are_refused_without_touching_them():
    for dev in ("/dev/null", "/dev/full"):
        if os.path.exists(dev):
            with pytest.raises(ValueError, match="character device"):
                io.check_output_path(dev)


def test_a_link_to_a_regular_file_is_written_through(targets):
    io.atomic_write_text(targets / "to_real.csv", "new\n")
    assert (targets / "to_real.csv").is_symlink() and (targets / "real.csv").read_text() == "new\n"
    assert not [p for p in targets.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("target", ["fifo", "to_null", "dangling", "adir"])
def test_cli_refuses_them_in_one_line_before_any_work(targets, target, monkeypatch, capsys):
    monkeypatch.chdir(targets)
    assert main(["curve", "--tau", "0", "--points", "3", "--no-progress", "--out", target]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and captured.err.startswith("atl: error: cannot write")


@pytest.mark.parametrize("argv", [
    ["curve", "--tau", "0", "--points", "3", "--no-progress", "--out", "same.png", "--plot", "same.png"],
    ["track", "a.png", "b.png", "--out", "x.png", "--plot", "./x.png"],
    ["curve", "--tau", "0", "--points", "3", "--no-progress", "--out", "to_real.csv", "--plot", "real.csv"],
])
def test_one_file_named_for_two_outputs_is_refused(targets, argv, monkeypatch, capsys):
    monkeypatch.chdir(targets)
    if argv[0] == "curve" and "real.csv" in argv:
        argv = argv[:-1] + ["real.png"]
        (targets / "real.png").write_text("x")
        (targets / "to_real.csv").unlink()
        (targets / "to_real.csv").symlink_to(targets / "real.png")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "same file" in err


@pytest.mark.parametrize("pattern", ["f_{0.__class__.__mro__}.png", "f_{0[0]}.png", "f_{!r}.png", "f_%d_%d.png",
                                     "f_{:x}.png", "f_%s.png"])
def test_render_frame_patterns_name_each_frame_once(pattern, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["render", pattern, "--delta", "0.2", "--frames", "3", "--to-delta", "0.1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and list(tmp_path.iterdir()) == []


def test_temporaries_are_registered_and_removed(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with io.atomic_path(tmp_path / "x.csv") as tmp:
            tmp.write_text("half")
            assert str(tmp) in io._TEMPORARIES
            io.remove_temporaries()  # what the command line does when a signal ends it
            assert not tmp.exists()
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == [] and not io._TEMPORARIES


def _claim_in_child(path: Path) -> subprocess.Popen:
    code = ("import sys, time; from atl_ocp import io\n"
            "with io.claiming():\n"
            "    io.check_output_path(sys.argv[1]); print('claimed', flush=True); time.sleep(60)\n")
    return subprocess.Popen([sys.executable, "-c", code, str(path)], env=ENV, stdout=subprocess.PIPE, text=True)


def test_a_claimed_output_waits_for_the_other_command(tmp_path):
    """Two commands writing one file: the second waits for the first to end (its outputs are never mixed)."""
    out = tmp_path / "c.csv"
    holder = _claim_in_child(out)
    try:
        assert holder.stdout.readline().strip() == "claimed"
        p = subprocess.Popen([sys.executable, "-m", "atl_ocp.cli", "curve", "--tau", "0", "--points", "3",
                              "--no-progress", "--out", str(out), "--plot", str(tmp_path / "c.png")],
                             env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(3.0)
        assert p.poll() is None and not out.exists()  # waiting, nothing computed into the file
    finally:
        holder.kill()
        holder.wait()
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "waiting for another atl command writing" in err and out.exists()


def _processes_marked(mark: str) -> list[int]:
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if mark.encode() in (d / "environ").read_bytes():
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, ValueError, IndexError):
                pass
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130),
                                            (signal.SIGKILL, -signal.SIGKILL)])
def test_a_signal_ends_the_command_with_its_workers(signum, status, tmp_path):
    """SIGTERM (or Ctrl-C) on ``atl curve --jobs 2``: its status, one line, every process gone, nothing written.

    SIGKILL cannot be handled: the workers still end (they get SIGTERM when their parent dies)."""
    mark = f"ATL_TEST_MARK={uuid.uuid4().hex}"
    env = dict(ENV, ATL_TEST_MARK=mark.split("=", 1)[1])
    p = subprocess.Popen([sys.executable, "-m", "atl_ocp.cli", "curve", "--tau", "0", "0.03", "0.05", "0.07",
                          "--points", "2000", "--jobs", "2", "--no-progress", "--out", "j.csv", "--plot", "j.png"],
                         cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(_children(p.pid)) < 4:  # figure worker, tracker, 2 workers
            time.sleep(0.2)
        assert len(_children(p.pid)) >= 4, "the workers did not start"
        time.sleep(1.0)
        p.send_signal(signum)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == status, err
    if signum != signal.SIGKILL:
        lines = [x for x in err.strip().splitlines() if not x.startswith("atl_ocp: building")]
        assert len(lines) == 1 and "Traceback" not in err and "leaked" not in err, err
    time.sleep(0.5 if signum != signal.SIGKILL else 3.0)
    left = _processes_marked(mark)
    for pid in left:  # never leave them behind, even when the test fails
        os.kill(pid, signal.SIGKILL)
    assert left == []
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file


def test_the_help_says_what_a_signal_does():
    from atl_ocp.cli.interrupt import STATUS

    assert STATUS == {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals")
def test_an_interrupted_video_leaves_no_temporary_file(tmp_path):
    """SIGTERM while a video is being encoded: status 143, no video and no hidden temporary file."""
    pytest.importorskip("av")
    p = subprocess.Popen([sys.executable, "-m", "atl_ocp.cli", "render", "opening.mkv", "--delta", "0.3", "--tau", "0.012",
                          "--frames", "400", "--to-delta", "0.12", "--px-per-L", "600"],
                         cwd=tmp_path, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not [f for f in tmp_path.iterdir() if f.name.startswith(".opening")]:
            time.sleep(0.05)
        assert [f for f in tmp_path.iterdir() if f.name.startswith(".opening")], "the temporary file never appeared"
        time.sleep(0.5)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 143, err
    assert list(tmp_path.iterdir()) == []
