"""The ribbon's answer: :class:`RibbonSolution`, :class:`RibbonSolveError`, the input checks and the
declaration a solution was computed on (:func:`declaration_of`), shared by the Sadowsky
(:mod:`atl_ocp.solving.ribbon_sadowsky`) and Wunderlich (:mod:`atl_ocp.solving.ribbon_wunderlich`) solvers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.solution import Solution
from atl_ocp.ocp.transcription import Transcription, transcribe
from atl_ocp.physics import ribbon as phys
from atl_ocp.problems import ribbon as decl
from atl_ocp.solving.loop.checks import NamedSolveError
from atl_ocp.solving.loop.solve import Tolerance

__all__ = ["RibbonSolution", "RibbonSolveError", "check_ribbon_inputs", "declaration_of", "MAX_HALF_TWISTS",
           "ROD_BETA", "ROD_C"]

#: Largest number of half-twists accepted.
MAX_HALF_TWISTS = 4
#: The rod that starts the homotopy to the ribbon (c = 2: Sadowsky's ``k^2/2 + t^2`` at small t/k); at
#: ``lam = 1`` beta and c enter nothing, and a solution carries these values.
ROD_BETA, ROD_C = 30.0, 2.0

class RibbonSolveError(NamedSolveError):
    """The ribbon loop was not solved: ``delta``, ``half_twists``, ``width``, the step that failed and its status
    (a :class:`~atl_ocp.solving.loop.checks.NamedSolveError`: exit 1)."""

    def __init__(self, delta: float, half_twists: int, width: float, status: str, residual: float = math.nan) -> None:
        super().__init__("ribbon loop", {"delta": float(delta), "half_twists": half_twists, "width": float(width)},
                         status, residual)


@dataclass(frozen=True)
class RibbonSolution(Solution):
    """An equilibrium of the adhesive loop of a ribbon (zero thickness).

    Attributes
    ----------
    model : str
        ``"sadowsky"`` (``width = 0``) or ``"wunderlich"``.
    width : float
        ``w/L`` (full width over length).
    delta : float
        Overlap (``s1 = delta``, ``s2 = 1 - delta`` at zero thickness; 0: the free ring).
    half_twists : int
        Half-twists ``n``.
    s1, s2 : float
        Free boundaries.
    gamma_paper, gamma_energy : float
        ``G_c L^2/K`` by the paper's criterion (jump of the inner layer's
        energy density at s1, ``W_B - W_A``; Wunderlich: the larger of the jumps at
        the two fronts s1 and s2, which differ on a loop without the flip symmetry) and by the energy release along
        the peeling path (``W_B - 2 W_A``, equal to
        ``e'(delta)(1 - delta) - e``: tested by finite differences). NaN for the ring.
    energy : float
        Total elastic energy of A, B and C in K/L.
    twist, writhe, link : float
        ``(1/2 pi) int t ds`` over the ring A + B, the writhe of its centreline, their sum (``n/2``).
    min_k : float
        ``min |k|`` over the ring (at the mesh and collocation points).
    max_t_over_k : float
        ``max |t/k|``; 1 where the switch ``|t| = |k|`` of the corrected
        Sadowsky functional is reached (Sadowsky only; NaN for Wunderlich, where ``eta = t/k`` is reported).
    switches : tuple of float
        Arc lengths where ``M2`` (the moment conjugate to ``k``) changes sign:
        the switch ``|t| = |k|`` crossed with ``k`` jumping from ``t`` to
        ``-t`` (Sadowsky) or an inflection ``k = 0`` (Wunderlich).
    switch_on_mesh_point : bool
        Whether every switch lies on a mesh point (else the collocation polynomial straddles a
        jump of ``k`` and the order is reduced there).
    stable : bool or None
        Stability at fixed overlap from the discrete ribbon's second variation
        (:mod:`atl_ocp.analysis.ribbon_discrete`); None if not computed.
    smallest_eigenvalue : float
        Its smallest eigenvalue (NaN if not computed, or if the discrete ribbon descended from this
        equilibrium to a lower state: then ``stable`` is False).
    residual, violation : float
        The certificate (the larger of the fine-grid ODE residual and ``max |g|``) and ``max |g|``.
    mesh : Mesh
    tolerance : Tolerance
    status : str
        The path that produced it.
    w : ndarray
        Decision vector.
    max_abs_v : float
        ``max |v|``, ``v = (w/L) eta'`` (Wunderlich; 2 is the edge singularity; 0 for Sadowsky).
    tau : float
        Thickness (always 0: the ribbon is solved at zero thickness).
    stability_note : str
        What the stability label rests on (one line; empty if not computed).
    flat_arc : tuple of float
        ``(sigma1, sigma2)``: the arc of B on the flat region ``|t| > |k|`` of the corrected Sadowsky
        functional (``M2 = 0``, ``t = M3/4``, ``k`` the singular control), past the overlap where the one
        switch's crossing turns tangential; empty without one (:func:`atl_ocp.problems.ribbon.sadowsky_arc_declaration`).
    stable_state : RibbonSolution or None
        Beside an unstable answer: the state the discrete ribbon descends to, re-converged by the
        collocation and labelled (:func:`atl_ocp.solving.ribbon.label_stability`); None otherwise.
    stable_state_note : str
        How it was found, or why it was not (empty if not looked for).
    inflection_in : str
        Where the Wunderlich declaration puts the Moebius loop's inflection: ``"B"`` (the single layer,
        :mod:`atl_ocp.problems.ribbon_wunderlich`) or ``"A"`` (the overlap,
        :mod:`atl_ocp.problems.ribbon_wunderlich_a`).
    """

    model: str
    width: float
    delta: float
    half_twists: int
    s1: float
    s2: float
    gamma_paper: float
    gamma_energy: float
    energy: float
    twist: float
    writhe: float
    link: float
    min_k: float
    max_t_over_k: float
    switches: tuple
    switch_on_mesh_point: bool
    residual: float
    violation: float
    mesh: Mesh
    tolerance: Tolerance
    status: str
    w: np.ndarray = field(repr=False)
    stable: bool | None = None
    smallest_eigenvalue: float = float("nan")
    max_abs_v: float = 0.0
    tau: float = 0.0
    stability_note: str = ""
    flat_arc: tuple = ()
    stable_state: "RibbonSolution | None" = field(default=None, repr=False)
    stable_state_note: str = ""
    inflection_in: str = "B"

    def transcription(self) -> Transcription:
        """The ribbon problem this solution solves (Sadowsky or Wunderlich, ring or loop)."""
        return transcribe(declaration_of(self), self.mesh)

    def parameter_values(self) -> tuple[float, ...]:
        """``(delta, width)`` for the Wunderlich ribbon, ``(delta, beta, c, lam = 1)`` for Sadowsky."""
        if self.model == "wunderlich":
            return (self.delta, self.width)
        return (self.delta, ROD_BETA, ROD_C, 1.0)

    def gamma(self, criterion: str = "paper") -> float:
        """Limiting adhesion strength ``G_c L^2/D`` under ``criterion`` ("paper" or "energy")."""
        if criterion == "paper":
            return self.gamma_paper
        if criterion == "energy":
            return self.gamma_energy
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")

    def summary(self) -> dict:
        """The scalar results as a JSON-ready dict (NaN as None)."""
        d = {"model": "ribbon", "ribbon_model": self.model, "width": self.width, "delta": self.delta,
             "half_twists": self.half_twists, "s1": self.s1, "s2": self.s2, "energy": self.energy,
             "gamma_paper": self.gamma_paper, "gamma_energy": self.gamma_energy, "twist": self.twist,
             "writhe": self.writhe, "link": self.link, "stable": self.stable,
             "smallest_eigenvalue": self.smallest_eigenvalue, "min_k": self.min_k,
             "max_t_over_k": self.max_t_over_k, "max_abs_v": self.max_abs_v, "switches": list(self.switches),
             "switch_on_mesh_point": self.switch_on_mesh_point, "flat_arc": list(self.flat_arc),
             "inflection_in": self.inflection_in,
             "residual": self.residual,
             "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
             "status": self.status}
        return {k: (None if isinstance(v, float) and v != v else v) for k, v in d.items()}


def check_ribbon_inputs(delta: float, half_twists: int, width: float) -> None:
    """Raise ``ValueError`` (one line: what is wrong, what is allowed) on bad input."""
    if not (isinstance(half_twists, (int, np.integer)) and not isinstance(half_twists, bool)
            and 0 <= half_twists <= MAX_HALF_TWISTS):
        raise ValueError(f"half_twists must be an integer in [0, {MAX_HALF_TWISTS}], got {half_twists!r}")
    if not (math.isfinite(delta) and 0.0 <= delta < 0.5):
        raise ValueError(f"delta must be in [0, 1/2), got {delta!r}")
    phys.check_width(width)
    if half_twists == 0 and delta == 0.0:
        raise ValueError("half_twists = 0 needs delta > 0 (the untwisted ring is the circle, not solved here)")


def declaration_of(sol: "RibbonSolution"):
    """The declaration a solution was computed on."""
    if sol.model == "wunderlich":
        from atl_ocp.problems import ribbon_wunderlich as wdecl
        from atl_ocp.problems.ribbon_wunderlich_a import wunderlich_a_declaration

        if sol.inflection_in == "A":
            return wunderlich_a_declaration(sol.half_twists)
        return (wdecl.wunderlich_ring_declaration if sol.delta == 0.0 else wdecl.wunderlich_declaration)(sol.half_twists)
    if sol.flat_arc:
        return decl.sadowsky_arc_declaration(sol.half_twists)
    return (decl.sadowsky_ring_declaration if sol.delta == 0.0 else decl.sadowsky_declaration)(sol.half_twists)
