"""An experiment defined only in this file joins `dqhybrid reproduce` by registering itself and its figure."""

import json

import pytest
from matplotlib.figure import Figure

from dqhybrid.cli.main import main
from dqhybrid.experiments.claims import claim
from dqhybrid.experiments.paper import EXPERIMENTS, Experiment, paper_settings, register_experiment, run_all
from dqhybrid.experiments.report import aggregate_verdicts, build_claims
from dqhybrid.experiments.run import MissingComponentError, run_scenario
from dqhybrid.plots.paper import FIGURES, n_figures, register_figures

#: The toy's claim: the trap's hybrid law ends at |eta| >= this.
ESCAPED = 0.99
TOY_PERIOD = 0.05


class Toy(Experiment):
    """The trap's hybrid law at a coarse period: it escapes."""

    name = "toy"
    title = "Toy: the trap's hybrid law escapes"
    label = "toy"
    scenarios = ("trap_hybrid",)

    def n_ticks(self, settings):
        return 2

    def run(self, settings, tick):
        scn = self.load("trap_hybrid", **{"sampling.period": TOY_PERIOD})
        tick()
        r = run_scenario(scn)
        tick()
        return self.result(
            "ok",
            {"delta": dict(scn.controller.params)["delta"], "period_s": TOY_PERIOD},
            {"final_abs_eta": float(abs(r.arrays["x_e"][-1, 0]))},
            {"t": r.arrays["t"], "eta": r.arrays["x_e"][:, 0]},
        )

    def statements(self):
        return {"CX": f"the trap's hybrid law escapes (final |eta| >= {ESCAPED:g})"}

    def judge(self, result):
        return [
            claim(
                "CX",
                self.name,
                self.statements()["CX"],
                result.measured,
                [{"left": "final_abs_eta", "op": ">=", "right": ESCAPED}],
            )
        ]


class BrokenToy(Toy):
    """A toy whose run needs a component this build lacks."""

    name = "broken_toy"

    def run(self, settings, tick):
        raise MissingComponentError("dqhybrid.nothing is not available")


def draw_eta(res, fig=None):
    """The toy's only figure: eta over time."""
    fig = Figure(figsize=(4, 3)) if fig is None else fig
    ax = fig.add_subplot(1, 1, 1)
    return fig, ax.plot(res.series["t"], res.series["eta"])


@pytest.fixture
def toy():
    register_experiment(Toy)
    register_figures("toy", ("toy_eta", draw_eta))
    try:
        yield EXPERIMENTS["toy"]
    finally:
        EXPERIMENTS.unregister("toy")
        FIGURES.unregister("toy")


def test_a_toy_experiment_runs_through_reproduce(toy, tmp_path):
    out = tmp_path / "o"
    assert main(["reproduce", "--quick", "--quiet", "--only", "toy", "--out", str(out)]) == 0
    doc = json.loads((out / "report.json").read_text())
    (entry,) = doc["claims"]
    assert entry["id"] == "CX" and entry["experiment"] == "toy" and entry["holds"] is True
    assert entry["measured"]["final_abs_eta"] >= ESCAPED
    assert [(v["id"], v["verdict"]) for v in doc["verdicts"]] == [("CX", "holds")]
    assert doc["settings"]["status"] == {"toy": "ok"}
    assert doc["settings"]["monte_carlo"]["monte_carlo_backend"] == "none used"
    assert (out / "figures" / "toy_eta.png").stat().st_size > 0
    assert json.loads((out / "experiments" / "toy.json").read_text())["title"] == Toy.title
    md = (out / "report.md").read_text()
    assert f"### {Toy.title}" in md and "](figures/toy_eta.png)" in md and "toy 20 s" in md


def test_registration_feeds_only_choices_progress_and_ticks(toy, tmp_path, capsys):
    assert main(["reproduce", "--only", "nope", "--out", str(tmp_path / "o")]) == 2
    names = list(EXPERIMENTS)
    # the paper's experiments first (a toy of the paper's section after them), then the sections beyond it
    assert names.index("trap") < names.index("toy") < names.index("mst") < names.index("tracking")
    assert f"expected one of {names}" in capsys.readouterr().err
    assert n_figures(["toy", "trap"]) == 2
    ticks = []
    results, backend = run_all(paper_settings(quick=True), ["toy"], tick=lambda: ticks.append(1))
    assert len(ticks) == toy.n_ticks(paper_settings(quick=True)) == 2
    assert [c["id"] for c in build_claims(results)] == ["CX"]


def test_an_experiment_that_cannot_run_gives_not_run_entries(tmp_path):
    register_experiment(BrokenToy)
    try:
        results, _ = run_all(paper_settings(quick=True), ["broken_toy"])
        (entry,) = build_claims(results)
        assert entry["holds"] is None and entry["statement"] == Toy().statements()["CX"]
        assert "missing component: dqhybrid.nothing" in entry["status"]
        assert aggregate_verdicts([entry])[0]["verdict"] == "not run (missing component)"
    finally:
        EXPERIMENTS.unregister("broken_toy")


def test_registration_is_checked():
    class NoName(Toy):
        name = ""

    class Elsewhere(Toy):
        scenarios = ("no_such_scenario",)

    with pytest.raises(TypeError, match="Expected an Experiment subclass"):
        register_experiment(object)
    with pytest.raises(TypeError, match="name to be a non-empty str"):
        register_experiment(NoName)
    with pytest.raises(ValueError, match=r"expected shipped scenario names, got \['no_such_scenario'\]"):
        register_experiment(Elsewhere)
    with pytest.raises(ValueError, match="already registered"):
        register_experiment(type("Exp1", (Toy,), {"name": "exp1"}))
    with pytest.raises(ValueError, match=r"Expected one of toy's scenarios \['trap_hybrid'\], got 'exp1_hybrid'"):
        Toy().load("exp1_hybrid")
    with pytest.raises(TypeError, match=r"Expected \(file stem, draw function\) pairs"):
        register_figures("toy", "toy_eta")
    assert "toy" not in EXPERIMENTS and "toy" not in FIGURES


@pytest.mark.parametrize(
    "first",
    [
        "dqhybrid.experiments.dynamics.mst",
        "dqhybrid.experiments.tracking",
        "dqhybrid.experiments.torque.flip",
        "dqhybrid.experiments.paper",
    ],
)
def test_the_report_order_does_not_depend_on_what_is_imported_first(first):
    import subprocess
    import sys

    code = f"import {first}; from dqhybrid.experiments.paper import EXPERIMENTS; print(list(EXPERIMENTS))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    names = eval(out)  # noqa: S307 - a list of names printed by the line above
    assert names[:7] == ["exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "trap"]
    assert names[7:] == [
        "mst",
        "spacecraft",
        "dyn_robustness",
        "tracking",
        "chaser",
        "comau_waypoints",
        "torque_hold",
        "torque_chatter",
        "torque_flip",
        "torque_disturbance",
    ]
