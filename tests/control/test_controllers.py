"""Controllers of dqhybrid.control: outputs, sets, equilibria, closed forms, bad parameters."""

import numpy as np
import pytest
from helpers import simulate_sampled

from dqhybrid import algebra as A
from dqhybrid.control import (
    Continuous,
    ContinuousLog,
    Discontinuous,
    HybridAttitude,
    HybridHysteresis,
)
from dqhybrid.testing import random_unit_dual_quaternions

ALL = [
    HybridHysteresis(1.0, 2.0, 0.3),
    Discontinuous(1.5),
    Continuous(1.0, 2.0),
    ContinuousLog(0.7),
    HybridAttitude(1.0, 0.3),
]


def pose(eta0, p=(1.0, -2.0, 0.5), axis=(1.0, 2.0, -1.0)):
    r = A.quat_from_axis_angle(axis, 2.0 * np.arccos(eta0))
    return A.from_rotation_translation(r, p, frame="body")


@pytest.mark.parametrize("c", ALL, ids=lambda c: type(c).__name__)
@pytest.mark.parametrize("shape", [(), (1,), (5,), (3, 1, 2)])
def test_output_is_a_pure_dual_quaternion(c, shape):
    rng = np.random.default_rng(1)
    x = random_unit_dual_quaternions(rng, shape)
    m = c.initial_memory(0.0, x)
    assert m.shape == shape + (c.n_memory,)
    w = c.twist(x, m[..., 0])
    assert w.shape == shape + (8,)
    np.testing.assert_array_equal(c.output(0.0, x, m), w[..., [1, 2, 3, 5, 6, 7]])
    assert np.all(w[..., 0] == 0.0) and np.all(w[..., 4] == 0.0)
    assert np.all(np.isfinite(w))


@pytest.mark.parametrize("c", ALL, ids=lambda c: type(c).__name__)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_equilibria_are_plus_minus_one(c, sign):
    x = sign * A.IDENTITY
    m = c.initial_memory(0.0, x)[..., 0]
    if isinstance(c, ContinuousLog) and sign < 0:
        with pytest.raises(ValueError, match="eta = -1"):
            c.twist(x, m)
        return
    np.testing.assert_array_equal(c.twist(x, m), np.zeros(8))


def test_hybrid_twist_formula():
    c = HybridHysteresis(k1=2.0, k2=3.0, delta=0.2)
    x = np.array([0.5, 0.5, 0.5, 0.5, -0.25, 0.1, 0.2, 0.05])
    w = c.twist(x, -1.0)
    np.testing.assert_allclose(w, [0, 2 * 0.5, 2 * 0.5, 2 * 0.5, 0, -3 * 0.5 * 0.1, -3 * 0.5 * 0.2, -3 * 0.5 * 0.05])


def test_hysteresis_sets_and_jump():
    c = HybridHysteresis(1.0, 1.0, 0.3)
    y = pose(-0.35)
    assert c.jump_margin(0.0, y, [1.0]) == pytest.approx(0.05)
    assert c.flow_margin(0.0, y, [1.0]) == pytest.approx(-0.05)
    assert c.update(0.0, y, [1.0]) == -1.0
    assert c.update(0.0, pose(-0.25), [1.0]) == 1.0  # inside the hysteresis band: no jump
    assert c.update(0.0, pose(0.25), [-1.0]) == -1.0
    assert c.update(0.0, pose(0.35), [-1.0]) == 1.0


def test_discontinuous_matches_printed_formula_on_unit_quaternions():
    k = 0.8
    c = Discontinuous(k)
    for eta in (0.7, 0.2, -0.2, -0.7):
        x = pose(eta)
        eta_, mu, etad, mud = x[0], x[1:4], x[4], x[5:8]
        ang = np.arccos(eta_) - (np.pi if eta_ < 0 else 0.0)
        v = eta_ * mud - etad * mu - np.cross(mu, mud)
        expected = -2 * k * np.concatenate([[0], ang * mu / np.linalg.norm(mu), [0], v])
        np.testing.assert_allclose(c.twist(x, c.update(0.0, x, [1.0])[0]), expected, atol=1e-14)


def test_discontinuous_is_stable_near_mu_zero_and_for_eta_outside_unit_interval():
    c = Discontinuous(1.0)
    for eps in (1e-3, 1e-8, 1e-14, 0.0):
        x = A.normalize(np.array([1.0, eps, 0, 0, 0, 0.1, 0, 0]))
        w = c.twist(x, 1.0)
        assert np.all(np.isfinite(w))
        # acos(eta)/|mu| = asin(|mu|)/|mu| on unit quaternions with eta > 0 (-> 1 as mu -> 0)
        m = abs(x[1])
        ratio = np.arcsin(m) / m if m > 0 else 1.0
        np.testing.assert_allclose(w[1], -2.0 * ratio * x[1], rtol=1e-14, atol=1e-300)
    y = np.array([1.3, 0.1, 0, 0, 0, 0, 0, 0])  # noisy eta beyond 1
    w = c.twist(y, c.update(0.0, y, [1.0])[0])
    assert np.all(np.isfinite(w)) and abs(w[1]) <= 2.0 * np.pi


def test_branch_switch_counts():
    c = Discontinuous(1.0)
    assert c.update(0.0, pose(-0.01), [1.0]) == -1.0
    assert c.update(0.0, pose(0.01), [-1.0]) == 1.0


def test_closed_form_eta_with_constant_h_sampled_converges_first_order():
    k1, eta0 = 1.5, -0.6
    c = HybridHysteresis(k1, 1.0, 0.9)  # wide band: h stays 1 from eta0 = -0.6
    errors = []
    for T in (0.02, 0.01, 0.005):
        tr = simulate_sampled(c, pose(eta0), 4.0, T, h0=1.0)
        exact = np.tanh(0.5 * k1 * tr.t + np.arctanh(eta0))
        errors.append(np.max(np.abs(tr.x[:, 0] - exact)))
        assert tr.n_switches == 0
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)  # first order in T (zero-order hold)


@pytest.mark.parametrize(
    "delta,expected", [(0.15, -1.0), (0.95, 1.0)], ids=["small-delta-nearer", "large-delta-unwinds"]
)
def test_unwinding_versus_delta(delta, expected):
    tr = simulate_sampled(HybridHysteresis(5.0, 5.0, delta), pose(-0.9), 8.0, 0.001, h0=1.0)
    assert tr.x[-1, 0] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("c", [Continuous(5.0, 5.0), ContinuousLog(5.0)], ids=lambda c: type(c).__name__)
def test_continuous_laws_unwind(c):
    tr = simulate_sampled(c, pose(-0.9), 8.0, 0.001)
    assert tr.x[-1, 0] == pytest.approx(1.0, abs=1e-6)
    travelled = np.sum(tr.period * np.linalg.norm(tr.twist[:, :3], axis=-1))
    shortest = 2 * np.arccos(0.9)
    assert travelled > 2 * np.pi - shortest - 1e-2  # the long way round


def test_continuous_log_closed_form():
    k = 0.9
    x0 = pose(0.3)
    tr = simulate_sampled(ContinuousLog(k), x0, 3.0, 0.01)
    # w = -2k log(q) commutes with q: the held-twist step is exactly
    # q_{n+1} = exp((1 - kT) log q_n), so log q_n = (1 - kT)^n log q_0.
    n = np.arange(tr.t.size)
    exact = A.exp(((1 - k * tr.period) ** n)[:, None] * A.log(x0))
    np.testing.assert_allclose(tr.x, exact, atol=1e-12)


@pytest.mark.parametrize(
    "factory,match",
    [
        (lambda: HybridHysteresis(1.0, 1.0, 0.0), r"delta in \(0, 1\)"),
        (lambda: HybridHysteresis(1.0, 1.0, 1.0), r"delta in \(0, 1\)"),
        (lambda: HybridHysteresis(1.0, 1.0, -0.1), r"delta in \(0, 1\)"),
        (lambda: HybridHysteresis(0.0, 1.0, 0.3), r"k1 > 0"),
        (lambda: HybridHysteresis(1.0, -2.0, 0.3), r"k2 > 0"),
        (lambda: HybridHysteresis(np.inf, 1.0, 0.3), r"k1 > 0 and finite"),
        (lambda: HybridHysteresis(1.0, 1.0, np.nan), r"delta in"),
        (lambda: Discontinuous(0.0), r"k > 0"),
        (lambda: ContinuousLog(-1.0), r"k > 0"),
        (lambda: Continuous(1.0, np.nan), r"k2 > 0"),
        (lambda: HybridAttitude(1.0, 1.5), r"delta in"),
    ],
)
def test_bad_parameters(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_bad_parameter_type_and_h0():
    with pytest.raises(TypeError, match="k1 to be a real number"):
        HybridHysteresis("fast", 1.0, 0.3)
    with pytest.raises(ValueError, match=r"h0 in \{-1, 1\}"):
        HybridHysteresis(1.0, 1.0, 0.3, h0=0.5)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 8\)"):
        HybridHysteresis(1.0, 1.0, 0.3).twist(np.zeros(7), 1.0)
