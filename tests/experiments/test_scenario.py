"""Scenario files: every shipped file loads; every kind of bad input is a one-line ScenarioError."""

import math

import numpy as np
import pytest

from dqhybrid.algebra import is_unit
from dqhybrid.experiments.scenario import (
    ScenarioError,
    builtin_scenario_path,
    builtin_scenarios,
    load_scenario,
    loads_scenario,
    project_initial_pose,
)

GOOD = """
[scenario]
name = "chattering"
horizon = 60.0
seed = 1

[plant]
kind = "rigid_body"
initial_pose = [0.001, 0.72, 0.06, 0.69, -55.15, -2.52, 36.71, -0.59]
project_initial_pose = true

[controller]
kind = "hybrid"
k1 = 0.08
k2 = 0.08
delta = 0.3
h0 = 1

[sampling]
mode = "sampled"
period = 0.01

[noise]
kind = "eta_gaussian"
std = 0.4
"""


def _with(old, new):
    assert old in GOOD
    return GOOD.replace(old, new)


def test_issue_example_loads_and_projects():
    s = loads_scenario(GOOD, "x.toml")
    assert s.name == "chattering" and s.horizon == 60.0 and s.seed == 1
    assert s.controller.h0 == 1
    assert is_unit(np.array(s.plant.initial_pose))
    # |r|^2 = 0.998, r.d = -0.074 as printed: a visible, reported projection
    assert 0.05 < s.plant.projection_distance < 0.2
    c = s.controller.build()
    assert (c.k1, c.k2, c.delta) == (0.08, 0.08, 0.3)
    assert s.noise.build().std == 0.4


def test_project_initial_pose_distance():
    q, d = project_initial_pose([2.0, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(q, [1, 0, 0, 0, 0, 0, 0, 0])
    assert d == pytest.approx(1.0)


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_every_shipped_scenario_is_valid(name):
    s = load_scenario(builtin_scenario_path(name))
    assert s.name == name
    s.controller.build()
    s.noise.build()


def test_shipped_scenarios_cover_all_experiments():
    names = set(builtin_scenarios())
    for prefix in ("exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "trap"):
        assert any(n.startswith(prefix) for n in names), prefix


def test_malformed_toml_reports_file_and_line():
    text = GOOD.replace("delta = 0.3", "delta = = 0.3")
    line = text.splitlines().index("delta = = 0.3") + 1
    with pytest.raises(ScenarioError, match=rf"^bad\.toml:{line}: "):
        loads_scenario(text, "bad.toml")


BAD = [
    (_with("h0 = 1", "h0 = 1\nk3 = 2.0"), r"controller\.k3 = 2\.0: expected one of the keys .*unknown key"),
    (_with("seed = 1", "seed = 1\ncolour = 'red'"), r"scenario\.colour = 'red': .*unknown key"),
    (_with("delta = 0.3", 'delta = "wide"'), r"controller\.delta = 'wide': expected a number"),
    (_with("delta = 0.3", "delta = 1.5"), r"controller\.delta = 1\.5: expected a number in \(0, 1\)"),
    (_with("delta = 0.3", "delta = 0.0"), r"controller\.delta = 0\.0: expected a number in \(0, 1\)"),
    (_with("k1 = 0.08", "k1 = -1.0"), r"controller\.k1 = -1\.0: expected a gain > 0"),
    (_with("k2 = 0.08", "k2 = 0"), r"controller\.k2 = 0: expected a gain > 0"),
    (_with("period = 0.01", "period = 0.0"), r"sampling\.period = 0\.0: expected a number > 0"),
    (_with("std = 0.4", "std = -0.1"), r"noise\.std = -0\.1: expected a number >= 0"),
    (_with("horizon = 60.0", "horizon = -5.0"), r"scenario\.horizon = -5\.0: expected a number > 0"),
    (_with("horizon = 60.0", "horizon = inf"), r"scenario\.horizon = inf: expected a finite number"),
    (_with("std = 0.4", "std = nan"), r"noise\.std = nan: expected a finite number"),
    (_with("h0 = 1", "h0 = 0"), r"controller\.h0 = 0: expected -1 or 1"),
    (_with('kind = "hybrid"', 'kind = "magic"'), r"controller\.kind = 'magic': expected one of \["),
    (_with('kind = "eta_gaussian"', 'kind = "pink"'), r"noise\.kind = 'pink': expected one of"),
    (
        _with("project_initial_pose = true", "project_initial_pose = false"),
        r"plant\.initial_pose = \[.*\]: expected a unit dual quaternion within 1e-06 .*project_initial_pose",
    ),
    (
        _with("project_initial_pose = true", 'project_initial_pose = "yes"'),
        r"plant\.project_initial_pose = 'yes': expected true or false",
    ),
    (
        _with("initial_pose = [0.001,", "initial_pose = [0.001, 2.0,")
        .replace("-0.59]", "-0.59, 1.0]")
        .replace("2.0, 0.72", "0.72"),
        r"plant\.initial_pose = \[.*\]: expected a list of 8 numbers",
    ),
    (_with('mode = "sampled"', 'mode = "continuous"'), r"noise\.kind = 'eta_gaussian': expected a deterministic"),
    (
        _with('kind = "hybrid"', 'kind = "pseudoinverse"').replace(
            "k1 = 0.08\nk2 = 0.08\ndelta = 0.3\nh0 = 1", "k = 1.0"
        ),
        r"controller\.kind = 'pseudoinverse': expected a controller whose output the plant 'rigid_body' takes \(one of \['hybrid'",
    ),
]


@pytest.mark.parametrize("text, pattern", BAD)
def test_bad_values_name_file_key_value_and_allowed(text, pattern):
    with pytest.raises(ScenarioError, match=r"^bad\.toml: " + pattern) as info:
        loads_scenario(text, "bad.toml")
    assert "\n" not in str(info.value)


def test_missing_section_and_key():
    with pytest.raises(ScenarioError, match=r"\[controller\]: missing section"):
        loads_scenario(GOOD.split("[controller]")[0], "f.toml")
    with pytest.raises(ScenarioError, match=r"controller\.delta = None: expected a number in \(0, 1\) \(missing\)"):
        loads_scenario(GOOD.replace("delta = 0.3\n", ""), "f.toml")


def test_unreadable_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(tmp_path / "nope.toml")


def test_unit_pose_without_projection_is_accepted():
    text = GOOD.replace(
        "[0.001, 0.72, 0.06, 0.69, -55.15, -2.52, 36.71, -0.59]",
        f"[{math.cos(0.1)}, {math.sin(0.1)}, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
    )
    s = loads_scenario(text.replace("project_initial_pose = true", "project_initial_pose = false"))
    assert s.plant.projection_distance == 0.0
