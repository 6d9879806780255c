"""Record the steps of the reference curves: every corrector call, its parameter values and outcome.

Run on the code before a refactor of the continuation; ``tests/test_reference.py``
requires the same sequence after it (the same parameter values tried, the same
corrector accepting each point).

    python scripts/record_steps.py tests/data/reference_steps.json
"""

from __future__ import annotations

import json
import sys

from atl_ocp import trace_limit_curve

CURVES = [(0.0, 0.002, 0.45, 20), (0.03, 0.002, 0.45, 20), (0.05, 0.002, None, 12), (0.1, 0.002, None, 12)]


def record(events: list):
    """Install recorders of the correctors' calls (Newton by compiled steps, IPOPT, the arclength corrector).

    The recording in tests/data was made on 63b5420, whose arclength corrector was a method of
    ``atl_ocp.ocp.continuation.Arclength`` (this script's version of that commit wraps it); the engine's is
    :func:`atl_ocp.ocp.arclength.correct`, wrapped here.

    Returns a function that removes them.
    """
    from atl_ocp.ocp import newton as nw
    from atl_ocp.ocp.transcription import Transcription

    saved = []

    def wrap(owner, name, make):
        orig = getattr(owner, name)
        saved.append((owner, name, orig))
        setattr(owner, name, make(orig))

    def certified(orig):
        def f(self, w0, *p, **kw):
            r = orig(self, w0, *p, **kw)
            events.append(["newton", [float(x) for x in p], bool(r.converged), int(r.iterations)])
            return r
        return f

    def ipopt(orig):
        def f(self, options=None):
            solver = orig(self, options)

            def call(**args):
                res = solver(**args)
                events.append(["ipopt", [float(x) for x in args.get("p", [])],
                               bool(solver.stats().get("success", False)), int(solver.stats().get("iter_count", 0))])
                return res
            call.stats = solver.stats
            return call
        return f

    wrap(nw.NewtonCorrector, "solve_certified", certified)
    wrap(Transcription, "solver", ipopt)
    from atl_ocp.ocp import arclength as arc

    def correct_fn(orig):
        def f(system, X0, t, h, *a, **kw):
            out = orig(system, X0, t, h, *a, **kw)
            X = out[0]
            events.append(["arclength", [float(h)], X is not None, int(out[1]),
                           None if X is None else float(X[system.follow])])
            return out
        return f

    wrap(arc, "correct", correct_fn)

    def undo():
        for owner, name, orig in reversed(saved):
            setattr(owner, name, orig)
    return undo


def main(out: str) -> None:
    rec = []
    for tau, dmin, dmax, n in CURVES:
        for crit in ("paper", "energy"):
            events: list = []
            undo = record(events)
            try:
                c = trace_limit_curve(tau, delta_min=dmin, delta_max=dmax, points=n, criterion=crit)
            finally:
                undo()
            rec.append({"tau": tau, "delta_min": dmin, "delta_max": dmax, "points": n, "criterion": crit,
                        "corrector": list(c.corrector), "events": events})
    with open(out, "w") as fh:
        json.dump(rec, fh)


if __name__ == "__main__":
    main(sys.argv[1])
