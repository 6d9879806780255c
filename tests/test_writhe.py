"""The writhe: the exact polygon formula and the panel quadrature of the Gauss integral.

Independent checks: a planar curve has writhe 0; a mirror image has the opposite writhe; a curve mapped to
itself by a mirror (up to a rotation) has writhe 0; the exact polygon writhe agrees with a direct evaluation of
Klenin and Langowski's arcsine formula, edge pair by edge pair; a polygon's writhe plus the discrete twist of a
ribbon on it is its linking number to rounding (Calugareanu); the panel quadrature converges geometrically and
agrees with the polygons' exact writhes extrapolated; and the Moebius loop's link twist + writhe is 1/2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from atl_ocp.physics import rod


def trefoil(s):
    return (np.column_stack([np.sin(s) + 2 * np.sin(2 * s), np.cos(s) - 2 * np.cos(2 * s), -np.sin(3 * s)]),
            np.column_stack([np.cos(s) + 4 * np.cos(2 * s), -np.sin(s) + 4 * np.sin(2 * s), -3 * np.cos(3 * s)]))


def saddle(s, a=0.4):
    """A non-planar curve that a mirror (z -> -z) maps to itself turned by pi/2: its writhe is 0."""
    return (np.column_stack([np.cos(s), np.sin(s), a * np.cos(2 * s)]),
            np.column_stack([-np.sin(s), np.cos(s), -2 * a * np.sin(2 * s)]))


def vertices(f, n):
    return f(2 * math.pi * np.arange(n) / n)[0]


def klenin_langowski(P):
    """The arcsine form of the exact polygon writhe, one edge pair at a time (the reference; slow)."""
    N = len(P)
    total = 0.0
    for i in range(N):
        for j in range(i + 2, N):
            if i == 0 and j == N - 1:
                continue
            p1, p2, p3, p4 = P[i], P[(i + 1) % N], P[j], P[(j + 1) % N]
            r13, r14, r23, r24 = p3 - p1, p4 - p1, p3 - p2, p4 - p2
            n = [np.cross(r13, r14), np.cross(r14, r24), np.cross(r24, r23), np.cross(r23, r13)]
            n = [v / np.linalg.norm(v) for v in n]
            om = sum(math.asin(np.clip(np.dot(n[k], n[(k + 1) % 4]), -1, 1)) for k in range(4))
            om *= np.sign(np.dot(np.cross(p4 - p3, p2 - p1), r13))
            total += 2 * om
    return total / (4 * math.pi)


def test_exact_polygon_writhe_against_the_arcsine_formula():
    rng = np.random.default_rng(4)
    for P in (vertices(trefoil, 40), rng.normal(size=(25, 3)), vertices(saddle, 30) + 0.01 * rng.normal(size=(30, 3))):
        assert rod.writhe_polygon_exact(P) == pytest.approx(klenin_langowski(P), abs=1e-12)


def test_exact_polygon_writhe_planar_mirror_and_symmetric():
    circle = np.column_stack([np.cos(np.arange(50) / 50 * 2 * math.pi), np.sin(np.arange(50) / 50 * 2 * math.pi),
                              np.zeros(50)])
    assert rod.writhe_polygon_exact(circle) == 0.0
    P = vertices(trefoil, 120)
    assert rod.writhe_polygon_exact(P * [1, 1, -1]) == pytest.approx(-rod.writhe_polygon_exact(P), abs=1e-13)
    assert abs(rod.writhe_polygon_exact(vertices(saddle, 160))) < 1e-13
    # the chunks do not change the sum
    assert rod.writhe_polygon_exact(P, chunk=7) == pytest.approx(rod.writhe_polygon_exact(P), abs=1e-13)
    with pytest.raises(ValueError):
        rod.writhe_polygon_exact(P[:3])


def test_ribbon_twist_plus_exact_writhe_is_the_link():
    """Calugareanu for polygons: a ribbon with k full turns about a trefoil, framed by parallel transport."""
    from atl_ocp.solving.twisted_thick import ribbon_twist

    n = 200
    P, T = trefoil(2 * math.pi * np.arange(n) / n)
    T = T / np.linalg.norm(T, axis=1)[:, None]
    v = np.cross(T, [0.3, 0.1, 1.0])
    v /= np.linalg.norm(v, axis=1)[:, None]
    angle = 2 * math.pi * 3 * np.arange(n) / n  # three more turns of the frame about the tangent
    b = np.cross(T, v)
    frame = np.cos(angle)[:, None] * v + np.sin(angle)[:, None] * b
    link = ribbon_twist(P, frame, 1.0) + rod.writhe_polygon_exact(P)
    assert abs(link - round(link)) < 1e-12
    # the midpoint sum is not consistent with it
    assert abs(ribbon_twist(P, frame, 1.0) + rod.writhe_polygon(P) - round(link)) > 1e-5


def test_gauss_quadrature_converges_and_agrees_with_the_polygons():
    edges = np.linspace(0, 2 * math.pi, 33)
    w = [rod.writhe_gauss(trefoil, edges, m) for m in (6, 10, 14)]
    assert abs(w[1] - w[2]) < 1e-12 and abs(w[0] - w[2]) < 1e-8
    # the exact polygon writhes, Richardson-extrapolated in h^2 and h^4 (smooth periodic curve)
    W = [rod.writhe_polygon_exact(vertices(trefoil, n)) for n in (200, 400, 800)]
    r1 = [(4 * W[k + 1] - W[k]) / 3 for k in range(2)]
    assert (16 * r1[1] - r1[0]) / 15 == pytest.approx(w[2], abs=1e-10)
    # panels of very different lengths and a mirror
    uneven = np.r_[0.0, 0.001, 0.003, np.linspace(0.01, 2 * math.pi, 33)]
    assert rod.writhe_gauss(trefoil, uneven, 10) == pytest.approx(w[2], abs=1e-10)
    assert rod.writhe_gauss(lambda s: tuple(x * [1, 1, -1] for x in trefoil(s)), edges, 10) == pytest.approx(-w[2],
                                                                                                            abs=1e-12)
    assert abs(rod.writhe_gauss(saddle, edges, 10)) < 1e-13
    for bad in (1, 31, 2.5, True):
        with pytest.raises(ValueError, match="order must be an integer in"):
            rod.writhe_gauss(trefoil, edges, bad)
        with pytest.raises(ValueError, match="near_order must be an integer in"):
            rod.writhe_gauss(trefoil, edges, 8, near_order=bad)


@pytest.mark.parametrize("delta", [0.02, 0.4])
def test_the_default_rule_on_a_moebius_loop_is_within_1e_10_of_a_much_finer_one(delta):
    """The writhe's own error, apart from the solution's: the default rule (8 far, 7 near) against order 16 on
    panels halved once, on the collocation curve the loop carries (measured: 2e-14 at 0.02, 1.3e-11 at 0.4)."""
    from atl_ocp.solving.twisted import solve_twisted
    from atl_ocp.solving.twisted_thin import _centreline

    sol = solve_twisted(delta, half_twists=1, beta=100.0, c=1.0)
    curve, edges = _centreline(sol.transcription(), sol.w, sol.s1, sol.s2)
    fine = np.sort(np.r_[edges, 0.5 * (edges[1:] + edges[:-1])])
    reference = rod.writhe_gauss(curve, fine, order=16, near_order=16)
    # the solution's writhe is this rule, evaluated from the polynomials' samples (physics/panel_writhe.py)
    assert abs(sol.writhe - rod.writhe_gauss(curve, edges)) < 1e-13
    assert abs(sol.writhe - reference) < 1e-10
    assert abs(rod.writhe_gauss(curve, edges, order=4, near_order=3) - reference) > 1e-9  # the test can fail


def test_balanced_panels():
    e = rod.balanced_panels([0.0, 0.01, 1.0])
    L = np.diff(e)
    assert e[0] == 0.0 and e[-1] == 1.0 and 0.01 in e
    assert all(L[k] <= 2 * min(L[k - 1], L[(k + 1) % len(L)]) * (1 + 1e-9) for k in range(len(L)))


@pytest.mark.parametrize("delta", [0.0, 0.02, 0.2, 0.46])
def test_moebius_link_is_one_half(delta):
    """Twist (a quadrature of the solved u3) plus writhe (panel quadrature) is 1/2: to 5e-10 on the default mesh,
    where what is left is the mesh's (at delta = 0.02: -2.6e-10 on 12 x 5, -1e-12 on 24 x 5)."""
    from atl_ocp.ocp.collocation import Mesh
    from atl_ocp.solving.twisted import solve_twisted

    sol = solve_twisted(delta, half_twists=1, beta=100.0, c=1.0)
    assert abs(sol.link - 0.5) < 5e-10 and abs(sol.writhe) > 1e-2
    if delta == 0.02:
        fine = solve_twisted(delta, half_twists=1, beta=100.0, c=1.0, mesh=Mesh(24, 5))
        assert abs(fine.link - 0.5) < abs(sol.link - 0.5) / 10
