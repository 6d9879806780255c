"""What a fit of a photograph returns: :class:`Fit` (:func:`atl_ocp.images.fit.fit`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from atl_ocp.images.residuals import _rotation, _tail_frame
from atl_ocp.solving.loop.solve import DEFAULT_MESH, Tolerance

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["Fit"]


@dataclass(frozen=True)
class Fit:
    """The model fitted to a photograph.

    Parameters
    ----------
    delta, delta_std : float
        Overlap Delta/L and its standard error.
    tau, tau_std : float
        Thickness t/L and its standard error (0 when held fixed).
    overhang, overhang_std : float
        Length of the overhang D in units of L and its standard error (0 and 0
        when the photograph shows no tail: then see ``overhang_below``).
    tau_fixed : bool
        ``tau`` was given, not fitted.
    has_overhang : bool
        The photograph shows a tail (then the overhang is fitted).
    scale : float
        Measured lengths (of the photograph's centreline) per L.
    L_px : float
        L in pixels.
    angle : float
        Rotation of the model onto the photograph, radians.
    reflected : bool
        The photograph shows the model's mirror image.
    shift : ndarray, shape (2,)
        Translation in the photograph's (x, y) units.
    distance : float
        RMS midline distance in units of L.
    distance_px : float
        The same in pixels.
    threshold : float
        The distance above which the fit is poor, in units of L.
    cost : float
        Weighted sum of squares at the optimum (see the module notes).
    noise_px : dict
        Measured noise of each block of residuals (pixels).
    correlation : dict
        Integrated autocorrelation of each block, in points.
    points : dict
        Number of residuals in each block.
    verdict : str
        ``"good"`` or ``"poor"``.
    reason : str
        Why the fit is poor ("" when good).
    second : tuple of float or None
        ``(delta, tau, overhang, distance)`` of a second minimum found, if any.
    evaluations : int
        Number of loops solved.
    parameters : tuple of str
        Names of the fitted parameters (delta, [tau], [overhang], log_scale,
        angle, tx, ty), the order of ``covariance``.
    covariance : ndarray
        Their covariance.
    solution : LoopSolution
        The model loop at the fitted ``delta``, ``tau``.
    mesh : Mesh
    tolerance : Tolerance
        Of the solves.
    camera : str
        How the table was seen (:class:`~atl_ocp.images.residuals.Camera`).
    camera_values : dict
        The camera's fitted parameters, name to (value, standard error), in
        the photograph's frame.
    focal_px : float or None
        The focal length given for a ``"focal"`` camera.
    overhang_below : float
        Without a tail on the photograph: the shortest overhang this loop
        would show at this thickness in pixels and blur
        (:func:`~atl_ocp.images.residuals.shortest_overhang`), in L. A tail
        shorter than that is not resolved: the loop has ``overhang <
        overhang_below`` (NaN when a tail is seen).
    """

    delta: float
    delta_std: float
    tau: float
    tau_std: float
    overhang: float
    overhang_std: float
    tau_fixed: bool
    has_overhang: bool
    scale: float
    L_px: float
    angle: float
    reflected: bool
    shift: np.ndarray = field(repr=False)
    distance: float = math.nan
    distance_px: float = math.nan
    threshold: float = math.nan
    cost: float = math.nan
    noise_px: dict = field(default_factory=dict, repr=False)
    correlation: dict = field(default_factory=dict, repr=False)
    points: dict = field(default_factory=dict, repr=False)
    verdict: str = "good"
    reason: str = ""
    second: tuple | None = None
    evaluations: int = 0
    solution: LoopSolution | None = field(default=None, repr=False)
    parameters: tuple = ()
    covariance: np.ndarray = field(default=None, repr=False)
    mesh: Mesh = DEFAULT_MESH
    tolerance: Tolerance = Tolerance()
    camera: str = "none"
    camera_values: dict = field(default_factory=dict)
    focal_px: float | None = None
    overhang_below: float = math.nan

    @property
    def tilt_deg(self) -> tuple[float, float, float]:
        """``(tilt, its standard error, direction of the near side)`` in degrees (focal camera); NaN otherwise."""
        if self.camera != "focal" or not self.camera_values:
            return math.nan, math.nan, math.nan
        (tx, sx), (ty, sy) = self.camera_values["tilt_x"], self.camera_values["tilt_y"]
        t = math.hypot(tx, ty)
        sd = math.hypot(tx * sx, ty * sy) / t if t > 0 else math.hypot(sx, sy) / math.sqrt(2)
        return math.degrees(t), math.degrees(sd), math.degrees(math.atan2(ty, tx))

    @property
    def covariance_delta_tau(self) -> np.ndarray:
        """2 x 2 covariance of (delta, tau); tau's row and column are 0 when it was held fixed."""
        out = np.zeros((2, 2))
        names = list(self.parameters)
        idx = [names.index(n) if n in names else None for n in ("delta", "tau")]
        for a, i in enumerate(idx):
            for b, j in enumerate(idx):
                if i is not None and j is not None and self.covariance is not None:
                    out[a, b] = self.covariance[i, j]
        return out

    @property
    def transform(self) -> tuple[float, np.ndarray, np.ndarray]:
        """``(c, Q, t)``: model (x, y) in L maps to the photograph's ``c Q m + t``."""
        return self.scale, _rotation(self.angle, self.reflected), np.asarray(self.shift)

    def tail_xy(self) -> np.ndarray:
        """Root and tip of the overhang's centreline in the photograph's (x, y) units, shape (2, 2)."""
        sol = self.solution
        root, e = _tail_frame(sol)
        c, Q, t = self.transform
        pts = np.vstack([root, root + self.overhang * e])
        return c * pts @ Q.T + t

    def summary(self) -> dict:
        """Key numbers as a JSON-serialisable dict.

        Returns
        -------
        dict
            delta, tau, overhang with their standard errors, the distance,
            cost, verdict and reason, the noise, the second minimum and the
            settings of the fit.
        """
        return {
            "delta": self.delta, "delta_std": self.delta_std, "tau": self.tau, "tau_std": self.tau_std,
            "overhang": self.overhang, "overhang_std": self.overhang_std, "distance": self.distance,
            "distance_px": self.distance_px, "threshold": self.threshold, "cost": self.cost,
            "verdict": self.verdict, "reason": self.reason, "tau_fixed": self.tau_fixed,
            "has_overhang": self.has_overhang, "scale": self.scale, "L_px": self.L_px,
            "reflected": self.reflected, "noise_px": dict(self.noise_px), "correlation": dict(self.correlation),
            "points": dict(self.points), "second_minimum": None if self.second is None else list(self.second),
            "evaluations": self.evaluations, "camera": self.camera, "focal_px": self.focal_px,
            "camera_parameters": {k: list(v) for k, v in self.camera_values.items()},
            "tilt_deg": None if not math.isfinite(self.tilt_deg[0]) else list(self.tilt_deg),
            "overhang_below": None if not math.isfinite(self.overhang_below) else self.overhang_below,
            "mesh": {"intervals": self.mesh.intervals, "degree": self.mesh.degree, "scheme": self.mesh.scheme},
        }
