"""The on-disk cache of CasADi functions (atl_ocp.ocp.cache)."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

import atl_ocp
from atl_ocp.ocp import cache
from atl_ocp.ocp.cache import cache_directory, cache_path, cached, read_entry


def builder(calls: list, name: str = "square"):
    def build():
        calls.append(name)
        x = ca.SX.sym("x")
        return ca.Function(name, [x], [x ** 2 + 1])
    return build


@pytest.fixture(autouse=True)
def _cache_on(monkeypatch):
    monkeypatch.delenv("ATL_OCP_NO_CACHE", raising=False)


def test_built_once_then_loaded(tmp_path, capsys):
    calls = []
    f = cached("square", {"n": 3}, builder(calls), directory=tmp_path)
    err = capsys.readouterr().err
    assert calls == ["square"]
    assert err.count("\n") == 1 and "built CasADi function square" in err and "not cached yet" in err
    assert str(cache_path("square", {"n": 3}, tmp_path)) in err
    g = cached("square", {"n": 3}, builder(calls), directory=tmp_path)
    assert calls == ["square"]  # loaded, not built
    assert capsys.readouterr().err == ""
    assert float(g(3.0)) == float(f(3.0)) == 10.0


def test_key_selects_the_file(tmp_path):
    calls = []
    cached("square", {"n": 3}, builder(calls), directory=tmp_path, announce=False)
    cached("square", {"n": 4}, builder(calls), directory=tmp_path, announce=False)
    assert calls == ["square", "square"]
    assert len(list(tmp_path.glob("square-*.casadi"))) == 2


def test_corrupt_payload_is_rebuilt(tmp_path, capsys):
    calls = []
    cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    path = cache_path("square", {}, tmp_path)
    header = path.read_text().split("\n", 1)[0]
    path.write_text(header + "\nthis is not a casadi serialisation")
    f = cached("square", {}, builder(calls), directory=tmp_path)
    assert calls == ["square", "square"] and float(f(2.0)) == 5.0
    assert "corrupt" in capsys.readouterr().err
    cached("square", {}, builder(calls), directory=tmp_path)  # the rewritten file loads
    assert calls == ["square", "square"]


@pytest.mark.parametrize("content", [b"", b"\x00\xff\xfe garbage", b'{"format": 1', b"[1, 2]\n"])
def test_unreadable_file_is_rebuilt(tmp_path, content):
    calls = []
    path = cache_path("square", {}, tmp_path)
    path.write_bytes(content)
    f = cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    assert calls == ["square"] and float(f(0.0)) == 1.0
    assert read_entry(path).header["name"] == "square"


def test_truncated_file_is_rebuilt(tmp_path):
    calls = []
    cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    path = cache_path("square", {}, tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    f = cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    assert calls == ["square", "square"] and float(f(1.0)) == 2.0


def test_stale_version_is_rebuilt(tmp_path, monkeypatch, capsys):
    calls = []
    cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    path = cache_path("square", {}, tmp_path)
    entry = read_entry(path)
    stale = dict(entry.header, atl_ocp="0.0.1")  # a file made by another version, at this name
    path.write_text(json.dumps(stale) + "\n" + entry.payload)
    cached("square", {}, builder(calls), directory=tmp_path)
    assert calls == ["square", "square"]
    assert "other code" in capsys.readouterr().err
    assert read_entry(path).header["atl_ocp"] == atl_ocp.__version__


def test_versions_and_source_are_part_of_the_key(tmp_path, monkeypatch):
    before = cache_path("square", {}, tmp_path)
    monkeypatch.setattr(atl_ocp, "__version__", "99.0")
    assert cache_path("square", {}, tmp_path) != before
    monkeypatch.undo()
    monkeypatch.setattr(ca, "__version__", "0.0.0")
    assert cache_path("square", {}, tmp_path) != before
    monkeypatch.undo()
    monkeypatch.setattr(cache, "source_fingerprint", lambda modules=(): "0" * 16)
    assert cache_path("square", {}, tmp_path) != before


def test_write_is_atomic(tmp_path, monkeypatch):
    """A write that fails half-way leaves the old file as it was and no temporary file."""
    calls = []
    path = cache_path("square", {}, tmp_path)
    path.write_bytes(b"old content")
    real = ca.Function.serialize

    def failing_serialize(self):
        real(self)
        raise OSError("disk full")  # after the header was written to the temporary file

    monkeypatch.setattr(ca.Function, "serialize", failing_serialize)
    f = cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    assert calls == ["square"] and float(f(2.0)) == 5.0  # still returned
    assert path.read_bytes() == b"old content"
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_unwritable_directory_still_returns_the_function(tmp_path, capsys):
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    calls = []
    f = cached("square", {}, builder(calls), directory=not_a_dir)
    assert float(f(1.0)) == 2.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not cached (" in err


def test_no_cache_env_builds_every_time(tmp_path, monkeypatch):
    monkeypatch.setenv("ATL_OCP_NO_CACHE", "1")
    calls = []
    cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    cached("square", {}, builder(calls), directory=tmp_path, announce=False)
    assert calls == ["square", "square"] and list(tmp_path.iterdir()) == []


def test_cache_directory_from_the_environment(tmp_path, monkeypatch):
    for var in ("ATL_OCP_CACHE_DIR", "ATL_OCP_CACHE", "XDG_CACHE_HOME"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_directory() == tmp_path / "home" / ".cache" / "atl_ocp" / "casadi"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_directory() == tmp_path / "xdg" / "atl_ocp" / "casadi"
    monkeypatch.setenv("ATL_OCP_CACHE", str(tmp_path / "tables"))
    assert cache_directory() == tmp_path / "tables" / "casadi"
    monkeypatch.setenv("ATL_OCP_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_directory() == tmp_path / "mine" / "casadi"


def test_bad_name_key_or_build(tmp_path):
    with pytest.raises(ValueError, match="letters"):
        cache_path("a/b", {}, tmp_path)
    with pytest.raises(ValueError, match="JSON"):
        cache_path("f", {"x": object()}, tmp_path)
    with pytest.raises(ValueError, match="named 'other'"):
        cached("other", {}, builder([], "square"), directory=tmp_path, announce=False)


def test_loop_functions_round_trip(tmp_path):
    """The loop's certificate and Newton step, loaded from the cache, give the built ones' values."""
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.problems.loop import LoopProblem
    from atl_ocp.solving.loop.solve import solve_loop

    mesh = Mesh(3, 8)
    P = LoopProblem(mesh)
    sol = solve_loop(0.2, 0.03, mesh=mesh)
    key = {"mesh": [mesh.intervals, mesh.degree, mesh.scheme]}
    for name in ("certificate", "newton_step"):
        built = getattr(P, name)
        cached(name, key, lambda: built, directory=tmp_path, announce=False)
        loaded = cached(name, key, lambda: pytest.fail("should load"), directory=tmp_path, announce=False)
        assert loaded is not built
        for a, b in zip(built(sol.w, [0.2, 0.03]), loaded(sol.w, [0.2, 0.03])):
            assert np.array_equal(np.array(a), np.array(b))


def test_size_is_bounded_after_each_build_least_recently_used_first(tmp_path, monkeypatch):
    import os

    calls = []
    for n in range(4):
        cached("square", {"n": n}, builder(calls), directory=tmp_path, announce=False)
    files = {n: cache_path("square", {"n": n}, tmp_path) for n in range(4)}
    size = files[0].stat().st_size
    for n, f in files.items():  # n = 0 oldest ... 3 newest
        os.utime(f, (1000.0 + n, 1000.0 + n))
    cached("square", {"n": 0}, builder(calls), directory=tmp_path, announce=False)  # loaded: now most recent
    assert calls == ["square"] * 4
    monkeypatch.setenv("ATL_OCP_CACHE_MAX_MB", str(2.5 * size / 1e6))
    cached("square", {"n": 9}, builder(calls), directory=tmp_path, announce=False)
    left = {p.name for p in tmp_path.glob("*.casadi")}
    # 5 files of one size, room for 2: the new one and the one just loaded stay, the three oldest go
    assert left == {files[0].name, cache_path("square", {"n": 9}, tmp_path).name}


def test_size_bound_from_the_environment(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("ATL_OCP_CACHE_MAX_MB", "12.5")
    assert cache.max_cache_bytes() == 12.5e6
    monkeypatch.delenv("ATL_OCP_CACHE_MAX_MB")
    assert cache.max_cache_bytes() == cache.DEFAULT_MAX_MB * 1e6
    for bad in ("-1", "nan", "lots", "2e6"):
        monkeypatch.setenv("ATL_OCP_CACHE_MAX_MB", bad)
        with pytest.raises(ValueError, match=r"ATL_OCP_CACHE_MAX_MB must be a number of MB in \[0, 1e6\]"):
            cache.max_cache_bytes()
    calls = []
    f = cached("square", {"n": 1}, builder(calls), directory=tmp_path)  # a bad bound is said, nothing lost
    assert float(f(2.0)) == 5.0 and "cache size not bounded" in capsys.readouterr().err
