"""The torque-level manipulator (MuJoCo physics, Pinocchio dynamics) against the engines and closed forms."""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest

from dqhybrid.control import EtaGaussian, HybridHysteresis, HybridPoseWrench
from dqhybrid.robots import NEUTRAL_POSTURES, ManipulatorDynamics, franka_panda, pinocchio_model
from dqhybrid.systems import ConstantPose, ScrewMotion, simulate

Q0 = np.array(NEUTRAL_POSTURES["franka_panda"])


@pytest.fixture(scope="module")
def arm() -> ManipulatorDynamics:
    return ManipulatorDynamics()


def _states(arm: ManipulatorDynamics, n: int, seed: int = 0) -> np.ndarray:
    """Random states well inside the limits."""
    pm = pinocchio_model()
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(pm.lowerPositionLimit), np.asarray(pm.upperPositionLimit)
    mid, half = 0.5 * (lo + hi), 0.4 * (hi - lo)
    q = rng.uniform(mid - half, mid + half, (n, 7))
    return np.concatenate([q, rng.uniform(-0.5, 0.5, (n, 7))], axis=1)


def test_joint_torques_step_is_the_forward_dynamics_of_pinocchio(arm: ManipulatorDynamics) -> None:
    """implicitfast without damping is semi-implicit Euler: v+ = v + h aba(q, v, tau), q+ = q + h v+."""
    plant = ManipulatorDynamics(input="joint_torques", timestep=1e-4)
    pm = pinocchio_model()
    pd = pm.createData()
    rng = np.random.default_rng(1)
    worst_a = worst_q = 0.0
    for x in _states(plant, 50):
        tau = rng.uniform(-5, 5, 7)
        x1 = plant.step(x, tau, 1e-4)
        a = pin.aba(pm, pd, x[:7], x[7:], tau)
        worst_a = max(worst_a, float(np.max(np.abs((x1[7:] - x[7:]) / 1e-4 - a))))
        worst_q = max(worst_q, float(np.max(np.abs(x1[:7] - (x[:7] + 1e-4 * x1[7:])))))
    assert worst_a < 1e-7
    assert worst_q < 1e-14


def test_gravity_is_compensated_and_torques_are_rnea(arm: ManipulatorDynamics) -> None:
    pm = pinocchio_model()
    pd = pm.createData()
    x0 = arm.from_joints(Q0)
    cmd, applied = arm.joint_torques(x0, np.zeros(6))
    assert np.allclose(cmd, pin.computeGeneralizedGravity(pm, pd, Q0), atol=1e-12)
    assert np.array_equal(arm.gravity_torques(np.stack([Q0, Q0])), np.stack([cmd, cmd]))
    x1 = arm.step(x0, np.zeros(6), 0.001)
    assert np.max(np.abs(x1 - x0)) < 1e-12


def test_output_is_pose_error_and_body_twist(arm: ManipulatorDynamics) -> None:
    xs = _states(arm, 20)
    xd = franka_panda().fkm(Q0)
    ref = ConstantPose(tuple(xd))
    y = arm.output(xs, ref.sample(0.0))
    from dqhybrid.systems import pose_error

    assert np.allclose(y[:, :8], pose_error(xd, franka_panda().fkm(xs[:, :7])), atol=1e-14)
    # the body twist against a finite difference of the pose: 2 x^* dx/dt
    from dqhybrid.algebra import conj, mul

    eps = 1e-6
    xp = franka_panda().fkm(xs[:, :7] + eps * xs[:, 7:])
    xm = franka_panda().fkm(xs[:, :7] - eps * xs[:, 7:])
    w = 2.0 * mul(conj(franka_panda().fkm(xs[:, :7])), (xp - xm) / (2 * eps))
    assert np.allclose(y[:, 8:], w[:, [1, 2, 3, 5, 6, 7]], atol=1e-8)


def test_bias_acceleration_is_the_derivative_of_the_jacobian(arm: ManipulatorDynamics) -> None:
    """q_ddot* of the wrench input realises the desired body acceleration: J q_ddot* + J_dot q_dot = a*."""
    plant = ManipulatorDynamics(input="wrench", damping=0.0, k_posture=0.0)
    pm = pinocchio_model()
    pd = pm.createData()
    rng = np.random.default_rng(2)
    eps = 1e-6
    for x in _states(plant, 10):
        q, v = x[:7], x[7:]
        u = rng.normal(size=6)  # [f, tau]
        tau, _ = plant.joint_torques(x, u)
        qdd = pin.aba(pm, pd, q, v, tau)
        Jp = plant._jacobian(q + eps * v + 0.5 * eps**2 * qdd, None).copy()
        Jm = plant._jacobian(q - eps * v + 0.5 * eps**2 * qdd, None).copy()
        J = plant._jacobian(q, None)
        acc = J @ qdd + (Jp - Jm) @ v / (2 * eps)
        xi = J @ v  # a unit rigid body: w_dot = tau, v_dot = f - w x v
        assert np.allclose(acc, np.concatenate([u[3:], u[:3] - np.cross(xi[:3], xi[3:])]), atol=1e-5)


def test_torque_limits_clip_and_are_reported(arm: ManipulatorDynamics) -> None:
    plant = ManipulatorDynamics(input="joint_torques")
    x0 = plant.from_joints(Q0)
    big = np.array([200.0, -200, 10, 10, 50, -50, 1])
    cmd, applied = plant.joint_torques(x0, big)
    assert np.array_equal(cmd, big)
    assert np.array_equal(applied, np.clip(big, -plant.torque_limits, plant.torque_limits))
    assert plant.torque_limits.tolist() == [87.0] * 4 + [12.0] * 3
    free = ManipulatorDynamics(input="joint_torques", limit_torques=False)
    assert np.array_equal(free.joint_torques(x0, big)[1], big)


def test_hosted_backend_equals_numpy_backend(arm: ManipulatorDynamics) -> None:
    x0 = arm.from_joints(Q0)
    ref = ConstantPose(tuple(franka_panda().fkm(Q0 + 0.3)))
    law = HybridHysteresis(k1=2.0, k2=2.0, delta=0.4)
    a = simulate(arm, law, x0, 0.2, period=0.001, reference=ref, backend="hosted")
    b = simulate(arm, law, x0, 0.2, period=0.001, reference=ref, backend="numpy")
    assert a.backend == "hosted"
    for k in ("x", "error", "u", "memory", "y"):
        assert np.allclose(getattr(a, k), getattr(b, k), rtol=0, atol=1e-12), k
    assert a.summary.effort == pytest.approx(float(b.summary.effort), abs=1e-12)
    s = simulate(arm, law, x0, 0.2, period=0.001, reference=ref, save="summary")
    assert s.backend == "hosted" and s.x.shape[0] == 0
    assert np.array_equal(s.summary.final_x, a.x[-1])


def test_batches_and_noise_are_per_trajectory(arm: ManipulatorDynamics) -> None:
    """Trajectory i's result does not depend on its batch; noise comes from (seed, trial)."""
    plant = arm.with_input("wrench")
    x0 = np.stack([plant.from_joints(Q0), plant.from_joints(Q0 + 0.1), plant.from_joints(Q0 - 0.1)])
    ref = ConstantPose(tuple(franka_panda().fkm(Q0 + 0.2)))
    law = HybridPoseWrench(c=20.0, k_p=40.0, k_omega=9.0, k_v=12.0, delta=0.4)
    meas = EtaGaussian(0.05)
    all3 = simulate(plant, law, x0, 0.05, period=0.001, reference=ref, measurement=meas, seed=7)
    one = simulate(plant, law, x0[2], 0.05, period=0.001, reference=ref, measurement=meas, seed=7, trial_ids=2)
    assert np.array_equal(all3.x[:, 2], one.x)


def test_tracks_a_moving_reference_with_the_twist_error(arm: ManipulatorDynamics) -> None:
    x0 = arm.from_joints(Q0)
    ref = ScrewMotion(twist=(0.0, 0.0, 0.3, 0.0, 0.0, 0.0), start=tuple(franka_panda().fkm(Q0)))
    y = arm.output(x0, ref.sample(0.0))
    assert np.allclose(y[8:], [0, 0, -0.3, 0, 0, 0], atol=1e-12)  # at rest, the twist error is -xi_d


def test_kinematic_law_converges_through_the_computed_torque_loop(arm: ManipulatorDynamics) -> None:
    x0 = arm.from_joints(Q0)
    ref = ConstantPose(tuple(franka_panda().fkm(Q0 + np.array([0.3, -0.2, 0.2, 0.3, 0.1, -0.2, 0.3]))))
    sol = simulate(arm, HybridHysteresis(k1=3.0, k2=3.0, delta=0.4), x0, 4.0, period=0.001, reference=ref)
    assert abs(sol.error[-1, 0]) > 1 - 1e-6
    assert np.isfinite(sol.summary.convergence_time)


def test_pickles_to_an_equal_plant(arm: ManipulatorDynamics) -> None:
    plant = ManipulatorDynamics(input="wrench", k_posture=4.0)
    copy = pickle.loads(pickle.dumps(plant))
    assert copy == plant
    x0 = plant.from_joints(Q0 + 0.1)
    assert np.array_equal(copy.step(x0, np.ones(6), 0.001), plant.step(x0, np.ones(6), 0.001))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda a: a.check_state(np.zeros(7)), r"shape \(\.\.\., 14\)"),
        (
            lambda a: a.from_joints(Q0 + np.array([0, 0, 0, 2.5, 0, 0, 0])),
            r"q4 = 0\.1438.* outside \[-3\.07.*, -0\.0698",
        ),
        (lambda a: a.from_joints(Q0, np.full(7, 5.0)), "velocity limits"),
        (lambda a: a.from_joints(np.full(7, np.nan)), "finite"),
        (lambda a: a.step(a.from_joints(Q0), np.zeros(6), 0.0), "period > 0"),
        (lambda a: ManipulatorDynamics(k_v=900.0).step(a.from_joints(Q0), np.zeros(6), 0.002), r"k_v \* period"),
        (lambda a: ManipulatorDynamics(k_v=-1.0), "k_v"),
        (lambda a: ManipulatorDynamics(k_v=1e5), "k_v"),
        (lambda a: ManipulatorDynamics(robot="comau_smart_six"), "robot"),
        (lambda a: a.with_input("joint_velocities"), "takes one of"),
    ],
)
def test_bad_input_is_named(arm: ManipulatorDynamics, call, match) -> None:
    with pytest.raises(ValueError, match=match):
        call(arm)


def test_hosted_backend_refuses_other_plants() -> None:
    from dqhybrid.systems import RigidBodyDynamics

    with pytest.raises(ValueError, match="backend='hosted'"):
        simulate(
            RigidBodyDynamics(),
            HybridPoseWrench(c=1, k_p=1, k_omega=1, k_v=1, delta=0.4),
            np.r_[np.eye(8)[0], np.zeros(6)],
            0.01,
            period=0.001,
            backend="hosted",
        )


def test_task_space_inverse_dynamics_makes_the_hand_a_unit_rigid_body() -> None:
    """Under a wrench law the hand's pose error moves as RigidBodyDynamics(m = 1, J = I) under that law."""
    from dqhybrid.systems import RigidBodyDynamics

    plant = ManipulatorDynamics(input="wrench")
    x0 = plant.from_joints(Q0)
    xd = franka_panda().fkm(Q0 + np.array([0.2, -0.1, 0.15, 0.2, 0.1, -0.2, 0.3]))
    ref = ConstantPose(tuple(xd))
    law = HybridPoseWrench(c=10.0, k_p=20.0, k_omega=6.0, k_v=8.0, delta=0.4)
    arm = simulate(plant, law, x0, 1.0, period=0.001, reference=ref)
    body = RigidBodyDynamics(substeps=4)
    e0 = arm.error[0, :8]
    rb = simulate(body, law, body.initial_state(e0), 1.0, period=0.001)
    gap = np.max(np.abs(arm.error[:, :8] - rb.x[:, :8]))
    assert gap < 1e-4  # MuJoCo's semi-implicit Euler against CF4, the same law on both (3e-5 measured)
    assert np.max(np.abs(arm.error[:, 8:] - rb.x[:, 8:])) < 2e-4  # the twists too
    assert np.max(np.abs(arm.error[-1, :8] - e0)) > 0.03  # and it moved


def test_pose_rate_input_is_the_pseudoinverse_law_through_the_inner_loop() -> None:
    from dqhybrid.robots import PseudoinverseControl

    plant = ManipulatorDynamics(input="pose_rate")
    x0 = plant.from_joints(Q0)
    ref = ConstantPose(tuple(-franka_panda().fkm(Q0)))  # x_d = -x_m: the pseudoinverse law moves
    sol = simulate(plant, PseudoinverseControl(k=2.0), x0, 0.5, period=0.001, reference=ref)
    assert np.max(np.abs(sol.x[-1, :7] - Q0)) > 0.05


def test_a_hosted_run_too_long_to_keep_is_refused_before_it_starts(arm: ManipulatorDynamics) -> None:
    from dqhybrid.systems.simulate import RunTooLargeError

    x0 = arm.from_joints(Q0)
    law = HybridHysteresis(k1=2.0, k2=2.0, delta=0.4)
    with pytest.raises(RunTooLargeError, match="hosted backend keeps every sample"):
        simulate(arm, law, x0, 1e5, period=0.001, save="summary", max_save_bytes=1e6)
