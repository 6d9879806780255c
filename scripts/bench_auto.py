"""atl_ocp's ``atl curve`` against AUTO-07p on the same curve of limiting equilibria, side by side.

Usage::

    OMP_NUM_THREADS=1 python scripts/bench_auto.py [--runs 5] [--ntst 4 6 8] [--ncol 4 6] [--target 1e-7]

Both trace the ``t/L = 0.03`` curve at the 225 overlaps
``linspace(0.002, 0.45, 225)`` and give ``gamma_paper`` there:

- atl_ocp: the whole command ``atl curve --tau 0.03 --delta-min 0.002
  --delta-max 0.45 --points 225`` in a fresh process (imports, builds of the
  CasADi functions, the curve, the CSV and the figure), and its in-process
  trace (:func:`~atl_ocp.solving.loop.continuation.trace_limit_curve` after a
  first one built everything);
- AUTO-07p: the same 17-condition BVP (regions A and B stacked on [0, 1]
  with the parameters s1, s2, H_C; analytic Jacobians, ``JAC=1``) written as
  an AUTO equations file, compiled ahead with gfortran, started from
  atl_ocp's loop at ``delta = 0.002`` and continued in delta with the 225
  overlaps as user output points (``UZR``); the timed command is the
  compiled program fed its constants and start solution (what ``auto``'s
  Python driver pipes into it), in a fresh process with
  ``OMP_NUM_THREADS=1``. AUTO's Python driver and the compilation are not
  timed.

AUTO is run for every (NTST, NCOL) given; each run's error is the largest
relative error in gamma over the 225 points against atl_ocp on Mesh(36, 6).
Wall times are the best and median of ``--runs`` fresh processes, with the
methods alternating. Skips with a message (exit status 0) when AUTO-07p
(Debian package ``auto-07p``) or gfortran is not installed. Not a test: it
asserts nothing.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TAU, DELTA_MIN, DELTA_MAX, POINTS = 0.03, 0.002, 0.45, 225
AUTO_DIRS = (os.environ.get("AUTO_DIR", ""), "/usr/lib/auto-07p", "/usr/local/lib/auto-07p")

EQUATIONS = r"""
! The adhesive tape loop (Suryanarayanan, Croll & Singh, arXiv:2512.15203): regions A (8 states)
! and B (6 states) stacked on t in [0, 1]. PAR(1) delta, PAR(2) tau, PAR(3) s1, PAR(4) s2,
! PAR(5) H_C, PAR(6) gamma_paper (output only).
SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
  DOUBLE PRECISION TAU, LA, LB, W, DM, DDM, FA(8), FB(6)
  INTEGER I
  TAU = PAR(2)
  LA = PAR(3)
  LB = PAR(4) - PAR(3)
  W = 1.0D0 + TAU*U(6)
  DM = 1.0D0 + W**(-3)
  FA(1) = SIN(U(3))
  FA(2) = COS(U(3))
  FA(3) = U(6)
  FA(4) = -U(6)*U(5)
  FA(5) = U(6)*U(4)
  FA(6) = -U(4)/DM
  FA(7) = 1.0D0 + TAU*U(6)
  FA(8) = 1.0D0 + 0.5D0*TAU*U(6)
  FB(1) = SIN(U(11))
  FB(2) = COS(U(11))
  FB(3) = U(14)
  FB(4) = -U(14)*U(13)
  FB(5) = U(14)*U(12)
  FB(6) = -U(12)
  DO I = 1, 8
    F(I) = LA*FA(I)
  END DO
  DO I = 1, 6
    F(8+I) = LB*FB(I)
  END DO
  IF (IJAC == 0) RETURN
  DFDU(1:NDIM,1:NDIM) = 0.0D0
  DDM = -3.0D0*TAU*W**(-4)
  DFDU(1,3) = LA*COS(U(3))
  DFDU(2,3) = -LA*SIN(U(3))
  DFDU(3,6) = LA
  DFDU(4,6) = -LA*U(5)
  DFDU(4,5) = -LA*U(6)
  DFDU(5,6) = LA*U(4)
  DFDU(5,4) = LA*U(6)
  DFDU(6,4) = -LA/DM
  DFDU(6,6) = LA*U(4)*DDM/DM**2
  DFDU(7,6) = LA*TAU
  DFDU(8,6) = 0.5D0*LA*TAU
  DFDU(9,11) = LB*COS(U(11))
  DFDU(10,11) = -LB*SIN(U(11))
  DFDU(11,14) = LB
  DFDU(12,14) = -LB*U(13)
  DFDU(12,13) = -LB*U(14)
  DFDU(13,14) = LB*U(12)
  DFDU(13,12) = LB*U(14)
  DFDU(14,12) = -LB
  IF (IJAC == 1) RETURN
  DFDP(1:NDIM,1:6) = 0.0D0
  DO I = 1, 8
    DFDP(I,3) = FA(I)
  END DO
  DFDP(6,2) = LA*U(4)*(3.0D0*U(6)*W**(-4))/DM**2
  DFDP(7,2) = LA*U(6)
  DFDP(8,2) = 0.5D0*LA*U(6)
  DO I = 1, 6
    DFDP(8+I,3) = -FB(I)
    DFDP(8+I,4) = FB(I)
  END DO
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM,U,PAR,T)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T
END SUBROUTINE STPNT

SUBROUTINE BCND(NDIM,PAR,ICP,NBC,U0,U1,FB,IJAC,DBC)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), NBC, IJAC
  DOUBLE PRECISION, INTENT(IN) :: PAR(*), U0(NDIM), U1(NDIM)
  DOUBLE PRECISION, INTENT(OUT) :: FB(NBC)
  DOUBLE PRECISION, INTENT(INOUT) :: DBC(NBC,*)
  DOUBLE PRECISION, PARAMETER :: PI = 3.14159265358979323846D0
  DOUBLE PRECISION TAU, HC, UA, V, DV
  INTEGER K
  TAU = PAR(2)
  HC = PAR(5)
  UA = U1(6)
  V = UA/(1.0D0 + TAU*UA)
  FB(1) = U0(1)
  FB(2) = U0(2)
  FB(3) = U0(3)
  DO K = 1, 5
    FB(3+K) = U1(K) - U0(8+K)
  END DO
  FB(9) = UA + V - 0.5D0*TAU*V*V + HC*TAU - U0(14)
  FB(10) = U1(9) + TAU
  FB(11) = U1(10)
  FB(12) = U1(11) - 2.0D0*PI
  FB(13) = U0(7) - PAR(4)
  FB(14) = U1(7) - 1.0D0
  FB(15) = U0(8)
  FB(16) = U1(8) - PAR(1)
  FB(17) = HC - U1(13) - 0.5D0*U1(14)**2
  IF (IJAC == 0) RETURN
  DBC(1:NBC,1:2*NDIM+6) = 0.0D0
  DBC(1,1) = 1.0D0
  DBC(2,2) = 1.0D0
  DBC(3,3) = 1.0D0
  DO K = 1, 5
    DBC(3+K,NDIM+K) = 1.0D0
    DBC(3+K,8+K) = -1.0D0
  END DO
  DBC(9,NDIM+6) = 1.0D0 + (1.0D0 + TAU*UA)**(-3)
  DBC(9,14) = -1.0D0
  DV = -UA*UA/(1.0D0 + TAU*UA)**2
  DBC(9,2*NDIM+2) = DV - 0.5D0*V*V - TAU*V*DV + HC
  DBC(9,2*NDIM+5) = TAU
  DBC(10,NDIM+9) = 1.0D0
  DBC(10,2*NDIM+2) = 1.0D0
  DBC(11,NDIM+10) = 1.0D0
  DBC(12,NDIM+11) = 1.0D0
  DBC(13,7) = 1.0D0
  DBC(13,2*NDIM+4) = -1.0D0
  DBC(14,NDIM+7) = 1.0D0
  DBC(15,8) = 1.0D0
  DBC(16,NDIM+8) = 1.0D0
  DBC(16,2*NDIM+1) = -1.0D0
  DBC(17,2*NDIM+5) = 1.0D0
  DBC(17,NDIM+13) = -1.0D0
  DBC(17,NDIM+14) = -U1(14)
END SUBROUTINE BCND

SUBROUTINE ICND(NDIM,PAR,ICP,NINT,U,UOLD,UDOT,UPOLD,FI,IJAC,DINT)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), NINT, IJAC
  DOUBLE PRECISION, INTENT(IN) :: PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), UOLD(NDIM), UDOT(NDIM), UPOLD(NDIM)
  DOUBLE PRECISION, INTENT(OUT) :: FI(NINT)
  DOUBLE PRECISION, INTENT(INOUT) :: DINT(NINT,*)
END SUBROUTINE ICND

SUBROUTINE FOPT(NDIM,U,ICP,PAR,IJAC,FS,DFDU,DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: FS
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM), DFDP(*)
END SUBROUTINE FOPT

SUBROUTINE PVLS(NDIM,U,PAR)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: PAR(*)
  DOUBLE PRECISION, EXTERNAL :: GETP
  ! gamma_paper = (u_B(s1)^2 - u_A(s1)^2)/2: u_B at the start of B, u_A at the end of A
  PAR(6) = 0.5D0*(GETP('BV0',14,U)**2 - GETP('BV1',6,U)**2)
END SUBROUTINE PVLS
"""


def find_auto() -> tuple[Path | None, str]:
    """AUTO-07p's directory, or None and why not."""
    if shutil.which("gfortran") is None:
        return None, "gfortran is not installed (Debian: apt-get install gfortran)"
    for d in AUTO_DIRS:
        if d and (Path(d) / "lib" / "bvp.o").exists() and (Path(d) / "python" / "auto").is_dir():
            return Path(d), ""
    return None, "AUTO-07p is not installed (Debian: apt-get install auto-07p)"


def deltas() -> list[float]:
    import numpy as np

    return [float(f"{d:.4g}") for d in np.linspace(DELTA_MIN, DELTA_MAX, POINTS)]  # 0.002 k, exactly


def start_data(path: Path) -> dict:
    """Write atl_ocp's loop at delta_min, sampled on [0, 1], as AUTO's start data; return its parameters."""
    import numpy as np

    from atl_ocp import Mesh, solve_loop
    from atl_ocp.problems.loop import loop_problem

    mesh = Mesh(36, 6)
    sol = solve_loop(DELTA_MIN, TAU, mesh=mesh)
    P = loop_problem(mesh)
    x = np.linspace(0.0, 1.0, 201)
    zA, _ = P.A.interpolate(sol.w, x)
    zB, _ = P.B.interpolate(sol.w, x)
    np.savetxt(path, np.column_stack([x, zA, zB]), fmt="%.17e")
    return {"s1": sol.s1, "s2": sol.s2, "H_C": sol.H_C}


def constants(ntst: int, ncol: int, par: dict, dsmax: float = 10.0) -> str:
    uzr = ", ".join(f"{d:.4g}" for d in deltas())  # short: AUTO reads a line of limited length
    return f"""e = 'atl'
dat = 'atl'
NDIM = 14, IPS = 4, IRS = 0, ILP = 0
ICP = [1, 3, 4, 5, 6]
NTST = {ntst}, NCOL = {ncol}, IAD = 3, ISP = 0, ISW = 1, IPLT = 0, NBC = 17, NINT = 0
NMX = 5000, NPR = 100000, MXBF = 0, IID = 0, ITMX = 8, ITNW = 7, NWTN = 3, JAC = 1
EPSL = 1e-10, EPSU = 1e-10, EPSS = 1e-8
DS = 0.01, DSMIN = 1e-5, DSMAX = {dsmax}, IADS = 1
PAR = {{1: {DELTA_MIN!r}, 2: {TAU!r}, 3: {par['s1']!r}, 4: {par['s2']!r}, 5: {par['H_C']!r}}}
UZR = {{1: [{uzr}]}}
UZSTOP = {{1: {DELTA_MAX + 5e-4!r}}}
"""


def prepare_auto(auto_dir: Path, work: Path, ntst: int, ncol: int, par: dict) -> Path:
    """Compile the equations, run AUTO once through its driver, keep what it piped into the program."""
    run_dir = work / f"auto_{ntst}_{ncol}"
    run_dir.mkdir()
    (run_dir / "atl.f90").write_text(EQUATIONS)
    shutil.copy(work / "atl.dat", run_dir / "atl.dat")
    (run_dir / "c.atl").write_text(constants(ntst, ncol, par))
    tee = run_dir / "capture.sh"
    tee.write_text('#!/bin/sh\ntee "$ATL_AUTO_STDIN" | "$@"\n')
    tee.chmod(0o755)
    driver = (f"import sys; sys.path.insert(0, {str(auto_dir / 'python')!r}); import auto; "
              "auto.run(e='atl', c='atl')")
    env = dict(os.environ, AUTO_DIR=str(auto_dir), OMP_NUM_THREADS="1", ATL_AUTO_STDIN=str(run_dir / "stdin.txt"),
               AUTO_COMMAND_PREFIX=f"{shlex.quote(str(tee))}")
    r = subprocess.run([sys.executable, "-c", driver], cwd=run_dir, env=env, capture_output=True, text=True)
    if r.returncode != 0 or not (run_dir / "atl.exe").exists() or not (run_dir / "stdin.txt").exists():
        raise RuntimeError(f"AUTO setup failed for NTST={ntst}, NCOL={ncol}:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    return run_dir


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_auto(run_dir: Path) -> tuple[float, float]:
    """Wall and CPU time of one fresh run of the compiled AUTO program on its captured input."""
    for name in ("fort.7", "fort.8", "fort.9"):
        (run_dir / name).unlink(missing_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    with open(run_dir / "stdin.txt", "rb") as fh:
        c0, t0 = _child_cpu(), time.perf_counter()
        subprocess.run([str(run_dir / "atl.exe")], stdin=fh, cwd=run_dir, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        return time.perf_counter() - t0, _child_cpu() - c0


def auto_gammas(run_dir: Path) -> dict[float, float]:
    """PAR(6) = gamma at the start (TY = 9, delta_min) and at each user output point (TY = -4) of fort.7."""
    import re

    out: dict[float, float] = {}
    cols: list[str] = []
    for line in (run_dir / "fort.7").read_text().splitlines():
        if "PT" in line and "TY" in line and "PAR(6)" in line:
            cols = re.split(r"\s{2,}", line.strip())[1:]  # after the branch column "0"
            continue
        f = line.split()
        if cols and len(f) == len(cols) + 1 and f[0] != "0" and f[1 + cols.index("TY")] in ("-4", "9"):
            out[float(f[1 + cols.index("PAR(1)")])] = float(f[1 + cols.index("PAR(6)")])
    return out


def time_atl_command(work: Path) -> tuple[float, float, list[float]]:
    """Wall and CPU time of a fresh ``atl curve ...`` and its gammas (from its CSV)."""
    out = work / "atl"
    out.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    cmd = [sys.executable, "-m", "atl_ocp.cli", "curve", "--tau", str(TAU), "--delta-min", str(DELTA_MIN),
           "--delta-max", str(DELTA_MAX), "--points", str(POINTS), "--no-progress"]
    c0, t0 = _child_cpu(), time.perf_counter()
    subprocess.run(cmd, cwd=out, env=env, stdout=subprocess.DEVNULL, check=True)
    wall, cpu = time.perf_counter() - t0, _child_cpu() - c0
    with open(out / "curves.csv") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    head = rows[0]
    i = head.index("gamma")
    return wall, cpu, [float(r[i]) for r in rows[1:]]


def max_rel(values, reference) -> float:
    return max(abs(v / r - 1.0) for v, r in zip(values, reference))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed fresh processes per method (default 5)")
    parser.add_argument("--ntst", type=int, nargs="+", default=[4, 6, 8], help="AUTO mesh intervals (default 4 6 8)")
    parser.add_argument("--ncol", type=int, nargs="+", default=[4, 6], help="AUTO collocation points (default 4 6)")
    parser.add_argument("--target", type=float, default=1e-7, help="accuracy target (default 1e-7)")
    opts = parser.parse_args()
    auto_dir, why = find_auto()
    if auto_dir is None:
        print(f"bench_auto: skipped: {why}")
        return
    if os.environ.get("OMP_NUM_THREADS") != "1":
        print("note: AUTO runs with OMP_NUM_THREADS=1 (set here for its processes)")
    from atl_ocp import Mesh, trace_limit_curve

    print(f"{os.cpu_count()} cores; load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"curve: t/L = {TAU}, {POINTS} points, delta in [{DELTA_MIN}, {DELTA_MAX}]")
    ref = trace_limit_curve(TAU, delta_min=DELTA_MIN, delta_max=DELTA_MAX, points=POINTS, mesh=Mesh(36, 6))
    print("reference: atl_ocp on Mesh(36, 6)")
    trace_limit_curve(TAU, delta_min=DELTA_MIN, delta_max=DELTA_MAX, points=POINTS)  # builds the default mesh
    t_in = []
    for _ in range(opts.runs):
        t0 = time.perf_counter()
        c = trace_limit_curve(TAU, delta_min=DELTA_MIN, delta_max=DELTA_MAX, points=POINTS)
        t_in.append(time.perf_counter() - t0)
    err_in = max_rel(c.gamma, ref.gamma)

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        par = start_data(work / "atl.dat")
        runs = {}
        for ntst in opts.ntst:
            for ncol in opts.ncol:
                try:
                    run_dir = prepare_auto(auto_dir, work, ntst, ncol, par)
                    time_auto(run_dir)
                    g = auto_gammas(run_dir)
                    got = [g.get(min(g, key=lambda k: abs(k - d)), math.nan) if g else math.nan for d in deltas()]
                    ok = len(g) >= POINTS and all(abs(min(g, key=lambda k: abs(k - d)) - d) < 1e-8 for d in deltas())
                    err = max_rel(got, ref.gamma) if ok else math.nan
                    runs[(ntst, ncol)] = (run_dir, err, len(g))
                    print(f"AUTO NTST={ntst:>3} NCOL={ncol}: {len(g)} output points, max rel error {err:.2e}")
                except (RuntimeError, subprocess.CalledProcessError) as exc:
                    print(f"AUTO NTST={ntst:>3} NCOL={ncol}: failed ({str(exc).splitlines()[0]})")
        wall_atl, cpu_atl = [], []
        wall_auto, cpu_auto = {k: [] for k in runs}, {k: [] for k in runs}
        err_cmd = math.nan
        for _ in range(opts.runs):  # alternate the methods
            w, c, g = time_atl_command(work)
            wall_atl.append(w)
            cpu_atl.append(c)
            err_cmd = max_rel(g, ref.gamma)
            for k, (run_dir, _, _) in runs.items():
                w, c = time_auto(run_dir)
                wall_auto[k].append(w)
                cpu_auto[k].append(c)

    def fmt(ts: list[float], cs: list[float] | None = None) -> str:
        text = f"wall best {min(ts):.3f} s, median {statistics.median(ts):.3f} s"
        return text + (f"; CPU best {min(cs):.3f} s, median {statistics.median(cs):.3f} s" if cs else "")

    print()
    print(f"=== {POINTS}-point curve, fresh processes, {opts.runs} runs each, alternating ===")
    print(f"atl curve (whole command: imports, CasADi builds, curve, CSV, figure): {fmt(wall_atl, cpu_atl)}; "
          f"max rel error {err_cmd:.2e}")
    print(f"atl_ocp in-process trace (functions built): {fmt(t_in)}; max rel error {err_in:.2e}")
    for (ntst, ncol), ts in wall_auto.items():
        err = runs[(ntst, ncol)][1]
        print(f"AUTO-07p NTST={ntst:>3} NCOL={ncol} (compiled program, OMP_NUM_THREADS=1): "
              f"{fmt(ts, cpu_auto[(ntst, ncol)])}; max rel error {err:.2e}")
    for label, bound in (("as accurate as atl curve", err_cmd), (f"within {opts.target:g}", opts.target)):
        good = [k for k in wall_auto if runs[k][1] <= bound]
        if not good:
            print(f"no AUTO run here was {label} ({bound:.1e})")
            continue
        k = min(good, key=lambda k: min(cpu_auto[k]))
        print(f"fastest AUTO run {label}: NTST={k[0]} NCOL={k[1]}: AUTO / atl curve, best to best: "
              f"wall {min(wall_auto[k]) / min(wall_atl):.2f}, CPU {min(cpu_auto[k]) / min(cpu_atl):.2f}; "
              f"AUTO / in-process trace (wall) {min(wall_auto[k]) / min(t_in):.1f}")
    # AUTO's most accurate setting (the cheapest of those that reach it): the comparison at the accuracy
    # closest to atl curve's when no AUTO run reaches that
    best_err = min(runs[k][1] for k in wall_auto)
    k = min((k for k in wall_auto if runs[k][1] <= best_err * (1 + 1e-6)), key=lambda k: min(cpu_auto[k]))
    print(f"AUTO's most accurate run ({best_err:.2e}, {best_err / err_cmd:.0f} times atl curve's error): "
          f"NTST={k[0]} NCOL={k[1]}: AUTO / atl curve, best to best: wall {min(wall_auto[k]) / min(wall_atl):.2f}, "
          f"CPU {min(cpu_auto[k]) / min(cpu_atl):.2f}; median to median: wall "
          f"{statistics.median(wall_auto[k]) / statistics.median(wall_atl):.2f}")
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
