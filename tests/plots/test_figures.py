"""The figure registry renders what each figure reads: the series, or a measurement (MeasuredFigure)."""

import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure

from dqhybrid.experiments.paper import ExperimentResult
from dqhybrid.plots import figures, paper


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _draw(res, fig=None):
    fig = Figure(figsize=(2, 2)) if fig is None else fig
    return fig, fig.subplots().plot([0, 1], [0, 1])


def _draw_measured(res, fig=None):
    res.measured["toy_stat"]  # a KeyError where it is missing, as a figure's would be
    return _draw(res, fig)


@pytest.fixture
def toy():
    figures.register_figures(
        "toy", ("toy_series", _draw), ("toy_measured", figures.MeasuredFigure("toy_stat", _draw_measured))
    )
    yield
    figures.FIGURES.unregister("toy")


def _result(status="ok", measured=None, series=None):
    return ExperimentResult("toy", "t", status, {}, measured or {}, series or {})


@pytest.mark.parametrize(
    "measured, series, drawn",
    [
        ({"toy_stat": 1.0}, {}, ["toy_measured"]),  # statistics only: the measured figure alone
        ({"toy_stat": 1.0}, {"run": {"t": [0.0]}}, ["toy_measured", "toy_series"]),
        ({}, {}, []),  # nothing to read: no figure
    ],
)
def test_render_all_draws_each_figure_from_what_it_reads(toy, tmp_path, measured, series, drawn):
    made = figures.render_all({"toy": _result(measured=measured, series=series)}, tmp_path / "fig", formats=("png",))
    assert sorted(made["toy"]) == [f"fig/{stem}.png" for stem in drawn]


def test_a_missing_measurement_is_a_bug_in_a_complete_experiment_only(toy, tmp_path):
    series = {"run": {"t": [0.0]}}
    made = figures.render_all({"toy": _result("partial", series=series)}, tmp_path / "a", formats=("png",))
    assert made["toy"] == ["a/toy_series.png"]
    with pytest.raises(KeyError, match="toy_stat"):
        figures.render_all({"toy": _result("ok", series=series)}, tmp_path / "b", formats=("png",))


def test_measured_figure_checks_its_fields_and_calls_its_draw():
    f = figures.MeasuredFigure("toy_stat", _draw_measured)
    fig, arts = f(_result(measured={"toy_stat": 1.0}))
    assert isinstance(fig, Figure) and len(arts) == 1
    with pytest.raises(TypeError, match=r"Expected the key of result.measured as a non-empty str, got ''"):
        figures.MeasuredFigure("", _draw)
    with pytest.raises(TypeError, match=r"Expected a draw function draw\(result, fig=None\), got 3"):
        figures.MeasuredFigure("toy_stat", 3)


def test_the_sensitivity_figures_read_the_sensitivity_measurement():
    sens = {
        name: fn
        for name in ("exp1", "exp2", "exp3", "exp6")
        for stem, fn in paper.FIGURES[name].figures
        if "sensitivity" in stem
    }
    assert set(sens) == {"exp1", "exp2", "exp3", "exp6"}
    assert all(isinstance(f, figures.MeasuredFigure) and f.key == "sensitivity" for f in sens.values())
    assert all(f.draw is paper.fig_sensitivity for f in sens.values())


def test_the_old_names_of_plots_paper_are_the_new_modules_objects():
    from dqhybrid.plots import run, style

    assert paper.FIGURES is figures.FIGURES and paper.register_figures is figures.register_figures
    assert paper.render_all is figures.render_all and paper.render_run is run.render_run
    assert paper.LAW_COLORS is style.LAW_COLORS and paper.robot_named is style.robot_named
