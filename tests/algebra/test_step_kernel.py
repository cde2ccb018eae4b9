"""The written-out exact step ``dq_step_along_parts`` against the generic composition.

The compiled fast loop steps with :func:`dqhybrid.algebra._kernels.dq_step_along_parts`;
here it is checked against ``dq_renormalize(dqmul(x, dq_exp_pure(al mu, ga mu')))``, the
formula of the numpy path, built from functions checked against dqrobotics elsewhere.
Conventions: docs/conventions.md.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra import from_rotation_translation


def _reference(x, al, ga):
    e = K.dq_exp_pure(al * x[1], al * x[2], al * x[3], ga * x[5], ga * x[6], ga * x[7])
    return np.array(K.dq_renormalize(*K.dqmul(*x, *e)))


def _step(x, al, ga, series):
    q = x[1] * x[1] + x[2] * x[2] + x[3] * x[3]
    return np.array(K.dq_step_along_parts(*x, q, al, ga, *series(al * al * q)))


def _poses(rng, n, angle_scale):
    axis = rng.standard_normal((n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    half = 0.5 * angle_scale * rng.uniform(0.0, 1.0, n)
    q = np.column_stack([np.cos(half), np.sin(half)[:, None] * axis])
    return from_rotation_translation(q, rng.uniform(-2.0, 2.0, (n, 3))).T


@pytest.mark.parametrize("angle_scale", [1e-9, 1e-3, 1.0, np.pi, 2 * np.pi])
@pytest.mark.parametrize("series,bound", [(K.exp_series, K.EXP_SERIES_BOUND), (K.exp_series_short, K.EXP_SHORT_BOUND)])
def test_step_along_parts_equals_the_generic_composition(angle_scale, series, bound):
    rng = np.random.default_rng(11)
    x = _poses(rng, 2000, angle_scale)
    # gains up to the series bound (|mu| <= 1) and of both signs
    al = rng.uniform(-1.0, 1.0, x.shape[1]) * np.sqrt(bound)
    ga = rng.uniform(-0.2, 0.2, x.shape[1])
    got = _step(x, al, ga, series)
    ref = _reference(x, al, ga)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14)
    # and the result is unit to round-off (as the reference is)
    r, d = got[:4], got[4:]
    assert np.max(np.abs(np.sum(r * r, axis=0) - 1.0)) <= 1e-15
    assert np.max(np.abs(np.sum(r * d, axis=0))) <= 5e-15


def test_step_along_parts_zero_twist_is_the_projection():
    x = _poses(np.random.default_rng(3), 50, 1.0)
    got = _step(x, np.zeros(50), np.zeros(50), K.exp_series)
    np.testing.assert_allclose(got, np.array(K.dq_renormalize(*x)), rtol=0, atol=5e-16)


@settings(max_examples=200, deadline=None)
@given(
    q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: sum(c * c for c in v) > 1e-6),
    t=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    al=st.floats(-0.07, 0.07),
    ga=st.floats(-1.0, 1.0),
)
def test_step_along_parts_property(q, t, al, ga):
    q = np.array(q) / np.linalg.norm(q)
    x = from_rotation_translation(q, np.array(t))
    got = _step(x, al, ga, K.exp_series)
    np.testing.assert_allclose(got, _reference(x, al, ga), rtol=0, atol=2e-15 * (1.0 + np.linalg.norm(t)))
