"""Benchmark: the tau = 0.03 curve of limiting equilibria, atl_ocp against scipy's solve_bvp.

Usage: python scripts/bench_curve.py [--points 200] [--tau 0.03] [--delta-max 0.45]
                                     [--bvp-tol TOL] [--atl-intervals N [--atl-degree D]] [--quick]

Both methods trace the same ``points`` overlaps in [0.001, delta_max] at one
thickness by warm-started natural continuation from a solved loop at
delta = 0.001 (atl_ocp solves its own, cold; solve_bvp gets one), on the same
equations (the paper's 17-condition BVP, regions A and B stacked on xi in
[0, 1] with the parameters s1, s2, H_C; atl_ocp's Newton steps eliminate the
quadrature states x, y, s_C, s_I of its collocation system exactly, see
atl_ocp/reduced.py, which solve_bvp's form of the BVP cannot). Predictors:
atl_ocp's quintic through its last six points, solve_bvp's secant (the
quintic is also timed for solve_bvp: its work does not change). Each is tuned
to the loosest setting whose largest relative error in gamma over all points,
against a high-resolution atl_ocp reference, is below 1e-7: for atl_ocp the
fastest (best of 5 runs in a fresh process) of a list of small meshes that meets it (every point certified as
always: fine-grid residual below 1e-4, Newton to max |g| <= 1e-10), ``tol``
for solve_bvp (analytic Jacobians given to it). Then it prints, for one
process: both wall times (each method timed in fresh processes of its own,
two rounds with the methods alternating, best and median of the runs), the
ratio and both accuracies; where the time goes (function and derivative
evaluation, the solver's own work, linear algebra); the Newton corrector
against the IPOPT corrector; and time per point against the mesh size N.

Not a test: it asserts nothing. Timings on a shared machine are noisy; the
load average is printed first.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.integrate._bvp as _bvp
from scipy.integrate import solve_bvp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from atl_ocp import Mesh, solve_loop  # noqa: E402
from atl_ocp import model  # noqa: E402
from atl_ocp.ocp.collocation import lagrange_basis  # noqa: E402
from atl_ocp.solving.loop.continuation import ContinuationOptions, trace_limit_curve  # noqa: E402
from atl_ocp.problems.loop import loop_problem  # noqa: E402
from atl_ocp.solving.loop.solve import SolveError, Tolerance  # noqa: E402

TARGET = 1e-7


# ---------------------------------------------------------------------------
# the same BVP for solve_bvp: y = [A: x y th n1 n3 u s_C s_I | B: x y th n1 n3 u], p = [s1, s2, H_C]


class BVP:
    """The paper's BVP in solve_bvp's form, with analytic Jacobians and timers."""

    def __init__(self, delta: float, tau: float) -> None:
        self.delta, self.tau = delta, tau
        self.t_eval = 0.0
        self.n_eval = 0
        self.n_jac = 0

    def fun(self, x, y, p):
        t0 = time.perf_counter()
        s1, s2 = p[0], p[1]
        tau = self.tau
        th, n1, n3, u = y[2], y[3], y[4], y[5]
        dm = model.dmbar_du(u, tau)
        fA = np.array([np.sin(th), np.cos(th), u, -u * n3, u * n1, -n1 / dm, 1 + tau * u, 1 + 0.5 * tau * u])
        thB, n1B, n3B, uB = y[10], y[11], y[12], y[13]
        fB = np.array([np.sin(thB), np.cos(thB), uB, -uB * n3B, uB * n1B, -n1B])
        out = np.vstack([s1 * fA, (s2 - s1) * fB])
        self.t_eval += time.perf_counter() - t0
        self.n_eval += 1
        return out

    def fun_jac(self, x, y, p):
        t0 = time.perf_counter()
        self.n_jac += 1
        s1, s2 = p[0], p[1]
        tau = self.tau
        m = y.shape[1]
        J = np.zeros((14, 14, m))
        Jp = np.zeros((14, 3, m))
        th, n1, n3, u = y[2], y[3], y[4], y[5]
        w = 1 + tau * u
        dm = 1 + w**-3
        ddm = -3 * tau * w**-4
        LA = s1
        J[0, 2] = LA * np.cos(th)
        J[1, 2] = -LA * np.sin(th)
        J[2, 5] = LA
        J[3, 5], J[3, 4] = -LA * n3, -LA * u
        J[4, 5], J[4, 3] = LA * n1, LA * u
        J[5, 3] = -LA / dm
        J[5, 5] = LA * n1 * ddm / dm**2
        J[6, 5] = LA * tau
        J[7, 5] = LA * 0.5 * tau
        fA = np.array([np.sin(th), np.cos(th), u, -u * n3, u * n1, -n1 / dm, 1 + tau * u, 1 + 0.5 * tau * u])
        Jp[:8, 0] = fA
        thB, n1B, n3B, uB = y[10], y[11], y[12], y[13]
        LB = s2 - s1
        o = 8
        J[o + 0, o + 2] = LB * np.cos(thB)
        J[o + 1, o + 2] = -LB * np.sin(thB)
        J[o + 2, o + 5] = LB
        J[o + 3, o + 5], J[o + 3, o + 4] = -LB * n3B, -LB * uB
        J[o + 4, o + 5], J[o + 4, o + 3] = LB * n1B, LB * uB
        J[o + 5, o + 3] = -LB
        fB = np.array([np.sin(thB), np.cos(thB), uB, -uB * n3B, uB * n1B, -n1B])
        Jp[8:, 0] = -fB
        Jp[8:, 1] = fB
        self.t_eval += time.perf_counter() - t0
        self.n_eval += 1
        return J, Jp

    def bc(self, ya, yb, p):
        t0 = time.perf_counter()
        s2, H_C = p[1], p[2]
        tau, delta = self.tau, self.delta
        a0, a1, b0, b1 = ya[:8], yb[:8], ya[8:], yb[8:]
        r = np.array([
            a0[0], a0[1], a0[2],
            a1[0] - b0[0], a1[1] - b0[1], a1[2] - b0[2], a1[3] - b0[3], a1[4] - b0[4],
            model.mbar(a1[5], tau, H_C) - b0[5],
            b1[0] + tau, b1[1], b1[2] - 2 * math.pi,
            a0[6] - s2, a1[6] - 1.0, a0[7], a1[7] - delta,
            H_C - model.hamiltonian_B(b1[4], b1[5]),
        ])
        self.t_eval += time.perf_counter() - t0
        return r

    def bc_jac(self, ya, yb, p):
        t0 = time.perf_counter()
        tau = self.tau
        Ja, Jb, Jp = np.zeros((17, 14)), np.zeros((17, 14)), np.zeros((17, 3))
        Ja[0, 0] = Ja[1, 1] = Ja[2, 2] = 1
        for k, (i, j) in enumerate([(0, 8), (1, 9), (2, 10), (3, 11), (4, 12)]):
            Jb[3 + k, i] = 1
            Ja[3 + k, j] = -1
        Jb[8, 5] = model.dmbar_du(yb[5], tau)
        Ja[8, 13] = -1
        Jp[8, 2] = tau
        Jb[9, 8] = Jb[10, 9] = Jb[11, 10] = 1
        Ja[12, 6] = 1
        Jp[12, 1] = -1
        Jb[13, 6] = 1
        Ja[14, 7] = 1
        Jb[15, 7] = 1
        Jp[16, 2] = 1
        Jb[16, 12] = -1
        Jb[16, 13] = -yb[13]
        self.t_eval += time.perf_counter() - t0
        return Ja, Jb, Jp


def gamma_of(sol) -> float:
    uA, uB = sol.y[5, -1], sol.y[13, 0]
    return 0.5 * (uB * uB - uA * uA)


class _LUTimer:
    """Times the sparse LU inside solve_bvp (scipy.integrate._bvp uses splu)."""

    def __init__(self) -> None:
        self.t = 0.0
        self.orig = _bvp.splu

    def __enter__(self):
        def timed(*a, **k):
            t0 = time.perf_counter()
            lu = self.orig(*a, **k)
            self.t += time.perf_counter() - t0
            solve = lu.solve

            class _Wrap:
                def solve(_s, b, *aa, **kk):
                    t1 = time.perf_counter()
                    r = solve(b, *aa, **kk)
                    self.t += time.perf_counter() - t1
                    return r

            return _Wrap()

        _bvp.splu = timed
        return self

    def __exit__(self, *exc):
        _bvp.splu = self.orig


def bvp_curve(deltas: np.ndarray, tau: float, start, tol: float, max_nodes: int = 100000, analytic: bool = True,
              order: int = 1):
    """solve_bvp continued over ``deltas`` with extrapolation predictors and step halving.

    The predictor extrapolates the last ``order + 1`` solutions (evaluated on the current mesh) by a
    polynomial in delta: ``order=1`` is the secant. ``analytic=False`` leaves the Jacobians to solve_bvp's
    finite differences (its default use).
    """
    P0 = loop_problem(start.mesh)
    x = np.linspace(0.0, 1.0, 41)
    zA, _ = P0.A.interpolate(start.w, x)
    zB, _ = P0.B.interpolate(start.w, x)
    y = np.vstack([zA.T, zB.T])
    p = np.array([start.s1, start.s2, start.H_C])
    t_eval, n_calls, n_jac, n_nodes = 0.0, 0, 0, []

    def run(d, x0, y0, p0):
        nonlocal t_eval, n_calls, n_jac
        prob = BVP(d, tau)
        out = solve_bvp(prob.fun, prob.bc, x0, y0, p0, fun_jac=prob.fun_jac if analytic else None,
                        bc_jac=prob.bc_jac if analytic else None, tol=tol, bc_tol=tol, max_nodes=max_nodes)
        t_eval += prob.t_eval
        n_calls += 1
        n_jac += prob.n_jac
        return out

    gammas = np.empty(len(deltas))
    hist = []  # (delta, sol) of the last solutions, the current one last
    cur_d = float(deltas[0])
    timer = _LUTimer()
    t0 = time.perf_counter()
    with timer:
        sol = run(cur_d, x, y, p)
        if sol.status != 0:
            raise RuntimeError(f"solve_bvp failed at the start delta={cur_d}: {sol.message}")
        gammas[0] = gamma_of(sol)
        n_nodes.append(sol.x.size)
        hist.append((cur_d, sol))
        for i in range(1, len(deltas)):
            target = float(deltas[i])
            h = target - cur_d
            while cur_d < target:
                d_next = min(cur_d + h, target)
                xk = sol.x
                pts = hist[-(order + 1):]
                lw = lagrange_basis(np.array([dj for dj, _s in pts]), d_next)[0][0]
                yk, pk = 0.0, 0.0
                for lj, (dj, sj) in zip(lw, pts):  # Lagrange extrapolation on the current mesh
                    yk = yk + lj * (sj.y if sj is sol else sj.sol(xk))
                    pk = pk + lj * sj.p
                new = run(d_next, xk, yk, pk)
                if new.status != 0:
                    h /= 2
                    if h < 1e-8:
                        raise RuntimeError(f"solve_bvp continuation stuck at delta={cur_d}: {new.message}")
                    continue
                sol, cur_d = new, d_next
                hist = hist[-order:] + [(cur_d, sol)]
            gammas[i] = gamma_of(sol)
            n_nodes.append(sol.x.size)
    wall = time.perf_counter() - t0
    return gammas, wall, {"eval": t_eval, "lu": timer.t, "calls": n_calls, "jacobians": n_jac,
                          "nodes": (min(n_nodes), max(n_nodes))}


# ---------------------------------------------------------------------------


def atl_curve(tau, delta_max, points, mesh, corrector="newton"):
    opts = ContinuationOptions(corrector=corrector)
    solve_loop(0.001, tau, mesh=mesh)  # build the NLP and IPOPT instances outside the timing
    return trace_limit_curve(tau, delta_max=delta_max, points=points, mesh=mesh, options=opts)


def step_breakdown(P, curve, tau):
    """Cost of one compiled Newton step and of its parts, each timed alone at a point of the curve (us).

    The parts are separate compiled functions, so they add up to about the step (which also slices ``w`` and
    combines their outputs)."""
    import casadi as ca

    from atl_ocp.problems.loop import BufferedEvaluator

    i = len(curve.delta) // 2
    s = solve_loop(float(curve.delta[i]), tau, mesh=P.mesh)
    w, d = np.array(s.w), float(s.delta)

    def per_call(f, n=100, batches=7):
        """Mean time of a call in the fastest of ``batches`` batches of ``n`` calls (noise only adds time)."""
        f()
        best = math.inf
        for _ in range(batches):
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            best = min(best, (time.perf_counter() - t0) / n)
        return 1e6 * best

    # the step works on the reduced system (quadrature states eliminated): its parts, each a compiled function
    R = P.reduced
    v = w[R.select]
    vm, pm = ca.MX.sym("v", R.n), ca.MX.sym("p", 2)
    gv, J, gd = R.system(vm, pm)
    qr = ca.Function("qr", [vm, pm], [ca.solve(J, ca.horzcat(gv, gd), "qr")])
    expand = ca.Function("expand", [vm, pm], list(R.expand(vm, pm, vm)))
    ev = {k: BufferedEvaluator(f, R.n) for k, f in (("system", R.system), ("sqr", qr), ("expand", expand))}
    out = {k: per_call(lambda e=e: e(v, d, tau)) for k, e in ev.items()}
    out["cert"] = per_call(lambda e=BufferedEvaluator(P.certificate_ode, P.n): e(w, d, tau))
    out["step"] = per_call(lambda: P.certified_step(w, d, tau))
    out["plain"] = per_call(lambda: P.certified_step(w, d, tau, tangent=False))
    full = BufferedEvaluator(P.newton_step_full, P.n)
    out["full"] = per_call(lambda: full(w, d, tau))
    out["qr"] = out["sqr"] - out["system"]
    out["n_reduced"] = R.n
    out["steps"] = int(curve.iterations[1:].sum())
    return out


def ipopt_breakdown(tau, deltas, mesh):
    """IPOPT as the corrector (secant predictor), called directly with timing statistics: evaluations, linear system, rest."""
    P = loop_problem(mesh)
    tol = Tolerance()
    fd, out = tempfile.mkstemp(prefix="atl_ipopt_", suffix=".out")
    os.close(fd)
    S = P.solver({"tol": tol.ipopt, "accept_every_trial_step": "yes", "max_iter": 30,
                  "print_timing_statistics": "yes", "output_file": out, "file_print_level": 3})
    s = solve_loop(float(deltas[0]), tau, mesh=mesh)
    w, lam = s.w, s.lam_g
    prev = None  # (delta, w) of the point before, for a secant predictor
    tot = {"wall": 0.0, "eval": 0.0, "iters": 0, "overall": 0.0, "linear": 0.0, "ipopt_eval": 0.0}
    names = {"overall": "OverallAlgorithm", "linear": "PDSystemSolverTotal", "ipopt_eval": "Function Evaluations"}
    pats = {k: re.compile(re.escape(v) + r"\.*:\s*[\d.]+ \(sys:\s*[\d.]+ wall:\s*([\d.]+)\)") for k, v in names.items()}
    d_cur = float(deltas[0])
    for d in deltas[1:]:
        t0 = time.perf_counter()
        x0 = w if prev is None else w + (d - d_cur) / (d_cur - prev[0]) * (w - prev[1])
        r = S(x0=x0, p=[float(d), tau], lbg=0.0, ubg=0.0, lam_g0=lam)
        tot["wall"] += time.perf_counter() - t0
        st = S.stats()
        tot["eval"] += sum(v for k, v in st.items() if k.startswith("t_wall_nlp"))
        tot["iters"] += int(st.get("iter_count", 0))
        text = Path(out).read_text()
        for k, pat in pats.items():
            m = pat.search(text)
            tot[k] += float(m.group(1)) if m else math.nan
        prev, d_cur = (d_cur, w), float(d)
        w, lam = np.asarray(r["x"]).ravel(), np.asarray(r["lam_g"]).ravel()
    os.unlink(out)
    return tot


def worker(extra: list, args) -> dict:
    """Run this script in a fresh process in one of its timing modes; returns what it prints (JSON)."""
    cmd = [sys.executable, __file__, "--tau", repr(args.tau), "--points", str(args.points),
           "--delta-max", repr(args.delta_max), *extra]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def run_worker(args, deltas) -> None:
    """Timing modes (a fresh process each): ``--worker-atl N D`` and ``--worker-bvp TOL [--fd]``."""
    tau = args.tau
    if args.worker_atl:
        mesh = Mesh(*args.worker_atl)
        t0 = time.perf_counter()
        first = trace_limit_curve(tau, delta_max=args.delta_max, points=args.points, mesh=mesh)
        t_first = time.perf_counter() - t0
        curves = [trace_limit_curve(tau, delta_max=args.delta_max, points=args.points, mesh=mesh) for _ in range(5)]
        best = min(curves, key=lambda c: c.elapsed)
        print(json.dumps({"first": t_first, "times": [c.elapsed for c in curves],
                          "cold": [c.timings["cold_start"] for c in curves], "first_elapsed": first.elapsed,
                          "best": {"elapsed": best.elapsed, "timings": best.timings,
                                   "steps": int(best.iterations[1:].sum())}}))
        return
    start = solve_loop(0.001, tau, mesh=Mesh(36, 6))
    ref = trace_limit_curve(tau, delta_max=args.delta_max, points=args.points, mesh=Mesh(36, 6))
    times, g = [], None
    for _ in range(5):
        g, wall, info = bvp_curve(deltas, tau, start, args.worker_bvp, analytic=not args.fd, order=args.bvp_order)
        times.append(wall)
    print(json.dumps({"times": times, "error": float(np.max(np.abs(g / ref.gamma - 1))),
                      "jacobians": info["jacobians"]}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tau", type=float, default=0.03)
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--delta-max", type=float, default=0.45)
    ap.add_argument("--bvp-tol", type=float, default=None, help="skip the solve_bvp tuning and use this tol")
    ap.add_argument("--atl-intervals", type=int, default=None, help="skip the atl_ocp tuning and use this N ...")
    ap.add_argument("--atl-degree", type=int, default=5, help="... and this degree d")
    ap.add_argument("--quick", action="store_true", help="tune on every 10th point only")
    ap.add_argument("--worker-atl", type=int, nargs=2, metavar=("N", "D"), help=argparse.SUPPRESS)
    ap.add_argument("--worker-bvp", type=float, metavar="TOL", help=argparse.SUPPRESS)
    ap.add_argument("--fd", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--bvp-order", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    tau, points = args.tau, args.points
    deltas = np.linspace(0.001, args.delta_max, points)
    if args.worker_atl or args.worker_bvp:
        run_worker(args, deltas)
        return
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} "
          f"on {os.cpu_count()} cores; scipy {scipy.__version__}")
    print(f"curve: tau={tau}, {points} points, delta in [0.001, {args.delta_max}]; target max rel error in gamma < {TARGET:g}")

    ref_mesh, chk_mesh = Mesh(36, 6), Mesh(48, 6)
    t = time.perf_counter()
    ref = atl_curve(tau, args.delta_max, points, ref_mesh)
    chk = atl_curve(tau, args.delta_max, points, chk_mesh)
    ref_err = float(np.max(np.abs(chk.gamma / ref.gamma - 1)))
    print(f"reference: atl_ocp on Mesh(36, 6); its own error vs Mesh(48, 6): {ref_err:.1e} "
          f"({time.perf_counter() - t:.1f} s)")
    np.testing.assert_array_equal(ref.delta, deltas)

    def err(g):
        return float(np.max(np.abs(np.asarray(g) / ref.gamma - 1)))

    # --- tune atl_ocp: of the meshes meeting the target, the fastest (best of 5 runs in a fresh process: in
    # this long process the timings drift)
    print("\natl_ocp tuning (meshes N x d with at most ~700 unknowns, Newton corrector; error here, time as the "
          "best of 5 runs in a fresh process):")
    chosen = None
    candidates = [(args.atl_intervals, args.atl_degree)] if args.atl_intervals else \
        [(6, 5), (8, 5), (3, 8), (3, 9), (4, 6), (4, 7), (4, 8), (5, 6), (6, 6)]
    for N, d in candidates:
        mesh = Mesh(N, d)
        try:
            c = atl_curve(tau, args.delta_max, points, mesh)
        except SolveError as exc:
            print(f"  {N} x {d}: not certified ({str(exc)[:90]})")
            continue
        e = err(c.gamma)
        t_best = min(worker(["--worker-atl", str(N), str(d)], args)["times"])
        print(f"  {N} x {d} ({loop_problem(mesh).n} unknowns): max rel error {e:.2e}, {t_best:.4f} s")
        if e < TARGET and (chosen is None or t_best < chosen[2]):
            chosen = (mesh, c, t_best)
    if chosen is None:
        print("  no mesh met the target")
        return
    mesh, atl, _ = chosen
    print(f"  chosen: {mesh.intervals} x {mesh.degree}")

    # --- tune solve_bvp: loosest tol meeting the target
    print("\nsolve_bvp tuning (analytic Jacobians, secant predictor, same start):")
    start = solve_loop(0.001, tau, mesh=Mesh(36, 6))
    sub = slice(None, None, 10) if args.quick else slice(None)
    bvp_tol = args.bvp_tol
    if bvp_tol is None:
        for tol in (1e-4, 7e-5, 5e-5, 4e-5, 3e-5, 2e-5, 1e-5, 5e-6, 2e-6, 1e-6, 1e-7, 1e-8):
            try:
                g, wall, info = bvp_curve(deltas[sub], tau, start, tol)
            except RuntimeError as exc:
                print(f"  tol={tol:.0e}: failed ({exc})")
                continue
            e = float(np.max(np.abs(g / ref.gamma[sub] - 1)))
            print(f"  tol={tol:.0e}: max rel error {e:.2e} on {len(g)} points, {wall:.2f} s, nodes {info['nodes']}")
            if e < TARGET:
                bvp_tol = tol
                break
    if bvp_tol is None:
        print("  no tol met the target")
        return
    g_bvp, wall_bvp, info = bvp_curve(deltas, tau, start, bvp_tol)
    e_bvp = err(g_bvp)
    while e_bvp >= TARGET and bvp_tol > 1e-10:  # the subset may have been lucky
        bvp_tol /= 10
        g_bvp, wall_bvp, info = bvp_curve(deltas, tau, start, bvp_tol)
        e_bvp = err(g_bvp)

    # --- the comparison: each method timed in a fresh process of its own (a long process slows solve_bvp
    # down by up to 50 % over repeated runs here), the best and the median of its runs
    # two rounds, the methods alternating, so a slow spell of the machine does not fall on one method only;
    # solve_bvp with the secant and with atl_ocp's predictor (the quintic through the last six solutions)
    t_atl = {"times": [], "cold": []}
    t_bvp = {1: {"times": []}, 5: {"times": []}}
    for _ in range(2):
        a = worker(["--worker-atl", str(mesh.intervals), str(mesh.degree)], args)
        t_atl["times"] += a["times"]
        t_atl["cold"] += a["cold"]
        t_atl["first"] = min(t_atl.get("first", math.inf), a["first"])
        if "best" not in t_atl or a["best"]["elapsed"] < t_atl["best"]["elapsed"]:
            t_atl["best"] = a["best"]
        for order, tb in t_bvp.items():
            b = worker(["--worker-bvp", repr(bvp_tol), "--bvp-order", str(order)], args)
            tb["times"] += b["times"]
            tb["jacobians"], tb["error"] = b["jacobians"], b["error"]
    t_fd = worker(["--worker-bvp", repr(bvp_tol), "--fd"], args)
    runs = [atl_curve(tau, args.delta_max, points, mesh) for _ in range(3)]  # for the breakdown below
    atl = sorted(runs, key=lambda c: c.elapsed)[1]
    e_atl = err(atl.gamma)
    P = loop_problem(mesh)
    best, med = min(t_atl["times"]), float(np.median(t_atl["times"]))
    print("\n=== whole curve, 1 process; each method in fresh processes (two rounds alternating; best and median) ===")
    print(f"atl_ocp  (Mesh({mesh.intervals}, {mesh.degree}), {P.n} unknowns, Newton corrector; {len(t_atl['times'])} runs): "
          f"best {best:.3f} s, median {med:.3f} s   max rel error {e_atl:.2e}   ({1e3 * best / points:.2f} ms/point, "
          f"cold start included)")
    for order, name in ((1, "secant predictor"), (5, "atl_ocp's predictor, the quintic through the last six solutions")):
        tb = t_bvp[order]
        print(f"solve_bvp (tol={bvp_tol:.0e}, {info['nodes'][0]}-{info['nodes'][1]} nodes, {info['calls']} calls, {name}; "
              f"{len(tb['times'])} runs): best {min(tb['times']):.3f} s, median {np.median(tb['times']):.3f} s   "
              f"max rel error {tb['error']:.2e}, {tb['jacobians']} Jacobians")
    fast = min(t_bvp.values(), key=lambda tb: min(tb["times"]))  # the faster solve_bvp
    b_best, b_med = min(fast["times"]), float(np.median(fast["times"]))
    print(f"ratio solve_bvp (the faster of the two) / atl_ocp: {b_best / best:.1f} (best to best), "
          f"{b_med / med:.1f} (median to median)")
    warm = min(t - c for t, c in zip(t_atl["times"], t_atl["cold"]))
    print(f"atl_ocp without its cold start (both then continue from a solved first loop): "
          f"best {warm:.3f} s, ratio {b_best / warm:.1f}")
    print(f"atl_ocp's first curve in its process, building the CasADi functions of its mesh and of the 1 x 4 cold "
          f"mesh and the latter's IPOPT instance (imports excluded): {t_atl['first']:.3f} s, "
          f"ratio {b_best / t_atl['first']:.1f}")
    print(f"solve_bvp with its default finite-difference Jacobians (same tol, secant; 5 runs): best "
          f"{min(t_fd['times']):.3f} s (max rel error {t_fd['error']:.2e}), ratio to atl_ocp {min(t_fd['times']) / best:.1f}")

    print("\n=== where the time goes ===")
    # the fastest run of the fresh-process workers (a long process such as this one runs slower)
    tm, elapsed = t_atl["best"]["timings"], t_atl["best"]["elapsed"]
    parts = step_breakdown(P, atl, tau)
    n_steps = t_atl["best"]["steps"]
    steps_t = tm["newton_certified_step"]
    print(f"atl_ocp (its fastest run, {elapsed:.3f} s): cold start {tm['cold_start']:.3f}; {n_steps} compiled Newton steps "
          f"{steps_t:.3f} ({1e6 * steps_t / n_steps:.0f} us each); wrapping the certified points as LoopSolution "
          f"{tm['certification']:.3f}; first tangent (SuperLU) "
          f"{tm.get('newton_jacobian', 0) + tm.get('newton_factorisation', 0) + tm.get('newton_solve', 0):.3f}; "
          f"predictor, step control and the rest {elapsed - tm['cold_start'] - steps_t - tm['certification'] - tm['ipopt'] - tm.get('newton_jacobian', 0) - tm.get('newton_factorisation', 0) - tm.get('newton_solve', 0):.3f}")
    print(f"  one compiled step ({parts['step']:.0f} us, timed alone), on the system with the quadrature states "
          f"x, y, s_C, s_I eliminated ({parts['n_reduced']} unknowns instead of {P.n}) = residual and Jacobian "
          f"evaluation {parts['system']:.0f} us + sparse QR factorisation and solves (2 right-hand sides: the step "
          f"and the tangent) {parts['qr']:.0f} us + the full vector, its tangent and its residual "
          f"{parts['expand']:.0f} us + fine-grid ODE check {parts['cert']:.0f} us; the same step on the full "
          f"system: {parts['full']:.0f} us; without the tangent (the continuation's steps once its predictor "
          f"extrapolates six points): {parts['plain']:.0f} us")
    print(f"solve_bvp (its tuned run in this process, {wall_bvp:.3f} s): fun/bc and Jacobian evaluation {info['eval']:.3f}; sparse LU "
          f"{info['lu']:.3f}; the rest (collocation residuals, Jacobian assembly, mesh refinement, Python) "
          f"{wall_bvp - info['eval'] - info['lu']:.3f}")
    ip = ipopt_breakdown(tau, deltas, mesh)
    print(f"IPOPT corrector called directly (secant predictor): {ip['wall']:.3f} s wall, {ip['iters']} iterations over {points - 1} points; "
          f"CasADi's function and derivative evaluations (g, its Jacobian, the Hessian, f) {ip['eval']:.3f} s; "
          f"IPOPT's own timing statistics (ms resolution per call, so parts under a millisecond per call, like its "
          f"function evaluations, round to zero; summed they give {ip['overall']:.3f} s for its algorithm): "
          f"primal-dual linear system (MUMPS: symbolic analysis, factorisation, solves) "
          f"{100 * ip['linear'] / ip['overall']:.0f}%, the rest (its bookkeeping per iteration and per call) "
          f"{100 * (1 - ip['linear'] / ip['overall']):.0f}%")
    corr = steps_t
    print(f"corrector alone: compiled Newton steps {corr:.3f} s vs IPOPT called directly {ip['wall']:.3f} s "
          f"(ratio {ip['wall'] / corr:.1f}); solve_bvp (best) / Newton corrector alone {b_best / corr:.1f}")

    print("\n=== Newton vs IPOPT corrector (same mesh, same points, certification included) ===")
    ipc = atl_curve(tau, args.delta_max, points, mesh, corrector="ipopt")
    print(f"Newton: {atl.elapsed:.3f} s ({int(atl.iterations[1:].sum())} Newton steps after the first loop)   "
          f"IPOPT (same predictor): {ipc.elapsed:.3f} s ({int(ipc.iterations[1:].sum())} IPOPT iterations)   "
          f"ratio {ipc.elapsed / atl.elapsed:.1f}; max |gamma_newton / gamma_ipopt - 1| = "
          f"{np.max(np.abs(atl.gamma / ipc.gamma - 1)):.1e}")

    print("\n=== time per point against mesh size N (degree 5, Newton; cold start excluded) ===")
    print(f"{'N':>4} {'unknowns':>8} {'ms/point':>9} {'ms/point/N':>11}   per point (ms): compiled Newton steps, wrapping")
    for N in (8, 16, 32, 64):
        m = Mesh(N, 5)
        c = atl_curve(tau, args.delta_max, points, m)
        per = (c.elapsed - c.timings["cold_start"]) / (points - 1)
        tmN = c.timings
        print(f"{N:4d} {loop_problem(m).n:8d} {1e3 * per:9.3f} {1e3 * per / N:11.4f}   "
              f"{1e3 * tmN['newton_certified_step'] / (points - 1):.3f}, {1e3 * tmN['certification'] / (points - 1):.3f}")
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
