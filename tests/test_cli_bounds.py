"""Bounds on what sets work or memory, one line each; physically impossible inputs refused; smaller items."""

from __future__ import annotations


import numpy as np
import pytest

from atl_ocp.cli import main


@pytest.mark.parametrize("argv, needle", [
    (["render", "x.png", "--delta", "0.2", "--blur", "1e6"], "--blur"),
    (["render", "f_{}.png", "--delta", "0.2", "--frames", "100000", "--to-delta", "0.1"], "--frames"),
    (["render", "x.png", "--delta", "0.2", "--seed", str(2**80)], "--seed"),
    (["render", "x.png", "--delta", "0.2", "--px-per-L", "1e6"], "--px-per-L"),
    (["render", "x.png", "--delta", "0.2", "--size", "20000", "20000"], "pixels"),
    (["curve", "--points", "100000", "--no-progress"], "--points"),
    (["track", "a.png", "b.png", "--gamma", "-1"], "--gamma"),
    (["track", "a.png", "b.png", "--max-frames", "1000000"], "--max-frames"),
    (["track", "a.png", "b.png", "--step", "1e-9"], "--step"),
    (["image", "x.png", "--fit", "--length", "0.1", "--thickness", "1.5", "--youngs", "4e9", "--poisson", "0.35"], "t/L"),
    (["gc", "--length", "0.1", "--thickness", "0.05", "--youngs", "1e6", "--poisson", "0.5", "--min-overlap", "0.004"],
     "t/L"),
    (["curve", "--half-twists", "1", "--folds"], "--folds"),
])
def test_refused_in_one_line(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    if argv[0] == "image":
        from atl_ocp.images.render import render_loop
        from atl_ocp.solving.loop.solve import solve_loop
        from skimage import io

        r = render_loop(solve_loop(0.2, 0.015), px_per_L=800)
        io.imsave("x.png", (np.clip(r.image, 0, 1) * 255).astype(np.uint8), check_contrast=False)
        capsys.readouterr()  # the notices of the solve above
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == (["x.png"] if argv[0] == "image" else [])


def test_api_bounds():
    from atl_ocp import trace_limit_curve
    from atl_ocp.images.render import render_bands
    from atl_ocp.ocp.collocation import Mesh

    with pytest.raises(ValueError, match="points"):
        trace_limit_curve(0.0, delta_max=0.2, points=10**9)
    with pytest.raises(ValueError, match="intervals"):
        Mesh(10**6)
    tri = [np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])]
    for kw in (dict(blur=1e6), dict(seed=2**80), dict(supersample=1000)):
        with pytest.raises(ValueError):
            render_bands(tri, (20, 20), **kw)
    with pytest.raises(ValueError, match="pixels"):
        render_bands(tri, (10**5, 10**5))


def test_no_plot_writes_the_csv_only(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["curve", "--tau", "0", "--points", "3", "--no-progress", "--no-plot", "--out", "c.csv"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv"]
    assert "no figure (--no-plot)" in capsys.readouterr().out


def test_peeling_is_checked_monotone():
    from atl_ocp.images.batch import Track

    def track(L):
        L = np.asarray(L, float)
        x = 1 - L / L[0]
        return Track(files=tuple(f"f{k}" for k in range(len(L))), rows=(), L_px=L, x=x, delta=0.2 + 0 * x,
                     overhang=x, delta_path=0.2 + 0 * x)

    assert track([1000, 990, 980, 981]).reversals() == []  # 1 px of noise
    assert track([1000, 990, 980, 1010]).reversals() == [3]
    assert track([900, 950, 1000]).reversals() == [1, 2]  # frames in reverse order


@pytest.mark.slow  # builds the gamma_c table (the body test itself: test_stability_contact.py)
def test_no_false_warning_at_zero_thickness(capsys):
    assert main(["classify", "--delta0", "0.1", "--gamma0", "20"]) == 0
    out = capsys.readouterr().out
    assert "overhang" in out and "WARNING" not in out


def test_an_unwritable_cache_is_not_announced_as_cached(tmp_path):
    from atl_ocp.ocp.cache import _writable

    (tmp_path / "afile").write_text("x")
    assert _writable(tmp_path / "cache" / "casadi") and not _writable(tmp_path / "afile" / "casadi")


def test_cache_command_removes_only_its_own_files(tmp_path, monkeypatch, capsys):
    import json
    import os
    import time

    monkeypatch.setenv("ATL_OCP_CACHE", str(tmp_path))
    monkeypatch.delenv("ATL_OCP_CACHE_DIR", raising=False)
    d = tmp_path / "casadi"
    d.mkdir()
    for k in range(3):
        f = d / f"f{k}.casadi"
        f.write_bytes(b"x" * 400_000)
        os.utime(f, (time.time() - 100 * (3 - k), time.time() - 100 * (3 - k)))  # f0 least recently used
    (tmp_path / "gamma_c_paper.json").write_text("{}")
    (d / "notes.txt").write_text("mine")
    assert main(["cache", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["casadi"]["files"] == 3 and info["tables"]["files"] == 1
    assert main(["cache", "prune", "--max-mb", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["removed"] == 1 and not (d / "f0.casadi").exists()
    assert main(["cache", "clear"]) == 0
    assert sorted(p.name for p in d.iterdir()) == ["notes.txt"] and not (tmp_path / "gamma_c_paper.json").exists()


def test_fold_curve_csv(tmp_path):
    import csv
    import types

    from atl_ocp.cli.curve import _write_fold_csv
    from atl_ocp.ocp.collocation import Mesh

    a = np.array
    fold = types.SimpleNamespace(delta=a([0.47, 0.48]), tau=a([0.021, 0.03]), gamma=a([900.0, 950.0]), s1=a([0.4, 0.41]),
                                 s2=a([0.5, 0.51]), H_C=a([1.0, 2.0]), beyond_cap=a([False, True]),
                                 residual=a([1e-12, 2e-12]), intervals=a([12, 24]), mesh=Mesh(), end="a cusp", start=0)
    _write_fold_csv(fold, tmp_path / "f.csv")
    rows = list(csv.DictReader(line for line in (tmp_path / "f.csv").open() if not line.startswith("#")))
    assert [float(r["delta"]) for r in rows] == [0.47, 0.48] and rows[1]["beyond_cap"] == "True"
    assert "ends: a cusp" in (tmp_path / "f.csv").read_text()
