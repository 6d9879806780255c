"""The problem layer on a problem it was not written for: the elastica cantilever under a compressive tip load.

The declaration below is the whole problem; nothing in ``atl_ocp.ocp`` was
changed for it. Clamped at s = 0 (theta = 0), free at s = 1 (moment 0) under a
dead load P along -x; the tip angle alpha is the parameter and P the unknown
scalar. theta'' = -P sin(theta) is the pendulum, and the closed form is
P = K(k)^2 with k = sin(alpha/2) (K the complete elliptic integral of the
first kind): Euler's P = pi^2/4 as alpha -> 0.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.special import ellipk

from atl_ocp.ocp import FreeBoundaryProblem, Mesh, Phase, transcribe
from atl_ocp.ocp import follow
from atl_ocp.ocp.solve import ProblemSolveError, solve
from atl_ocp.ocp.tolerance import Tolerance


def _rhs(z, q, p):
    return [ca.cos(z.theta), ca.sin(z.theta), z.m, -q.P * ca.sin(z.theta)]


def _conditions(ends, q, p):
    a0, a1 = ends.rod.start, ends.rod.end
    return [("x(0) = 0", a0.x), ("y(0) = 0", a0.y), ("theta(0) = 0", a0.theta), ("m(1) = 0", a1.m),
            ("theta(1) = alpha", a1.theta - p.alpha)]


def _guess(tr, p):
    alpha = p[0]
    ph = tr.phases["rod"]
    s = ph.xi_points()
    th = alpha * np.sin(0.5 * math.pi * s)
    z = np.zeros((len(s), 4))
    z[:, 0] = np.cumsum(np.r_[0, np.diff(s)] * np.cos(th))
    z[:, 1] = np.cumsum(np.r_[0, np.diff(s)] * np.sin(th))
    z[:, 2] = th
    z[:, 3] = 0.5 * math.pi * alpha * np.cos(0.5 * math.pi * s)
    w = np.zeros(tr.n)
    w[ph.block] = z.ravel()
    w[tr.scalar["P"]] = 0.25 * math.pi**2
    return w


def _admissible(tr, w, p):
    return "" if w[tr.scalar["P"]] > 0 else "load not compressive"


CANTILEVER = FreeBoundaryProblem(
    name="cantilever",
    phases=(Phase("rod", ("x", "y", "theta", "m"), _rhs, lambda q, p: 1.0),),
    unknowns=("P",),
    parameters=("alpha",),
    conditions=_conditions,
    guess=_guess,
    admissible=_admissible,
)


def closed_form(alpha: float) -> float:
    return float(ellipk(math.sin(alpha / 2) ** 2)) ** 2


@pytest.mark.parametrize("alpha", [0.3, 1.0, 2.0, 2.8])
def test_cantilever_load_matches_the_closed_form(alpha):
    tr = transcribe(CANTILEVER, Mesh(12, 5))
    s = solve(tr, (alpha,))
    assert s.residual <= 1e-4
    assert s.w[tr.scalar["P"]] == pytest.approx(closed_form(alpha), rel=1e-11)


def test_cantilever_converges_at_the_collocation_order():
    alpha = 2.5
    errs = []
    coarse = Tolerance(residual=1.0)  # a convergence study: the coarse meshes are not meant to pass the certificate
    for N in (4, 8, 16):
        tr = transcribe(CANTILEVER, Mesh(N, 3))
        errs.append(abs(solve(tr, (alpha,), tolerance=coarse).w[tr.scalar["P"]] - closed_form(alpha)))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(5.5 < o < 6.5 for o in orders), (errs, orders)  # Gauss-Legendre of degree 3: order 2 d = 6


def test_natural_continuation_in_the_parameter_of_a_new_problem():
    tr = transcribe(CANTILEVER, Mesh(8, 5))
    s = solve(tr, (0.5,))
    alphas = np.linspace(0.5, 3.0, 11)
    res = follow(tr, s, "alpha", to=alphas)
    P = res.w[1:, tr.scalar["P"]]
    np.testing.assert_allclose(res.values[1:], alphas, rtol=0, atol=0)  # every target hit exactly
    np.testing.assert_allclose(P, [closed_form(a) for a in alphas], rtol=1e-10)
    assert res.parameter == "alpha" and res.success and np.all(res.residual <= 1e-4)


def test_explore_stops_at_the_requested_bound_without_a_fold():
    tr = transcribe(CANTILEVER, Mesh(8, 5))
    s = solve(tr, (0.5,))
    ex = follow(tr, s, "alpha", method="arclength", bounds=(0.0, 2.0))
    assert ex.stopped_by == "bounds" and not ex.folds
    assert ex.values[-1] == pytest.approx(2.0, abs=1e-12) and ex.corrector[-1] == "bound"  # landed on it
    np.testing.assert_allclose(ex.w[:, tr.scalar["P"]], [closed_form(a) for a in ex.values], rtol=1e-10)


def test_a_failed_solve_names_the_problem_and_parameters():
    tr = transcribe(CANTILEVER, Mesh(4, 3))
    bad = np.full(tr.n, np.nan)
    with pytest.raises(ProblemSolveError, match="cantilever not solved for alpha=1"):
        solve(tr, (1.0,), bad)


def test_a_problem_that_is_not_square_is_refused():
    wrong = FreeBoundaryProblem(name="wrong", phases=CANTILEVER.phases, unknowns=("P",), parameters=("alpha",),
                                conditions=lambda ends, q, p: _conditions(ends, q, p)[:4])
    with pytest.raises(ValueError, match="not square"):
        transcribe(wrong, Mesh(2, 3))


# ---------------------------------------------------------------------------
# the Bratu problem, followed through its fold and back (docs/layer.md)

BRATU = FreeBoundaryProblem(
    name="bratu",
    phases=(Phase("u", ("u", "v"), lambda z, q, p: [z.v, -p.lam * ca.exp(z.u)], lambda q, p: 1.0),),
    unknowns=(), parameters=("lam",),
    conditions=lambda ends, q, p: [("u(0) = 0", ends.u.start.u), ("u(1) = 0", ends.u.end.u)],
    guess=lambda tr, p: np.zeros(tr.n))


def bratu_exact(theta: float, x: np.ndarray) -> np.ndarray:
    """u(x) = -2 ln(cosh((x - 1/2) theta/2) / cosh(theta/4)), the solution at lam = theta^2 / (2 cosh^2(theta/4))."""
    return -2.0 * np.log(np.cosh((x - 0.5) * theta / 2) / np.cosh(theta / 4))


def test_bratu_followed_through_its_fold_and_back_against_the_closed_form():
    from scipy.optimize import brentq

    tr = transcribe(BRATU, Mesh(16, 5))
    branch = follow(tr, solve(tr, (1.0,)), "lam", method="arclength", bounds=(0.5, 4.0))
    # the fold: lam_c = 8 x^2 / cosh^2 x with x tanh x = 1
    x = brentq(lambda x: x * math.tanh(x) - 1.0, 1.0, 1.5)
    assert len(branch.folds) == 1
    assert abs(branch.folds[0].value - 8 * x**2 / math.cosh(x) ** 2) < 1e-10
    # through it and back: up from lam = 1 on the lower branch, down to lam = 0.5 on the upper one
    lam = branch.values
    i = int(np.argmax(lam))
    assert np.all(np.diff(lam[:i + 1]) > 0) and np.all(np.diff(lam[i:]) < 0)
    assert branch.stopped_by == "bounds" and lam[-1] == pytest.approx(0.5, abs=1e-12)
    xs = np.linspace(0.0, 1.0, 11)
    for w, lam_k in zip(branch.w, lam):
        u = tr.phases["u"].interpolate(w, xs)[0][:, 0]
        theta = 4.0 * math.acosh(math.exp(u[5] / 2))  # from u(1/2) = 2 ln cosh(theta/4)
        assert abs(theta**2 / (2 * math.cosh(theta / 4) ** 2) - lam_k) < 1e-9 * max(1.0, theta)
        np.testing.assert_allclose(u, bratu_exact(theta, xs), atol=1e-9)
    assert u[5] > 4.0  # the last point is far up the upper branch
    assert np.all(branch.residual <= 1e-4) and branch.corrector[0] == "start"
    assert np.array_equal(branch.value("lam"), lam)  # the branch answers in the problem's own names
    with pytest.raises(ValueError, match="no unknown or parameter"):
        branch.value("mu")


# ---------------------------------------------------------------------------
# one solution base, one error base


def test_every_solver_error_is_a_not_solved_error():
    from atl_ocp.ocp import NotSolvedError
    from atl_ocp.ocp.engine import FollowError
    from atl_ocp.solving.loop.continuation import ContinuationError
    from atl_ocp.solving.racquet import RacquetSolveError
    from atl_ocp.solving.loop.solve import SolveError
    from atl_ocp.solving.twisted import TwistedSolveError

    for cls in (ProblemSolveError, FollowError, SolveError, ContinuationError, TwistedSolveError, RacquetSolveError):
        assert issubclass(cls, NotSolvedError), cls
    assert not issubclass(ValueError, NotSolvedError)


def test_solutions_answer_in_their_problems_own_names():
    from atl_ocp import solve_loop
    from atl_ocp.ocp.solution import Solution
    from atl_ocp.solving.racquet import solve_racquet

    loop = solve_loop(0.2, 0.03)
    assert isinstance(loop, Solution)
    assert loop.value("s1") == loop.s1 and loop.value("H_C") == loop.H_C and loop.value("tau") == 0.03
    # the state u along A then B, the same as the sampled region fields
    np.testing.assert_allclose(loop.value("u", loop.A.s), loop.A.u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(loop.value("u", loop.B.s[1:]), loop.B.u[1:], rtol=1e-12, atol=1e-12)
    s, u = loop.sample("u", 7)
    assert s[0] == 0.0 and s[-1] == pytest.approx(loop.s2) and len(u) == 7
    s, sC = loop.sample("s_C", 3)  # a state of A only: sampled over A
    assert s[-1] == pytest.approx(loop.s1) and sC[-1] == pytest.approx(1.0, abs=1e-10)
    with pytest.raises(ValueError, match="no state"):
        loop.value("gamma", 0.1)
    with pytest.raises(ValueError, match="give the arc length"):
        loop.value("u")
    with pytest.raises(ValueError, match="must lie in"):
        loop.value("u", 2.0)
    with pytest.raises(ValueError, match="has no state 's_C'"):
        loop.value("s_C", 0.5 * (loop.s1 + loop.s2))
    racquet = solve_racquet(0.0)
    assert isinstance(racquet, Solution) and racquet.value("tau") == 0.0
    assert racquet.length() == pytest.approx(sum(racquet.transcription().lengths(racquet.w, racquet.parameter_values()).values()))
