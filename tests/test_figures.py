"""Figures: the same mathtext labels, no legend over data, a legend entry for every marker."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from atl_ocp.plotting.labels import DELTA, GAMMA, TAU, Once, legend_outside, tau_label  # noqa: E402
from atl_ocp.solving.loop.solve import solve_loop  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _signature(line: Line2D) -> tuple:
    return (line.get_marker(), to_rgba(line.get_markeredgecolor()), to_rgba(line.get_markerfacecolor()))


def legend_entries(ax) -> list[Line2D]:
    legends = [ax.get_legend()] + list(ax.figure.legends)
    return [h for lg in legends if lg is not None for h in lg.legend_handles if isinstance(h, Line2D)]


def assert_every_marker_in_legend(ax) -> None:
    """Every Line2D drawn with a marker has a legend entry of the same marker and colours."""
    listed = {_signature(h) for h in legend_entries(ax)}
    for line in ax.get_lines():
        if line.get_marker() in (None, "None", "", " "):
            continue
        assert _signature(line) in listed, (line.get_label(), _signature(line), listed)


def assert_legend_outside(ax) -> None:
    """The legend's box and the axes' box do not overlap on the drawn figure."""
    ax.figure.canvas.draw()
    legend = ax.get_legend()
    assert legend is not None
    lb, ab = legend.get_window_extent(), ax.get_window_extent()
    assert not lb.overlaps(ab), (lb, ab)


def test_labels_and_helpers():
    assert (DELTA, GAMMA, TAU) == (r"$\Delta/L$", r"$G_c L^2/K$", r"$t/L$")
    assert tau_label(0.03) == r"$t/L$ = 0.03" and tau_label(1 / 60) == r"$t/L$ = 0.01667"
    once = Once()
    assert [once("a"), once("b"), once("a")] == ["a", "b", None]
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="x")
    with pytest.raises(ValueError, match="right"):
        legend_outside(ax, where="left")
    plt.close(fig)


@pytest.mark.parametrize("tau", [0.0, 0.03])
def test_loop_drawing(tau):
    from atl_ocp.plotting.loops import draw_loop

    sol = solve_loop(0.2, tau)
    fig, ax = plt.subplots()
    draw_loop(ax, sol)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("$x/L$", "$y/L$")
    assert DELTA in ax.get_title() and TAU in ax.get_title()
    assert_every_marker_in_legend(ax)
    assert_legend_outside(ax)
    if tau == 0:  # A and C coincide: C is drawn thinner and above A, so A shows on both sides of it
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        a, c = lines["A (inner layer)"], lines["C (outer layer)"]
        assert a.get_linewidth() > c.get_linewidth()
        assert a.get_zorder() < c.get_zorder()
    plt.close(fig)


def test_loop_grid_has_one_legend_below(tmp_path):
    from atl_ocp.plotting.loops import plot_loops

    captured = {}
    real_close = plt.close

    def keep(fig):  # look at the figure before it is closed
        captured["fig"] = fig

    sols = [solve_loop(d, 0.0) for d in (0.1, 0.3)]
    plt.close = keep
    try:
        plot_loops(sols, str(tmp_path / "loops.png"))
    finally:
        plt.close = real_close
    fig = captured["fig"]
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    assert all(not box.overlaps(ax.get_window_extent()) for ax in fig.axes)
    for ax in fig.axes:
        assert_every_marker_in_legend(ax)
    real_close(fig)
    assert (tmp_path / "loops.png").stat().st_size > 0


def test_state_space_figure(tmp_path):
    from atl_ocp.plotting.state import draw_state_space
    from atl_ocp.solving.loop.continuation import trace_limit_curve
    from atl_ocp.statespace.experiments import read_experiments

    curves = [trace_limit_curve(0.05, delta_min=0.44, points=3)]
    csv = tmp_path / "experiments.csv"
    csv.write_text("delta,gamma,outcome\n0.1,30,equilibrium\n0.2,20,unravel\n0.3,40,overhang\n")
    exps = read_experiments(str(csv))
    fig, ax = plt.subplots()
    draw_state_space(ax, curves, experiments=exps)
    assert (ax.get_xlabel(), ax.get_ylabel()) == (DELTA, GAMMA)
    assert any(TAU in t.get_text() for t in ax.get_legend().get_texts())
    assert_every_marker_in_legend(ax)  # the fold's x
    assert_legend_outside(ax)
    assert len(ax.collections) == 3  # the experiments (scatter), each with a legend entry
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    for c in ax.collections:
        assert c.get_label() in texts
    plt.close(fig)


def test_paths_figure_hides_no_point():
    """``atl paths`` on the example file: its legend is clear of (0.25, 23.0) and of every other point."""
    from atl_ocp.cli.paths import predict, read_experiments
    from atl_ocp.plotting.paths import draw_paths
    from atl_ocp.statespace.gamma_table import load_table

    material = {"width": 0.01, "youngs": 1e6, "poisson": 0.5, "gc": 0.002}
    exps = read_experiments(str(ROOT / "docs" / "example_experiments.csv"), material)
    table = load_table("paper")
    outcomes = predict(exps, table)
    fig, ax = plt.subplots(figsize=(10.0, 5.5))
    draw_paths(ax, exps, outcomes, table)
    assert (ax.get_xlabel(), ax.get_ylabel()) == (DELTA, GAMMA)
    assert_every_marker_in_legend(ax)
    assert_legend_outside(ax)
    box = ax.get_legend().get_window_extent()
    points = np.array([(e.delta0, e.gamma0) for e in exps] + [(0.25, 23.0)])
    assert any(np.allclose(p, (0.25, 23.04)) for p in points)  # the point the old legend hid
    for x, y in ax.transData.transform(points):
        assert not box.contains(x, y)
    plt.close(fig)


def test_image_panels():
    from atl_ocp.images.reading import compare, extract_centreline
    from atl_ocp.images.render import render_loop
    from atl_ocp.plotting.image import draw_centrelines, draw_curvatures, draw_photo

    sol = solve_loop(0.2, 0.03)
    photo = render_loop(sol, px_per_L=500)
    cl = extract_centreline(photo.image)
    cmp = compare(cl, sol)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    draw_photo(axes[0], photo.image, cl, cmp)
    draw_centrelines(axes[1], cl, cmp)
    draw_curvatures(axes[2], cl, cmp)
    for ax in axes:
        assert_every_marker_in_legend(ax)
        assert_legend_outside(ax)
    assert any(DELTA in t.get_text() for t in axes[1].get_legend().get_texts())
    plt.close(fig)


@pytest.mark.parametrize("lo, hi", [(10.0, 2e4), (15.0, 140.0), (0.2, 3.0)])
def test_log_axis_labels_in_plain_text(lo, hi):
    """A log axis (:func:`log_axis`) labels its ticks with plain numbers, no mathtext, where matplotlib would."""
    from atl_ocp.plotting.labels import log_axis

    fig, ax = plt.subplots()
    ax.plot([0, 1], [lo, hi])
    log_axis(ax, "y")
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_yticklabels(which="both") if t.get_text()]
    assert labels and not any("$" in s for s in labels), labels
    y0, y1 = ax.get_ylim()
    for s in labels:  # plain numbers (ticks just outside the view limits are labelled too)
        v = float(s)
        assert v > 0 and (y0 / 10 < v < y1 * 10), (s, y0, y1)
    assert ax.get_yscale() == "log"
    with pytest.raises(ValueError, match="'x' or 'y'"):
        log_axis(ax, "z")
    plt.close(fig)


def test_twisted_figures_use_the_shared_labels(tmp_path, monkeypatch):
    """The twisted loop's panels: the same axis labels, the legend outside every panel, plain log ticks."""
    import atl_ocp.plotting.twisted as tw

    class Sol:
        def __init__(self, d):
            self.delta, self.tau, self.gamma_paper, self.gamma_energy = d, 0.01, 20 + 100 * d, 25 + 90 * d

        def gamma(self, criterion):
            return self.gamma_paper if criterion == "paper" else self.gamma_energy

    sols = [Sol(d) for d in (0.1, 0.2, 0.3)]
    seen = {}
    real_close = plt.close
    monkeypatch.setattr(tw.plt, "close", lambda fig: seen.setdefault("fig", fig))
    panel = {"curves": {"beta = 10": sols}, "planar": {"paper": ([0.1, 0.3], [25.0, 45.0])},
             "folds": [(0.3, sols[-1])], "stability": {"beta = 10": [(0.2, sols[1], 1.0)]}}
    tw.plot_twisted_panels({0.01: panel, 0.03: panel}, str(tmp_path / "p.png"))
    fig = seen["fig"]
    axes = fig.axes
    assert [ax.get_xlabel() for ax in axes] == [DELTA, DELTA] and axes[0].get_ylabel() == GAMMA
    assert all(TAU in ax.get_title() for ax in axes)
    assert axes[0].get_legend() is None and axes[-1].get_legend() is not None
    fig.canvas.draw()
    lb = axes[-1].get_legend().get_window_extent()
    assert not any(lb.overlaps(ax.get_window_extent()) for ax in axes)
    for ax in axes:
        assert_every_marker_in_legend_of(ax, axes[-1].get_legend())
        assert not any("$" in t.get_text() for t in ax.get_yticklabels(which="both"))
    real_close(fig)


def assert_every_marker_in_legend_of(ax, legend) -> None:
    listed = {_signature(h) for h in legend.legend_handles if isinstance(h, Line2D)}
    for line in ax.get_lines():
        if line.get_marker() not in (None, "None", "", " "):
            assert _signature(line) in listed, line.get_label()
