"""Stability (reduced Hessian of the discretised energy) and self-contact of loops."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from atl_ocp.cli.solve import solution_json
from atl_ocp.analysis.contact import self_contact
from atl_ocp.analysis.energy import minimise_energy
from atl_ocp.solving.loop.solve import RegionFields, solve_loop
from atl_ocp.analysis.stability import energy_stability, loop_stability

TAU0_CURVE = (0.005, 0.02, 0.1, 0.2, 0.3, 0.4, 0.45, 0.48)


def test_tau0_loops_along_the_curve_are_stable():
    """Found: every zero-thickness loop from delta = 0.005 to 0.48 is a strict local minimum at fixed
    overlap; the smallest reduced-Hessian eigenvalue grows with the overlap (about 28 to 162), i.e. the
    loop stiffens as region B shortens. No fold or bifurcation along the tau = 0 family."""
    eig = []
    sol = None
    for d in TAU0_CURVE:
        sol = solve_loop(d, 0.0, guess=sol)
        st = loop_stability(sol)
        assert st.stable and st.kkt_residual < 1e-8
        eig.append(st.min_eigenvalue)
    assert np.all(np.diff(eig) > 0)
    assert 25 < eig[0] < 32 and 150 < eig[-1] < 170


def test_stability_eigenvalue_converges_and_agrees_between_constructions():
    sol = solve_loop(0.2, 0.0)
    e100 = loop_stability(sol, n=100).min_eigenvalue
    e200 = loop_stability(sol, n=200).min_eigenvalue
    assert e100 == pytest.approx(e200, rel=5e-3)
    # at tau = 0 the interface and inner problems coincide: the minimiser's own test gives the same number
    m = minimise_energy(0.2, 0.0, n=200)
    assert energy_stability(m).min_eigenvalue == pytest.approx(e200, rel=1e-8)


def test_stability_of_thick_loops_and_json():
    sol = solve_loop(0.2, 0.03)
    assert sol.stable and sol.min_eigenvalue > 0
    out = solution_json(sol)
    assert out["stable"] is True and out["physical"] is True
    assert out["gamma_energy"] == pytest.approx(sol.gamma("energy"), rel=1e-12)
    json.dumps(out)


@pytest.mark.parametrize("tau", [0.0, 0.03])
@pytest.mark.parametrize("delta", [0.02, 0.3, 0.45])
def test_ordinary_loops_are_physical(delta, tau):
    c = self_contact(solve_loop(delta, tau))
    assert c.physical and not c.crosses and c.reason == ""


def test_contact_flags_a_too_thick_strip():
    sol = solve_loop(0.3, 0.03)
    c = self_contact(sol)
    assert c.physical and c.clearance_overlap > 0.03
    # the same solution vector as a strip four times thicker (fields re-sampled at tau = 0.12: the centreline
    # of A is the same, C lies 0.12 further out) cannot exist: its layers' bodies overlap
    fat = dataclasses.replace(sol, tau=0.12)
    cf = self_contact(fat)
    assert not cf.physical and "tau" in cf.reason
    assert {v.condition for v in cf.violations} & {"overlap", "crossing"}


def _crossing_loop():
    """A loop whose region B is replaced by a polyline that passes through the overlap."""
    sol = solve_loop(0.2, 0.0)
    A = sol.A
    y_mid = 0.5 * A.y[-1]
    corners = np.array([[A.x[-1], A.y[-1]], [0.3, y_mid], [-0.2, y_mid], [0.0, 0.0]])
    seg = np.linspace(0.0, 1.0, 60)
    pts = np.vstack([a + (b - a) * seg[:-1, None] for a, b in zip(corners[:-1], corners[1:])] + [corners[-1:]])
    s = sol.s1 + np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    z = np.zeros(len(s))
    bad = dataclasses.replace(sol, s2=float(s[-1]))
    bad.__dict__["_fields"] = (sol.A, RegionFields(s, pts[:, 0], pts[:, 1], z, z, z, z, z), sol.C)  # the sampled fields, cached
    return bad


def test_contact_detects_crossing():
    bad = _crossing_loop()
    c = self_contact(bad)
    assert c.crosses and not c.physical and "crosses" in c.reason


def _drawn_notes(sol):
    """The texts (and the title) that draw_loop puts on a fresh Axes for ``sol``."""
    import matplotlib.pyplot as plt

    from atl_ocp.plotting.loops import draw_loop

    fig, ax = plt.subplots()
    try:
        draw_loop(ax, sol)
        return [t.get_text() for t in ax.texts], ax.get_title()
    finally:
        plt.close(fig)


def test_plot_marks_non_physical(tmp_path):
    from atl_ocp.plotting.loops import plot_loops

    bad = _crossing_loop()
    assert not bad.physical
    texts, title = _drawn_notes(bad)
    notes = [t for t in texts + [title] if "NON-PHYSICAL" in t]
    assert len(notes) == 1, (texts, title)
    # the note says why: the reason self_contact gives ("... crosses ...")
    assert bad.contact.reason and bad.contact.reason in notes[0] and "crosses" in notes[0]
    # an ordinary loop carries no such note
    good = solve_loop(0.2, 0.0)
    assert good.physical
    texts, title = _drawn_notes(good)
    assert not any("NON-PHYSICAL" in t for t in texts + [title]), (texts, title)
    # the figure file is still written
    path = tmp_path / "bad.png"
    plot_loops([bad, good], str(path))
    assert path.stat().st_size > 10_000


def test_interface_minimiser_is_a_strict_minimum_at_tau_003():
    m = minimise_energy(0.2, 0.03, n=100)
    st = energy_stability(m)
    assert st.front == "interface" and st.stable and st.kkt_residual < 1e-7
    # its eigenvalue is not the BVP's (a different constrained problem), but of the same size
    assert 0.5 < st.min_eigenvalue / loop_stability(solve_loop(0.2, 0.03)).min_eigenvalue < 2.0
