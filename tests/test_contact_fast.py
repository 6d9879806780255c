"""The pruned body test (atl_ocp.analysis.polyline) gives exactly the dense O(n^2) one's verdict and numbers.

The dense test is kept in tests/contact_reference.py as it was; here both run on physical loops,
on too thick strips (overlap, curvature), on loops crossing themselves (drawn and jittered shapes),
with and without an overhang, and every field of the two Contacts must be equal (not close).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from atl_ocp.analysis.contact import self_contact
from atl_ocp.analysis import polyline
from atl_ocp.analysis.polyline import Segments, first_crossing
from atl_ocp.solving.loop.solve import RegionFields, solve_loop
from contact_reference import _basin, _crossings, _point_segment_distance, self_contact_dense


def _same(a, b) -> bool:
    """Every field equal (NaN equal to NaN)."""
    fa, fb = dataclasses.astuple(a), dataclasses.astuple(b)

    def eq(x, y):
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            return True
        if isinstance(x, tuple) and isinstance(y, tuple):
            return len(x) == len(y) and all(eq(u, v) for u, v in zip(x, y))
        return x == y

    return eq(fa, fb)


def _check(sol, overhang=0.0):
    fast, dense = self_contact(sol, overhang=overhang), self_contact_dense(sol, overhang=overhang)
    assert _same(fast, dense), (fast, dense)
    return fast


@pytest.fixture(scope="module")
def loops():
    return {key: solve_loop(*key) for key in [(0.02, 0.03), (0.2, 0.03), (0.45, 0.03), (0.2, 0.0), (0.2232, 0.1)]}


def _with_B(sol, x, y):
    """``sol`` with region B replaced by the polyline (x, y) (the sampled fields, cached)."""
    pts = np.column_stack([x, y])
    s = sol.s1 + np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    th = np.r_[np.arctan2(*np.diff(pts, axis=0).T), np.arctan2(*(pts[-1] - pts[-2]))]
    z = np.zeros(len(s))
    bad = dataclasses.replace(sol, s2=float(s[-1]))
    bad.__dict__["_fields"] = (sol.A, RegionFields(s, x, y, th, z, z, z, z), sol.C)
    return bad


def test_physical_loops_and_overhang(loops):
    for key in [(0.02, 0.03), (0.2, 0.03), (0.45, 0.03), (0.2, 0.0)]:
        assert _check(loops[key]).physical
        _check(loops[key], overhang=0.05)
        _check(loops[key], overhang=0.4)  # an overhang long enough to run into the loop


@pytest.mark.parametrize("tau", [0.06, 0.09, 0.12, 0.2, 0.3])
def test_too_thick_strips(loops, tau):
    """The tau = 0.03 loop re-sampled as a thicker strip: overlaps, crossings of the faces, curvature."""
    c = _check(dataclasses.replace(loops[(0.2, 0.03)], tau=tau))
    if tau >= 0.12:
        assert not c.physical


def test_overlap_of_the_family_at_tau_01(loops):
    c = _check(loops[(0.2232, 0.1)])
    assert not c.physical and {v.condition for v in c.violations} & {"overlap", "crossing"}


@pytest.mark.parametrize("tau_of", [0.0, 0.03])
def test_loops_crossing_themselves(loops, tau_of):
    """B drawn through the overlap (as in test_robustness), and B jittered until it crosses itself."""
    sol = loops[(0.2, tau_of)]
    A = sol.A
    y_mid = 0.5 * A.y[-1]
    corners = np.array([[A.x[-1], A.y[-1]], [0.3, y_mid], [-0.2, y_mid], [sol.B.x[-1], sol.B.y[-1]]])
    seg = np.linspace(0.0, 1.0, 60)
    pts = np.vstack([a + (b - a) * seg[:-1, None] for a, b in zip(corners[:-1], corners[1:])] + [corners[-1:]])
    c = _check(_with_B(sol, pts[:, 0], pts[:, 1]))
    assert c.crosses and not c.physical
    rng = np.random.default_rng(7)
    for amp in (0.002, 0.01, 0.05):
        x = sol.B.x + rng.normal(0.0, amp, len(sol.B.x))
        y = sol.B.y + rng.normal(0.0, amp, len(sol.B.y))
        x[0], y[0], x[-1], y[-1] = sol.B.x[0], sol.B.y[0], sol.B.x[-1], sol.B.y[-1]
        _check(_with_B(sol, x, y))
        _check(_with_B(sol, x, y), overhang=0.1)


def test_primitives_agree_on_random_polylines():
    """Basins, nearest body distances outside them and crossings of random walks, against the dense arrays."""
    rng = np.random.default_rng(3)
    crossed = 0
    for trial in range(40):
        n = int(rng.integers(3, 90))
        turn = rng.normal(0.0, [0.05, 0.4, 1.5][trial % 3], n)
        th = np.cumsum(turn)
        P = np.vstack([[0.0, 0.0], np.cumsum(0.01 * np.column_stack([np.cos(th), np.sin(th)]), axis=0)])[:n]
        X = P + rng.normal(0.0, 0.004, P.shape) * (trial % 2)
        m = n - 1
        feet = rng.integers(0, n, n)
        segs = Segments(P, block=int(rng.integers(2, 9)))
        D, Dbody = _point_segment_distance(X, P, body=True)
        mask = _basin(D, feet)
        left, right = segs.basin_ends(X, feet)
        k = np.arange(m)[None, :]
        assert np.array_equal(mask, (left[:, None] <= k) & (k <= right[:, None]))
        feet2 = rng.integers(0, n, n)
        mask2 = _basin(D, feet2)
        has = rng.random(n) < 0.5  # a second stretch (the glued partner's) for some points
        l2, r2 = segs.basin_ends(X, feet2)
        for excluded, near in (([(left, right)], mask),
                               ([(left, right), (np.where(has, l2, 1), np.where(has, r2, 0))],
                                mask | (mask2 & has[:, None]))):
            value, j = segs.nearest_outside(X, excluded)
            Dm = np.where(near, np.inf, Dbody)
            jd = np.argmin(Dm, axis=1)
            assert np.array_equal(j, jd) and np.array_equal(value, Dm[np.arange(n), jd])
        hit = first_crossing(P, tolerance=1e-7, block=segs.B)
        assert hit == _crossings(P)
        crossed += hit is not None
    assert crossed >= 5  # the sharply turning walks cross themselves


@pytest.mark.parametrize("delta, tau", [(0.01, 0.01), (0.3, 0.01), (0.05, 0.05), (0.35, 0.05), (0.05, 0.1),
                                        (0.15, 0.1)])
def test_thick_loops_at_several_overlaps(delta, tau):
    """Loops of t/L 0.01-0.1 across their family, without and with overhangs (one long enough to reach
    the loop), and re-sampled twice as thick (unphysical)."""
    sol = solve_loop(delta, tau)
    for overhang in (0.0, 0.05, 0.4):
        _check(sol, overhang=overhang)
    _check(dataclasses.replace(sol, tau=2 * tau))


def _walk(rng, n, spread, scale=1.0, shift=0.0):
    th = np.cumsum(rng.normal(0.0, spread, n))
    P = np.vstack([[0.0, 0.0], np.cumsum(0.01 * np.column_stack([np.cos(th), np.sin(th)]), axis=0)])[:n]
    return shift + scale * P


@pytest.mark.parametrize("knobs", [dict(), dict(FEW=0), dict(FEW=10**6), dict(TAIL=0, WALKS=7),
                                   dict(TAIL=10**6), dict(SCREEN=0.0)])
@pytest.mark.parametrize("scale, shift", [(1.0, 0.0), (1e3, 0.0), (1.0, 50.0)])
def test_primitives_agree_on_every_path(monkeypatch, knobs, scale, shift):
    """Basins and nearest distances against the dense arrays with each internal path forced: nearest blocks
    pruned or all evaluated, walks finished in windows or at once, chunked, screened or not (large
    coordinates turn the screen off by themselves); segments of zero length included."""
    for name, value in knobs.items():
        monkeypatch.setattr(polyline, name, value)
    rng = np.random.default_rng(11)
    for trial in range(12):
        n = int(rng.integers(3, 120))
        P = _walk(rng, n, [0.05, 0.4, 1.5][trial % 3], scale, shift)
        if trial % 4 == 3 and n > 6:
            P[3] = P[2]  # a zero-length segment
        X = P + rng.normal(0.0, 0.004 * scale, P.shape) * (trial % 2)
        feet = rng.integers(0, n, n)
        segs = Segments(P, block=int(rng.integers(2, 9)))
        D, Dbody = _point_segment_distance(X, P, body=True)
        mask = _basin(D, feet)
        left, right = segs.basin_ends(X, feet)
        k = np.arange(n - 1)[None, :]
        assert np.array_equal(mask, (left[:, None] <= k) & (k <= right[:, None]))
        # the same queries through ``rows`` (each point asked twice, in another order)
        rows = rng.permutation(np.r_[np.arange(n), np.arange(n)])
        l2, r2 = segs.basin_ends(X, feet[rows], rows=rows)
        assert np.array_equal(l2, left[rows]) and np.array_equal(r2, right[rows])
        value, j = segs.nearest_outside(X, [(left, right)])
        Dm = np.where(mask, np.inf, Dbody)
        jd = np.argmin(Dm, axis=1)
        assert np.array_equal(j, jd) and np.array_equal(value, Dm[np.arange(n), jd])
        assert first_crossing(P, tolerance=1e-7, block=segs.B) == _crossings(P)
