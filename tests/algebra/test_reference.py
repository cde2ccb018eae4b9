"""Reference values: the basis multiplication table, closed forms, named edge cases.

The tables below are written out by hand from the definitions (Hamilton:
i^2 = j^2 = k^2 = ijk = -1; dual unit: e^2 = 0, e commutes with everything),
independently of the implementation. Conventions: docs/conventions.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.testing import assert_dq_close

BASIS = ["1", "i", "j", "k", "e", "ei", "ej", "ek"]

#: TABLE[row][col] = BASIS[row] * BASIS[col]; "0" is zero, "-" a minus sign.
TABLE = [
    # 1     i      j      k      e      ei     ej     ek
    ["1", "i", "j", "k", "e", "ei", "ej", "ek"],  # 1
    ["i", "-1", "k", "-j", "ei", "-e", "ek", "-ej"],  # i
    ["j", "-k", "-1", "i", "ej", "-ek", "-e", "ei"],  # j
    ["k", "j", "-i", "-1", "ek", "ej", "-ei", "-e"],  # k
    ["e", "ei", "ej", "ek", "0", "0", "0", "0"],  # e
    ["ei", "-e", "ek", "-ej", "0", "0", "0", "0"],  # ei
    ["ej", "-ek", "-e", "ei", "0", "0", "0", "0"],  # ej
    ["ek", "ej", "-ei", "-e", "0", "0", "0", "0"],  # ek
]


def basis(name):
    """The basis element ``name`` (optionally with a leading ``-``) as an (8,) array."""
    out = np.zeros(8)
    if name == "0":
        return out
    sign = -1.0 if name.startswith("-") else 1.0
    out[BASIS.index(name.lstrip("-"))] = sign
    return out


@pytest.mark.parametrize("row", range(8), ids=BASIS)
@pytest.mark.parametrize("col", range(8), ids=BASIS)
def test_basis_multiplication_table(row, col):
    a, b = basis(BASIS[row]), basis(BASIS[col])
    expected = basis(TABLE[row][col])
    np.testing.assert_array_equal(A.mul(a, b), expected)
    # the same product through both Hamilton operators
    np.testing.assert_array_equal(A.hamiplus8(a) @ b, expected)
    np.testing.assert_array_equal(A.haminus8(b) @ a, expected)


def test_whole_table_at_once_by_broadcasting():
    rows = np.stack([basis(n) for n in BASIS])
    got = A.mul(rows[:, None, :], rows[None, :, :])
    expected = np.stack([[basis(TABLE[r][c]) for c in range(8)] for r in range(8)])
    np.testing.assert_array_equal(got, expected)


def test_quaternion_table():
    q = {n: basis(n)[:4] for n in ["1", "i", "j", "k"]}
    for r in "1ijk":
        for c in "1ijk":
            np.testing.assert_array_equal(A.quat_mul(q[r], q[c]), basis(TABLE[BASIS.index(r)][BASIS.index(c)])[:4])


def test_named_identities():
    one, i, j, k, e = (basis(n) for n in ["1", "i", "j", "k", "e"])
    np.testing.assert_array_equal(A.mul(e, e), np.zeros(8))  # e^2 = 0
    np.testing.assert_array_equal(A.mul(e, i), A.mul(i, e))  # e i = i e
    np.testing.assert_array_equal(A.mul(i, j), k)  # i j = k
    np.testing.assert_array_equal(A.mul(j, i), -k)  # j i = -k
    np.testing.assert_array_equal(A.mul(A.mul(i, j), k), -one)  # i j k = -1
    np.testing.assert_array_equal(A.conj(i + e), -i + e)  # (i + e)* = -i + e
    np.testing.assert_array_equal(A.IDENTITY, one)
    assert not A.IDENTITY.flags.writeable


# --- closed forms ---------------------------------------------------------


def test_norm_inverse_and_normalize_closed_forms():
    # x = 2 + e 3:  |x| = 2 + e 3,  x^-1 = 1/2 - e 3/4
    x = np.array([2.0, 0, 0, 0, 3.0, 0, 0, 0])
    np.testing.assert_allclose(A.norm(x), [2.0, 3.0])
    np.testing.assert_allclose(A.squared_norm(x), [4.0, 12.0])
    np.testing.assert_allclose(A.inv(x), [0.5, 0, 0, 0, -0.75, 0, 0, 0])
    # 1 + e has inverse 1 - e
    np.testing.assert_array_equal(A.inv(basis("1") + basis("e")), basis("1") - basis("e"))
    # normalize: r / n0, d / n0 - r n1 / n0^2
    np.testing.assert_allclose(A.normalize([2.0, 0, 0, 0, 1.0, 0, 0, 0]), A.IDENTITY, atol=1e-16)
    np.testing.assert_allclose(A.normalize([2.0, 0, 0, 0, 0, 1.0, 0, 0]), [1, 0, 0, 0, 0, 0.5, 0, 0])
    # rounded initial state of the paper's experiment 1 (NOTES.md, ambiguity 3)
    x1 = np.array([0.001, 0.72, 0.06, 0.69, -55.15, -2.52, 36.71, -0.59])
    u = A.normalize(x1)
    r = x1[:4] / np.linalg.norm(x1[:4])
    np.testing.assert_allclose(u[:4], r)
    np.testing.assert_allclose(u[4:], x1[4:] / np.linalg.norm(x1[:4]) - r * np.dot(r, x1[4:]) / np.linalg.norm(x1[:4]))
    assert A.is_unit(u)


def test_rotation_about_z_closed_form():
    theta = 0.7
    x = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 2.0], theta), [0, 0, 0])
    np.testing.assert_allclose(x, [math.cos(theta / 2), 0, 0, math.sin(theta / 2), 0, 0, 0, 0])
    np.testing.assert_allclose(A.log(x), [0, 0, 0, theta / 2, 0, 0, 0, 0])
    np.testing.assert_allclose(
        A.pow(x, 0.25), A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], theta / 4), [0, 0, 0])
    )
    m = A.as_matrix(x)
    c, s = math.cos(theta), math.sin(theta)
    np.testing.assert_allclose(m, [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-16)


def test_pure_translation_closed_forms():
    p = np.array([1.0, -2.0, 0.5])
    x = A.from_rotation_translation(A.IDENTITY[:4], p)
    np.testing.assert_array_equal(x, [1, 0, 0, 0, 0, 0.5, -1.0, 0.25])
    np.testing.assert_array_equal(A.translation(x), p)
    np.testing.assert_array_equal(A.translation(x, frame="body"), p)
    np.testing.assert_array_equal(A.exp(A.from_vec6([0, 0, 0, *(p / 2)])), x)
    np.testing.assert_array_equal(A.log(x), [0, 0, 0, 0, 0, *(p / 2)])
    np.testing.assert_array_equal(A.log_decoupled(x), [0, 0, 0, 0, 0, *(p / 2)])
    np.testing.assert_allclose(A.sclerp(A.IDENTITY, x, 0.5), A.from_rotation_translation([1, 0, 0, 0], p / 2))


def test_log_of_screw_along_its_axis():
    """Rotation by theta about n, translation d n along n: log = theta/2 n + e d/2 n."""
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    theta, d = 2.5, 1.3
    x = A.from_rotation_translation(A.quat_from_axis_angle(n, theta), d * n)
    np.testing.assert_allclose(A.log(x), [0, *(theta / 2 * n), 0, *(d / 2 * n)], atol=1e-15)


def test_log_of_rotation_about_a_shifted_axis():
    """x = t r t* with t = 1 + e c/2 (rotation about an axis through c): log = a + e c x a."""
    theta, c = 1.1, np.array([1.0, 0.0, 0.0])
    a = np.array([0, 0, theta / 2])
    t = A.from_rotation_translation([1, 0, 0, 0], c)
    r = A.from_rotation_translation(A.quat_exp(a), [0, 0, 0])
    x = A.mul(A.mul(t, r), A.conj(t))
    np.testing.assert_allclose(A.log(x), [0, *a, 0, *np.cross(c, a)], atol=1e-15)
    # the decoupled log instead carries half the translation: p = c - R c
    p = c - A.quat_rotate(A.quat_exp(a), c)
    np.testing.assert_allclose(A.translation(x), p, atol=1e-15)
    np.testing.assert_allclose(A.log_decoupled(x), [0, *a, 0, *(p / 2)], atol=1e-15)


def test_two_translation_frames_closed_form():
    """Rotation by pi/2 about z, p_ref = (1, 0, 0): p_body = r* p_ref r = (0, -1, 0)."""
    r = A.quat_from_axis_angle([0, 0, 1], math.pi / 2)
    x = A.from_rotation_translation(r, [1.0, 0, 0], frame="reference")
    np.testing.assert_allclose(A.translation(x, frame="body"), [0, -1.0, 0], atol=1e-15)
    # r = c + c k: d = 1/2 i (c + c k) = 1/2 (c i - c j) (reference),
    #              d = 1/2 (c + c k) i = 1/2 (c i + c j) (body)
    c = math.sqrt(0.5)
    np.testing.assert_allclose(x[4:], 0.5 * np.array([0, c, -c, 0]), atol=1e-16)
    xb = A.from_rotation_translation(r, [1.0, 0, 0], frame="body")
    np.testing.assert_allclose(xb[4:], 0.5 * np.array([0, c, c, 0]), atol=1e-16)
    np.testing.assert_allclose(A.translation(xb), [0, 1.0, 0], atol=1e-15)


def test_paper_poses_use_body_frame_translations():
    """Experiment 6 of the paper prints x0 and x_d with body-frame translations (2-decimal rounding)."""
    x0 = A.normalize([-0.31, -0.67, 0.67, -0.05, -0.06, -0.31, -0.31, 0.40])
    xd = A.normalize([0, 0.707, 0.707, 0, 0.28, -0.38, 0.38, 0.28])
    np.testing.assert_allclose(A.translation(x0, frame="body"), [-0.39, -0.29, -1.09], atol=0.01)
    np.testing.assert_allclose(A.translation(xd, frame="body"), [-0.79, 0.00, -1.07], atol=0.01)
    _, angle = A.quat_as_axis_angle(A.rotation(x0))
    assert abs(angle - (math.pi + 0.63)) < 0.01


def test_exp_group_vs_decoupled_closed_form():
    """For a = (0, 0, phi), b = (bx, 0, 0): exp(a + e b) = r + e sinc(phi) b (b orthogonal to a),
    while DQ Robotics' exp gives r + e b r."""
    phi, bx = 0.8, 0.6
    xi = np.array([0, 0, 0, phi, 0, bx, 0, 0])
    r = np.array([math.cos(phi), 0, 0, math.sin(phi)])
    np.testing.assert_allclose(A.exp(xi), [*r, 0, bx * math.sin(phi) / phi, 0, 0], atol=1e-16)
    br = A.quat_mul([0, bx, 0, 0], r)
    np.testing.assert_allclose(A.exp_decoupled(xi), [*r, *br], atol=1e-16)


def test_hamilton_matrices_closed_forms():
    np.testing.assert_array_equal(A.hamiplus8(A.IDENTITY), np.eye(8))
    np.testing.assert_array_equal(A.haminus8(A.IDENTITY), np.eye(8))
    expected = np.zeros((8, 8))
    expected[4:, :4] = np.eye(4)
    np.testing.assert_array_equal(A.hamiplus8(basis("e")), expected)
    np.testing.assert_array_equal(A.haminus8(basis("e")), expected)
    # block lower triangular with the primary block repeated
    x = np.arange(1.0, 9.0)
    for h in (A.hamiplus8(x), A.haminus8(x)):
        np.testing.assert_array_equal(h[:4, 4:], 0)
        np.testing.assert_array_equal(h[:4, :4], h[4:, 4:])
    np.testing.assert_array_equal(A.hamiplus8(x)[:4, :4], A.hamiplus4(x[:4]))
    np.testing.assert_array_equal(A.hamiplus4([0, 1.0, 0, 0]) @ [0, 0, 1.0, 0], [0, 0, 0, 1.0])  # i j = k
    np.testing.assert_array_equal(A.haminus4([0, 0, 1.0, 0]) @ [0, 1.0, 0, 0], [0, 0, 0, 1.0])


def test_vec6_layout():
    xi = np.array([0, 1.0, 2, 3, 0, 4, 5, 6])
    np.testing.assert_array_equal(A.vec6(xi), [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(A.from_vec6([1, 2, 3, 4, 5, 6]), xi)


def test_body_twist_layout():
    """2 q* q' = w_r + e (p' + w_r x p) for q = r + e 1/2 r p (the paper's eq. generalized_spatial_velocity)."""
    w_r = np.array([0.3, -0.2, 0.5])
    p0, v = np.array([1.0, 2.0, -1.0]), np.array([0.1, 0.4, -0.3])

    def q(t):
        return A.from_rotation_translation(A.quat_exp(0.5 * t * w_r), p0 + v * t, frame="body")

    t, h = 0.4, 1e-6
    dq = (q(t + h) - q(t - h)) / (2 * h)
    twist = 2 * A.mul(A.conj(q(t)), dq)
    p = p0 + v * t
    np.testing.assert_allclose(
        A.vec6(np.where(np.abs(twist) < 1e-9, 0.0, twist)), [*w_r, *(v + np.cross(w_r, p))], atol=1e-8
    )
    # the spatial twist 2 q' q* is the body twist seen from the reference frame: q w q*
    spatial = 2 * A.mul(dq, A.conj(q(t)))
    np.testing.assert_allclose(spatial, A.mul(A.mul(q(t), twist), A.conj(q(t))), atol=1e-8)


# --- named edge cases ----------------------------------------------------


def test_log_of_identity_and_minus_identity():
    np.testing.assert_array_equal(A.log(A.IDENTITY), np.zeros(8))
    with pytest.raises(ValueError, match=r"primary part of exactly -1"):
        A.log(-A.IDENTITY)
    # -1 + e d with a pure translation part is still the singular point
    with pytest.raises(ValueError, match=r"primary part of exactly -1"):
        A.log(-A.from_rotation_translation([1, 0, 0, 0], [1, 2, 3]))


def test_log_at_rotation_by_pi_and_just_below_2pi():
    # theta = pi: r_w = cos(pi/2) ~ 6e-17; log's primary part is pi/2 n
    x = A.from_rotation_translation(A.quat_from_axis_angle([0, 1, 0], math.pi), [1, 0, 0])
    np.testing.assert_allclose(A.log(x)[1:4], [0, math.pi / 2, 0], atol=1e-15)
    # theta = 2 pi - 1e-9: primary part near -1, |primary(log)| = pi - 5e-10
    x = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 2 * math.pi - 1e-9), [0, 0, 0])
    np.testing.assert_allclose(A.log(x)[1:4], [0, 0, math.pi - 5e-10], atol=1e-15)
    assert_dq_close(A.exp(A.log(x)), x, atol=1e-15)


def test_tiny_angles_are_exact():
    for theta in (1e-300, 1e-20, 1e-9):
        r = A.quat_from_axis_angle([1, 0, 0], theta)
        x = A.from_rotation_translation(r, [1.0, 2.0, 3.0])
        xi = A.log(x)
        np.testing.assert_allclose(xi[1:4], [theta / 2, 0, 0], rtol=1e-15, atol=0)
        assert_dq_close(A.exp(xi), x, atol=1e-15)
        np.testing.assert_allclose(A.quat_log(r), [theta / 2, 0, 0], rtol=1e-15, atol=0)


def test_exp_of_zero_and_of_minus_identity_screw():
    np.testing.assert_array_equal(A.exp(np.zeros(8)), A.IDENTITY)
    # exp(pi n) = -1 for any unit n: a full 2 pi turn reaches the other sheet of the cover
    np.testing.assert_allclose(A.exp([0, 0, math.pi, 0, 0, 0, 0, 0]), -A.IDENTITY, atol=1e-15)


def test_sign_is_kept_everywhere():
    x = A.from_rotation_translation(A.quat_from_axis_angle([1, 1, 0], 2.0), [1, 2, 3])
    assert not np.allclose(A.log(x), A.log(-x))
    np.testing.assert_allclose(A.mul(x, -x), -A.mul(x, x))
    np.testing.assert_array_equal(A.translation(-x), A.translation(x))
    np.testing.assert_allclose(A.rotation(-x), -A.rotation(x))
    assert_dq_close(A.sclerp(x, -x, 1.0, shortest=True), x, atol=1e-15)
    np.testing.assert_allclose(A.log_shortest(-x), A.log(x))


def test_quaternion_axis_angle_edge_cases():
    axis, angle = A.quat_as_axis_angle([1.0, 0, 0, 0])
    np.testing.assert_array_equal(axis, [1, 0, 0])
    assert angle == 0.0
    axis, angle = A.quat_as_axis_angle([-1.0, 0, 0, 0])
    assert angle == pytest.approx(2 * math.pi)
    np.testing.assert_allclose(A.quat_from_axis_angle([0, 0, 5.0], 2 * math.pi), [-1, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(
        A.quat_rotate(A.quat_from_axis_angle([0, 0, 1], math.pi / 2), [1.0, 0, 0]), [0, 1.0, 0], atol=1e-15
    )
    np.testing.assert_allclose(A.quat_inv([2.0, 0, 0, 0]), [0.5, 0, 0, 0])
    np.testing.assert_allclose(A.quat_norm([3.0, 4.0, 0, 0]), 5.0)


def test_empty_batches():
    x = np.zeros((0, 8))
    assert A.mul(x, x).shape == (0, 8)
    assert A.log(x).shape == (0, 8)
    assert A.exp(x).shape == (0, 8)
    assert A.hamiplus8(x).shape == (0, 8, 8)
    assert A.as_matrix(x).shape == (0, 4, 4)
    assert A.from_matrix(np.zeros((0, 4, 4))).shape == (0, 8)
    assert A.translation(x).shape == (0, 3)
