"""The one base of the package's solutions: values queried in the problem's own names.

A solution of any problem of the layer (the loop's, the racquet's, the
twisted loop's) is a :class:`Solution`: it knows its transcription and its
parameter values, so ``sol.value("u", s)`` is the state ``u`` at arc length
``s`` (the phases laid end to end in the declaration's order, each over its
own length), ``sol.value("s1")`` an unknown scalar, ``sol.value("delta")`` a
parameter, and ``sol.sample("theta")`` the state on a uniform grid, as
rockit's ``sol.value(expr)`` and ``sol.sample(expr, grid)`` do. The problem's
own class adds its attributes (``LoopSolution.gamma``, ``TwistedSolution.link``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["Solution"]


class Solution:
    """Base of the problems' solution classes.

    A subclass provides :meth:`transcription` (the transcribed problem the
    decision vector ``w`` belongs to) and :meth:`parameter_values`; everything
    else is here. It holds no fields, so frozen dataclasses derive from it.
    """

    __slots__ = ()

    def transcription(self):
        """The :class:`~atl_ocp.ocp.transcription.Transcription` of this solution."""
        raise NotImplementedError

    def parameter_values(self) -> tuple[float, ...]:
        """The parameter values, in the declaration's order."""
        raise NotImplementedError

    def _layout(self):
        tr = self.transcription()
        p = tuple(float(v) for v in self.parameter_values())
        lengths = tr.lengths(self.w, p)
        starts, s0 = {}, 0.0
        for ph in tr.problem.phases:
            starts[ph.name] = s0
            s0 += lengths[ph.name]
        return tr, p, lengths, starts, s0

    def names(self) -> dict[str, tuple[str, ...]]:
        """What can be asked for: each phase's states, the unknown scalars and the parameters."""
        tr = self.transcription()
        out = {ph.name: tuple(ph.states) for ph in tr.problem.phases}
        out["unknowns"] = tuple(tr.problem.unknowns)
        out["parameters"] = tuple(tr.problem.parameters)
        return out

    def length(self) -> float:
        """Total arc length of the phases."""
        return self._layout()[4]

    def value(self, name: str, s: float | Sequence[float] | np.ndarray | None = None):
        """A state at arc length(s) ``s``, or an unknown scalar or a parameter (``s`` omitted).

        Parameters
        ----------
        name : str
            A state of one or more phases (``"u"``), an unknown scalar (``"s1"``) or a parameter (``"delta"``).
        s : float or array_like, optional
            Arc length in ``[0, length()]``: the phase that holds it (the first
            of two at a junction) gives the value.

        Returns
        -------
        float or ndarray

        Raises
        ------
        ValueError
            If ``name`` is not one of :meth:`names`, a state is asked for without ``s``, ``s`` is
            outside ``[0, length()]``, or the phase at ``s`` has no such state.
        """
        tr, p, lengths, starts, total = self._layout()
        if name in tr.problem.unknowns and s is None:
            return float(self.w[tr.scalar[name]])
        if name in tr.problem.parameters and s is None:
            return p[tr.problem.parameters.index(name)]
        phases = [ph for ph in tr.problem.phases if name in ph.states]
        if not phases:
            raise ValueError(f"{tr.problem.name} has no state, unknown or parameter {name!r} (known: {self.names()})")
        if s is None:
            raise ValueError(f"{name!r} is a state: give the arc length s in [0, {total:.6g}]")
        sv = np.atleast_1d(np.asarray(s, dtype=float))
        if not np.all(np.isfinite(sv)) or np.any(sv < -1e-12 * total) or np.any(sv > total * (1 + 1e-12)):
            raise ValueError(f"s must lie in [0, {total:.6g}] (the phases' total length)")
        out = np.full(sv.shape, np.nan)
        done = np.zeros(sv.shape, dtype=bool)
        for ph in tr.problem.phases:
            a, L = starts[ph.name], lengths[ph.name]
            here = ~done & (sv >= a - 1e-15) & (sv <= a + L + 1e-15)
            if not np.any(here):
                continue
            if name not in ph.states:
                raise ValueError(f"phase {ph.name} of {tr.problem.name} (s in [{a:.6g}, {a + L:.6g}]) has no state {name!r}")
            xi = np.clip((sv[here] - a) / L, 0.0, 1.0) if L > 0 else np.zeros(int(np.sum(here)))
            z, _ = tr.phases[ph.name].interpolate(self.w, xi)
            out[here] = z[:, ph.states.index(name)]
            done |= here
        return float(out[0]) if np.ndim(s) == 0 else out

    def sample(self, name: str, points: int = 201) -> tuple[np.ndarray, np.ndarray]:
        """A state on ``points`` equally spaced arc lengths over the phases that have it: ``(s, values)``.

        Raises
        ------
        ValueError
            If ``points`` is not an integer in [2, 100000] or ``name`` is no state.
        """
        if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or not 2 <= points <= 100_000:
            raise ValueError(f"points must be an integer in [2, 100000], got {points!r}")
        tr, p, lengths, starts, total = self._layout()
        phases = [ph for ph in tr.problem.phases if name in ph.states]
        if not phases:
            raise ValueError(f"{tr.problem.name} has no state {name!r} (states: {self.names()})")
        lo = starts[phases[0].name]
        hi = starts[phases[-1].name] + lengths[phases[-1].name]
        s = np.linspace(lo, hi, points)
        return s, self.value(name, s)
