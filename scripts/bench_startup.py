"""Wall time of whole ``atl`` commands, each run in a fresh process.

Usage::

    python scripts/bench_startup.py [--runs 5]

Runs ``python -m atl_ocp.cli ...`` (this checkout's package, first on
``PYTHONPATH``) ``--runs`` times per command, in a scratch directory, and
prints the best and median wall and CPU time of each, with the machine's load
average (on a busy machine the CPU time is the steadier number).
The commands take turns, run by run (a slow spell of the machine then
affects them alike). One untimed run of each command goes first (it warms the OS file cache and
any on-disk cache of the package, and writes the package's bytecode:
``PYTHONDONTWRITEBYTECODE`` is dropped from the commands' environment, as an
installed package has its bytecode compiled).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CURVE = ("curve", "--tau", "0.03", "--delta-min", "0.002", "--delta-max", "0.45", "--points", "225", "--no-progress")
#: (environment variables set, arguments) of each timed command.
COMMANDS: tuple[tuple[dict[str, str], tuple[str, ...]], ...] = (
    ({}, ("--help",)),
    ({}, ("solve", "--delta", "abc")),
    ({}, ("solve", "--delta", "0.2", "--json")),
    ({}, ("solve", "--delta", "0.2", "--tau", "0.03", "--json")),
    ({}, CURVE),
    ({"ATL_OCP_FIGURE_PROCESS": "0"}, CURVE),  # the figure drawn in the command's own process
)


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_once(args: tuple[str, ...], cwd: str, env: dict[str, str]) -> tuple[float, float, int]:
    """Wall and CPU time of one fresh ``python -m atl_ocp.cli *args``, and its exit status."""
    c0, t0 = _child_cpu(), time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "atl_ocp.cli", *args], cwd=cwd, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0, _child_cpu() - c0, r.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs per command (default 5)")
    opts = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    # an installed package has its bytecode compiled: without it every run compiles the package's sources
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    print(f"python {sys.version.split()[0]}; {os.cpu_count()} cores; load average "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"{'command':<110} {'status':>6} {'wall best':>9} {'median':>7} {'CPU best':>9} {'median':>7}  (s)")
    with tempfile.TemporaryDirectory() as cwd:
        status = [run_once(args, cwd, dict(env, **extra))[2] for extra, args in COMMANDS]  # untimed warm-up
        runs: list[list] = [[] for _ in COMMANDS]
        for _ in range(opts.runs):  # the commands in turn, so that a slow spell of the machine hits them alike
            for k, (extra, args) in enumerate(COMMANDS):
                runs[k].append(run_once(args, cwd, dict(env, **extra)))
        for (extra, args), rc, rs in zip(COMMANDS, status, runs):
            wall, cpu = [r[0] for r in rs], [r[1] for r in rs]
            shown = "".join(f"{k}={v} " for k, v in extra.items()) + "atl " + " ".join(args)
            print(f"{shown:<110} {rc:>6} {min(wall):9.3f} {statistics.median(wall):7.3f} "
                  f"{min(cpu):9.3f} {statistics.median(cpu):7.3f}")
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
