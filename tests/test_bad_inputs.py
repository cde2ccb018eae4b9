"""A broad table of a careless user's inputs, against the CLI and the API.

Every CLI case must end with exit status 2 and exactly one line on stderr,
``dqhybrid COMMAND: error: ...``, that names what was wrong (no traceback,
nothing written); every API case must raise ``TypeError`` or ``ValueError``
with a one-line message that names the argument. A few CLI cases also run in
a subprocess, as a user would run them. Cases whose documented result is not
an error (an early end, an aliased run) are in ``tests/systems/test_nonfinite.py``
and ``tests/experiments/test_run_checks.py``.
"""

from __future__ import annotations

import copy
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dqhybrid.cli.main import main
from dqhybrid.experiments.scenario import builtin_scenario_path

# ----------------------------------------------------------------------------- a small TOML writer
# (the scenario files are tables of scalars, lists and lists of lists: enough to write them back)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (int, str)):
        return repr(v) if isinstance(v, int) else '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f'"{k}" = {_value(x)}' for k, x in v.items()) + " }"
    raise TypeError(type(v))


def dumps(doc: dict[str, Any]) -> str:
    lines = [
        f"{k} = {_value(v)}"
        for k, v in doc.items()
        if not isinstance(v, (dict, list)) or (isinstance(v, list) and not all(isinstance(x, dict) for x in v))
    ]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for t in v:
                lines.append(f"\n[[{k}]]")
                lines += [f"{kk} = {_value(vv)}" for kk, vv in t.items()]
    return "\n".join(lines) + "\n"


def _doc(name: str) -> dict[str, Any]:
    return tomllib.loads(builtin_scenario_path(name).read_text())


DROP = object()


def mutate(name: str, **changes: Any) -> str:
    """The shipped scenario ``name`` with ``section__key=value`` changes (``DROP`` removes a key)."""
    doc = copy.deepcopy(_doc(name))
    for path, value in changes.items():
        section, _, key = path.partition("__")
        if not key:
            if value is DROP:
                doc.pop(section, None)
            else:
                doc[section] = value
            continue
        table = doc.setdefault(section, {})
        if value is DROP:
            table.pop(key, None)
        else:
            table[key] = value
    return dumps(doc)


def test_the_writer_round_trips_every_shipped_scenario():
    from dqhybrid.experiments.scenario import builtin_scenarios, loads_scenario

    for name in builtin_scenarios():
        assert loads_scenario(mutate(name)) == loads_scenario(builtin_scenario_path(name).read_text()), name


# ----------------------------------------------------------------------------- scenario files (dqhybrid run)
E1, E5, SC, TR = "exp1_hybrid", "exp5_hybrid", "spacecraft_hybrid", "track_comau_hybrid"
TQ = "torque_panda_hybrid"
SCENARIO_CASES: list[tuple[str, str, str]] = [  # (id, file text, pattern the one line must match)
    ("malformed", "[scenario\nname = 1", r"bad\.toml:\d+: "),
    ("empty", "", r"scenario"),
    ("unknown-section", mutate(E1, extra={"a": 1}), r"extra"),
    ("unknown-key", mutate(E1, scenario__colour="red"), r"scenario\.colour"),
    ("no-name", mutate(E1, scenario__name=DROP), r"scenario\.name"),
    ("bad-name", mutate(E1, scenario__name="a b/c"), r"scenario\.name"),
    ("name-int", mutate(E1, scenario__name=3), r"scenario\.name"),
    ("no-horizon", mutate(E1, scenario__horizon=DROP), r"scenario\.horizon"),
    ("horizon-0", mutate(E1, scenario__horizon=0.0), r"scenario\.horizon = 0\.0"),
    ("horizon-neg", mutate(E1, scenario__horizon=-5.0), r"scenario\.horizon = -5\.0"),
    ("horizon-nan", mutate(E1, scenario__horizon=math.nan), r"scenario\.horizon = nan"),
    ("horizon-inf", mutate(E1, scenario__horizon=math.inf), r"scenario\.horizon = inf"),
    ("horizon-str", mutate(E1, scenario__horizon="60"), r"scenario\.horizon = '60'"),
    ("horizon-bool", mutate(E1, scenario__horizon=True), r"scenario\.horizon = True"),
    ("horizon-list", mutate(E1, scenario__horizon=[60.0]), r"scenario\.horizon"),
    ("horizon-1e12", mutate(E1, scenario__horizon=1e12), r"at most 1e\+09 periods"),
    ("seed-neg", mutate(E1, scenario__seed=-1), r"scenario\.seed = -1"),
    ("seed-float", mutate(E1, scenario__seed=1.5), r"scenario\.seed = 1\.5"),
    ("seed-str", mutate(E1, scenario__seed="1"), r"scenario\.seed"),
    ("seed-bool", mutate(E1, scenario__seed=True), r"scenario\.seed"),
    ("description-int", mutate(E1, scenario__description=3), r"scenario\.description"),
    ("no-plant", mutate(E1, plant=DROP), r"plant"),
    ("plant-kind-missing", mutate(E1, plant__kind=DROP), r"plant\.kind"),
    ("plant-kind-unknown", mutate(E1, plant__kind="spaceship"), r"plant\.kind = 'spaceship'"),
    ("plant-kind-int", mutate(E1, plant__kind=3), r"plant\.kind"),
    ("plant-unknown-key", mutate(E1, plant__mass=3.0), r"plant\.mass"),
    ("pose-missing", mutate(E1, plant__initial_pose=DROP), r"plant\.initial_pose"),
    ("pose-7", mutate(E1, plant__initial_pose=[1.0] + [0.0] * 6), r"plant\.initial_pose"),
    ("pose-9", mutate(E1, plant__initial_pose=[1.0] + [0.0] * 8), r"plant\.initial_pose"),
    ("pose-str", mutate(E1, plant__initial_pose="identity"), r"plant\.initial_pose"),
    ("pose-strs", mutate(E1, plant__initial_pose=["1"] * 8), r"plant\.initial_pose"),
    ("pose-nan", mutate(E1, plant__initial_pose=[math.nan] + [0.0] * 7), r"plant\.initial_pose"),
    ("pose-zero", mutate(E1, plant__initial_pose=[0.0] * 8), r"nonzero primary part"),
    ("pose-far", mutate(E1, plant__initial_pose=[2.0, 1.0, 0.5, 0, 0, 0, 0, 0.0]), r"projects only within"),
    ("pose-not-unit", mutate(E1, plant__project_initial_pose=False), r"unit dual quaternion within"),
    ("project-str", mutate(E1, plant__project_initial_pose="yes"), r"plant\.project_initial_pose = 'yes'"),
    ("project-int", mutate(E1, plant__project_initial_pose=1), r"plant\.project_initial_pose = 1"),
    ("unit-tol-0", mutate(E1, plant__unit_tolerance=0.0), r"plant\.unit_tolerance"),
    ("unit-tol-neg", mutate(E1, plant__unit_tolerance=-1.0), r"plant\.unit_tolerance"),
    ("no-controller", mutate(E1, controller=DROP), r"controller"),
    ("controller-kind-missing", mutate(E1, controller__kind=DROP), r"controller\.kind"),
    ("controller-kind-unknown", mutate(E1, controller__kind="pid"), r"controller\.kind = 'pid'"),
    ("controller-unknown-key", mutate(E1, controller__gain=1.0), r"controller\.gain"),
    ("k1-0", mutate(E1, controller__k1=0.0), r"controller\.k1 = 0\.0"),
    ("k1-neg", mutate(E1, controller__k1=-2.0), r"controller\.k1 = -2\.0"),
    ("k1-str", mutate(E1, controller__k1="2"), r"controller\.k1 = '2'"),
    ("k1-bool", mutate(E1, controller__k1=True), r"controller\.k1 = True"),
    ("k1-huge", mutate(E1, controller__k1=1e300), r"magnitude at most 1e\+12"),
    ("k1-nan", mutate(E1, controller__k1=math.nan), r"controller\.k1 = nan"),
    ("k1-inf", mutate(E1, controller__k1=math.inf), r"controller\.k1 = inf"),
    ("k1-list", mutate(E1, controller__k1=[1.0]), r"controller\.k1"),
    ("k2-missing", mutate(E1, controller__k2=DROP), r"controller\.k2"),
    ("delta-0", mutate(E1, controller__delta=0.0), r"controller\.delta = 0\.0"),
    ("delta-1", mutate(E1, controller__delta=1.0), r"controller\.delta = 1\.0"),
    ("delta-big", mutate(E1, controller__delta=1.5), r"controller\.delta = 1\.5"),
    ("delta-neg", mutate(E1, controller__delta=-0.1), r"controller\.delta = -0\.1"),
    ("h0-0", mutate(E1, controller__h0=0), r"controller\.h0"),
    ("h0-2", mutate(E1, controller__h0=2), r"controller\.h0"),
    ("h0-str", mutate(E1, controller__h0="1"), r"controller\.h0"),
    ("k-and-k1", mutate(E1, controller__k=1.0), r"controller\.k"),
    ("sampling-unknown-key", mutate(E1, sampling__rate=100.0), r"sampling\.rate"),
    ("mode-bad", mutate(E1, sampling__mode="discrete"), r"sampling\.mode = 'discrete'"),
    ("period-0", mutate(E1, sampling__period=0.0), r"sampling\.period = 0\.0"),
    ("period-neg", mutate(E1, sampling__period=-0.01), r"sampling\.period = -0\.01"),
    ("period-str", mutate(E1, sampling__period="0.01"), r"sampling\.period = '0\.01'"),
    ("period-tiny", mutate(E1, sampling__period=1e-300), r"at most 1e\+09 periods"),
    ("period-not-dividing", mutate(E1, sampling__period=7.0), r"divides scenario\.horizon"),
    ("period-above-horizon", mutate(E1, sampling__period=100.0), r"sampling\.period = 100\.0"),
    ("backend-bad", mutate(E1, sampling__backend="gpu"), r"sampling\.backend = 'gpu'"),
    ("continuous-random-noise", mutate(E1, sampling__mode="continuous"), r"deterministic model"),
    ("noise-kind-unknown", mutate(E1, noise__kind="pink"), r"noise\.kind = 'pink'"),
    ("noise-unknown-key", mutate(E1, noise__mean=0.0), r"noise\.mean"),
    ("std-neg", mutate(E1, noise__std=-0.1), r"noise\.std = -0\.1"),
    ("std-huge", mutate(E1, noise__std=1e200), r"magnitude at most 1e\+12"),
    ("std-str", mutate(E1, noise__std="0.1"), r"noise\.std = '0\.1'"),
    ("noise-not-a-table", mutate(E1, noise="eta_gaussian"), r"noise"),
    ("reference-kind-unknown", mutate(E1, reference={"kind": "circle"}), r"reference\.kind = 'circle'"),
    ("reference-pose-short", mutate(E1, reference={"kind": "constant", "pose": [1.0, 0.0]}), r"reference\.pose"),
    ("robot-unknown", mutate(E5, plant__robot="r2d2"), r"plant\.robot = 'r2d2'"),
    ("joints-short", mutate(E5, plant__initial_joints=[0.0] * 5), r"plant\.initial_joints"),
    ("joints-long", mutate(E5, plant__initial_joints=[0.0] * 7), r"plant\.initial_joints"),
    ("joints-word", mutate(E5, plant__initial_joints="rand"), r"plant\.initial_joints = 'rand'"),
    ("joints-nan", mutate(E5, plant__initial_joints=[math.nan] * 6), r"plant\.initial_joints"),
    ("desired-missing", mutate(E5, plant__desired_pose=DROP), r"plant\.desired_pose"),
    ("desired-zero", mutate(E5, plant__desired_pose=[0.0] * 8), r"nonzero primary part"),
    ("desired-short", mutate(E5, plant__desired_pose=[1.0, 0.0]), r"plant\.desired_pose"),
    ("desired-word", mutate(E5, plant__desired_pose="negated"), r"plant\.desired_pose"),
    (
        "offset-with-explicit",
        mutate(E5, plant__desired_pose=[1.0] + [0.0] * 7, plant__desired_offset_angle=0.3),
        r"only desired_pose = \"negated_initial\"",
    ),
    ("offset-neg", mutate(E5, plant__desired_offset_angle=-0.3), r"plant\.desired_offset_angle = -0\.3"),
    (
        "offset-degrees",
        mutate(E5, plant__desired_offset_angle=30.0),
        r"plant\.desired_offset_angle = 30\.0: expected an angle in \[0, 2 pi\] in radians \(not degrees\)",
    ),
    ("offset-above-2pi", mutate(E5, plant__desired_offset_angle=6.5), r"plant\.desired_offset_angle = 6\.5"),
    ("damping-neg", mutate(E5, plant__damping=-1e-3), r"plant\.damping = -0\.001"),
    ("clamp-str", mutate(E5, plant__clamp_joints="yes"), r"plant\.clamp_joints = 'yes'"),
    ("joint-limits-word", mutate(E5, plant__joint_limits="off"), r"plant\.joint_limits = 'off'"),
    (
        "joints-degrees",  # the tracking start written in degrees: the datasheet's limits refuse it
        mutate(TR, plant__joint_limits=DROP, plant__initial_joints=[8.6, -20.1, -14.3, 25.8, 25.8, -8.6]),
        r"plant\.initial_joints = \[8\.6, .*theta1 = 8\.6 outside \[-2\.96706, 2\.96706\]; "
        r"joints are in radians, not degrees",
    ),
    (
        "joints-kuka-degrees",
        mutate(TR, plant__joint_limits=DROP, plant__robot="kuka_lwr4", plant__initial_joints=[0.0, 30.0] + [0.0] * 5),
        r"KUKA LWR 4's joint limits \(rad\), got theta2 = 30 outside \[-2\.0944, 2\.0944\]",
    ),
    (
        "joints-ik-outside-limits",  # experiment 6's inverse kinematics, with the datasheet's limits
        mutate("exp6_hybrid", plant__joint_limits=DROP),
        r"exp6_hybrid: inverse kinematics of plant\.initial_pose: .*theta4 = -9\.42.* outside",
    ),
    (
        "desired-and-reference",
        mutate(E5, reference={"kind": "constant", "pose": [1.0] + [0.0] * 7}),
        r"either plant\.desired_pose or a \[reference\]",
    ),
    ("pseudoinverse-on-body", mutate(E1, controller={"kind": "pseudoinverse", "k": 1.0}), r"controller"),
    ("mass-0", mutate(SC, plant__mass=0.0), r"plant\.mass = 0\.0"),
    ("mass-neg", mutate(SC, plant__mass=-100.0), r"plant\.mass = -100\.0"),
    ("inertia-2x2", mutate(SC, plant__inertia=[[1.0, 0.0], [0.0, 1.0]]), r"plant\.inertia"),
    ("inertia-not-spd", mutate(SC, plant__inertia=[[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]]), r"plant\.inertia"),
    ("inertia-triangle", mutate(SC, plant__inertia=[[1.0, 0, 0], [0, 1.0, 0], [0, 0, 5.0]]), r"plant\.inertia"),
    ("inertia-asym", mutate(SC, plant__inertia=[[2.0, 0.5, 0], [0, 2.0, 0], [0, 0, 2.0]]), r"plant\.inertia"),
    ("twist-5", mutate(SC, plant__initial_twist=[0.1] * 5), r"plant\.initial_twist"),
    ("twist-nan", mutate(SC, plant__initial_twist=[math.nan] * 6), r"plant\.initial_twist"),
    ("substeps-0", mutate(SC, plant__substeps=0), r"plant\.substeps = 0"),
    ("wrench-law-gain-0", mutate(SC, controller__k_omega=0.0), r"controller\.k_omega = 0\.0"),
    ("twist-law-on-dynamics", mutate(SC, controller={"kind": "hybrid", "k": 1.0, "delta": 0.3}), r"controller"),
    ("waypoints-unsorted", mutate(TR, reference__times=[0.0, 6.0, 3.0, 9.0]), r"reference\.times"),
    ("waypoints-short", mutate(TR, reference__times=[0.0, 3.0, 6.0, 8.0]), r"reference\.times"),
    ("waypoints-count", mutate(TR, reference__times=[0.0, 9.0]), r"reference"),
    # the torque-level arm (MuJoCo, Pinocchio)
    ("tq-joints-length", mutate(TQ, plant__initial_joints=[0.0] * 6), r"plant\.initial_joints"),
    ("tq-joints-limits", mutate(TQ, plant__initial_joints=[0.0] * 7), r"plant\.initial_joints.*q4 = 0 outside"),
    ("tq-kv-neg", mutate(TQ, plant__k_v=-1.0), r"plant\.k_v = -1\.0"),
    ("tq-kv-huge", mutate(TQ, plant__k_v=1e5), r"plant\.k_v = 100000\.0"),
    ("tq-kv-period", mutate(TQ, plant__k_v=900.0, sampling__period=0.002), r"k_v \* period"),
    ("tq-robot", mutate(TQ, plant__robot="comau_smart_six"), r"plant\.robot"),
    ("tq-input", mutate(TQ, plant__input="joint_velocities"), r"plant\.input"),
    ("tq-posture", mutate(TQ, plant__k_posture=-2.0), r"plant\.k_posture"),
]


@pytest.mark.parametrize("case, text, pattern", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_cli_run_bad_scenario_is_one_line_exit_2(tmp_path, capsys, case, text, pattern):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    code = main(["run", str(f), "--out", str(tmp_path / "out"), "--no-figures", "--quiet"])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (case, err)
    assert len(lines) == 1 and lines[0].startswith("dqhybrid run: error: "), (case, err)
    assert re.search(pattern, lines[0]), (case, lines[0])
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- command lines
def _sweep(tmp: Path, **top: Any) -> str:
    text = (
        Path(__import__("dqhybrid.montecarlo", fromlist=["x"]).__file__).parent / "sweeps" / "hysteresis_map.toml"
    ).read_text()
    doc = tomllib.loads(text)
    doc.update(top)
    f = tmp / "s.toml"
    f.write_text(
        dumps({k: v for k, v in doc.items() if k != "grid"})
        + "\n[grid]\n"
        + "\n".join(f'"{k}" = {_value(v)}' for k, v in doc.get("grid", {}).items())
        + "\n"
    )
    return str(f)


def _plant_sweep(tmp: Path, old: str, new: str) -> str:
    """The shipped sweep of the torque-driven body with ``old`` replaced by ``new``."""
    src = Path(__import__("dqhybrid.montecarlo", fromlist=["x"]).__file__).parent / "sweeps"
    text = (src / "hybrid_wrench_delta_noise.toml").read_text()
    assert old in text
    f = tmp / "p.toml"
    f.write_text(text.replace(old, new))
    return str(f)


ARGV_CASES: list[tuple[str, Any, str]] = [  # (id, argv or a function of tmp_path giving it, pattern)
    ("run-missing-file", ["run", "nope.toml", "--out", "o"], r"no such scenario file or shipped scenario"),
    ("run-seed-neg", ["run", "exp1_hybrid", "--out", "o", "--seed", "-3"], r"--seed to be an integer >= 0 .*got -3"),
    ("run-out-is-file", lambda t: ["run", "exp1_hybrid", "--out", str(t / "file")], r"exists and is not a directory"),
    ("run-out-under-file", lambda t: ["run", "exp1_hybrid", "--out", str(t / "file" / "o")], r"is not a directory"),
    ("run-out-proc", ["run", "exp1_hybrid", "--out", "/proc/dqhybrid-out"], r"cannot write in '/proc'"),
    ("run-out-exists", lambda t: ["run", "exp1_hybrid", "--out", str(t / "dir")], r"pass --force"),
    (
        "run-force-foreign",
        lambda t: ["run", "exp1_hybrid", "--out", str(t / "dir"), "--force"],
        r"dqhybrid did not write it",
    ),
    (
        "run-summary-continuous",
        ["run", "exp4_delta_095_continuous", "--out", "o", "--summary-only"],
        r"--summary-only needs sampling\.mode = 'sampled'",
    ),
    (
        "run-summary-hosted-too-long",  # the torque-level arm's loop keeps a trajectory's samples while it runs
        lambda t: (
            (t / "long.toml").write_text(mutate(TQ, scenario__horizon=1e5)),
            ["run", str(t / "long.toml"), "--out", str(t / "o"), "--summary-only"],
        )[1],
        r"hosted backend keeps every sample .* above max_save_bytes",
    ),
    ("reproduce-only-unknown", ["reproduce", "--out", "o", "--only", "exp9"], r"--only 'exp9'"),
    ("reproduce-out-proc", ["reproduce", "--out", "/proc/x", "--quick"], r"cannot write in '/proc'"),
    (
        "reproduce-force-foreign",
        lambda t: ["reproduce", "--out", str(t / "dir"), "--force", "--quick"],
        r"dqhybrid did not write it",
    ),
    ("scenarios-show-unknown", ["scenarios", "--show", "nope"], r"no shipped scenario named 'nope'"),
    ("sweep-missing-file", ["sweep", "nope.toml", "--out", "o"], r"cannot read sweep file"),
    ("sweep-workers-0", ["sweep", "x.toml", "--out", "o", "--workers", "0"], r"--workers must be >= 1"),
    ("sweep-chunk-0", ["sweep", "x.toml", "--out", "o", "--chunk-trials", "0"], r"--chunk-trials must be >= 1"),
    (
        "sweep-scheduler-local",
        ["sweep", "x.toml", "--out", "o", "--scheduler", "tcp://h:1"],
        r"--scheduler needs --backend dask",
    ),
    ("sweep-trials-1e12", lambda t: ["sweep", _sweep(t, trials=10**12), "--out", str(t / "o")], r"trials"),
    ("sweep-trials-0", lambda t: ["sweep", _sweep(t, trials=0), "--out", str(t / "o")], r"trials = 0"),
    ("sweep-seed-neg", lambda t: ["sweep", _sweep(t, seed=-1), "--out", str(t / "o")], r"seed = -1"),
    ("sweep-unknown-key", lambda t: ["sweep", _sweep(t, colour=1), "--out", str(t / "o")], r"colour"),
    (
        "sweep-noise-source",
        lambda t: ["sweep", _sweep(t, noise_source="dice"), "--out", str(t / "o")],
        r"noise_source = 'dice'",
    ),
    ("sweep-out-file", lambda t: ["sweep", _sweep(t, trials=2), "--out", str(t / "file")], r"file"),
    (
        "sweep-out-foreign",
        lambda t: ["sweep", _sweep(t, trials=2), "--out", str(t / "dir")],
        r"non-empty directory without a sweep\.json",
    ),
    ("sweep-out-proc", lambda t: ["sweep", _sweep(t, trials=2), "--out", "/proc/x"], r"/proc"),
    (
        "sweep-plant-unknown-key",
        lambda t: ["sweep", _plant_sweep(t, "mass = 1.0", "mass = 1.0, colour = 1"), "--out", str(t / "o")],
        r"p\.toml: base\.plant\.colour = 1: expected one of the keys",
    ),
    (
        "sweep-plant-mass-negative",
        lambda t: ["sweep", _plant_sweep(t, "mass = 1.0", "mass = -1.0"), "--out", str(t / "o")],
        r"base\.plant\.mass = -1\.0: expected",
    ),
    (
        "sweep-wrench-law-on-kinematic-body",
        lambda t: [
            "sweep",
            _plant_sweep(
                t,
                'kind = "rigid_body_dynamics", mass = 1.0, inertia = [[1.0, 0.0, 0.0], [0.0, 1.5, 0.0], [0.0, 0.0, 2.0]]',
                'kind = "rigid_body"',
            ),
            "--out",
            str(t / "o"),
        ],
        r"base\.controller\.kind = 'hybrid_wrench': expected a controller whose output the plant 'rigid_body' takes",
    ),
    (
        "sweep-grid-plant-mass-0",
        lambda t: [
            "sweep",
            _plant_sweep(t, '"controller.delta" =', '"plant.mass" = [0.0]\n"controller.delta" ='),
            "--out",
            str(t / "o"),
        ],
        r"grid\.plant\.mass = 0\.0: expected",
    ),
    (
        "sweep-grid-unknown",
        lambda t: ["sweep", _sweep(t, grid={"controller.zeta": [1.0]}), "--out", str(t / "o")],
        r"grid\.controller\.zeta",
    ),
    (
        "sweep-grid-empty",
        lambda t: ["sweep", _sweep(t, grid={"controller.delta": []}), "--out", str(t / "o")],
        r"non-empty list",
    ),
    (
        "sweep-grid-delta-1",
        lambda t: ["sweep", _sweep(t, grid={"controller.delta": [1.0]}), "--out", str(t / "o")],
        r"grid\.controller\.delta",
    ),
    (
        "sweep-grid-period-tiny",
        lambda t: ["sweep", _sweep(t, grid={"period": [1e-300]}), "--out", str(t / "o")],
        r"1e\+09",
    ),
]


@pytest.mark.parametrize("case, argv, pattern", ARGV_CASES, ids=[c[0] for c in ARGV_CASES])
def test_cli_bad_command_line_is_one_line_exit_2(tmp_path, monkeypatch, capsys, case, argv, pattern):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "file").write_text("a file")
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "thesis.tex").write_text("months of work")
    args = argv(tmp_path) if callable(argv) else argv
    code = main(args)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (case, err)
    assert len(lines) == 1 and lines[0].startswith(f"dqhybrid {args[0]}: error: "), (case, err)
    assert re.search(pattern, lines[0]), (case, lines[0])
    assert (tmp_path / "dir" / "thesis.tex").read_text() == "months of work"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "case",
    [
        "k1-str",
        "pose-zero",
        "period-tiny",
        "horizon-1e12",
        "offset-with-explicit",
        "offset-degrees",
        "joints-degrees",
        "joints-ik-outside-limits",
    ],
)
def test_cli_bad_scenarios_through_a_subprocess(tmp_path, case):
    text, pattern = next((t, p) for c, t, p in SCENARIO_CASES if c == case)
    (tmp_path / "bad.toml").write_text(text)
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "bad.toml", "--out", "o"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(pattern, lines[0]), proc.stderr


# ----------------------------------------------------------------------------- the API
def _api_cases() -> list[tuple[str, Any, type, str]]:
    from dqhybrid import algebra as A
    from dqhybrid.control import Discontinuous, EtaGaussian, HybridHysteresis, MayhewSanfeliceTeel
    from dqhybrid.montecarlo import run_batch
    from dqhybrid.robots import ROBOTS, ManipulatorDynamics, ManipulatorKinematics
    from dqhybrid.systems import ConstantPose, RigidBodyDynamics, RigidBodyKinematics, simulate

    body, law = RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3)
    x0 = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])

    def sim(**kw: Any) -> Any:
        args = {"plant": body, "controller": law, "x0": x0, "horizon": 1.0, "period": 0.1, **kw}
        return lambda: simulate(args.pop("plant"), args.pop("controller"), args.pop("x0"), args.pop("horizon"), **args)

    panda = ROBOTS["franka_panda"]()
    return [
        ("hybrid-k1-str", lambda: HybridHysteresis("2", 1.0, 0.3), TypeError, r"k1 .*str"),
        ("hybrid-k1-bool", lambda: HybridHysteresis(True, 1.0, 0.3), TypeError, r"k1 .*bool"),
        ("hybrid-k1-huge", lambda: HybridHysteresis(1e300, 1.0, 0.3), ValueError, r"k1 of magnitude"),
        ("hybrid-k1-neg", lambda: HybridHysteresis(-1.0, 1.0, 0.3), ValueError, r"k1 > 0"),
        ("hybrid-k1-nan", lambda: HybridHysteresis(math.nan, 1.0, 0.3), ValueError, r"k1"),
        ("hybrid-delta-1", lambda: HybridHysteresis(1.0, 1.0, 1.0), ValueError, r"delta"),
        ("hybrid-delta-0", lambda: HybridHysteresis(1.0, 1.0, 0.0), ValueError, r"delta"),
        ("hybrid-h0-0", lambda: HybridHysteresis(1.0, 1.0, 0.3, h0=0), ValueError, r"h0"),
        ("discontinuous-k-list", lambda: Discontinuous([1.0]), TypeError, r"k"),
        ("eta-std-neg", lambda: EtaGaussian(-0.1), ValueError, r"std"),
        ("eta-std-huge", lambda: EtaGaussian(1e200), ValueError, r"std of magnitude"),
        ("eta-std-str", lambda: EtaGaussian("0.1"), TypeError, r"std"),
        ("mst-delta-neg", lambda: MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=-0.1), ValueError, r"delta"),
        ("dynamics-mass-0", lambda: RigidBodyDynamics(mass=0.0, inertia=np.eye(3)), ValueError, r"mass"),
        (
            "dynamics-inertia-bad",
            lambda: RigidBodyDynamics(mass=1.0, inertia=np.diag([1.0, 1.0, 5.0])),
            ValueError,
            r"inertia",
        ),
        ("dynamics-inertia-shape", lambda: RigidBodyDynamics(mass=1.0, inertia=np.eye(2)), ValueError, r"inertia"),
        ("manipulator-robot", lambda: ManipulatorKinematics("r2d2"), ValueError, r"robot"),
        (
            "manipulator-start-degrees",
            lambda: simulate(ManipulatorKinematics("kuka_lwr4"), law, np.full(7, 30.0), 1.0, period=0.1),
            ValueError,
            r"x0 within the KUKA LWR 4's joint limits \(rad\), got theta1 = 30 outside .*not degrees",
        ),
        ("manipulator-robot-int", lambda: ManipulatorKinematics(3), TypeError, r"registered robot's name .*got 3$"),
        (
            "manipulator-robot-big-object",  # named by its type, never by its repr
            lambda: ManipulatorKinematics({"table": np.zeros((50, 50))}),
            TypeError,
            r"or a dqhybrid\.robots\.Manipulator, got a dict$",
        ),
        (
            "dynamics-robot-without-urdf",
            lambda: ManipulatorDynamics(ROBOTS["kuka_lwr4"]()),
            ValueError,
            r"a robot with a URDF model \(one of \['franka_panda'\]\): the torque level needs its masses, "
            r"inertias and torque limits; got a SerialManipulator 'KUKA LWR 4'",
        ),
        ("dynamics-robot-int", lambda: ManipulatorDynamics(7), TypeError, r"shipped URDF model .*got 7$"),
        ("hybrid-h0-array", lambda: HybridHysteresis(1.0, 1.0, 0.3, h0=np.zeros(500)), ValueError, r"h0 .*a ndarray$"),
        ("constant-pose-short", lambda: ConstantPose((1.0, 0.0)), ValueError, r"pose"),
        ("reference-t-str", lambda: ConstantPose().x_d("0.1"), TypeError, r"Expected t to be a time in s"),
        ("reference-t-object", lambda: ConstantPose().sample(object()), TypeError, r"t to be a time .*object"),
        ("sim-x0-3d", sim(x0=np.zeros((2, 3, 8))), ValueError, r"x0"),
        ("sim-x0-7", sim(x0=np.ones(7)), ValueError, r"x0 to have shape \(\.\.\., 8\)"),
        ("sim-x0-str", sim(x0="identity"), TypeError, r"x0"),
        ("sim-x0-nonunit", sim(x0=np.ones(8)), ValueError, r"unit dual quaternion"),
        ("sim-horizon-neg", sim(horizon=-1.0), ValueError, r"horizon"),
        ("sim-horizon-str", sim(horizon="1"), TypeError, r"horizon"),
        ("sim-period-0", sim(period=0.0), ValueError, r"period"),
        ("sim-period-not-dividing", sim(period=0.3), ValueError, r"whole number of periods"),
        ("sim-period-tiny", sim(period=1e-300), ValueError, r"at most 1e\+09 samples"),
        ("sim-backend", sim(backend="gpu"), ValueError, r"backend"),
        ("sim-save", sim(save="some"), ValueError, r"save"),
        ("sim-noise-source", sim(noise_source="dice"), ValueError, r"noise_source"),
        ("sim-trial-float", sim(x0=np.stack([x0, x0]), trial_ids=[0.5, 1.5]), ValueError, r"trial_ids"),
        ("sim-trial-neg", sim(x0=np.stack([x0, x0]), trial_ids=[-1, 0]), ValueError, r"trial_ids >= 0"),
        ("sim-trial-count", sim(x0=np.stack([x0, x0]), trial_ids=[0, 1, 2]), ValueError, r"trial_ids"),
        ("sim-memory0-shape", sim(memory0=np.ones((3, 3))), ValueError, r"memory0"),
        ("sim-too-large", sim(horizon=1e4, period=0.01, max_save_bytes=1e3), ValueError, r"max_save_bytes"),
        ("sim-continuous-batch", sim(x0=np.stack([x0, x0]), period=None), ValueError, r"one trajectory"),
        ("sim-continuous-period", sim(backend="continuous"), ValueError, r"leave period unset"),
        (
            "sim-wrong-input",
            sim(plant=RigidBodyDynamics(mass=1.0, inertia=np.eye(3)), x0=np.r_[x0, np.zeros(6)]),
            ValueError,
            r"wrench|input|takes",
        ),
        (
            "batch-trial-float",
            lambda: run_batch(law, EtaGaussian(0.1), x0, 1.0, 0.1, seed=1, trial_ids=[0.5]),
            ValueError,
            r"trial_ids",
        ),
        (
            "batch-x0-3d",
            lambda: run_batch(law, EtaGaussian(0.1), np.zeros((2, 3, 8)), 1.0, 0.1, seed=1),
            ValueError,
            r"x0",
        ),
        ("sim-seed-neg", sim(seed=-1), ValueError, r"Expected seed to be an integer >= 0 .*got -1"),
        (
            "sim-seed-neg-noise",
            sim(seed=-1, measurement=EtaGaussian(0.1)),
            ValueError,
            r"Expected seed to be an integer >= 0 .*got -1",
        ),
        ("sim-seed-float", sim(seed=1.5), TypeError, r"seed .*float"),
        ("sim-seed-list-neg", sim(seed=[1, -2]), ValueError, r"seed .*\[1, -2\]"),
        (
            "batch-seed-neg",
            lambda: run_batch(law, EtaGaussian(0.1), x0, 1.0, 0.1, seed=-1),
            ValueError,
            r"Expected seed to be an integer >= 0",
        ),
        ("batch-h0", lambda: run_batch(law, EtaGaussian(0.1), x0, 1.0, 0.1, seed=1, h0=0.5), ValueError, r"h0"),
        ("algebra-mul-shape", lambda: A.mul(np.ones(8), np.ones(7)), ValueError, r"shape"),
        ("algebra-normalize-zero", lambda: A.normalize(np.zeros(8)), ValueError, r"zero|primary"),
        ("algebra-str", lambda: A.conj("x"), TypeError, r"array-like|real"),
        ("fkm-short", lambda: panda.fkm(np.zeros(6)), ValueError, r"7|joint"),
        ("fkm-nan", lambda: panda.fkm(np.full(7, np.nan)), ValueError, r"finite"),
    ]


API_CASES = _api_cases()


@pytest.mark.parametrize("case, call, exc, pattern", API_CASES, ids=[c[0] for c in API_CASES])
def test_api_bad_input_is_a_clear_error(case, call, exc, pattern):
    with pytest.raises(exc) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg.strip() and len(msg) < 400, (case, msg)  # one line, no repr of a big object
    assert re.search(pattern, msg), (case, msg)


def test_a_negative_seed_is_refused_in_the_same_words_by_the_cli_and_the_api(tmp_path):
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.systems import RigidBodyKinematics, simulate

    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "exp1_hybrid", "--out", "o", "--seed", "-1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    with pytest.raises(ValueError) as info:
        x0 = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
        simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), x0, 1.0, period=0.1, seed=-1)
    api = str(info.value)
    assert lines[0] == "dqhybrid run: error: " + api.replace("seed", "--seed", 1)
    with pytest.raises(ValueError, match=r"seed to be an integer >= 0"):
        simulate(
            RigidBodyKinematics(),
            HybridHysteresis(1.0, 1.0, 0.3),
            x0,
            1.0,
            period=0.1,
            seed=-1,
            measurement=EtaGaussian(0.1),
        )


def test_an_inertia_in_kg_mm2_warns_naming_the_radius_of_gyration():
    import warnings

    from dqhybrid.mechanics import ImplausibleInertiaWarning
    from dqhybrid.systems import RigidBodyDynamics

    with pytest.warns(ImplausibleInertiaWarning, match=r"radius of gyration sqrt\(I/m\) = 1e\+03 m .*kg mm\^2") as rec:
        RigidBodyDynamics(mass=2.0, inertia=np.diag([1e6, 1.5e6, 2e6]))  # kg mm^2 read as kg m^2
    assert len(rec) == 1 and "\n" not in str(rec[0].message) and rec[0].filename == __file__
    assert issubclass(ImplausibleInertiaWarning, UserWarning) and not issubclass(
        ImplausibleInertiaWarning, RuntimeWarning
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", ImplausibleInertiaWarning)
        RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 1.5, 2.0]))  # plausible: no warning


def test_cli_an_inertia_in_kg_mm2_is_one_warning_line(tmp_path):
    doc = _doc(SC)
    inertia = [[v * 1e6 for v in row] for row in doc["plant"]["inertia"]]
    (tmp_path / "mm.toml").write_text(mutate(SC, plant__inertia=inertia, scenario__horizon=1.0))
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "mm.toml", "--out", "o", "--no-figures", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "radius of gyration" in ln]
    assert len(lines) == 1 and lines[0].startswith("dqhybrid run: warning: "), proc.stderr


def test_a_wrench_law_without_its_model_under_a_moving_reference_warns_naming_the_parameters():
    import warnings

    from dqhybrid.control import HybridPoseWrench, MayhewSanfeliceTeel
    from dqhybrid.systems import ConstantPose, MissingFeedforwardWarning, RigidBodyDynamics, ScrewMotion, simulate

    body = RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 1.5, 2.0]))
    x0 = np.r_[1.0, np.zeros(13)]
    screw = ScrewMotion(twist=(0.0, 0.0, 0.5, 0.2, 0.0, 0.0))
    gains = {"c": 1.0, "k_p": 1.0, "k_omega": 2.0, "k_v": 2.0, "delta": 0.4}
    with pytest.warns(
        MissingFeedforwardWarning, match=r"HybridPoseWrench has no mass and no inertia, .*ScrewMotion"
    ) as rec:
        simulate(body, HybridPoseWrench(**gains), x0, 0.1, period=0.01, reference=screw)
    assert len(rec) == 1 and "\n" not in str(rec[0].message) and rec[0].filename == __file__
    assert issubclass(MissingFeedforwardWarning, UserWarning)
    with pytest.warns(MissingFeedforwardWarning, match=r"MayhewSanfeliceTeel has no inertia"):
        simulate(body, MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4), x0, 0.1, period=0.01, reference=screw)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MissingFeedforwardWarning)
        law = HybridPoseWrench(**gains, mass=2.0, inertia=np.diag([1.0, 1.5, 2.0]))
        simulate(body, law, x0, 0.1, period=0.01, reference=screw)  # its model: tracks, no warning
        simulate(body, HybridPoseWrench(**gains), x0, 0.1, period=0.01, reference=ConstantPose())  # a set point


def test_cli_a_wrench_law_without_its_model_under_a_moving_reference_is_one_warning_line(tmp_path):
    text = mutate("chaser_hybrid", controller__mass=DROP, controller__inertia=DROP, scenario__horizon=1.0)
    (tmp_path / "ff.toml").write_text(text)
    proc = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "run", "ff.toml", "--out", "o", "--no-figures", "--quiet"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "feed-forward" in ln]
    assert len(lines) == 1 and lines[0].startswith("dqhybrid run: warning: HybridPoseWrench has no mass"), proc.stderr


def test_the_table_is_broad():
    assert len(SCENARIO_CASES) + len(ARGV_CASES) + len(API_CASES) >= 150
