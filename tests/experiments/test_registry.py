"""An experiment defined only in this file joins `dqhybrid reproduce` by registering itself and its figure."""

import json
from pathlib import Path

import pytest
from matplotlib.figure import Figure

from dqhybrid.cli.main import main
from dqhybrid.experiments.core.claims import claim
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


#: Shipped scenario files that no experiment uses: examples of ``dqhybrid run`` (README, docs).
RUN_EXAMPLES = {"panda_hybrid", "torque_panda_hybrid"}


def _sections_on_disk():
    """``{section key: {module name: path}}`` of every experiment module, found from the files (not pkgutil)."""
    import dqhybrid.experiments as pkg
    from dqhybrid.experiments.core import CATALOG

    CATALOG.load()
    root = Path(pkg.__file__).parent
    out = {}
    for key, sec in CATALOG.sections.items():
        folder = root.joinpath(*sec.package.split(".")[2:])
        out[key] = {f"{sec.package}.{p.stem}": p for p in sorted(folder.glob("*.py")) if not p.name.startswith("_")}
    return out


def test_every_experiment_module_is_found_and_registers_an_experiment():
    from dqhybrid.experiments.core import CATALOG

    on_disk = _sections_on_disk()
    assert set(on_disk) == set(CATALOG.sections) >= {"paper", "dynamics", "tracking", "torque"}
    registered = {}
    for name, exp in EXPERIMENTS.items():
        registered.setdefault(type(exp).__module__, []).append(name)
    for key, modules in on_disk.items():
        assert modules, f"section {key!r} has no experiment module"
        for module in modules:
            assert registered.get(module), f"{module} registers no experiment (a helper module's name starts with _)"
            assert all(CATALOG.section_of(n) == key for n in registered[module]), module
    shipped = {m for mods in on_disk.values() for m in mods}
    assert set(registered) == shipped  # every registered experiment lives in a section's module


def test_names_and_claim_ids_are_unique_and_the_scenario_files_all_used():
    from collections import Counter

    from dqhybrid.experiments.scenario import builtin_scenarios

    ids = Counter(cid for exp in EXPERIMENTS.values() for cid in exp.statements())
    assert [cid for cid, n in ids.items() if n > 1] == []
    assert len(set(EXPERIMENTS)) == len(EXPERIMENTS)
    used = {s for exp in EXPERIMENTS.values() for s in exp.scenarios}
    assert set(builtin_scenarios()) - used == RUN_EXAMPLES  # a new file is used by an experiment (or listed)
    for exp in EXPERIMENTS.values():
        assert exp.scenarios, f"{exp.name} names no scenario file"
        if exp.printed_noise is not None:
            exp.printed_noise.check(exp)


def test_the_report_order_is_by_section_rank_then_order_then_module():
    from dqhybrid.experiments.core import CATALOG

    ranks = {k: s.rank for k, s in CATALOG.sections.items()}
    keys = [(ranks[CATALOG.section_of(e)], e.order, type(e).__module__) for e in EXPERIMENTS.values()]
    assert keys == sorted(keys)
    assert list(EXPERIMENTS)[:7] == ["exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "trap"]
    assert [s.key for s in CATALOG] == ["paper", "dynamics", "tracking", "torque"] and CATALOG.main.key == "paper"


@pytest.mark.parametrize(
    "first",
    [
        "dqhybrid.experiments.dynamics.mst",
        "dqhybrid.experiments.tracking",
        "dqhybrid.experiments.torque.flip",
        "dqhybrid.experiments.core",
        "dqhybrid.experiments.report",
        "dqhybrid.experiments.paper",
    ],
)
def test_the_report_order_does_not_depend_on_what_is_imported_first(first):
    import subprocess
    import sys

    code = (
        f"import {first}; from dqhybrid.experiments.core import CATALOG, EXPERIMENTS; CATALOG.load(); "
        "print(list(EXPERIMENTS))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    names = eval(out)  # noqa: S307 - a list of names printed by the line above
    assert names == list(EXPERIMENTS)


_TOY_SECTION = """
from dqhybrid.experiments.core import discover, register_section

SECTION = register_section("toys", "Toys", "A section of toys.", rank=99, package=__name__, short="toys")
discover(__name__, __path__)
"""

_TOY_MODULE = """
from dqhybrid.experiments.core import Experiment, register_experiment


@register_experiment
class {cls}(Experiment):
    name = "{name}"
    title = "{name}"
    scenarios = ("trap_hybrid",)
    order = {order}

    def n_ticks(self, settings):
        return 0

    def run(self, settings, tick):
        return self.result()

    def statements(self):
        return {{}}

    def judge(self, result):
        return []
"""


def test_a_module_dropped_into_a_section_package_is_an_experiment(tmp_path):
    """A new experiment is one file: nothing lists it, and its section is its package's."""
    import subprocess
    import sys

    pkg = tmp_path / "toy_section"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(_TOY_SECTION)
    (pkg / "b_first.py").write_text(_TOY_MODULE.format(cls="B", name="toy_b", order=1))
    (pkg / "a_second.py").write_text(_TOY_MODULE.format(cls="A", name="toy_a", order=2))
    (pkg / "_helper.py").write_text("raise RuntimeError('a helper module is not imported by discover')\n")
    code = (
        "import toy_section; from dqhybrid.experiments.core import CATALOG, EXPERIMENTS; CATALOG.load(); "
        "print([(n, CATALOG.section_of(n)) for n in EXPERIMENTS][-3:])"
    )
    env = {**__import__("os").environ, "PYTHONPATH": f"{tmp_path}:{__import__('os').environ.get('PYTHONPATH', '')}"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert eval(out.stdout)[-2:] == [("toy_b", "toys"), ("toy_a", "toys")]  # noqa: S307 - printed above


def test_sections_are_checked():
    from dqhybrid.experiments.core import register_section

    with pytest.raises(ValueError, match="Expected a new section key, got 'paper'"):
        register_section("paper", "again", "", rank=7)
    with pytest.raises(ValueError, match=r"Expected a rank no other section has, got 1 \(section 'dynamics'\)"):
        register_section("again", "again", "", rank=1)
    with pytest.raises(ValueError, match="Expected a section rank >= 0 and finite"):
        register_section("again", "again", "", rank=-1)
    with pytest.raises(ValueError, match="identifier"):
        register_section("not a key", "again", "", rank=8)
