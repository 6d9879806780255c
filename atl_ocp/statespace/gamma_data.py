"""The gamma_c(delta, tau) table itself: its grid (:class:`TableSpec`) and interpolation (:class:`GammaTable`).

Built by :mod:`atl_ocp.statespace.gamma_build`, cached by :mod:`atl_ocp.statespace.gamma_table`
(which re-exports these names; see it for the interpolation and the error bound).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from atl_ocp.ocp.collocation import Mesh, lagrange_basis
from atl_ocp.solving.loop.solve import TAU_MAX, Tolerance, max_overlap

__all__ = ["TableSpec", "GammaTable", "FORMAT_VERSION"]

#: Version of the cache file layout.
FORMAT_VERSION = 1


@dataclass(frozen=True)
class TableSpec:
    """Grid of the table.

    Parameters
    ----------
    tau_max : float
        Largest thickness row (rows at ``0, tau_step, ..., tau_max``).
    tau_step : float
        Spacing of the thickness rows.
    delta_step : float
        Spacing of the regular delta nodes ``delta_step, 2 delta_step, ...``
        below ``max_overlap(tau) - delta_step/10``.
    small_deltas : tuple of float
        Extra nodes below ``delta_step`` (resolve the approach to delta = 0).
    """

    tau_max: float = TAU_MAX
    tau_step: float = 0.01
    delta_step: float = 0.01
    small_deltas: tuple[float, ...] = (0.00025, 0.0005, 0.001, 0.002, 0.004, 0.007)

    def __post_init__(self) -> None:
        for name in ("tau_step", "delta_step"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0 < v <= 0.1):
                raise ValueError(f"TableSpec.{name} must be in (0, 0.1], got {v!r}")
        if not (math.isfinite(self.tau_max) and 0 <= self.tau_max <= TAU_MAX):
            raise ValueError(f"TableSpec.tau_max must be in [0, {TAU_MAX}], got {self.tau_max!r}")
        if any(not (0 < d < self.delta_step) for d in self.small_deltas):
            raise ValueError("TableSpec.small_deltas must lie in (0, delta_step)")

    def taus(self) -> np.ndarray:
        """The thickness rows.

        Returns
        -------
        ndarray
            ``0, tau_step, ..., tau_max`` (rounded to 12 decimals).
        """
        n = int(round(self.tau_max / self.tau_step))
        return np.round(np.arange(n + 1) * self.tau_step, 12)

    def deltas(self, tau: float) -> np.ndarray:
        """The delta nodes of row ``tau`` (delta = 0 excluded).

        Parameters
        ----------
        tau : float
            Thickness of the row.

        Returns
        -------
        ndarray
            The sorted :attr:`small_deltas`, then the regular nodes below
            ``max_overlap(tau) - delta_step/10``.
        """
        top = max_overlap(tau) - 0.1 * self.delta_step
        n = int(math.floor(top / self.delta_step + 1e-9))
        regular = np.round(np.arange(1, n + 1) * self.delta_step, 12)
        return np.concatenate([np.sort(np.asarray(self.small_deltas, float)), regular[regular < top]])



@dataclass(frozen=True)
class GammaTable:
    """gamma_c(delta, tau) for one criterion, traced on a grid and interpolated.

    Attributes
    ----------
    criterion : str
        ``"paper"`` or ``"energy"``.
    mesh : Mesh
        Mesh of every solve.
    tolerance : Tolerance
        Tolerance of every solve.
    version : str
        Package version that built it.
    spec : TableSpec
        The grid asked for.
    taus : ndarray
        Thickness rows.
    row_deltas, row_gammas : tuple of ndarray
        Per row: delta nodes (starting with 0) and gamma_c at them (at 0 the
        extrapolated limit).
    gamma0_error : ndarray
        Per row: error estimate of the delta -> 0 limit.
    delta_max : ndarray
        Per row: largest delta node solved (the table is ``nan`` beyond it).
    check_delta, check_tau, check_error : ndarray
        Points of the direct-solve check and ``|table - direct|`` there.
    error_bound : float
        Twice the largest check error: the bound used when deciding on which
        side of the curve a state lies.
    build_time : float
        Seconds the build took.
    source : str
        ``"built"`` or the cache file it was read from.
    """

    criterion: str
    mesh: Mesh
    tolerance: Tolerance
    version: str
    spec: TableSpec
    taus: np.ndarray = field(repr=False)
    row_deltas: tuple = field(repr=False)
    row_gammas: tuple = field(repr=False)
    gamma0_error: np.ndarray = field(repr=False)
    delta_max: np.ndarray = field(repr=False)
    check_delta: np.ndarray = field(repr=False)
    check_tau: np.ndarray = field(repr=False)
    check_error: np.ndarray = field(repr=False)
    error_bound: float = math.nan
    build_time: float = 0.0
    source: str = "built"
    _splines: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        splines = []
        for d, g in zip(self.row_deltas, self.row_gammas):
            if not np.all(np.isfinite(g)):
                raise ValueError(f"gamma_c table: non-finite values in a row ({self.criterion})")
            if np.all(g > 0):  # log gamma is smoother where gamma_c climbs steeply
                sp = CubicSpline(d, np.log(g))
                splines.append(lambda x, sp=sp: np.exp(sp(x)))
            else:  # a criterion that changes sign on this row: interpolate gamma itself
                splines.append(CubicSpline(d, g))
        object.__setattr__(self, "_splines", tuple(splines))

    # -- evaluation ---------------------------------------------------------
    def _rows_for(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.taus)
        hit = np.flatnonzero(np.abs(self.taus - tau) < 1e-12)
        if hit.size:
            return hit[:1], np.ones(1)
        if n < 2 or tau < self.taus[0] or tau > self.taus[-1]:
            return np.array([], int), np.array([])
        k = min(4, n)
        j = int(np.searchsorted(self.taus, tau)) - 1  # taus[j] < tau < taus[j+1]
        j0 = int(np.clip(j - (k // 2 - 1), 0, n - k))
        idx = np.arange(j0, j0 + k)
        return idx, lagrange_basis(np.asarray(self.taus[idx], dtype=float), tau)[0][0]

    def gamma(self, delta: float | np.ndarray, tau: float | np.ndarray) -> np.ndarray | float:
        """Interpolated gamma_c; ``nan`` outside the traced domain.

        ``delta`` in [0, delta_max], ``tau`` in [0, taus[-1]]; arrays broadcast.

        Parameters
        ----------
        delta : float or ndarray
            Overlap.
        tau : float or ndarray
            Thickness.

        Returns
        -------
        float or ndarray
            gamma_c(delta, tau): a float for scalar inputs, else an array of
            the broadcast shape.
        """
        d, t = np.broadcast_arrays(np.asarray(delta, float), np.asarray(tau, float))
        out = np.full(d.shape, np.nan)
        flat_d, flat_t, flat_o = d.ravel(), t.ravel(), out.reshape(-1)
        for i in range(flat_d.size):
            di, ti = flat_d[i], flat_t[i]
            if not (np.isfinite(di) and np.isfinite(ti)) or di < 0:
                continue
            idx, w = self._rows_for(ti)
            if idx.size == 0 or di > np.min(self.delta_max[idx]) + 1e-12:
                continue
            vals = np.array([self._splines[j](di) for j in idx])
            flat_o[i] = float(np.dot(w, vals))
        return float(out) if out.ndim == 0 else out

    def error_bound_at(self, delta: float | np.ndarray, tau: float | np.ndarray) -> np.ndarray | float:
        """Local error bound: twice the largest check error near ``(delta, tau)``.

        "Near" is within one row spacing in tau and two node spacings in
        delta; where no check point is near, :attr:`error_bound` (global).

        Parameters
        ----------
        delta : float or ndarray
            Overlap.
        tau : float or ndarray
            Thickness.

        Returns
        -------
        float or ndarray
            The bound: a float for scalar inputs, else an array of the
            broadcast shape.
        """
        d, t = np.broadcast_arrays(np.asarray(delta, float), np.asarray(tau, float))
        out = np.full(d.shape, self.error_bound)
        flat_d, flat_t, flat_o = d.ravel(), t.ravel(), out.reshape(-1)
        for i in range(flat_d.size):
            near = (np.abs(self.check_tau - flat_t[i]) <= self.spec.tau_step * 1.0001) & (
                np.abs(self.check_delta - flat_d[i]) <= 2.0001 * self.spec.delta_step)
            if np.any(near):
                flat_o[i] = 2.0 * float(np.max(self.check_error[near]))
        return float(out) if out.ndim == 0 else out

    def gamma_zero(self, tau: float) -> float:
        """The delta -> 0 limit gamma_c(0, tau) (rows' extrapolated limits, interpolated in tau).

        Parameters
        ----------
        tau : float
            Thickness.

        Returns
        -------
        float
            gamma_c(0, tau); ``nan`` if tau is outside the table.
        """
        return float(self.gamma(0.0, tau))

    def delta_limit(self, tau: float) -> float:
        """Largest delta at which :meth:`gamma` is defined for ``tau`` (``nan`` if tau is outside).

        Parameters
        ----------
        tau : float
            Thickness.

        Returns
        -------
        float
            The smallest :attr:`delta_max` of the rows interpolated at ``tau``.
        """
        idx, _ = self._rows_for(tau)
        return float(np.min(self.delta_max[idx])) if idx.size else math.nan

    # -- (de)serialisation --------------------------------------------------
    def metadata(self) -> dict:
        """What identifies the table: compared with the request on load.

        Returns
        -------
        dict
            File format, criterion, mesh, tolerance, grid and package version.
        """
        return _metadata(self.criterion, self.mesh, self.tolerance, self.spec, self.version)

    def to_json(self) -> str:
        """The table as a JSON document (metadata and data).

        Returns
        -------
        str
            Text that :meth:`from_json` reads back.
        """
        data = {
            "metadata": self.metadata(),
            "taus": self.taus.tolist(),
            "row_deltas": [r.tolist() for r in self.row_deltas],
            "row_gammas": [r.tolist() for r in self.row_gammas],
            "gamma0_error": self.gamma0_error.tolist(),
            "delta_max": self.delta_max.tolist(),
            "check_delta": self.check_delta.tolist(),
            "check_tau": self.check_tau.tolist(),
            "check_error": self.check_error.tolist(),
            "error_bound": self.error_bound,
            "build_time": self.build_time,
        }
        return json.dumps(data)

    @classmethod
    def from_json(cls, text: str, source: str = "cache") -> "GammaTable":
        """Read a table written by :meth:`to_json`.

        Parameters
        ----------
        text : str
            The JSON document.
        source : str, optional
            Where it came from, stored as :attr:`source`.

        Returns
        -------
        GammaTable

        Raises
        ------
        ValueError
            If ``text`` is not JSON or a row holds non-finite values.
        KeyError
            If a key is missing.
        """
        data = json.loads(text)
        m = data["metadata"]
        spec = m["spec"]
        return cls(
            criterion=m["criterion"],
            mesh=Mesh(**m["mesh"]),
            tolerance=Tolerance(**m["tolerance"]),
            version=m["version"],
            spec=TableSpec(spec["tau_max"], spec["tau_step"], spec["delta_step"], tuple(spec["small_deltas"])),
            taus=np.asarray(data["taus"], float),
            row_deltas=tuple(np.asarray(r, float) for r in data["row_deltas"]),
            row_gammas=tuple(np.asarray(r, float) for r in data["row_gammas"]),
            gamma0_error=np.asarray(data["gamma0_error"], float),
            delta_max=np.asarray(data["delta_max"], float),
            check_delta=np.asarray(data["check_delta"], float),
            check_tau=np.asarray(data["check_tau"], float),
            check_error=np.asarray(data["check_error"], float),
            error_bound=float(data["error_bound"]),
            build_time=float(data["build_time"]),
            source=source,
        )


def _metadata(criterion: str, mesh: Mesh, tolerance: Tolerance, spec: TableSpec, version: str) -> dict:
    sd = asdict(spec)
    sd["small_deltas"] = list(spec.small_deltas)
    return {
        "format": FORMAT_VERSION,
        "criterion": criterion,
        "mesh": {"intervals": int(mesh.intervals), "degree": int(mesh.degree), "scheme": mesh.scheme},
        "tolerance": asdict(tolerance),
        "spec": sd,
        "version": version,
    }


def _check_criterion(criterion: str) -> str:
    if criterion not in ("paper", "energy"):
        raise ValueError(f"criterion must be 'paper' or 'energy', got {criterion!r}")
    return criterion

