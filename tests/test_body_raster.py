"""The package's body test against an independent one: the strip's material rasterised (tests/raster_body.py).

The issue called ``solve_loop(0.2, 0.1)`` (the ``atl gc --length 0.1 --thickness 0.01 ... --min-overlap 0.02``
loop) in self-contact; the rasterised body has no pixel covered twice, and the free corner of A's inner end
clears B by 0.0198 L. The two methods agree on it, on other physical loops and on loops the package calls
unphysical.
"""

from __future__ import annotations

import os
import sys

import pytest

from atl_ocp.solving.loop.solve import solve_loop

sys.path.insert(0, os.path.dirname(__file__))
import raster_body  # noqa: E402

PIXEL = 1e-3  # units of L; every overlap below has more than 5000 such pixels


@pytest.mark.parametrize("delta, tau, branch", [
    (0.2, 0.1, "principal"),
    (0.2, 0.05, "principal"),
    (0.3, 0.03, "principal"),
    (0.2, 0.15, "principal"),
    (0.42, 0.1, "other"),
    pytest.param(0.1, 0.1, "principal", marks=pytest.mark.slow),
    pytest.param(0.4428, 0.0986, "other", marks=pytest.mark.slow),
])
def test_rasterised_body_agrees_with_the_package(delta, tau, branch):
    sol = solve_loop(delta, tau, branch=branch)
    area = raster_body.overlap_area(sol, PIXEL)
    if sol.physical:
        assert area == 0.0
    else:
        assert area > 5000 * PIXEL**2, sol.contact.reason


def test_the_gc_loop_of_the_issue_is_physical_with_its_margin():
    sol = solve_loop(0.2, 0.1)
    assert sol.physical
    assert raster_body.overlap_area(sol, 5e-4) == 0.0
    assert raster_body.end_corner_clearance(sol) == pytest.approx(0.0198, abs=5e-4)
