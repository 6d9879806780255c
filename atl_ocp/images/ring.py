"""A circular ring as a photograph (:func:`render_ring`): a shape no loop of the model has, for the fit's refusals."""

from __future__ import annotations

from typing import Any

import numpy as np

from atl_ocp.images.render import Rendered, render_bands

__all__ = ["render_ring"]


def render_ring(
    radius_px: float,
    thickness_px: float,
    *,
    shape: tuple[int, int] | None = None,
    centre: tuple[float, float] | None = None,
    **photo: Any,
) -> Rendered:
    """A circular ring (centreline radius ``radius_px``) as a photograph.

    Parameters
    ----------
    radius_px : float
        Radius of the ring's centreline in pixels.
    thickness_px : float
        Thickness of the ring in pixels, in (0, radius_px).
    shape : (rows, cols), optional
        Image size; default the ring plus a 20-pixel margin.
    centre : (float, float), optional
        Centre in pixel (column, row); default the image centre.
    **photo
        Passed to :func:`~atl_ocp.images.render.render_bands`.

    Returns
    -------
    Rendered
        The picture; ``midline_px`` is the centreline circle, ``strip_px``
        is empty and ``px_per_L`` is NaN.

    Raises
    ------
    ValueError
        Unless ``0 < thickness_px < radius_px``.
    """
    if not (thickness_px > 0 and radius_px > thickness_px):
        raise ValueError("need 0 < thickness_px < radius_px")
    if shape is None:
        side = int(np.ceil(2 * (radius_px + thickness_px) + 40))
        shape = (side, side)
    cx, cy = centre if centre is not None else ((shape[1] - 1) / 2, (shape[0] - 1) / 2)
    phi = np.linspace(0.0, 2 * np.pi, 2048, endpoint=False)
    outer = np.column_stack([cx + (radius_px + thickness_px / 2) * np.cos(phi), cy + (radius_px + thickness_px / 2) * np.sin(phi)])
    inner = np.column_stack([cx + (radius_px - thickness_px / 2) * np.cos(phi), cy + (radius_px - thickness_px / 2) * np.sin(phi)])
    quads = [np.array([inner[i - 1], inner[i], outer[i], outer[i - 1]]) for i in range(phi.size)]
    img = render_bands(quads, shape, **photo)
    mid = np.column_stack([cx + radius_px * np.cos(phi), cy + radius_px * np.sin(phi)])
    return Rendered(image=img, midline_px=mid, strip_px=np.empty((0, 2)), px_per_L=float("nan"),
                    thickness_px=float(thickness_px), rotation=0.0, mirror=False)
