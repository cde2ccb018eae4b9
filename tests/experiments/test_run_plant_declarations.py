"""A plant defined only in this file says what it is, and `dqhybrid run` and sweeps follow its word.

The toy is a kinematic body with a first-order actuator lag (state ``[pose, twist]``, input the
commanded body twist): the plant of issue 23's report, whose run was saved with its twist
command as "wrench" and reported ``force_effort`` and ``lyapunov_flow_increases = None``.
It declares its start keys (``initial_twist``), its saved series (``twist_command``), its
metrics (``command_effort``, no Lyapunov monitor) and its figures; it even calls its state
``"pose_twist"`` (the torque-driven body's word), on which nothing may branch.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import pytest

from dqhybrid.algebra import mul, normalize
from dqhybrid.algebra._validation import check_unit_dq
from dqhybrid.cli.main import main
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import ScenarioError, loads_scenario
from dqhybrid.params import param
from dqhybrid.systems import PLANTS, Plant, RigidBodyDynamics, RigidBodyKinematics, Solution
from dqhybrid.systems._results import META_KEY
from dqhybrid.systems.plant import DQ_NAMES, POSE_START_KEYS, pure_from_vec6, rigid_body_step, start_vector

_TWIST = ("w_x", "w_y", "w_z", "v_x", "v_y", "v_z")


@dataclass(frozen=True)
class LaggedBody(Plant):
    """A kinematic body whose twist follows the commanded one with a first-order lag ``tau``."""

    tau: float = param(0.2, gt=0, unit="s", doc="time constant of the actuator lag")

    kind: ClassVar[str] = "toy_lagged_body"
    input_kind: ClassVar[str] = "body_twist"
    n_input: ClassVar[int] = 6
    state_kind: ClassVar[str] = "pose_twist"  # the torque-driven body's word: nothing may branch on it
    scenario_keys: ClassVar[tuple[str, ...]] = POSE_START_KEYS + ("initial_twist",)
    series: ClassVar[Mapping[str, Mapping[str, Any]]] = {
        "twist_command": {
            "names": list(_TWIST),
            "units": ["rad/s"] * 3 + ["m/s"] * 3,
            "doc": "the commanded body twist over [t_k, t_{k+1}) (K, 6)",
        }
    }
    metric_units: ClassVar[Mapping[str, str | None]] = {"command_effort": "rad"}

    @property
    def n_state(self) -> int:
        return 14

    @property
    def state_names(self) -> tuple[str, ...]:
        return DQ_NAMES + _TWIST

    def check_state(self, x0, name="x0"):
        x0 = np.asarray(x0, dtype=np.float64)
        if x0.ndim == 0 or x0.shape[-1] != 14:
            raise ValueError(f"Expected {name} to have shape (..., 14), got {x0.shape}")
        check_unit_dq(x0[..., :8], name)
        return x0

    def pose(self, x):
        return np.asarray(x, dtype=np.float64)[..., :8]

    def step(self, x, u, period):
        x, u = np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64)
        a = np.exp(-period / self.tau)
        xi = x[..., 8:]
        mean = u + (xi - u) * (self.tau / period) * (1.0 - a)  # the twist's mean over the period
        return np.concatenate([rigid_body_step(x[..., :8], mean, period), u + (xi - u) * a], axis=-1)

    def flow(self, t, x, u):
        dx = 0.5 * mul(x[..., :8], pure_from_vec6(x[..., 8:]))
        return np.concatenate([dx, (np.asarray(u) - x[..., 8:]) / self.tau], axis=-1)

    def project(self, x):
        return np.concatenate([normalize(x[..., :8]), x[..., 8:]], axis=-1)

    # --- what it is
    def check_start(self, start, fail, *, reference):
        out = super().check_start(start, fail, reference=reference)
        out["initial_twist"] = start_vector(fail, "plant.initial_twist", start.get("initial_twist", [0.0] * 6), 6)
        return out

    def start_state(self, start, rng):
        pose = np.asarray(start["initial_pose"], dtype=np.float64)
        twist = np.broadcast_to(np.asarray(start["initial_twist"]), pose.shape[:-1] + (6,))
        return self.check_state(np.concatenate([pose, twist], axis=-1)), {}

    def applied_twist(self, x, u):
        return np.asarray(x)[..., 8:14]  # its own twist (the command only drives it)

    def run_series(self, solution, reference):
        return {"state": np.asarray(solution.x), "twist_command": np.asarray(solution.u)[: len(solution.t) - 1]}

    def run_metrics(self, solution, series):
        u = series["twist_command"]
        return {"command_effort": float(np.sum(np.diff(solution.t)[: len(u)] * np.linalg.norm(u, axis=-1)))}


@dataclass(frozen=True)
class MonitoredLaggedBody(LaggedBody):
    """The same body, declaring the paper's Lyapunov monitor of the pose error."""

    kind: ClassVar[str] = "toy_lagged_body_monitored"
    lyapunov_monitor: ClassVar[str | None] = "pose_error"


@pytest.fixture(autouse=True)
def registered():
    PLANTS.register(LaggedBody)
    PLANTS.register(MonitoredLaggedBody)
    yield
    PLANTS.unregister("toy_lagged_body")
    PLANTS.unregister("toy_lagged_body_monitored")


POSE = [0.6, 0.8, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0]
SCENARIO = f"""
[scenario]
name = "lagged"
horizon = 1.0
seed = 4

[plant]
kind = "KIND"
tau = 0.1
initial_pose = {POSE}
project_initial_pose = true
initial_twist = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]

[controller]
kind = "hybrid"
k = 2.0
delta = 0.3

[sampling]
period = 0.01

[noise]
kind = "eta_gaussian"
std = 0.05
"""


def _scenario(kind: str = "toy_lagged_body") -> str:
    return SCENARIO.replace("KIND", kind)


def test_dqhybrid_run_saves_its_input_under_its_own_name_and_only_its_metrics(tmp_path):
    path = tmp_path / "lagged.toml"
    path.write_text(_scenario())
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    # no torque-driven body's metrics, no Lyapunov count (it declares no monitor); its own metric, with its unit
    for wrong in ("force_effort", "torque_effort", "lyapunov_flow_increases", "joint_limit_violations"):
        assert wrong not in m and wrong not in m["units"]
    assert m["command_effort"] > 0 and m["units"]["command_effort"] == "rad"
    # its input is saved as twist_command (names and units as declared), and no "wrench"
    sol = Solution.load(out)
    assert "wrench" not in sol.extras and set(sol.extras) >= {"twist_command", "twist", "x_e"}
    np.testing.assert_array_equal(sol.extras["twist_command"], sol.u)
    # the run's twist is the body's own (the state's), not the command
    np.testing.assert_array_equal(sol.extras["twist"], sol.x[:-1, 8:14])
    assert not np.allclose(sol.extras["twist"], sol.u)
    np.testing.assert_allclose(sol.x[0, 8:], [0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    table = pd.read_parquet(out / "trajectory.parquet")
    assert {f"twist_command.{n}" for n in _TWIST} <= set(table.columns)
    assert not any(c.startswith("wrench") for c in table.columns)
    with np.load(out / "trajectory.npz") as z:  # the metadata gives the declared names and units
        meta = json.loads(str(z[META_KEY][()]))
    text = json.dumps(meta)
    assert '"twist_command"' in text and "the commanded body twist" in text
    # the pose figures only (no arm to draw)
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["pose.png", "pose.svg"]


def test_a_declared_lyapunov_monitor_is_reported():
    r = run_scenario(loads_scenario(_scenario("toy_lagged_body_monitored"), "m.toml"))
    assert isinstance(r.metrics["lyapunov_flow_increases"], int)
    assert "lyapunov_flow_increases" not in run_scenario(loads_scenario(_scenario(), "l.toml")).metrics
    s = run_scenario(loads_scenario(_scenario(), "l.toml"), save="summary")
    assert "lyapunov_flow_increases" not in s.metrics and "force_effort" not in s.metrics


def test_its_scenario_schema_is_what_it_declares():
    scn = loads_scenario(_scenario(), "l.toml")
    assert scn.plant.initial_twist == (0.0, 0.0, 0.5, 0.0, 0.0, 0.0)
    rest = loads_scenario(_scenario().replace("initial_twist = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]\n", ""), "r.toml")
    assert rest.plant.initial_twist == (0.0,) * 6  # its default, from its check_start
    with pytest.raises(
        ScenarioError, match=r"^b\.toml: plant\.initial_twist = \[0\.0, 1\.0\]: expected a list of 6 numbers$"
    ):
        loads_scenario(_scenario().replace("[0.0, 0.0, 0.5, 0.0, 0.0, 0.0]", "[0.0, 1.0]"), "b.toml")
    # an arm's key is not among its keys
    with pytest.raises(ScenarioError, match=r"plant\.initial_joints = 'random': expected one of the keys \["):
        loads_scenario(_scenario().replace("tau = 0.1", 'tau = 0.1\ninitial_joints = "random"'), "b.toml")
    with pytest.raises(ScenarioError, match=r"plant\.initial_pose = None: expected 8 numbers \(missing\)"):
        loads_scenario(_scenario().replace(f"initial_pose = {POSE}\n", ""), "b.toml")


def test_it_runs_in_a_sweep_with_its_start_keys(tmp_path):
    from dqhybrid.montecarlo import sweep as S

    text = """
seed = 3
trials = 4
chunk_trials = 2

[base]
plant = { kind = "toy_lagged_body", tau = 0.1, initial_twist = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0] }
controller = { kind = "hybrid", k = 2.0, delta = 0.3 }
noise = { kind = "eta_gaussian", std = 0.05 }
period = 0.01
horizon = 0.3
initial = { kind = "uniform_random", translation_scale = 0.5 }

[grid]
"plant.tau" = [0.05, 0.2]
"""
    spec = S.parse_sweep(text, "lag_sweep.toml")
    out = S.sweep_trials(np.arange(4), spec=spec, cell=0)
    assert np.all(out["v_increases"] == -1)  # no Lyapunov monitor declared
    assert np.all(np.isfinite(out["effort"]))  # the effort of its own twist
    # each trial starts at its drawn pose, with the file's twist (as dqhybrid run would)
    poses = S._initial_states(spec, spec.seed, np.arange(4))
    first = LaggedBody(0.05).output(np.concatenate([poses, np.tile([0.0, 0.0, 0.5, 0, 0, 0], (4, 1))], -1), _ref())
    np.testing.assert_allclose(out["eta0"], first[:, 0])
    S.run_sweep(spec, tmp_path / "o")
    assert len(S.read_results(tmp_path / "o").to_pandas()) == 8


def _ref():
    from dqhybrid.systems import ConstantPose

    return ConstantPose().sample(0.0)


@pytest.mark.parametrize(
    ("cls", "keys", "monitor", "figures"),
    [
        (RigidBodyKinematics, ("initial_pose", "project_initial_pose", "unit_tolerance"), "pose_error", ("pose",)),
        (RigidBodyDynamics, POSE_START_KEYS + ("initial_twist",), None, ("pose",)),
    ],
)
def test_the_shipped_bodies_declare_what_the_runs_encoded(cls, keys, monitor, figures):
    assert cls.scenario_keys == keys and cls.lyapunov_monitor == monitor and cls.figures == figures
    assert cls.pose_start


def test_the_shipped_arms_declare_their_start_series_and_figures():
    from dqhybrid.robots import ManipulatorKinematics
    from dqhybrid.robots.plant import JOINT_START_KEYS
    from dqhybrid.robots.torque import ManipulatorDynamics

    for cls in (ManipulatorKinematics, ManipulatorDynamics):
        assert cls.scenario_keys == JOINT_START_KEYS and not cls.pose_start
        assert cls.figures == ("pose", "snapshots") and cls.lyapunov_monitor == "pose_error"
        assert {"theta", "x_m", "x_d"} <= set(cls.series)
    assert {"tau", "tau_commanded"} <= set(ManipulatorDynamics.series)
    assert RigidBodyDynamics.null_metrics == ("lyapunov_flow_increases",) and "wrench" in RigidBodyDynamics.series
    arm = ManipulatorKinematics("franka_panda")
    assert arm.start_varies({"initial_joints": "random"}) and not arm.start_varies({"initial_joints": (0.0,) * 7})


def test_a_replaced_initial_pose_moves_the_start():
    # experiments replace a parsed scenario's initial_pose (dataclasses.replace): the start follows it
    from dataclasses import replace

    from dqhybrid.experiments.run import initial_state

    scn = loads_scenario(_scenario(), "l.toml")
    pose = (0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    moved = replace(scn, plant=replace(scn.plant, initial_pose=pose))
    plant = moved.plant.build("body_twist")
    x0, _ = initial_state(moved, plant, 0)
    np.testing.assert_array_equal(x0, list(pose) + [0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
