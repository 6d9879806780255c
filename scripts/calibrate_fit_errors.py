"""Calibrate the reader's systematic errors (atl_ocp.images.residuals.SYSTEMATIC_PX) on rendered photographs.

Renders N photographs as the slow coverage test of tests/test_fit.py does, but from other seeds
(generator seed SEED, photograph seeds SEED*100 + k; the test uses 2024 and 1000 + k), fits each and
keeps the Jacobian and residuals. Then, block by block (midline -> delta, thickness -> tau,
tail -> overhang), it picks the systematic error in pixels whose standard errors make the rates
within 1 and 2 sigma closest to the normal 0.683 and 0.954 (least squares of the two rates, on a
grid of 0.005 px), the other blocks held, two rounds. It prints the rates with no systematic error, with
SYSTEMATIC_PX as it is, and with the calibrated values.

    PYTHONPATH=. python scripts/calibrate_fit_errors.py [SEED [N]]     (default 78 45: ~6 min)
"""

from __future__ import annotations

import sys
import types

import numpy as np

sys.path.insert(0, "tests")

import atl_ocp.images.fit as F  # noqa: E402
import atl_ocp.images.residuals as R  # noqa: E402
from atl_ocp.images.reading import extract_centreline  # noqa: E402
from test_fit import _photo  # noqa: E402

NAMES = ("delta", "tau", "overhang")
PAIRS = (("midline", "delta"), ("thickness", "tau"), ("tail", "overhang"))


def collect(seed: int, n: int) -> list[dict]:
    rows, captured = [], {}
    original = F._covariance

    def capture(prob, J, r, bandwidth, *a, **k):
        captured.update(sizes=dict(prob.blocks_sizes), weights=dict(prob.weights), J=J.copy(), r=r.copy(),
                        thickness_px=prob.cl.thickness_px, step=prob.cl.step, names=prob.names())
        return original(prob, J, r, bandwidth, *a, **k)

    F._covariance = capture
    rng = np.random.default_rng(seed)
    try:
        for k in range(n):
            delta, tau = float(rng.uniform(0.1, 0.3)), float(rng.uniform(0.008, 0.02))
            overhang = float(rng.uniform(0.05, 0.1)) if k % 3 else 0.0
            _, r = _photo(delta, tau, overhang, seed * 100 + k)
            f = F.fit(extract_centreline(r.image), restarts=False, camera="none")  # square on, as calibrated
            rows.append(dict(truth=(delta, tau, overhang), fit=(f.delta, f.tau, f.overhang), **captured))
            print(f"{k + 1}/{n}", f.verdict, flush=True)
    finally:
        F._covariance = original
    return rows


def z_values(rows: list[dict], e: dict) -> dict:
    z = {n: [] for n in NAMES}
    for row in rows:
        prob = types.SimpleNamespace(blocks_sizes=row["sizes"], weights=row["weights"],
                                     cl=types.SimpleNamespace(thickness_px=row["thickness_px"], step=row["step"]))
        sd = dict(zip(row["names"], np.sqrt(np.diag(R._covariance(prob, row["J"], row["r"], 0.25, systematic=e)))))
        for i, n in enumerate(NAMES):
            if n in sd:
                z[n].append(abs(row["fit"][i] - row["truth"][i]) / sd[n])
    return {n: np.array(v) for n, v in z.items()}


def rates(z: np.ndarray) -> tuple[float, float]:
    return float(np.mean(z < 1)), float(np.mean(z < 2))


def show(rows: list[dict], e: dict) -> str:
    return "; ".join(f"{n} ({v.size}): {rates(v)[0]:.2f} {rates(v)[1]:.2f}" for n, v in z_values(rows, e).items())


def main() -> None:
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 78
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 45
    rows = collect(seed, n)
    print("within 1 and 2 sigma, no systematic error:", show(rows, {k: 0.0 for k in R.SYSTEMATIC_PX}))
    print("with SYSTEMATIC_PX =", R.SYSTEMATIC_PX, ":", show(rows, R.SYSTEMATIC_PX))
    e = dict(R.SYSTEMATIC_PX)
    grid = np.round(np.arange(0.005, 0.2001, 0.005), 4)
    for _ in range(2):
        for block, par in PAIRS:
            def loss(x):
                r1, r2 = rates(z_values(rows, {**e, block: x})[par])
                return (r1 - 0.6827) ** 2 + (r2 - 0.9545) ** 2
            e[block] = float(min(grid, key=loss))
    print("calibrated:", e, ":", show(rows, e))


if __name__ == "__main__":
    main()
