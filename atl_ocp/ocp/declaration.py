"""Declaring a free-boundary problem: phases, unknown scalars, parameters and named conditions.

A problem of this layer is a multi-point boundary value problem of ODEs
written, as in rockit or dymos, as phases joined by plain equality
conditions. Each phase is an ODE ``dz/ds = f(z, q, p)`` on its own arc-length
interval, mapped to ``xi in [0, 1]`` with ``s = s_start + length(q, p) xi``;
``q`` are the problem's unknown scalars (free boundaries, Hamiltonians,
forces) and ``p`` its parameters. The conditions are residuals of the
phases' end states, ``q`` and ``p``. Nothing here knows a mesh: the
:class:`~atl_ocp.ocp.transcription.Transcription` of a mesh builds the NLP,
IPOPT, the reduced Newton system, the compiled certified steps and the
fine-grid certificate from the declaration alone, and
:func:`atl_ocp.ocp.engine.follow` continues any problem in any one parameter.

Example: the clamped-free elastica under a follower-free tip load (a toy
problem with a closed form; see ``tests/test_layer.py``)::

    import casadi as ca
    from atl_ocp.ocp import FreeBoundaryProblem, Phase

    def rhs(z, q, p):  # x, y, theta, m with r' = (cos th, sin th), th' = m, m' = P sin th
        x, y, th, m = z
        return [ca.cos(th), ca.sin(th), m, p.P * ca.sin(th)]

    def conditions(ends, q, p):
        a0, a1 = ends.rod.start, ends.rod.end
        return [("x(0) = 0", a0.x), ("y(0) = 0", a0.y), ("theta(0) = 0", a0.theta), ("m(1) = 0", a1.m)]

    ELASTICA = FreeBoundaryProblem(
        name="cantilever",
        phases=(Phase("rod", ("x", "y", "theta", "m"), rhs, lambda q, p: 1.0),),
        unknowns=(),
        parameters=("P",),
        conditions=conditions,
    )

The layer never names a particular problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Sequence

__all__ = ["Phase", "FreeBoundaryProblem", "Named", "Ends"]


class Named(Sequence):
    """Values with names: ``v.x`` and ``v[0]`` are the same entry.

    Parameters
    ----------
    names : sequence of str
        The names, in order.
    values : sequence
        One value (a number or a CasADi expression) per name.
    """

    __slots__ = ("_names", "_values", "_index")

    def __init__(self, names: Sequence[str], values: Sequence[Any]) -> None:
        if len(names) != len(values):
            raise ValueError(f"{len(names)} names for {len(values)} values")
        object.__setattr__(self, "_names", tuple(names))
        object.__setattr__(self, "_values", list(values))
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(names)})

    def __getattr__(self, name: str) -> Any:
        try:
            return self._values[self._index[name]]
        except KeyError:
            raise AttributeError(f"no entry {name!r} (entries: {', '.join(self._names)})") from None

    def __getitem__(self, i):  # type: ignore[override]
        return self._values[i]

    def __len__(self) -> int:
        return len(self._values)

    def __iter__(self) -> Iterator[Any]:
        return iter(self._values)

    @property
    def names(self) -> tuple[str, ...]:
        """The names, in order."""
        return self._names

    def __repr__(self) -> str:
        return f"Named({', '.join(self._names)})"


@dataclass(frozen=True)
class _PhaseEnds:
    start: Named
    end: Named


class Ends:
    """End states of every phase: ``ends.A.start.x``, ``ends.B.end.u`` (also ``ends["A"]``)."""

    def __init__(self, phases: dict[str, tuple[Named, Named]]) -> None:
        self._phases = {k: _PhaseEnds(*v) for k, v in phases.items()}

    def __getattr__(self, name: str) -> _PhaseEnds:
        try:
            return self.__dict__["_phases"][name]
        except KeyError:
            raise AttributeError(f"no phase {name!r}") from None

    def __getitem__(self, name: str) -> _PhaseEnds:
        return self._phases[name]


@dataclass(frozen=True, eq=False)
class Phase:
    """One phase: an ODE on a normalised interval whose length is an expression of the unknowns.

    Parameters
    ----------
    name : str
        Name used in messages, index maps and :class:`Ends`.
    states : tuple of str
        State names, in the order of the right-hand side.
    rhs : callable
        ``rhs(z, q, p) -> list`` of ``dz/ds``: ``z`` a sequence of the state
        expressions (also by name), ``q`` the unknown scalars and ``p`` the
        parameters (:class:`Named`). It must work on CasADi SX and MX.
    length : callable
        ``length(q, p) -> expression``: the phase's arc length (``ds = length dxi``).
    """

    name: str
    states: tuple[str, ...]
    rhs: Callable[[Named, Named, Named], Sequence[Any]]
    length: Callable[[Named, Named], Any]

    def __post_init__(self) -> None:
        if not self.states:
            raise ValueError(f"phase {self.name!r} has no states")
        if len(set(self.states)) != len(self.states):
            raise ValueError(f"phase {self.name!r}: state names repeat: {self.states}")

    def f(self, z: Sequence[Any], q: Named, p: Named) -> list:
        """The right-hand side with ``z`` given as a plain sequence (named here)."""
        return list(self.rhs(Named(self.states, [z[i] for i in range(len(self.states))]), q, p))


@dataclass(frozen=True, eq=False)
class FreeBoundaryProblem:
    """A declared free-boundary problem (see the module docstring).

    Parameters
    ----------
    name : str
        Name used in messages and solver names.
    phases : tuple of Phase
        The phases, in the order of the decision vector.
    unknowns : tuple of str
        Unknown scalars (free boundaries, Hamiltonians, forces), after the
        phases' blocks in the decision vector.
    parameters : tuple of str
        Parameters (symbols of the NLP: changing one never rebuilds it).
    conditions : callable
        ``conditions(ends, q, p) -> list of (name, residual)``: the boundary,
        junction and integral conditions. With the collocation conditions
        they must make a square system (as many as the unknowns).
    guess : callable, optional
        ``guess(transcription, p) -> ndarray``: a starting decision vector for
        the parameter values ``p`` (a sequence in the order of ``parameters``).
    admissible : callable, optional
        ``admissible(transcription, w, p) -> str``: empty if the solution
        ``w`` is acceptable, else why not (continuation steps are refused on
        it). The layer always checks the certificate itself.
    scales : dict of str to float, optional
        Nominal sizes of unknowns (state or scalar names) for norms in
        continuation (default: the size of each entry at the start).
    cache_key : str, optional
        Name of this declaration in the on-disk cache of compiled functions
        (:mod:`atl_ocp.ocp.cache`); None (the default) builds them in every
        process. Two declarations that differ in anything must not share one.
    sources : tuple of str, optional
        Dotted names of the modules whose code defines the declaration (its
        right-hand sides, conditions, the physics they call); their contents
        are part of the cache key, so a change to them rebuilds the functions.
    """

    name: str
    phases: tuple[Phase, ...]
    unknowns: tuple[str, ...]
    parameters: tuple[str, ...]
    conditions: Callable[[Ends, Named, Named], list]
    guess: Callable | None = None
    admissible: Callable | None = None
    scales: dict = field(default_factory=dict)
    cache_key: str | None = None
    sources: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        names = [ph.name for ph in self.phases]
        if not names:
            raise ValueError(f"problem {self.name!r} has no phases")
        if len(set(names)) != len(names):
            raise ValueError(f"problem {self.name!r}: phase names repeat: {names}")
        if len(set(self.parameters)) != len(self.parameters) or not self.parameters:
            raise ValueError(f"problem {self.name!r}: parameters must be distinct and at least one")

    def parameter_index(self, name: str | int) -> int:
        """Position of parameter ``name`` (or ``name`` itself if an integer in range).

        Raises
        ------
        ValueError
            If there is no such parameter.
        """
        if isinstance(name, int) and not isinstance(name, bool):
            if 0 <= name < len(self.parameters):
                return name
        elif name in self.parameters:
            return self.parameters.index(name)
        raise ValueError(f"problem {self.name!r} has no parameter {name!r} (parameters: {', '.join(self.parameters)})")
