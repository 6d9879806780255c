"""Cross-check of the collocation BVP against the independent energy minimiser.

:func:`cross_check` solves one loop both ways and compares s1, s2, the
energy, the largest distance between the two centrelines (at equal arc
length), the curvature on either side of s1, H_C against the multiplier of
the strip-length constraint (which plays its role), and gamma_energy from the
BVP's sensitivities against the minimiser's multipliers.

``front`` chooses what the minimiser holds fixed: ``"interface"`` (the
model's definition, ``s1 + tau theta_A(s1)/2 = delta``) or ``"inner"`` (the
inner layer's length, set to the BVP's s1). At tau = 0 the two coincide. For
tau > 0 the BVP agrees with the ``"inner"`` minimiser to the minimiser's
discretisation error (order 2), and differs from the ``"interface"`` one by a
model difference of order tau: the BVP's moment jump at s1 lacks the reaction
``tau nu/2`` of the interface-overlap constraint (README, "Two adhesion criteria").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.analysis.energy import DEFAULT_ELEMENTS, FRONTS, EnergySolution, energy_problem, minimise_energy, solution_from
from atl_ocp.analysis.energy_release import energy_sensitivity
from atl_ocp.problems.loop import loop_problem
from atl_ocp.solving.loop.solve import LoopSolution, SolveError, solve_loop
from atl_ocp.analysis.stability import polish_kkt

__all__ = ["CrossCheck", "CheckRow", "cross_check", "observed_orders", "ROW_NAMES"]

#: Quantities compared, in table order (gamma_energy only with front="interface").
ROW_NAMES: tuple[str, ...] = (
    "s1", "s2", "energy", "max centreline distance", "u_A(s1)", "u_B(s1)", "H_C vs length multiplier",
    "gamma_energy",
)


@dataclass(frozen=True)
class CheckRow:
    """One compared quantity: BVP value, minimiser value and their difference.

    Parameters
    ----------
    name : str
        Quantity, one of :data:`ROW_NAMES`.
    bvp : float
        Value from the collocation BVP (0 for the distance row).
    minimiser : float
        Value from the energy minimiser (for the distance row, the distance).
    """

    name: str
    bvp: float
    minimiser: float

    @property
    def difference(self) -> float:
        """``minimiser - bvp`` (for the distance row, the distance itself)."""
        if self.name == "max centreline distance":
            return self.minimiser
        return self.minimiser - self.bvp


@dataclass(frozen=True)
class CrossCheck:
    """BVP against energy minimiser for one (delta, tau).

    Parameters
    ----------
    delta, tau : float
        Overlap and thickness.
    n : int
        Elements per region of the minimiser (order 2).
    mesh : Mesh
        Collocation mesh of the BVP.
    front : str
        What the minimiser's overlap constraint holds (``"interface"`` or ``"inner"``).
    rows : tuple of CheckRow
        In the order of :data:`ROW_NAMES`.
    """

    delta: float
    tau: float
    n: int
    mesh: Mesh
    front: str
    rows: tuple[CheckRow, ...]

    def row(self, name: str) -> CheckRow:
        """The row called ``name``.

        Parameters
        ----------
        name : str
            One of :data:`ROW_NAMES`.

        Returns
        -------
        CheckRow
            The first row of that name.

        Raises
        ------
        KeyError
            If no row is called ``name`` (``gamma_energy`` exists only with
            ``front="interface"``).
        """
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(name)

    def differences(self) -> dict[str, float]:
        """``{name: minimiser - bvp}`` (absolute).

        Returns
        -------
        dict of str to float
            ``abs(row.difference)`` of every row, by row name.
        """
        return {r.name: abs(r.difference) for r in self.rows}

    def table(self) -> str:
        """The comparison as a plain-text table.

        Returns
        -------
        str
            A header line, a column line and one line per row.
        """
        head = (f"cross-check  delta = {self.delta:g}  tau = {self.tau:g}  "
                f"(BVP: collocation {self.mesh.intervals}x{self.mesh.degree} {self.mesh.scheme}; "
                f"minimiser: {self.n} elements per region, front held: {self.front})")
        lines = [head, f"  {'quantity':<26}{'BVP':>20}{'minimiser':>20}{'difference':>14}"]
        for r in self.rows:
            b = "" if r.name == "max centreline distance" else f"{r.bvp:.12g}"
            lines.append(f"  {r.name:<26}{b:>20}{r.minimiser:>20.12g}{r.difference:>14.3e}")
        return "\n".join(lines)


def _bvp_positions(sol: LoopSolution, s: np.ndarray) -> np.ndarray:
    """BVP centreline at arc lengths ``s`` (A for s <= s1, B beyond), shape (len(s), 2)."""
    prob = loop_problem(sol.mesh)
    out = np.empty((len(s), 2))
    inA = s <= sol.s1
    zA, _ = prob.A.interpolate(sol.w, s[inA] / sol.s1)
    zB, _ = prob.B.interpolate(sol.w, (s[~inA] - sol.s1) / (sol.s2 - sol.s1))
    out[inA] = zA[:, 0:2]
    out[~inA] = zB[:, 0:2]
    return out


def _minimise_inner(sol: LoopSolution, n: int) -> EnergySolution:
    """Minimiser holding s1 at the BVP's value, started from the BVP shape and polished by Newton."""
    prob = energy_problem(int(n), int(n), "inner")

    def theta(s):
        return np.where(s <= sol.s1, np.interp(s, sol.A.s, sol.A.theta), np.interp(s, sol.B.s, sol.B.theta))

    p = [sol.s1, sol.tau]
    x0 = prob.from_profile(sol.s1, sol.s2, theta)
    res = prob.solver(x0=x0, p=p, lbg=0.0, ubg=0.0)
    x = np.asarray(res["x"], dtype=float).ravel()
    x, lam, kkt = polish_kkt(prob, x, p)
    if not kkt < 1e-8:
        raise SolveError(sol.delta, sol.tau, "kkt", kkt, f"inner-front minimiser with n={n} did not converge")
    return solution_from(prob, x, lam, sol.s1, sol.tau, "Newton-polished", 0, 0.0)


def cross_check(
    delta: float,
    tau: float = 0.0,
    *,
    n: int = DEFAULT_ELEMENTS,
    mesh: Mesh | None = None,
    front: str = "interface",
    bvp: LoopSolution | None = None,
) -> CrossCheck:
    """Compare the BVP solution with the energy minimiser.

    Parameters
    ----------
    delta, tau : float
        Overlap and thickness.
    n : int, optional
        Elements per region of the minimiser.
    mesh : Mesh, optional
        Collocation mesh of the BVP.
    front : {"interface", "inner"}
        What the minimiser holds fixed (see the module docstring).
    bvp : LoopSolution, optional
        A BVP solution at (delta, tau) to reuse.

    Returns
    -------
    CrossCheck
        The compared quantities, in the order of :data:`ROW_NAMES`.

    Raises
    ------
    ValueError
        Bad inputs.
    SolveError
        Either solver failed.
    """
    if front not in FRONTS:
        raise ValueError(f"front must be one of {FRONTS}, got {front!r}")
    sol = bvp if bvp is not None else solve_loop(delta, tau, mesh=mesh)
    if front == "interface":
        m = minimise_energy(sol.delta, sol.tau, n=n)
    else:
        m = _minimise_inner(sol, n)
    s = np.concatenate([m.s_A, m.s_B[1:]])
    xy = np.column_stack([np.concatenate([m.x_A, m.x_B[1:]]), np.concatenate([m.y_A, m.y_B[1:]])])
    dist = float(np.max(np.hypot(*(xy - _bvp_positions(sol, s)).T)))
    es = energy_sensitivity(sol)
    rows = (
        CheckRow("s1", sol.s1, m.s1),
        CheckRow("s2", sol.s2, m.s2),
        CheckRow("energy", sol.energy, m.energy),
        CheckRow("max centreline distance", 0.0, dist),
        CheckRow("u_A(s1)", sol.u_A_s1, m.u_A_s1),
        CheckRow("u_B(s1)", sol.u_B_s1, m.u_B_s1),
        CheckRow("H_C vs length multiplier", sol.H_C, m.length_multiplier),
    )
    if front == "interface":  # the inner-front minimiser's sensitivities are in s1, not delta
        rows += (CheckRow("gamma_energy", es.gamma_energy, m.gamma_energy),)
    return CrossCheck(sol.delta, sol.tau, int(n), sol.mesh, front, rows)


def observed_orders(
    delta: float,
    tau: float = 0.0,
    *,
    ns: Sequence[int] = (100, 200, 400),
    front: str = "inner",
    floor: float = 1e-11,
) -> dict[str, list[float]]:
    """Observed orders ``log2(diff(n)/diff(2n))`` of every compared quantity.

    Quantities whose difference is below ``floor`` at some n (exact in both
    discretisations, e.g. s1 at tau = 0) are left out.

    Parameters
    ----------
    delta, tau : float
        Overlap and thickness.
    ns : sequence of int, optional
        Elements per region of the successive minimisers, increasing.
    front : {"inner", "interface"}, optional
        What the minimiser holds fixed (see the module docstring).
    floor : float, optional
        Differences at or below this are treated as exact.

    Returns
    -------
    dict of str to list of float
        For each quantity kept, the ``len(ns) - 1`` orders
        ``log(diff_i/diff_{i+1}) / log(n_{i+1}/n_i)``.

    Raises
    ------
    ValueError
        Bad inputs.
    SolveError
        A BVP solve or a minimisation failed.
    """
    sol = solve_loop(delta, tau)
    diffs = [cross_check(delta, tau, n=k, front=front, bvp=sol).differences() for k in ns]
    out: dict[str, list[float]] = {}
    for name in diffs[0]:
        d = [x[name] for x in diffs]
        if min(d) > floor:
            out[name] = [math.log(d[i] / d[i + 1]) / math.log(ns[i + 1] / ns[i]) for i in range(len(d) - 1)]
    return out
