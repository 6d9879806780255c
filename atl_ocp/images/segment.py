"""Loading a photograph and separating the loop from the table (threshold and edge routes).

See :mod:`atl_ocp.images.reading` for the pipeline these steps belong to.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy import ndimage

from atl_ocp.images.errors import ImageError

__all__ = ["ImageError", "load_image"]


def load_image(source: str | os.PathLike | np.ndarray) -> np.ndarray:
    """Grey levels in [0, 1] of an image file (PNG, JPEG, TIFF) or array.

    Parameters
    ----------
    source : path or ndarray
        Image file, or an array (grey, RGB or RGBA; integer, boolean or
        float values).

    Returns
    -------
    ndarray, shape (rows, cols)
        Grey levels as floats (colour converted by luminance).

    Raises
    ------
    ImageError
        The file does not exist or cannot be decoded, or the array is not an
        image (2-D grey, or 3-D with 3 or 4 channels, finite values).
    """
    from skimage import color, util

    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if path.is_dir():
            raise ImageError(f"cannot read image {path}: it is a directory, not an image file")
        if not path.is_file():
            raise ImageError(f"cannot read image {path}: no such file")
        try:
            import warnings

            from skimage import io as skio

            with warnings.catch_warnings():  # decoders warn while guessing the format of junk
                warnings.simplefilter("ignore")
                data = skio.imread(str(path))
        except Exception as exc:  # noqa: BLE001 - every decoder error means "unreadable"
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ImageError(f"cannot read image {path}: not a readable PNG, JPEG or TIFF file ({reason})") from None
        name = str(path)
    else:
        data, name = np.asarray(source), "array"
    if data.dtype == object or data.size == 0:
        raise ImageError(f"cannot read image {name}: not an image")
    if data.ndim == 3 and data.shape[2] in (3, 4) and data.shape[0] > 4:
        if data.dtype.kind == "f" and not np.all(np.isfinite(data)):
            raise ImageError(f"image {name} has non-finite values")
        rgb = data[..., :3]
        grey = color.rgb2gray(util.img_as_float(rgb) if rgb.dtype.kind != "f" else rgb.astype(float))
    elif data.ndim == 3 and data.shape[2] == 1:
        grey = data[..., 0]
    elif data.ndim == 2:
        grey = data
    else:
        raise ImageError(f"image {name} has shape {data.shape}: expected a grey (rows, cols) or colour (rows, cols, 3 or 4) image")
    if grey.dtype.kind in "ui" or grey.dtype == bool:
        grey = util.img_as_float(grey)
    grey = np.asarray(grey, dtype=float)
    if not np.all(np.isfinite(grey)):
        raise ImageError(f"image {name} has non-finite values")
    if min(grey.shape) < 16:
        raise ImageError(f"image {name} is {grey.shape[0]} x {grey.shape[1]} pixels: too small to hold a loop")
    return grey


def _otsu_effectiveness(g: np.ndarray) -> tuple[float, np.ndarray]:
    """Otsu's effectiveness (between-class over total variance) and the mask above the threshold.

    2/pi for pure Gaussian noise, near 1 for an object on a uniform background.
    """
    from skimage.filters import threshold_otsu

    var = float(g.var())
    if var <= 0:
        return 0.0, np.zeros(g.shape, dtype=bool)
    mask = g > threshold_otsu(g)
    p = mask.mean()
    between = p * (1 - p) * (g[mask].mean() - g[~mask].mean()) ** 2 if 0 < p < 1 else 0.0
    return float(between / var), mask


def _background(g: np.ndarray, degree: int = 4, iterations: int = 8) -> np.ndarray:
    """Smooth illumination of the table: a polynomial of degree ``degree`` in x, y fitted to the table.

    A loop fills much of its frame, at scales a smooth surface can follow, so the
    surface is fitted to the table's pixels only: first the class of Otsu's
    threshold that holds most of the frame's border, then, iterating, the pixels
    whose departure from the surface is less than half the strip's (and more
    than a pixel away from the strip). The first two fits are of degree 2,
    which extrapolates tamely over table misclassified at the start. Fitted on
    a grid of about 150 x 150 pixels.
    """
    from skimage.filters import threshold_otsu

    rows, cols = g.shape
    stride = max(1, int(min(rows, cols) // 150))
    sub = g[::stride, ::stride]
    rr, cc = np.mgrid[0:rows:stride, 0:cols:stride]
    y, x = 2.0 * rr.ravel() / max(rows - 1, 1) - 1.0, 2.0 * cc.ravel() / max(cols - 1, 1) - 1.0
    v = sub.ravel()

    def design(deg):
        return [(i, j) for i in range(deg + 1) for j in range(deg + 1 - i)]

    mask = sub > threshold_otsu(sub) if np.ptp(sub) > 0 else np.zeros(sub.shape, dtype=bool)
    border = np.r_[mask[0, :], mask[-1, :], mask[:, 0], mask[:, -1]]
    table = ~mask if border.mean() <= 0.5 else mask
    keep = (table & ~ndimage.binary_dilation(~table)).ravel()
    coef, powers = None, design(2)
    for it in range(iterations):
        powers = design(2 if it < 2 else degree)
        X = np.column_stack([x**i * y**j for i, j in powers])
        if keep.sum() < 2 * len(powers):
            break
        coef = np.linalg.lstsq(X[keep], v[keep], rcond=None)[0]
        res = (v - X @ coef).reshape(sub.shape)
        strip = float(np.median(res[~keep.reshape(sub.shape)])) if (~keep).any() else 0.0
        if strip == 0.0:
            break
        table = np.abs(res) < 0.5 * abs(strip)
        new = (table & ~ndimage.binary_dilation(~table)).ravel()
        if np.array_equal(new, keep) and it >= 2:
            break
        keep = new
    if coef is None:
        return np.full(g.shape, float(np.median(g)))
    ys = 2.0 * np.arange(rows) / max(rows - 1, 1) - 1.0
    xs = 2.0 * np.arange(cols) / max(cols - 1, 1) - 1.0
    out = np.zeros((rows, cols))
    for (i, j), a in zip(powers, coef):
        out += a * np.outer(ys**j, xs**i)
    return out


def _flatten(g: np.ndarray) -> list[tuple[np.ndarray, str]]:
    """The image and its illumination-flattened versions, best separated first.

    Candidates: the image; divided by the fitted table light
    (:func:`_background`; multiplicative light: vignetting, a lamp to one
    side); minus it. Both flattened versions are brought back to the table's
    median level. They are ordered by Otsu's effectiveness, a flattened
    version going before the image only if it raises it by more than 0.01, so
    an evenly lit photograph is read as it is. (Effectiveness alone cannot
    decide: a strong gradient of light is itself split well by a threshold;
    hence every version is tried in turn.)
    """
    eff, _ = _otsu_effectiveness(g)
    bg = _background(g)
    level = float(np.median(bg))
    flat = [(g - bg + level, "subtract")]
    if bg.min() > 0.05 * max(np.abs(bg).max(), 1e-12):
        flat.insert(0, (g / bg * level, "divide"))
    scored = [(_otsu_effectiveness(c)[0] - 0.01, i, c, name) for i, (c, name) in enumerate(flat)]
    scored.append((eff, len(flat), g, "none"))
    scored.sort(key=lambda e: (-e[0], e[1]))
    return [(c, name) for _, _, c, name in scored]


def _segment(grey: np.ndarray, sigma: float, name: str):
    """Object mask, hole mask, normalised levels (object = 1, background = 0).

    The threshold route (:func:`_segment_threshold`) on each of the image's
    versions from :func:`_flatten`, best separated first; if none gives a
    single ring with one hole, the edge route (:func:`_segment_edges`) on the
    flattened image (divided by the table's light where that is defined),
    then on the image itself. If all fail, the threshold route's error on the
    best-separated version is raised.
    """
    g = ndimage.gaussian_filter(grey, sigma) if sigma > 0 else grey
    if np.ptp(g) < 1e-6:
        raise ImageError(f"no loop in image {name}: the image is uniform")
    versions = _flatten(g)
    first: ImageError | None = None
    for version, _ in versions:
        try:
            return _segment_threshold(version, name)
        except ImageError as exc:
            first = first or exc
    by_name = {how: v for v, how in versions}
    for how in ("divide", "subtract", "none"):
        if how in by_name:
            try:
                return _segment_edges(by_name[how], max(sigma, 1.0), name)
            except ImageError:
                pass
    assert first is not None
    raise first


def _threshold_masks(g: np.ndarray, mask: np.ndarray) -> list[np.ndarray]:
    """Candidate object masks: Otsu's, then the classes of a three-level (multi-Otsu) split.

    The object's side (darker or lighter than the table) is Otsu's class that holds less of the
    frame's border. A shadow darker than the strip, or a dark table edge, takes the darkest class to
    itself: then the strip is the middle class, or the middle and the darkest together.
    """
    from skimage.filters import threshold_multiotsu

    masks = [mask]
    try:
        t1, t2 = threshold_multiotsu(g, classes=3)
    except ValueError:  # too few grey levels for three classes
        return masks
    dark = g[mask].mean() < g[~mask].mean()
    if dark:
        masks += [g < t2, g < t1, (g >= t1) & (g < t2)]
    else:
        masks += [g > t1, g > t2, (g > t1) & (g <= t2)]
    return [m for m in masks if m.any()]


def _segment_threshold(g: np.ndarray, name: str, multilevel: bool = True):
    """Threshold route: object mask, hole mask, normalised levels.

    The object is chosen by its shape (:func:`atl_ocp.images.band.choose`): the
    band among the components of Otsu's mask, or (``multilevel``) of a
    three-level split's classes (:func:`_threshold_masks`), not the darkest or
    largest one.
    """
    from atl_ocp.images.band import choose

    eff, mask = _otsu_effectiveness(g)
    if eff < 0.75:
        raise ImageError(f"no loop in image {name}: nothing stands out from the background")
    border = np.r_[mask[0, :], mask[-1, :], mask[:, 0], mask[:, -1]]
    if border.mean() > 0.5:
        mask = ~mask
    min_area = max(50, 1e-4 * mask.size)
    table_level = float(np.median(np.r_[g[0, :], g[-1, :], g[:, 0], g[:, -1]]))
    band, chosen = choose(_threshold_masks(g, mask) if multilevel else [mask], name, min_area, g, table_level)
    obj, filled, hole = band.obj, band.filled, band.hole
    # the table's level beside the strip (and in its hole), not over the whole frame: a shadow or a
    # table's edge elsewhere is neither table nor strip
    near = ndimage.binary_dilation(filled, iterations=max(3, int(band.width_px)))
    table = (near & ~filled) | (hole & ~ndimage.binary_dilation(obj, iterations=2))
    if not table.any():
        table = ~chosen
    fg, bg = np.median(g[obj]), np.median(g[table])
    f = (g - bg) / (fg - bg)
    # whatever else is dark (a shadow, clutter) is not traced: below half level more than 3 px off the object
    f = np.where(ndimage.binary_dilation(filled, iterations=3), f, np.minimum(f, 0.25))
    # small holes are inside the strip (a highlight, or a translucent strip's interior boxed in by
    # its edge lines and end faces): strip, so that no boundary is traced around them
    f = np.where(filled & ~obj & ~hole, 1.0, f)
    return f, obj, filled, hole


def _segment_edges(g: np.ndarray, sigma: float, name: str, close_radius: int = 2):
    """Edge route, as the paper's ``EdgeDetect``: a strip drawn mainly by its edges.

    Canny's edges of the image smoothed by ``sigma`` (hysteresis thresholds 5
    and 2.5 times the median gradient, i.e. above the table's noise and
    texture), gaps up to ``2 close_radius`` pixels closed morphologically. The
    regions between the edges are labelled: those reaching the frame are the
    table, the rest filled is the object; its hole is the largest simply
    connected region inside (the strip's own interior is a ring, or pieces of
    one, no wider than the strip). The object is the filled outline minus the
    hole. Its boundaries are traced, with sub-pixel accuracy, where the
    contrast from the table falls to half the edge lines' peak on their
    flanks towards the table and the hole: on both faces alike, outside the
    line's centre by about its half width, an offset that cancels in the
    centreline (the midpoint) and adds to the thickness.
    """
    from skimage.feature import canny
    from skimage.measure import label
    from skimage.morphology import disk

    gm = ndimage.gaussian_gradient_magnitude(g, sigma)
    med = float(np.median(gm))
    high = max(5.0 * med, 0.02 * float(np.ptp(g)) / sigma)
    low = 0.5 * high
    q_low, q_high = float(np.mean(gm < low)), float(np.mean(gm < high))
    if q_high >= 1.0 or q_high <= 0.5:
        raise ImageError(f"no loop in image {name}: no edges stand out")
    edges = canny(g, sigma=sigma, low_threshold=min(q_low, q_high), high_threshold=q_high, use_quantiles=True)
    edges = ndimage.binary_closing(np.pad(edges, close_radius + 1), disk(close_radius))[
        close_radius + 1:-close_radius - 1, close_radius + 1:-close_radius - 1] | edges
    regions, _ = ndimage.label(~edges)
    frame = np.unique(np.r_[regions[0, :], regions[-1, :], regions[:, 0], regions[:, -1]])
    table = np.isin(regions, frame[frame > 0])
    filled_all = ndimage.binary_fill_holes(~table)
    labels = label(filled_all, connectivity=2)
    areas = np.bincount(labels.ravel())
    areas[0] = 0
    min_area = max(50, 1e-4 * g.size)
    if areas.max() < min_area:
        raise ImageError(f"no loop in image {name}: no object larger than {min_area:.0f} pixels")
    biggest = int(np.argmax(areas))
    significant = np.flatnonzero(areas >= max(min_area, 0.05 * areas[biggest]))
    if significant.size > 1:
        raise ImageError(f"image {name} shows {significant.size} separate objects: expected exactly one loop")
    filled = labels == biggest
    if filled[0, :].any() or filled[-1, :].any() or filled[:, 0].any() or filled[:, -1].any():
        raise ImageError(f"the object in image {name} touches the edge of the frame: the whole loop must be in the picture")
    inside = np.where(filled & ~edges & ~table, regions, 0)
    ids = np.flatnonzero(np.bincount(inside.ravel()))
    ids = ids[ids > 0]
    candidates = []  # (area, width, id) of simply connected regions
    for i in ids:
        sl = ndimage.find_objects((inside == i).astype(np.int8))[0]
        comp = inside[sl] == i
        area = int(comp.sum())
        if area < 20 or ndimage.binary_fill_holes(comp).sum() > 1.01 * area:
            continue
        width = float(ndimage.distance_transform_edt(np.pad(comp, 1)).max())
        candidates.append((area, width, i))
    if not candidates:
        raise ImageError(f"no loop in image {name}: the object has no hole (a loop is a closed ring)")
    area, width, hid = max(candidates)
    if area < max(20, 0.01 * filled.sum()):
        raise ImageError(f"no loop in image {name}: the object has no hole (a loop is a closed ring)")
    if any(a >= 0.1 * area and w >= 0.5 * width for a, w, i in candidates if i != hid):
        raise ImageError(f"image {name}: the object has several holes; expected one loop (one ring)")
    hole = regions == hid
    ring = filled & ~hole
    # a strip has two faces: the hole's rim must lie well inside the outline (not on one edge line)
    rim = hole & ~ndimage.binary_erosion(hole)
    gap = ndimage.distance_transform_edt(filled)[rim]
    if np.median(gap) < 2 * close_radius + 3:
        raise ImageError(f"no loop in image {name}: the object has no hole (a loop is a closed ring)")
    # Sub-pixel faces: the half level of the edge lines' contrast |g - table| on their flanks
    # towards the table and the hole (the strip's core, two pixels in from the edges found, is
    # set to 1 so that only those flanks cross the half level).
    # Both levels are local, so that light left uneven by the flattening shifts neither face:
    # the table's level is its mean within ~10 px (over table and hole pixels off the strip),
    # the lines' peak the largest contrast within the closing's reach (at least half the median
    # peak along the outline, so that the table's own noise never reaches the half level).
    a = ndimage.gaussian_filter(g, sigma)
    bare = (table | hole) & ~ndimage.binary_dilation(ring, iterations=2)
    num = ndimage.gaussian_filter(np.where(bare, a, 0.0), 10.0)
    den = ndimage.gaussian_filter(bare.astype(float), 10.0)
    table_level = np.where(den > 1e-3, num / np.maximum(den, 1e-3), float(np.median(a[bare])) if bare.any() else 0.0)
    contrast = np.abs(a - table_level)
    outer_rim = ring & ndimage.binary_dilation(table)
    peak = ndimage.maximum_filter(contrast, size=2 * close_radius + 3)
    depth = float(np.median(peak[outer_rim])) if outer_rim.any() else 0.0
    if depth > 0:
        core = ndimage.binary_erosion(ring, iterations=2)
        f = np.where(core, 1.0, np.clip(contrast / np.maximum(peak, 0.5 * depth), 0.0, 1.0))
    else:  # pragma: no cover - an outline always has contrast
        f = ndimage.gaussian_filter(ring.astype(float), 0.7)
    return f, ring, filled, hole
