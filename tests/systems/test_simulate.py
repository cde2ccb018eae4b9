"""dqhybrid.systems.simulate: one loop for every plant, its Solution, the hybrid view of a sampled run."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import (
    AdversarialTrap,
    Continuous,
    ContinuousLog,
    Discontinuous,
    EtaGaussian,
    EtaSinusoid,
    HybridAttitude,
    HybridHysteresis,
    ManifoldGaussian,
    NoNoise,
    NormalizedRandom,
    OrnsteinUhlenbeckEta,
)
from dqhybrid.hybrid import HybridArcError, TerminationCause, check_hybrid_arc
from dqhybrid.robots import ManipulatorKinematics, PseudoinverseControl
from dqhybrid.systems import ConstantPose, RigidBodyKinematics, SaveAt, Solution, SolverOptions, simulate
from dqhybrid.testing import random_unit_dual_quaternions

BODY = RigidBodyKinematics()
X0 = A.normalize(np.array([0.05, 0.7, 0.1, 0.7, 0.3, -0.2, 0.1, 0.4]))


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the "ran on numpy" notice is tested on its own below
        yield


def run(controller, x0=X0, horizon=1.0, period=0.01, **kw):
    kw.setdefault("backend", "numpy")
    return simulate(BODY, controller, x0, horizon, period=period, **kw)


def test_shapes_and_layout():
    sol = run(HybridHysteresis(2.0, 2.0, 0.3), measurement=EtaGaussian(0.1), seed=3)
    assert isinstance(sol, Solution) and sol.backend == "numpy" and sol.termination is TerminationCause.T_END
    assert sol.t.shape == (101,) and sol.j.shape == (101,) and np.array_equal(sol.j, np.arange(101))
    assert sol.x.shape == (101, 8) and sol.error.shape == (101, 8) and sol.memory.shape == (101, 1)
    assert sol.u.shape == (100, 6) and sol.y.shape == (100, 8)
    np.testing.assert_array_equal(sol.error, sol.x)  # the identity reference: the state is the error
    np.testing.assert_array_equal(sol.t, 0.01 * np.arange(101))
    assert not sol.x.flags.writeable and not sol.u.flags.writeable
    # the measurement differs from the truth in eta only (EtaGaussian)
    np.testing.assert_array_equal(sol.y[:, 1:], sol.x[:-1, 1:])
    assert np.any(sol.y[:, 0] != sol.x[:-1, 0])


def test_closed_form_eta_with_constant_h():
    # with h constant, eta(t) = tanh(k1 h t / 2 + atanh eta0); the sampled loop is first order in T
    k1, eta0 = 1.5, -0.6
    x0 = A.from_rotation_translation(A.quat_from_axis_angle([1, 2, -1], 2 * np.arccos(eta0)), [1, 0, 0], frame="body")
    errs = []
    for T in (0.02, 0.01, 0.005):
        sol = run(HybridHysteresis(k1, 1.0, 0.9, h0=1), x0, 2.0, T)  # wide band: h stays 1
        assert np.all(sol.memory == 1.0)
        errs.append(np.max(np.abs(sol.x[:, 0] - np.tanh(0.5 * k1 * sol.t + np.arctanh(eta0)))))
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.1) and errs[1] / errs[2] == pytest.approx(2.0, rel=0.1)


@pytest.mark.parametrize("controller", [HybridHysteresis(2.0, 2.0, 0.1), Discontinuous(2.0)], ids=lambda c: c.kind)
@pytest.mark.parametrize("noise", [EtaGaussian(0.2), NormalizedRandom(0.05)], ids=lambda m: m.kind)
@pytest.mark.parametrize("noise_source", ["pcg64", "counter"])
def test_batch_equals_single_trajectories_trial_by_trial(controller, noise, noise_source):
    x0 = random_unit_dual_quaternions(np.random.default_rng(5), (7,))
    ids = np.arange(10, 17)
    batch = run(controller, x0, measurement=noise, seed=42, trial_ids=ids, noise_source=noise_source)
    for i, trial in enumerate(ids):
        one = run(controller, x0[i], measurement=noise, seed=42, trial_ids=[trial], noise_source=noise_source)
        np.testing.assert_array_equal(one.x, batch.x[:, i])
        np.testing.assert_array_equal(one.memory, batch.memory[:, i])
        assert one.n_switches == batch.summary.n_switches[i] == batch.n_switches[i]
    np.testing.assert_array_equal(batch.trial_ids, ids)
    # a sub-batch of the solution is the solution of that trajectory
    np.testing.assert_array_equal(
        batch[2].x, run(controller, x0[2], measurement=noise, seed=42, trial_ids=[12], noise_source=noise_source).x
    )


def test_batch_shapes_broadcast_and_nest():
    x0 = random_unit_dual_quaternions(np.random.default_rng(1), (2, 3))
    sol = run(HybridHysteresis(1.0, 1.0, 0.3), x0, 0.2, measurement=EtaGaussian(0.3), seed=0)
    assert sol.x.shape == (21, 2, 3, 8) and sol.memory.shape == (21, 2, 3, 1) and sol.u.shape == (20, 2, 3, 6)
    assert sol.trial_ids.shape == (2, 3) and sol.summary.n_switches.shape == (2, 3)
    np.testing.assert_array_equal(sol[1, 2].x, sol.x[:, 1, 2])


def test_summary_mode_keeps_the_same_summary_and_no_samples():
    c, m = Discontinuous(1.0), EtaGaussian(0.1)
    x0 = random_unit_dual_quaternions(np.random.default_rng(2), (3,))
    full = run(c, x0, 3.0, measurement=m, seed=1)
    ends = run(c, x0, 3.0, measurement=m, seed=1, saveat=SaveAt(save="summary"))
    assert ends.t.shape == (0,) and ends.x.shape == (0, 3, 8) and ends.memory.shape == (0, 3, 1)
    assert ends.u.shape == (0, 3, 6) and ends.y.shape == (0, 3, 8)
    np.testing.assert_array_equal(ends.n_switches, full.n_switches)
    for f in (
        "n_switches",
        "first_switch_time",
        "last_switch_time",
        "convergence_time",
        "effort",
        "rotation_travelled",
        "final_x",
        "final_memory",
    ):
        np.testing.assert_array_equal(getattr(ends.summary, f), getattr(full.summary, f))
    np.testing.assert_array_equal(full.summary.n_switches, full.n_switches)
    np.testing.assert_array_equal(full.summary.final_x, full.x[-1])
    # the streaming metrics agree with the stored trajectory
    np.testing.assert_allclose(full.summary.effort, 0.01 * np.linalg.norm(full.u, axis=-1).sum(axis=0), rtol=1e-12)


def test_seed_none_draws_fresh_entropy_and_records_it():
    a = run(HybridHysteresis(1.0, 1.0, 0.3), measurement=EtaGaussian(0.3))
    b = run(HybridHysteresis(1.0, 1.0, 0.3), measurement=EtaGaussian(0.3))
    assert isinstance(a.seed, int) and a.seed != b.seed
    again = run(HybridHysteresis(1.0, 1.0, 0.3), measurement=EtaGaussian(0.3), seed=a.seed)
    np.testing.assert_array_equal(again.y, a.y)
    assert run(HybridHysteresis(1.0, 1.0, 0.3)).seed is None  # nothing random: no seed needed


def test_memory0_overrides_the_controller():
    x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 2 * np.arccos(-0.9)), [0, 0, 0])
    a = run(HybridHysteresis(5.0, 5.0, 0.95), x0, 2.0, memory0=1.0)
    b = run(HybridHysteresis(5.0, 5.0, 0.95, h0=1), x0, 2.0)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.memory[0, 0] == 1.0 and a.x[-1, 0] > 0.99  # delta = 0.95 from eta0 = -0.9 with h = 1: unwinds
    c = run(HybridHysteresis(5.0, 5.0, 0.95), x0, 2.0)  # default h0 = sgn(eta0) = -1: no unwinding
    assert c.memory[0, 0] == -1.0 and c.x[-1, 0] < -0.99


def test_a_constant_reference_other_than_the_identity():
    xd = A.from_rotation_translation(A.quat_from_axis_angle([1, 1, 0], 0.7), [0.3, -0.2, 0.5])
    x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 0.4), [1.0, 0.0, 0.0])
    sol = run(HybridHysteresis(3.0, 3.0, 0.3), x0, 12.0, reference=ConstantPose(tuple(xd)))
    np.testing.assert_allclose(sol.error, A.mul(A.conj(xd), sol.x), atol=1e-15)
    np.testing.assert_allclose(sol.x[-1], xd, atol=1e-6)  # the body reaches x_d (from eta_e > 0: +x_d)


@pytest.mark.parametrize(
    "controller",
    [
        HybridHysteresis(1.0, 0.8, 0.3),
        Discontinuous(0.7),
        Continuous(1.0, 0.8),
        ContinuousLog(0.7),
        HybridAttitude(1.2, 0.2),
    ],
    ids=lambda c: c.kind,
)
@pytest.mark.parametrize(
    "measurement",
    [
        NoNoise(),
        EtaGaussian(0.3),
        ManifoldGaussian(0.2, 0.1),
        OrnsteinUhlenbeckEta(0.3, 0.05),
        AdversarialTrap(0.1),
        EtaSinusoid(0.2, 3.0),
    ],
    ids=lambda m: m.kind,
)
def test_every_sampled_solution_is_a_hybrid_arc_of_its_sampled_system(controller, measurement):
    sol = run(controller, measurement=measurement, seed=7, horizon=0.5)
    check_hybrid_arc(sol.hybrid_arc(), sol.hybrid_system())


def test_the_hybrid_check_rejects_a_tampered_run():
    sol = run(HybridHysteresis(1.0, 1.0, 0.3), measurement=EtaGaussian(0.5), seed=2, horizon=2.0)
    assert sol.n_switches > 0
    arc = sol.hybrid_arc()
    k = int(np.nonzero(np.diff(sol.memory[:, 0]))[0][0])  # the first switch, at sample k
    x = np.array(arc.x)
    x[2 * k + 1, 8] *= -1.0  # undo the switch in the arc: it no longer lands at G
    from dqhybrid.hybrid import HybridArc

    bad = HybridArc(arc.t, arc.j, x, arc.termination)
    with pytest.raises(HybridArcError, match="jump-lands-at-G"):
        check_hybrid_arc(bad, sol.hybrid_system())


def test_manipulator_runs_are_hybrid_arcs_too():
    plant = ManipulatorKinematics("franka_panda")
    theta0 = np.array([0.1, -0.5, 0.2, -2.0, 0.1, 1.6, 0.7])
    xd = plant.model.fkm(theta0 + 0.2)
    sol = simulate(
        plant,
        HybridHysteresis(2.0, 2.0, 0.3),
        theta0,
        0.3,
        period=0.01,
        reference=ConstantPose(tuple(xd)),
        measurement=EtaGaussian(0.05),
        seed=1,
    )
    assert sol.x.shape == (31, 7) and sol.pose.shape == (31, 8)
    check_hybrid_arc(sol.hybrid_arc(), sol.hybrid_system())
    pinv = simulate(plant, PseudoinverseControl(2.0), theta0, 3.0, period=0.01, reference=ConstantPose(tuple(xd)))
    assert pinv.u.shape == (300, 8) and pinv.plant.input_kind == "pose_rate"
    assert min(np.abs(pinv.pose[-1] - xd).max(), np.abs(pinv.pose[-1] + xd).max()) < 1e-3


def test_continuous_backend_gives_the_arc_of_the_closed_loop():
    x0 = A.normalize(np.array([-0.9, 0.25, 0.25, 0.25, -0.05, -0.29, 0.1, 0.01]))
    sol = simulate(BODY, HybridHysteresis(5.0, 5.0, 0.95, h0=1), x0, 3.0, solver=SolverOptions(max_step=0.01))
    assert sol.backend == "continuous" and sol.period is None and sol.termination is TerminationCause.T_END
    assert sol.x[-1, 0] > 0.99 and sol.u.shape == (len(sol.t), 6)
    check_hybrid_arc(sol.hybrid_arc(), sol.hybrid_system())
    trap = simulate(
        BODY, Discontinuous(1.0), x0, 0.5, measurement=EtaSinusoid(0.1, 2.0), solver=SolverOptions(max_step=0.01)
    )
    check_hybrid_arc(trap.hybrid_arc(), trap.hybrid_system())


def test_to_pandas_has_one_row_per_instant_and_trajectory():
    x0 = random_unit_dual_quaternions(np.random.default_rng(4), (3,))
    sol = run(HybridHysteresis(1.0, 1.0, 0.3), x0, 0.1, measurement=EtaGaussian(0.1), seed=0, trial_ids=[4, 5, 6])
    df = sol.to_pandas()
    assert len(df) == 11 * 3
    cols = {"t", "j", "trajectory", "trial", "x.eta", "x.mu'_z", "memory.m0", "u.v_z", "y.eta", "error.mu'_z"}
    assert cols <= set(df.columns)
    last = df[df["t"] == sol.t[-1]]
    assert last["u.w_x"].isna().all() and not df[df["t"] == 0.0]["u.w_x"].isna().any()
    np.testing.assert_array_equal(df[df["trajectory"] == 1]["x.eta"], sol.x[:, 1, 0])
    assert set(df["trial"]) == {4, 5, 6}
    single = run(HybridHysteresis(1.0, 1.0, 0.3), horizon=0.1).to_pandas()
    assert len(single) == 11 and "trajectory" not in single


def test_plot_hands_off_to_the_plots_layer():
    import matplotlib.pyplot as plt

    sol = run(HybridHysteresis(1.0, 1.0, 0.3), measurement=EtaGaussian(0.2), seed=1)
    art = sol.plot()
    assert art["eta"].get_xydata().shape == (101, 2) and art["eta_measured"] is not None
    with pytest.raises(ValueError, match="trajectory="):
        run(HybridHysteresis(1.0, 1.0, 0.3), random_unit_dual_quaternions(np.random.default_rng(0), (2,))).plot()
    plt.close("all")


def test_auto_backend_says_once_when_it_runs_on_numpy():
    from dqhybrid.systems import CompiledBackendUnavailable
    from dqhybrid.systems import simulate as S

    S.__globals__["_WARNED"].clear()
    plant = ManipulatorKinematics(joint_limits="none")  # theta3 = 0.3 is beyond the datasheet's axis 3
    theta0 = np.zeros(6) + 0.3
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        a = simulate(plant, HybridHysteresis(1.0, 1.0, 0.3), theta0, 0.05, period=0.01)
        simulate(plant, HybridHysteresis(1.0, 1.0, 0.3), theta0, 0.05, period=0.01)
    notes = [x for x in w if issubclass(x.category, CompiledBackendUnavailable)]
    assert len(notes) == 1 and "ManipulatorKinematics has no compiled kernels" in str(notes[0].message)
    assert a.backend == "numpy" and "no compiled kernels" in a.note
    with pytest.raises(ValueError, match="backend='compiled': the plant ManipulatorKinematics has no compiled"):
        simulate(plant, HybridHysteresis(1.0, 1.0, 0.3), theta0, 0.05, period=0.01, backend="compiled")


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (
            {"backend": "gpu"},
            ValueError,
            r"backend to be one of \('auto', 'numpy', 'compiled', 'hosted', 'continuous'\)",
        ),
        ({"save": "some"}, ValueError, r"save to be one of \('all', 'summary'\)"),
        ({"noise_source": "mt"}, ValueError, r"noise_source to be one of"),
        ({"period": 0.0}, ValueError, r"period > 0"),
        ({"period": 0.1, "trial_ids": [1, 2]}, ValueError, r"trial_ids: 1 integers"),
        ({"period": 0.1, "memory0": [1.0, 1.0]}, ValueError, r"memory0 to broadcast to \(1,\)"),
        ({"period": None, "measurement": EtaGaussian(0.1)}, ValueError, r"deterministic measurement"),
        ({"period": 0.1, "backend": "continuous"}, ValueError, r"leave period unset"),
        ({"period": None, "backend": "numpy"}, ValueError, r"needs a sample period"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    kw = {"period": 0.1, **kwargs}
    with pytest.raises(exc, match=match):
        simulate(BODY, HybridHysteresis(1.0, 1.0, 0.3), X0, 1.0, **kw)


def test_bad_components_and_states():
    with pytest.raises(ValueError, match="unit dual quaternion"):
        simulate(BODY, HybridHysteresis(1.0, 1.0, 0.3), 2 * X0, 1.0, period=0.1)
    with pytest.raises(ValueError, match="outputs pose_rate: the rigid_body plant takes body_twist inputs"):
        simulate(BODY, PseudoinverseControl(1.0), X0, 1.0, period=0.1)
    with pytest.raises(TypeError, match="Expected measurement to follow the measurement protocol"):
        simulate(BODY, HybridHysteresis(1.0, 1.0, 0.3), X0, 1.0, period=0.1, measurement="gaussian")
    with pytest.raises(ValueError, match="one trajectory"):
        simulate(BODY, HybridHysteresis(1.0, 1.0, 0.3), np.stack([X0, X0]), 1.0)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 7\)"):
        simulate(ManipulatorKinematics("franka_panda"), HybridHysteresis(1.0, 1.0, 0.3), np.zeros(6), 1.0, period=0.1)
