"""Sweeps over any plant and law: a ``[base] plant`` table (dqhybrid.montecarlo.sweep, issue 22)."""

import functools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import SMALL_SWEEP

from dqhybrid.montecarlo import sweep as S

INERTIA = "[[1.0, 0.0, 0.0], [0.0, 1.5, 0.0], [0.0, 0.0, 2.0]]"

DYN = f"""\
seed = 3
trials = 5
chunk_trials = 2

[base]
plant = {{ kind = "rigid_body_dynamics", mass = 2.0, inertia = {INERTIA} }}
controller = {{ kind = "hybrid_wrench", c = 1.0, k_p = 1.0, k_omega = 2.0, k_v = 2.0, delta = 0.3, h0 = 1 }}
noise = [{{ kind = "eta_gaussian", std = 0.1 }}, {{ kind = "twist_gaussian", std_omega = 0.01, std_v = 0.01 }}]
period = 0.01
horizon = 0.5
initial = {{ kind = "uniform_random", translation_scale = 1.0 }}

[grid]
"controller.delta" = [0.1, 0.4]
"noise[0].std" = [0.0, 0.3]
"""

ARM = """\
seed = 5
trials = 3
chunk_trials = 2

[base]
plant = { kind = "manipulator", robot = "comau_smart_six", joint_limits = "none", initial_joints = "random", \
desired_pose = "negated_initial", desired_offset_angle = 3.0 }
controller = { kind = "hybrid", k1 = 5.0, k2 = 5.0, delta = 0.1 }
noise = { kind = "eta_gaussian", std = 0.1 }
period = 0.002
horizon = 0.04

[grid]
"plant.damping" = [0.001, 0.01]
"""

TORQUE = """\
seed = 14
trials = 2

[base]
plant = { kind = "manipulator_dynamics", robot = "franka_panda", input = "wrench", \
initial_joints = [0.0, -0.785398163, 0.0, -2.356194490, 0.0, 1.570796327, 0.785398163], \
desired_pose = "negated_initial", desired_offset_angle = 3.0 }
controller = { kind = "hybrid_wrench", c = 25.0, k_p = 25.0, k_omega = 10.0, k_v = 10.0, delta = 0.1 }
noise = { kind = "eta_gaussian", std = 0.2 }
period = 0.001
horizon = 0.01
"""


def _frame(out):
    return S.read_results(out).to_pandas()


@pytest.fixture(scope="module")
def dyn_spec():
    return S.parse_sweep(DYN, source="dyn.toml")


@pytest.fixture(scope="module")
def dyn_frame(dyn_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("dyn") / "o"
    S.run_sweep(dyn_spec, out)
    return _frame(out)


def test_dynamic_body_sweep_equals_simulate_run_directly(dyn_spec, dyn_frame):
    # the oracle: simulate on the same initial state (the pose of (seed, i), at rest) with the
    # trial's stream (seed, i), one trial at a time, the components built by hand
    from dqhybrid.algebra import conj, mul
    from dqhybrid.control import EtaGaussian, HybridPoseWrench, Sensors, TwistGaussian
    from dqhybrid.montecarlo.initial import random_poses
    from dqhybrid.systems import RigidBodyDynamics, simulate

    assert dyn_spec.n_cells == 4 and len(dyn_frame) == 20
    plant = RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 1.5, 2.0]))
    for cell in range(dyn_spec.n_cells):
        p = S.cell_parameters(dyn_spec, cell)
        law = HybridPoseWrench(c=1.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=p["controller.delta"], h0=1)
        sensors = Sensors(EtaGaussian(p["noise[0].std"]), TwistGaussian(std_omega=0.01, std_v=0.01))
        rows = dyn_frame[dyn_frame["cell"] == cell].sort_values("trial")
        for i in range(dyn_spec.trials):
            x0 = np.concatenate([random_poses(3, [i])[0], np.zeros(6)])
            sol = simulate(
                plant, law, x0[None], 0.5, period=0.01, measurement=sensors, seed=3, trial_ids=[i], save="summary"
            )
            s = sol.summary
            row = rows.iloc[i]
            assert row["eta0"] == x0[0]
            assert row["n_switches"] == s.n_switches[0]
            assert row["effort"] == s.effort[0]
            np.testing.assert_array_equal(row["convergence_time"], s.convergence_time[0])
            assert row["final_memory"] == s.final_memory[0]
            # final_x0..7: the final pose error x_d^* x (the identity reference: the final pose)
            err = mul(conj(np.eye(8)[0]), s.final_x[0, :8])
            np.testing.assert_array_equal(row[[f"final_x{c}" for c in range(8)]].to_numpy(float), err)
    # columns that do not apply to a wrench output: NaN (rotation) and -1 (no kinematic Lyapunov function)
    assert dyn_frame["rotation_travelled"].isna().all()
    assert (dyn_frame["v_increases"] == -1).all()
    assert dyn_frame[dyn_frame["noise[0].std"] == 0.3]["n_switches"].sum() > 0


@pytest.mark.parametrize("backend,chunk", [("local", 1), ("local", 5), ("processes", 3)])
def test_dynamic_body_sweep_does_not_depend_on_chunking(dyn_spec, dyn_frame, tmp_path, backend, chunk):
    S.run_sweep(dyn_spec, tmp_path / "o", backend=backend, workers=2, chunk_trials=chunk)
    assert _frame(tmp_path / "o").equals(dyn_frame)


def test_dynamic_body_summary_and_heatmaps(dyn_spec, dyn_frame, tmp_path):
    pytest.importorskip("matplotlib")
    import pyarrow as pa

    from dqhybrid.montecarlo.sweep import summarize
    from dqhybrid.plots.sweep import write_sweep_heatmaps

    summary = summarize(pa.Table.from_pandas(dyn_frame), dyn_spec)
    assert len(summary) == 4 and summary["trials"].eq(5).all()
    paths = write_sweep_heatmaps(summary, [k for k, _ in dyn_spec.grid], tmp_path)
    assert paths and all(p.is_file() for p in paths)


def test_dynamic_body_initial_twist_and_fixed_pose(tmp_path):
    text = DYN.replace(
        'initial = { kind = "uniform_random", translation_scale = 1.0 }',
        'initial = { kind = "fixed", pose = [0.0, 1.0, 0.0, 0.0, -0.5, 0.0, -0.5, 0.5] }',
    ).replace("mass = 2.0,", "mass = 2.0, initial_twist = [0.1, 0.0, 0.0, 0.0, 0.2, 0.0],")
    spec = S.parse_sweep(text, source="t.toml")
    res = S.sweep_trials([0, 1], spec=spec, cell=0)
    assert (res["eta0"] == 0.0).all()
    from dqhybrid.control import EtaGaussian, HybridPoseWrench, Sensors, TwistGaussian
    from dqhybrid.systems import RigidBodyDynamics, simulate

    x0 = np.array([0.0, 1.0, 0.0, 0.0, -0.5, 0.0, -0.5, 0.5, 0.1, 0.0, 0.0, 0.0, 0.2, 0.0])
    sol = simulate(
        RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 1.5, 2.0])),
        HybridPoseWrench(c=1.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=0.1, h0=1),
        np.stack([x0, x0]),
        0.5,
        period=0.01,
        measurement=Sensors(EtaGaussian(0.0), TwistGaussian(std_omega=0.01, std_v=0.01)),
        seed=3,
        trial_ids=[0, 1],
        save="summary",
    )
    np.testing.assert_array_equal(res["effort"], sol.summary.effort)


def test_grid_over_plant_parameters(tmp_path):
    text = DYN.replace('"noise[0].std" = [0.0, 0.3]', '"plant.mass" = [1.0, 4.0]').replace("trials = 5", "trials = 2")
    spec = S.parse_sweep(text, source="t.toml")
    assert S.cell_parameters(spec, 1)["plant.mass"] == 4.0
    assert S.cell_scenario(spec, 1).plant.build().mass == 4.0
    a = S.sweep_trials([0, 1], spec=spec, cell=0)
    b = S.sweep_trials([0, 1], spec=spec, cell=1)
    assert np.all(a["eta0"] == b["eta0"]) and not np.all(a["effort"] == b["effort"])


def test_kinematic_body_with_a_plant_table_is_the_fast_path_bit_for_bit(tmp_path):
    # the same sweep, without and with plant = { kind = "rigid_body" }: run_batch both times
    legacy = SMALL_SWEEP
    old = S.parse_sweep(legacy, source="a.toml")
    new = S.parse_sweep(legacy.replace("[base]\n", '[base]\nplant = { kind = "rigid_body" }\n'), source="b.toml")
    S.run_sweep(old, tmp_path / "a")
    S.run_sweep(new, tmp_path / "b")
    a, b = _frame(tmp_path / "a"), _frame(tmp_path / "b")
    results = [c for c in a.columns if c not in ("cell", "trial") and "." not in c and c not in ("period", "horizon")]
    assert a[results].equals(b[results])


@pytest.mark.filterwarnings("ignore::dqhybrid.systems.simulate.CompiledBackendUnavailable")
def test_manipulator_sweep(tmp_path):
    spec = S.parse_sweep(ARM, source="arm.toml")
    S.run_sweep(spec, tmp_path / "o")
    got = _frame(tmp_path / "o")
    assert len(got) == 6
    # trial i starts from the joints of (seed, i) in every cell (x_d turned from -x_m(0): one initial error)
    eta0 = got.pivot(index="trial", columns="cell", values="eta0").to_numpy()
    assert np.all(eta0 == eta0[:, :1])
    assert len(set(got["final_x0"])) == 6  # (every trial its own joints, reference and stream)
    S.run_sweep(spec, tmp_path / "o1", chunk_trials=1)
    assert _frame(tmp_path / "o1").equals(got)
    # the oracle: simulate on trial 1's joints with its own reference and stream
    from dqhybrid.experiments.run import initial_state, reference_of
    from dqhybrid.systems import simulate

    scn = S.cell_scenario(spec, 1)
    law = scn.controller.build()
    plant = scn.plant.build(law.output_kind)
    x0 = initial_state(scn, plant, (5, 1))[0]
    ref = reference_of(scn, plant, x0)
    sol = simulate(
        plant, law, x0[None], 0.04, period=0.002, measurement=scn.noise.build(), reference=ref, seed=5, trial_ids=[1]
    )
    row = got[(got["cell"] == 1) & (got["trial"] == 1)].iloc[0]
    assert row["n_switches"] == sol.summary.n_switches[0]
    np.testing.assert_array_equal(row[[f"final_x{c}" for c in range(8)]].to_numpy(float), sol.error[-1, 0, :8])


def test_torque_arm_through_map_trials_local_and_processes(tmp_path):
    from dqhybrid.montecarlo.trials import map_trials

    spec = S.parse_sweep(TORQUE, source="torque.toml")
    fn = functools.partial(S.sweep_trials, spec=spec, cell=0)
    local = map_trials(fn, [0, 1], backend="local", chunk_trials=1)
    procs = map_trials(fn, [0, 1], backend="processes", workers=2, chunk_trials=1)
    assert set(local) == set(procs)
    for k in local:
        np.testing.assert_array_equal(local[k], procs[k])
    S.run_sweep(spec, tmp_path / "o")
    got = _frame(tmp_path / "o")
    np.testing.assert_array_equal(got["effort"].to_numpy(), local["effort"])
    assert got["rotation_travelled"].isna().all()
    S.run_sweep(spec, tmp_path / "p", backend="processes", workers=2, chunk_trials=1)  # (forkserver workers)
    assert _frame(tmp_path / "p").equals(got)


BAD = [
    (DYN.replace("mass = 2.0", "mass = -2.0"), r"^dyn\.toml: base\.plant\.mass = -2\.0: expected"),
    (DYN.replace("mass = 2.0", "mass = 2.0, colour = 1"), r"^dyn\.toml: base\.plant\.colour = 1: expected one of"),
    (
        DYN.replace('"rigid_body_dynamics"', '"rigid_body"').replace(f", mass = 2.0, inertia = {INERTIA}", ""),
        r"base\.controller\.kind = 'hybrid_wrench': expected a controller whose output the plant 'rigid_body' takes",
    ),
    (DYN.replace('"rigid_body_dynamics"', '"submarine"'), r"base\.plant\.kind = 'submarine': allowed: rigid_body"),
    (DYN.replace("[0.1, 0.4]", "[0.1, 1.4]"), r"^dyn\.toml: grid\.controller\.delta = 1\.4: expected"),
    (DYN.replace('"noise[0].std" = [0.0, 0.3]', '"plant.mass" = [1.0, 0.0]'), r"grid\.plant\.mass = 0\.0: expected"),
    (DYN.replace('"noise[0].std"', '"noise[0].colour"'), r"grid\.noise\[0\]\.colour = .*unknown key; allowed: period"),
    (
        DYN.replace("mass = 2.0", "mass = 2.0, initial_pose = [1, 0, 0, 0, 0, 0, 0, 0]"),
        r"base\.plant\.initial_pose = .*base\.initial",
    ),
    (DYN.replace("std_v = 0.01 }]", "std_v = 0.01 }]\nh0 = 1"), r"base\.h0 = 1: unknown key"),
    (
        ARM.replace('initial_joints = "random"', "initial_joints = [0, 0]"),
        r"base\.plant\.initial_joints = \[0, 0\]: expected a list of 6",
    ),
    (
        ARM.replace("period = 0.002", 'period = 0.002\ninitial = { kind = "fixed" }'),
        r"base\.initial = .*plant\.initial_joints",
    ),
]


BAD.append(  # an arm's one start is found at parse time: out of reach within the limits
    (
        ARM.replace('initial_joints = "random"', "initial_pose = [0, 1, 0, 0, 0, 0, 0, 30]")
        .replace(
            'desired_pose = "negated_initial", desired_offset_angle = 3.0', "desired_pose = [1, 0, 0, 0, 0, 0, 0, 0]"
        )
        .replace('joint_limits = "none", ', ""),
        r"base\.plant\.initial_pose = \[0, 1, 0, 0, 0, 0, 0, 30\]: by inverse kinematics: Expected the initial joints",
    )
)


@pytest.mark.parametrize("text,match", BAD)
def test_bad_plant_sweeps_get_one_line_errors(text, match):
    with pytest.raises(S.SweepError, match=match) as info:
        S.parse_sweep(text, source="dyn.toml")
    assert len(str(info.value).splitlines()) == 1


@pytest.mark.parametrize(
    "text,match",
    [
        (DYN.replace("mass = 2.0", "mass = -2.0"), "base.plant.mass"),
        (
            DYN.replace('"rigid_body_dynamics"', '"rigid_body"').replace(f", mass = 2.0, inertia = {INERTIA}", ""),
            "base.controller.kind",
        ),
    ],
)
def test_cli_bad_plant_sweep_is_one_line_exit_2_before_anything_runs(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "o"
    r = subprocess.run(
        [sys.executable, "-m", "dqhybrid", "sweep", str(f), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and match in err and "bad.toml" in err
    assert not out.exists()


def test_shipped_dynamic_body_sweep_runs(tmp_path):
    import dataclasses

    path = Path(S.__file__).parents[1] / "sweeps" / "hybrid_wrench_delta_noise.toml"  # S: montecarlo/sweep/__init__.py
    spec = S.load_sweep(path)
    assert spec.base["plant"]["kind"] == "rigid_body_dynamics" and spec.n_cells == 25
    tiny = dataclasses.replace(spec, trials=2, base={**spec.base, "horizon": 0.2})
    summary = S.run_sweep(tiny, tmp_path / "o")
    assert len(summary) == 25 and summary["trials"].eq(2).all()


def test_counter_noise_source_on_the_dynamic_body_does_not_depend_on_chunking(tmp_path):
    spec = S.parse_sweep(DYN.replace("seed = 3", 'seed = 3\nnoise_source = "counter"'), source="c.toml")
    S.run_sweep(spec, tmp_path / "a", chunk_trials=5)
    S.run_sweep(spec, tmp_path / "b", chunk_trials=2)
    assert _frame(tmp_path / "a").equals(_frame(tmp_path / "b"))


def test_kinematic_body_with_a_reference_reports_the_pose_error():
    # a reference takes the kinematic body off run_batch: simulate, and final_x0..7 are x_d^* x
    from dqhybrid.algebra import conj, mul
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.montecarlo.initial import random_poses
    from dqhybrid.systems import ConstantPose, RigidBodyKinematics, simulate

    x_d = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5]
    text = f"""\
seed = 9
trials = 3
[base]
plant = {{ kind = "rigid_body" }}
reference = {{ kind = "constant", pose = {x_d} }}
controller = {{ kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }}
noise = {{ kind = "eta_gaussian", std = 0.2 }}
period = 0.02
horizon = 0.4
initial = {{ kind = "uniform_random" }}
[grid]
"controller.delta" = [0.2, 0.5]
"""
    spec = S.parse_sweep(text, source="r.toml")
    res = S.sweep_trials([0, 1, 2], spec=spec, cell=1)
    x0 = random_poses(9, [0, 1, 2])
    sol = simulate(
        RigidBodyKinematics(),
        HybridHysteresis(1.0, 1.0, 0.5),
        x0,
        0.4,
        period=0.02,
        measurement=EtaGaussian(0.2),
        reference=ConstantPose(tuple(x_d)),
        seed=9,
        trial_ids=[0, 1, 2],
        save="summary",
    )
    err = mul(conj(np.array(x_d)), sol.summary.final_x)
    got = np.stack([res[f"final_x{c}"] for c in range(8)], axis=-1)
    np.testing.assert_array_equal(got, err)
    np.testing.assert_array_equal(res["eta0"], mul(conj(np.array(x_d)), x0)[:, 0])
    np.testing.assert_array_equal(res["n_switches"], sol.summary.n_switches)
