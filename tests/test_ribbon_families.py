"""The ribbon's certificate at the package's tolerance, and where its families end (pseudo-arclength)."""

import numpy as np
import pytest

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.problems import ribbon_wunderlich as wdecl
from atl_ocp.solving.ribbon import solve_ribbon
from atl_ocp.solving.ribbon_families import family_end


@pytest.mark.parametrize("width", [0.005, 0.02, 0.1, 0.5])
@pytest.mark.parametrize("centre", [0.5, 0.29])
@pytest.mark.parametrize("length", [1.0, 0.96, 0.2])
def test_b_phases_are_graded_towards_the_inflection(width, centre, length):
    f = np.array(wdecl.b_fractions(width, centre, length))
    assert len(f) == len(wdecl.B_PHASES) == 2 * wdecl.SIDE == 2 * (wdecl.LEVELS + 2)
    assert abs(f.sum() - 1.0) < 1e-14 and np.all(f > 0)
    left, right = f[:wdecl.SIDE], f[wdecl.SIDE:]
    assert left.sum() == pytest.approx(centre, abs=1e-15) and right.sum() == pytest.approx(1 - centre, abs=1e-15)
    # B's end phases at s1 and s2: a_end of their side, the boundary layer's scale (about 2 w on a long side)
    for side, end in ((centre * length, left[0]), ((1 - centre) * length, right[-1])):
        assert end * length == pytest.approx(wdecl.a_end(side, width), rel=1e-12) and end * length < side / 3
    # each nested region GRADING times the one around it: the two phases at the inflection are the shortest
    assert left[-1] == pytest.approx(centre * wdecl.middle_fraction(width) * wdecl.GRADING ** (wdecl.LEVELS - 1),
                                     rel=1e-12)
    assert np.allclose(left[2:] / centre, right[::-1][2:] / (1 - centre))
    assert np.all(np.diff(left[2:]) < 0) and np.all(np.diff(right[:-2]) > 0)


def test_the_inflection_is_the_loops_free_boundary():
    """Odd n: si is an unknown with A(si) = 0 at the joint B6 | B7; even n: si = (s1 + s2)/2; the ring: none."""
    from atl_ocp.ocp.transcription import Transcription

    for n, cond in ((1, "A(si) = m2 + m3 eta = 0"), (2, "si = (s1 + s2)/2"), (3, "A(si) = m2 + m3 eta = 0")):
        d = wdecl.wunderlich_declaration(n)
        assert d.unknowns == ("s1", "s2", "si")
        assert cond in Transcription(d, Mesh(2, 2)).condition_names  # square, with its condition
    assert wdecl.wunderlich_ring_declaration(1).unknowns == ()


@pytest.mark.parametrize("s1, width", [(0.02, 0.3), (0.3, 0.05), (0.45, 0.01)])
def test_a_is_cut_at_its_boundary_layers(s1, width):
    """A1 | A2 | A3 partition A, the ends about 4 w on a long overlap and s1/3 at most."""
    e = wdecl.a_end(s1, width)
    assert 0 < e < s1 / 3 and e < 4 * width

    class _Tr:
        scalar = {"s1": 0, "s2": 1}

    spans = wdecl.phase_spans(_Tr(), np.array([s1, 1.0 - s1]), width)  # no si given: B's midpoint
    names = list(spans)
    assert names == list(wdecl.A_PHASES + wdecl.B_PHASES)
    for a, b in zip(names[:-1], names[1:]):
        assert spans[a][0] + spans[a][1] == pytest.approx(spans[b][0], abs=1e-15)
    assert spans[names[-1]][0] + spans[names[-1]][1] == pytest.approx(1.0 - s1, abs=1e-14)


def test_the_wunderlich_default_tolerance_is_the_packages():
    from atl_ocp.solving.ribbon_wunderlich import DEFAULT_TOLERANCE

    assert DEFAULT_TOLERANCE == Tolerance()


def test_the_one_switch_family_stops_where_its_crossing_turns_tangential_not_at_a_fold():
    """Pseudo-arclength in delta on the one-switch declaration: delta keeps rising (no fold) until the
    switch's crossing is no longer transversal (delta* = 0.2348), where the declaration admits no point."""
    start = solve_ribbon(0.2, 1, 0.0, writhe_points=8)
    fam = family_end(start, "delta", 0.3, step=0.02)
    assert fam.stopped_by == "loss" and fam.fold is None
    assert np.all(np.diff(fam.values) >= 0) and np.all(np.diff(fam.energy) > 0)
    assert 0.2346 < fam.largest < 0.2349
    assert max(fam.max_t_over_k) == pytest.approx(1.0, abs=1e-9)


def test_family_end_refuses_a_width_for_sadowsky():
    start = solve_ribbon(0.2, 1, 0.0, writhe_points=8)
    with pytest.raises(ValueError, match="Wunderlich"):
        family_end(start, "width", 0.3)


# Wunderlich: the first build of its CasADi functions takes about a minute, so these are slow.

@pytest.mark.slow
@pytest.mark.parametrize("width", [0.01, 0.1])
def test_wunderlich_band_meets_the_packages_tolerance(width):
    """The graded phases certify at 1e-4 (one middle phase needed 1e-3), down to w/L = 0.01."""
    sol = solve_ribbon(0.0, 1, width, writhe_points=400)  # the link needs a writhe polygon this fine
    assert sol.tolerance.residual == 1e-4 and sol.residual < 1e-4 and sol.max_abs_v > 1.99
    assert abs(sol.link - 0.5) < 1e-5


@pytest.mark.slow
def test_a_wunderlich_loop_at_a_long_overlap_meets_the_packages_tolerance():
    """A's boundary layers (A in one phase: 4.5e-4 at w/L = 0.05, delta = 0.32) are resolved by A1 | A2 | A3."""
    from atl_ocp.solving.ribbon_wunderlich import continued

    sol = continued(solve_ribbon(0.2, 1, 0.05, writhe_points=8), delta=0.32, writhe_points=400)
    assert sol.residual < 1e-4 and sol.tolerance.residual == 1e-4 and abs(sol.link - 0.5) < 1e-5


@pytest.mark.slow
def test_wunderlich_energy_is_mesh_converged_on_the_graded_phases():
    a = solve_ribbon(0.0, 1, 0.1, writhe_points=8)
    b = solve_ribbon(0.0, 1, 0.1, mesh=Mesh(20, 5), writhe_points=8)
    assert b.residual < a.residual and abs(a.energy - b.energy) < 1e-8 * a.energy


def test_atl_curve_says_where_the_sadowsky_curve_holds_the_flat_arc(tmp_path, capsys):
    from atl_ocp.cli import main

    rc = main(["curve", "--half-twists", "1", "--model", "ribbon", "--width", "0", "--points", "2",
               "--out", str(tmp_path / "c.csv"), "--plot", str(tmp_path / "c.png")])
    out = capsys.readouterr().out
    assert rc == 0 and "B holds a flat arc on |t| > |k|" in out and "delta 0.001 to 0.45" in out


@pytest.mark.slow
def test_the_symmetric_wide_loop_is_labelled_unstable_when_the_discrete_ribbon_leaves_it():
    """w/L = 0.3, delta = 0.2: the flip-symmetric loop (144.737, continued from w/L = 0.2) is not a minimum.

    The discrete ribbon started on it descends to an asymmetric state about 6 % lower (the collocation's
    asymmetric equilibrium has energy 135.093): the label must say UNSTABLE, not report the lower state's
    positive eigenvalue as this one's.
    """
    from atl_ocp.solving.ribbon import label_stability
    from atl_ocp.solving.ribbon_wunderlich import continued

    sym = continued(solve_ribbon(0.2, 1, 0.2, writhe_points=8), width=0.3)
    assert abs(sym.switches[0] - 0.5) < 1e-3 and sym.residual < 1e-4
    lab = label_stability(sym, 100)
    assert lab.stable is False and lab.smallest_eigenvalue != lab.smallest_eigenvalue
    assert "UNSTABLE" in lab.stability_note and "lower" in lab.stability_note


@pytest.mark.slow
def test_beside_the_unstable_wide_loop_the_stable_asymmetric_one_is_returned_certified():
    """w/L = 0.3, delta = 0.2: the discrete ribbon's descent off the symmetric loop (144.737), re-converged.

    The asymmetric loop (inflection off B's midpoint, 135.093) was certified at 1e-3 only while the graded
    phases were centred on B's midpoint; with the inflection a free boundary it meets the package's 1e-4.
    """
    from atl_ocp.solving.ribbon import label_stability
    from atl_ocp.solving.ribbon_wunderlich import continued

    sym = continued(solve_ribbon(0.2, 1, 0.2, writhe_points=8), width=0.3)
    lab = label_stability(sym, 100)
    new = lab.stable_state
    assert lab.stable is False and new is not None, lab.stable_state_note
    assert new.residual < 1e-4 and new.tolerance == Tolerance()
    assert new.energy < 0.95 * sym.energy and new.energy == pytest.approx(135.0931, abs=1e-3)
    assert abs(new.link - 0.5) < 1e-6 and new.stable is True and new.smallest_eigenvalue > 0
    assert len(new.switches) == 1 and abs(new.switches[0] - 0.5) > 0.1  # off B's midpoint: not flip-symmetric


def test_the_moment_of_a_discrete_start_is_kirchhoffs_fitted_to_the_law_of_A():
    """``M`` integrated from ``M' = -u x M + (nb2, -nb1, 0)`` with its constants fitted to ``A = M2 + M3 eta``."""
    from scipy.integrate import solve_ivp

    from atl_ocp.solving.ribbon_stable import _moment

    s = np.linspace(0.0, 1.0, 801)
    k, t = 6.0 * np.cos(2 * np.pi * s) + 1.0, 2.0 + np.sin(6 * s)
    nb = np.stack([np.cos(3 * s), 2 * np.sin(s), 0.5 + s], axis=1)
    eta = 0.8 * np.sin(2 * np.pi * s + 0.3)

    def rhs(x, m):
        kk, tt = np.interp(x, s, k), np.interp(x, s, t)
        n1, n2 = np.interp(x, s, nb[:, 0]), np.interp(x, s, nb[:, 1])
        u = np.array([0.0, kk, tt])
        return -np.cross(u, m) + np.array([n2, -n1, 0.0])

    true = solve_ivp(rhs, (0, 1), [3.0, -2.0, 5.0], t_eval=s, rtol=1e-10, atol=1e-12, max_step=1e-3).y.T
    M = _moment(s, k, t, nb, true[:, 1] + eta * true[:, 2], eta)
    assert np.max(np.abs(M - true)) < 1e-3 * np.max(np.abs(true))


def test_the_stable_state_line_says_what_was_found_or_why_not():
    from types import SimpleNamespace

    from atl_ocp.cli.ribbon import _stable_state_line

    new = SimpleNamespace(energy=135.0931, gamma_paper=252.87, gamma_energy=143.12, link=0.5, switches=(0.6246,),
                          residual=2e-5, stability_note="STABLE at fixed overlap (smallest eigenvalue 85)")
    sol = SimpleNamespace(energy=144.737, link=0.5, stable_state=new, stable_state_note="re-converged")
    line = _stable_state_line(sol)
    assert "135.0931" in line and "6.7 % lower" in line and "STABLE" in line and "s = 0.6246" in line
    assert "another link" not in line
    none = SimpleNamespace(energy=190.998, link=0.5, stable_state=None,
                           stable_state_note="the descended state's inflection lies in the overlap A")
    assert _stable_state_line(none).startswith("not found (the descended state's inflection lies in the overlap A")


@pytest.mark.slow
def test_a_symmetric_loop_left_for_a_state_only_slightly_lower_is_labelled_unstable():
    """w/L = 0.3, delta = 0.02: the discrete ribbon leaves the symmetric loop (83.546) for one 0.4 % lower.

    Within the 2 % energy margin, but its frames move by about 0.9 (1e-2 at most where it stays): the label
    must not report the other state's eigenvalue as this one's, and the state beside it is returned.
    """
    from atl_ocp.solving.ribbon import SHAPE_MARGIN, label_stability

    sym = solve_ribbon(0.02, 1, 0.3, writhe_points=8)
    assert abs(sym.switches[0] - 0.5) < 1e-6 and sym.residual < 1e-4
    lab = label_stability(sym, 100)
    assert lab.stable is False and "frames moved" in lab.stability_note and SHAPE_MARGIN < 0.5
    new = lab.stable_state
    assert new is not None and new.residual < 1e-4 and new.stable is True
    assert new.energy < sym.energy * (1 - 1e-3) and abs(new.switches[0] - 0.5) > 0.05 and abs(new.link - 0.5) < 1e-6


@pytest.mark.slow
def test_a_narrow_wunderlich_loop_is_certified_and_lies_between_sadowsky_and_a_wider_strip():
    """w/L = 0.02, delta = 0.2: with B's outer phase in one piece the certificate was lost next to s1 (p_eta,
    eta's boundary layer about w wide) from delta = 0.034 on; B's end phases resolve it."""
    from atl_ocp.solving.ribbon import ribbon_curve

    narrow = ribbon_curve([0.02, 0.05, 0.1, 0.2], 1, 0.02, writhe_points=400)[-1]
    assert narrow.tolerance == Tolerance() and narrow.residual < 1e-4 and abs(narrow.link - 0.5) < 1e-5
    sadowsky, wider = solve_ribbon(0.2, 1, 0.0, writhe_points=8), solve_ribbon(0.2, 1, 0.05, writhe_points=8)
    assert sadowsky.energy < narrow.energy < wider.energy
    assert sadowsky.gamma_paper < narrow.gamma_paper < wider.gamma_paper


@pytest.mark.slow
def test_the_wide_asymmetric_loop_is_followed_past_the_layer_at_s1():
    """w/L = 0.4: the stable asymmetric loop's curve in delta stopped at 0.0356 (certificate lost in B's outer
    phase next to s1, in m2); with B's end phases it passes delta = 0.1 certified, still asymmetric."""
    from atl_ocp.solving.ribbon import label_stability
    from atl_ocp.solving.ribbon_wunderlich import DIRECT_WIDTH, continued

    sym = solve_ribbon(0.02, 1, 0.4, writhe_points=8)  # wider than DIRECT_WIDTH: through w/L = 0.1 and the width
    assert 0.4 > DIRECT_WIDTH and "continuation in width" in sym.status and sym.residual < 1e-4
    asym = label_stability(sym, 100).stable_state
    assert asym is not None and asym.energy < sym.energy * (1 - 1e-2) and abs(asym.switches[0] - 0.5) > 0.1
    far = continued(continued(asym, delta=0.05), delta=0.1, writhe_points=400)
    assert far.residual < 1e-4 and far.tolerance == Tolerance() and abs(far.link - 0.5) < 1e-5
    assert abs(far.switches[0] - 0.5) > 0.1 and far.energy > asym.energy and far.gamma_paper > asym.gamma_paper


@pytest.mark.slow
def test_a_descent_too_coarse_for_newton_is_mapped_again_from_a_finer_discrete_ribbon():
    """w/L = 0.3, delta = 0.05: from the 100-edge descent's shape Newton diverges; from 200 edges it converges to
    the stable asymmetric state, the one continuation from delta = 0.1 reaches (88.3714602034)."""
    from atl_ocp.solving.ribbon import label_stability, solve_ribbon
    from atl_ocp.solving.ribbon_wunderlich import continued

    near = solve_ribbon(0.1, 1, 0.3, writhe_points=8)
    sym = continued(near, delta=0.05)
    lab = label_stability(sym, 100)
    new = lab.stable_state
    assert lab.stable is False and new is not None, lab.stable_state_note
    assert "200 edges" in new.status and new.residual < 1e-4 and new.stable is True
    by_continuation = continued(label_stability(near, 100).stable_state, delta=0.05)
    assert abs(new.energy - by_continuation.energy) < 1e-8 * new.energy < sym.energy - new.energy
    assert abs(new.gamma_paper - by_continuation.gamma_paper) < 1e-6 * new.gamma_paper
