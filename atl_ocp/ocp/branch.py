"""What the path-following engine returns: :class:`Branch`, its points and folds, and :class:`FollowError`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from atl_ocp.ocp.errors import NotSolvedError
from atl_ocp.ocp.tolerance import Tolerance

__all__ = ["Branch", "BranchFold", "FollowError", "Point", "Points"]


@dataclass(frozen=True)
class BranchFold:
    """A fold of a branch: where the followed parameter turns back.

    Attributes
    ----------
    value : float
        The parameter at the fold (refined: the tangent's component vanishes there).
    w : ndarray
        The decision vector there.
    p : tuple of float
        All parameter values there.
    index : int
        The branch point after which the fold lies.
    """

    value: float
    w: np.ndarray = field(repr=False)
    p: tuple
    index: int


@dataclass(frozen=True)
class Branch:
    """A followed branch of solutions (the result of :func:`follow`).

    Attributes
    ----------
    parameter : str
        Name of the followed parameter.
    k : int
        Its index.
    method : str
        ``"natural"`` or ``"arclength"``.
    w : ndarray, shape (m, n)
        The accepted points' decision vectors; the start first. The natural
        method returns the start and one point per target; the arclength
        method every accepted step.
    p : ndarray, shape (m, n_p)
        Their parameter values.
    residual, violation : ndarray, shape (m,)
        Each point's certificate (``max(fine-grid ODE residual, max |g|)``) and ``max |g|``.
    corrector : tuple of str
        Which corrector accepted each point (``"start"``, ``"newton"``,
        ``"newton-lu"``, ``"ipopt"``, ``"arclength"``, ``"bound"``).
    iterations : ndarray of int, shape (m,)
        Corrector iterations spent on each point (failed tries included).
    folds : tuple of BranchFold
        Folds passed (arclength method).
    end : str
        Why the branch ends.
    stopped_by : str
        The kind of end: ``"targets"``, ``"bounds"``, ``"fold"``, ``"stop"``
        (the callback), ``"loss"`` (the corrector failed at the smallest
        step), ``"max_steps"``, ``"start"``.
    success : bool
        Whether it reached what was asked (every target; for the arclength
        method, any end but a failure of the corrector).
    failed_steps : int
        Corrections that failed and halved the step.
    tolerance : Tolerance
        What every point satisfies.
    timings : dict
        Wall time (s) by kind of work.
    certificates : tuple
        ``(ode, violation)`` of each point as the corrector evaluated it (for clients that build solutions).
    status : tuple of str
        The corrector's status at each point.
    names : dict
        ``{"unknowns": {name: index in w}, "parameters": (names,)}``, for :meth:`value`.
    """

    parameter: str
    k: int
    method: str
    w: np.ndarray = field(repr=False)
    p: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    violation: np.ndarray = field(repr=False)
    corrector: tuple = field(repr=False)
    iterations: np.ndarray = field(repr=False)
    folds: tuple
    end: str
    stopped_by: str
    success: bool
    failed_steps: int
    tolerance: Tolerance
    timings: dict = field(default_factory=dict, compare=False, repr=False)
    certificates: tuple = field(default=(), compare=False, repr=False)
    status: tuple = field(default=(), compare=False, repr=False)
    names: dict = field(default_factory=dict, compare=False, repr=False)

    def value(self, name: str) -> np.ndarray:
        """An unknown scalar (``"s1"``) or a parameter (``"delta"``) at every point, in the problem's own names.

        Raises
        ------
        ValueError
            If the branch's problem has no such unknown or parameter.
        """
        unknowns = self.names.get("unknowns", {})
        parameters = tuple(self.names.get("parameters", ()))
        if name in unknowns:
            return self.w[:, unknowns[name]].copy() if len(self) else np.zeros(0)
        if name in parameters:
            return self.p[:, parameters.index(name)].copy() if len(self) else np.zeros(0)
        raise ValueError(f"no unknown or parameter {name!r}: unknowns {sorted(unknowns)}, parameters {parameters}")

    def __len__(self) -> int:
        return len(self.w)

    @property
    def values(self) -> np.ndarray:
        """The followed parameter at each point."""
        return self.p[:, self.k]


class FollowError(NotSolvedError):
    """A branch could not be followed as asked; :attr:`branch` holds what was reached.

    Attributes
    ----------
    branch : Branch
        The partial branch (its ``end`` says where and why it stopped).
    status : str
        The corrector's last failure.
    target : float
        The value that could not be reached (NaN for the arclength method).
    """

    def __init__(self, message: str, branch: Branch, status: str, target: float = math.nan) -> None:
        super().__init__(message)
        self.branch, self.status, self.target = branch, status, target


@dataclass(frozen=True)
class Point:
    """One accepted point, as :func:`follow`'s callback receives it.

    Attributes
    ----------
    w : ndarray
        Decision vector.
    p : tuple of float
        Parameter values.
    residual, violation : float
        Its certificate and ``max |g|``.
    corrector : str
        Which corrector accepted it.
    iterations : int
        Corrector iterations spent on it.
    certificate : (ndarray, float) or None
        ``(ode, violation)`` as the corrector evaluated it, if it did.
    status : str
        The corrector's status (``"Newton: converged"``, IPOPT's return status, ...).
    """

    w: np.ndarray = field(repr=False)
    p: tuple
    residual: float
    violation: float
    corrector: str
    iterations: int
    certificate: tuple | None = field(default=None, repr=False)
    status: str = ""


class Points:
    """The accepted points of a branch as they come (the engine fills it, then makes the :class:`Branch`)."""

    def __init__(self) -> None:
        self.w, self.p, self.res, self.viol, self.corr, self.its, self.certs = [], [], [], [], [], [], []
        self.status: list[str] = []

    def add(self, w, p, res, viol, corr, its, cert=None, status="") -> None:
        self.w.append(np.array(w, dtype=float, copy=True))
        self.p.append(tuple(float(x) for x in p))
        self.res.append(float(res))
        self.viol.append(float(viol))
        self.corr.append(corr)
        self.its.append(int(its))
        self.certs.append(cert)
        self.status.append(status)

    def point(self, i: int) -> Point:
        return Point(self.w[i], self.p[i], self.res[i], self.viol[i], self.corr[i], self.its[i], self.certs[i],
                     self.status[i])

    def branch(self, parameter, k, method, folds, end, success, failed, tol, timings, kind="", names=None) -> Branch:
        if not kind:
            kind = "max_steps" if end.startswith("max_steps=") else "stop"
        return Branch(parameter, k, method, np.array(self.w), np.array(self.p), np.array(self.res),
                      np.array(self.viol), tuple(self.corr), np.array(self.its, dtype=int), tuple(folds), end,
                      kind, success, failed, tol, dict(timings), tuple(self.certs), tuple(self.status),
                      dict(names or {}))
