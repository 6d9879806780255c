"""Pure physics functions."""

import math

import casadi as ca
import numpy as np
import pytest

from atl_ocp.physics import loop as model


def test_mbar_derivative_matches_finite_difference():
    for tau in (0.0, 0.01, 0.1):
        for u in (-2.0, 0.5, 5.0, 30.0):
            h = 1e-6
            fd = (model.mbar(u + h, tau, 3.0) - model.mbar(u - h, tau, 3.0)) / (2 * h)
            assert model.dmbar_du(u, tau) == pytest.approx(fd, rel=1e-8)


def test_paper_denominator_simplifies():
    # the paper's long denominator equals 1 + (1 + tau u)^-3
    for tau, u in [(0.03, 7.0), (0.1, -2.0), (0.2, 15.0)]:
        w = 1 + tau * u
        paper = 1 + 1 / w - 2 * tau * u / w**2 + tau**2 * u**2 / w**3
        assert paper == pytest.approx(model.dmbar_du(u, tau), rel=1e-13)


def test_zero_thickness():
    assert model.mbar(3.0, 0.0, 10.0) == 6.0
    assert model.dmbar_du(3.0, 0.0) == 2.0
    assert model.energy_density_A(2.0, 0.0) == 4.0
    assert model.gamma_paper(math.pi, 2 * math.pi) == pytest.approx(1.5 * math.pi**2)


def test_symbolic_and_numeric_agree():
    z = ca.SX.sym("z", 8)
    f = ca.Function("f", [z], [ca.vertcat(*model.rhs_A(z, 0.03, lib=ca))])
    v = np.array([0.1, 0.2, 0.7, 1.5, -2.0, 6.0, 0.9, 0.05])
    assert np.allclose(np.array(f(v)).ravel(), model.rhs_A(v, 0.03), rtol=1e-14)
    g = ca.Function("g", [z[:6]], [ca.vertcat(*model.rhs_B(z[:6], lib=ca))])
    assert np.allclose(np.array(g(v[:6])).ravel(), model.rhs_B(v[:6]), rtol=1e-14)


TAUS = (0.0, 0.01, 0.03, 0.1, 0.2)
CURVATURES = (-2.0, 0.5, 5.0, 30.0)
HAMILTONIANS = (-7.0, 0.0, 3.0, 47.6)


def test_mbar_is_the_sum_of_the_two_layers_moments():
    """The paper's defining relation (MODEL.md): mbar = u_A + u_C + tau n3_C, with u_C = u_A/(1 + tau u_A)
    (C parallel to A at distance tau) and n3_C = H_C - u_C^2/2 (C's Hamiltonian), written out here."""
    for tau in TAUS:
        for u in CURVATURES:
            for H in HAMILTONIANS:
                u_C = u / (1 + tau * u)
                n3_C = H - 0.5 * u_C**2
                # measured agreement 3e-16 relative: rounding only (the same algebra, differently grouped)
                assert model.mbar(u, tau, H) == pytest.approx(u + u_C + tau * n3_C, rel=1e-14, abs=1e-14)
                assert model.curvature_C(u, tau) == pytest.approx(u_C, rel=1e-14)


def test_rhs_A_against_its_definitions():
    """rhs_A term by term against MODEL.md: r' = (sin th, cos th), th' = u, n1' = -u n3, n3' = u n1,
    u' = -n1 / (dmbar/du) with dmbar/du by a finite difference of mbar (not model.dmbar_du),
    s_C' = 1 + tau u, s_I' = 1 + tau u / 2; region B the same with modulus 1."""
    for tau in TAUS:
        for u in CURVATURES:
            for H in HAMILTONIANS:
                for n1 in (-3.0, 0.9, 12.0):
                    th, n3 = 0.7, H - 0.5 * u**2
                    z = np.array([0.1, 0.2, th, n1, n3, u, 0.3, 0.05])
                    # 4-point central difference, h = 1e-4 max(1, |u|): truncation h^4 mbar^(5) / 30 < 1e-14,
                    # rounding 1e-16 |mbar| / h ~ 1e-12; measured worst 2.3e-12 relative, tolerance 1e-10
                    h = 1e-4 * max(1.0, abs(u))
                    m = [model.mbar(u + k * h, tau, H) for k in (-2, -1, 1, 2)]
                    dm = (8 * (m[2] - m[1]) - (m[3] - m[0])) / (12 * h)
                    want = [math.sin(th), math.cos(th), u, -u * n3, u * n1, -n1 / dm, 1 + tau * u, 1 + 0.5 * tau * u]
                    got = model.rhs_A(z, tau)
                    assert got[5] == pytest.approx(want[5], rel=1e-10)
                    for k in (0, 1, 2, 3, 4, 6, 7):
                        assert got[k] == pytest.approx(want[k], rel=1e-14, abs=1e-14)
                    want_B = [math.sin(th), math.cos(th), u, -u * n3, u * n1, -n1]
                    assert model.rhs_B(z[:6]) == pytest.approx(want_B, rel=1e-14, abs=1e-14)


def test_region_C_parallel():
    x, y = model.position_C(0.0, 0.0, 0.0, 0.03)
    assert (x, y) == pytest.approx((-0.03, 0.0))
    assert model.curvature_C(10.0, 0.1) == pytest.approx(5.0)
