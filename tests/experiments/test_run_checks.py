"""Silent nonsense made loud: scenario keys that would be ignored, far projections, aliased runs,
joints outside their limits, and the shipped experiment-5 files at the period the experiment uses."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from dqhybrid.experiments.run import (
    MAX_TURN_PER_SAMPLE,
    AliasedRunWarning,
    JointLimitWarning,
    run_scenario,
)
from dqhybrid.experiments.scenario import (
    MAX_PROJECTION_DISTANCE,
    ScenarioError,
    builtin_scenario_path,
    load_scenario,
    loads_scenario,
)


def _text(name: str) -> str:
    return builtin_scenario_path(name).read_text()


def test_offset_angle_with_an_explicit_desired_pose_is_refused():
    text = (
        _text("exp5_hybrid")
        .replace('desired_pose = "negated_initial"', "desired_pose = [1, 0, 0, 0, 0, 0, 0, 0]")
        .replace("desired_offset_angle = 0.0", "desired_offset_angle = 0.3")
    )
    with pytest.raises(
        ScenarioError,
        match=r"plant\.desired_offset_angle = 0\.3: .*only desired_pose = "
        r"\"negated_initial\"",
    ):
        loads_scenario(text, "x.toml")
    # with "negated_initial" it is what it turns
    ok = loads_scenario(_text("exp5_hybrid").replace("desired_offset_angle = 0.0", "desired_offset_angle = 0.3"))
    assert ok.plant.desired_offset_angle == 0.3


def test_projection_far_from_unit_is_refused():
    far = "initial_pose = [2.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]"
    text = _text("exp1_hybrid")
    import re

    text = re.sub(r"initial_pose = \[[^\]]*\]", far, text, count=1)
    with pytest.raises(
        ScenarioError,
        match=rf"project_initial_pose projects only within "
        rf"{MAX_PROJECTION_DISTANCE:g} .* this is 1\.29 away",
    ):
        loads_scenario(text, "far.toml")
    # every shipped scenario's printed pose is within the limit
    from dqhybrid.experiments.scenario import builtin_scenarios

    for name in builtin_scenarios():
        assert load_scenario(builtin_scenario_path(name)).plant.projection_distance <= MAX_PROJECTION_DISTANCE


def test_exp5_files_ship_the_period_reproduce_runs():
    from dqhybrid.experiments.paper import paper_settings

    for law in ("hybrid", "discontinuous", "continuous", "pseudoinverse"):
        assert load_scenario(builtin_scenario_path(f"exp5_{law}")).sampling.period == paper_settings().exp5_period


def test_an_aliased_run_warns_and_a_fine_one_does_not():
    scn = load_scenario(builtin_scenario_path("exp5_pseudoinverse"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", AliasedRunWarning)
        fine = run_scenario(scn)
    assert fine.metrics["max_step_rotation"] < MAX_TURN_PER_SAMPLE
    coarse = loads_scenario(_text("exp5_pseudoinverse").replace("period = 0.001 ", "period = 0.01 "))
    assert coarse.sampling.period == 0.01
    with pytest.warns(AliasedRunWarning, match=r"turns by up to 3\.\d+ rad in one sample of 0\.01 s"):
        r = run_scenario(coarse)
    assert r.metrics["max_step_rotation"] > MAX_TURN_PER_SAMPLE


def _panda_far(clamp: bool) -> str:
    import re

    text = _text("panda_hybrid")
    # the goal of an earlier version of this scenario: reached only through joint 4's upper limit
    text = re.sub(
        r"desired_pose = \[[^\]]*\]",
        "desired_pose = [-0.43693255, -0.00628306, -0.20197393, "
        "-0.87650271, 0.15272444, 0.03528818, 0.11628694, -0.10318157]",
        text,
    )
    return text.replace('robot = "franka_panda"', f'robot = "franka_panda"\nclamp_joints = {str(clamp).lower()}')


def test_joint_limit_violations_are_counted_warned_and_clamped():
    from dqhybrid.robots import ROBOTS

    arm = ROBOTS["franka_panda"]()
    with pytest.warns(JointLimitWarning, match=r"outside the robot's limits at \d+ of 801 samples"):
        free = run_scenario(loads_scenario(_panda_far(False)))
    th = free.arrays["theta"]
    outside = np.any((th < arm.lower_joint_limits) | (th > arm.upper_joint_limits), axis=-1)
    assert free.metrics["joint_limit_violations"] == int(outside.sum()) > 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", JointLimitWarning)
        held = run_scenario(loads_scenario(_panda_far(True)))
    th = held.arrays["theta"]
    assert held.metrics["joint_limit_violations"] == 0
    assert np.all(th >= arm.lower_joint_limits) and np.all(th <= arm.upper_joint_limits)
    assert np.any(np.isclose(th, arm.upper_joint_limits) | np.isclose(th, arm.lower_joint_limits))  # it pressed one


def test_cli_prints_run_warnings_as_one_line(tmp_path):
    (tmp_path / "coarse.toml").write_text(_text("exp5_pseudoinverse").replace("period = 0.001 ", "period = 0.01 "))
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "coarse.toml", "--out", "o", "--no-figures", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ": note: " not in ln]
    assert len(lines) == 1 and lines[0].startswith("dqhybrid run: warning: exp5_pseudoinverse: the plant turns"), (
        proc.stderr
    )


def test_negative_trial_ids_are_refused_in_the_api_style():
    from dqhybrid.control import HybridHysteresis
    from dqhybrid.systems import RigidBodyKinematics, simulate

    with pytest.raises(ValueError, match=r"Expected trial_ids >= 0 \(they key the noise streams\), got -1"):
        simulate(
            RigidBodyKinematics(),
            HybridHysteresis(1.0, 1.0, 0.3),
            np.tile(np.eye(8)[0], (2, 1)),
            1.0,
            period=0.1,
            trial_ids=[-1, 2],
            seed=1,
        )
