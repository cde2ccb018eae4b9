"""Manipulator pose control with the three laws (the paper's experiments 5 and 6)."""

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import Discontinuous, EtaGaussian, HybridHysteresis
from dqhybrid.robots import ManipulatorKinematics, comau_smart_six
from dqhybrid.robots.control import PseudoinverseControl, damped_pseudoinverse, manipulator_metrics
from dqhybrid.systems import ConstantPose, simulate

ROBOT = comau_smart_six()


def simulate_manipulator(
    robot, controller, theta0, desired_pose, horizon, period, *, measurement=None, seed=None, damping=1e-3
):
    """The manipulator loop: the kinematic plant of the Comau (``robot``) driven towards ``desired_pose``."""
    assert robot is ROBOT
    # DQ Robotics' model without the datasheet's limits: these tests start anywhere in [-1, 1]^6
    plant = ManipulatorKinematics("comau_smart_six", damping, controller.output_kind, joint_limits="none")
    return simulate(
        plant,
        controller,
        theta0,
        horizon,
        period=period,
        measurement=measurement,
        reference=ConstantPose(tuple(desired_pose)),
        seed=seed,
    )


@pytest.fixture(scope="module")
def theta0():
    return np.random.default_rng(3).uniform(-1.0, 1.0, 6)


@pytest.mark.parametrize(
    "controller", [HybridHysteresis(5.0, 5.0, 0.1), Discontinuous(5.0)], ids=lambda c: type(c).__name__
)
def test_hybrid_and_discontinuous_hold_still_when_xd_is_minus_xm(controller, theta0):
    run = simulate_manipulator(ROBOT, controller, theta0, -ROBOT.fkm(theta0), 5.0, 0.01)
    m = manipulator_metrics(run)
    assert m["joint_total_motion"] <= 1e-9
    assert m["ee_rotation_travelled"] <= 1e-9
    assert m["final_eta"] == pytest.approx(-1.0, abs=1e-12)


def test_continuous_law_unwinds_through_a_full_turn(theta0):
    run = simulate_manipulator(ROBOT, PseudoinverseControl(5.0), theta0, -ROBOT.fkm(theta0), 5.0, 0.01)
    m = manipulator_metrics(run)
    assert m["joint_total_motion"] > 1.0
    assert m["max_joint_excursion"] > 1.0
    # the end effector turns about 2 pi (a full, needless turn) and ends at +1
    assert 2 * np.pi - 0.3 <= m["ee_rotation_travelled"] <= 1.5 * 2 * np.pi
    assert m["final_eta"] == pytest.approx(1.0, abs=1e-6)


# Experiment 6's poses: x0 is reached by joint-space motion, the goal is printed.
X_GOAL = A.normalize(np.array([0.0, 0.707, 0.707, 0.0, 0.28, -0.38, 0.38, 0.28]))


@pytest.mark.parametrize(
    "controller",
    [HybridHysteresis(2.0, 2.0, 0.1), Discontinuous(2.0), PseudoinverseControl(2.0)],
    ids=lambda c: type(c).__name__,
)
def test_each_law_reaches_a_goal_pose(controller):
    theta0 = np.array([0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0])
    goal = ROBOT.fkm(np.array([np.pi / 2, 0.2, -np.pi / 2 + 0.3, 0.1, np.pi / 2, 0.4]))
    run = simulate_manipulator(ROBOT, controller, theta0, goal, 8.0, 0.01)
    m = manipulator_metrics(run)
    assert m["final_rotation_error"] < 1e-3 and m["final_translation_error"] < 1e-3
    A_close = np.minimum(np.abs(run.pose[-1] - goal).max(), np.abs(run.pose[-1] + goal).max())
    assert A_close < 1e-3


def test_damping_keeps_joint_rates_finite_at_a_singularity():
    # theta5 = 0 aligns the wrist axes 4 and 6: a wrist singularity of the SMART SiX.
    theta_s = np.array([0.3, 0.1, -np.pi / 2, 0.5, 0.0, -0.2])
    J = ROBOT.pose_jacobian(theta_s)
    sv = np.linalg.svd(J, compute_uv=False)
    assert sv[-1] < 1e-9 * sv[0]  # truly singular
    v = np.random.default_rng(0).standard_normal(8)
    for lam in (1e-3, 1e-2, 1e-1):
        qd = damped_pseudoinverse(J, lam) @ v
        assert np.all(np.isfinite(qd))
        assert np.linalg.norm(qd) <= np.linalg.norm(v) / (2 * lam) + 1e-12
    goal = A.mul(ROBOT.fkm(theta_s), A.exp(A.from_vec6([0.0, 0.2, 0.0, 0.01, 0.0, 0.0])))
    run = simulate_manipulator(ROBOT, HybridHysteresis(1.0, 1.0, 0.1), theta_s, goal, 1.0, 0.01, damping=1e-2)
    theta_dot = np.diff(run.x, axis=0) / 0.01
    assert np.all(np.isfinite(theta_dot))
    assert np.max(np.abs(theta_dot)) <= 1.0 / (2 * 1e-2) * 2.0


def test_noisy_runs_are_reproducible_and_discontinuous_switches_more():
    theta0 = np.array([0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0])
    # a goal rotated by ~pi about an axis: eta of the error starts near 0
    goal = A.mul(ROBOT.fkm(theta0), A.exp(A.from_vec6([0.0, 0.0, 0.5 * (np.pi - 0.02), 0.0, 0.0, 0.0])))
    noise = EtaGaussian(0.09)
    runs = {}
    for c in (HybridHysteresis(0.05, 0.05, 0.3), Discontinuous(0.05)):
        a = simulate_manipulator(ROBOT, c, theta0, goal, 4.0, 0.01, measurement=noise, seed=1)
        b = simulate_manipulator(ROBOT, c, theta0, goal, 4.0, 0.01, measurement=noise, seed=1)
        np.testing.assert_array_equal(a.x, b.x)
        runs[type(c).__name__] = a.n_switches
    assert runs["Discontinuous"] > 5 * max(runs["HybridHysteresis"], 1)


def test_bad_arguments(theta0):
    xd = ROBOT.fkm(theta0)
    with pytest.raises(ValueError, match="period > 0"):
        simulate_manipulator(ROBOT, Discontinuous(1.0), theta0, xd, 1.0, 0.0)
    with pytest.raises(ValueError, match="damping >= 0"):
        simulate_manipulator(ROBOT, Discontinuous(1.0), theta0, xd, 1.0, 0.1, damping=-1.0)
    with pytest.raises(TypeError, match="Expected controller to follow the controller protocol"):
        simulate(ManipulatorKinematics(), "hybrid", theta0, 1.0, period=0.1)
    with pytest.raises(ValueError, match="unit dual quaternion"):
        simulate_manipulator(ROBOT, Discontinuous(1.0), theta0, 2 * xd, 1.0, 0.1)
    with pytest.raises(ValueError, match="k > 0"):
        PseudoinverseControl(0.0)
