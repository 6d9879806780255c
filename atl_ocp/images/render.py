"""Synthetic photographs of loops, for testing the image analysis against a known answer.

A loop is drawn as the union of the bands of its regions, each of thickness
``t`` about its centreline: A (inner layer of the overlap), B, C (outer layer,
lying on A) and optionally the overhang D, a straight band continuing C from
s = 1 along C's tangent there (peeled and unloaded, as in the model). The
bands are filled as polygons on a grid ``supersample`` times finer than the
image and averaged down, which antialiases the edges; then the picture is
optionally blurred, textured, made noisy and converted to colour.

The answer comes with the picture: the model's visible midline
(:func:`atl_ocp.images.reading.visible_midline` — A/C interface on the overlap, B's
centreline elsewhere) and the strip's own centreline A, B, C, D, both in
pixel coordinates.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from scipy import ndimage

from atl_ocp.images.compare import visible_midline

if TYPE_CHECKING:  # pragma: no cover
    from atl_ocp.solving.loop.solve import LoopSolution

__all__ = ["Rendered", "render_loop", "render_bands", "drawn_solution", "RENDER_CHORD_PX"]

#: Longest chord, in pixels, between the samples of a region drawn by :func:`render_loop`.
RENDER_CHORD_PX = 5.0
#: Most samples per region drawn.
MAX_SAMPLES = 20001
#: Bounds of what sets a picture's work and memory: its pixels (before supersampling), blurs and the seed.
MAX_PIXELS = 50_000_000
MAX_BLUR = 50.0
MAX_SUPERSAMPLE = 16
MAX_SEED = 2**63 - 1


def drawn_solution(solution, px_per_L: float):
    """``solution`` sampled as :func:`render_loop` draws it at ``px_per_L``: at least one sample per
    :data:`RENDER_CHORD_PX` pixels of each region (at most :data:`MAX_SAMPLES`), or as it is if it is
    sampled densely enough already. ``Rendered.midline_px`` is this solution's visible midline
    (:func:`atl_ocp.images.compare.visible_midline`), point for point.

    Parameters
    ----------
    solution : LoopSolution
        The loop.
    px_per_L : float
        Pixels per L.

    Returns
    -------
    LoopSolution
    """
    need = int(np.ceil(float(px_per_L) * max(solution.s1, solution.s2 - solution.s1, 1.0 - solution.s2)
                       / RENDER_CHORD_PX)) + 1
    if need > solution.samples:
        return dataclasses.replace(solution, samples=min(need, MAX_SAMPLES))
    return solution


@dataclass(frozen=True)
class Rendered:
    """A synthetic photograph and its true geometry.

    Parameters
    ----------
    image : ndarray, shape (rows, cols) or (rows, cols, 3)
        Grey levels (or RGB) in [0, 1].
    midline_px : ndarray, shape (n, 2)
        The true midline of the outline (what the photograph can show), in
        pixel (column, row) coordinates, ordered from the inner free end
        through the overlap then B. For :func:`render_ring`, the circle.
    strip_px : ndarray, shape (m, 2)
        The strip's own centreline A, B, C then D in pixel coordinates
        (empty for :func:`render_ring`).
    px_per_L : float
        Pixels per unit length of the model (per L).
    thickness_px : float
        Thickness of one layer in pixels.
    rotation : float
        Rotation in degrees (counter-clockwise on the displayed image).
    mirror : bool
        Drawn as the mirror image (the loop seen from the other side).
    matrix, offset : ndarray
        The placement: model (x, y) in L maps to ``p = matrix @ (x, y) +
        offset`` with y up, then to pixel (column, row) = (p_x, rows - 1 - p_y)
        (see :meth:`to_pixels`).
    tilt : tuple or None
        ``(M, h, c0)`` of the tilted camera's homography applied to ``p``
        (pixels, y up; :func:`~atl_ocp.images.camera.tilt_homography`), or
        None for a camera square onto the table.
    """

    image: np.ndarray = field(repr=False)
    midline_px: np.ndarray = field(repr=False)
    strip_px: np.ndarray = field(repr=False)
    px_per_L: float
    thickness_px: float
    rotation: float
    mirror: bool
    matrix: np.ndarray = field(repr=False, default_factory=lambda: np.full((2, 2), np.nan))
    offset: np.ndarray = field(repr=False, default_factory=lambda: np.full(2, np.nan))
    tilt: tuple | None = field(repr=False, default=None)

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """Map model points (n, 2) in units of L to pixel (column, row).

        Parameters
        ----------
        points : ndarray, shape (n, 2)
            Model (x, y) in units of L.

        Returns
        -------
        ndarray, shape (n, 2)
            Pixel coordinates (column, row). NaN for :func:`render_ring`,
            which has no model placement.
        """
        p = np.asarray(points, dtype=float) @ self.matrix.T + self.offset
        if self.tilt is not None:
            from atl_ocp.images.camera import warp as _warp

            p = _warp(p, *self.tilt)
        return np.column_stack([p[:, 0], (self.image.shape[0] - 1) - p[:, 1]])


def _faces(x: np.ndarray, y: np.ndarray, theta: np.ndarray, t: float) -> np.ndarray:
    """Polygon of a band: inner face forward, outer face back (d1 = (cos th, -sin th))."""
    c, s = np.cos(theta), -np.sin(theta)
    inner = np.column_stack([x + 0.5 * t * c, y + 0.5 * t * s])
    outer = np.column_stack([x - 0.5 * t * c, y - 0.5 * t * s])
    return np.vstack([inner, outer[::-1]])


def render_bands(
    polygons: Sequence[np.ndarray],
    shape: tuple[int, int],
    *,
    holes: Sequence[np.ndarray] = (),
    supersample: int = 4,
    foreground: float = 0.2,
    background: float = 0.8,
    blur: float = 0.0,
    noise: float = 0.0,
    texture: float = 0.0,
    colour: bool = False,
    seed: int | None = 0,
    edge: float = 0.0,
    edge_width: float = 1.0,
    gradient: float = 0.0,
    gradient_angle: float = 0.0,
    vignetting: float = 0.0,
    shadow: tuple[float, float] = (0.0, 0.0),
    shadow_depth: float = 0.0,
    shadow_blur: float = 2.0,
) -> np.ndarray:
    """Rasterise filled polygons (pixel (column, row) coordinates) into a photograph.

    Parameters
    ----------
    polygons : sequence of ndarray (k, 2)
        Closed polygons in pixel coordinates; the picture is their union.
        Each is filled whole, at a cost proportional to its bounding box
        times its number of vertices: pass long bands as many small pieces.
    shape : (rows, cols)
        Size of the image in pixels.
    holes : sequence of ndarray (k, 2)
        Polygons cut out of that union afterwards.
    supersample : int
        Sub-pixels per pixel along each axis (antialiasing).
    foreground, background : float
        Grey levels of the strip and the table.
    blur : float
        Gaussian blur (optics), in pixels.
    noise : float
        Standard deviation of white noise added per pixel.
    texture : float
        Amplitude (standard deviation) of a smooth random background texture
        (correlation length 6 pixels), drawn only on the table.
    colour : bool
        Return an RGB image (a tinted strip on a tinted table).
    seed : int or None
        Random seed of the noise and texture.
    edge : float
        Grey-level offset of a line drawn along the outline of the union
        (negative: dark, positive: bright), a Gaussian profile of standard
        deviation ``edge_width`` pixels centred on the outline. With
        ``foreground`` near ``background`` this is a translucent strip, seen
        mainly by its edges.
    edge_width : float
        Standard deviation of that line's profile, in pixels.
    gradient : float
        Illumination gradient: the light is multiplied by ``1 + gradient * p``
        with ``p`` from -1/2 to 1/2 across the frame along ``gradient_angle``
        (degrees, counter-clockwise from the +x axis, y up on the display).
    vignetting : float
        The light is multiplied by ``1 - vignetting * rho^2``, ``rho`` the
        distance from the frame's centre over half its diagonal.
    shadow : (float, float)
        Offset (columns, rows) in pixels of the strip's cast shadow.
    shadow_depth : float
        Fraction of light the shadow removes from the table (0: no shadow).
    shadow_blur : float
        Gaussian softening of the shadow's edge, in pixels.

    Defaults draw none of these (the picture is unchanged).

    Returns
    -------
    ndarray, shape (rows, cols) or (rows, cols, 3)
        Grey levels (or RGB with ``colour``) in [0, 1].
    """
    from skimage.draw import polygon as fill_polygon

    rows, cols = int(shape[0]), int(shape[1])
    k = int(supersample)
    if not (rows >= 1 and cols >= 1 and rows * cols <= MAX_PIXELS):
        raise ValueError(f"shape must be at least 1 x 1 and at most {MAX_PIXELS:.0e} pixels, got {rows} x {cols}")
    if not 1 <= k <= MAX_SUPERSAMPLE:
        raise ValueError(f"supersample must be in [1, {MAX_SUPERSAMPLE}], got {supersample!r}")
    for name, v in (("blur", blur), ("shadow_blur", shadow_blur), ("edge_width", edge_width)):
        if not (np.isfinite(v) and 0.0 <= v <= MAX_BLUR):  # a Gaussian's work grows with its width
            raise ValueError(f"{name} must be in [0, {MAX_BLUR:g}] pixels, got {v!r}")
    if seed is not None and not (isinstance(seed, (int, np.integer)) and 0 <= seed <= MAX_SEED):
        raise ValueError(f"seed must be None or an integer in [0, 2**63 - 1], got {seed!r}")
    fine_mask = np.zeros((rows * k, cols * k), dtype=bool)

    def paint(poly: np.ndarray, value: bool) -> None:
        # pixel (c, r) covers [c - 1/2, c + 1/2]; its sub-pixel centres sit at c + (i + 1/2)/k - 1/2
        q = (np.asarray(poly, dtype=float) + 0.5) * k - 0.5
        rr, cc = fill_polygon(q[:, 1], q[:, 0], fine_mask.shape)
        fine_mask[rr, cc] = value

    for poly in polygons:
        paint(poly, True)
    for poly in holes:
        paint(poly, False)
    cover = fine_mask.reshape(rows, k, cols, k).mean(axis=(1, 3))
    rng = np.random.default_rng(seed)
    table = np.full((rows, cols), float(background))
    if texture > 0:
        field_ = ndimage.gaussian_filter(rng.standard_normal((rows, cols)), 6.0)
        table += texture * field_ / field_.std()
    if shadow_depth > 0:
        cast = ndimage.shift(cover, (float(shadow[1]), float(shadow[0])), order=1, mode="constant")
        if shadow_blur > 0:
            cast = ndimage.gaussian_filter(cast, shadow_blur)
        table = table * (1.0 - float(shadow_depth) * cast)
    img = cover * foreground + (1.0 - cover) * table
    if edge != 0:
        # signed distance to the outline on the fine grid (in pixels), line profile averaged down
        d_in = ndimage.distance_transform_edt(fine_mask)
        d_out = ndimage.distance_transform_edt(~fine_mask)
        sd = (np.where(fine_mask, d_in - 0.5, 0.5 - d_out)) / k
        line = np.exp(-0.5 * (sd / float(edge_width)) ** 2)
        img = img + float(edge) * line.reshape(rows, k, cols, k).mean(axis=(1, 3))
    if gradient != 0 or vignetting != 0:
        yy, xx = np.mgrid[0:rows, 0:cols].astype(float)
        xc, yc = xx - (cols - 1) / 2, (rows - 1) / 2 - yy  # y up
        a = np.deg2rad(gradient_angle)
        proj = xc * np.cos(a) + yc * np.sin(a)
        span = np.ptp(proj) if np.ptp(proj) > 0 else 1.0
        light = (1.0 + float(gradient) * proj / span) * (1.0 - float(vignetting) * (xc**2 + yc**2) / (xc**2 + yc**2).max())
        img = img * light
    if blur > 0:
        img = ndimage.gaussian_filter(img, blur)
    if noise > 0:
        img = img + noise * rng.standard_normal(img.shape)
    img = np.clip(img, 0.0, 1.0)
    if colour:
        tint = np.array([1.0, 0.85, 0.7])
        img = np.clip(img[..., None] * tint[None, None, :] + 0.1 * (1 - tint), 0.0, 1.0)
    return img


def _quads(poly: np.ndarray) -> list[np.ndarray]:
    """Split a band polygon (n points forward, n back) into quadrilaterals.

    Filling many small pieces keeps the rasteriser's cost proportional to
    the band's area.
    """
    n = poly.shape[0] // 2
    inner, outer = poly[:n], poly[n:][::-1]
    return [np.array([inner[i], inner[i + 1], outer[i + 1], outer[i]]) for i in range(n - 1)]


class _Placement:
    """Model (x, y) in L -> pixel (column, row): rotate, mirror, scale, shift."""

    def __init__(self, px_per_L: float, rotation: float, mirror: bool):
        a = np.deg2rad(rotation)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        F = np.diag([-1.0, 1.0]) if mirror else np.eye(2)
        self.M = px_per_L * R @ F
        self.offset = np.zeros(2)
        self.rows = 0

    def fit(self, points: np.ndarray, margin: float, position: tuple[float, float], shape: tuple[int, int] | None):
        p = points @ self.M.T
        lo, hi = p.min(axis=0), p.max(axis=0)
        if shape is None:
            size = hi - lo + 2 * margin
            shape = (int(np.ceil(size[1])), int(np.ceil(size[0])))
        rows, cols = shape
        free = np.array([cols, rows]) - (hi - lo)
        if np.any(free < 0):
            raise ValueError(f"the loop ({hi[0] - lo[0]:.0f} x {hi[1] - lo[1]:.0f} px) does not fit in a {rows} x {cols} image")
        fx, fy = position
        self.offset = np.array([free[0] * fx, free[1] * fy]) - lo
        self.rows = rows
        return shape

    def __call__(self, points: np.ndarray) -> np.ndarray:
        p = points @ self.M.T + self.offset
        return np.column_stack([p[:, 0], (self.rows - 1) - p[:, 1]])  # y up -> row down


def render_loop(
    solution: LoopSolution,
    *,
    px_per_L: float = 1500.0,
    thickness: float | None = None,
    overhang: float = 0.0,
    rotation: float = 0.0,
    mirror: bool = False,
    shape: tuple[int, int] | None = None,
    position: tuple[float, float] = (0.5, 0.5),
    margin: float = 20.0,
    tilt: float = 0.0,
    tilt_direction: float = 0.0,
    focal_px: float | None = None,
    **photo: Any,
) -> Rendered:
    """Draw a :class:`~atl_ocp.solving.loop.solve.LoopSolution` as a synthetic photograph.

    Parameters
    ----------
    solution : LoopSolution
        The loop to draw (its sampled fields of A, B and C).
    px_per_L : float
        Pixels per L (strip length).
    thickness : float, optional
        Drawn thickness in units of L; default ``solution.tau`` (must then
        be positive). A different value draws bands that are thicker or
        thinner than the model's layer spacing (useful for ``tau = 0``).
    overhang : float
        Length of the overhang D in units of L (0 for none): a straight band
        continuing C from s = 1 along its tangent.
    rotation : float
        Rotation in degrees, counter-clockwise on the displayed image.
    mirror : bool
        Draw the mirror image (the loop photographed from the other side).
    shape : (rows, cols), optional
        Image size; default the loop's bounding box plus ``margin``.
    position : (float, float)
        Where the loop sits in the free space of the frame, 0..1 along x
        (left to right) and y (bottom to top).
    margin : float
        Margin in pixels when ``shape`` is not given.
    tilt : float
        Tilt of the table's plane in degrees, in [0, 60): a pinhole camera of
        focal length ``focal_px`` whose principal point is the frame's centre
        sees the loop placed as above through the homography of
        :func:`~atl_ocp.images.camera.tilt_homography` (the near side
        larger, the far side smaller; the loop foreshortened by about cos(tilt)
        across the tilt's axis). A frame of automatic size grows about its
        centre to hold the tilted loop.
    tilt_direction : float
        Direction of the near side in degrees, counter-clockwise from +x
        (y up on the display).
    focal_px : float, optional
        Focal length in pixels; default 1.2 times the larger side of the frame
        before the tilt (a normal lens).
    **photo
        Passed to :func:`render_bands`: ``supersample, foreground,
        background, blur, noise, texture, colour, seed`` and the photographic
        conditions ``edge, edge_width`` (translucent strip), ``gradient,
        gradient_angle, vignetting`` (uneven light), ``shadow, shadow_depth,
        shadow_blur`` (cast shadow).

    Returns
    -------
    Rendered
        The picture with its true midline, strip centreline and placement.

    Raises
    ------
    ValueError
        If the drawn thickness is not positive, ``overhang`` is negative,
        or the loop does not fit in ``shape``.
    """
    t = float(solution.tau if thickness is None else thickness)
    if not (np.isfinite(t) and t > 0):
        raise ValueError(f"thickness must be > 0 (got {t}); pass thickness= for a zero-thickness solution")
    if not (np.isfinite(overhang) and overhang >= 0):
        raise ValueError(f"overhang must be >= 0, got {overhang}")
    # sample the loop densely enough that the polygons' chords between samples (5 px at most) leave
    # little sag (0.004 px on average on a radius of 400 px): at the 201 default samples a chord of B is ~10 px
    # long at 3000 px per L and sags by ~0.02 px on average, which biased a fitted delta by -3e-5 and the
    # overhang by +4e-5 L. Each piece costs the rasteriser about its bounding box, so finer is slower.
    solution = drawn_solution(solution, px_per_L)
    A, B, C = solution.A, solution.B, solution.C
    bands = [_faces(A.x, A.y, A.theta, t), _faces(B.x, B.y, B.theta, t), _faces(C.x, C.y, C.theta, t)]
    # short joint pieces across s1 and s2 so that no seam is left between bands
    for (f1, f2) in ((A, B), (B, C)):
        x = np.r_[f1.x[-3:], f2.x[1:3]]
        y = np.r_[f1.y[-3:], f2.y[1:3]]
        th = np.r_[f1.theta[-3:], f2.theta[1:3]]
        bands.append(_faces(x, y, th, t))
    strip = [np.column_stack([A.x, A.y]), np.column_stack([B.x[1:], B.y[1:]]), np.column_stack([C.x[1:], C.y[1:]])]
    if overhang > 0:
        th = C.theta[-1]
        q = np.linspace(0.0, overhang, 50)
        dx, dy = C.x[-1] + q * np.sin(th), C.y[-1] + q * np.cos(th)
        # start a little inside C so that the seam at s = 1 is covered
        x = np.r_[C.x[-3:-1], dx]
        y = np.r_[C.y[-3:-1], dy]
        bands.append(_faces(x, y, np.r_[C.theta[-3:-1], np.full(q.size, th)], t))
        strip.append(np.column_stack([dx[1:], dy[1:]]))
    if not (np.isfinite(tilt) and 0.0 <= tilt < 60.0):
        raise ValueError(f"tilt must be in [0, 60) degrees, got {tilt}")
    if focal_px is not None and not (np.isfinite(focal_px) and focal_px > 0):
        raise ValueError(f"focal_px must be a positive number of pixels, got {focal_px}")
    place = _Placement(px_per_L, rotation, mirror)
    auto = shape is None
    shape = place.fit(np.vstack(bands), margin, position, shape)
    homography = None
    if tilt > 0:
        from atl_ocp.images.camera import tilt_homography, warp as _warp

        rows, cols = shape
        f_px = 1.2 * max(rows, cols) if focal_px is None else float(focal_px)
        a = np.deg2rad(tilt_direction)
        theta = np.deg2rad(tilt) * np.array([np.cos(a), np.sin(a)])
        centre = np.array([0.5 * (cols - 1), 0.5 * (rows - 1)])
        M, h, _ = tilt_homography(theta, f_px, centre)
        up = np.vstack(bands) @ place.M.T + place.offset
        warped = _warp(up, M, h, centre)
        if auto:  # grow the frame about its centre (the principal point stays the centre)
            half = np.max(np.abs(warped - centre), axis=0) + margin
            new_shape = (int(2 * np.ceil(half[1]) + 1), int(2 * np.ceil(half[0]) + 1))
        else:
            new_shape = shape
            lo, hi = warped.min(axis=0), warped.max(axis=0)
            if np.any(lo < 0) or hi[0] > cols - 1 or hi[1] > rows - 1:
                raise ValueError(f"the tilted loop does not fit in a {rows} x {cols} image")
        shift = np.array([0.5 * (new_shape[1] - 1), 0.5 * (new_shape[0] - 1)]) - centre
        place.offset = place.offset + shift
        place.rows = new_shape[0]
        homography = (M, h, centre + shift)
        shape = new_shape

    def to_px(points: np.ndarray) -> np.ndarray:
        if homography is None:
            return place(points)
        from atl_ocp.images.camera import warp as _warp

        p = _warp(points @ place.M.T + place.offset, *homography)
        return np.column_stack([p[:, 0], (place.rows - 1) - p[:, 1]])

    polys = [quad for b in bands for quad in _quads(to_px(b))]
    img = render_bands(polys, shape, **photo)
    vm = visible_midline(solution)
    return Rendered(
        image=img, midline_px=to_px(np.column_stack([vm.x, vm.y])), strip_px=to_px(np.vstack(strip)),
        px_per_L=float(px_per_L), thickness_px=float(t * px_per_L), rotation=float(rotation), mirror=bool(mirror),
        matrix=place.M.copy(), offset=place.offset.copy(), tilt=homography,
    )
