"""The torque-level experiments' pieces: reversals, Monte Carlo cells across backends, the pulse run, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dqhybrid.experiments.paper import EXPERIMENTS
from dqhybrid.experiments.torque import REVERSAL_BAND, torque_reversals, torque_trials
from dqhybrid.experiments.torque._common import cell_of, mc_stats, run_cells


def test_reversals_count_sign_changes_outside_the_band():
    lim = np.array([100.0, 10.0])
    band = REVERSAL_BAND * lim  # 1 N m and 0.1 N m
    tau = np.array(
        [
            [5.0, 0.05],  # joint 2 inside its band: no sign yet
            [0.5, -0.5],  # joint 1 inside: keeps +; joint 2 -
            [-2.0, 0.5],  # joint 1 -: reversal; joint 2 +: reversal
            [-0.9, 0.09],  # both inside: nothing
            [3.0, 0.2],  # joint 1 +: reversal; joint 2 still +
        ]
    )
    assert band.tolist() == [1.0, 0.1]
    assert torque_reversals(tau, lim) == 3
    assert torque_reversals(np.zeros((4, 2)), lim) == 0


@pytest.fixture(scope="module")
def cells():
    exp = EXPERIMENTS["torque_chatter"]
    out = {}
    for key, name in (("hybrid", "torque_noise_hybrid"), ("wrench", "torque_noise_wrench_discontinuous")):
        scn = exp.load(name, **{"scenario.horizon": 0.03})
        out[key] = cell_of(scn, 11)
    return out


def test_monte_carlo_cells_do_not_depend_on_the_backend(cells):
    local = run_cells(cells, 4, "local")
    procs = run_cells(cells, 4, "processes")
    for key in cells:
        for m in local[key]:
            assert np.array_equal(local[key][m], procs[key][m], equal_nan=True), (key, m)
    assert local["wrench"]["n_switches"].shape == (4,)
    s = mc_stats(local["wrench"])
    assert s["n_seeds"] == 4 and 0.0 <= s["frac_calm"] <= 1.0


def test_one_trial_alone_equals_the_same_trial_in_its_cell(cells):
    all4 = torque_trials(np.arange(4), **cells["hybrid"])
    one = torque_trials(np.array([2]), **cells["hybrid"])
    for m in all4:
        assert np.array_equal(all4[m][2], one[m][0], equal_nan=True), m


def test_the_pulse_run_continues_the_law_with_its_memory():
    from dqhybrid.experiments.torque.disturbance import PULSE_DURATION, pulse_run

    exp = EXPERIMENTS["torque_disturbance"]
    numbers, series = pulse_run(exp.load("torque_pulse_hybrid", **{"scenario.horizon": 1.0}), 1)
    assert numbers["eta_end_of_pulse"] < 0.0  # pushed past eta = 0 within the pulse
    assert numbers["n_switches"] == 0
    assert numbers["ee_rotation_in_pulse"] > np.pi
    assert numbers["pulse_torque"] == [0.0, 0.0, 2.1]
    assert series["state"].shape == (1001, 14)
    assert PULSE_DURATION < 1.0


def test_a_torque_scenario_runs_from_the_command_line(tmp_path):
    from dqhybrid.cli.main import main

    out = tmp_path / "run"
    rc = main(["run", "torque_hold_hybrid", "--out", str(out)])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["ee_rotation_travelled"] < 1e-6  # x_d = -x_m exactly: the hybrid law holds still
    assert m["torque_saturated_samples"] == 0
    arrays = np.load(out / "trajectory.npz")
    assert arrays["tau"].shape == (5000, 7) and arrays["x"].shape == (5001, 14)  # x: the state [q, q_dot]
    assert arrays["theta"].shape == (5001, 7) and arrays["u"].shape == (5000, 6)
    from dqhybrid.systems import Solution

    sol = Solution.load(out)  # a torque-level run loads back, its joint torques among the extras
    np.testing.assert_array_equal(sol.extras["tau"], arrays["tau"])
    assert sol.backend == "hosted" and sol.termination.name == "T_END"


def test_the_torque_section_has_its_own_period_and_the_old_trial_names_resolve():
    import dqhybrid.montecarlo.trials as old
    from dqhybrid.experiments import torque

    for exp in EXPERIMENTS.values():
        if exp.name.startswith("torque_"):
            assert {exp.load(s).sampling.period for s in exp.scenarios} == {torque.CONTROL_PERIOD}, exp.name
    assert old.torque_trials is torque_trials and old.torque_reversals is torque_reversals
    assert old.REVERSAL_BAND == REVERSAL_BAND
    with pytest.raises(AttributeError, match="has no attribute 'nothing'"):
        old.nothing  # noqa: B018
