"""Cross-checks against independent implementations: DQ Robotics, scipy, 4x4 matrices.

``dqrobotics`` is a test-only dependency (skipped when absent). The largest
error seen against it for each function is printed by
``test_report_max_error_against_dqrobotics`` (run ``pytest -s`` or look at the
``-rA`` summary) and asserted below 1e-12 by the parametrised test.

scipy's ``RigidTransform`` canonicalises the sign of a dual quaternion: it
stores ``x`` and ``-x`` as the same transform and ``as_dual_quat`` returns the
representative with a non-negative scalar part. So our -> scipy loses the
sign, and scipy -> ours returns ``r_w >= 0``; both are tested below.
Conventions: docs/conventions.md.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import RigidTransform, Rotation

from dqhybrid import algebra as A
from dqhybrid.testing import assert_dq_close, random_unit_dual_quaternions, random_unit_quaternions

N = 1000
TOL = 1e-12


def _samples():
    rng = np.random.default_rng(np.random.SeedSequence(20170128))
    unit = random_unit_dual_quaternions(rng, N, translation_scale=2.0)
    general = rng.uniform(-2.0, 2.0, (N, 8))
    other = rng.uniform(-2.0, 2.0, (N, 8))
    return unit, general, other


# --- DQ Robotics ----------------------------------------------------------


@pytest.fixture(scope="module")
def dqrobotics_errors():
    """Max abs error per function over N seeded samples, ours vs ``dqrobotics``."""
    dqr = pytest.importorskip("dqrobotics")
    DQ, vec8, vec4 = dqr.DQ, dqr.vec8, dqr.vec4
    unit, general, other = _samples()
    errs = {}

    def record(name, ours, theirs):
        errs[name] = max(errs.get(name, 0.0), float(np.max(np.abs(np.asarray(ours) - np.asarray(theirs)))))

    # Interop both ways, sign kept.
    record("to_dqrobotics/from_dqrobotics", A.from_dqrobotics(A.to_dqrobotics(general)), general)

    logs = A.log_decoupled(unit)
    for k in range(N):
        g, o, u = DQ(general[k].tolist()), DQ(other[k].tolist()), DQ(unit[k].tolist())
        record("mul", A.mul(general[k], other[k]), vec8(g * o))
        record("conj", A.conj(general[k]), vec8(dqr.conj(g)))
        record("hamiplus8", A.hamiplus8(general[k]), dqr.hamiplus8(g))
        record("haminus8", A.haminus8(general[k]), dqr.haminus8(g))
        record("inv", A.inv(unit[k]), vec8(dqr.inv(u)))
        record("normalize", A.normalize(general[k]), vec8(dqr.normalize(g)))
        record("translation", A.translation(unit[k]), vec4(dqr.translation(u))[1:])
        record("rotation", A.rotation(unit[k]), vec4(dqr.rotation(u)))
        theirs_log = vec8(dqr.log(u))
        record("log (primary part)", A.log(unit[k])[:4], theirs_log[:4])
        record("log_decoupled", logs[k], theirs_log)
        record("exp_decoupled", A.exp_decoupled(logs[k]), vec8(dqr.exp(DQ(logs[k].tolist()))))
        # and DQ Robotics' exp applied to a twist drawn independently of any log
        xi = np.concatenate([[0.0], other[k][1:4], [0.0], other[k][5:8]])
        record("exp_decoupled", A.exp_decoupled(xi), vec8(dqr.exp(DQ(xi.tolist()))))
    return errs


FUNCTIONS = [
    "mul",
    "conj",
    "hamiplus8",
    "haminus8",
    "inv",
    "normalize",
    "translation",
    "rotation",
    "log (primary part)",
    "log_decoupled",
    "exp_decoupled",
    "to_dqrobotics/from_dqrobotics",
]


@pytest.mark.parametrize("name", FUNCTIONS)
def test_matches_dqrobotics(dqrobotics_errors, name):
    assert dqrobotics_errors[name] <= TOL, f"{name}: max error {dqrobotics_errors[name]:.3g} vs dqrobotics"


def test_report_max_error_against_dqrobotics(dqrobotics_errors, capsys):
    assert set(dqrobotics_errors) == set(FUNCTIONS)
    lines = [f"max |ours - dqrobotics| over {N} seeded samples:"]
    lines += [f"  {name:32s} {err:.3e}" for name, err in dqrobotics_errors.items()]
    lines.append(f"  {'ALL':32s} {max(dqrobotics_errors.values()):.3e}")
    with capsys.disabled():
        print("\n" + "\n".join(lines))


def test_dqrobotics_log_is_not_the_group_log():
    """DQ Robotics' exp(log(x)) is x, but its log is not our group log unless r = 1."""
    dqr = pytest.importorskip("dqrobotics")
    unit, _, _ = _samples()
    x = unit[0]
    theirs = np.asarray(dqr.vec8(dqr.log(dqr.DQ(x.tolist()))))
    assert np.abs(theirs[5:] - A.log(x)[5:]).max() > 1e-3
    np.testing.assert_allclose(A.exp(A.log(x)), x, atol=1e-14)


def test_dqrobotics_interop_keeps_the_sign():
    pytest.importorskip("dqrobotics")
    x = random_unit_dual_quaternions(np.random.default_rng(3), ())
    np.testing.assert_array_equal(A.from_dqrobotics(A.to_dqrobotics(-x)), -x)
    nested = A.to_dqrobotics(np.stack([x, -x]))
    assert isinstance(nested, list) and len(nested) == 2
    np.testing.assert_array_equal(A.from_dqrobotics(nested), np.stack([x, -x]))


# --- scipy RigidTransform and 4x4 matrices ---------------------------------


def test_to_rigid_transform_matches_matrix_and_apply():
    unit, _, other = _samples()
    tf = A.to_rigid_transform(unit)
    np.testing.assert_allclose(tf.as_matrix(), A.as_matrix(unit), atol=TOL)
    v = other[:, :3]
    # pose composition with a pure translation v gives R v + p (reference frame)
    moved = A.translation(A.mul(unit, A.from_rotation_translation([1.0, 0, 0, 0], v)))
    np.testing.assert_allclose(tf.apply(v), moved, atol=TOL)
    np.testing.assert_allclose(tf.apply(v), A.quat_rotate(unit[:, :4], v) + A.translation(unit), atol=TOL)
    # single transform
    np.testing.assert_allclose(A.to_rigid_transform(unit[0]).as_matrix(), A.as_matrix(unit[0]), atol=TOL)


def test_from_rigid_transform_matches_from_matrix():
    rng = np.random.default_rng(11)
    m = np.tile(np.eye(4), (N, 1, 1))
    m[:, :3, :3] = Rotation.random(N, rng=rng).as_matrix()
    m[:, :3, 3] = rng.normal(size=(N, 3))
    ours = A.from_matrix(m)
    theirs = A.from_rigid_transform(RigidTransform.from_matrix(m))
    np.testing.assert_allclose(theirs, ours, atol=TOL)
    np.testing.assert_allclose(A.as_matrix(ours), m, atol=TOL)
    assert np.all(ours[:, 0] >= 0) and np.all(theirs[:, 0] >= 0)


def test_dual_quat_round_trip_through_scipy():
    unit, _, _ = _samples()
    tf = RigidTransform.from_dual_quat(unit, scalar_first=True)
    np.testing.assert_allclose(np.abs(tf.as_dual_quat(scalar_first=True)), np.abs(unit), atol=TOL)
    canonical = np.where(unit[:, :1] < 0, -unit, unit)
    np.testing.assert_allclose(A.from_rigid_transform(A.to_rigid_transform(unit)), canonical, atol=TOL)


def test_scipy_canonicalises_minus_x_to_x():
    """Direction that loses the sign: ours -> scipy. x and -x give one transform."""
    x = A.from_rotation_translation(A.quat_from_axis_angle([0, 1, 1], 5.0), [1, 2, 3])
    assert x[0] < 0  # a rotation of 5 rad has r_w = cos(2.5) < 0
    t_pos, t_neg = A.to_rigid_transform(x), A.to_rigid_transform(-x)
    np.testing.assert_allclose(t_pos.as_dual_quat(scalar_first=True), t_neg.as_dual_quat(scalar_first=True), atol=TOL)
    np.testing.assert_allclose(t_pos.as_dual_quat(scalar_first=True), -x, atol=TOL)  # the r_w >= 0 sheet
    back = A.from_rigid_transform(t_pos)
    np.testing.assert_allclose(back, -x, atol=TOL)
    assert_dq_close(back, x, up_to_sign=True, atol=TOL)


def test_matrices_both_directions():
    unit, _, _ = _samples()
    m = A.as_matrix(unit)
    np.testing.assert_allclose(m[:, :3, :3], Rotation.from_quat(unit[:, :4], scalar_first=True).as_matrix(), atol=TOL)
    np.testing.assert_allclose(m[:, :3, 3], A.translation(unit), atol=TOL)
    np.testing.assert_array_equal(m[:, 3], np.tile([0, 0, 0, 1.0], (N, 1)))
    assert_dq_close(A.from_matrix(m), unit, up_to_sign=True, atol=TOL)
    # composition is matrix multiplication
    np.testing.assert_allclose(A.as_matrix(A.mul(unit[:-1], unit[1:])), m[:-1] @ m[1:], atol=TOL)


def test_quaternions_against_scipy_rotation():
    rng = np.random.default_rng(5)
    a, b = random_unit_quaternions(rng, N), random_unit_quaternions(rng, N)
    ra, rb = Rotation.from_quat(a, scalar_first=True), Rotation.from_quat(b, scalar_first=True)
    ab = A.quat_mul(a, b)
    theirs = (ra * rb).as_quat(scalar_first=True)
    np.testing.assert_allclose(np.abs(np.sum(ab * theirs, -1)), 1.0, atol=TOL)  # equal up to sign
    v = rng.normal(size=(N, 3))
    np.testing.assert_allclose(A.quat_rotate(a, v), ra.apply(v), atol=TOL)
    np.testing.assert_allclose(A.quat_as_matrix(a), ra.as_matrix(), atol=TOL)
    q = A.quat_from_matrix(ra.as_matrix())
    np.testing.assert_allclose(q, np.where(a[:, :1] < 0, -a, a), atol=TOL)
    axis, angle = A.quat_as_axis_angle(a)
    np.testing.assert_allclose(Rotation.from_rotvec(axis * angle[:, None]).as_matrix(), ra.as_matrix(), atol=TOL)
