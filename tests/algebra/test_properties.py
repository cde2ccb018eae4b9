"""Property tests of the dual-quaternion algebra (hypothesis).

Every property runs over the batch shapes (), (1,), (5,), (3, 1, 2) and over
samples concentrated near the singular places of the algebra: rotation angles
0, 1e-300, 1e-12, 1e-9 (primary part near +1), near pi (scalar part near 0)
and near 2 pi (primary part near -1). RuntimeWarnings are errors (pytest
configuration), so every property also checks that no kernel warns.

Tolerances near 2 pi: the logarithm of a unit dual quaternion whose primary
part is near -1 is ill-conditioned by nature (its dual part across the axis
grows like 1/sin(theta/2)), so round trips through ``log`` are compared with
a tolerance proportional to ``|log(x)|``: float64 cannot store a larger
``log`` more precisely than that. Conventions: docs/conventions.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dqhybrid import algebra as A
from dqhybrid.testing import assert_dq_close

BATCH_SHAPES = [(), (1,), (5,), (3, 1, 2)]
TWO_PI = 2.0 * math.pi

#: Rotation angles (radians) at and around the places where log/exp branch.
SPECIAL_ANGLES = [
    0.0,
    1e-300,
    1e-12,
    1e-9,
    1e-6,
    1e-3,
    math.pi - 1e-9,
    math.pi,
    math.pi + 1e-9,
    TWO_PI - 1e-3,
    TWO_PI - 1e-6,
    TWO_PI - 1e-9,
]

#: For properties through ``log`` of both ``x`` and ``-x``: a rotation of 0
#: (or 1e-300, -1 to within underflow, ``|r_v|^2 == 0``) makes one of them the
#: singular point -1, which ``log`` rejects (pinned in test_errors.py and
#: test_reference.py). Their drawn angles stay in [1e-12, 2 pi - 1e-9].
SPECIAL_ANGLES_LOG = [a for a in SPECIAL_ANGLES if a not in (0.0, 1e-300)]

batch_shapes = st.sampled_from(BATCH_SHAPES)
finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


def _size(shape):
    return int(np.prod(shape, dtype=int))


def _axis(draw):
    v = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)))
    n = np.linalg.norm(v)
    return v / n if n > 0.1 else np.array([0.0, 0.0, 1.0])


@st.composite
def angles(draw, for_log=False):
    if for_log:
        return draw(st.one_of(st.sampled_from(SPECIAL_ANGLES_LOG), st.floats(1e-12, TWO_PI - 1e-9)))
    return draw(st.one_of(st.sampled_from(SPECIAL_ANGLES), st.floats(0.0, TWO_PI)))


@st.composite
def unit_dqs(draw, shape=None, for_log=False):
    """Unit dual quaternions with a drawn batch shape, near-singular angles included.

    Both signs of the primary part are drawn, and both translation frames.
    """
    shape = draw(batch_shapes) if shape is None else shape
    n = _size(shape)
    rs, ps = [], []
    for _ in range(n):
        theta = draw(angles(for_log))
        axis = _axis(draw)
        sign = draw(st.sampled_from([1.0, -1.0]))
        rs.append(sign * np.concatenate([[math.cos(theta / 2)], math.sin(theta / 2) * axis]))
        ps.append(draw(st.lists(finite, min_size=3, max_size=3)))
    r = np.array(rs).reshape(shape + (4,))
    p = np.array(ps, dtype=float).reshape(shape + (3,))
    frame = draw(st.sampled_from(["reference", "body"]))
    return A.from_rotation_translation(r, p, frame=frame)


@st.composite
def general_dqs(draw, shape=None, min_primary_norm=0.0):
    """Arbitrary (not unit) dual quaternions with components in [-3, 3]."""
    shape = draw(batch_shapes) if shape is None else shape
    rows = []
    for _ in range(_size(shape)):
        row = np.array(draw(st.lists(st.floats(-3.0, 3.0), min_size=8, max_size=8)))
        if np.linalg.norm(row[:4]) < min_primary_norm:
            row[0] = min_primary_norm + abs(row[0])
        rows.append(row)
    return np.array(rows).reshape(shape + (8,))


@st.composite
def pure_dqs(draw, shape=None, max_angle=math.pi - 1e-6):
    """Pure dual quaternions ``a + e b`` with ``|a| <= max_angle`` (``|a| = theta / 2``)."""
    shape = draw(batch_shapes) if shape is None else shape
    rows = []
    half_special = [0.0, 1e-300, 1e-12, 1e-9, 1e-4, math.pi / 2, math.pi - 1e-3, max_angle]
    for _ in range(_size(shape)):
        phi = draw(st.one_of(st.sampled_from(half_special), st.floats(0.0, max_angle)))
        b = draw(st.lists(finite, min_size=3, max_size=3))
        rows.append(np.concatenate([[0.0], phi * _axis(draw), [0.0], b]))
    return np.array(rows).reshape(shape + (8,))


def _log_tol(x):
    """Tolerance for a round trip through log: ~100 eps times |log(x)| (see module doc)."""
    return 2e-14 * (1.0 + np.max(np.abs(A.log(x)), initial=0.0))


def _mv(m, v):
    return np.einsum("...ij,...j->...i", m, v)


# --- group axioms ---------------------------------------------------------


@given(st.data())
def test_associativity(data):
    shape = data.draw(batch_shapes)
    a, b, c = (data.draw(general_dqs(shape)) for _ in range(3))
    assert_dq_close(A.mul(A.mul(a, b), c), A.mul(a, A.mul(b, c)), atol=1e-12)


@given(general_dqs())
def test_identity_is_neutral(x):
    np.testing.assert_array_equal(A.mul(A.IDENTITY, x), x)
    np.testing.assert_array_equal(A.mul(x, A.IDENTITY), x)


@given(general_dqs(min_primary_norm=0.5))
def test_inverse_of_non_unit(x):
    ident = np.broadcast_to(A.IDENTITY, x.shape)
    assert_dq_close(A.mul(x, A.inv(x)), ident, atol=1e-12)
    assert_dq_close(A.mul(A.inv(x), x), ident, atol=1e-12)


@given(unit_dqs())
def test_inverse_of_unit_is_conjugate(x):
    assert_dq_close(A.inv(x), A.conj(x), atol=1e-13)
    assert_dq_close(A.mul(x, A.conj(x)), np.broadcast_to(A.IDENTITY, x.shape), atol=1e-13)


@given(st.data())
def test_conjugate_reverses_products(data):
    shape = data.draw(batch_shapes)
    a, b = data.draw(general_dqs(shape)), data.draw(general_dqs(shape))
    assert_dq_close(A.conj(A.mul(a, b)), A.mul(A.conj(b), A.conj(a)), atol=1e-13)
    np.testing.assert_array_equal(A.conj(A.conj(a)), a)


@given(st.data())
def test_unit_closure(data):
    shape = data.draw(batch_shapes)
    a, b = data.draw(unit_dqs(shape)), data.draw(unit_dqs(shape))
    ab = A.mul(a, b)
    assert ab.shape == shape + (8,)
    assert np.all(A.is_unit(ab, atol=1e-12))
    np.testing.assert_allclose(A.norm(ab), np.broadcast_to([1.0, 0.0], shape + (2,)), atol=1e-12)


@given(st.data())
def test_hamilton_operators(data):
    shape = data.draw(batch_shapes)
    a, b = data.draw(general_dqs(shape)), data.draw(general_dqs(shape))
    ab = A.mul(a, b)
    assert_dq_close(_mv(A.hamiplus8(a), b), ab, atol=1e-13)
    assert_dq_close(_mv(A.haminus8(b), a), ab, atol=1e-13)
    # H+(a) and H-(b) commute: (a x) b == a (x b)
    np.testing.assert_allclose(A.hamiplus8(a) @ A.haminus8(b), A.haminus8(b) @ A.hamiplus8(a), atol=1e-12)


@given(st.data())
def test_broadcasting_matches_explicit_loop(data):
    a = data.draw(general_dqs((5,)))
    b = data.draw(general_dqs((3, 1)))
    ab = A.mul(a, b)
    assert ab.shape == (3, 5, 8)
    for i in range(3):
        for j in range(5):
            np.testing.assert_array_equal(ab[i, j], A.mul(a[j], b[i, 0]))


# --- exp / log / pow / sclerp -------------------------------------------


@given(unit_dqs(for_log=True))
def test_exp_log_round_trip_keeps_sign(x):
    assert_dq_close(A.exp(A.log(x)), x, atol=_log_tol(x))
    assert_dq_close(A.exp(A.log(-x)), -x, atol=_log_tol(-x))


@given(unit_dqs(for_log=True))
def test_log_is_pure_with_angle_in_range(x):
    xi = A.log(x)
    np.testing.assert_array_equal(xi[..., 0], 0.0)
    np.testing.assert_array_equal(xi[..., 4], 0.0)
    half_angle = np.linalg.norm(xi[..., 1:4], axis=-1)
    assert np.all(half_angle <= math.pi)
    # theta/2 in [0, pi] with theta the sign-preserving angle of the primary part
    _, theta = A.quat_as_axis_angle(x[..., :4])
    np.testing.assert_allclose(half_angle, theta / 2, atol=1e-12)


@given(pure_dqs())
def test_log_inverts_exp_below_pi(xi):
    x = A.exp(xi)
    back = A.log(x)
    a, b = xi[..., 1:4], xi[..., 5:8]
    phi = np.linalg.norm(a, axis=-1)
    # The primary part and the dual part along the axis are well-conditioned.
    np.testing.assert_allclose(back[..., 1:4], a, atol=1e-13)
    n = np.where(phi[..., None] > 0, a / np.where(phi > 0, phi, 1.0)[..., None], 0.0)
    np.testing.assert_allclose(
        np.sum(back[..., 5:8] * n, -1), np.sum(b * n, -1), atol=1e-12 * (1 + np.max(np.abs(b), initial=0))
    )
    # Across the axis the condition number is 1/sinc(phi) (exp multiplies by sinc).
    sinc = np.where(phi > 0, np.sin(phi) / np.where(phi > 0, phi, 1.0), 1.0)
    tol = 1e-14 * (1 + np.abs(b).max(initial=0)) / np.min(sinc, initial=1.0)
    np.testing.assert_allclose(back[..., 5:8], b, atol=tol)
    assert_dq_close(A.exp(back), x, atol=1e-13 * (1 + np.abs(b).max(initial=0)))


@given(unit_dqs(for_log=True))
def test_log_shortest_picks_rotation_below_pi(x):
    xi = A.log_shortest(x)
    assert np.all(np.linalg.norm(xi[..., 1:4], axis=-1) <= math.pi / 2 + 1e-15)
    assert_dq_close(A.exp(xi), x, up_to_sign=True, atol=_log_tol(x))


@given(unit_dqs(for_log=True))
def test_decoupled_pair_round_trip(x):
    xi = A.log_decoupled(x)
    np.testing.assert_allclose(xi[..., 5:8], 0.5 * A.translation(x), atol=1e-15 * (1 + np.abs(x).max()))
    np.testing.assert_allclose(xi[..., 1:4], A.log(x)[..., 1:4], atol=1e-15)
    assert_dq_close(A.exp_decoupled(xi), x, atol=1e-13)


@given(unit_dqs(for_log=True))
def test_pow(x):
    np.testing.assert_array_equal(A.pow(x, 0.0), np.broadcast_to(A.IDENTITY, x.shape))
    assert_dq_close(A.pow(x, 1.0), x, atol=_log_tol(x))
    half = A.pow(x, 0.5)
    assert np.all(A.is_unit(half, atol=_log_tol(x)))
    assert_dq_close(A.mul(half, half), x, atol=_log_tol(x))
    assert_dq_close(A.pow(x, -1.0), A.conj(x), atol=_log_tol(x))


@given(st.data())
def test_sclerp_endpoints(data):
    shape = data.draw(batch_shapes)
    a, b = data.draw(unit_dqs(shape)), data.draw(unit_dqs(shape))
    rel = A.mul(A.conj(a), b)
    if np.any((np.sum(rel[..., 1:4] ** 2, -1) == 0.0) & (rel[..., 0] < 0)):
        return  # a* b is the singular point -1: no screw motion joins a to b
    tol = _log_tol(rel) * (1.0 + np.abs(a).max())
    assert_dq_close(A.sclerp(a, b, 0.0), a, atol=1e-15)
    assert_dq_close(A.sclerp(a, b, 1.0), b, atol=tol)
    assert_dq_close(A.sclerp(a, b, 1.0, shortest=True), b, up_to_sign=True, atol=tol)
    mid = A.sclerp(a, b, np.full(shape, 0.5))
    assert np.all(A.is_unit(mid, atol=tol))
    # the midpoint is half-way along the screw: (a* mid)^2 = a* b
    half = A.mul(A.conj(a), mid)
    assert_dq_close(A.mul(half, half), rel, atol=tol)


# --- normalize, translation, conversions -------------------------------


@given(general_dqs(min_primary_norm=0.3))
def test_normalize_gives_unit_and_is_idempotent(x):
    u = A.normalize(x)
    assert np.all(A.is_unit(u, atol=1e-13))
    assert_dq_close(A.normalize(u), u, atol=1e-14)
    # the rotation's direction is kept
    r = x[..., :4] / np.linalg.norm(x[..., :4], axis=-1, keepdims=True)
    np.testing.assert_allclose(u[..., :4], r, atol=1e-14)
    # dual-number division: x = u |x|, i.e. x = u (n0 + e n1)
    n = A.norm(x)
    assert_dq_close(
        u * n[..., :1] + np.concatenate([np.zeros_like(u[..., 4:]), u[..., :4]], -1) * n[..., 1:], x, atol=1e-12
    )


@given(unit_dqs())
def test_normalize_keeps_unit_values(x):
    assert_dq_close(A.normalize(x), x, atol=1e-14)


@given(unit_dqs(), st.sampled_from(["reference", "body"]))
def test_rotation_translation_round_trip(x, frame):
    r, p = A.rotation(x), A.translation(x, frame=frame)
    assert_dq_close(A.from_rotation_translation(r, p, frame=frame), x, atol=1e-13)
    np.testing.assert_allclose(
        A.translation(A.from_rotation_translation(r, p, frame=frame), frame=frame), p, atol=1e-13
    )


@given(unit_dqs())
def test_body_translation_is_conjugated_reference_translation(x):
    r = A.rotation(x)
    p_ref = A.translation(x, frame="reference")
    p_body = A.translation(x, frame="body")
    pq = np.concatenate([np.zeros(p_ref.shape[:-1] + (1,)), p_ref], -1)
    # p_body = r* p_ref r
    expected = A.quat_mul(A.quat_conj(r), A.quat_mul(pq, r))
    np.testing.assert_allclose(p_body, expected[..., 1:], atol=1e-13)
    np.testing.assert_allclose(p_ref, A.quat_rotate(r, p_body), atol=1e-13)
    # The same pose either way: x = r + e 1/2 p_ref r = r + e 1/2 r p_body.
    assert_dq_close(A.from_rotation_translation(r, p_body, frame="body"), x, atol=1e-13)


@given(unit_dqs())
def test_matrix_round_trip_loses_only_the_sign(x):
    m = A.as_matrix(x)
    np.testing.assert_array_equal(A.as_matrix(-x), m)
    np.testing.assert_allclose(m[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], x.shape[:-1] + (4,)))
    back = A.from_matrix(m)
    assert np.all(back[..., 0] >= 0)
    assert_dq_close(back, x, up_to_sign=True, atol=1e-12)


@given(pure_dqs())
def test_vec6_round_trip(xi):
    v = A.vec6(xi)
    assert v.shape == xi.shape[:-1] + (6,)
    np.testing.assert_array_equal(A.from_vec6(v), xi)
    np.testing.assert_array_equal(A.exp(v), A.exp(xi))


@given(unit_dqs(for_log=True))
def test_quaternion_log_exp_and_axis_angle(x):
    q = x[..., :4]
    if np.any((np.sum(q[..., 1:] ** 2, -1) == 0) & (q[..., 0] < 0)):
        return
    np.testing.assert_allclose(A.quat_exp(A.quat_log(q)), q, atol=1e-14)
    axis, angle = A.quat_as_axis_angle(q)
    np.testing.assert_allclose(A.quat_from_axis_angle(axis, angle), q, atol=1e-14)
    np.testing.assert_allclose(A.quat_log(q), (angle / 2)[..., None] * axis, atol=1e-13)


@given(unit_dqs(), st.lists(finite, min_size=3, max_size=3))
def test_quaternion_rotation_matrix_consistency(x, v):
    q = x[..., :4]
    v = np.array(v)
    np.testing.assert_allclose(A.quat_rotate(q, v), _mv(A.quat_as_matrix(q), v), atol=1e-12)
    back = A.quat_from_matrix(A.quat_as_matrix(q))
    assert np.all(back[..., 0] >= 0)
    err = np.minimum(np.abs(back - q).max(-1), np.abs(back + q).max(-1))
    np.testing.assert_array_less(err, 1e-12)


# --- kinematics ----------------------------------------------------------


@given(pure_dqs(shape=()), st.floats(-2.0, 2.0))
def test_exp_solves_the_kinematics(xi, s):
    """d/dt exp(t xi) = exp(t xi) xi (central differences, h = 1e-5)."""
    xi = xi * min(1.0, 1.0 / (1.0 + np.abs(xi).max()))  # |xi| <= 1 keeps h^2 |xi|^3 small
    h = 1e-5
    deriv = (A.exp((s + h) * xi) - A.exp((s - h) * xi)) / (2 * h)
    np.testing.assert_allclose(deriv, A.mul(A.exp(s * xi), xi), atol=1e-8)


@given(unit_dqs(shape=()), st.lists(st.floats(-2, 2), min_size=6, max_size=6))
def test_body_twist_kinematics(q0, w):
    """q(t) = q0 exp(w t / 2) solves q' = 1/2 q w for the body twist w."""
    w = A.from_vec6(np.array(w))
    h, t = 1e-5, 0.3
    q = lambda s: A.mul(q0, A.exp(0.5 * s * w))  # noqa: E731
    deriv = (q(t + h) - q(t - h)) / (2 * h)
    scale = 1 + np.abs(q0).max()
    np.testing.assert_allclose(deriv, 0.5 * A.mul(q(t), w), atol=1e-8 * scale)


@pytest.mark.parametrize("shape", BATCH_SHAPES)
def test_no_floating_point_errors_near_singularities(shape):
    """Every special angle through every kernel with division/overflow/invalid raising."""
    rng = np.random.default_rng(7)
    n = _size(shape)
    for theta in SPECIAL_ANGLES_LOG:
        axis = rng.standard_normal(shape + (3,))
        r = A.quat_from_axis_angle(axis, np.full(shape, theta))
        x = A.from_rotation_translation(r, rng.standard_normal(shape + (3,)))
        with np.errstate(divide="raise", over="raise", invalid="raise", under="ignore"):
            outs = [
                A.log(x),
                A.log(-x),
                A.log_shortest(x),
                A.log_decoupled(x),
                A.exp(A.log(x)),
                A.pow(x, 0.3),
                A.sclerp(A.IDENTITY, x, 0.5),
                A.sclerp(A.IDENTITY, -x, 0.5),
                A.normalize(x),
                A.inv(x),
                A.norm(x),
                A.translation(x, frame="body"),
                A.as_matrix(x),
                A.exp(A.log_decoupled(x)),
                A.exp_decoupled(A.log_decoupled(x)),
                A.quat_log(r),
                A.quat_exp(A.quat_log(r)),
            ]
        for out in outs:
            assert np.all(np.isfinite(out)), f"non-finite output at theta={theta}"
        assert n == 0 or outs[0].shape == shape + (8,)
