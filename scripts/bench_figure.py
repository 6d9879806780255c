"""The cost of ``atl curve``'s state-space figure, each part in fresh processes.

Usage::

    PYTHONPATH=. python scripts/bench_figure.py [--runs 5]

Traces the ``t/L = 0.03`` curve at 225 overlaps once, pickles its view
(:class:`atl_ocp.plotting.views.CurveView`), then times, ``--runs`` times
each in fresh interpreters with ``OPENBLAS_NUM_THREADS=1``:

- the figure worker's start with no request
  (``python -m atl_ocp.plotting.worker state < /dev/null``: its imports and
  :func:`~atl_ocp.plotting.worker.warm`);
- in one fresh process, importing :mod:`atl_ocp.plotting.state` and then
  drawing the figure with :func:`~atl_ocp.plotting.state.plot_state_space`
  (both timed inside the process).

Prints best and median in seconds. Not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

DRAW = """
import pickle, sys, time
t0 = time.perf_counter()
from atl_ocp.plotting.state import plot_state_space
t1 = time.perf_counter()
plot_state_space(pickle.load(open(sys.argv[1], "rb")), sys.argv[2])
print(t1 - t0, time.perf_counter() - t1)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs of each (default 5)")
    opts = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    from atl_ocp.plotting.views import CurveView
    from atl_ocp.solving.loop.continuation import trace_limit_curve

    curve = trace_limit_curve(0.03, delta_min=0.002, delta_max=0.45, points=225)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    print(f"{os.cpu_count()} cores; load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "curves.pkl"
        data.write_bytes(pickle.dumps([CurveView.of(curve)]))
        png = str(Path(tmp) / "state_space.png")
        start, imports, draws = [], [], []
        for i in range(opts.runs + 1):  # the first of each is untimed (bytecode, OS caches)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "atl_ocp.plotting.worker", "state"], input=b"", env=env,
                           check=True)
            if i:
                start.append(time.perf_counter() - t)
            out = subprocess.run([sys.executable, "-c", DRAW, str(data), png], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            if i:
                imports.append(float(out[0]))
                draws.append(float(out[1]))

    def fmt(xs: list[float]) -> str:
        return f"best {min(xs):.3f} s, median {statistics.median(xs):.3f} s"

    print(f"figure worker's start, no request (imports and warm-up): {fmt(start)}")
    print(f"import atl_ocp.plotting.state (matplotlib) in a fresh process: {fmt(imports)}")
    print(f"plot_state_space, 225-point curve, after that import: {fmt(draws)}")
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
