"""SerialManipulator: fkm against independent 4x4 products, Jacobian against finite
differences and DQ Robotics, batching, joint limits and input errors."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.algebra import as_matrix, from_matrix, mul
from dqhybrid.robots import PARALLEL_MIN_BATCH, SerialManipulator, comau_smart_six
from dqhybrid.robots import serial as serial_module
from dqhybrid.testing import assert_dq_close, random_unit_dual_quaternions

# --- independent reference: homogeneous 4x4 matrices built with numpy only ---


def _rot_z(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rot_x(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def _reference_matrix(table, types, convention, base_m, eff_m, q):
    m = base_m.copy()
    for i in range(table.shape[1]):
        theta, d, a, alpha = table[:, i]
        if types[i] == "revolute":
            theta = theta + q[i]
        else:
            d = d + q[i]
        if convention == "standard":
            m = m @ _rot_z(theta) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot_x(alpha)
        else:
            m = m @ _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(theta) @ _trans(0, 0, d)
    return m @ eff_m


def _random_robot(rng, n, convention, prismatic=True):
    table = np.stack(
        [
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-np.pi, np.pi, n),
        ]
    )
    types = ["prismatic" if (prismatic and rng.random() < 0.3) else "revolute" for _ in range(n)]
    base = random_unit_dual_quaternions(rng, translation_scale=0.3)
    eff = random_unit_dual_quaternions(rng, translation_scale=0.3)
    robot = SerialManipulator.from_dh(*table, types, convention=convention, base=base, effector=eff)
    return robot, table, types


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_fkm_equals_product_of_homogeneous_matrices(convention):
    rng = np.random.default_rng(20170128)
    for n in (1, 3, 6, 7):
        robot, table, types = _random_robot(rng, n, convention)
        base_m, eff_m = as_matrix(robot.base), as_matrix(robot.effector)
        q = rng.uniform(-np.pi, np.pi, (50, n))
        got = as_matrix(robot.fkm(q))
        want = np.stack([_reference_matrix(table, types, convention, base_m, eff_m, qk) for qk in q])
        np.testing.assert_allclose(got, want, atol=1e-12, rtol=0)
        # and the unit constraint holds to rounding
        x = robot.fkm(q)
        np.testing.assert_allclose(np.sum(x[:, :4] ** 2, -1), 1.0, atol=1e-14)
        np.testing.assert_allclose(np.sum(x[:, :4] * x[:, 4:], -1), 0.0, atol=1e-14)


def test_comau_fkm_at_zero_has_the_known_translation():
    x = comau_smart_six().fkm(np.zeros(6))
    np.testing.assert_allclose(as_matrix(x)[:3, 3], [0.02, 0.0, 1.78207], atol=1e-12)


def test_upto_and_chain_poses_are_the_partial_products():
    rng = np.random.default_rng(5)
    robot, table, types = _random_robot(rng, 5, "modified")
    q = rng.uniform(-np.pi, np.pi, (4, 5))
    chain = robot.chain_poses(q)
    assert chain.shape == (4, 7, 8)
    assert_dq_close(chain[:, 0], np.broadcast_to(robot.base, (4, 8)), atol=0)
    assert_dq_close(robot.fkm(q, upto=0), chain[:, 0], atol=0)
    for k in range(1, 5):
        assert_dq_close(robot.fkm(q, upto=k), chain[:, k], atol=1e-15)
    assert_dq_close(robot.fkm(q, upto=5), robot.fkm(q), atol=1e-15)  # effector applied at n
    assert_dq_close(mul(chain[:, 5], robot.effector), chain[:, 6], atol=1e-15)
    assert_dq_close(chain[:, 6], robot.fkm(q), atol=1e-15)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_pose_jacobian_matches_central_finite_differences(convention):
    rng = np.random.default_rng(77)
    h = 1e-6
    for n in (2, 6, 7):
        robot, _, _ = _random_robot(rng, n, convention)
        q = rng.uniform(-np.pi, np.pi, (20, n))
        jac = robot.pose_jacobian(q)
        eye = np.eye(n)
        fd = np.stack([(robot.fkm(q + h * eye[i]) - robot.fkm(q - h * eye[i])) / (2 * h) for i in range(n)], -1)
        np.testing.assert_allclose(jac, fd, atol=1e-7, rtol=0)


def test_fkm_and_pose_jacobian_agree_with_the_separate_calls():
    rng = np.random.default_rng(3)
    robot, _, _ = _random_robot(rng, 6, "standard")
    q = rng.uniform(-3, 3, (7, 6))
    x, jac = robot.fkm_and_pose_jacobian(q)
    np.testing.assert_array_equal(x, robot.fkm(q))
    np.testing.assert_array_equal(jac, robot.pose_jacobian(q))


@pytest.mark.parametrize("shape", [(), (1,), (5,), (3, 1, 2)])
def test_batched_calls_equal_per_configuration_calls(shape):
    robot = comau_smart_six()
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, shape + (6,))
    x = robot.fkm(q)
    jac = robot.pose_jacobian(q)
    chain = robot.chain_poses(q)
    assert x.shape == shape + (8,)
    assert jac.shape == shape + (8, 6)
    assert chain.shape == shape + (8, 8)
    for idx in np.ndindex(shape):
        np.testing.assert_array_equal(x[idx], robot.fkm(q[idx]))
        np.testing.assert_array_equal(jac[idx], robot.pose_jacobian(q[idx]))
        np.testing.assert_array_equal(chain[idx], robot.chain_poses(q[idx]))


def test_parallel_path_gives_the_serial_results():
    robot = comau_smart_six()
    rng = np.random.default_rng(12)
    q = rng.uniform(-np.pi, np.pi, (PARALLEL_MIN_BATCH + 3, 6))
    x, jac = robot.fkm_and_pose_jacobian(q)  # parallel kernel
    x_fk = robot.fkm(q)
    for k in rng.choice(q.shape[0], 16, replace=False):  # serial kernel, one row
        xk, jk = robot.fkm_and_pose_jacobian(q[k])
        np.testing.assert_array_equal(x[k], xk)
        np.testing.assert_array_equal(jac[k], jk)
        np.testing.assert_array_equal(x_fk[k], robot.fkm(q[k]))


def test_parallel_lock_held_falls_back_to_serial():
    robot = comau_smart_six()
    q = np.random.default_rng(13).uniform(-3, 3, (PARALLEL_MIN_BATCH, 6))
    want = robot.fkm(q)
    with serial_module._PARALLEL_LOCK:  # another thread "holds" the pool
        got = robot.fkm(q)
    np.testing.assert_array_equal(got, want)


def test_prismatic_joint_translates_along_its_axis():
    robot = SerialManipulator.from_dh([0.3], [0.1], [0.2], [0.4], ["prismatic"])
    p0 = as_matrix(robot.fkm([0.0]))
    p1 = as_matrix(robot.fkm([0.25]))
    np.testing.assert_allclose(p1[:3, :3], p0[:3, :3], atol=1e-15)
    np.testing.assert_allclose(p1[:3, 3] - p0[:3, 3], [0, 0, 0.25], atol=1e-15)
    # J of a prismatic joint has a zero primary part
    np.testing.assert_array_equal(robot.pose_jacobian([0.7])[:4], 0.0)


def test_from_dh_table_with_type_row_and_dh_table_round_trip():
    table = np.array([[0.1, 0.2], [0.3, 0.0], [0.0, 0.5], [0.0, 1.0], [1, 0]])
    robot = SerialManipulator.from_dh_table(table, convention="modified")
    assert robot.joint_types == ("prismatic", "revolute")
    np.testing.assert_array_equal(robot.dh_table, table)
    assert robot.n_joints == 2
    again = SerialManipulator.from_dh_table(robot.dh_table, convention="modified")
    np.testing.assert_array_equal(again.fkm([0.2, 0.3]), robot.fkm([0.2, 0.3]))


def test_fields_are_read_only():
    robot = comau_smart_six()
    with pytest.raises(ValueError, match="read-only"):
        robot.d[0] = 1.0
    with pytest.raises(AttributeError, match="cannot assign"):
        robot.name = "x"


def test_joint_limits():
    limits = [[-1.0, -2.0], [1.0, 0.5]]
    robot = SerialManipulator.from_dh([0, 0], [0, 0], [1, 1], [0, 0], joint_limits=limits)
    q = np.array([[0.0, 0.0], [1.5, 0.0], [0.0, 0.6], [1.0, -2.0]])
    np.testing.assert_array_equal(robot.within_joint_limits(q), [True, False, False, True])
    np.testing.assert_array_equal(robot.within_joint_limits(q, atol=0.6), [True, True, True, True])
    np.testing.assert_array_equal(robot.clip_to_joint_limits(q)[1:3], [[1.0, 0.0], [0.0, 0.5]])
    robot.check_joint_limits(q[0])
    with pytest.raises(ValueError, match=r"outside \[-2, 0.5\] of joint 1"):
        robot.check_joint_limits(q[2])
    free = SerialManipulator.from_dh([0], [0], [1], [0])
    assert free.joint_limits is None
    assert free.within_joint_limits(np.zeros((3, 1))).all()
    np.testing.assert_array_equal(free.clip_to_joint_limits([[5.0]]), [[5.0]])


# --- errors ----------------------------------------------------------------


def test_bad_joint_values_raise():
    robot = comau_smart_six()
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\) for 6 joints, got \(5,\)"):
        robot.fkm(np.zeros(5))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\) for 6 joints, got \(\)"):
        robot.pose_jacobian(0.0)
    with pytest.raises(ValueError, match="finite"):
        robot.fkm([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        robot.pose_jacobian([0, 0, np.inf, 0, 0, 0])
    with pytest.raises(TypeError, match="real numbers"):
        robot.fkm(["a"] * 6)
    with pytest.raises(ValueError, match=r"upto to be an int in \[0, 6\], got 7"):
        robot.fkm(np.zeros(6), upto=7)
    with pytest.raises(ValueError, match="upto to be an int"):
        robot.fkm(np.zeros(6), upto=2.0)


def test_bad_tables_raise():
    with pytest.raises(ValueError, match=r"d to have shape \(2,\), got \(3,\)"):
        SerialManipulator.from_dh([0, 0], [0, 0, 0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="convention to be 'standard' or 'modified'"):
        SerialManipulator.from_dh([0], [0], [0], [0], convention="craig")
    with pytest.raises(ValueError, match=r"joint_types\[1\] to be 'revolute', 'prismatic', 0 or 1"):
        SerialManipulator.from_dh([0, 0], [0, 0], [0, 0], [0, 0], ["revolute", "spherical"])
    with pytest.raises(ValueError, match="joint_types to have 2 entries"):
        SerialManipulator.from_dh([0, 0], [0, 0], [0, 0], [0, 0], ["revolute"])
    with pytest.raises(TypeError, match="the string 'revolute'"):
        SerialManipulator.from_dh([0], [0], [0], [0], "revolute")
    with pytest.raises(ValueError, match="at least one joint"):
        SerialManipulator.from_dh([], [], [], [])
    with pytest.raises(ValueError, match="alpha to contain only finite"):
        SerialManipulator.from_dh([0], [0], [0], [np.nan])
    with pytest.raises(ValueError, match=r"table to have shape \(4, n\) or \(5, n\), got \(3, 2\)"):
        SerialManipulator.from_dh_table(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="effector to be unit dual quaternion"):
        SerialManipulator.from_dh([0], [0], [0], [0], effector=[2, 0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"base to have shape \(8,\), got \(2, 8\)"):
        SerialManipulator.from_dh([0], [0], [0], [0], base=np.tile([1.0, 0, 0, 0, 0, 0, 0, 0], (2, 1)))
    with pytest.raises(ValueError, match=r"joint_limits to have shape \(2, 1\)"):
        SerialManipulator.from_dh([0], [0], [0], [0], joint_limits=[0, 1])
    with pytest.raises(ValueError, match="lower <= upper, got lower 1.0 > upper 0.0 at joint 0"):
        SerialManipulator.from_dh([0], [0], [0], [0], joint_limits=[[1.0], [0.0]])
    with pytest.raises(TypeError, match="name to be a str"):
        SerialManipulator.from_dh([0], [0], [0], [0], name=3)


# --- DQ Robotics as an oracle (test-only dependency) ------------------------


def _oracle(robot):
    dqr = pytest.importorskip("dqrobotics")
    from dqrobotics.robot_modeling import DQ_SerialManipulatorDH, DQ_SerialManipulatorMDH

    cls = DQ_SerialManipulatorMDH if robot.convention == "modified" else DQ_SerialManipulatorDH
    oracle = cls(robot.dh_table)
    oracle.set_reference_frame(dqr.DQ(robot.base.tolist()))
    oracle.set_base_frame(dqr.DQ(robot.base.tolist()))
    oracle.set_effector(dqr.DQ(robot.effector.tolist()))
    return oracle


def _compare_with_oracle(robot, oracle, rng, n_configs=100):
    from dqrobotics import vec8

    q = rng.uniform(-np.pi, np.pi, (n_configs, robot.n_joints))
    x, jac = robot.fkm_and_pose_jacobian(q)
    want_x = np.stack([vec8(oracle.fkm(qk)) for qk in q])
    want_j = np.stack([np.asarray(oracle.pose_jacobian(qk)) for qk in q])
    np.testing.assert_allclose(x, want_x, atol=1e-12, rtol=0)
    np.testing.assert_allclose(jac, want_j, atol=1e-12, rtol=0)


def test_comau_against_dqrobotics_mdh():
    robot = comau_smart_six()
    _compare_with_oracle(robot, _oracle(robot), np.random.default_rng(2017), n_configs=200)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_random_robots_against_dqrobotics(convention):
    rng = np.random.default_rng(42 if convention == "standard" else 43)
    for n in (1, 4, 7):
        robot, _, _ = _random_robot(rng, n, convention, prismatic=True)
        _compare_with_oracle(robot, _oracle(robot), rng, n_configs=100)


def test_from_matrix_base_round_trip_in_fkm():
    # a base given as a homogeneous matrix gives the same chain, moved
    rng = np.random.default_rng(8)
    robot, table, types = _random_robot(rng, 3, "standard")
    shift = from_matrix(_rot_z(0.3) @ _trans(0.1, -0.2, 0.3))
    moved = SerialManipulator.from_dh(*table, types, base=mul(shift, robot.base), effector=robot.effector)
    q = rng.uniform(-3, 3, (5, 3))
    assert_dq_close(moved.fkm(q), mul(shift, robot.fkm(q)), atol=1e-14, up_to_sign=False)


def test_half_angle_cos_sin_matches_libm_to_an_ulp():
    rng = np.random.default_rng(99)
    quarter = np.pi / 2 * np.arange(-40, 41)  # quadrant boundaries of theta/2
    theta = np.concatenate(
        [
            rng.uniform(-4 * np.pi, 4 * np.pi, 20000),
            rng.uniform(-1e5, 1e5, 2000),
            2 * quarter,
            np.nextafter(2 * quarter, np.inf),
            [0.0, -0.0, 1e-300, 3e6, -7.5e12],  # the last two use the libm fallback
        ]
    )
    c = np.empty_like(theta)
    s = np.empty_like(theta)
    serial_module._half_angle_cos_sin(theta, c, s)
    np.testing.assert_allclose(c, np.cos(theta / 2), atol=2.3e-16, rtol=0)
    np.testing.assert_allclose(s, np.sin(theta / 2), atol=2.3e-16, rtol=0)
