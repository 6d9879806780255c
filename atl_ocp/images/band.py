"""What a strip looks like: choosing the loop among a photograph's objects by its shape, not its darkness.

A threshold separates whatever is darker (or lighter) than the table: the
strip, but also a shadow, a table's edge, a stain or the grain of wood. The
loop is the object that is a *band*: a closed ring (one hole) of
near-constant width, with one part (the overlap) about twice as wide, lying
wholly inside the frame. :func:`describe` measures these on one connected
component of a mask; :func:`choose` keeps the best band among the
components of several masks (thresholds), or says what it saw instead.

Width along the ring
--------------------
The medial axis (:func:`skimage.morphology.skeletonize`) of a band runs
along its middle; twice the distance transform there is the local width. On
a loop, nearly all of the axis has the single layer's width ``w`` or, on the
overlap, ``2 w`` (the overhang is a band of width ``w`` too). The
*uniformity* is the smaller of two fractions within ``[BAND_LOW w, BAND_HIGH
w]`` of the axis's median width ``w``: of the axis's points (a shadow's long,
varying outline fails), and of the object's pixels, each given the width of
its nearest point of the axis (a blob on the ring, whose axis is short but
whose area is not, fails). Short spurs of the axis near corners fall outside,
a few per cent. A band is also long: its axis at least three widths. The
ratio of twice the area to the perimeter (outer plus hole's), which is the
mean width of a band, is the second clue: it must agree with the axis's widths.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

__all__ = ["Band", "describe", "choose", "BAND_UNIFORMITY", "BAND_LOW", "BAND_HIGH"]

#: Fraction of the area whose width must be within [BAND_LOW, BAND_HIGH] of its median for a band.
BAND_UNIFORMITY = 0.75
#: Widths counted as the band's: from the single layer's (down to corners' spurs) to the overlap's.
BAND_LOW, BAND_HIGH = 0.4, 2.7


@dataclass(frozen=True)
class Band:
    """One connected object of a mask and what its shape says.

    Parameters
    ----------
    obj, filled, hole : ndarray of bool
        The object, it with its holes filled, and its largest hole (full frame).
    area : int
        Pixels of the object.
    is_band : bool
        A closed band of near-constant width inside the frame: a loop's shape.
    uniformity : float
        Fraction of its area within [BAND_LOW, BAND_HIGH] of the median width (along its medial axis).
    width_px : float
        Median width (area-weighted), px.
    what : str
        What it is, if not a band ("" when it is).
    """

    obj: np.ndarray = field(repr=False)
    filled: np.ndarray = field(repr=False)
    hole: np.ndarray = field(repr=False)
    area: int
    is_band: bool
    uniformity: float
    width_px: float
    what: str
    touches_frame: bool = False
    holes: int = 0


def _axis_widths(obj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Widths of ``obj`` (cropped to its box) along its medial axis, and carried to each of its pixels.

    Twice the distance to the background at each point of the axis; and, for each pixel of the
    object, that of its nearest point of the axis (area-weighted: a blob's axis is short, its
    area is not).
    """
    from skimage.morphology import skeletonize

    padded = np.pad(obj, 1)
    dist = ndimage.distance_transform_edt(padded)
    axis = skeletonize(padded)
    if not axis.any():
        return np.zeros(0), np.zeros(0)
    _, (ri, ci) = ndimage.distance_transform_edt(~axis, return_indices=True)
    return 2.0 * dist[axis], 2.0 * dist[ri[padded], ci[padded]]


def _uniform(widths: np.ndarray, w: float) -> float:
    return float(np.mean((widths >= BAND_LOW * w) & (widths <= BAND_HIGH * w))) if widths.size and w > 0 else 0.0


def describe(obj: np.ndarray, *, min_hole: float = 20.0) -> Band:
    """Is this object a band (a loop's shape)? Measured on its bounding box.

    Parameters
    ----------
    obj : ndarray of bool
        One connected component, in the frame's coordinates.
    min_hole : float
        Smallest hole counted, px (and 1 % of the object's area).

    Returns
    -------
    Band
    """
    area = int(obj.sum())
    touches = bool(obj[0, :].any() or obj[-1, :].any() or obj[:, 0].any() or obj[:, -1].any())
    sl = ndimage.find_objects(obj.astype(np.int8))[0]
    pad = 2
    sl = tuple(slice(max(s.start - pad, 0), s.stop + pad) for s in sl)
    sub = obj[sl]
    filled_sub = ndimage.binary_fill_holes(sub)
    holes, nholes = ndimage.label(filled_sub & ~sub)
    hole_areas = np.bincount(holes.ravel())
    hole_areas[0] = 0
    main = int(np.argmax(hole_areas)) if nholes else 0
    big_hole = nholes > 0 and hole_areas[main] >= max(min_hole, 0.01 * area)
    n_sig = int(np.sum(hole_areas >= 0.1 * hole_areas[main])) if big_hole else 0
    on_axis, on_area = _axis_widths(sub)
    w_med = float(np.median(on_axis)) if on_axis.size else 0.0
    # both along the axis (a shadow's long, varying outline) and over the area (a blob on the ring)
    uniform = min(_uniform(on_axis, w_med), _uniform(on_area, w_med))
    elongated = on_axis.size >= 3.0 * w_med
    perimeter = float(np.count_nonzero(sub & ~ndimage.binary_erosion(sub)))
    mean_width = 2.0 * area / max(perimeter, 1.0)
    # a band's mean width (2 area / perimeter) lies between its single and double layers' widths
    consistent = 0.5 * w_med <= mean_width <= 2.5 * w_med if w_med > 0 else False
    what = []
    if touches:
        what.append("touches the edge of the frame")
    if not big_hole:
        what.append("has no hole (a loop is a closed ring)")
    elif n_sig > 1:
        what.append(f"has several holes ({n_sig}; a loop is one ring)")
    if uniform < BAND_UNIFORMITY or not consistent or not elongated:
        what.append(f"is not a band of near-constant width (only {uniform:.0%} of its axis and area within "
                    f"{BAND_LOW:g}-{BAND_HIGH:g} times its median width {w_med:.1f} px)")
        if touches:
            what.append("so it is not the strip (a shadow or the table's edge?)")
    filled = np.zeros(obj.shape, dtype=bool)
    filled[sl] = filled_sub
    hole = np.zeros(obj.shape, dtype=bool)
    if big_hole:
        hole[sl] = holes == main
    return Band(obj=obj, filled=filled, hole=hole, area=area, is_band=not what, uniformity=uniform, width_px=w_med,
                what=" and ".join(what), touches_frame=touches, holes=n_sig)


def components(mask: np.ndarray, min_area: float, most: int = 4) -> list[np.ndarray]:
    """The ``most`` largest 8-connected components of ``mask`` of at least ``min_area`` pixels, largest first."""
    from skimage.measure import label

    labels = label(mask, connectivity=2)
    areas = np.bincount(labels.ravel())
    areas[0] = 0
    order = np.argsort(areas)[::-1]
    return [labels == i for i in order[:most] if areas[i] >= min_area]


def _hole_is_table(b: Band, g: np.ndarray, table_level: float) -> bool:
    """The object is darker (or lighter) than both its sides: the table outside and its hole.

    A strip is; the blurred rim of a darker patch (a class of its own between patch and table, a
    band round a hole) is not: one of its sides is the patch.
    """
    sl = ndimage.find_objects(b.filled.astype(np.int8))[0]
    sl = tuple(slice(max(s.start - 6, 0), s.stop + 6) for s in sl)
    obj, filled, hole, sub = b.obj[sl], b.filled[sl], b.hole[sl], g[sl]
    d_out = ndimage.distance_transform_edt(~filled)
    d_in = ndimage.distance_transform_edt(~obj)
    outside = (d_out >= 2) & (d_out <= 4)
    inside = hole & (d_in >= 2) & (d_in <= 4)
    if not outside.any() or not inside.any():
        return True
    o = float(np.median(sub[obj]))
    c = o - table_level
    if abs(c) < 1e-9:
        return False
    return bool((o - float(np.median(sub[outside]))) / c > 0.3 and (o - float(np.median(sub[inside]))) / c > 0.3)


def choose(masks: list[np.ndarray], name: str, min_area: float, g: np.ndarray | None = None,
           table_level: float | None = None) -> tuple[Band, np.ndarray]:
    """The loop among the components of ``masks`` (tried in order): the band of the largest area.

    Parameters
    ----------
    masks : list of ndarray of bool
        Candidate object masks (one per threshold), the preferred first.
    name : str
        The photograph's name, for the messages.
    min_area : float
        Smallest object considered, px.
    g, table_level : ndarray and float, optional
        The grey levels and the table's level: a band's hole must look like the table (a blurred
        patch's rim, a class of its own between patch and table, is a band round a hole that does not).

    Returns
    -------
    band, mask : Band, ndarray of bool
        The chosen object and the mask it came from.

    Raises
    ------
    ImageError
        No band found (saying what the largest objects were), or two bands in one mask.
    """
    from atl_ocp.images.errors import ImageError

    seen: list[Band] = []
    for mask in masks:
        parts = components(mask, min_area)
        bands = []
        for obj in parts:
            b = describe(obj)
            if b.is_band and g is not None and table_level is not None and not _hole_is_table(b, g, table_level):
                b = Band(obj=b.obj, filled=b.filled, hole=b.hole, area=b.area, is_band=False,
                         uniformity=b.uniformity, width_px=b.width_px, what="is the rim of a darker or lighter patch, not a strip (it is not darker than both its sides)",
                         touches_frame=b.touches_frame, holes=b.holes)
            (bands if b.is_band else seen).append(b)
        if mask is masks[0] and not bands and seen and seen[0].uniformity >= BAND_UNIFORMITY \
                and not seen[0].touches_frame and seen[0].holes != 1:
            # a band-like object of the wrong topology (a disc, a figure eight): its parts at other
            # thresholds are not loops either
            raise ImageError(f"no loop in image {name}: the object {seen[0].what}" if seen[0].holes == 0
                             else f"image {name}: the object {seen[0].what}; expected one loop (one ring)")
        if len(bands) > 1 and bands[1].area >= 0.2 * bands[0].area:
            raise ImageError(f"image {name} shows {len(bands)} separate objects: expected exactly one loop")
        if bands:
            return bands[0], mask
    if not seen:
        raise ImageError(f"no loop in image {name}: no object larger than {min_area:.0f} pixels")
    first = seen[0]
    if len(seen) == 1 or all(b.what == first.what for b in seen):
        raise ImageError(f"no loop in image {name}: the object {first.what} (a loop is a closed band of "
                         "near-constant width inside the frame)")
    others = sorted({b.what for b in seen[1:] if b.what != first.what})
    raise ImageError(f"no loop in image {name}: no closed band of near-constant width found; the largest object "
                     f"{first.what}" + (f"; others {'; '.join(others[:2])}" if others else ""))
