"""Independent check of solve_loop: re-integrate the ODEs by an adaptive Runge-Kutta method.

Starting from the collocation solution's state at s = 0, DOP853 integrates region A to s1, applies
the junction conditions (continuity of r, theta, force; mbar(u_A) = u_B), integrates region B to
s2 and must land on the closure conditions r_B(s2) = (-tau, 0), theta_B(s2) = 2 pi and
H_C = n3_B + u_B^2/2, with s_C and s_I meeting their end conditions.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from atl_ocp import solve_loop
from atl_ocp.physics import loop as model
from atl_ocp.problems.loop import loop_problem


@pytest.mark.parametrize("delta,tau", [(0.01, 0.0), (0.2, 0.0), (0.45, 0.0), (0.1, 0.03), (0.3, 0.03), (0.2, 0.05)])
def test_shooting_from_collocation_initial_state(delta, tau):
    s = solve_loop(delta, tau)
    P = loop_problem(s.mesh)
    zA0 = s.w[P.A.first].copy()
    fa = lambda _s, z: model.rhs_A(z, tau)  # noqa: E731
    fb = lambda _s, z: model.rhs_B(z)  # noqa: E731
    ra = solve_ivp(fa, (0.0, s.s1), zA0, method="DOP853", rtol=1e-13, atol=1e-13)
    a1 = ra.y[:, -1]
    uB0 = model.mbar(a1[5], tau, s.H_C)
    zB0 = np.array([a1[0], a1[1], a1[2], a1[3], a1[4], uB0])
    rb = solve_ivp(fb, (s.s1, s.s2), zB0, method="DOP853", rtol=1e-13, atol=1e-13)
    b1 = rb.y[:, -1]
    scale = max(1.0, abs(s.H_C))
    assert abs(b1[0] + tau) < 1e-8
    assert abs(b1[1]) < 1e-8
    assert abs(b1[2] - 2 * math.pi) < 1e-8
    assert abs(s.H_C - model.hamiltonian_B(b1[4], b1[5])) < 1e-8 * scale
    assert abs(zA0[6] - s.s2) < 1e-10 and abs(a1[6] - 1.0) < 1e-8
    assert abs(zA0[7]) < 1e-10 and abs(a1[7] - delta) < 1e-8
    # and the initial state satisfies r_A(0) = 0, theta_A(0) = 0
    assert np.all(np.abs(zA0[:3]) < 1e-10)
