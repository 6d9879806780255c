"""Curves of limiting equilibria as data: :class:`LimitCurve`, :class:`Fold`, and their CSV files."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.solving.loop.solve import DEFAULT_MESH

__all__ = ["LimitCurve", "Fold", "write_curves_csv", "read_curves_csv", "CSV_COLUMNS", "CSV_UNITS", "CRITERIA"]

Criterion = Literal["paper", "energy"]
CRITERIA: tuple[str, ...] = ("paper", "energy")

#: Columns of the curve CSV, in order.
CSV_COLUMNS: tuple[str, ...] = (
    "tau", "criterion", "delta", "gamma", "s1", "s2", "H_C", "residual", "iterations", "corrector", "fold",
)
#: Units of the CSV columns (written in the header).
CSV_UNITS: dict[str, str] = {
    "tau": "t/L",
    "criterion": "paper|energy",
    "delta": "Delta/L",
    "gamma": "G_c L^2/K",
    "s1": "L",
    "s2": "L",
    "H_C": "K/L^2",
    "residual": "1 (scaled, fine grid)",
    "iterations": "1",
    "corrector": "newton|ipopt",
    "fold": "0|1",
}


@dataclass(frozen=True)
class Fold:
    """A fold (turning point in ``delta``) of the family of equilibria.

    Parameters
    ----------
    delta, gamma : float
        Location of the fold (``gamma`` for the curve's criterion; NaN for
        the energy criterion, which diverges at a fold like
        ``(delta_fold - delta)^(-1/2)``).
    beyond_cap : bool
        Whether it lies at or beyond the public cap ``(1 - tau)/2``.
    note : str
        Why ``gamma`` is NaN, if it is: the energy criterion diverges at a
        fold, or the fold point failed its certificate (the reason).
    """

    delta: float
    gamma: float
    beyond_cap: bool
    note: str = ""


@dataclass(frozen=True)
class LimitCurve:
    """A curve of limiting equilibria ``gamma(delta)`` at one thickness.

    Parameters
    ----------
    tau : float
        Thickness t/L.
    criterion : {"paper", "energy"}
        Adhesion criterion of ``gamma`` (:meth:`LoopSolution.gamma`).
    delta, gamma, s1, s2, H_C, residual : ndarray, shape (n,)
        Per point: overlap Delta/L, critical adhesion strength G_c L^2/K,
        free boundaries (units of L), Hamiltonian of C (K/L^2) and certified
        fine-grid residual. Under the energy criterion ``gamma`` is NaN at a
        fold point, where the energy release rate diverges (see :class:`Fold`).
    iterations : ndarray of int, shape (n,)
        Corrector iterations spent on the point (intermediate steps included).
    corrector : tuple of str
        ``"newton"`` or ``"ipopt"`` (which corrector produced the point).
    fold : ndarray of bool, shape (n,)
        True at points that are folds of the family.
    delta_end : float
        Where the curve ends (the last point).
    delta_end_reason : str
        Why it ends there: a fold, loss of convergence or certification, the
        cap ``(1 - tau)/2``, or the requested ``delta_max``.
    folds : tuple of Fold
        Every fold found (also beyond the cap).
    mesh : Mesh
        Discretisation.
    tolerance : Tolerance
        Certification tolerances.
    elapsed : float
        Wall time of the trace in seconds.
    failed_steps : int
        Corrector failures that made the step halve.
    timings : dict
        Wall time (s) by kind of work: ``cold_start``, ``explore``, and for the
        requested points ``newton_residual``, ``newton_jacobian``,
        ``newton_factorisation``, ``newton_solve`` (Newton corrector and tangent),
        ``certification`` and ``ipopt`` (warm IPOPT corrector or fallback,
        certification included).
    """

    tau: float
    criterion: str
    delta: np.ndarray = field(repr=False)
    gamma: np.ndarray = field(repr=False)
    s1: np.ndarray = field(repr=False)
    s2: np.ndarray = field(repr=False)
    H_C: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    iterations: np.ndarray = field(repr=False)
    corrector: tuple[str, ...] = field(repr=False)
    fold: np.ndarray = field(repr=False)
    delta_end: float = math.nan
    delta_end_reason: str = ""
    folds: tuple[Fold, ...] = ()
    mesh: Mesh = DEFAULT_MESH
    tolerance: Tolerance = Tolerance()
    elapsed: float = 0.0
    failed_steps: int = 0
    timings: dict = field(default_factory=dict, compare=False)

    def __len__(self) -> int:
        return len(self.delta)

    def metadata(self) -> dict:
        """Everything but the per-point arrays, as a JSON-serialisable dict.

        Returns
        -------
        dict
            tau, criterion, delta_end and its reason, folds, mesh, tolerance,
            elapsed, failed_steps and timings.
        """
        return {
            "tau": self.tau,
            "criterion": self.criterion,
            "delta_end": self.delta_end,
            "delta_end_reason": self.delta_end_reason,
            "folds": [[f.delta, f.gamma, f.beyond_cap, f.note] for f in self.folds],
            "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
            "tolerance": {"ipopt": self.tolerance.ipopt, "constraints": self.tolerance.constraints,
                          "residual": self.tolerance.residual},
            "elapsed": self.elapsed,
            "failed_steps": self.failed_steps,
            "timings": self.timings,
        }

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write this curve to ``path`` (see :func:`write_curves_csv`).

        Parameters
        ----------
        path : str or path-like
            Output CSV file (replaced atomically).
        """
        write_curves_csv([self], path)

    @classmethod
    def from_csv(cls, path: str | os.PathLike, tau: float | None = None,
                 criterion: str | None = None) -> "LimitCurve":
        """Read one curve from ``path``; ``tau`` and ``criterion`` select one of several.

        Parameters
        ----------
        path : str or path-like
            CSV file written by :func:`write_curves_csv`.
        tau : float, optional
            Thickness of the curve wanted (exact match).
        criterion : {"paper", "energy"}, optional
            Criterion of the curve wanted.

        Returns
        -------
        LimitCurve
            The only curve of the file that matches.

        Raises
        ------
        ValueError
            If the file is malformed (see :func:`read_curves_csv`), or not
            exactly one curve matches ``tau`` and ``criterion``.
        """
        curves = [c for c in read_curves_csv(path)
                  if (tau is None or c.tau == tau) and (criterion is None or c.criterion == criterion)]
        if len(curves) != 1:
            raise ValueError(f"{path} holds {len(curves)} curves matching tau={tau}, criterion={criterion}; "
                             f"pass tau and criterion to choose exactly one")
        return curves[0]


# ---------------------------------------------------------------------------
# CSV


_META_PREFIX = "# curve "


def write_curves_csv(curves: Sequence[LimitCurve], path: str | os.PathLike) -> None:
    """Write curves to one CSV file (atomically).

    The header comment names the criterion, units and, per curve, its
    metadata as JSON; floats are written with ``repr`` so that
    :func:`read_curves_csv` gives back exactly the same numbers.

    Parameters
    ----------
    curves : sequence of LimitCurve
        Curves to write, in this order.
    path : str or path-like
        Output CSV file (replaced atomically).
    """
    from atl_ocp.io import atomic_write_text

    criteria = sorted({c.criterion for c in curves})
    buf = io.StringIO()
    buf.write("# atl_ocp curves of limiting equilibria\n")
    buf.write(f"# criterion: {', '.join(criteria)} (gamma = G_c L^2/K under that criterion)\n")
    buf.write("# units: " + "; ".join(f"{k} [{v}]" for k, v in CSV_UNITS.items()) + "\n")
    for c in curves:
        buf.write(_META_PREFIX + json.dumps(c.metadata()) + "\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for c in curves:
        for i in range(len(c)):
            writer.writerow([
                repr(float(c.tau)), c.criterion, repr(float(c.delta[i])), repr(float(c.gamma[i])), repr(float(c.s1[i])),
                repr(float(c.s2[i])), repr(float(c.H_C[i])), repr(float(c.residual[i])), int(c.iterations[i]),
                c.corrector[i], int(bool(c.fold[i])),
            ])
    atomic_write_text(path, buf.getvalue())


def read_curves_csv(path: str | os.PathLike) -> tuple[LimitCurve, ...]:
    """Read the curves written by :func:`write_curves_csv`.

    Parameters
    ----------
    path : str or path-like
        CSV file.

    Returns
    -------
    tuple of LimitCurve
        The curves, in the order of their metadata lines.

    Raises
    ------
    ValueError
        If the file is not such a CSV (the message names the line).
    """
    text = open(path, encoding="utf-8").read()  # FileNotFoundError propagates (exit 2 in the CLI)
    metas: list[dict] = []
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.startswith(_META_PREFIX):
            try:
                metas.append(json.loads(line[len(_META_PREFIX):]))
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}, line {lineno}: unreadable curve metadata ({exc})") from None
            continue
        if line.startswith("#") or not line.strip():
            continue
        fields = next(csv.reader([line]))
        if header is None:
            header = fields
            if tuple(header) != CSV_COLUMNS:
                raise ValueError(f"{path}, line {lineno}: expected columns {','.join(CSV_COLUMNS)}, got {line!r}")
            continue
        rows.append((lineno, fields))
    if header is None:
        raise ValueError(f"{path}: no column header {','.join(CSV_COLUMNS)} found")
    by_tau: dict[float, list] = {}
    for lineno, f in rows:
        if len(f) != len(CSV_COLUMNS):
            raise ValueError(f"{path}, line {lineno}: expected {len(CSV_COLUMNS)} fields, got {len(f)}")
        try:
            vals = [float(f[0])] + [float(x) for x in f[2:8]] + [int(f[8]), f[9], bool(int(f[10]))]
        except ValueError:
            raise ValueError(f"{path}, line {lineno}: malformed number in {','.join(f)!r}") from None
        if f[1] not in CRITERIA:
            raise ValueError(f"{path}, line {lineno}: criterion must be 'paper' or 'energy', got {f[1]!r}")
        by_tau.setdefault((vals[0], f[1]), []).append(vals)
    curves = []
    for meta in metas:
        tau = float(meta["tau"])
        pts = by_tau.pop((tau, str(meta["criterion"])), [])
        arr = lambda k: np.array([p[k] for p in pts], dtype=float)  # noqa: E731
        m, t = meta["mesh"], meta["tolerance"]
        curves.append(LimitCurve(
            tau=tau,
            criterion=str(meta["criterion"]),
            delta=arr(1), gamma=arr(2), s1=arr(3), s2=arr(4), H_C=arr(5), residual=arr(6),
            iterations=np.array([p[7] for p in pts], dtype=int),
            corrector=tuple(p[8] for p in pts),
            fold=np.array([p[9] for p in pts], dtype=bool),
            delta_end=float(meta["delta_end"]),
            delta_end_reason=str(meta["delta_end_reason"]),
            folds=tuple(Fold(float(f[0]), float(f[1]), bool(f[2]), str(f[3]) if len(f) > 3 else "")
                        for f in meta["folds"]),
            mesh=Mesh(int(m["intervals"]), int(m["degree"]), m["scheme"]),
            tolerance=Tolerance(float(t["ipopt"]), float(t["constraints"]), float(t["residual"])),
            elapsed=float(meta["elapsed"]),
            failed_steps=int(meta.get("failed_steps", 0)),
            timings={str(k): float(v) for k, v in meta.get("timings", {}).items()},
        ))
    if by_tau:
        raise ValueError(f"{path}: rows with (tau, criterion) = {', '.join(f'({t:g}, {k})' for t, k in by_tau)} "
                         f"have no '# curve' metadata line")
    return tuple(curves)
