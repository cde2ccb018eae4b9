"""`dqhybrid run`, `dqhybrid scenarios` and the atomic output directory."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import simulate_sampled, small_scenario

from dqhybrid.cli.main import main
from dqhybrid.experiments.output import OutputExistsError, atomic_output_dir
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import builtin_scenario_path, load_scenario, loads_scenario

SMALL = small_scenario(2.0)


@pytest.fixture
def small(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p


def test_run_matches_the_sampled_loop(small):
    s = load_scenario(small)
    r = run_scenario(s)
    ref = simulate_sampled(
        s.controller.build(), np.array(s.plant.initial_pose), 2.0, 0.05, measurement=s.noise.build(), seed=3
    )
    np.testing.assert_array_equal(r.arrays["x_e"], ref.x)
    np.testing.assert_array_equal(r.arrays["h"], ref.memory)
    np.testing.assert_array_equal(r.arrays["eta_measured"], ref.y[:, 0])
    assert r.metrics["n_switches"] == ref.n_switches


def test_cli_run_writes_all_files(small, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out)]) == 0
    d = np.load(out / "trajectory.npz")
    for k in ("t", "j", "x", "error", "memory", "u", "y", "switches", "x_e", "h", "eta_measured", "twist"):
        assert k in d.files
    n = d["t"].shape[0]
    assert d["x_e"].shape == (n, 8) and d["twist"].shape == (n - 1, 6) and d["h"].shape == (n,)
    assert d["eta_measured"].shape == (n - 1,) and d["y"].shape == (n - 1, 8)
    assert "measured" not in d.files and "state" not in d.files  # stored once, as y and x
    # the saved arrays fit the public functions that read them
    from dqhybrid.analysis import metrics

    again = metrics(d["t"], d["x_e"], d["h"], d["twist"])
    assert again["n_switches"] == json.loads((out / "metrics.json").read_text())["n_switches"]
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_switches"] == int(d["switches"][-1])
    np.testing.assert_array_equal(d["j"], np.arange(n))  # j: the sample count, as in Solution
    man = json.loads((out / "manifest.json").read_text())
    assert man["config"]["controller"]["delta"] == 0.3 and man["seed"] == 3
    assert man["config"]["plant"]["projection_distance"] > 0
    assert {"numpy", "python", "dqhybrid"} <= set(man["versions"]) and "platform" in man
    assert (out / "figures" / "pose.png").stat().st_size > 0
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
    # refuses to overwrite without --force, replaces with it
    assert main(["run", str(small), "--out", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert main(["run", str(small), "--out", str(out), "--force", "--no-figures", "--seed", "4"]) == 0
    assert json.loads((out / "manifest.json").read_text())["seed"] == 4
    assert not (out / "figures").exists()


def test_run_shipped_scenario_by_name(tmp_path):
    assert main(["run", "exp4_delta_095", "--out", str(tmp_path / "o"), "--no-figures", "--quiet"]) == 0
    x = np.load(tmp_path / "o" / "trajectory.npz")["x_e"]
    assert x[-1, 0] > 0.99  # unwinds to +1 from eta0 = -0.9


def test_continuous_mode_runs():
    r = run_scenario(load_scenario(builtin_scenario_path("exp4_delta_095_continuous")))
    assert r.arrays["x_e"][-1, 0] > 0.99 and r.metrics["n_switches"] == 0


def test_manipulator_scenario_runs():
    s = load_scenario(builtin_scenario_path("exp5_hybrid"))
    r = run_scenario(s)
    assert r.arrays["theta"].shape == (r.arrays["t"].shape[0], 6)
    assert r.metrics["max_joint_excursion"] < 0.05


def test_scenarios_command(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "exp1_hybrid" in out and "exp6_discontinuous" in out
    assert main(["scenarios", "--show", "exp1_hybrid"]) == 0
    assert 'kind = "hybrid"' in capsys.readouterr().out
    assert main(["scenarios", "--show", "nope"]) == 2
    assert "no shipped scenario named 'nope'" in capsys.readouterr().err


def test_atomic_output_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "res"
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_output_dir(out) as tmp:
            (tmp / "half.txt").write_text("x")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    out.mkdir()
    with pytest.raises(OutputExistsError, match="exists; pass --force"):
        with atomic_output_dir(out):
            pass


BAD_CASES = [
    ("delta = 0.3", "delta = = 0.3", r"bad\.toml:\d+: "),
    ("delta = 0.3", "delta = 0.3\nfoo = 1", r"controller\.foo = 1: .*unknown key"),
    ("k1 = 2.0", "k1 = 'big'", r"controller\.k1 = 'big': expected a number"),
    ("delta = 0.3", "delta = 1.0", r"controller\.delta = 1\.0: expected a number in \(0, 1\)"),
    ("k1 = 2.0", "k1 = 0.0", r"controller\.k1 = 0\.0: expected a gain > 0"),
    ("period = 0.05", "period = -0.05", r"sampling\.period = -0\.05: expected a number > 0"),
    ("std = 0.1", "std = -1.0", r"noise\.std = -1\.0: expected a number >= 0"),
    ("horizon = 2.0", "horizon = 0.0", r"scenario\.horizon = 0\.0: expected a number > 0"),
    ("horizon = 2.0", "horizon = nan", r"scenario\.horizon = nan: expected a finite number"),
    ("project_initial_pose = true", "project_initial_pose = false", r"plant\.initial_pose = .*unit dual quaternion"),
]


@pytest.mark.parametrize("old, new, pattern", BAD_CASES)
def test_cli_bad_scenarios_exit_2_one_line(tmp_path, old, new, pattern):
    p = tmp_path / "bad.toml"
    p.write_text(SMALL.replace(old, new))
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", str(p), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    import re

    assert re.search(r"^dqhybrid run: error: .*" + pattern, lines[0]), lines[0]
    assert not (tmp_path / "o").exists()


MANIPULATOR = """
[scenario]
name = "arm"
horizon = 0.2
seed = 5

[plant]
kind = "manipulator"
robot = "comau_smart_six"
joint_limits = "none"   # theta3 = 0.3: beyond the datasheet's axis 3 stroke
initial_joints = [0.1, -0.4, 0.3, 0.2, 0.5, -0.1]
desired_pose = [0.0, 0.707, 0.707, 0.0, 0.28, -0.38, 0.38, 0.28]
project_initial_pose = true
{damping}

[controller]
kind = "hybrid"
k = 2.0
delta = 0.3

[sampling]
period = 0.02

[noise]
kind = "none"
"""


@pytest.mark.parametrize("line, damping", [("", 1e-3), ("damping = 0.0", 0.0), ("damping = 0.05", 0.05)])
def test_manipulator_damping_is_the_one_recorded(line, damping):
    # damping = 0.0 is the undamped pseudoinverse (it used to run with 1e-3 while 0.0 was recorded)
    from dqhybrid.robots import ManipulatorKinematics
    from dqhybrid.systems import ConstantPose, simulate

    s = loads_scenario(MANIPULATOR.format(damping=line), "arm.toml")
    assert s.to_dict()["plant"]["damping"] == damping

    def direct(lam):
        return simulate(
            ManipulatorKinematics("comau_smart_six", lam, joint_limits="none"),
            s.controller.build(),
            np.array(s.plant.initial_joints),
            0.2,
            period=0.02,
            reference=ConstantPose(s.plant.desired_pose),
            backend="numpy",
        ).x

    r = run_scenario(s)
    ref = direct(damping)
    np.testing.assert_array_equal(r.arrays["theta"], ref)
    assert np.max(np.abs(direct(0.2) - ref)) > 0  # the damping does change the run


def test_the_franka_panda_runs_from_its_shipped_scenario(tmp_path, capsys):
    # any registered robot, with its own joint count, from a scenario file; the figure draws that robot
    s = load_scenario(builtin_scenario_path("panda_hybrid"))
    assert s.plant.robot == "franka_panda" and len(s.plant.initial_joints) == 7
    r = run_scenario(s)
    assert r.arrays["theta"].shape[1] == 7 and r.metrics["converged"]
    assert r.metrics["joint_limit_violations"] == 0  # the shipped goal is reached within the limits
    assert main(["run", "panda_hybrid", "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert (tmp_path / "o" / "figures" / "snapshots.png").is_file()
    err = capsys.readouterr().err
    assert "Traceback" not in err and all(line.startswith("dqhybrid run: note: ") for line in err.splitlines())


@pytest.mark.parametrize("robot, n", [("kuka_lwr4", 7), ("comau_smart_six", 6)])
def test_initial_joints_must_match_the_robots_joint_count(robot, n):
    from dqhybrid.experiments.scenario import ScenarioError

    text = MANIPULATOR.format(damping="").replace('robot = "comau_smart_six"', f'robot = "{robot}"')
    if n == 7:
        with pytest.raises(ScenarioError, match=r"plant\.initial_joints = \[.*\]: expected a list of 7 numbers"):
            loads_scenario(text, "arm.toml")
    else:
        assert len(loads_scenario(text, "arm.toml").plant.initial_joints) == 6
    with pytest.raises(ScenarioError, match=r"plant\.robot = 'ur5': expected one of \['comau_smart_six'"):
        loads_scenario(text.replace(f'robot = "{robot}"', 'robot = "ur5"'), "arm.toml")
