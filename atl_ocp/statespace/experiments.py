"""Experimental points of the state space, read from a CSV file.

The file has a header row naming at least the columns ``delta`` (Delta/L),
``gamma`` (G_c L^2/D) and ``outcome`` (one of :data:`OUTCOMES`), and
optionally ``tau`` (t/L). Column order is free, extra columns are ignored,
blank lines and lines starting with ``#`` are skipped. Every other row must
be valid: a malformed row or an unknown outcome raises :class:`ValueError`
naming the row (its line number in the file), never silently dropped.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = ["OUTCOMES", "Experiments", "read_experiments"]

#: Allowed outcomes (the paper's Figure 4 markers).
OUTCOMES: tuple[str, ...] = ("equilibrium", "unravel", "overhang")
REQUIRED: tuple[str, ...] = ("delta", "gamma", "outcome")


@dataclass(frozen=True)
class Experiments:
    """Experimental states ``(delta, gamma)`` and what each loop did.

    Parameters
    ----------
    delta, gamma : ndarray, shape (n,)
        Overlap Delta/L and adhesion strength G_c L^2/D.
    outcome : tuple of str
        One of :data:`OUTCOMES` per point.
    tau : ndarray, shape (n,)
        Thickness t/L (``nan`` where not given).
    source : str
        The file read.
    """

    delta: np.ndarray = field(repr=False)
    gamma: np.ndarray = field(repr=False)
    outcome: tuple[str, ...] = field(repr=False)
    tau: np.ndarray = field(repr=False)
    source: str = ""

    def __len__(self) -> int:
        return len(self.delta)

    def mask(self, outcome: str) -> np.ndarray:
        """Boolean mask of the points with ``outcome``.

        Parameters
        ----------
        outcome : str
            One of :data:`OUTCOMES`.

        Returns
        -------
        ndarray of bool, shape (n,)
            True at the points whose loop had that outcome.

        Raises
        ------
        ValueError
            If ``outcome`` is not one of :data:`OUTCOMES`.
        """
        if outcome not in OUTCOMES:
            raise ValueError(f"outcome must be one of {', '.join(OUTCOMES)}, got {outcome!r}")
        return np.array([o == outcome for o in self.outcome], dtype=bool)


def _number(text: str, name: str, where: str, *, positive: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{where}: {name} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{where}: {name} must be finite, got {text!r}")
    if positive and v <= 0:
        raise ValueError(f"{where}: {name} must be positive, got {text!r}")
    return v


def read_experiments(path: str | os.PathLike) -> Experiments:
    """Read experimental points from ``path``.

    Parameters
    ----------
    path : str or path-like
        CSV file with columns ``delta``, ``gamma``, ``outcome`` and optionally ``tau``.

    Returns
    -------
    Experiments
        The points, in file order.

    Raises
    ------
    ValueError
        Missing columns, a malformed row (wrong number of fields, a value that
        is not a finite number, delta outside [0, 0.5), gamma not positive, tau
        outside [0, 1)) or an unknown outcome; the message names the data row
        (counted from 1 after the header) and its line in the file.
    FileNotFoundError
        If the file does not exist.
    """
    path = os.fspath(path)
    with open(path, newline="", encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    header: list[str] | None = None
    cols: dict[str, int] = {}
    delta, gamma, tau, outcome = [], [], [], []
    row = 0  # data rows, counted from 1 after the header
    for lineno, line in enumerate(lines, start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = [f.strip() for f in next(csv.reader([line]))]
        if header is None:
            header = [f.lower() for f in fields]
            missing = [c for c in REQUIRED if c not in header]
            if missing:
                raise ValueError(f"{path}, line {lineno}: header must name the columns delta, gamma, outcome "
                                 f"(and optionally tau); missing {', '.join(missing)} in {line!r}")
            cols = {c: header.index(c) for c in (*REQUIRED, "tau") if c in header}
            continue
        row += 1
        where = f"{path}, row {row} (line {lineno})"
        if len(fields) != len(header):
            raise ValueError(f"{where}: expected {len(header)} fields ({','.join(header)}), got {len(fields)}: {line!r}")
        d = _number(fields[cols["delta"]], "delta", where)
        if not 0.0 <= d < 0.5:  # region B has length 1 - 2 delta: the state space ends at 1/2
            raise ValueError(f"{where}: delta must be in [0, 0.5), got {fields[cols['delta']]!r}")
        g = _number(fields[cols["gamma"]], "gamma", where, positive=True)
        o = fields[cols["outcome"]].lower()
        if o not in OUTCOMES:
            raise ValueError(f"{where}: unknown outcome {fields[cols['outcome']]!r}; allowed: {', '.join(OUTCOMES)}")
        t = math.nan
        if "tau" in cols and fields[cols["tau"]] != "":
            t = _number(fields[cols["tau"]], "tau", where)
            if not 0.0 <= t < 1.0:
                raise ValueError(f"{where}: tau must be in [0, 1), got {fields[cols['tau']]!r}")
        delta.append(d)
        gamma.append(g)
        outcome.append(o)
        tau.append(t)
    if header is None:
        raise ValueError(f"{path}: empty file; expected a header naming delta, gamma, outcome")
    return Experiments(np.array(delta, dtype=float), np.array(gamma, dtype=float), tuple(outcome),
                       np.array(tau, dtype=float), path)
