"""Pure physics functions."""

import math

import casadi as ca
import numpy as np
import pytest

from atl_ocp import model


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


def test_region_C_parallel():
    x, y = model.position_C(0.0, 0.0, 0.0, 0.03)
    assert (x, y) == pytest.approx((-0.03, 0.0))
    assert model.curvature_C(10.0, 0.1) == pytest.approx(5.0)
