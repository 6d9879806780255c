"""Print what docs/fitting.md says about objects that are not the strip and about upscaled photographs.

The photographs of tests/test_image_band.py (delta 0.2, tau 0.012, overhang 0.05; both renderers):
a shadow darker than the strip beside the loop and under it, the table's dark edge beside the loop and
touching it, a wood-like texture; then one loop (delta 0.2, tau 0.02, overhang 0.07, 300 px per L)
upscaled 1x, 4x and 8x by PIL's bicubic resize. Each line: the fit (``restarts=False`` for the upscaled
ones) or the refusal.

Usage: PYTHONPATH=. nice python scripts/shape_and_scale.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from second_renderer import photograph  # noqa: E402

from atl_ocp.images.fit import fit  # noqa: E402
from atl_ocp.images.reading import ImageError, extract_centreline  # noqa: E402
from atl_ocp.images.render import render_loop  # noqa: E402
from atl_ocp.solving.loop.solve import solve_loop  # noqa: E402


def shadow(img, sx, sy, depth):
    rows, cols = img.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    inside = np.hypot(xx / (sx * cols), (yy - rows / 2) / (sy * rows)) < 1
    return img * (1 - depth * ndimage.gaussian_filter(inside.astype(float), 4))


def table_edge(img, frac, level):
    rows, cols = img.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    m = ndimage.gaussian_filter((yy > rows * (1 - frac) + 0.1 * (xx - cols / 2)).astype(float), 1.5)
    return img * (1 - m) + level * m


def upscaled(img, k):
    im = Image.fromarray(np.clip(img * 65535, 0, 65535).astype(np.uint16).astype(np.int32), mode="I")
    return np.asarray(im.resize((im.size[0] * k, im.size[1] * k), Image.BICUBIC), float) / 65535


def report(name, img, **kw):
    t0 = time.perf_counter()
    try:
        cl = extract_centreline(img)
    except ImageError as exc:
        print(f"{name}: refused: {exc}")
        return None, None
    f = fit(cl, **kw)
    print(f"{name}: delta {f.delta:.4f} +- {f.delta_std:.4f}, tau {f.tau:.5f} +- {f.tau_std:.5f}, overhang "
          f"{f.overhang:.4f} +- {f.overhang_std:.4f}, {f.verdict} {f.reason[:70]}; {f.evaluations} solves, "
          f"{time.perf_counter() - t0:.1f} s", flush=True)
    return cl, f


def main() -> None:
    sol = solve_loop(0.2, 0.012)
    pkg = np.asarray(render_loop(sol, px_per_L=800, rotation=25, noise=0.02, blur=1.0, overhang=0.05, seed=2,
                                 margin=60).image, float)
    second = photograph(sol, 700.0, overhang=0.05, rotation=60, blur=("disk", 1.2), noise=0.02, seed=4, margin=70)[0]
    report("shadow beside (package)", shadow(pkg, 0.18, 0.35, 0.85))
    report("shadow beside (second)", shadow(second, 0.2, 0.4, 0.85))
    report("shadow under (package)", shadow(pkg, 0.38, 0.35, 0.85))
    report("table edge beside (second)", table_edge(second, 0.14, 0.1))
    report("table edge touching (second)", table_edge(second, 0.25, 0.1))
    grain = 0.18 * ndimage.gaussian_filter(np.random.default_rng(1).standard_normal(second.shape), 3)
    report("texture (second)", second + grain)
    sol = solve_loop(0.2, 0.02)
    r = render_loop(sol, px_per_L=300, overhang=0.07, rotation=50, noise=0.04, blur=1.2, seed=1)
    img = np.asarray(r.image, float)
    for k in (1, 4, 8):
        cl, f = report(f"upscaled {k}x", upscaled(img, k) if k > 1 else img, restarts=False)
        if cl is not None:
            print(f"    {cl.orientation}, s = 0 {np.hypot(*(cl.points_px[0] / k - r.midline_px[0])):.1f} px from the "
                  f"truth, width / truth {cl.width_px / k / 6.0:.3f}")


if __name__ == "__main__":
    main()
