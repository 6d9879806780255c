"""The Moebius ribbon loop whose inflection lies in the overlap A, beside the flip-symmetric loop (inflection on B).

Usage: PYTHONPATH=. python scripts/ribbon_inflection_a.py [widths, comma-separated] [edges for stability]
Defaults: widths 0.05,0.1,0.2; 100 edges.
For each width: the symmetric loop at delta = 0.45 (from w/L = 0.1, delta = 0.2, continued in delta then width),
its stability and the state beside it (label_stability: the discrete ribbon's descent re-converged on the
declaration with the inflection in A), the energy criterion of that state against the finite-difference
derivative of the energy along the peeling path (``e_delta (1 - delta) - e - omega e_omega``, h = 1e-4), then
both branches continued in delta (natural continuation) with the discrete ribbon's label at a few overlaps.
Prints markdown rows.
"""

import sys
import time

from atl_ocp.solving.ribbon import RibbonSolveError, label_stability, solve_ribbon
from atl_ocp.solving.ribbon_wunderlich import continued

widths = [float(x) for x in sys.argv[1].split(",")] if len(sys.argv) > 1 else [0.05, 0.1, 0.2]
edges = int(sys.argv[2]) if len(sys.argv) > 2 else 100
DELTA, H = 0.45, 1e-4
ALONG = (0.44, 0.42, 0.4, 0.38, 0.35, 0.3, 0.25, 0.2)
LABELLED = (0.44, 0.42, 0.4, 0.3, 0.2)


def label(s):
    if s.delta not in LABELLED:
        return ""
    lab = label_stability(s, edges)
    if lab.stable:
        return f"{lab.smallest_eigenvalue:.4g} (stable)"
    o = lab.stable_state
    return lab.stability_note + ("" if o is None else (
        f"; beside it: energy {o.energy:.6f}, gamma_paper {o.gamma_paper:.6f}, gamma_energy {o.gamma_energy:.6f}, "
        f"inflection at s = {', '.join(f'{x:.4f}' for x in o.switches)} (in {o.inflection_in}), residual "
        f"{o.residual:.1e}, {o.stability_note}"))


def row(w, s, what):
    return (f"| {w:g} | {s.delta:g} | {what} | {s.energy:.6f} | {s.gamma_paper:.6f} | {s.gamma_energy:.6f} | "
            f"{', '.join(f'{x:.4f}' for x in s.switches)} | {s.link:.7f} | {s.residual:.1e} | {label(s)} |")


print("| w/L | delta | state | energy | gamma_paper | gamma_energy | inflection s | link | residual | stability |")
print("|---|---|---|---|---|---|---|---|---|---|")
base = solve_ribbon(0.2, 1, 0.1, writhe_points=8)
for w in widths:
    t0 = time.time()
    sym = continued(base, delta=DELTA, width=w, writhe_points=None)
    lab = label_stability(sym, edges)
    new = lab.stable_state
    print(f"| {w:g} | {DELTA:g} | symmetric (on B) | {sym.energy:.6f} | {sym.gamma_paper:.6f} | {sym.gamma_energy:.6f} | "
          f"{', '.join(f'{x:.4f}' for x in sym.switches)} | {sym.link:.7f} | {sym.residual:.1e} | {lab.stability_note} |",
          flush=True)
    if new is None:
        print(f"| {w:g} | {DELTA:g} | beside it: not found ({lab.stable_state_note}) |", flush=True)
        continue
    print(f"| {w:g} | {DELTA:g} | beside it (in {new.inflection_in}) | {new.energy:.6f} | {new.gamma_paper:.6f} | "
          f"{new.gamma_energy:.6f} | {', '.join(f'{x:.4f}' for x in new.switches)} | {new.link:.7f} | "
          f"{new.residual:.1e} | {new.stability_note} |", flush=True)
    e = {key: continued(new, DELTA + dd, w + dw).energy
         for key, (dd, dw) in {"d+": (H, 0), "d-": (-H, 0), "w+": (0, H), "w-": (0, -H)}.items()}
    e_delta, e_omega = (e["d+"] - e["d-"]) / (2 * H), (e["w+"] - e["w-"]) / (2 * H)
    fd = e_delta * (1 - DELTA) - new.energy - w * e_omega
    print(f"<!-- w/L = {w:g}: gamma_energy {new.gamma_energy:.6f}, finite differences {fd:.6f} (relative "
          f"{abs(fd - new.gamma_energy) / new.gamma_energy:.1e}; without omega e_omega {fd + w * e_omega:.6f}) -->",
          flush=True)
    for name, start in (("symmetric (on B)", sym), (f"in {new.inflection_in}", new)):
        s = start
        for d in ALONG:
            try:
                s = continued(s, delta=d, writhe_points=None)
            except RibbonSolveError as exc:  # a branch that stops is said, the next one tried
                print(f"| {w:g} | {d:g} | {name}: stopped ({str(exc)[:120]}) |", flush=True)
                break
            print(row(w, s, name), flush=True)
    print(f"<!-- w/L = {w:g}: {time.time() - t0:.0f} s -->", flush=True)
