"""Fit photographs made as a laboratory takes them and print the errors (docs/fitting.md's table).

Each row is one photograph from tests/second_renderer.py (a rendering path
independent of atl_ocp.images.render) or, marked ``pkg``, from
atl_ocp.images.render; the fit is ``fit(extract_centreline(img))`` with the
default camera (any planar homography) unless ``--focal`` (the true focal
length given) or ``--square``. Printed: the error of delta, of tau (per cent)
and of the overhang, each with its z = error / reported standard error, the
verdict and the seconds taken.

Usage: PYTHONPATH=. python scripts/lab_photos.py [--focal | --square]
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from second_renderer import photograph  # noqa: E402

from atl_ocp.images.fit import fit  # noqa: E402
from atl_ocp.images.reading import ImageError, extract_centreline  # noqa: E402
from atl_ocp.images.render import render_loop  # noqa: E402
from atl_ocp.solving.loop.solve import solve_loop  # noqa: E402

# thickness px, tilt deg, blur (kind, px), noise, JPEG quality, overhang, renderer
ROWS = [
    (1.5, 0, ("gauss", 0.7), 0.01, None, 0.0, "2nd"),
    (1.5, 0, ("disk", 1.2), 0.02, None, 0.05, "2nd"),
    (2.0, 0, ("gauss", 1.0), 0.02, 80, 0.05, "2nd"),
    (2.0, 0, ("motion", 1.5), 0.03, 80, 0.05, "2nd"),
    (2.0, 6, ("gauss", 1.0), 0.02, None, 0.05, "2nd"),
    (3.0, 5, ("gauss", 1.0), 0.03, 60, 0.05, "2nd"),
    (5.0, 10, ("disk", 1.5), 0.03, 70, 0.07, "2nd"),
    (10.0, 8, ("gauss", 1.2), 0.04, None, 0.0, "2nd"),
    (25.0, 10, ("gauss", 1.0), 0.03, None, 0.07, "2nd"),
    (25.0, 8, ("disk", 2.0), 0.03, None, 0.07, "2nd"),
    (3.0, 0, ("gauss", 1.0), 0.03, None, 0.05, "pkg"),
    (4.0, 6, ("gauss", 1.5), 0.05, None, 0.05, "pkg"),
    (30.0, 10, ("gauss", 1.0), 0.03, None, 0.07, "pkg"),
]


def main() -> None:
    camera = "focal" if "--focal" in sys.argv else ("none" if "--square" in sys.argv else "general")
    print(f"camera: {camera}")
    print("renderer t_px tilt blur noise JPEG | delta err (z) | tau err % (z) | overhang err (z) | verdict s")
    for k, (t_px, tilt, blur, noise, jpeg, overhang, renderer) in enumerate(ROWS):
        delta, px_per_L = 0.22, 2000.0
        tau = t_px / px_per_L
        sol = solve_loop(delta, tau)
        if renderer == "2nd":
            img, _, f_px = photograph(sol, px_per_L, overhang=overhang, rotation=35 + 40 * k, tilt=tilt,
                                      tilt_direction=70 * k, blur=blur, noise=noise, jpeg=jpeg, seed=k)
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
        t0 = time.perf_counter()
        head = f"{renderer} {t_px:5.1f} {tilt:4.1f} {blur[0]}:{blur[1]:.1f} {noise:.2f} {jpeg or '-'} |"
        try:
            cl = extract_centreline(img)
        except ImageError as exc:
            print(head, "refused:", exc)
            continue
        f = fit(cl, restarts=False, camera=camera, focal_px=f_px if camera == "focal" else None)
        dt = time.perf_counter() - t0
        if not np.isfinite(f.delta):
            print(head, f"{f.verdict}: {f.reason}  {dt:.1f}")
            continue
        de, te = f.delta - delta, f.tau / tau - 1
        oh = (f"{f.overhang - overhang:+.5f} ({(f.overhang - overhang) / f.overhang_std:+.1f})" if f.has_overhang
              else (f"< {f.overhang_below:.3f} (truth {overhang:g})"))
        print(head, f"{de:+.5f} ({de / f.delta_std:+.1f}) | {100 * te:+.2f} ({te * tau / f.tau_std:+.1f}) | {oh} |"
                    f" {f.verdict} {dt:.1f}", flush=True)


if __name__ == "__main__":
    main()
