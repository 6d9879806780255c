"""How the camera saw the table: a planar homography near the identity, or a tilted pinhole camera.

:class:`Camera` is fitted with the loop by :mod:`atl_ocp.images.fit`;
:func:`tilt_homography` is also what :mod:`atl_ocp.images.render` draws a
tilted photograph with.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.images.reading import Centreline

__all__ = ["Camera", "tilt_homography", "warp", "unwarp", "across"]


def warp(y: np.ndarray, M: np.ndarray, h: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """The plane's homography ``c0 + M u / (1 + h.u)``, ``u = y - c0`` (the identity for M = I, h = 0)."""
    u = y - c0
    return c0 + (u @ M.T) / (1.0 + u @ h)[:, None]


def unwarp(x: np.ndarray, M: np.ndarray, h: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """The inverse of :func:`_warp`: ``u = (M - v h^T)^-1 v``, ``v = x - c0``."""
    v = x - c0
    A = M[None, :, :] - v[:, :, None] * h[None, None, :]
    return c0 + np.linalg.solve(A, v[:, :, None])[:, :, 0]


def across(x: np.ndarray, n: np.ndarray, M: np.ndarray, h: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """How much the homography widens a band whose image normal at ``x`` is ``n``: ``|J^T n|``.

    J is the homography's Jacobian, taken at the image point (its
    variation over a strip's width is of second order).
    """
    u = unwarp(x, M, h, c0) - c0
    den = 1.0 + u @ h
    Mu = u @ M.T
    # J = M / den - (M u) h^T / den^2 ;  J^T n = M^T n / den - h (Mu . n) / den^2
    jt = (n @ M) / den[:, None] - h[None, :] * (np.sum(Mu * n, axis=1) / den**2)[:, None]
    return np.hypot(*jt.T)


class Camera:
    """How the table's plane is seen: square on, or tilted (a planar homography).

    ``"none"``: the camera looks square onto the table (no parameters).
    ``"general"``: any homography near the identity beyond the similarity the
    fit places the model with: ``M = I + [[e1, e2], [e2, -e1]]`` (a stretch
    along one direction, the affine part of a tilt, about cos(theta)) and
    ``h = (g1, g2)`` (the keystone, about sin(theta) / f), about the
    photograph's centreline's centroid; four parameters.
    ``"focal"``: a pinhole camera of focal length ``focal_px`` (pixels) with
    its principal point at the photograph's centre, the table's normal tilted
    by the angle ``|theta|`` towards the direction of ``theta = (theta_x,
    theta_y)`` (the near side; x right, y up); two parameters.
    ``"fixed"``: a known homography ``(M, h, c0)``, no parameters.
    """

    def __init__(self, mode: str = "none", focal_px: float | None = None, fixed: tuple | None = None):
        if mode not in ("none", "general", "focal", "fixed"):
            raise ValueError(f"camera mode must be none, general, focal or fixed, got {mode!r}")
        if mode == "focal" and not (focal_px is not None and math.isfinite(focal_px) and focal_px > 0):
            raise ValueError(f"a focal camera needs a positive focal length in pixels, got {focal_px!r}")
        self.mode, self.focal_px, self.fixed = mode, focal_px, fixed
        self.names = {"none": (), "fixed": (), "general": ("e1", "e2", "g1", "g2"),
                      "focal": ("tilt_x", "tilt_y")}[mode]
        self.size = len(self.names)
        self.centre = np.zeros(2)
        self.lpx = 1.0

    def attach(self, cl: "Centreline") -> None:
        """Take the centre (and the units) from the photograph's centreline."""
        self.lpx = float(cl.length_px)
        if self.mode == "focal":
            rows, cols = cl.image_shape
            # the centreline's x is its pixel column over the length (negated in a mirror image)
            sign = -1.0 if np.mean(cl.points_px[:, 0]) < 0 else 1.0
            self.centre = np.array([sign * 0.5 * (cols - 1), 0.5 * (rows - 1)]) / self.lpx
        else:
            self.centre = np.array([float(np.mean(cl.x)), float(np.mean(cl.y))])

    def map(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, h, c0)`` of the homography for parameters ``q``."""
        if self.mode == "general":
            e1, e2, g1, g2 = q
            return np.array([[1.0 + e1, e2], [e2, 1.0 - e1]]), np.array([g1, g2]), self.centre
        if self.mode == "focal":
            return tilt_homography(q, self.focal_px / self.lpx, self.centre)
        if self.mode == "fixed" and self.fixed is not None:
            return self.fixed
        return np.eye(2), np.zeros(2), self.centre

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self.mode == "general":
            return np.r_[-0.2, -0.2, -np.inf, -np.inf], np.r_[0.2, 0.2, np.inf, np.inf]
        if self.mode == "focal":
            return np.full(2, -0.7), np.full(2, 0.7)
        return np.empty(0), np.empty(0)

    def scales(self) -> np.ndarray:
        return np.full(self.size, 1e-3 if self.mode == "general" else 1e-2)

    def steps(self) -> np.ndarray:
        return np.full(self.size, 1e-5 if self.mode == "general" else 1e-4)

    def tilt(self, q: np.ndarray) -> tuple[float, float]:
        """Tilt angle and the direction of the near side, degrees (focal camera); NaN otherwise."""
        if self.mode != "focal":
            return math.nan, math.nan
        return math.degrees(math.hypot(*q)), math.degrees(math.atan2(q[1], q[0]))


def tilt_homography(theta: np.ndarray, focal: float, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M, h, c0)`` of a pinhole camera looking at a plane whose normal is tilted by ``theta``.

    A point ``u`` of the plane (from the foot of the principal ray, in the
    units of ``focal``) is seen at ``(u + (cos t - 1)(u.n) n) / (1 - sin t (u.n) / focal)``
    (``t = |theta|``, ``n = theta / t``; the side ``u.n > 0`` is nearer the
    camera, so larger), with the plane's scale absorbed in the similarity.

    Parameters
    ----------
    theta : array of 2 floats
        The tilt vector, radians.
    focal : float
        Focal length in the units of the plane's coordinates.
    centre : ndarray, shape (2,)
        The principal point in those units.

    Returns
    -------
    M, h, c0 : ndarray
    """
    th = np.asarray(theta, float)
    t = float(math.hypot(*th))
    sinc = math.sin(t) / t if t > 1e-12 else 1.0
    vers = (1.0 - math.cos(t)) / t**2 if t > 1e-8 else 0.5
    M = np.eye(2) - vers * np.outer(th, th)
    h = -sinc * th / focal
    return M, h, np.asarray(centre, float)
