"""``atl --help`` and argument errors answer without importing the numerical stack."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "casadi", "matplotlib", "skimage")

# Runs main(argv) in a fresh interpreter, then prints the exit status and which heavy packages it imported.
PROBE = """
import json, sys
from atl_ocp.cli import main
argv = json.loads(sys.argv[1])
try:
    rc = main(argv)
except SystemExit as exc:  # argparse's --help exits
    rc = exc.code
heavy = sorted({m.split('.')[0] for m in sys.modules} & set(json.loads(sys.argv[2])))
import os
print(json.dumps({"rc": rc, "heavy": heavy, "blas": os.environ.get("OPENBLAS_NUM_THREADS")}))
"""


def probe(argv: list[str], **extra_env: str) -> tuple[dict, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), **extra_env)
    r = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=60)
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


from atl_ocp.cli import COMMANDS  # noqa: E402  (light: the probe below checks it)


@pytest.mark.parametrize("argv", [["--help"], ["--version"]] + [[name, "--help"] for name in COMMANDS])
def test_help_imports_no_numerical_package(argv):
    out, _ = probe(argv)
    assert out["rc"] == 0
    assert out["heavy"] == []


@pytest.mark.parametrize("argv, words", [
    (["solve", "--delta", "abc"], "expected a number"),
    (["solve"], "--delta"),
    (["nosuch"], "invalid choice"),
    (["curve", "--points", "0"], "must be an integer in [2, 5000]"),
    (["solve", "--delta", "0.1", "--scheme", "chebyshev"], "invalid choice"),
    (["solve", "--delta", "nan"], "finite"),
])
def test_argument_errors_import_no_numerical_package(argv, words):
    out, err = probe(argv)
    assert out["rc"] == 2
    # ``atl curve`` forks its figure worker before parsing, from a process that has imported numpy (the
    # worker then need not import it again: atl_ocp.cli.figure_process.prestart); nothing else is imported
    assert out["heavy"] == (["numpy"] if argv[0] == "curve" and sys.platform.startswith("linux") else [])
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("atl: error:") and words in lines[0]


def test_a_solve_still_imports_the_solver():
    # The probe itself can see the numerical stack: a real command does import it.
    out, _ = probe(["solve", "--delta", "0.2", "--json"])
    assert out["rc"] == 0
    assert "numpy" in out["heavy"]


def test_default_mesh_arguments_match_the_solver():
    from atl_ocp.cli.common import DEFAULT_MESH_ARGS
    from atl_ocp.solving.loop.solve import DEFAULT_MESH

    assert DEFAULT_MESH_ARGS == (DEFAULT_MESH.intervals, DEFAULT_MESH.degree, DEFAULT_MESH.scheme)


def test_blas_single_threaded_unless_chosen(monkeypatch):
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        monkeypatch.delenv(var, raising=False)
    assert probe(["--version"])[0]["blas"] == "1"
    assert probe(["--version"], OPENBLAS_NUM_THREADS="2")[0]["blas"] == "2"
    assert probe(["--version"], OMP_NUM_THREADS="2")[0]["blas"] is None


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_table_progress_bar_on_a_terminal(monkeypatch):
    from atl_ocp.cli.classify import TableProgress
    from atl_ocp.statespace.gamma_table import TableSpec

    rows = len(TableSpec().taus())
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    progress = TableProgress()
    for k in range(rows):
        progress(f"tau={k / 100:g}: 56 solves, delta up to 0.49")
    out = term.getvalue()
    assert "gamma_c table" in out and f"{rows}/{rows}" in out and "56 solves" not in out
    assert progress._bar is None  # closed after the last row


def test_table_progress_lines_when_piped(monkeypatch):
    from atl_ocp.cli.classify import TableProgress

    piped = io.StringIO()
    monkeypatch.setattr(sys, "stderr", piped)
    TableProgress()("tau=0: 56 solves, delta up to 0.49")
    assert piped.getvalue() == "  building gamma_c table: tau=0: 56 solves, delta up to 0.49\n"
