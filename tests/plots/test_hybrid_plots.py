"""Tests of the hybrid-arc plots (Agg backend, set in tests/conftest.py)."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.lines import Line2D

from dqhybrid.hybrid import HybridSystem, check_hybrid_arc, simulate
from dqhybrid.plots import plot_flows, plot_hybrid_arc, plot_hybrid_time_domain, plot_jumps

BALL = HybridSystem(
    flow_map=lambda t, j, x: np.array([x[1], -9.81]),
    jump_map=lambda t, j, x: np.array([x[0], -0.6 * x[1]]),
    flow_set=lambda t, j, x: x[0],
    jump_set=lambda t, j, x: min(-x[0], -x[1]),
    state_size=2,
)


@pytest.fixture(scope="module")
def arc():
    arc = simulate(BALL, [1.0, 0.0], (0.0, 2.5), (0, 5), max_step=0.05)
    check_hybrid_arc(arc, BALL)
    assert arc.n_jumps >= 3
    return arc


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def finite_segments(*coords):
    """Pairs of consecutive points of a line that are both finite (the drawn segments)."""
    pts = np.stack([np.asarray(c, dtype=float) for c in coords], axis=1)
    ok = np.all(np.isfinite(pts), axis=1)
    both = ok[:-1] & ok[1:]
    return pts[:-1][both], pts[1:][both]


def test_plot_flows_breaks_every_line_at_every_jump(arc):
    out = plot_flows(arc)
    assert set(out) == {"flows", "jumps_from", "jumps_to"}
    assert len(out["flows"]) == 2 and all(isinstance(a, Line2D) for a in out["flows"])
    for c, line in enumerate(out["flows"]):
        t, x = line.get_data()
        a, b = finite_segments(t, x)
        # A jump keeps t fixed, so a segment spanning one would have dt == 0.
        assert np.all(b[:, 0] > a[:, 0])
        assert len(a) == len(arc) - len(arc.flow_intervals)
        for k in arc.jump_indices:
            spans = (a[:, 0] == arc.t[k]) & (a[:, 1] == arc.x[k, c]) & (b[:, 1] == arc.x[k + 1, c])
            assert not np.any(spans)
        # Every sample is drawn.
        np.testing.assert_array_equal(x[np.isfinite(x)], arc.x[:, c])
    for pre, post, c in zip(out["jumps_from"], out["jumps_to"], range(2)):
        np.testing.assert_array_equal(pre.get_xdata(), arc.t[arc.jump_indices])
        np.testing.assert_array_equal(pre.get_ydata(), arc.x[arc.jump_indices, c])
        np.testing.assert_array_equal(post.get_ydata(), arc.x[arc.jump_indices + 1, c])
        assert pre.get_linestyle() == "None" and post.get_markerfacecolor() == "none"


def test_plot_flows_on_given_axes_with_components_and_labels(arc):
    fig, ax = plt.subplots()
    out = plot_flows(arc, ax=ax, components=1, labels=["velocity"], jump_markers=False, linewidth=3)
    assert len(out["flows"]) == 1 and out["jumps_from"] == [] and out["jumps_to"] == []
    line = out["flows"][0]
    assert line.axes is ax and line.get_label() == "velocity" and line.get_linewidth() == 3
    assert ax.get_xlabel() == "t"
    assert len(ax.lines) == 1


def test_plot_jumps_keeps_j_fixed_along_flows(arc):
    out = plot_jumps(arc, components=[0])
    (line,) = out["flows"]
    j, x = line.get_data()
    a, b = finite_segments(j, x)
    assert np.all(a[:, 0] == b[:, 0])  # flows are drawn at constant j
    (dash,) = out["jump_lines"]
    jd, xd = dash.get_data()
    a, b = finite_segments(jd, xd)
    assert len(a) == arc.n_jumps and np.all(b[:, 0] - a[:, 0] == 1)
    assert len(out["jumps_from"][0].get_xdata()) == arc.n_jumps
    assert plot_jumps(arc, jump_lines=False)["jump_lines"] == []


def test_plot_hybrid_arc_in_3d(arc):
    out = plot_hybrid_arc(arc, component=1)
    (line,) = out["flows"]
    assert line.axes.name == "3d"
    t, j, x = line.get_data_3d()
    a, b = finite_segments(t, j, x)
    assert np.all(b[:, 0] > a[:, 0]) and np.all(a[:, 1] == b[:, 1])
    (dash,) = out["jump_lines"]
    a, b = finite_segments(*dash.get_data_3d())
    assert len(a) == arc.n_jumps and np.all(a[:, 0] == b[:, 0]) and np.all(b[:, 1] == a[:, 1] + 1)
    assert len(out["jumps_from"]) == 1 and len(out["jumps_to"]) == 1


def test_plot_hybrid_arc_rejects_2d_axes(arc):
    _, ax = plt.subplots()
    with pytest.raises(ValueError, match="Expected ax to be a 3D Axes"):
        plot_hybrid_arc(arc, ax=ax)


def test_plot_hybrid_time_domain(arc):
    out = plot_hybrid_time_domain(arc)
    (line,) = out["intervals"]
    t, j = line.get_data()
    a, b = finite_segments(t, j)
    assert len(a) == len(arc.flow_intervals)
    assert np.all(a[:, 1] == b[:, 1])  # horizontal: j is constant on an interval
    np.testing.assert_array_equal(a[:, 1], np.unique(arc.j))
    (dots,) = out["jump_lines"]
    a, b = finite_segments(*dots.get_data())
    assert len(a) == arc.n_jumps and np.all(a[:, 0] == b[:, 0])
    assert line.axes.get_ylabel() == "j"


def test_plot_argument_errors(arc):
    with pytest.raises(TypeError, match="Expected arc to be a dqhybrid.hybrid.HybridArc"):
        plot_flows(arc.x)
    with pytest.raises(ValueError, match=r"Expected components in range\(0, 2\)"):
        plot_flows(arc, components=[0, 2])
    with pytest.raises(TypeError, match="Expected ax to be a matplotlib Axes"):
        plot_jumps(arc, ax="axes")
    with pytest.raises(ValueError, match="Expected 2 labels"):
        plot_flows(arc, labels=["only one"])


def test_plots_package_imports_lazily():
    import dqhybrid.plots as plots

    assert set(plots.__all__) >= {"plot_flows", "plot_jumps", "plot_hybrid_arc", "plot_hybrid_time_domain"}
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        plots.nope  # noqa: B018
