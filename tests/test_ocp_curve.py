"""The layer's piecewise polynomial of a chain of phases (atl_ocp.ocp.curve)."""

from __future__ import annotations

import numpy as np
import pytest

from atl_ocp.ocp.collocation import Mesh, PhaseGrid
from atl_ocp.ocp.curve import piecewise_curve


def _chain():
    """Two phases holding a degree-5 polynomial of arc length s in [0, 0.3] and [0.3, 1] exactly."""
    def z(s):
        return np.column_stack([s**5 - s, np.cos(0 * s) + 2 * s**2, s**3, 7 + 0 * s])

    a = PhaseGrid("first", 4, Mesh(3, 5), offset=0)
    b = PhaseGrid("second", 4, Mesh(5, 5), offset=a.size)
    w = np.empty(a.size + b.size)
    w[a.block] = z(0.3 * a.xi_points()).ravel()
    w[b.block] = z(0.3 + 0.7 * b.xi_points()).ravel()
    return z, [(a, 0.0, 0.3), (b, 0.3, 0.7)], w


def test_the_polynomials_and_their_derivatives_are_the_solution_s():
    z, pieces, w = _chain()
    curve, edges = piecewise_curve(pieces, w, columns=slice(0, 3))
    assert np.allclose(edges, np.r_[np.arange(3) * 0.1, 0.3 + np.arange(5) * 0.14, 1.0], atol=1e-15)
    s = np.linspace(0.0, 0.999, 257)
    r, dr = curve(s)
    assert np.abs(r - z(s)[:, :3]).max() < 1e-13
    exact = np.column_stack([5 * s**4 - 1, 4 * s, 3 * s**2])
    assert np.abs(dr - exact).max() < 1e-11
    r4, _ = piecewise_curve(pieces, w, columns=slice(3, 4))[0](s)
    assert np.allclose(r4, 7.0)


def test_a_piece_of_lower_degree_and_bad_pieces():
    z, pieces, w = _chain()
    with pytest.raises(ValueError, match="at least one piece"):
        piecewise_curve([], w)
    with pytest.raises(ValueError, match="lengths must be positive"):
        piecewise_curve([(pieces[0][0], 0.0, 0.0)], w)
    low = PhaseGrid("low", 4, Mesh(2, 3))
    v = np.empty(low.size)
    v[low.block] = z(low.xi_points() * 0.0 + 0.5).ravel()  # a constant on degree 3 beside degree 5
    curve, _ = piecewise_curve([(low, 0.0, 1.0)], v)
    r, dr = curve(np.array([0.1, 0.9]))
    assert np.allclose(r, z(np.array([0.5, 0.5]))[:, :3]) and np.abs(dr).max() < 1e-12
