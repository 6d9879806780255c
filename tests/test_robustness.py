"""Admissibility of the strip's body, branch selection, argument validation and the quoted failing commands."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from atl_ocp.analysis.contact import self_contact
from atl_ocp.cli import main
from atl_ocp.ocp.collocation import Mesh
from atl_ocp.solving.loop.solve import SolveError, Tolerance, solve_loop


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------
# admissibility


def test_thick_loop_of_the_issue_is_unphysical_with_where_and_why():
    sol = solve_loop(0.2, 0.15)
    c = sol.contact
    assert not sol.physical
    conds = {v.condition: v for v in c.violations}
    # B's curvature there is 23/L: |u| tau/2 = 1.93 > 1, so B's inner face would have a negative radius
    assert conds["curvature"].region == "B" and conds["curvature"].amount == pytest.approx(c.curvature - 1)
    assert c.curvature > 1.7
    assert "overlap" in conds or "crossing" in conds


@pytest.mark.parametrize("delta", [0.02, 0.2, 0.45])
def test_thin_loops_are_physical(delta):
    c = solve_loop(delta, 0.03).contact
    assert c.physical and c.curvature < 1 and c.violations == ()


def test_curvature_condition_just_inside_and_outside():
    """The same shape re-sampled at a thickness just below and above 2/max|u| (where a face radius is 0)."""
    sol = solve_loop(0.1, 0.0)
    umax = float(max(np.max(np.abs(sol.A.u)), np.max(np.abs(sol.B.u))))
    t_crit = 2.0 / umax
    # A replaced tau changes C's curvature too; use a shape whose C is checked as well: compare the
    # curvature margin reported against the definition
    for f in (0.99, 1.01):
        s = dataclasses.replace(sol, tau=f * t_crit)
        c = self_contact(s)
        u_all = np.concatenate([np.abs(s.A.u), np.abs(s.B.u), np.abs(s.C.u)])
        assert c.curvature == pytest.approx(float(u_all.max()) * s.tau / 2, rel=1e-12)
        assert any(v.condition == "curvature" for v in c.violations) == (c.curvature >= 1)


def test_overlap_just_inside_and_outside():
    """At tau = 0.1 the family turns from physical to overlapping near delta = 0.2226 (measured by atl curve)."""
    ok = solve_loop(0.20, 0.1)
    assert ok.physical and ok.contact.clearance_overlap > 0.1
    sols = [solve_loop(d, 0.1) for d in (0.2226, 0.2232)]
    flags = [s.contact.physical for s in sols]
    assert flags[-1] is False
    bad = sols[-1].contact
    v = [v for v in bad.violations if v.condition in ("overlap", "crossing")][0]
    assert {v.region, v.region_other} == {"A", "B"}
    if not flags[0]:  # just inside: at most a sliver
        assert all(x.amount < 0.01 for x in sols[0].contact.violations)


def test_known_crossing_of_a_drawn_shape():
    """A circle of circumference 1 - delta with B run straight through the overlap crosses it."""
    from atl_ocp.solving.loop.solve import RegionFields

    sol = solve_loop(0.2, 0.03)
    A = sol.A
    pts = np.column_stack([np.linspace(A.x[-1], -0.2, 50), np.linspace(A.y[-1], 0.5 * A.y[-1], 50)])
    pts = np.vstack([pts, np.column_stack([np.linspace(-0.2, sol.B.x[-1], 50), np.linspace(0.5 * A.y[-1], sol.B.y[-1], 50)])])
    s = sol.s1 + np.r_[0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    th = np.r_[np.arctan2(*np.diff(pts, axis=0).T), np.arctan2(*(pts[-1] - pts[-2]))]
    z = np.zeros(len(s))
    bad = dataclasses.replace(sol, s2=float(s[-1]))
    bad.__dict__["_fields"] = (sol.A, RegionFields(s, pts[:, 0], pts[:, 1], th, z, z, z, z), sol.C)
    c = self_contact(bad)
    assert not c.physical and c.crosses


def test_overhang_is_part_of_the_body():
    sol = solve_loop(0.2, 0.03)
    assert self_contact(sol, overhang=0.05).physical
    with pytest.raises(ValueError, match="overhang"):
        self_contact(sol, overhang=-1.0)


# ---------------------------------------------------------------------------
# branch


def test_teardrop_loop_beyond_the_fold_is_refused_and_reachable_on_purpose():
    with pytest.raises(SolveError, match="folds at delta=0.2425"):
        solve_loop(0.4428, 0.0986)
    other = solve_loop(0.4428, 0.0986, branch="other")
    assert other.branch.startswith("other") and not other.physical
    assert other.u_A_s1 < 0 and other.s1 < other.delta


def test_principal_label_and_tau0():
    assert solve_loop(0.2, 0.03).branch == "principal"
    assert solve_loop(0.2, 0.0).branch == "principal"
    assert solve_loop(0.2, 0.03, branch="any").branch == "unchecked"
    with pytest.raises(ValueError, match="branch"):
        solve_loop(0.2, 0.03, branch="x")


# ---------------------------------------------------------------------------
# API types


@pytest.mark.parametrize("bad", ["0.1", b"0.1", True, np.array(0.1), np.array([0.1]), None])
def test_non_numbers_are_refused(bad):
    with pytest.raises(TypeError):
        solve_loop(bad, 0.03)
    with pytest.raises(TypeError):
        solve_loop(0.1, bad)


def test_api_argument_types():
    with pytest.raises(ValueError, match="too large"):
        solve_loop(10**400, 0.03)
    for kw in ({"mesh": "abc"}, {"mesh": 12}, {"tolerance": "x"}, {"guess": "x"}, {"samples": 2.5}, {"refine": 1.0}):
        with pytest.raises(TypeError):
            solve_loop(0.1, 0.03, **kw)
    for kw in ({"samples": -5}, {"refine": -1}, {"refine": 99}, {"mesh": Mesh(1000)}):
        with pytest.raises(ValueError):
            solve_loop(0.1, 0.03, **kw)
    for kw in ({"residual": math.inf}, {"ipopt": 0.0}, {"constraints": -1.0}, {"residual": "1"}):
        with pytest.raises((ValueError, TypeError)):
            Tolerance(**kw)
    with pytest.raises(ValueError):
        Mesh(True)
    r = repr(solve_loop(0.1, 0.0).A)
    assert r.startswith("RegionFields(n=201") and "s=[0, 0.1]" in r


# ---------------------------------------------------------------------------
# command line: the quoted commands


@pytest.mark.parametrize("argv, flag", [
    (["solve", "--delta", "0.1", "--intervals", "100000"], "--intervals"),
    (["check", "--delta", "0.2", "--n", "100000"], "--n"),
    (["curve", "--points", "100000000"], "--points"),
    (["gc", "--length", "1e308", "--thickness", "0.001", "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5",
      "--min-overlap", "0.02"], "--length"),
    (["gc", "--length", "0.1", "--thickness", "1e-300", "--width", "1e-300", "--youngs", "1e6", "--poisson", "0.5",
      "--min-overlap", "0.02"], "--thickness"),
    (["gc", "--length", "0.1", "--thickness", "0.001", "--width", "0.01", "--youngs", "-1e6", "--poisson", "0.5",
      "--min-overlap", "0.02"], "--youngs"),
    (["gc", "--length", "0.1", "--thickness", "0.001", "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5",
      "--min-overlap", "-0.004"], "--min-overlap"),
    (["gc", "--length", "0.1", "--thickness", "0.001", "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5",
      "--min-overlap", "0.02", "--mc", "10000000000"], "--mc"),
    (["gc", "--length", "0.1", "--thickness", "0.001", "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5",
      "--min-overlap", "0.02", "--racquet-width", "0"], "--racquet-width"),
    (["image", "photo.png", "--sigma", "1e6"], "--sigma"),
    (["image", "photo.png", "--step", "1e-6"], "--step"),
])
def test_bounds_name_the_flag(capsys, argv, flag):
    code, out, err = _run(capsys, *argv)
    assert code == 2 and flag in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_file_name_errors_are_one_line(capsys, tmp_path):
    long = str(tmp_path / ("a" * 300 + ".png"))
    code, _, err = _run(capsys, "solve", "--delta", "0.1", "--plot", long)
    assert code == 2 and "too long" in err
    code, _, err = _run(capsys, "paths", str(tmp_path / "nonexist.csv"))
    assert code == 2 and "No such file" in err and "Errno" not in err
    same = str(tmp_path / "same.png")
    code, _, err = _run(capsys, "curve", "--out", same, "--plot", same, "--points", "2")
    assert code == 2 and "same file" in err and not (tmp_path / "same.png").exists()


def test_cli_refines_like_the_api_and_reports_unphysical(capsys):
    code, out, err = _run(capsys, "solve", "--delta", "0.2", "--tau", "0.15")
    assert code == 0 and "physical     : NO: curvature" in out and "branch       : principal" in out


def test_failure_never_says_converged(capsys):
    code, _, err = _run(capsys, "check", "--delta", "1e-9")
    assert code == 2 and "--delta" in err  # refused as input now (below 1e-6)
    with pytest.raises(SolveError) as ei:
        solve_loop(1e-9, 0.0)
    assert "status Newton: converged" not in str(ei.value)


def test_gc_of_an_other_branch_loop_warns(capsys):
    # L = 0.1 m, Delta = 0.0443 m, t = 0.00986 m: (0.443, 0.0986) lies beyond the fold at 0.2426
    code, out, err = _run(capsys, "gc", "--length", "0.1", "--thickness", "0.00986", "--width", "0.01",
                          "--youngs", "1e6", "--poisson", "0.5", "--min-overlap", "0.0443")
    assert "Traceback" not in err
    assert code != 0 or "WARNING" in out


def test_stable_near_the_cap_is_not_an_input_error(capsys):
    code, out, err = _run(capsys, "solve", "--delta", "0.4999993578615936")
    assert code == 0 and "stable" in out


@pytest.mark.parametrize("after", [1.0, 4.0])
def test_ctrl_c_exits_130_without_traceback(after):
    """SIGINT while the modules load and while IPOPT runs (the 48-interval solve at (0.3, 0.1) runs IPOPT for ~30 s)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    p = subprocess.Popen([sys.executable, "-m", "atl_ocp.cli", "solve", "--delta", "0.3", "--tau", "0.1",
                          "--intervals", "48"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "Traceback" not in err and err.strip().endswith("atl: interrupted")
    assert time.perf_counter() - t0 < 10


def test_huge_photograph_and_overflowing_csv_rows_are_refused(capsys, tmp_path):
    from PIL import Image

    big = tmp_path / "big.png"
    Image.new("L", (10000, 10000)).save(big)
    code, _, err = _run(capsys, "image", str(big))
    assert code == 2 and "10000 x 10000" in err and err.count("\n") == 1
    rows = tmp_path / "b.csv"
    rows.write_text("L_m,t_m,Delta_initial_m,Delta_final_m,outcome\n1e308,0.001,0.01,,equilibrium\n")
    code, _, err = _run(capsys, "paths", str(rows), "--width", "0.01", "--youngs", "1e6", "--poisson", "0.5",
                        "--gc", "0.002")
    assert code == 2 and "L_m must be in" in err and "Traceback" not in err


def test_time_limit_stops_a_long_solve(capsys):
    import time

    t0 = time.perf_counter()
    code, _, err = _run(capsys, "--time-limit", "2", "solve", "--delta", "0.3", "--tau", "0.1", "--intervals", "48")
    assert code == 1 and "time limit of 2 s" in err and time.perf_counter() - t0 < 15


# ---------------------------------------------------------------------------
# explicit fine meshes, the stability test near the cap, the failure hint (issue 13, last gaps)

#: Bound (s) on an explicit-mesh solve of the issue on the shared 2-core machine (measured 5-15 s; it raised
#: after 220-377 s before an explicit fine mesh started as the default call does).
EXPLICIT_MESH_BOUND = 60.0


def test_explicit_fine_mesh_returns_the_default_loop_within_the_bound():
    import time

    d, t = 0.24786065062080775, 0.16620098514145157
    default = solve_loop(d, t)
    t0 = time.perf_counter()
    fine = solve_loop(d, t, mesh=Mesh(48))
    assert time.perf_counter() - t0 < EXPLICIT_MESH_BOUND
    assert fine.mesh == Mesh(48) and fine.residual <= fine.tolerance.residual
    assert fine.s1 == pytest.approx(default.s1, abs=1e-6) and fine.branch == "principal"
    assert "carried over from the certified loop" in fine.status
    # a warm start onto 48 x 7 is Newton's (its violation stalls at 3.5e-10, within tol.constraints = 1e-9)
    warm = solve_loop(d, t, guess=default, mesh=Mesh(48, 7))
    assert warm.status.startswith("Newton") and warm.s1 == pytest.approx(default.s1, abs=1e-6)


def test_explicit_mesh_beyond_the_fold_is_refused_within_the_bound(capsys):
    import time

    t0 = time.perf_counter()
    code, _, err = _run(capsys, "solve", "--delta", "0.3", "--tau", "0.1", "--intervals", "48")
    assert time.perf_counter() - t0 < EXPLICIT_MESH_BOUND
    assert code == 1 and "folds at delta=0.2401" in err and "--intervals" not in err and err.count("\n") == 1


def test_stability_near_the_cap_is_determined_or_honestly_undetermined(capsys, monkeypatch):
    import json

    from atl_ocp.analysis import stability

    sol = solve_loop(0.4999993578615936, 0.0)
    st = sol.stability
    assert st.determined and st.stable and st.kkt_residual <= st.kkt_floor  # above 1e-8: the rounding level
    # a KKT system that Newton cannot solve: undetermined, not an exception
    monkeypatch.setattr(stability, "_polish", lambda prob, x0, p, tol, max_iter: (x0, [0.0] * 4, 1.0, None))
    again = solve_loop(0.3, 0.0)
    assert again.stable is None and "no KKT point" in again.stability.reason
    code, out, err = _run(capsys, "solve", "--delta", "0.3")
    assert code == 0 and "stable       : undetermined (no KKT point" in out
    code, out, _ = _run(capsys, "solve", "--delta", "0.3", "--json")
    rec = json.loads(out)
    assert code == 0 and rec["stable"] is None and rec["min_eigenvalue"] is None


@pytest.mark.parametrize("given, last, expected", [
    ((None, None, None), Mesh(12), "; tried the default mesh 12 x 5; a finer mesh may help: try --intervals 24"),
    ((None, None, None), Mesh(48), "; tried the default mesh 12 x 5, refined up to 48 x 5; a finer mesh may help: "
                                   "try --intervals 96"),
    ((48, None, None), Mesh(48), "; tried --intervals 48; a finer mesh may help: try --intervals 96"),
    ((150, 6, None), Mesh(150, 6), "; tried --intervals 150 --degree 6; a finer mesh may help: try --intervals 200"),
    ((200, None, None), Mesh(200), "; tried --intervals 200; no finer mesh is accepted (200 intervals is the largest)"),
    ((None, 7, None), None, "; tried --intervals 12 --degree 7; a finer mesh may help: try --intervals 24"),
])
def test_failure_hint_names_what_was_tried_and_what_next(given, last, expected):
    import argparse

    from atl_ocp.cli import mesh_hint

    args = argparse.Namespace(intervals=given[0], degree=given[1], scheme=given[2])
    assert mesh_hint(args, SolveError(0.3, 0.1, "Maximum_Iterations_Exceeded", 1.0, mesh=last)) == expected
    assert mesh_hint(args, SolveError(0.3, 0.1, "beyond a fold", math.nan)) == ""


def test_family_trace_stopped_beyond_delta_answers_as_the_whole_trace():
    """The branch check traces the family only two points beyond the delta asked: the same points up to there."""
    from atl_ocp.solving.loop import branch
    from atl_ocp.solving.loop.solution import DEFAULT_MESH

    tol = Tolerance()
    part = branch._trace_family(0.03, DEFAULT_MESH, tol, 0.2, natural=False)
    whole = branch._trace_family(0.03, DEFAULT_MESH, tol, None)
    assert not part.complete and whole.complete and part.covers(0.2) and len(part.delta) < len(whole.delta)
    k = len(part.delta)
    assert np.array_equal(part.delta, whole.delta[:k]) and np.array_equal(part.w, whole.w[:k])
    assert part.s1_at(0.2) == whole.s1_at(0.2)


@pytest.mark.parametrize("tau, delta", [(0.03, 0.2), (0.05, 0.43), (0.1, 0.2)])
def test_natural_family_trace_answers_as_the_pseudo_arclength_one(tau, delta):
    """The branch check's natural trace (compiled steps, no SciPy) gives the family's s1 at delta as the
    pseudo-arclength trace does (to its cubic interpolation), and passes through delta itself."""
    from atl_ocp.solving.loop import branch
    from atl_ocp.solving.loop.solution import DEFAULT_MESH

    tol = Tolerance()
    nat = branch._trace_natural(tau, DEFAULT_MESH, tol, delta)
    arc = branch._trace_family(tau, DEFAULT_MESH, tol, None, natural=False)
    assert nat is not None and not nat.complete and nat.covers(delta) and nat.fold is None
    assert delta in nat.delta.tolist() and np.all(np.diff(nat.delta) > 0)
    assert nat.s1_at(delta) == pytest.approx(arc.s1_at(delta), abs=1e-7)
    i = nat.delta.tolist().index(delta)
    assert nat.s1_at(delta) == pytest.approx(nat.s1[i], abs=1e-13)


def test_natural_family_trace_gives_way_at_a_fold():
    """Below a fold of the family the natural trace fails and the pseudo-arclength one decides (the same
    refusal, naming the fold, as before)."""
    from atl_ocp.solving.loop import branch
    from atl_ocp.solving.loop.solution import DEFAULT_MESH

    tol = Tolerance()
    assert branch._trace_natural(0.1, DEFAULT_MESH, tol, 0.3) is None  # the family folds at 0.2401
    assert branch._trace_natural(0.03, DEFAULT_MESH, tol, 0.47) is None  # beyond the cap
    fam = branch._trace_family(0.1, DEFAULT_MESH, tol, 0.3)
    arc = branch._trace_family(0.1, DEFAULT_MESH, tol, 0.3, natural=False)
    assert (fam.delta_end, fam.reason, fam.fold) == (arc.delta_end, arc.reason, arc.fold)
    assert np.array_equal(fam.s1, arc.s1)
    with pytest.raises(SolveError, match="folds at delta=0.2401350"):
        solve_loop(0.3, 0.1)
