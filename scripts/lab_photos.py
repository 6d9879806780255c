"""Fit photographs made as a laboratory takes them and print the errors (docs/fitting.md's table).

Each row is one photograph from tests/second_renderer.py (``2nd``, a
rendering path independent of atl_ocp.images.render) or from
atl_ocp.images.render (``pkg``), some with what a table shows besides the
loop (``extra``: a shadow darker than the strip beside it, the table's dark
edge, a wood-like texture, a dark blob over the loop, or the photograph
upscaled 4x). The fit is what ``atl image --fit`` does: ``fit_photo`` with the
default camera (any planar homography; ``--focal``: the true focal length
given; ``--square``: none), the search for a second minimum, and the time
limit of 30 s. Printed as a Markdown table: the error of delta, of tau (per
cent) and of the overhang, each with z = error / reported standard error,
the verdict, the seconds and the loops solved.

Usage: PYTHONPATH=. nice python scripts/lab_photos.py [--focal | --square] [--extras]
(``--extras``: only the rows with something besides the loop)
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from second_renderer import photograph  # noqa: E402
from scipy import ndimage  # noqa: E402

from atl_ocp.images.batch import fit_photo  # noqa: E402
from atl_ocp.images.render import render_loop  # noqa: E402
from atl_ocp.solving.loop.solve import solve_loop  # noqa: E402

# thickness px, tilt deg, blur (kind, px), noise, JPEG quality, overhang, renderer, extra
ROWS = [
    (1.5, 0, ("gauss", 0.7), 0.01, None, 0.0, "2nd", ""),
    (1.5, 0, ("disk", 1.2), 0.02, None, 0.05, "2nd", ""),
    (2.0, 0, ("gauss", 1.0), 0.02, 80, 0.05, "2nd", ""),
    (2.0, 0, ("motion", 1.5), 0.03, 80, 0.05, "2nd", ""),
    (2.0, 6, ("gauss", 1.0), 0.02, None, 0.05, "2nd", ""),
    (3.0, 5, ("gauss", 1.0), 0.03, 60, 0.05, "2nd", ""),
    (5.0, 10, ("disk", 1.5), 0.03, 70, 0.07, "2nd", ""),
    (10.0, 8, ("gauss", 1.2), 0.04, None, 0.0, "2nd", ""),
    (25.0, 10, ("gauss", 1.0), 0.03, None, 0.07, "2nd", ""),
    (25.0, 8, ("disk", 2.0), 0.03, None, 0.07, "2nd", ""),
    (60.0, 6, ("gauss", 1.5), 0.03, 85, 0.07, "2nd", ""),
    (100.0, 4, ("gauss", 1.5), 0.03, None, 0.07, "2nd", ""),
    (3.0, 0, ("gauss", 1.0), 0.03, None, 0.05, "pkg", ""),
    (4.0, 6, ("gauss", 1.5), 0.05, None, 0.05, "pkg", ""),
    (30.0, 10, ("gauss", 1.0), 0.03, None, 0.07, "pkg", ""),
    (8.0, 0, ("disk", 1.2), 0.02, None, 0.05, "2nd", "shadow"),
    (8.0, 4, ("disk", 1.2), 0.02, None, 0.05, "2nd", "table edge"),
    (8.0, 0, ("disk", 1.2), 0.02, None, 0.05, "2nd", "texture"),
    (20.0, 0, ("gauss", 1.2), 0.04, None, 0.07, "pkg", "blob"),
    (6.0, 0, ("gauss", 1.2), 0.04, None, 0.07, "pkg", "upscaled 1x"),
    (6.0, 0, ("gauss", 1.2), 0.04, None, 0.07, "pkg", "upscaled 4x"),
]


def _extra(img: np.ndarray, extra: str, seed: int) -> np.ndarray:
    rows, cols = img.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    if extra == "shadow":  # a hand's shadow from the left edge, light x 0.15 (darker than the strip), beside the loop
        inside = np.hypot(xx / (0.15 * cols), (yy - rows / 2) / (0.4 * rows)) < 1
        return img * (1 - 0.85 * ndimage.gaussian_filter(inside.astype(float), 4))
    if extra == "table edge":  # the table's dark edge across the bottom 10 % of the frame
        m = ndimage.gaussian_filter((yy > rows * 0.9 + 0.05 * (xx - cols / 2)).astype(float), 1.5)
        return img * (1 - m) + 0.1 * m
    if extra == "texture":  # grain correlated over ~10 px, 0.18 of the contrast
        return img + 0.18 * ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal(img.shape), 3)
    if extra == "blob":  # a dark blob (a fingertip, glue) over the top of the loop
        top = np.unravel_index(np.argmin(np.where(img < 0.5 * (img.min() + img.max()), yy, rows)), img.shape)
        r = 0.08 * min(rows, cols)
        return np.where(np.hypot(xx - top[1], yy - top[0] - r) < r, 0.15, img)
    if extra == "upscaled 4x":  # (the same photograph as "upscaled 1x")
        from PIL import Image

        im = Image.fromarray(np.clip(img * 65535, 0, 65535).astype(np.uint16).astype(np.int32), mode="I")
        return np.asarray(im.resize((cols * 4, rows * 4), Image.BICUBIC), float) / 65535
    return img


def main() -> None:
    camera = "focal" if "--focal" in sys.argv else ("none" if "--square" in sys.argv else "general")
    print(f"camera: {camera}; delta 0.22; fit_photo with restarts and a 30 s time limit (as atl image --fit)\n")
    print("| renderer | t (px) | tilt (deg) | blur | noise | JPEG | extra | delta error (z) | tau error % (z) "
          "| overhang error (z) | verdict | s | solves |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k, (t_px, tilt, blur, noise, jpeg, overhang, renderer, extra) in enumerate(ROWS):
        if "--extras" in sys.argv and not extra:
            continue
        if extra == "upscaled 4x":
            k -= 1  # the photograph of the row before (seed and angle)
        delta = 0.22
        px_per_L = 2000.0 if t_px <= 30 else 2000.0 * t_px / 30  # tau at most 0.015
        if extra.startswith("upscaled"):
            px_per_L = 300.0
        tau = t_px / px_per_L
        sol = solve_loop(delta, tau)
        if renderer == "2nd":
            img, _, f_px = photograph(sol, px_per_L, overhang=overhang, rotation=35 + 40 * k, tilt=tilt,
                                      tilt_direction=70 * k, blur=blur, noise=noise, jpeg=jpeg, seed=k,
                                      margin=160 if extra else 25, supersample=6 if t_px < 50 else 2)
        else:
            r = render_loop(sol, px_per_L=px_per_L, overhang=overhang, rotation=35 + 40 * k, tilt=tilt,
                            tilt_direction=70 * k, blur=blur[1], noise=noise, gradient=0.3, seed=k,
                            focal_px=1500.0)
            img, f_px = r.image, 1500.0
            if jpeg:
                from PIL import Image

                buf = io.BytesIO()
                Image.fromarray((np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)).save(buf, "JPEG", quality=jpeg)
                img = np.asarray(Image.open(io.BytesIO(buf.getvalue())), float) / 255.0
        img = _extra(np.asarray(img, float), extra, k)
        t0 = time.perf_counter()
        head = (f"| {renderer} | {t_px:g} | {tilt:g} | {blur[0]}:{blur[1]:g} | {noise:g} | {jpeg or '-'} | "
                f"{extra or '-'} |")
        opts = {"camera": camera, "focal_px": f_px if camera == "focal" else None, "time_limit": 30.0}
        row, cl, f, _ = fit_photo("photo", opts, image=img)
        dt = time.perf_counter() - t0
        if f is None or not np.isfinite(f.delta):
            solves = f.evaluations if f is not None else 0
            print(head, f"{row['verdict']}: {row['reason']} |||| {dt:.1f} | {solves} |", flush=True)
            continue
        de, te = f.delta - delta, f.tau / tau - 1
        oh = (f"{f.overhang - overhang:+.5f} ({(f.overhang - overhang) / f.overhang_std:+.1f})" if f.has_overhang
              else (f"< {f.overhang_below:.3f} (truth {overhang:g})"))
        print(head, f"{de:+.5f} ({de / f.delta_std:+.1f}) | {100 * te:+.2f} ({te * tau / f.tau_std:+.1f}) | {oh} |"
                    f" {f.verdict} | {dt:.1f} | {f.evaluations} |", flush=True)


if __name__ == "__main__":
    main()
