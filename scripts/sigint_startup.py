"""Ctrl-C during start-up: SIGINT after a delay to a fresh ``atl solve --delta 0.1``, outcomes counted.

Usage: ``python scripts/sigint_startup.py REPS ROOT[,ROOT...] DELAYS_MS`` (e.g. ``30 /old/tree,$PWD
0,5,10,20,30,40,50,60,80,100``). Each ROOT is put on PYTHONPATH in turn (runs alternate, so that the
machine's load is shared alike); the console script is the one of the environment running this script.
Printed per delay and root: tracebacks (in the interpreter's ``site`` start-up / after it), clean exits
130, processes killed silently by the signal (before Python installs its SIGINT handler).
"""
import collections, os, signal, subprocess, sys, time
reps = int(sys.argv[1])
roots = sys.argv[2].split(",")          # PYTHONPATH of each variant
delays = [int(x) for x in sys.argv[3].split(",")]
cmd = [os.path.join(os.path.dirname(sys.executable), "atl"), "solve", "--delta", "0.1"]
res = {(r, d): collections.Counter() for r in roots for d in delays}
for d in delays:
    for _ in range(reps):
        for r in roots:
            p = subprocess.Popen(cmd, env=dict(os.environ, PYTHONPATH=r), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
            time.sleep(d / 1000)
            p.send_signal(signal.SIGINT)
            _, err = p.communicate(timeout=60)
            c = res[(r, d)]
            if "Traceback" in err:
                c["site" if ("init_import_site" in err or "<frozen site>" in err) else "after site"] += 1
            elif p.returncode == 130:
                c["130"] += 1
            elif p.returncode == -signal.SIGINT and not err.strip():
                c["silent"] += 1
            else:
                c["other"] += 1
print(f"{reps} runs per cell; cells: traceback (in site / after site) | 130 clean | killed silently")
print("delay ms  " + "  ".join(f"{r:>40}" for r in roots))
for d in delays:
    row = []
    for r in roots:
        c = res[(r, d)]
        tb = c["site"] + c["after site"]
        row.append(f"tb {tb:2d} ({c['site']:2d}/{c['after site']:2d}) | 130 {c['130']:2d} | silent {c['silent']:2d} | other {c['other']}")
    print(f"{d:8d}  " + "  ".join(f"{x:>40}" for x in row), flush=True)
