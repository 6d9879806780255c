"""Where the ribbon's families end: pseudo-arclength continuation through the layer's engine.

:func:`family_end` follows a ribbon solution (Sadowsky or Wunderlich, ring or loop) in one
parameter, ``"delta"`` or ``"width"``, with :func:`atl_ocp.ocp.follow` ``(method="arclength")``,
which passes or stops at a fold and refines it (the tangent's parameter component vanishing).
It reports why the family ended: a fold (its parameter value, refined), the bound asked for,
or the loss of the corrector (the certificate cannot be met at the smallest step: the family
as declared ends there, whatever comes next), with the largest ``|v|`` and ``|t/k|`` and the
energy along the way, so that an approach to the edge singularity ``|v| -> 2`` or to the
switch ``|t| = |k|`` can be read off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from atl_ocp.ocp.engine import ContinuationOptions, FollowError, follow
from atl_ocp.ocp.solve import ProblemSolveError, solved
from atl_ocp.ocp.transcription import transcribe
from atl_ocp.solving import ribbon_sadowsky as sad
from atl_ocp.solving import ribbon_wunderlich as wun

__all__ = ["FamilyEnd", "family_end", "switch_slope"]


@dataclass(frozen=True)
class FamilyEnd:
    """A ribbon family followed by pseudo-arclength in one parameter.

    Attributes
    ----------
    parameter : str
        ``"delta"`` or ``"width"``.
    values : tuple of float
        The parameter at every accepted point (the start first).
    energy, max_abs_v, max_t_over_k, residual : tuple of float
        At every accepted point (``max_abs_v`` 0 for Sadowsky; ``max_t_over_k`` is ``max |eta|`` for Wunderlich).
    switch_slope : tuple of float
        Sadowsky: the smallest ``|dM2/ds|`` at a switch (where ``M2`` changes sign) at every point; a crossing
        of the switch line ``M2 = 0`` that becomes tangential (slope -> 0) is where a stretch on the flat
        region ``|t| > |k|`` is born. NaN for Wunderlich or where there is no switch.
    end : str
        Why the branch ended (the engine's words).
    stopped_by : str
        ``"fold"``, ``"bounds"``, ``"loss"`` (the corrector failed at the smallest step) or ``"max_steps"``.
    fold : float or None
        The refined parameter value at the first fold, if the branch ended at one.
    last : RibbonSolution
        The last accepted point (at the fold, if it ended at one).
    """

    parameter: str
    values: tuple
    energy: tuple
    max_abs_v: tuple
    max_t_over_k: tuple
    residual: tuple
    switch_slope: tuple
    end: str
    stopped_by: str
    fold: float | None
    last: "sad.RibbonSolution"

    @property
    def largest(self) -> float:
        """The largest parameter value reached."""
        return float(max(self.values))


def switch_slope(sol: "sad.RibbonSolution") -> float:
    """The smallest ``|dM2/ds|`` at the switches of a Sadowsky solution (NaN for Wunderlich or none)."""
    if sol.model != "sadowsky" or not sol.switches:
        return float("nan")
    ph = sol.transcription().phases["B"]
    xi = (np.asarray(sol.switches) - sol.s1) / (sol.s2 - sol.s1)
    _, dz = ph.interpolate(sol.w, xi)
    return float(np.min(np.abs(dz[:, 11]))) / (sol.s2 - sol.s1)


def _build(sol, tr, w, p):
    pn = dict(zip(tr.problem.parameters, p))
    if sol.model == "wunderlich":
        return wun.build_wunderlich_solution(tr, w, pn["delta"], sol.half_twists, pn["width"], sol.tolerance,
                                             "pseudo-arclength", writhe_points=8)
    return sad.build_ribbon_solution(tr, w, tuple(p), pn["delta"], sol.half_twists, sol.tolerance,
                                     "pseudo-arclength", writhe_points=8)


def family_end(sol: "sad.RibbonSolution", parameter: str, upper: float, step: float = 0.02,
               max_steps: int = 400) -> FamilyEnd:
    """Follow ``sol`` in ``parameter`` towards ``upper`` by pseudo-arclength until a fold, the bound or a loss.

    Parameters
    ----------
    sol : RibbonSolution
        The start (certified; its mesh and tolerance are kept).
    parameter : {"delta", "width"}
        The followed parameter (``"width"``: Wunderlich only).
    upper : float
        Upper bound of the parameter (the branch stops there if it gets that far).
    step : float
        First and largest arclength step (the engine's weighted norm).
    max_steps : int
        Largest number of corrector tries (bounds the time).

    Returns
    -------
    FamilyEnd

    Raises
    ------
    ValueError
        On a parameter the solution's model does not have.
    RibbonSolveError
        If the start is not accepted by the certificate.
    """
    if parameter not in ("delta", "width") or (parameter == "width" and sol.model != "wunderlich"):
        raise ValueError(f"parameter must be 'delta', or 'width' for a Wunderlich ribbon, got {parameter!r}"
                         f" for a {sol.model} ribbon")
    tr = transcribe(sad.declaration_of(sol), sol.mesh)
    p0 = sol.parameter_values()
    try:
        start = solved(tr, sol.w, p0, sol.tolerance)
    except ProblemSolveError as exc:
        raise sad.RibbonSolveError(sol.delta, sol.half_twists, sol.width, f"start not certified: {exc.status}") from None
    opts = ContinuationOptions(arclength_step=step, arclength_max_step=step, corrector="newton-lu",
                               ipopt_fallback=False, newton=sad._NEWTON)
    try:
        br = follow(tr, start, parameter, method="arclength", bounds=(-np.inf, float(upper)), options=opts,
                    tolerance=sol.tolerance, stop_at_fold=True, land=False, max_steps=max_steps)
    except FollowError as exc:
        raise sad.RibbonSolveError(sol.delta, sol.half_twists, sol.width, f"arclength in {parameter}: {exc}") from None
    k = tr.problem.parameter_index(parameter)
    sols = [_build(sol, tr, w, p) for w, p in zip(br.w, br.p)]
    fold = float(br.folds[0].value) if br.stopped_by == "fold" and br.folds else None
    return FamilyEnd(parameter=parameter, values=tuple(float(p[k]) for p in br.p),
                     energy=tuple(s.energy for s in sols), max_abs_v=tuple(s.max_abs_v for s in sols),
                     max_t_over_k=tuple(s.max_t_over_k for s in sols), residual=tuple(s.residual for s in sols),
                     switch_slope=tuple(switch_slope(s) for s in sols),
                     end=br.end, stopped_by=br.stopped_by, fold=fold, last=sols[-1])
