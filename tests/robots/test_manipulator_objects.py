"""The arm plants take a Manipulator object as well as a registered robot's name (issue 22, 5)."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.control import HybridHysteresis
from dqhybrid.robots import ROBOTS, ManipulatorDynamics, ManipulatorKinematics, SerialManipulator, franka_panda
from dqhybrid.systems import ConstantPose, simulate


def test_a_manipulator_object_runs_as_its_registered_name():
    theta0 = np.array([0.1, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])
    goal = ConstantPose(tuple(franka_panda().fkm(theta0 + 0.05)))
    law = HybridHysteresis(1.0, 1.0, 0.3)
    runs = [
        simulate(ManipulatorKinematics(robot), law, theta0, 0.5, period=0.01, reference=goal, backend="numpy")
        for robot in ("franka_panda", franka_panda())
    ]
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].u, runs[1].u)


def test_a_users_own_arm_is_a_plant():
    two = SerialManipulator.from_dh([0.0, 0.0], [0.0, 0.0], [0.5, 0.4], [0.0, 0.0], name="planar two-link")
    arm = ManipulatorKinematics(two, damping=0.01)
    assert arm.model is two and arm.n_state == 2 and arm.robot_name == "planar two-link"
    assert "planar two-link" in repr(arm) and len(repr(arm)) < 200  # named, not its whole table
    rates = arm.with_input("joint_velocities")
    assert rates.model is two
    assert np.array_equal(rates.step(np.zeros(2), np.array([1.0, 0.0]), 0.1), [0.1, 0.0])
    assert arm.step(np.zeros(2), np.zeros(6), 0.1).shape == (2,)


def test_the_torque_level_takes_the_panda_object_and_refuses_an_arm_without_a_urdf():
    plant = ManipulatorDynamics(franka_panda(), k_v=40.0)
    assert plant.robot == "franka_panda" and plant.k_v == 40.0 and plant == ManipulatorDynamics(k_v=40.0)
    with pytest.raises(
        ValueError, match=r"needs its masses, inertias and torque limits; got a SerialManipulator 'KUKA LWR 4'"
    ) as info:
        ManipulatorDynamics(ROBOTS["kuka_lwr4"]())
    assert "\n" not in str(info.value) and "array(" not in str(info.value)


def test_a_bad_robot_name_does_not_repr_a_big_object():
    with pytest.raises(TypeError) as info:
        ManipulatorKinematics(object())
    assert str(info.value).endswith("got a object") and "\n" not in str(info.value)
