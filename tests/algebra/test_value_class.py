"""The thin frozen ``DualQuaternion`` value class agrees with the array functions.
Conventions: docs/conventions.md."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.algebra import DualQuaternion
from dqhybrid.testing import random_unit_dual_quaternions


@pytest.fixture
def xs():
    rng = np.random.default_rng(np.random.SeedSequence(42))
    return random_unit_dual_quaternions(rng, (2, 3)), random_unit_dual_quaternions(rng, (2, 3))


def test_is_frozen_and_read_only(xs):
    x = DualQuaternion(xs[0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        x.wxyz_wxyz = xs[1]
    with pytest.raises(ValueError, match="read-only"):
        x.wxyz_wxyz[0, 0, 0] = 5.0


def test_copies_its_input(xs):
    src = xs[0].copy()
    x = DualQuaternion(src)
    src[...] = 0.0
    np.testing.assert_array_equal(x.wxyz_wxyz, xs[0])
    assert x.wxyz_wxyz.dtype == np.float64
    np.testing.assert_array_equal(DualQuaternion([1, 0, 0, 0, 0, 0, 0, 0]).wxyz_wxyz, A.IDENTITY)


def test_operators_match_functions(xs):
    a, b = xs
    x, y = DualQuaternion(a), DualQuaternion(b)
    np.testing.assert_array_equal((x * y).wxyz_wxyz, A.mul(a, b))
    np.testing.assert_array_equal((x + y).wxyz_wxyz, a + b)
    np.testing.assert_array_equal((x - y).wxyz_wxyz, a - b)
    np.testing.assert_array_equal((-x).wxyz_wxyz, -a)
    np.testing.assert_array_equal((2.0 * x).wxyz_wxyz, 2.0 * a)
    np.testing.assert_array_equal((x * 2.0).wxyz_wxyz, 2.0 * a)
    np.testing.assert_array_equal(x[1].wxyz_wxyz, a[1])
    np.testing.assert_array_equal(np.asarray(x), a)
    assert x.shape == (2, 3)
    assert x[0, 0].shape == ()


def test_methods_match_functions(xs):
    a, _ = xs
    x = DualQuaternion(a)
    np.testing.assert_array_equal(x.conj().wxyz_wxyz, A.conj(a))
    np.testing.assert_array_equal(x.inv().wxyz_wxyz, A.inv(a))
    np.testing.assert_array_equal(x.normalize().wxyz_wxyz, A.normalize(a))
    np.testing.assert_array_equal(x.log().wxyz_wxyz, A.log(a))
    np.testing.assert_array_equal(x.pow(0.3).wxyz_wxyz, A.pow(a, 0.3))
    np.testing.assert_array_equal(x.norm(), A.norm(a))
    np.testing.assert_array_equal(x.rotation(), A.rotation(a))
    np.testing.assert_array_equal(x.translation(), A.translation(a))
    np.testing.assert_array_equal(x.translation(frame="body"), A.translation(a, frame="body"))
    np.testing.assert_array_equal(x.as_matrix(), A.as_matrix(a))


def test_constructors_match_functions(xs):
    a, _ = xs
    r, p = A.rotation(a), A.translation(a, frame="body")
    np.testing.assert_array_equal(
        DualQuaternion.from_rotation_translation(r, p, frame="body").wxyz_wxyz,
        A.from_rotation_translation(r, p, frame="body"),
    )
    m = A.as_matrix(a)
    np.testing.assert_array_equal(DualQuaternion.from_matrix(m).wxyz_wxyz, A.from_matrix(m))
    xi = A.log(a)
    np.testing.assert_array_equal(DualQuaternion.exp(xi).wxyz_wxyz, A.exp(xi))
    ident = DualQuaternion.identity((4,))
    assert ident.shape == (4,)
    np.testing.assert_array_equal(ident.wxyz_wxyz, np.tile(A.IDENTITY, (4, 1)))
    np.testing.assert_array_equal(DualQuaternion.identity().wxyz_wxyz, A.IDENTITY)


def test_inverse_and_identity(xs):
    x = DualQuaternion(xs[0])
    np.testing.assert_allclose((x * x.inv()).wxyz_wxyz, DualQuaternion.identity(x.shape).wxyz_wxyz, atol=1e-14)


def test_repr():
    x = DualQuaternion.from_rotation_translation([1, 0, 0, 0], [1, 2, 3])
    assert repr(x) == "DualQuaternion(1 + 0i + 0j + 0k + e(0 + 0.5i + 1j + 1.5k))"
    assert repr(DualQuaternion.identity((2, 3))) == "DualQuaternion(batch_shape=(2, 3))"


def test_no_value_equality():
    """eq=False: arrays are compared with numpy, not with ``==`` on the wrapper."""
    x = DualQuaternion(A.IDENTITY)
    assert x == x
    assert x != DualQuaternion(A.IDENTITY)
