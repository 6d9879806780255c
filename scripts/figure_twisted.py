"""gamma_c(delta) of the Moebius loop for tau in {0, 0.01, 0.03} and beta in {10, 100, 1000}, folds and stability.

Usage: PYTHONPATH=. python scripts/figure_twisted.py [--quick]
Writes docs/twisted.png (one column per tau, one row per criterion (paper, energy), the planar loop at the same tau in black, folds marked x,
points found unstable marked o) and docs/twisted_ribbon.png, and prints every measured number:
per curve where it ends (fold or end of range), max |link - 1/2|, time per point, and the stability
samples along it (tau = 0: the discrete rod of atl_ocp.analysis.twisted_rods, N = 100 edges;
tau > 0: the direct transcription of atl_ocp.analysis.twisted_thick_direct, N = 25 intervals per
region), for the Moebius loop (n = 1) and the planar loops (n = 0) in 3-D.
--quick: beta = 100 only and fewer stability samples.
"""

import sys
import time

import numpy as np

from atl_ocp.analysis.twisted_rods import minimise_discrete
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.analysis.twisted_thick_direct import minimise_thick_direct
from atl_ocp.plotting.twisted import plot_ribbon, plot_twisted_panels
from atl_ocp.solving.loop.continuation import trace_limit_curve
from atl_ocp.solving.twisted import TwistedSolveError, solve_twisted, twisted_curve
from atl_ocp.solving.twisted_thick import explore_thick

quick = "--quick" in sys.argv
betas = (100.0,) if quick else (10.0, 100.0, 1000.0)
taus = (0.0, 0.01, 0.03)
samples = (0.05, 0.2, 0.4) if quick else (0.05, 0.1, 0.2, 0.3, 0.4, 0.44)
D_MIN, D_MAX = 0.02, 0.46


def stability(sol):
    """Smallest reduced-Hessian eigenvalue at the solution's overlap (the method depends on tau)."""
    if sol.tau == 0.0:
        return minimise_discrete(sol.delta, sol.half_twists, sol.beta, sol.c, edges=100).min_eigenvalue
    return minimise_thick_direct(sol, 25, stability=True).min_eigenvalue


def stability_along(sols, label):
    picked = []
    for d in samples:
        near = min(sols, key=lambda s: abs(s.delta - d))
        if abs(near.delta - d) < 0.02 and near not in picked:
            picked.append(near)
    if sols[-1] not in picked:
        picked.append(sols[-1])  # the last point (at a fold: the fold)
    out = []
    for s in picked:
        ev = stability(s)
        out.append((s.delta, s, ev))
        print(f"  {label}: delta = {s.delta:.4f}  gamma_paper = {s.gamma_paper:.4f}  gamma_energy = "
              f"{s.gamma_energy:.4f}  min eigenvalue = {ev:.4g}")
    return out


panels = {}
for tau in taus:
    t = time.perf_counter()
    planar = trace_limit_curve(tau, delta_min=D_MIN, delta_max=D_MAX, points=60)
    planar_energy = trace_limit_curve(tau, delta_min=D_MIN, delta_max=D_MAX, points=60, criterion="energy")
    print(f"tau = {tau:g}, planar: ends at delta = {planar.delta_end:.6g} ({planar.delta_end_reason}), "
          f"{time.perf_counter() - t:.1f} s")
    curves, folds, stab = {}, [], {}
    for beta in betas:
        t = time.perf_counter()
        try:
            if tau == 0.0:
                sols = twisted_curve(np.linspace(D_MIN, D_MAX, 23), half_twists=1, beta=beta, c=1.0)
                reason = f"end of the range delta = {D_MAX}"
            else:
                sols, found = explore_thick(D_MIN, tau, 1, beta, 1.0, upper=D_MAX, writhe_points=1200, step=0.2)
                reason = found.reason
                if "loss of" in reason:  # the tilt's boundary layer (width ~ tau sqrt(beta/c)): refine once
                    print(f"tau = {tau:g}, beta = {beta:g}: on Mesh(16, 5) the curve ends at delta = "
                          f"{found.value_end:.6g}: {reason}; again on Mesh(32, 5)")
                    sols, found = explore_thick(D_MIN, tau, 1, beta, 1.0, upper=D_MAX, mesh=Mesh(32, 5),
                                                writhe_points=1200, step=0.2)
                    reason = found.reason + " (Mesh(32, 5))"
                folds += [(x.delta, x) for x in sols[-1:] if "fold" in reason]
        except TwistedSolveError as e:
            print(f"tau = {tau:g}, beta = {beta:g}: {e}")
            continue
        el = (time.perf_counter() - t) / len(sols)
        for d in (0.05, 0.2, 0.4):
            x = min(sols, key=lambda s: abs(s.delta - d))
            print(f"  near delta = {d}: delta = {x.delta:.4f}, gamma_paper = {x.gamma_paper:.4f}, "
                  f"gamma_energy = {x.gamma_energy:.4f}")
        print(f"tau = {tau:g}, beta = {beta:g}, n = 1: {len(sols)} points, delta in [{sols[0].delta:.4f}, "
              f"{sols[-1].delta:.6f}], ends: {reason}; at the end gamma_paper {sols[-1].gamma_paper:.4f}, "
              f"gamma_energy {sols[-1].gamma_energy:.4f}; "
              f"max |link - 1/2| = {max(abs(s.link - 0.5) for s in sols):.2e}; {el:.2f} s per point")
        curves[f"beta = {beta:g}"] = sols
        stab[f"n = 1, beta = {beta:g}"] = stability_along(sols, f"n = 1, beta = {beta:g}")
        # the planar loop (n = 0) in 3-D along its own curve at this tau and beta: can it buckle out of plane?
        zero = [solve_twisted(d, tau, half_twists=0, beta=beta, c=1.0, writhe_points=8, mesh=sols[0].mesh)
                for d in samples if d < planar.delta_end]
        stab[f"n = 0, beta = {beta:g}"] = stability_along(zero, f"n = 0, beta = {beta:g}")
    panels[tau] = dict(curves=curves, planar={"paper": (planar.delta, planar.gamma),
                                              "energy": (planar_energy.delta, planar_energy.gamma)},
                       folds=folds, stability=stab)

plot_twisted_panels(panels, "docs/twisted.png", criteria=("paper", "energy"))
plot_ribbon(solve_twisted(0.2, half_twists=1, beta=100.0, c=1.0), "docs/twisted_ribbon.png")
plot_ribbon(solve_twisted(0.2, 0.03, half_twists=1, beta=100.0, c=1.0, writhe_points=8), "docs/twisted_ribbon_thick.png")
print("wrote docs/twisted.png, docs/twisted_ribbon.png, docs/twisted_ribbon_thick.png")
