"""A second, deliberately different way to photograph a model loop (for the tests only).

Not :mod:`atl_ocp.images.render`: the strip's faces come from cubic splines of
the solution's own samples (not re-solved densely), the bands are filled by
PIL's polygon rasteriser on a grid ``supersample`` times finer and averaged
down, a tilted camera is a 3-D rotation of the table's plane and a pinhole
projection written out here (not the package's homography), the blur is a
defocus disk, a motion streak or a Gaussian, the noise grows with the light
(shot noise), and JPEG is PIL's encoder.
"""

from __future__ import annotations

import io

import numpy as np
from scipy import ndimage
from scipy.interpolate import CubicSpline


def _faces(field, tau, n=None):
    """Inner and outer faces of one strip field, from cubic splines of its samples."""
    s = np.asarray(field.s, float)
    keep = np.r_[True, np.diff(s) > 0]
    s = s[keep]
    xs, ys, ths = (CubicSpline(s, np.asarray(v, float)[keep]) for v in (field.x, field.y, field.theta))
    q = np.linspace(s[0], s[-1], n or max(400, 4 * s.size))
    x, y, th = xs(q), ys(q), ths(q)
    d1 = np.column_stack([np.cos(th), -np.sin(th)])
    mid = np.column_stack([x, y])
    return mid + 0.5 * tau * d1, mid - 0.5 * tau * d1


def _kernel(kind: str, size: float) -> np.ndarray:
    if kind == "disk":
        r = max(size, 0.5)
        k = int(np.ceil(r)) + 1
        yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
        # antialiased disk: fraction of each pixel inside radius r (4 x 4 sub-samples)
        sub = (np.arange(4) + 0.5) / 4 - 0.5
        inside = np.zeros(xx.shape)
        for a in sub:
            for b in sub:
                inside += (xx + a) ** 2 + (yy + b) ** 2 <= r * r
        ker = inside
    elif kind == "motion":
        k = int(np.ceil(size)) + 1
        ker = np.zeros((2 * k + 1, 2 * k + 1))
        t = np.linspace(-size, size, 64)
        ang = 0.6
        for u in t:
            ker[int(round(k + u * np.sin(ang))), int(round(k + u * np.cos(ang)))] += 1.0
    else:
        return None
    return ker / ker.sum()


def photograph(sol, px_per_L, *, overhang=0.0, rotation=0.0, mirror=False, tilt=0.0, tilt_direction=0.0,
               focal_px=None, blur=("gauss", 1.0), noise=0.02, jpeg=None, gradient=0.0, seed=0,
               supersample=6, dark=0.25, light=0.85, margin=25):
    """A grey photograph of ``sol`` (grey levels in [0, 1]) and the principal point and focal length used.

    ``tilt`` (degrees) turns the table's plane about the axis perpendicular to
    ``tilt_direction`` so that the side in that direction comes nearer the
    camera; ``focal_px`` defaults to 1.2 times the loop's extent.
    """
    from PIL import Image, ImageDraw

    rng = np.random.default_rng(seed)
    tau = float(sol.tau)
    k = int(supersample)
    # PIL fills every fine pixel its polygon's outline touches: half a fine pixel outside each face
    # (a square of side 10 drawn at k = 6 covers (10 + 1/6)^2); drawn that much thinner, the strip is tau thick
    tau_d = tau - 1.0 / (k * px_per_L)
    bands = [_faces(f, tau_d) for f in (sol.A, sol.B, sol.C)]
    if overhang > 0:
        th = float(sol.C.theta[-1])
        e = np.array([np.sin(th), np.cos(th)])
        d1 = np.array([np.cos(th), -np.sin(th)])
        root = np.array([sol.C.x[-1], sol.C.y[-1]]) - 0.02 * tau * e
        q = np.linspace(0.0, overhang + 0.02 * tau, 80)[:, None]
        mid = root + q * e
        bands.append((mid + 0.5 * tau_d * d1, mid - 0.5 * tau_d * d1))
    a = np.deg2rad(rotation)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ np.diag([-1.0 if mirror else 1.0, 1.0])
    pts = [(px_per_L * f_in @ R.T, px_per_L * f_out @ R.T) for f_in, f_out in bands]
    allp = np.vstack([np.vstack(p) for p in pts])
    centre = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
    extent = float(np.ptp(allp, axis=0).max())
    f_px = 1.2 * extent if focal_px is None else float(focal_px)
    if tilt:
        # the table's plane rotated in 3-D about the axis (in the plane) perpendicular to the tilt's
        # direction, at the distance where the untilted loop is seen at px_per_L, then projected
        t = np.deg2rad(tilt)
        u = np.array([np.cos(np.deg2rad(tilt_direction)), np.sin(np.deg2rad(tilt_direction)), 0.0])
        axis = np.cross([0.0, 0.0, 1.0], u)
        axis /= np.linalg.norm(axis)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        # Rodrigues, by -t: the side towards tilt_direction rises (+z, towards the camera)
        Rot = np.eye(3) - np.sin(t) * K + (1 - np.cos(t)) * K @ K

        def project(p):
            P = np.column_stack([p - centre, np.zeros(len(p))]) @ Rot.T
            depth = f_px - P[:, 2]  # the camera at height f_px (px units) above the plane's centre; +z towards it
            return f_px * P[:, :2] / depth[:, None] + centre

        pts = [(project(i), project(o)) for i, o in pts]
        allp = np.vstack([np.vstack(p) for p in pts])
    lo = allp.min(axis=0) - margin
    hi = allp.max(axis=0) + margin
    # keep the principal point (the loop's centre before the tilt) at the frame's centre
    half = np.maximum(centre - lo, hi - centre)
    cols, rows = int(np.ceil(2 * half[0])) + 1, int(np.ceil(2 * half[1])) + 1
    origin = centre - 0.5 * np.array([cols - 1, rows - 1])
    canvas = Image.new("L", (cols * k, rows * k), 0)
    draw = ImageDraw.Draw(canvas)
    for inner, outer in pts:
        for i in range(len(inner) - 1):
            quad = np.array([inner[i], inner[i + 1], outer[i + 1], outer[i]]) - origin
            # y up -> row down; pixel centres at (c, r) cover [c - 1/2, c + 1/2]
            xy = [((x + 0.5) * k, ((rows - 1) - y + 0.5) * k) for x, y in quad]
            draw.polygon(xy, fill=255)
    cover = np.asarray(canvas, float).reshape(rows, k, cols, k).mean(axis=(1, 3)) / 255.0
    img = light - (light - dark) * cover
    if gradient:
        yy, xx = np.mgrid[0:rows, 0:cols]
        img = img * (1 + gradient * (xx / max(cols - 1, 1) - 0.5))
    kind, size = blur
    ker = _kernel(kind, size)
    img = ndimage.gaussian_filter(img, size) if ker is None else ndimage.convolve(img, ker, mode="nearest")
    if noise:
        img = img + noise * np.sqrt(np.clip(img, 0, 1) / light) * rng.standard_normal(img.shape)
    img = np.clip(img, 0, 1)
    if jpeg:
        buf = io.BytesIO()
        Image.fromarray((img * 255 + 0.5).astype(np.uint8)).save(buf, format="JPEG", quality=int(jpeg))
        img = np.asarray(Image.open(io.BytesIO(buf.getvalue())), float) / 255.0
    pp = 0.5 * np.array([cols - 1, rows - 1])
    return img, pp, f_px
