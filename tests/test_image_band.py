"""The loop is chosen by its shape (a closed band of near-constant width), and read the same at any scale.

Photographs from both renderers (the package's and tests/second_renderer.py), with what a table
shows besides the loop: a shadow darker than the strip, a dark table edge, a texture. The fit
must pick the strip (delta right), or be poor, or refuse saying what it saw: never ``good`` on
the wrong object. And the same photograph upscaled must be read the same way round, with the
same numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from atl_ocp.images.band import describe
from atl_ocp.images.fit import fit
from atl_ocp.images.reading import ImageError, extract_centreline
from atl_ocp.images.render import render_loop
from atl_ocp.solving.loop.solve import solve_loop
from second_renderer import photograph

DELTA, TAU, OVERHANG = 0.2, 0.012, 0.05


@pytest.fixture(scope="module")
def sol():
    return solve_loop(DELTA, TAU)


def _shadow(img, sx, sy, depth):
    """A soft shadow (a hand's, a lamp's) entering from the left edge of the frame: light times 1 - depth."""
    rows, cols = img.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    inside = np.hypot(xx / (sx * cols), (yy - rows / 2) / (sy * rows)) < 1
    return img * (1 - depth * ndimage.gaussian_filter(inside.astype(float), 4))


def _table_edge(img, frac, level):
    """The table's dark edge (or the floor beyond it) across the bottom ``frac`` of the frame, slightly sloped."""
    rows, cols = img.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    m = ndimage.gaussian_filter((yy > rows * (1 - frac) + 0.1 * (xx - cols / 2)).astype(float), 1.5)
    return img * (1 - m) + level * m


def _second(sol):
    return photograph(sol, 700.0, overhang=OVERHANG, rotation=60, blur=("disk", 1.2), noise=0.02, seed=4, margin=70)[0]


def _right_or_poor(f, what):
    assert f.verdict == "poor" or (abs(f.delta - DELTA) < 0.005 and abs(f.tau / TAU - 1) < 0.1), (what, f.delta, f.tau)


def test_band_shape_measures():
    yy, xx = np.mgrid[0:200, 0:200]
    r = np.hypot(xx - 100, yy - 100)
    ring = (r > 50) & (r < 58)
    b = describe(ring)
    assert b.is_band and b.uniformity > 0.9 and abs(b.width_px - 8) < 1.5 and b.holes == 1
    assert not describe(r < 50).is_band and "no hole" in describe(r < 50).what
    blob = ring | (np.hypot(xx - 150, yy - 100) < 25)  # a blob over the ring: not of near-constant width
    assert "not a band" in describe(blob).what
    edge = (r > 50) & (r < 58) | (yy > 190)  # joined to a band across the frame
    assert describe(edge).touches_frame and not describe(edge).is_band


@pytest.mark.parametrize("renderer", ["package", "second"])
def test_a_shadow_darker_than_the_strip_beside_the_loop(sol, renderer):
    # the shadow (light x 0.15) is darker than the strip and larger: the darkest, largest object,
    # touching the frame. Before the shape was asked for, it was taken for the loop (600 solves, poor)
    if renderer == "package":
        img = _shadow(np.asarray(render_loop(sol, px_per_L=800, rotation=25, noise=0.02, blur=1.0, overhang=OVERHANG,
                                             seed=2, margin=60).image, float), 0.18, 0.35, 0.85)
    else:
        img = _shadow(_second(sol), 0.2, 0.4, 0.85)
    f = fit(extract_centreline(img))
    assert f.verdict == "good", f.reason
    assert abs(f.delta - DELTA) < max(3 * f.delta_std, 0.002)
    assert abs(f.tau / TAU - 1) < 0.03


def test_a_shadow_under_the_loop_is_refused_saying_what_was_seen(sol):
    img = _shadow(np.asarray(render_loop(sol, px_per_L=800, rotation=25, noise=0.02, blur=1.0, overhang=OVERHANG,
                                         seed=2, margin=60).image, float), 0.38, 0.35, 0.85)
    with pytest.raises(ImageError, match="no closed band of near-constant width") as exc:
        extract_centreline(img)
    assert "touches the edge of the frame" in str(exc.value) and "shadow or the table's edge" in str(exc.value)


def test_a_dark_table_edge_across_the_frame(sol):
    # beside the loop: read; touching it: the loop and the edge are one object at every threshold, refused
    f = fit(extract_centreline(_table_edge(_second(sol), 0.14, 0.1)))
    assert f.verdict == "good", f.reason
    assert abs(f.delta - DELTA) < max(3 * f.delta_std, 0.002)
    with pytest.raises(ImageError, match="table's edge"):
        extract_centreline(_table_edge(_second(sol), 0.25, 0.1))


def test_a_textured_table(sol):
    # wood-like grain (correlated over ~10 px, 0.18 of the contrast) over the second renderer's photograph
    img = _second(sol)
    img = img + 0.18 * ndimage.gaussian_filter(np.random.default_rng(1).standard_normal(img.shape), 3)
    _right_or_poor(fit(extract_centreline(img)), "texture")


def _upscaled(img: np.ndarray, k: int) -> np.ndarray:
    im = Image.fromarray(np.clip(img * 65535, 0, 65535).astype(np.uint16).astype(np.int32), mode="I")
    big = im.resize((im.size[0] * k, im.size[1] * k), Image.BICUBIC)
    return np.asarray(big, float) / 65535


def test_an_upscaled_photograph_is_read_the_same_way_round():
    # the direction of s was decided by the turning of the outline near each end of the overlap counted on
    # the pixels' scale: upscaled 4x the smoother outline was read counter-clockwise (model reflected)
    sol = solve_loop(0.2, 0.02)
    r = render_loop(sol, px_per_L=300, overhang=0.07, rotation=50, noise=0.04, blur=1.2, seed=1)
    img = np.asarray(r.image, float)
    fits = {}
    for k in (1, 4):
        cl = extract_centreline(_upscaled(img, k) if k > 1 else img)
        assert cl.orientation == "clockwise"
        assert np.hypot(*(cl.points_px[0] / k - r.midline_px[0])) < 3.0  # s = 0 at the inner free end
        fits[k] = fit(cl, restarts=False)
        assert fits[k].verdict == "good", (k, fits[k].reason)
        assert abs(cl.width_px / k / 6.0 - 1) < max(3 * cl.width_std_px / cl.width_px, 0.02)
    a, b = fits[1], fits[4]
    for name in ("delta", "tau", "overhang"):
        va, vb = getattr(a, name), getattr(b, name)
        sa, sb = getattr(a, f"{name}_std"), getattr(b, f"{name}_std")
        assert abs(va - vb) < 3 * np.hypot(sa, sb), (name, va, vb, sa, sb)
