"""Scenario files at the dynamic level: the torque-driven body, wrench laws, [[noise]] chains, bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from dqhybrid.control import HybridPoseWrench, Sensors, TwistGaussian
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import ScenarioError, loads_scenario
from dqhybrid.systems import RigidBodyDynamics

GOOD = """
[scenario]
name = "body"
horizon = 2.0
seed = 2
[plant]
kind = "rigid_body_dynamics"
mass = 100.0
inertia = [[22, 0.2, 0.5], [0.2, 20, 0.4], [0.5, 0.4, 23]]
initial_pose = [0.3320, 0.4618, 0.1917, 0.7999, 0, 0, 0, 0]
project_initial_pose = true
initial_twist = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
[controller]
kind = "hybrid_wrench"
c = 5.0
k_p = 5.0
k_omega = 30.0
k_v = 40.0
delta = 0.4
[sampling]
period = 0.01
[[noise]]
kind = "eta_gaussian"
std = 0.05
[[noise]]
kind = "twist_gaussian"
std_omega = 0.01
bias_omega = [0.001, 0.0, 0.0]
"""


def test_a_dynamic_scenario_builds_its_components_and_runs():
    s = loads_scenario(GOOD, "body.toml")
    plant = s.plant.build()
    assert isinstance(plant, RigidBodyDynamics) and plant.mass == 100.0 and plant.inertia[0] == (22.0, 0.2, 0.5)
    assert s.plant.initial_twist == (0.1,) * 6
    assert isinstance(s.controller.build(), HybridPoseWrench)
    noise = s.noise.build()
    assert isinstance(noise, Sensors) and isinstance(noise.models[1], TwistGaussian)
    d = s.to_dict()
    assert d["noise"]["models"][1] == {"kind": "twist_gaussian", "std_omega": 0.01, "bias_omega": [0.001, 0.0, 0.0]}
    assert d["plant"]["inertia"][2] == [0.5, 0.4, 23.0] and d["plant"]["initial_twist"] == [0.1] * 6
    json.dumps(d)
    r = run_scenario(s)
    assert r.arrays["state"].shape == (201, 14) and r.arrays["wrench"].shape == (200, 6)
    np.testing.assert_allclose(r.arrays["state"][0, 8:], 0.1)
    assert r.metrics["torque_effort"] > 0 and r.metrics["force_effort"] > 0
    assert r.info["backend"] == "compiled"


def _bad(old, new):
    assert old in GOOD
    return GOOD.replace(old, new)


@pytest.mark.parametrize(
    "text, match",
    [
        (_bad("mass = 100.0", "mass = 0.0"), r"plant\.mass = 0\.0: expected a number > 0$"),
        (
            _bad("[[22, 0.2, 0.5], [0.2, 20, 0.4], [0.5, 0.4, 23]]", "[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]"),
            r"plant\.inertia = \[\[1, 0\.5, 0\], .*: expected a symmetric matrix$",
        ),
        (
            _bad("[[22, 0.2, 0.5], [0.2, 20, 0.4], [0.5, 0.4, 23]]", "[[1, 0, 0], [0, -1, 0], [0, 0, 1]]"),
            r"plant\.inertia = .*: expected a positive definite matrix, got principal moments \(-1, 1, 1\)$",
        ),
        (
            _bad("[[22, 0.2, 0.5], [0.2, 20, 0.4], [0.5, 0.4, 23]]", "[[1, 0, 0], [0, 1, 0], [0, 0, 3]]"),
            r"plant\.inertia = .*: expected principal moments satisfying I1 \+ I2 >= I3",
        ),
        (
            _bad("[[22, 0.2, 0.5], [0.2, 20, 0.4], [0.5, 0.4, 23]]", "[[1, 0, 0], [0, 1, 0]]"),
            r"plant\.inertia = .*: expected a 3x3 matrix",
        ),
        (
            _bad("initial_twist = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]", "initial_twist = [0.1, 0.1]"),
            r"plant\.initial_twist = \[0\.1, 0\.1\]: expected a list of 6 numbers$",
        ),
        (
            _bad("initial_twist = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]", "initial_twist = [0.1, 0.1, 0.1, 0.1, 0.1, nan]"),
            r"plant\.initial_twist\[5\] = nan: expected a finite number$",
        ),
        (_bad("k_omega = 30.0", "k_omega = -30.0"), r"controller\.k_omega = -30\.0: expected a gain > 0$"),
        (_bad("delta = 0.4", "delta = 1.4"), r"controller\.delta = 1\.4: expected a number in \[0, 1\)$"),
        (
            _bad('kind = "hybrid_wrench"', 'kind = "hybrid"'),
            r"controller\.kind = 'hybrid': expected a controller whose output the plant 'rigid_body_dynamics' takes",
        ),
        (
            _bad('kind = "twist_gaussian"\nstd_omega = 0.01', 'kind = "twist_gaussian"\nstd_omega = -0.01'),
            r"noise\[1\]\.std_omega = -0\.01: expected a number >= 0$",
        ),
    ],
)
def test_bad_dynamic_scenarios_get_one_line_errors(text, match):
    with pytest.raises(ScenarioError, match=r"^body\.toml: " + match):
        loads_scenario(text, "body.toml")


def test_a_twist_model_on_a_kinematic_plant_and_a_wrench_law_on_it_are_refused():
    kinematic = """
[scenario]
name = "k"
horizon = 1.0
[plant]
kind = "rigid_body"
initial_pose = [1, 0, 0, 0, 0, 0, 0, 0]
[controller]
kind = "hybrid"
k = 1.0
delta = 0.3
"""
    with pytest.raises(ScenarioError, match=r"noise\[0\]\.kind = 'twist_gaussian': expected a pose model"):
        loads_scenario(kinematic + '[[noise]]\nkind = "twist_gaussian"\nstd_omega = 0.1\n', "k.toml")
    wrench = kinematic.replace('kind = "hybrid"\nk = 1.0\ndelta = 0.3', 'kind = "constant_wrench"')
    with pytest.raises(
        ScenarioError,
        match=r"controller\.kind = 'constant_wrench': expected a controller whose "
        r"output the plant 'rigid_body' takes \(one of \['hybrid'",
    ):
        loads_scenario(wrench, "k.toml")
    with pytest.raises(ScenarioError, match=r"FilipeTsiotras|controller\.inertia = .*: expected a symmetric matrix"):
        loads_scenario(
            _bad(
                """kind = "hybrid_wrench"
c = 5.0
k_p = 5.0
k_omega = 30.0
k_v = 40.0
delta = 0.4""",
                """kind = "filipe_tsiotras"
k_r = 0.05
k_q = 0.25
k_v = 15.0
k_omega = 15.0
mass = 100.0
inertia = [[1, 1, 0], [0, 1, 0], [0, 0, 1]]""",
            ),
            "body.toml",
        )


def test_the_cli_reports_a_bad_dynamic_scenario_in_one_line_with_status_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(_bad("mass = 100.0", "mass = -3.0"), encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "plant.mass = -3.0: expected a number > 0" in lines[0] and "Traceback" not in out.stderr
    assert not (tmp_path / "o").exists()
