"""The loops one fit solves, each warm-starting the next, within a budget of solves and of time."""

from __future__ import annotations

from typing import TYPE_CHECKING

from atl_ocp.solving.loop.solve import SolveError, solve_loop

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.solving.loop.solve import LoopSolution, Tolerance
    from atl_ocp.ocp.collocation import Mesh

__all__ = ["MAX_SOLVES", "SolveBudget"]

#: Most loops one fit may solve (a photograph the model cannot explain sent the restarts through 6044
#: solves, 123-186 s); at about 30 ms a warm solve, this bounds a fit to about 20 s on this machine.
MAX_SOLVES = 600


class SolveBudget(RuntimeError):
    """A fit used up its budget of loop solves (:data:`MAX_SOLVES`) or of time (``timed_out``)."""

    def __init__(self, message: str, timed_out: bool = False):
        super().__init__(message)
        self.timed_out = timed_out


class _Loops:
    """Loops solved so far, each warm-starting the next from the nearest one (at most ``max_solves``, and
    none after ``time_limit`` seconds from its creation)."""

    def __init__(self, mesh: Mesh | None, tolerance: Tolerance | None, seed: LoopSolution | None = None,
                 max_solves: int = MAX_SOLVES, time_limit: float | None = None, started: float | None = None):
        import time

        self.mesh, self.tolerance = mesh, tolerance
        self.cache: dict[tuple[float, float], LoopSolution] = {}
        self.solves = 0
        self.max_solves = int(max_solves)
        self.started, self.time_limit = time.monotonic() if started is None else float(started), time_limit
        if seed is not None:
            self.cache[(seed.delta, seed.tau)] = seed

    def __call__(self, delta: float, tau: float) -> LoopSolution:
        key = (float(delta), float(tau))
        if key in self.cache:
            return self.cache[key]
        guess = None
        if self.cache:
            guess = min(self.cache.values(), key=lambda s: abs(s.delta - delta) + abs(s.tau - tau))
        if self.solves >= self.max_solves:
            raise SolveBudget(f"stopped after {self.solves} loop solves without a fit (at most {self.max_solves})")
        if self.time_limit is not None:
            import time

            spent = time.monotonic() - self.started
            if spent > self.time_limit:
                raise SolveBudget(f"stopped after {spent:.1f} s and {self.solves} loop solves without a fit (time "
                                  f"limit {self.time_limit:g} s)", timed_out=True)
        self.solves += 1
        try:
            sol = solve_loop(delta, tau, guess=guess, mesh=self.mesh, tolerance=self.tolerance)
        except SolveError:
            if guess is None:
                raise
            sol = solve_loop(delta, tau, mesh=self.mesh, tolerance=self.tolerance)  # cold, from the circle
        if len(self.cache) > 64:
            self.cache.pop(next(iter(self.cache)))
        self.cache[key] = sol
        return sol
