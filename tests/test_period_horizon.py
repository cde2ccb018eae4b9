"""A sample period that does not divide the horizon is refused everywhere (it used to overshoot: H = 10,
T = 6 sampled at 0, 6, 12), with one line and exit 2 from the command line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from dqhybrid.control import HybridHysteresis
from dqhybrid.experiments.scenario import ScenarioError, loads_scenario
from dqhybrid.montecarlo.sweep import parse_sweep
from dqhybrid.systems import RigidBodyKinematics, check_period_horizon, simulate

SCENARIO = """
[scenario]
name = "p"
horizon = 10.0
[plant]
kind = "rigid_body"
initial_pose = [1, 0, 0, 0, 0, 0, 0, 0]
[controller]
kind = "hybrid"
k = 1.0
delta = 0.3
[sampling]
period = 6.0
"""


@pytest.mark.parametrize("period, horizon", [(6.0, 10.0), (0.003, 1.0), (0.3, 1.0)])
def test_the_api_refuses_a_period_that_does_not_divide_the_horizon(period, horizon):
    with pytest.raises(ValueError, match="whole number of periods, got horizon / period = "):
        check_period_horizon(period, horizon)
    with pytest.raises(ValueError, match="choose a period that divides the horizon"):
        simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.eye(8)[0], horizon, period=period)


@pytest.mark.parametrize(
    "period, horizon, n",
    [(0.001, 70.0, 70000), (0.002, 70.0, 35000), (0.01, 20.0, 2000), (0.1, 0.3, 3), (1 / 3, 1.0, 3)],
)
def test_decimal_periods_that_divide_the_horizon_up_to_round_off_are_taken(period, horizon, n):
    assert check_period_horizon(period, horizon)[2] == n
    sol = simulate(
        RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.eye(8)[0], horizon, period=period, save="summary"
    )
    assert sol.summary.final_x.shape == (8,)


def test_scenario_files_refuse_it_in_one_line_and_the_continuous_mode_does_not_care():
    with pytest.raises(
        ScenarioError,
        match=r"^p\.toml: sampling\.period = 6\.0: expected a period that divides "
        r"scenario\.horizon = 10 \(horizon / period = 1\.66667\)$",
    ):
        loads_scenario(SCENARIO, "p.toml")
    # in continuous time the period is only the solver's largest step
    assert loads_scenario(SCENARIO.replace("period = 6.0", 'period = 6.0\nmode = "continuous"'), "p.toml")


def test_sweeps_refuse_it_in_every_cell():
    text = """
seed = 1
trials = 4
[base]
controller = { kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }
noise = { kind = "eta_gaussian", std = 0.1 }
period = 0.01
horizon = 1.0
initial = { kind = "uniform_random", translation_scale = 1.0 }
[grid]
period = [0.01, 0.03]
"""
    with pytest.raises(
        ValueError,
        match=r"base\.horizon.*whole number of periods in every cell, got horizon / period "
        r"= 33\.3333 \(period 0\.03\)",
    ):
        parse_sweep(text, "s.toml")


def test_the_cli_says_one_line_and_exits_2(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(SCENARIO)
    p = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", str(f), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "divides scenario.horizon" in p.stderr and not (tmp_path / "o").exists()


MANIPULATOR = """
[scenario]
name = "arm"
horizon = 1.0
[plant]
kind = "manipulator"
robot = "comau_smart_six"
joint_limits = "none"   # theta3 = 0.2: beyond the datasheet's axis 3 stroke
initial_joints = [0.1, -0.3, 0.2, 0.4, 0.5, -0.2]
desired_pose = [0.9, 0.1, 0.0, 0.4, 0.0, 0.1, 0.0, 0.0]
project_initial_pose = true
[controller]
kind = "hybrid"
k = 1.0
delta = 0.3
[sampling]
period = 0.01
"""


def test_a_zero_desired_pose_gets_one_line_not_a_traceback(tmp_path):
    bad = MANIPULATOR.replace(
        "desired_pose = [0.9, 0.1, 0.0, 0.4, 0.0, 0.1, 0.0, 0.0]", "desired_pose = [0, 0, 0, 0, 0, 0, 0, 0]"
    )
    with pytest.raises(
        ScenarioError,
        match=r"^arm\.toml: plant\.desired_pose = \[0, 0, 0, 0, 0, 0, 0, 0\]: expected a "
        r"dual quaternion with a nonzero primary part$",
    ):
        loads_scenario(bad, "arm.toml")
    f = tmp_path / "arm.toml"
    f.write_text(bad)
    p = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", str(f), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_a_manipulator_scenario_in_continuous_mode_runs_in_continuous_time():
    import warnings

    from dqhybrid.experiments.run import run_scenario

    scn = loads_scenario(MANIPULATOR.replace("period = 0.01", 'period = 0.01\nmode = "continuous"'), "arm.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_scenario(scn)
    assert r.info["backend"] == "continuous" and r.info["termination"] == "T_END"
    assert r.arrays["t"][-1] == 1.0 and np.all(np.diff(r.arrays["t"]) <= 0.01 + 1e-12)
