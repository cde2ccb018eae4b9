"""Scenario files with the composable blocks: nested component tables, their messages, and `dqhybrid run`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dqhybrid.cli.main import main
from dqhybrid.experiments.scenario import ScenarioError, loads_scenario
from dqhybrid.systems import ActuatorLag, InputDelay, MeasurementDelay, RigidBodyKinematics, Saturation

#: Every block at once: a lagged body, a delayed saturated hybrid law, a delayed eta-noise sensor.
BLOCKS = """\
[scenario]
name = "blocks"
horizon = 1.0
seed = 3

[plant]
kind = "actuator_lag"
tau = 0.2
plant = {kind = "rigid_body"}
initial_pose = [0.001, 0.78, 0.57, 0.28, -1.28, 1.50, -2.44, 0.77]
project_initial_pose = true

[controller]
kind = "input_delay"
n = 2
controller = {kind = "saturation", limit = 0.5, controller = {kind = "hybrid", k = 2.0, delta = 0.3}}

[sampling]
period = 0.05
backend = "numpy"

[noise]
kind = "measurement_delay"
n = 1
model = {kind = "eta_gaussian", std = 0.1}
"""


def test_a_scenario_builds_the_nested_components():
    s = loads_scenario(BLOCKS, "blocks.toml")
    plant, law, model = s.plant.build(), s.controller.build(), s.noise.build()
    assert plant == ActuatorLag(RigidBodyKinematics(), tau=0.2)
    assert isinstance(law, InputDelay) and law.n == 2 and isinstance(law.controller, Saturation)
    assert law.controller.controller.delta == 0.3 and law.controller.controller.k1 == 2.0
    assert isinstance(model, MeasurementDelay) and model.model.std == 0.1
    cfg = json.loads(json.dumps(s.to_dict()))  # JSON-ready, nested as written
    assert cfg["controller"]["controller"]["controller"] == {"kind": "hybrid", "k": 2.0, "delta": 0.3}
    assert hash(s.controller) == hash(loads_scenario(BLOCKS, "again.toml").controller)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "k = 2.0, delta",
            "k = -2.0, delta",
            "blocks.toml: controller.controller.controller.k = -2.0: expected a gain > 0",
        ),
        ('{kind = "saturation"', '{kind = "nope"', "controller.controller.kind = 'nope': expected one of ["),
        ('plant = {kind = "rigid_body"}\n', "", "plant.plant = None: expected a plant table {kind = ..., ...}"),
        ('plant = {kind = "rigid_body"}', "plant = 3", "plant.plant = 3: expected a plant table"),
        ("n = 2\n", "n = 0\n", "controller.n = 0: expected an integer in [1, 10000]"),
        ("n = 2\n", "n = 2\ninitial = [1.0]\n", "controller.initial = [1.0]: expected to have 6 numbers"),
        ("tau = 0.2", "tau = 0.0", "plant.tau = 0.0: expected a number > 0"),
        ("limit = 0.5", "limit = 0.5, speed = 2", "controller.controller.speed = 2: expected one of the keys"),
        (
            'plant = {kind = "rigid_body"}',
            'plant = {kind = "manipulator", robot = "franka_panda"}',
            "plant.kind = 'actuator_lag': expected a block around a plant whose initial state is a pose",
        ),
    ],
)
def test_a_bad_nested_table_names_its_key(old, new, message):
    assert old in BLOCKS
    with pytest.raises(ScenarioError) as err:
        loads_scenario(BLOCKS.replace(old, new, 1), "blocks.toml")
    assert message in str(err.value)


def test_a_block_controller_the_plant_does_not_take_is_refused():
    text = BLOCKS.replace('{kind = "hybrid", k = 2.0, delta = 0.3}', '{kind = "constant_wrench"}')
    with pytest.raises(
        ScenarioError,
        match=r"controller.kind = 'input_delay': expected a controller whose output the plant 'actuator_lag' takes",
    ):
        loads_scenario(text, "blocks.toml")


def test_dqhybrid_run_with_every_block_agrees_on_numpy_and_compiled(tmp_path):
    files = {}
    for backend in ("numpy", "compiled"):
        src = tmp_path / f"{backend}.toml"
        src.write_text(BLOCKS.replace('backend = "numpy"', f'backend = "{backend}"'))
        out = tmp_path / backend
        assert main(["run", str(src), "--out", str(out), "--no-figures", "--quiet"]) == 0
        man = json.loads((out / "manifest.json").read_text())
        assert man["info"]["backend"] == backend
        assert man["config"]["noise"] == {
            "kind": "measurement_delay",
            "n": 1,
            "model": {"kind": "eta_gaussian", "std": 0.1},
        }
        files[backend] = np.load(out / "trajectory.npz")
    a, b = files["numpy"], files["compiled"]
    assert a["x"].shape == (21, 14) and a["memory"].shape == (21, 1 + 3 * 6)
    for key in ("x", "u", "y", "memory", "x_e", "h"):
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-12)
    u = a["u"]
    np.testing.assert_array_equal(u[:2], 0.0)  # the delay's first n outputs
    assert np.max(np.linalg.norm(u, axis=-1)) <= 0.5 * (1 + 1e-15)  # the saturation
    np.testing.assert_array_equal(a["y"][1], a["y"][0])  # the sensor's first reading, repeated
