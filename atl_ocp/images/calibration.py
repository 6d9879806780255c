"""What the user knows about the table's plane: a ruler (a scale) or four known points (the homography).

``atl image --fit --ruler X1,Y1,X2,Y2,LENGTH``: two points of the photograph
(pixel column, row) a known distance apart in the table's plane (metres).
It fixes the scale, pixels per metre: the fitted L (pixels) becomes a length
in metres, or a check of ``--length``. It fixes nothing of the tilt, and
with a tilted camera the scale it gives is the ruler's, not the loop's: lay
it beside the loop (the scale changes by about ``sin(tilt) d / f`` over a
distance ``d``, with ``f`` the focal length in pixels).

``--points C,R,X,Y C,R,X,Y C,R,X,Y C,R,X,Y``: four points of the photograph
(column, row) and where they are in the table's plane (metres), e.g. a
checkerboard's or a card's corners. They fix the homography from the table
to the photograph (its 8 degrees of freedom): the camera is then not fitted
(the fit's camera is ``"fixed"``), the similarity that places the model is,
and L in metres follows from the homography's scale at the loop.
:func:`camera_from_points` factors the homography into that similarity (which
the fit finds) and a part that fixes the loop's centroid and is a pure
stretch there (:class:`~atl_ocp.images.camera.Camera` ``"fixed"``).

The clicked points' error, :data:`POINT_PX` pixels in each coordinate, is
propagated into L's standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from atl_ocp.images.camera import Camera

__all__ = ["Ruler", "Points", "parse_ruler", "parse_point", "check_in_frame", "camera_from_points",
           "length_in_metres", "POINT_PX", "MIN_RULER_PX"]

#: Standard error of a point picked on the photograph, pixels in each coordinate.
POINT_PX = 0.5
#: Shortest ruler, pixels (its ends' errors would make the scale worse than 1.4 %).
MIN_RULER_PX = 50.0
#: Largest coordinate accepted (pixels), before the photograph's own size is known.
MAX_COORD = 1e5


@dataclass(frozen=True)
class Ruler:
    """Two pixel points (column, row) ``length`` metres apart in the table's plane."""

    p1: tuple[float, float]
    p2: tuple[float, float]
    length: float

    @property
    def px(self) -> float:
        """The ruler's length in pixels."""
        return math.hypot(self.p2[0] - self.p1[0], self.p2[1] - self.p1[1])

    @property
    def px_per_m(self) -> float:
        """Pixels per metre."""
        return self.px / self.length


@dataclass(frozen=True)
class Points:
    """Four pixel points (column, row) and their positions in the table's plane (metres)."""

    pixels: np.ndarray
    plane: np.ndarray


def _numbers(text: str, n: int, what: str) -> list[float]:
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != n:
        raise ValueError(f"{what} must be {n} comma-separated numbers, got {text!r}")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{what} must be finite numbers, got {text!r}")
    return vals


def parse_ruler(text: str) -> Ruler:
    """``X1,Y1,X2,Y2,LENGTH`` (pixel column, row of each end; LENGTH in metres, in [1e-6, 1e3]).

    Raises
    ------
    ValueError
        Not five finite numbers, a coordinate outside [0, 1e5], the ends closer than
        :data:`MIN_RULER_PX` pixels, or a length outside [1e-6, 1e3] m.
    """
    x1, y1, x2, y2, length = _numbers(text, 5, "--ruler X1,Y1,X2,Y2,LENGTH")
    if not all(0 <= v <= MAX_COORD for v in (x1, y1, x2, y2)):
        raise ValueError(f"--ruler: pixel coordinates must be in [0, {MAX_COORD:g}], got {text!r}")
    if not 1e-6 <= length <= 1e3:
        raise ValueError(f"--ruler: LENGTH must be in [1e-06, 1000] m, got {length:g}")
    r = Ruler((x1, y1), (x2, y2), length)
    if r.px < MIN_RULER_PX:
        raise ValueError(f"--ruler: the ends are {r.px:.1f} px apart; at least {MIN_RULER_PX:g} px are needed")
    return r


def parse_point(text: str) -> tuple[float, float, float, float]:
    """``C,R,X,Y``: pixel column and row, and the point's position in the table's plane (metres, abs(X) and abs(Y) at most 1e3)."""
    c, r, x, y = _numbers(text, 4, "--points C,R,X,Y")
    if not (0 <= c <= MAX_COORD and 0 <= r <= MAX_COORD):
        raise ValueError(f"--points: pixel coordinates must be in [0, {MAX_COORD:g}], got {text!r}")
    if not (abs(x) <= 1e3 and abs(y) <= 1e3):
        raise ValueError(f"--points: plane coordinates must be within 1000 m, got {text!r}")
    return c, r, x, y


def points_from(values: list[tuple[float, float, float, float]]) -> Points:
    """Four parsed points; no three of them on a line (in the photograph or in the plane).

    Raises
    ------
    ValueError
        Not four points, or three (nearly) collinear.
    """
    if len(values) != 4:
        raise ValueError(f"--points needs exactly 4 points C,R,X,Y, got {len(values)}")
    a = np.asarray(values, float)
    for cols, what, tol in ((slice(0, 2), "photograph", 100.0), (slice(2, 4), "table's plane", 0.0)):
        p = a[:, cols]
        scale = max(float(np.ptp(p, axis=0).max()), 1e-300)
        for i in range(4):
            q = np.delete(p, i, axis=0)
            a_, b_ = q[1] - q[0], q[2] - q[0]
            area = 0.5 * abs(a_[0] * b_[1] - a_[1] * b_[0])
            if area < max(tol, 0.01 * scale**2):
                raise ValueError(f"--points: three of the four points are (nearly) on one line in the {what}; "
                                 "give four corners of a quadrilateral")
    return Points(pixels=a[:, :2].copy(), plane=a[:, 2:].copy())


def check_in_frame(shape: tuple[int, int], ruler: Ruler | None, points: Points | None) -> None:
    """Refuse points outside the photograph (``shape`` = rows, columns)."""
    rows, cols = shape
    pts = []
    if ruler is not None:
        pts += [("--ruler", ruler.p1), ("--ruler", ruler.p2)]
    if points is not None:
        pts += [("--points", tuple(p)) for p in points.pixels]
    for flag, (c, r) in pts:
        if not (0 <= c <= cols - 1 and 0 <= r <= rows - 1):
            raise ValueError(f"{flag}: the point ({c:g}, {r:g}) is outside the photograph ({cols} columns x {rows} rows)")


def _homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The 3 x 3 homography taking four points ``src`` to ``dst`` (direct linear transform, normalised)."""
    def norm(p):
        c = p.mean(axis=0)
        s = math.sqrt(2) / max(float(np.mean(np.hypot(*(p - c).T))), 1e-300)
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])

    Ts, Td = norm(src), norm(dst)
    hs = np.c_[src, np.ones(4)] @ Ts.T
    hd = np.c_[dst, np.ones(4)] @ Td.T
    A = []
    for (x, y, _), (u, v, _) in zip(hs, hd):
        A.append([-x, -y, -1, 0, 0, 0, u * x, u * y, u])
        A.append([0, 0, 0, -x, -y, -1, v * x, v * y, v])
    H = np.linalg.svd(np.asarray(A))[2][-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ H @ Ts
    return H / H[2, 2]


def _apply(H: np.ndarray, p: np.ndarray) -> np.ndarray:
    q = np.c_[p, np.ones(len(p))] @ H.T
    return q[:, :2] / q[:, 2:3]


def _plane_to_centreline(points: Points, length_px: float, rows: int) -> np.ndarray:
    """Homography from the plane (metres) to the centreline's units (x = column / length, y up)."""
    H = _homography(points.plane, points.pixels)
    A = np.array([[1.0 / length_px, 0, 0], [0, -1.0 / length_px, (rows - 1) / length_px], [0, 0, 1]])
    return A @ H


def _factor(G0: np.ndarray, c0: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(M, h, s)``: G0 (plane metres -> centreline units) = W o S^-1 with W fixing c0, a pure stretch there.

    ``s`` is the scale of S^-1 (centreline units per metre) at the loop.
    """
    Gi = np.linalg.inv(G0)
    p0 = _apply(Gi, c0[None, :])[0]
    eps = 1e-6 * max(1.0, float(np.abs(p0).max()))
    J = np.column_stack([(_apply(G0, (p0 + d)[None, :])[0] - _apply(G0, (p0 - d)[None, :])[0]) / (2 * eps)
                         for d in (np.array([eps, 0.0]), np.array([0.0, eps]))])
    U, sv, Vt = np.linalg.svd(J)
    s = float(math.sqrt(sv[0] * sv[1]))
    R = U @ Vt  # the rotation (or reflection) of the similarity
    # S: centreline units -> plane metres, S(y) = p0 + R^T (y - c0) / s;  G = G0 o S fixes c0
    S = np.eye(3)
    S[:2, :2] = R.T / s
    S[:2, 2] = p0 - R.T @ c0 / s
    G = G0 @ S
    T = np.eye(3)
    T[:2, 2] = c0
    Ti = np.eye(3)
    Ti[:2, 2] = -c0
    K = Ti @ G @ T  # [[A, ~0], [g, d]]
    K = K / K[2, 2]
    return K[:2, :2].copy(), K[2, :2].copy(), s


def camera_from_points(cl, points: Points) -> tuple[Camera, float]:
    """The fixed camera the four points give, and the scale at the loop (centreline units per metre).

    Parameters
    ----------
    cl : Centreline
        The photograph's centreline (its length and shape set the units).
    points : Points

    Returns
    -------
    camera : Camera
        ``"fixed"``, with ``(M, h, c0)`` about the centreline's centroid.
    units_per_m : float
        Centreline units per metre of the table at the loop: L in metres is the fit's
        ``scale`` over it.
    """
    G0 = _plane_to_centreline(points, cl.length_px, cl.image_shape[0])
    c0 = np.array([float(np.mean(cl.x)), float(np.mean(cl.y))])
    M, h, s = _factor(G0, c0)
    return Camera("fixed", fixed=(M, h, c0)), s


def length_in_metres(result, cl, ruler: Ruler | None = None, points: Points | None = None,
                     rng_seed: int = 0) -> tuple[float, float]:
    """L in metres (and its standard error) from the fit and the ruler or the points.

    The fit's scale error (its ``log_scale``) and the points' (:data:`POINT_PX`, by
    propagation: 200 perturbed draws for the points, the ends' error for the ruler).
    """
    names = list(result.parameters)
    rel_fit = math.sqrt(max(result.covariance[names.index("log_scale"), names.index("log_scale")], 0.0)) \
        if "log_scale" in names and result.covariance is not None else 0.0
    if points is not None:
        _, s = camera_from_points(cl, points)
        L = result.scale / s
        rng = np.random.default_rng(rng_seed)
        draws = []
        for _ in range(200):
            moved = Points(points.pixels + POINT_PX * rng.standard_normal(points.pixels.shape), points.plane)
            draws.append(result.scale / camera_from_points(cl, moved)[1])
        rel_pts = float(np.std(draws) / L)
        return float(L), float(L * math.hypot(rel_fit, rel_pts))
    if ruler is not None:
        L = result.L_px / ruler.px_per_m
        rel_ruler = math.sqrt(2.0) * POINT_PX / ruler.px
        return float(L), float(L * math.hypot(rel_fit, rel_ruler))
    return math.nan, math.nan
