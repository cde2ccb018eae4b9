"""Bad input at the public boundary: every error names the argument, what was
expected and what arrived. Conventions: docs/conventions.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.algebra import DualQuaternion
from dqhybrid.testing import assert_dq_close, random_unit_dual_quaternions, random_unit_quaternions

I8 = A.IDENTITY
X = A.from_rotation_translation(A.quat_from_axis_angle([1, 2, 3], 1.0), [1.0, -1.0, 2.0])
NON_UNIT = 2.0 * X  # |r| = 2
ZERO_PRIMARY = np.array([0, 0, 0, 0, 1.0, 2.0, 0, 0])
NAN8 = np.array([1.0, 0, 0, 0, np.nan, 0, 0, 0])
INF8 = np.array([1.0, 0, 0, np.inf, 0, 0, 0, 0])
SHAPE8 = r"Expected {} to have shape \(\.\.\., 8\), got {}"
FINITE = r"Expected {} to contain only finite values, got NaN or inf"
UNIT = r"Expected {} to be unit dual quaternion\(s\) \(\|r\| = 1 and r\.d = 0 within 1e-06\), got a deviation of 3"
NONZERO = r"Expected {} to have a non-zero primary part, got \|r\| = 0"

CASES = [
    # wrong last dimension (argument named, expected and received shape)
    ("mul a", lambda: A.mul(np.zeros(7), I8), ValueError, SHAPE8.format("a", r"\(7,\)")),
    ("mul b", lambda: A.mul(I8, np.zeros((2, 4))), ValueError, SHAPE8.format("b", r"\(2, 4\)")),
    ("conj scalar", lambda: A.conj(1.0), ValueError, SHAPE8.format("x", r"\(\)")),
    ("log shape", lambda: A.log(np.zeros((3, 9))), ValueError, SHAPE8.format("x", r"\(3, 9\)")),
    ("exp shape", lambda: A.exp(np.zeros(7)), ValueError, SHAPE8.format("xi", r"\(7,\)")),
    ("hamiplus8 shape", lambda: A.hamiplus8(np.zeros(4)), ValueError, SHAPE8.format("x", r"\(4,\)")),
    ("sclerp b", lambda: A.sclerp(I8, np.zeros(6), 0.5), ValueError, SHAPE8.format("b", r"\(6,\)")),
    (
        "quat_mul b",
        lambda: A.quat_mul([1, 0, 0, 0], [1, 0, 0]),
        ValueError,
        r"Expected b to have shape \(\.\.\., 4\), got \(3,\)",
    ),
    (
        "rt r",
        lambda: A.from_rotation_translation([1, 0, 0], [0, 0, 0]),
        ValueError,
        r"Expected r to have shape \(\.\.\., 4\), got \(3,\)",
    ),
    (
        "rt p",
        lambda: A.from_rotation_translation([1, 0, 0, 0], [0, 0]),
        ValueError,
        r"Expected p to have shape \(\.\.\., 3\), got \(2,\)",
    ),
    (
        "rt broadcast",
        lambda: A.from_rotation_translation(np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((3, 3))),
        ValueError,
        r"shape mismatch",
    ),
    ("from_vec6", lambda: A.from_vec6(np.zeros(8)), ValueError, r"Expected v to have shape \(\.\.\., 6\), got \(8,\)"),
    (
        "quat_rotate v",
        lambda: A.quat_rotate([1, 0, 0, 0], [1, 0]),
        ValueError,
        r"Expected v to have shape \(\.\.\., 3\), got \(2,\)",
    ),
    # not numbers at all
    (
        "mul text",
        lambda: A.mul("abc", I8),
        TypeError,
        r"Expected a to be array-like of real numbers with shape \(\.\.\., 8\), got str",
    ),
    (
        "exp ragged",
        lambda: A.exp([[1, 2], [3]]),
        TypeError,
        r"Expected xi to be array-like of real numbers with shape \(\.\.\., 8\) or \(\.\.\., 6\), got list",
    ),
    # non-finite values
    ("mul nan", lambda: A.mul(NAN8, I8), ValueError, FINITE.format("a")),
    ("log inf", lambda: A.log(INF8), ValueError, FINITE.format("x")),
    ("normalize nan", lambda: A.normalize(NAN8), ValueError, FINITE.format("x")),
    ("exp vec6 nan", lambda: A.exp([0, 0, np.nan, 0, 0, 0]), ValueError, FINITE.format("xi")),
    ("pow t nan", lambda: A.pow(X, np.nan), ValueError, FINITE.format("t")),
    ("sclerp t inf", lambda: A.sclerp(X, I8, np.inf), ValueError, FINITE.format("t")),
    ("axis angle nan", lambda: A.quat_from_axis_angle([0, 0, 1], np.nan), ValueError, FINITE.format("angle_radians")),
    ("rt p inf", lambda: A.from_rotation_translation([1, 0, 0, 0], [0, np.inf, 0]), ValueError, FINITE.format("p")),
    # zero primary part
    ("normalize zero", lambda: A.normalize(ZERO_PRIMARY), ValueError, NONZERO.format("x")),
    ("inv zero", lambda: A.inv(ZERO_PRIMARY), ValueError, NONZERO.format("x")),
    ("norm zero", lambda: A.norm(ZERO_PRIMARY), ValueError, NONZERO.format("x")),
    ("inv zero in batch", lambda: A.inv(np.stack([I8, ZERO_PRIMARY])), ValueError, NONZERO.format("x")),
    (
        "quat_inv zero",
        lambda: A.quat_inv([0, 0, 0, 0]),
        ValueError,
        r"Expected q to be non-zero, got a zero quaternion",
    ),
    (
        "axis zero",
        lambda: A.quat_from_axis_angle([0, 0, 0], 1.0),
        ValueError,
        r"Expected axis to be non-zero, got a zero vector",
    ),
    # non-unit where unit is required
    ("log non-unit", lambda: A.log(NON_UNIT), ValueError, UNIT.format("x")),
    ("log_decoupled non-unit", lambda: A.log_decoupled(NON_UNIT), ValueError, UNIT.format("x")),
    ("translation non-unit", lambda: A.translation(NON_UNIT), ValueError, UNIT.format("x")),
    ("rotation non-unit", lambda: A.rotation(NON_UNIT), ValueError, UNIT.format("x")),
    ("as_matrix non-unit", lambda: A.as_matrix(NON_UNIT), ValueError, UNIT.format("x")),
    ("pow non-unit", lambda: A.pow(NON_UNIT, 0.5), ValueError, UNIT.format("x")),
    ("to_rigid_transform non-unit", lambda: A.to_rigid_transform(NON_UNIT), ValueError, UNIT.format("x")),
    (
        "r.d != 0",
        lambda: A.log(I8 + np.array([0, 0, 0, 0, 0.1, 0, 0, 0])),
        ValueError,
        r"Expected x to be unit .* got a deviation of 0\.2",
    ),
    (
        "rt r non-unit",
        lambda: A.from_rotation_translation([2.0, 0, 0, 0], [0, 0, 0]),
        ValueError,
        r"Expected r to be unit quaternion\(s\) \(\|q\| = 1 within 1e-06\), got a deviation of 3",
    ),
    ("quat_log non-unit", lambda: A.quat_log([0.5, 0, 0, 0]), ValueError, r"Expected q to be unit quaternion\(s\)"),
    (
        "quat_as_matrix non-unit",
        lambda: A.quat_as_matrix([0.5, 0, 0, 0]),
        ValueError,
        r"Expected q to be unit quaternion\(s\)",
    ),
    (
        "quat_rotate non-unit",
        lambda: A.quat_rotate([0.5, 0, 0, 0], [1, 0, 0]),
        ValueError,
        r"Expected q to be unit quaternion\(s\)",
    ),
    # the singular point of log
    (
        "log -1",
        lambda: A.log(-I8),
        ValueError,
        r"log is undefined at a primary part of exactly -1 \(rotation of 2 pi\)",
    ),
    ("log -1 in batch", lambda: A.log(np.stack([I8, -I8])), ValueError, r"primary part of exactly -1"),
    (
        "log_shortest fine, log_decoupled -1",
        lambda: A.log_decoupled(-I8),
        ValueError,
        r"log_decoupled is undefined at a primary part of exactly -1",
    ),
    ("quat_log -1", lambda: A.quat_log([-1.0, 0, 0, 0]), ValueError, r"quat_log is undefined at q = -1 exactly"),
    ("sclerp through -1", lambda: A.sclerp(I8, -I8, 0.5), ValueError, r"primary part of exactly -1"),
    (
        "log -1 within underflow",
        lambda: A.log(A.from_rotation_translation(-A.quat_from_axis_angle([1, 0, 0], 1e-300), [0, 0, 0])),
        ValueError,
        r"exactly -1",
    ),
    # pure dual quaternions
    (
        "exp non-pure",
        lambda: A.exp(I8),
        ValueError,
        r"Expected xi to be a pure dual quaternion \(scalar parts 0\), got scalar parts up to 1",
    ),
    (
        "vec6 non-pure",
        lambda: A.vec6([0, 0, 0, 0, 0.5, 0, 0, 0]),
        ValueError,
        r"Expected xi to be a pure dual quaternion .* up to 0\.5",
    ),
    # bad frame
    (
        "translation frame",
        lambda: A.translation(X, frame="world"),
        ValueError,
        r"Expected frame to be 'reference' or 'body', got 'world'",
    ),
    (
        "rt frame",
        lambda: A.from_rotation_translation([1, 0, 0, 0], [0, 0, 0], frame="Body"),
        ValueError,
        r"Expected frame to be 'reference' or 'body', got 'Body'",
    ),
    # matrices
    (
        "from_matrix 3x3",
        lambda: A.from_matrix(np.eye(3)),
        ValueError,
        r"Expected matrix to have shape \(\.\.\., 4, 4\), got \(3, 3\)",
    ),
    (
        "from_matrix vector",
        lambda: A.from_matrix(np.zeros(16)),
        ValueError,
        r"Expected matrix to have shape \(\.\.\., 4, 4\), got \(16,\)",
    ),
    (
        "from_matrix 4x3",
        lambda: A.from_matrix(np.zeros((2, 4, 3))),
        ValueError,
        r"Expected matrix to have shape \(\.\.\., 4, 4\), got \(2, 4, 3\)",
    ),
    (
        "from_matrix nan",
        lambda: A.from_matrix(np.full((4, 4), np.nan)),
        ValueError,
        r"Expected matrix to contain only finite values",
    ),
    (
        "from_matrix bottom row",
        lambda: A.from_matrix(np.ones((4, 4))),
        ValueError,
        r"Expected matrix's last row to be \[0, 0, 0, 1\], got \[1\. 1\. 1\. 1\.\]",
    ),
    (
        "from_matrix scaled",
        lambda: A.from_matrix(np.diag([2.0, 2, 2, 1])),
        ValueError,
        r"Expected matrix's upper-left 3x3 block to be a rotation .* got a deviation of 3 and det R = 8",
    ),
    (
        "from_matrix reflection",
        lambda: A.from_matrix(np.diag([-1.0, 1, 1, 1])),
        ValueError,
        r"to be a rotation .* det R = -1",
    ),
    (
        "quat_from_matrix 4x4",
        lambda: A.quat_from_matrix(np.eye(4)),
        ValueError,
        r"Expected matrix to have shape \(\.\.\., 3, 3\), got \(4, 4\)",
    ),
    (
        "to_rigid_transform 3-d",
        lambda: A.to_rigid_transform(np.tile(I8, (2, 2, 1))),
        ValueError,
        r"Expected x to have shape \(8,\) or \(N, 8\) for RigidTransform, got \(2, 2, 8\)",
    ),
    # testing helpers and the value class
    (
        "rng int",
        lambda: random_unit_dual_quaternions(0, 3),
        TypeError,
        r"Expected rng to be a numpy.random.Generator, got int",
    ),
    ("rng legacy", lambda: random_unit_quaternions(np.random.RandomState(0), 3), TypeError, r"got RandomState"),
    ("value class shape", lambda: DualQuaternion(np.zeros(7)), ValueError, SHAPE8.format("wxyz_wxyz", r"\(7,\)")),
    ("value class add", lambda: DualQuaternion(I8) + 1.0, TypeError, r"unsupported operand"),
]


@pytest.mark.parametrize("call, exc, match", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_raises(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


def test_unit_tolerance_is_documented_and_applied():
    """Deviations up to UNIT_ATOL are accepted; beyond it they raise."""
    assert A.UNIT_ATOL == 1e-6
    ok = X.copy()
    ok[:4] *= math.sqrt(1 + 0.9e-6)  # | |r|^2 - 1 | = 0.9e-6
    A.log(ok)
    A.translation(ok)
    bad = X.copy()
    bad[:4] *= math.sqrt(1 + 1.1e-6)
    with pytest.raises(ValueError, match=r"got a deviation of 1\.1e-06; project it with dqhybrid\.algebra\.normalize"):
        A.log(bad)
    A.log(A.normalize(bad))  # the remedy the message names


def test_functions_without_unit_requirement_accept_non_unit():
    """mul, conj, inv, norm, normalize, hamiplus8/haminus8 are defined on all dual quaternions."""
    for f in (A.conj, A.inv, A.norm, A.normalize, A.hamiplus8, A.haminus8, A.squared_norm):
        assert np.all(np.isfinite(f(NON_UNIT)))
    assert np.all(np.isfinite(A.mul(NON_UNIT, NON_UNIT)))


def test_assert_dq_close_raises_for_different_poses_and_accepts_the_sign_flip():
    x = random_unit_dual_quaternions(np.random.default_rng(1), (2, 3))
    with pytest.raises(AssertionError, match=r"Not equal to tolerance"):
        assert_dq_close(x, -x)
    assert_dq_close(x, -x, up_to_sign=True)
    mixed = x.copy()
    mixed[0, 1] *= -1
    assert_dq_close(mixed, x, up_to_sign=True)
    with pytest.raises(AssertionError, match=r"pose check"):
        assert_dq_close(x, x + 1e-9, err_msg="pose check")
    assert_dq_close(x, x + 1e-9, atol=1e-8)
