"""Every registered experiment keeps its own promises: ticks, claims, scenario files (tiny settings, no figures)."""

import math

import pytest

from dqhybrid.experiments import paper
from dqhybrid.experiments.core import criteria as rules
from dqhybrid.experiments.paper import EXPERIMENTS, PaperSettings, run_all

#: Small enough that the whole registry runs in seconds (the numbers mean nothing).
TINY = PaperSettings(
    quick=True,
    n_seeds=3,
    periods=(0.1,),
    period=0.1,
    delta_grid=(0.1, 0.3),
    manipulator_period=0.5,
    exp5_period=0.05,
    n_time_seeds=2,
    animations=False,
)
SHIPPED = ["exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "trap"]


def test_the_shipped_experiments_in_report_order():
    assert list(EXPERIMENTS)[: len(SHIPPED)] == SHIPPED
    assert set(paper.NOISE_READINGS) == {"exp1", "exp2", "exp3", "exp6"}
    assert paper.NOISE_READINGS["exp1"] == {"printed": 0.16, "text": "N(0, 0.16), called a variance"}


@pytest.mark.parametrize("name", SHIPPED)
def test_ticks_and_claims_match_what_the_experiment_declares(name):
    exp = EXPERIMENTS[name]
    ticks = []
    results, _ = run_all(TINY, [name], tick=lambda: ticks.append(1))
    res = results[name]
    assert res.status == "ok" and res.name == name and res.title == exp.title
    assert len(ticks) == exp.n_ticks(TINY)
    entries = exp.claims(res)
    assert list(dict.fromkeys(c["id"] for c in entries)) == list(exp.statements())
    for c in entries:
        assert c["experiment"] == name and c["statement"] == exp.statements()[c["id"]]


@pytest.mark.parametrize("name", [n for n in SHIPPED if EXPERIMENTS[n].printed_noise is not None])
def test_printed_noise_agrees_with_the_scenario_files(name):
    exp = EXPERIMENTS[name]
    exp.printed_noise.check(exp)  # raises on a disagreement
    assert {s for s, _ in exp.printed_noise.files} <= set(exp.scenarios)


def test_a_printed_noise_that_disagrees_with_its_file_fails():
    wrong = rules.PrintedNoise(0.2, "N(0, {printed:g})", None, files=(("exp1_hybrid", "variance"),))
    with pytest.raises(
        ValueError,
        match=r"exp1_hybrid: noise.std = 0.4: expected 0.447.*printed 0.2 under the "
        r"variance reading",
    ):
        wrong.check(EXPERIMENTS["exp1"])


def test_settings_come_from_the_scenario_files():
    results, _ = run_all(TINY, ["exp4", "exp5", "trap"])
    exp4, exp5, trap = (results[n].settings for n in ("exp4", "exp5", "trap"))
    load = {n: EXPERIMENTS[n].load for n in ("exp4", "exp5", "trap")}
    p = dict(load["exp4"]("exp4_delta_015").controller.params)
    assert exp4["controller"] == {"kind": "hybrid", "k1": p["k1"], "k2": p["k2"], "h0": p["h0"]}
    assert exp4["deltas"] == [p["delta"], dict(load["exp4"]("exp4_delta_095").controller.params)["delta"]]
    hybrid5 = load["exp5"]("exp5_hybrid")
    assert (exp5["robot"], exp5["damping"], exp5["delta"], exp5["gains"]) == (
        hybrid5.plant.robot,
        hybrid5.plant.damping,
        dict(hybrid5.controller.params)["delta"],
        dict(hybrid5.controller.params)["k1"],
    )
    assert exp5["horizon_s"] == hybrid5.horizon
    assert trap["alpha"] == dict(load["trap"]("trap_hybrid").noise.params)["alpha"]
    assert trap["delta"] == dict(load["trap"]("trap_hybrid").controller.params)["delta"]


def test_thresholds_are_printed_as_the_rules_use_them():
    assert rules.number(1e-9) == "1e-9" and rules.number(0.25) == "0.25" and rules.percent(0.95) == "95%"
    assert rules.CHATTERING == f">= {rules.CHATTER_MIN_SWITCHES} switches within the horizon"
    assert rules.ETA_CONVERGED_ANGLE == pytest.approx(2 * math.acos(rules.ETA_CONVERGED))
