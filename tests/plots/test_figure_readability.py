"""Figures read at a glance: heat maps (log scale, contrasting cell text, symbol axis labels, the chattering
threshold), legends off the data, "1 switch", 3-D views in metres with ticks that do not collide, and a
caption for every figure of the report."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import LogNorm, Normalize  # noqa: E402

from dqhybrid.plots import paper as pp  # noqa: E402
from dqhybrid.plots import sweep as sw  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _summary(values):
    """A 3 x 3 summary over delta (columns) x noise std (rows) with ``values[row][col]`` as switches_mean."""
    deltas, stds = [0.05, 0.2, 0.5], [0.0, 0.1, 0.4]
    rows = [
        {"controller.delta": d, "noise.std": s, "switches_mean": values[i][j]}
        for (i, s), (j, d) in itertools.product(enumerate(stds), enumerate(deltas))
    ]
    return pd.DataFrame(rows)


WIDE = [[0.0, 0.0, 0.0], [40.0, 3.0, 0.5], [900.0, 80.0, 12.0]]  # zeros and 0.5 ... 900: over three decades


def test_the_colour_scale_is_logarithmic_only_where_values_span_decades():
    assert isinstance(sw.heatmap_norm([0.0, 0.5, 900.0]), LogNorm)
    n = sw.heatmap_norm([1.0, 5.0, 99.0])  # under two decades: linear
    assert isinstance(n, Normalize) and not isinstance(n, LogNorm) and (n.vmin, n.vmax) == (1.0, 99.0)
    assert not isinstance(sw.heatmap_norm([0.0, 0.0]), LogNorm)
    fig, ax = plt.subplots()
    im = sw.plot_sweep_heatmap(_summary(WIDE), "controller.delta", "noise.std", ax=ax)
    assert isinstance(im.norm, LogNorm) and im.norm.vmin == 0.5 and im.norm.vmax == 900.0
    # a zero cell takes the lowest colour, not the "bad" grey of a cell without data
    zero = im.get_array()[0, 0]
    assert not np.ma.is_masked(zero) and np.allclose(im.cmap(im.norm(zero)), im.cmap(0.0))
    assert not np.allclose(im.cmap(np.ma.masked_invalid([np.nan]))[0], im.cmap(0.0))
    assert "log scale" in fig.axes[-1].get_ylabel()


@pytest.mark.parametrize("values", [WIDE, [[1.0, 2.0, 3.0]] * 3], ids=["log", "linear"])
def test_a_cell_without_data_is_drawn_as_no_data_not_as_zero(values):
    from matplotlib.colors import to_rgba

    values = [list(r) for r in values]
    values[1][1] = np.nan  # e.g. fraction_nearer where nothing converged
    values[2] = [np.nan] * 3  # a whole row undefined keeps its place
    fig, ax = plt.subplots()
    im = sw.plot_sweep_heatmap(_summary(values), "controller.delta", "noise.std", ax=ax)
    arr = im.get_array()
    assert arr.shape == (3, 3) and np.ma.is_masked(arr[1, 1]) and all(np.ma.is_masked(v) for v in arr[2])
    assert np.allclose(im.cmap(np.ma.masked_invalid([np.nan]))[0], to_rgba(sw.NO_DATA_COLOR))
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("no data") == 4 and "nan" not in texts and "0" not in texts[3:5]
    assert sum(p.get_hatch() == "//" for p in ax.patches) == 4


def test_cell_text_contrasts_with_its_cell():
    assert sw.text_color((0.993, 0.906, 0.144, 1.0)) == "k"  # viridis' yellow end
    assert sw.text_color((0.267, 0.005, 0.329, 1.0)) == "w"  # viridis' dark purple end
    assert sw.text_color((1.0, 1.0, 1.0, 1.0)) == "k" and sw.text_color((0.0, 0.0, 0.0, 1.0)) == "w"
    fig, ax = plt.subplots()
    sw.plot_sweep_heatmap(_summary(WIDE), "controller.delta", "noise.std", ax=ax)
    colour = {t.get_text(): t.get_color() for t in ax.texts}
    assert colour["900"] == "k" and colour["0.5"] == "w" and colour["0"] == "w"


def test_axes_are_labelled_with_symbols_and_units():
    assert sw.axis_label("controller.delta") == "δ"
    assert sw.axis_label("noise.std") == "σ"
    assert sw.axis_label("period") == "T (s)"
    assert sw.axis_label("noise.some_level") == "some level"  # the fallback: last part, spaced
    fig, ax = plt.subplots()
    sw.plot_sweep_heatmap(_summary(WIDE), "controller.delta", "noise.std", ax=ax)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("δ", "σ")


def test_the_chattering_threshold_is_drawn_as_a_contour(tmp_path):
    from matplotlib.contour import ContourSet

    fig, ax = plt.subplots()
    sw.plot_sweep_heatmap(_summary(WIDE), "controller.delta", "noise.std", ax=ax, threshold=10)
    contours = [c for c in ax.collections if isinstance(c, ContourSet)]
    assert contours and all(list(c.levels) == [10] for c in contours)
    assert any(len(p.vertices) >= 2 for c in contours for p in c.get_paths())
    assert "dashed: 10 (chattering threshold)" in fig.axes[-1].get_ylabel()  # said on the colour bar
    fig, ax = plt.subplots()  # no cell on one side of the threshold: nothing to outline
    sw.plot_sweep_heatmap(_summary([[1.0] * 3] * 3), "controller.delta", "noise.std", ax=ax, threshold=10)
    assert not [c for c in ax.collections if isinstance(c, ContourSet)]
    assert "chattering" not in fig.axes[-1].get_ylabel()
    df = pd.concat([_summary(WIDE).assign(period=p) for p in (0.01, 0.05)])
    paths = sw.write_sweep_heatmaps(df, ["controller.delta", "noise.std", "period"], tmp_path, threshold=10)
    assert [p.name for p in paths] == ["heatmap_switches_mean_period0.01.png", "heatmap_switches_mean_period0.05.png"]


def test_one_switch_is_singular():
    assert [pp.switches_label(n) for n in (0, 1, 2, np.int64(1))] == [
        "0 switches",
        "1 switch",
        "2 switches",
        "1 switch",
    ]
    t = np.linspace(0.0, 1.0, 11)
    x = np.tile([1.0, 0, 0, 0, 0, 0, 0, 0], (11, 1))
    ser = {
        "t": t,
        "x": x,
        "h": np.r_[np.ones(5), -np.ones(6)],
        "switches": np.r_[np.zeros(5), np.ones(6)],
        "translation_body": np.zeros((11, 3)),
    }
    fig, _ = pp._pose_panels(ser, None, "one switch")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "1 switch" in texts and "1 switches" not in texts


def _draw(fig):
    """Lay out and draw ``fig`` on an Agg canvas (a bare Figure's canvas draws nothing); returns its renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _inside(inner, outer):
    return inner.x0 >= outer.x0 and inner.x1 <= outer.x1 and inner.y0 >= outer.y0 and inner.y1 <= outer.y1


def test_pose_legends_are_off_the_data():
    t = np.linspace(0.0, 1.0, 50)
    x = np.column_stack([np.cos(t), np.sin(t), 0 * t, 0 * t, 0 * t, 0 * t, 0 * t, 0 * t])
    ser = {
        "t": t,
        "x": x,
        "h": np.ones(50),
        "switches": np.zeros(50),
        "eta_measured": np.cos(t),
        "translation_body": np.column_stack([t, t, t]),
    }
    fig, _ = pp._pose_panels(ser, None, "legends")
    _draw(fig)
    legends = [(ax, ax.get_legend()) for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 3
    for ax, leg in legends:
        box, axbox = leg.get_window_extent(), ax.get_window_extent()
        assert box.x0 >= axbox.x1 - 1, "the legend overlaps the plotted area"
        assert _inside(box, fig.bbox), "the legend is cut off by the figure's edge"


def test_solution_plot_legend_is_off_the_data():
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.systems import RigidBodyKinematics, simulate

    x0 = np.array([0.0, 0.6, 0.8, 0.0, 0.0, 0.1, 0.2, 0.3])
    x0[4:] = 0.0
    sol = simulate(
        RigidBodyKinematics(),
        HybridHysteresis(1.0, 1.0, 0.3),
        x0,
        0.5,
        period=0.01,
        measurement=EtaGaussian(0.2),
        seed=1,
        backend="numpy",
    )
    art = sol.plot()
    ax = art["axes"][0]
    _draw(ax.figure)
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1 - 1


def _overlaps(boxes):
    return [(a, b) for a, b in itertools.combinations(boxes, 2) if a.overlaps(b)]


def test_3d_views_are_in_metres_with_ticks_that_do_not_collide():
    from dqhybrid.experiments.paper import ExperimentResult
    from dqhybrid.plots.manipulator import MAX_3D_TICKS
    from dqhybrid.robots import kuka_lwr4

    robot = kuka_lwr4()
    theta = np.linspace(np.zeros(robot.n_joints), np.full(robot.n_joints, 1.5), 40)
    ser = {"t": np.linspace(0.0, 1.0, 40), "theta": theta, "x_m": robot.fkm(theta), "x_d": robot.fkm(theta[-1])}
    laws = ["pseudoinverse", "continuous_offset", "continuous", "discontinuous", "hybrid"]
    res = ExperimentResult(
        "exp5",
        "t",
        "ok",
        {"robot": "kuka_lwr4", "desired_offset_angle_rad": 0.3},
        {law: {"ee_rotation_travelled": 1.0} for law in laws},
        {law: ser for law in laws},
    )
    fig, _ = pp.fig8(res)  # five 3-D panels in a grid of at most three columns
    renderer = _draw(fig)
    assert len(fig.axes) == 5
    width, height = fig.get_size_inches()
    assert width / height <= 2.0, (width, height)  # not tiny panels in a wide, empty canvas
    for ax in fig.axes:
        assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x (m)", "y (m)", "z (m)")
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # each axis label is drawn inside the figure
            assert _inside(axis.label.get_window_extent(renderer), fig.bbox), axis.label.get_text()
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            lo, hi = sorted(axis.get_view_interval())
            ticks = [t for t in axis.get_majorticklocs() if lo <= t <= hi]
            assert 2 <= len(ticks) <= MAX_3D_TICKS, ticks
            labels = [t for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
            assert all(len(t.get_text()) <= 5 for t in labels), [t.get_text() for t in labels]
            boxes = [t.get_window_extent(renderer) for t in labels]
            assert not _overlaps(boxes), [t.get_text() for t in labels]


def test_every_figure_of_the_report_has_a_caption():
    import dqhybrid.plots.dynamics  # noqa: F401 - registers the figures beyond the paper
    import dqhybrid.plots.tracking  # noqa: F401
    from dqhybrid.experiments.paper import EXPERIMENTS

    shipped = [n for n, e in EXPERIMENTS.items() if type(e).__module__.startswith("dqhybrid.")]
    for name in shipped:
        fs = pp.FIGURES[name]
        for stem, _ in fs.figures:
            cap = fs.caption(f"figures/{stem}.png")
            assert cap and len(cap) > 40 and "\n" not in cap, (name, stem)
            assert fs.caption(f"figures/{stem}.svg") == cap
        if fs.animate is not None:
            assert "hybrid" in fs.caption(f"figures/{name}_hybrid.gif"), name
    caps = pp.figure_captions({"exp1": ["figures/fig1_discontinuous_noise.png"], "unknown": ["figures/x.png"]})
    assert caps["figures/fig1_discontinuous_noise.png"].startswith("Discontinuous law") and caps["figures/x.png"] == ""
    with pytest.raises(TypeError, match=r"Expected \(file stem, draw function\) pairs"):
        pp.register_figures("toy", ("toy_eta", lambda r, fig=None: (fig, []), 3))


def test_heatmap_takes_a_fixed_linear_range():
    import matplotlib

    matplotlib.use("Agg")
    import pandas as pd
    from matplotlib.colors import LogNorm

    from dqhybrid.plots.sweep import plot_sweep_heatmap

    df = pd.DataFrame(
        {
            "controller.delta": [0.1, 0.1, 0.3, 0.3],
            "noise.std": [0.0, 0.2, 0.0, 0.2],
            "p_chattering": [0.001, 0.5, 0.0, 1.0],
            "switches_mean": [0.01, 10.0, 100.0, 1000.0],
        }
    )
    im = plot_sweep_heatmap(df, "controller.delta", "noise.std", "p_chattering", vmin=0, vmax=1)
    assert (im.norm.vmin, im.norm.vmax) == (0, 1) and not isinstance(im.norm, LogNorm)
    assert isinstance(plot_sweep_heatmap(df, "controller.delta", "noise.std", "switches_mean").norm, LogNorm)


def test_the_tracking_figure_shows_every_law_and_its_flips():
    from dqhybrid.experiments.paper import ExperimentResult
    from dqhybrid.plots.tracking import fig_tracking

    t = np.linspace(0.0, 4.0, 41)
    eta = -0.1 - 0.8 * (1 - np.exp(-t))
    h_flip = np.where((t > 0.3) & (t < 0.5), 1.0, -1.0)
    series = {
        f"k=1.{law}": {"t": t, "eta": eta, "h": h, "angle": np.exp(-t)}
        for law, h in [("hybrid", -np.ones_like(t)), ("shortest_path", h_flip), ("continuous", np.ones_like(t))]
    }
    res = ExperimentResult("tracking", "t", "ok", {"readings": {"k=1": {}}}, {}, series)
    fig, _ = fig_tracking(res)
    top, mid, bottom = fig.axes
    assert all(ax.get_xlabel() == "t (s)" for ax in (top, mid, bottom))  # the top row too
    lines = {line.get_label(): line for line in top.get_lines()}
    hybrid, shortest = lines["hybrid"], lines["shortest_path"]
    # the coinciding shortest-path curve is drawn dashed above the thicker hybrid one: both stay visible
    assert shortest.get_linestyle() == "--" and shortest.get_zorder() > hybrid.get_zorder()
    assert hybrid.get_linewidth() > shortest.get_linewidth()
    texts = [x.get_text() for x in mid.texts]
    assert "shortest_path: 2 flips" in texts and "hybrid: 0 flips" in texts
