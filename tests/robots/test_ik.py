"""inverse_kinematics: reachable poses recovered for every registered robot, -pose the same pose,
reproducible for a seed, a pose out of reach answered with a large residual, input errors."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.algebra import from_rotation_translation, quat_from_axis_angle
from dqhybrid.robots import ROBOTS, comau_smart_six, inverse_kinematics

N_POSES = 8


def _reachable_poses(robot, seed, n=N_POSES):
    rng = np.random.default_rng(seed)
    return robot.fkm(rng.uniform(-np.pi, np.pi, (n, robot.n_joints)))


def _residual(robot, theta, pose):
    x = robot.fkm(theta)
    return min(np.linalg.norm(x - pose), np.linalg.norm(x + pose))


@pytest.mark.parametrize("name", list(ROBOTS))
def test_reachable_poses_are_recovered(name):
    robot = ROBOTS[name]()
    rng = np.random.default_rng(2017)
    worst = 0.0
    for pose in _reachable_poses(robot, 1):
        theta, residual = inverse_kinematics(robot, pose, rng)
        assert theta.shape == (robot.n_joints,) and theta.dtype == np.float64
        assert isinstance(residual, float)
        assert residual == _residual(robot, theta, pose)
        worst = max(worst, residual)
    assert worst <= 1e-8, worst


@pytest.mark.parametrize("name", list(ROBOTS))
def test_minus_pose_is_the_same_pose(name):
    # the start picks whichever of pose and -pose is nearer, so -pose gives the same joints, bit for bit
    robot = ROBOTS[name]()
    for k, pose in enumerate(_reachable_poses(robot, 2, n=4)):
        theta, residual = inverse_kinematics(robot, pose, np.random.default_rng(k))
        theta_m, residual_m = inverse_kinematics(robot, -pose, np.random.default_rng(k))
        assert residual_m <= 1e-8
        np.testing.assert_array_equal(theta_m, theta)
        assert residual_m == residual


@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_same_seed_gives_the_same_result(name):
    robot = ROBOTS[name]()
    pose = _reachable_poses(robot, 3, n=1)[0]
    a = inverse_kinematics(robot, pose, np.random.default_rng(11))
    b = inverse_kinematics(robot, pose, np.random.default_rng(11))
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_a_pose_out_of_reach_gives_a_large_residual(name):
    robot = ROBOTS[name]()
    far = from_rotation_translation(quat_from_axis_angle([0, 0, 1], 0.3), [20.0, 0.0, 0.0])
    theta, residual = inverse_kinematics(robot, far, np.random.default_rng(0), starts=3, iters=50)
    assert theta.shape == (robot.n_joints,) and np.all(np.isfinite(theta))
    assert residual > 1.0  # the dual part alone misses by ~ (20 m - reach) / 2
    assert residual == _residual(robot, theta, far)


def test_the_budget_is_what_was_asked():
    # one start, one step: not converged; more starts and steps: converged
    robot = comau_smart_six()
    pose = _reachable_poses(robot, 4, n=1)[0]
    _, coarse = inverse_kinematics(robot, pose, np.random.default_rng(5), starts=1, iters=1)
    _, fine = inverse_kinematics(robot, pose, np.random.default_rng(5))
    assert coarse > 1e-3 and fine <= 1e-8


# --- errors ------------------------------------------------------------------

ROBOT = comau_smart_six()
POSE = ROBOT.fkm(np.zeros(6))
RNG = np.random.default_rng


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"pose": POSE[:7]}, ValueError, r"Expected pose to have shape \(8,\), got \(7,\)"),
        ({"pose": np.stack([POSE, POSE])}, ValueError, r"Expected pose to have shape \(8,\), got \(2, 8\)"),
        ({"pose": np.r_[np.nan, POSE[1:]]}, ValueError, "Expected pose to contain only finite values"),
        ({"pose": np.r_[POSE[:7], np.inf]}, ValueError, "Expected pose to contain only finite values"),
        ({"pose": 2.0 * POSE}, ValueError, "Expected pose to be unit dual quaternion"),
        ({"pose": ["a"] * 8}, TypeError, "Expected pose to be array-like of real numbers"),
        ({"pose": [1.0, [2.0]]}, TypeError, "Expected pose to be 8 real numbers"),
        ({"rng": 0}, TypeError, "Expected rng to be a numpy.random.Generator, got int"),
        ({"rng": np.random.RandomState(0)}, TypeError, "Expected rng to be a numpy.random.Generator, got RandomState"),
        ({"robot": "comau_smart_six"}, TypeError, "Expected robot to be a dqhybrid.robots.Manipulator"),
        ({"starts": 0}, ValueError, "Expected starts to be an int >= 1, got 0"),
        ({"iters": -3}, ValueError, "Expected iters to be an int >= 1, got -3"),
        ({"starts": 2.5}, TypeError, "Expected starts to be an int >= 1, got float 2.5"),
        ({"iters": True}, TypeError, "Expected iters to be an int >= 1, got bool True"),
        ({"tol": 0.0}, ValueError, r"Expected tol > 0 and finite, got 0.0"),
        ({"tol": np.nan}, ValueError, r"Expected tol > 0 and finite, got nan"),
        ({"tol": "small"}, TypeError, "Expected tol to be a real number > 0"),
        ({"unit_atol": -1e-6}, ValueError, r"Expected unit_atol > 0 and finite"),
    ],
)
def test_bad_inputs_raise(kwargs, error, match):
    args = {"robot": ROBOT, "pose": POSE, "rng": RNG(0)} | kwargs
    robot, pose, rng = args.pop("robot"), args.pop("pose"), args.pop("rng")
    with pytest.raises(error, match=match):
        inverse_kinematics(robot, pose, rng, **args)


def test_unit_atol_admits_a_pose_slightly_off_the_manifold():
    off = POSE * (1 + 1e-5)  # | |r|^2 - 1 | ~ 2e-5
    with pytest.raises(ValueError, match="within 1e-06"):
        inverse_kinematics(ROBOT, off, RNG(0))
    theta, residual = inverse_kinematics(ROBOT, off, RNG(0), unit_atol=1e-4)
    assert 1e-6 < residual < 1e-4  # the nearest unit pose is found; the residual is the distance to it
