"""The Wunderlich Moebius loop whose inflection lies in the overlap A (atl_ocp/problems/ribbon_wunderlich_a.py).

At delta = 0.45, w/L = 0.05 the flip-symmetric loop (inflection on B, 190.998) is unstable: the discrete ribbon
started on it descends to a state whose inflection lies in A. That state is re-converged on the declaration with
the inflection in A, certified, labelled, and its energy criterion checked by finite differences (slow: the
Wunderlich functions take minutes to build the first time).
"""

from __future__ import annotations

import numpy as np
import pytest

from atl_ocp.ocp.collocation import Mesh
from atl_ocp.ocp.tolerance import Tolerance
from atl_ocp.ocp.transcription import transcribe
from atl_ocp.problems import ribbon_wunderlich as wdecl
from atl_ocp.problems.ribbon_wunderlich_a import (
    A_PHASES,
    B_PHASES,
    INFLECTION_AFTER,
    phase_spans,
    wunderlich_a_declaration,
)


@pytest.mark.parametrize("s1, si, width", [(0.45, 0.025, 0.05), (0.45, 0.419, 0.1), (0.2, 0.1, 0.05), (0.05, 0.01, 0.3)])
def test_a_is_graded_around_its_inflection_and_cut_at_its_ends(s1, si, width):
    tr = transcribe(wunderlich_a_declaration(1), Mesh(4, 3))
    w = np.zeros(tr.n)
    w[tr.scalar["s1"]], w[tr.scalar["s2"]], w[tr.scalar["si"]] = s1, 1.0 - s1, si
    spans = phase_spans(tr, w, width)
    assert list(spans) == list(A_PHASES + B_PHASES) and all(length > 0 for _, length in spans.values())
    ends = [start + length for start, length in spans.values()]
    assert np.allclose([start for start, _ in spans.values()][1:], ends[:-1], atol=1e-15)  # contiguous
    assert abs(ends[len(A_PHASES) - 1] - s1) < 1e-14 and abs(ends[-1] - (1.0 - s1)) < 1e-14
    assert abs(sum(spans[INFLECTION_AFTER]) - si) < 1e-14  # the joint of A's innermost phases is si
    inner = spans[INFLECTION_AFTER][1]
    assert inner < 0.01 * si and spans[A_PHASES[0]][1] == pytest.approx(wdecl.a_end(si, width))


def test_the_inflection_in_a_is_declared_for_odd_half_twists_only():
    with pytest.raises(ValueError, match="odd number of half-twists"):
        wunderlich_a_declaration(2)
    assert "A(si) = m2 + m3 eta = 0" in transcribe(wunderlich_a_declaration(1), Mesh(4, 3)).condition_names


@pytest.fixture(scope="module")
def loop_and_state():
    from atl_ocp.solving.ribbon import label_stability, solve_ribbon
    from atl_ocp.solving.ribbon_wunderlich import continued

    sym = continued(solve_ribbon(0.2, 1, 0.1, writhe_points=8), delta=0.45, width=0.05)
    return sym, label_stability(sym, 100)


@pytest.mark.slow
def test_beside_the_unstable_loop_at_delta_045_the_stable_state_has_its_inflection_in_a(loop_and_state):
    """w/L = 0.05, delta = 0.45: the symmetric loop (190.998) is left for a state about 7.6 % lower, certified."""
    sym, lab = loop_and_state
    assert sym.inflection_in == "B" and abs(sym.switches[0] - 0.5) < 1e-6 and sym.residual < 1e-4
    assert lab.stable is False, lab.stability_note
    new = lab.stable_state
    assert new is not None, lab.stable_state_note
    assert new.inflection_in == "A" and "overlap A" in lab.stable_state_note
    assert new.residual < 1e-4 and new.tolerance == Tolerance()
    assert new.energy < 0.95 * sym.energy and abs(new.link - 0.5) < 1e-6
    assert len(new.switches) == 1 and 0.0 < new.switches[0] < new.s1  # one inflection, in A
    assert new.stable is True and new.smallest_eigenvalue > 0
    assert new.gamma_paper < sym.gamma_paper and new.gamma_energy < sym.gamma_energy
    assert new.transcription().problem.name == "wunderlich_a1"


@pytest.mark.slow
def test_the_energy_criterion_of_the_state_with_its_inflection_in_a_is_the_peeling_derivative(loop_and_state):
    """gamma_energy (the Hamiltonian's jump at s1) = e_delta (1 - delta) - e - omega e_omega on that state."""
    from atl_ocp.solving.ribbon_wunderlich import continued

    new = loop_and_state[1].stable_state
    assert new is not None
    delta, width, h = new.delta, new.width, 1e-4
    e = {key: continued(new, delta + dd, width + dw).energy
         for key, (dd, dw) in {"d+": (h, 0), "d-": (-h, 0), "w+": (0, h), "w-": (0, -h)}.items()}
    e_delta, e_omega = (e["d+"] - e["d-"]) / (2 * h), (e["w+"] - e["w-"]) / (2 * h)
    g_fd = e_delta * (1 - delta) - new.energy - width * e_omega
    assert abs(g_fd - new.gamma_energy) < 1e-5 * new.gamma_energy


@pytest.mark.slow
def test_a_loop_left_for_a_lower_state_its_discretisation_puts_higher_is_labelled_unstable():
    """w/L = 0.2, delta = 0.2: the discrete ribbon leaves the symmetric loop (100.695; frames moved by about 0.39)
    for an asymmetric state that it puts 0.08 % above it, but whose collocation energy is 0.08 % below it."""
    from atl_ocp.solving.ribbon import label_stability, solve_ribbon

    sym = solve_ribbon(0.2, 1, 0.2)
    assert abs(sym.switches[0] - 0.5) < 1e-6 and sym.residual < 1e-4
    lab = label_stability(sym, 100)
    assert lab.stable is False and "leaves it" in lab.stability_note and "lower" in lab.stability_note
    new = lab.stable_state
    assert new is not None and new.inflection_in == "B" and new.residual < 1e-4 and new.stable is True
    assert sym.energy * (1 - 2e-3) < new.energy < sym.energy * (1 - 1e-4) and abs(new.link - 0.5) < 1e-6
    assert len(new.switches) == 1 and abs(new.switches[0] - 0.5) > 0.02  # off B's midpoint: asymmetric
