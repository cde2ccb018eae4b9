"""The shipped arm models: known values and agreement with DQ Robotics' own models."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.algebra import as_matrix
from dqhybrid.robots import comau_smart_six, franka_panda, kuka_lwr4, models


def test_model_shapes_and_conventions():
    comau, lwr, panda = comau_smart_six(), kuka_lwr4(), franka_panda()
    assert (comau.n_joints, comau.convention) == (6, "modified")
    assert (lwr.n_joints, lwr.convention) == (7, "standard")
    assert (panda.n_joints, panda.convention) == (7, "modified")
    for robot in (comau, lwr, panda):
        assert set(robot.joint_types) == {"revolute"}
    np.testing.assert_array_equal(comau.effector, [0, 0, -1, 0, 0, 0, 0, 0])
    # the datasheets' limits (DQ Robotics gives none): Comau's axis strokes, the LWR 4+'s +-170/+-120 degrees
    np.testing.assert_allclose(
        np.rad2deg(comau.joint_limits), [[-170, -85, -170, -210, -130, -2700], [170, 155, 0, 210, 130, 2700]]
    )
    np.testing.assert_allclose(np.rad2deg(lwr.joint_limits), [[-170, -120] * 3 + [-170], [170, 120] * 3 + [170]])
    assert not comau.joint_limits.flags.writeable and not lwr.joint_limits.flags.writeable
    # the DQ Robotics example's start (Comau's home, forearm horizontal) is within them; degrees are not
    assert comau.within_joint_limits([0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0])
    assert not comau.within_joint_limits(np.rad2deg([0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0]))
    assert not lwr.within_joint_limits(np.full(7, 30.0))
    assert panda.joint_limits.shape == (2, 7)


def test_comau_known_translation_at_zero():
    m = as_matrix(comau_smart_six().fkm(np.zeros(6)))
    np.testing.assert_allclose(m[:3, 3], [0.02, 0.0, 1.78207], atol=1e-12)


def test_constants_are_read_only():
    with pytest.raises(ValueError, match="read-only"):
        models.COMAU_SMART_SIX_MDH[0, 0] = 1.0


def test_kuka_lwr4_straight_up_at_zero():
    # Standard DH with a = 0: at zero the arm is a vertical column of height
    # 0.310 + 0.4 + 0.39 m.
    np.testing.assert_allclose(as_matrix(kuka_lwr4().fkm(np.zeros(7)))[:3, 3], [0, 0, 1.1], atol=1e-12)


def test_panda_at_zero_matches_franka_geometry():
    # Franka's documented zero pose: flange at x = 0.088 (+ 0.0413 base offset), z = 0.333 + 0.316 + 0.384 - 0.107.
    p = as_matrix(franka_panda().fkm(np.zeros(7)))[:3, 3]
    np.testing.assert_allclose(p, [0.088 + 0.0413, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-12)


def _compare(robot, oracle, rng, n=100):
    from dqrobotics import vec8

    q = rng.uniform(-np.pi, np.pi, (n, robot.n_joints))
    x, jac = robot.fkm_and_pose_jacobian(q)
    np.testing.assert_allclose(x, np.stack([vec8(oracle.fkm(qk)) for qk in q]), atol=1e-12, rtol=0)
    np.testing.assert_allclose(jac, np.stack([np.asarray(oracle.pose_jacobian(qk)) for qk in q]), atol=1e-12, rtol=0)


def test_kuka_lwr4_equals_dqrobotics_model():
    pytest.importorskip("dqrobotics")
    from dqrobotics.robots import KukaLw4Robot

    _compare(kuka_lwr4(), KukaLw4Robot.kinematics(), np.random.default_rng(4))


def test_franka_panda_equals_dqrobotics_model():
    pytest.importorskip("dqrobotics")
    from dqrobotics.robots import FrankaEmikaPandaRobot

    oracle = FrankaEmikaPandaRobot.kinematics()
    _compare(franka_panda(), oracle, np.random.default_rng(5))
    np.testing.assert_array_equal(franka_panda().joint_limits[0], oracle.get_lower_q_limit())
    np.testing.assert_array_equal(franka_panda().joint_limits[1], oracle.get_upper_q_limit())


def test_comau_equals_dqrobotics_mdh_built_from_the_table():
    # dqrobotics' ComauSmartSixRobot.kinematics() raises in current releases
    # (its table is MDH fed to the DH class), so build the MDH class from our table.
    dqr = pytest.importorskip("dqrobotics")
    from dqrobotics.robot_modeling import DQ_SerialManipulatorMDH

    robot = comau_smart_six()
    table = np.vstack([models.COMAU_SMART_SIX_MDH, np.zeros((1, 6))])
    oracle = DQ_SerialManipulatorMDH(table)
    oracle.set_effector(dqr.DQ([0.0, 0.0, -1.0, 0.0]))
    _compare(robot, oracle, np.random.default_rng(6))
