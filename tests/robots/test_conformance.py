"""One suite for every robot in ``dqhybrid.robots.ROBOTS``: a robot joins it by being registered.

Each ``check_*`` function below takes a built robot and a Generator and asserts
one property of the :class:`~dqhybrid.robots.Manipulator` protocol; the suite
runs every check on every registered robot, and on a 2-joint planar arm
written here from scratch (not a ``SerialManipulator``), registered for the
test and unregistered afterwards.
"""

from __future__ import annotations

import contextlib
import doctest
import importlib

import numpy as np
import pytest

from dqhybrid.algebra import mul
from dqhybrid.algebra._validation import unit_violation
from dqhybrid.params import Param
from dqhybrid.robots import (
    ROBOTS,
    Manipulator,
    SerialManipulator,
    comau_smart_six,
    declare_parameters,
    franka_panda,
    inverse_kinematics,
    kuka_lwr4,
)
from dqhybrid.robots.plant import MANIPULATOR_INPUTS, ManipulatorKinematics
from dqhybrid.robots.protocol import MANIPULATOR_ATTRIBUTES
from dqhybrid.testing import check_plant

BATCH_SHAPES = [(), (1,), (5,), (3, 1, 2)]
FD_STEP = 1e-6
FD_ATOL = 1e-7


def _joints(robot, rng, shape=()):
    return rng.uniform(-np.pi, np.pi, tuple(shape) + (robot.n_joints,))


# --- the checks -------------------------------------------------------------


def check_satisfies_the_protocol(robot, rng):
    assert isinstance(robot, Manipulator)
    for attr in MANIPULATOR_ATTRIBUTES:
        assert hasattr(robot, attr), attr
    assert isinstance(robot.name, str) and robot.name
    assert isinstance(robot.n_joints, int) and robot.n_joints >= 1


def check_shapes(robot, rng):
    n = robot.n_joints
    for shape in BATCH_SHAPES:
        q = _joints(robot, rng, shape)
        x, jac = robot.fkm_and_pose_jacobian(q)
        assert robot.fkm(q).shape == x.shape == shape + (8,)
        assert robot.pose_jacobian(q).shape == jac.shape == shape + (8, n)
        assert robot.chain_poses(q).shape == shape + (n + 2, 8)
        for out in (x, jac, robot.chain_poses(q)):
            assert out.dtype == np.float64


def check_pose_jacobian_matches_central_finite_differences(robot, rng):
    n = robot.n_joints
    q = _joints(robot, rng, (20,))
    eye = np.eye(n)
    fd = np.stack(
        [(robot.fkm(q + FD_STEP * eye[i]) - robot.fkm(q - FD_STEP * eye[i])) / (2 * FD_STEP) for i in range(n)],
        axis=-1,
    )
    np.testing.assert_allclose(robot.pose_jacobian(q), fd, atol=FD_ATOL, rtol=0)


def check_fkm_and_pose_jacobian_equals_both(robot, rng):
    q = _joints(robot, rng, (7,))
    x, jac = robot.fkm_and_pose_jacobian(q)
    np.testing.assert_array_equal(x, robot.fkm(q))
    np.testing.assert_array_equal(jac, robot.pose_jacobian(q))


def check_last_chain_pose_is_fkm(robot, rng):
    q = _joints(robot, rng, (9,))
    np.testing.assert_array_equal(robot.chain_poses(q)[..., -1, :], robot.fkm(q))


def check_batched_and_single_calls_agree_bit_for_bit(robot, rng):
    for shape in BATCH_SHAPES[1:]:
        q = _joints(robot, rng, shape)
        x, jac, chain = robot.fkm(q), robot.pose_jacobian(q), robot.chain_poses(q)
        both = robot.fkm_and_pose_jacobian(q)
        for idx in np.ndindex(shape):
            np.testing.assert_array_equal(x[idx], robot.fkm(q[idx]))
            np.testing.assert_array_equal(jac[idx], robot.pose_jacobian(q[idx]))
            np.testing.assert_array_equal(chain[idx], robot.chain_poses(q[idx]))
            np.testing.assert_array_equal(both[0][idx], x[idx])
            np.testing.assert_array_equal(both[1][idx], jac[idx])
    # a large batch (a threaded path, where a robot has one) gives the same rows
    q = _joints(robot, rng, (5000,))
    x, jac = robot.fkm_and_pose_jacobian(q)
    x_only = robot.fkm(q)
    for k in rng.choice(q.shape[0], 8, replace=False):
        np.testing.assert_array_equal(x[k], robot.fkm(q[k]))
        np.testing.assert_array_equal(x_only[k], x[k])
        np.testing.assert_array_equal(jac[k], robot.pose_jacobian(q[k]))


def check_joint_limits(robot, rng):
    n = robot.n_joints
    lower, upper = robot.lower_joint_limits, robot.upper_joint_limits
    for lim in (lower, upper):
        assert isinstance(lim, np.ndarray) and lim.shape == (n,) and lim.dtype == np.float64
        assert not lim.flags.writeable
        assert not np.any(np.isnan(lim))
    assert np.all(lower < upper)


def check_unit_outputs(robot, rng):
    q = _joints(robot, rng, (50,))
    assert np.max(unit_violation(robot.fkm(q))) <= 1e-13
    assert np.max(unit_violation(robot.chain_poses(q))) <= 1e-13


def check_check_joints(robot, rng):
    n = robot.n_joints
    q = _joints(robot, rng, (2, 3))
    got = robot.check_joints(q, "q_here")
    assert got.shape == (2, 3, n) and got.dtype == np.float64
    np.testing.assert_array_equal(got, q)
    np.testing.assert_array_equal(robot.check_joints(q.tolist()), q)
    with pytest.raises(ValueError, match="q_here"):
        robot.check_joints(np.zeros(n + 1), "q_here")
    with pytest.raises(ValueError, match="q_here"):
        robot.check_joints(np.full(n, np.nan), "q_here")
    with pytest.raises(TypeError, match="q_here"):
        robot.check_joints(["a"] * n, "q_here")
    with pytest.raises(ValueError, match="theta"):
        robot.fkm(np.zeros(n + 1))
    with pytest.raises(ValueError, match="finite"):
        robot.pose_jacobian(np.full(n, np.inf))


def check_inverse_kinematics_recovers_reachable_poses(robot, rng):
    for _ in range(3):
        pose = robot.fkm(_joints(robot, rng))
        for target in (pose, -pose):
            theta, residual = inverse_kinematics(robot, target, rng)
            assert theta.shape == (robot.n_joints,)
            assert residual <= 1e-8
            x = robot.fkm(theta)
            assert min(np.linalg.norm(x - pose), np.linalg.norm(x + pose)) == residual


CHECKS = [
    check_satisfies_the_protocol,
    check_shapes,
    check_pose_jacobian_matches_central_finite_differences,
    check_fkm_and_pose_jacobian_equals_both,
    check_last_chain_pose_is_fkm,
    check_batched_and_single_calls_agree_bit_for_bit,
    check_joint_limits,
    check_unit_outputs,
    check_check_joints,
    check_inverse_kinematics_recovers_reachable_poses,
]
CHECK_IDS = [c.__name__.removeprefix("check_") for c in CHECKS]


def _seed(name, check):
    return [ord(c) for c in f"{name}/{check.__name__}"]


# --- every registered robot ---------------------------------------------------


@pytest.mark.parametrize("check", CHECKS, ids=CHECK_IDS)
@pytest.mark.parametrize("name", list(ROBOTS))
def test_every_registered_robot_conforms(name, check):
    check(ROBOTS[name](), np.random.default_rng(_seed(name, check)))


@pytest.mark.parametrize("input_kind", MANIPULATOR_INPUTS)
@pytest.mark.parametrize("name", list(ROBOTS))
def test_every_registered_robot_is_a_conforming_kinematic_plant(name, input_kind):
    # dqhybrid.testing.check_plant: output = the pose error at moving references, batched = single steps,
    # the joint-rate step is its flow to first order (numpy only: the kinematic arm has no compiled kernels)
    plant = ManipulatorKinematics(name, input=input_kind)
    rng = np.random.default_rng(_seed(name, check_plant))
    assert check_plant(plant, rng=rng) == ["compiled kernels: none (numpy only)"]


def test_the_robot_defined_here_is_a_conforming_kinematic_plant(test_robot_name):
    plant = ManipulatorKinematics(test_robot_name)
    assert check_plant(plant, rng=np.random.default_rng(3)) == ["compiled kernels: none (numpy only)"]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_every_registered_factory_builds_without_arguments(name):
    # a factory's parameters are declared once (dqhybrid.params), each with a default
    assert all(not p.required for p in ROBOTS.schema(name)), ROBOTS.schema(name)
    robot = ROBOTS[name]()
    assert isinstance(robot, Manipulator)


def test_the_shipped_robots_are_registered_under_their_factory_names():
    assert {"comau_smart_six", "kuka_lwr4", "franka_panda"} <= set(ROBOTS)
    assert ROBOTS["comau_smart_six"] is comau_smart_six
    assert ROBOTS["kuka_lwr4"] is kuka_lwr4
    assert ROBOTS["franka_panda"] is franka_panda
    assert ROBOTS.what == "robot"
    for name in ("comau_smart_six", "kuka_lwr4", "franka_panda"):
        assert f"### `{name}`" in ROBOTS.markdown()


def test_an_unknown_robot_name_says_what_is_registered():
    with pytest.raises(KeyError, match=r"no robot named 'ur5'; expected one of \[.*'comau_smart_six'"):
        ROBOTS["ur5"]
    with pytest.raises(ValueError, match="a robot named 'kuka_lwr4' is already registered"):
        ROBOTS.register(lambda: comau_smart_six(), name="kuka_lwr4")


def test_serial_manipulator_limits_are_its_joint_limits_rows():
    panda = franka_panda()
    np.testing.assert_array_equal(panda.lower_joint_limits, panda.joint_limits[0])
    np.testing.assert_array_equal(panda.upper_joint_limits, panda.joint_limits[1])
    free = SerialManipulator.from_dh([0, 0], [0, 0], [1, 1], [0, 0])
    np.testing.assert_array_equal(free.lower_joint_limits, [-np.inf, -np.inf])
    np.testing.assert_array_equal(free.upper_joint_limits, [np.inf, np.inf])
    with pytest.raises(ValueError, match="read-only"):
        free.lower_joint_limits[0] = 0.0


@pytest.mark.parametrize(
    "module",
    ["dqhybrid.robots.protocol", "dqhybrid.robots.ik", "dqhybrid.robots.models", "dqhybrid.robots.serial"],
)
def test_docstring_examples_run(module):
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0, result


def test_something_else_is_not_a_manipulator():
    assert not isinstance(object(), Manipulator)
    assert not isinstance(np.zeros(6), Manipulator)


# --- a robot defined only here ------------------------------------------------


class PlanarTwoLink:
    """Two revolute joints about z, links ``l1``, ``l2`` along x: written with numpy only.

    ``x = rot_z(q1) trans_x(l1) rot_z(q2) trans_x(l2)``, i.e. rotation by
    ``s = q1 + q2`` about z and the tip at
    ``p = (l1 cos q1 + l2 cos s, l1 sin q1 + l2 sin s, 0)``.
    """

    name = "planar two-link arm (test)"
    n_joints = 2

    def __init__(self, l1=0.7, l2=0.4):
        self.l1, self.l2 = l1, l2
        lower = np.array([-np.pi, -2.5])
        upper = np.array([np.pi, 2.5])
        lower.setflags(write=False)
        upper.setflags(write=False)
        self.lower_joint_limits, self.upper_joint_limits = lower, upper

    def check_joints(self, theta, name="theta"):
        try:
            arr = np.asarray(theta, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"Expected {name} to be real numbers of shape (..., 2)") from exc
        if arr.ndim == 0 or arr.shape[-1] != 2:
            raise ValueError(f"Expected {name} to have shape (..., 2), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"Expected {name} to contain only finite values")
        return arr

    @staticmethod
    def _pose(angle, px, py):
        """Rotation ``angle`` about z, translation ``(px, py, 0)``: ``x = (1 + e p / 2) r``."""
        c, s = np.cos(0.5 * angle), np.sin(0.5 * angle)
        z = np.zeros_like(c)
        r = np.stack([c, z, z, s, z, z, z, z], axis=-1)
        t = np.stack([np.ones_like(c), z, z, z, z, 0.5 * px, 0.5 * py, z], axis=-1)
        return mul(t, r)

    def _parts(self, theta):
        q = self.check_joints(theta)
        q1, s = q[..., 0], q[..., 0] + q[..., 1]
        return q1, s

    def fkm(self, theta):
        q1, s = self._parts(theta)
        return self._pose(s, self.l1 * np.cos(q1) + self.l2 * np.cos(s), self.l1 * np.sin(q1) + self.l2 * np.sin(s))

    def pose_jacobian(self, theta):
        q1, s = self._parts(theta)
        px = self.l1 * np.cos(q1) + self.l2 * np.cos(s)
        py = self.l1 * np.sin(q1) + self.l2 * np.sin(s)
        c, h = np.cos(0.5 * s), np.sin(0.5 * s)
        z = np.zeros_like(c)
        r = np.stack([c, z, z, h, z, z, z, z], axis=-1)
        dr = np.stack([-0.5 * h, z, z, 0.5 * c, z, z, z, z], axis=-1)  # d r / d q_i, both joints
        t = np.stack([np.ones_like(c), z, z, z, z, 0.5 * px, 0.5 * py, z], axis=-1)
        cols = []
        for dpx, dpy in ((-py, px), (-self.l2 * np.sin(s), self.l2 * np.cos(s))):
            dt = np.stack([z, z, z, z, z, 0.5 * dpx, 0.5 * dpy, z], axis=-1)
            cols.append(mul(dt, r) + mul(t, dr))
        return np.stack(cols, axis=-1)

    def fkm_and_pose_jacobian(self, theta):
        return self.fkm(theta), self.pose_jacobian(theta)

    def chain_poses(self, theta):
        q1, s = self._parts(theta)
        base = self._pose(np.zeros_like(q1), 0.0 * q1, 0.0 * q1)
        link1 = self._pose(q1, self.l1 * np.cos(q1), self.l1 * np.sin(q1))
        tip = self.fkm(theta)
        return np.stack([base, link1, tip, tip], axis=-2)


@declare_parameters(
    Param(name="l1", gt=0, unit="m", default=0.7, doc="first link length"),
    Param(name="l2", gt=0, unit="m", default=0.4, doc="second link length"),
)
def planar_two_link(l1=0.7, l2=0.4) -> PlanarTwoLink:
    """A 2-joint planar arm defined in the test file only."""
    return PlanarTwoLink(l1, l2)


TEST_ROBOT = "test_planar_two_link"


@contextlib.contextmanager
def _registered(factory, name):
    ROBOTS.register(factory, name=name)
    try:
        yield name
    finally:
        ROBOTS.unregister(name)


@pytest.fixture
def test_robot_name():
    assert TEST_ROBOT not in ROBOTS
    with _registered(planar_two_link, TEST_ROBOT) as name:
        yield name
    assert TEST_ROBOT not in ROBOTS


@pytest.mark.parametrize("check", CHECKS, ids=CHECK_IDS)
def test_a_robot_defined_in_a_test_registers_and_conforms(test_robot_name, check):
    assert test_robot_name in ROBOTS and ROBOTS[test_robot_name] is planar_two_link
    check(ROBOTS[test_robot_name](), np.random.default_rng(_seed(test_robot_name, check)))


def test_the_test_robot_is_unregistered_afterwards():
    before = list(ROBOTS)
    with _registered(planar_two_link, TEST_ROBOT):
        assert list(ROBOTS) == before + [TEST_ROBOT]
    assert list(ROBOTS) == before and TEST_ROBOT not in ROBOTS
    with pytest.raises(KeyError, match="no robot named"):
        ROBOTS[TEST_ROBOT]


def test_the_planar_arm_is_what_it_says():
    # the toy's own numbers, so that its conformance means something
    robot = planar_two_link()
    x = robot.fkm([np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(x, [1, 0, 0, 0, 0, 0.2, 0.35, 0], atol=1e-15)


def test_the_test_robot_declares_its_parameters_once(test_robot_name):
    name = test_robot_name
    assert [(p.name, p.default, p.unit) for p in ROBOTS.schema(name)] == [("l1", 0.7, "m"), ("l2", 0.4, "m")]
    assert "| `l1` | real > 0 | m | `0.7` | first link length |" in ROBOTS.markdown()
    robot = ROBOTS[name](l1=1, l2=0.25)
    assert (robot.l1, robot.l2) == (1.0, 0.25) and isinstance(robot.l1, float)
    np.testing.assert_allclose(robot.fkm([0.0, 0.0])[5], 0.5 * 1.25, atol=1e-15)
    with pytest.raises(ValueError, match=r"Expected l1 > 0 and finite, got -1.0"):
        ROBOTS[name](l1=-1.0)
    with pytest.raises(TypeError, match=r"got unknown parameter\(s\) \['l3'\]; expected some of \['l1', 'l2'\]"):
        ROBOTS[name](l3=1.0)
    with pytest.raises(TypeError, match="positional"):
        ROBOTS[name](1.0)

    # the same declaration validates a file's table and builds from it
    def fail(key, value, expected):
        raise ValueError(f"{key} = {value!r}: expected {expected}")

    values = ROBOTS.check_table(name, {"l1": 0.5}, "plant.robot", fail)
    assert ROBOTS.build(name, values).l1 == 0.5
    with pytest.raises(ValueError, match=r"plant.robot.l2 = -2: expected a number > 0"):
        ROBOTS.check_table(name, {"l2": -2}, "plant.robot", fail)


def test_declare_parameters_rejects_bad_declarations():
    with pytest.raises(ValueError, match="with a name and a default"):
        declare_parameters(Param(name="l1", gt=0))
    with pytest.raises(ValueError, match="with a name and a default"):
        declare_parameters(Param(default=1.0))
    with pytest.raises(TypeError, match="Expected dqhybrid.params.Param declarations, got str"):
        declare_parameters("l1")
    with pytest.raises(TypeError, match=r"arm\(\) declares \['l2'\] but takes no such parameter"):

        @declare_parameters(Param(name="l2", default=1.0))
        def arm(l1=1.0):
            return PlanarTwoLink(l1)
