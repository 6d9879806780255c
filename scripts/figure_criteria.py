"""Figure of both adhesion criteria's limiting curves for tau = 0 and 0.03: docs/criteria.png.

Sweeps :func:`atl_ocp.solving.loop.solve.solve_loop` in delta with warm starts, evaluates
``gamma("paper")`` and ``gamma("energy")`` with stability and self-contact of
every loop, and adds, at tau = 0.03, the energy criterion of the independent
minimiser held at fixed interface overlap (Richardson-extrapolated from 200 and
400 elements). Prints the numbers it plots.

Usage: PYTHONPATH=. python scripts/figure_criteria.py [--out docs/criteria.png]
"""

from __future__ import annotations

import argparse
import math
import time

from atl_ocp.cli import limit_blas_threads

limit_blas_threads()  # before NumPy loads: the stability tests' small dense algebra is slower on threads

import numpy as np  # noqa: E402

from atl_ocp.analysis.energy import minimise_energy  # noqa: E402
from atl_ocp.solving.loop.solve import SolveError, max_overlap, solve_loop  # noqa: E402


def sweep(tau: float, deltas: np.ndarray) -> dict:
    out = {k: [] for k in ("delta", "paper", "energy", "stable", "physical", "eig")}
    sol = None
    for d in deltas:
        if d >= max_overlap(tau):
            break
        try:
            sol = solve_loop(float(d), tau, guess=sol)
        except SolveError as exc:
            print(f"  tau={tau:g}: family not continued beyond delta={out['delta'][-1]:.4g} ({exc})")
            break
        out["delta"].append(sol.delta)
        out["paper"].append(sol.gamma("paper"))
        out["energy"].append(sol.gamma("energy"))
        out["stable"].append(sol.stable)
        out["eig"].append(sol.min_eigenvalue)
        out["physical"].append(sol.physical)
    return {k: np.array(v) for k, v in out.items()}


def minimiser_gamma(delta: float, tau: float) -> float:
    g1 = minimise_energy(delta, tau, n=200).gamma_energy
    g2 = minimise_energy(delta, tau, n=400).gamma_energy
    return (4 * g2 - g1) / 3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/criteria.png")
    args = ap.parse_args()
    t0 = time.perf_counter()
    deltas = np.concatenate([np.linspace(0.002, 0.45, 57), np.linspace(0.455, 0.498, 12)])
    curves = {tau: sweep(tau, deltas) for tau in (0.0, 0.03)}
    check_d = np.array([0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45])
    g_min = np.array([minimiser_gamma(float(d), 0.03) for d in check_d])
    print(f"swept in {time.perf_counter() - t0:.1f} s")
    for tau, c in curves.items():
        print(f"tau={tau:g}: {len(c['delta'])} loops, delta up to {c['delta'][-1]:.4g}; "
              f"all stable: {bool(c['stable'].all())} (smallest eigenvalue {c['eig'].min():.4g}); "
              f"all physical: {bool(c['physical'].all())}")
        for d in (0.02, 0.1, 0.3):
            i = int(np.argmin(np.abs(c["delta"] - d)))
            print(f"   delta={c['delta'][i]:.4f}  gamma_paper={c['paper'][i]:.6g}  gamma_energy={c['energy'][i]:.6g}  "
                  f"ratio={c['energy'][i] / c['paper'][i]:.4f}")
    print("tau=0.03, energy criterion at fixed interface overlap (minimiser) vs along the BVP family:")
    c = curves[0.03]
    for d, g in zip(check_d, g_min):
        gb = float(np.interp(d, c["delta"], c["energy"]))
        print(f"   delta={d:.2f}  minimiser={g:.6g}  BVP={gb:.6g}  rel.diff={(g - gb) / gb:+.4f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from atl_ocp.io import atomic_save
    from atl_ocp.plotting.labels import DELTA, GAMMA, Once, legend_outside, log_axis, tau_label

    fig, ax = plt.subplots(figsize=(9.0, 4.6))
    once = Once()
    colours = {0.0: "tab:blue", 0.03: "tab:red"}
    for tau, c in curves.items():
        ax.plot(c["delta"], c["paper"], "-", color=colours[tau], label=f"paper, {tau_label(tau)}")
        ax.plot(c["delta"], c["energy"], "--", color=colours[tau], label=f"energy, {tau_label(tau)}")
        bad = ~(c["stable"] & c["physical"])
        if bad.any():
            ax.plot(c["delta"][bad], c["energy"][bad], "kx", label=once("unstable or non-physical"))
    ax.plot(check_d, g_min, "o", mfc="none", color=colours[0.03], ms=5,
            label=f"energy, {tau_label(0.03)}, minimiser at fixed interface overlap")
    limits = r"limits at $t/L = 0$: $\Delta/L \to 0$ and $1/2$"
    for val, txt in ((1.5 * math.pi**2, r"$3\pi^2/2$"), (math.pi**2, r"$\pi^2$")):
        ax.annotate(txt, (0.0, val), xytext=(4, -7), textcoords="offset points", fontsize=7, va="center")
        ax.plot([0.0], [val], "k.", ms=4, clip_on=False, label=once(limits))
    for val, txt in ((24 * math.pi**2, r"$24\pi^2$"), (16 * math.pi**2, r"$16\pi^2$")):
        ax.annotate(txt, (0.5, val), xytext=(-5, 0), textcoords="offset points", fontsize=7, va="center",
                    ha="right")  # inside the axes: the legend is to the right of them
        ax.plot([0.5], [val], "k.", ms=4, clip_on=False, label=once(limits))
    log_axis(ax, "y")
    ax.set_xlim(0, 0.5)
    ax.set_xlabel(f"overlap {DELTA}")
    ax.set_ylabel(f"critical adhesion {GAMMA}")
    ax.set_title("Limiting curves: paper criterion vs energy release rate", fontsize=10)
    legend_outside(ax, fontsize=7)
    fig.tight_layout()
    try:
        atomic_save(args.out, lambda p: fig.savefig(p, dpi=130, bbox_inches="tight"))
    finally:
        plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
