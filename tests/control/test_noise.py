"""Measurement models, the adversarial trap and switching under random noise."""

import numpy as np
import pytest
from helpers import numpy_batch

from dqhybrid import algebra as A
from dqhybrid.control import (
    AdversarialTrap,
    Discontinuous,
    EtaGaussian,
    EtaSinusoid,
    HybridHysteresis,
    ManifoldGaussian,
    NoNoise,
    NormalizedRandom,
    OrnsteinUhlenbeckEta,
)
from dqhybrid.testing import random_unit_dual_quaternions


def pose(eta0, p=(1.0, 0.5, -0.2)):
    return A.from_rotation_translation(A.quat_from_axis_angle([0.3, 1, 0.2], 2 * np.arccos(eta0)), p, frame="body")


def test_eta_gaussian_perturbs_eta_only():
    rng = np.random.default_rng(0)
    x = random_unit_dual_quaternions(rng, (1000,))
    z = rng.standard_normal((1000, 1))
    y, _ = EtaGaussian(0.4).measure(0.0, x, z)
    np.testing.assert_array_equal(y[:, 1:], x[:, 1:])
    np.testing.assert_allclose(y[:, 0] - x[:, 0], 0.4 * z[:, 0])
    yn, _ = EtaGaussian(0.4, renormalize=True).measure(0.0, x, z)
    assert np.all(A.is_unit(yn))


def test_manifold_and_normalized_models_stay_unit_and_are_centred():
    rng = np.random.default_rng(2)
    x = np.broadcast_to(pose(0.5), (20000, 8))
    y, _ = ManifoldGaussian(0.05, 0.02).measure(0.0, x, rng.standard_normal((20000, 6)))
    assert np.all(A.is_unit(y))
    rel = A.mul(A.conj(x), y)
    rot = 2 * rel[:, 1:4] / np.maximum(rel[:, :1], 1e-300)  # small-angle rotation vectors
    np.testing.assert_allclose(rot.std(axis=0), 0.05, rtol=0.03)
    y2, _ = NormalizedRandom(0.01).measure(0.0, x, rng.standard_normal((20000, 8)))
    assert np.all(A.is_unit(y2))
    assert np.max(np.abs(y2 - x)) < 0.03


def test_ou_noise_has_the_stated_stationary_std_and_correlation():
    model = OrnsteinUhlenbeckEta(std=0.2, tau=0.5)
    rng = np.random.default_rng(3)
    x = np.broadcast_to(A.IDENTITY, (4000, 8))
    state = model.initial_state((4000,))
    dt = 0.05
    samples = []
    for _ in range(200):
        y, state = model.measure(0.0, x, rng.standard_normal((4000, 1)), state, dt)
        samples.append(y[:, 0] - 1.0)
    s = np.array(samples[100:])  # stationary part
    assert s.std() == pytest.approx(0.2, rel=0.03)
    lag = int(round(0.5 / dt))
    corr = np.mean(s[lag:] * s[:-lag]) / s.var()
    assert corr == pytest.approx(np.exp(-1.0), abs=0.03)


def test_deterministic_models():
    x = pose(0.1)
    y, _ = AdversarialTrap(0.2).measure(0.0, x)
    assert y[0] == pytest.approx(0.1 - 0.2)
    y, _ = AdversarialTrap(0.2).measure(0.0, pose(-0.1))
    assert y[0] == pytest.approx(-0.1 + 0.2)
    y, _ = EtaSinusoid(0.1, 2.0).measure(0.125, x)
    assert y[0] == pytest.approx(0.1 + 0.1 * np.sin(2 * np.pi * 2.0 * 0.125))
    y, _ = NoNoise().measure(0.0, x)
    np.testing.assert_array_equal(y, x)


@pytest.mark.parametrize(
    "factory,match",
    [
        (lambda: EtaGaussian(-0.1), r"std >= 0"),
        (lambda: EtaGaussian(np.nan), r"std >= 0 and finite"),
        (lambda: OrnsteinUhlenbeckEta(0.1, 0.0), r"tau > 0"),
        (lambda: ManifoldGaussian(-1.0), r"std_rotation >= 0"),
        (lambda: NormalizedRandom(np.inf), r"magnitude >= 0 and finite"),
        (lambda: AdversarialTrap(-0.2), r"alpha >= 0"),
        (lambda: EtaSinusoid(0.1, -1.0), r"frequency_hz >= 0"),
    ],
)
def test_bad_noise_parameters(factory, match):
    with pytest.raises(ValueError, match=match):
        factory()


def test_stochastic_model_without_draws_is_refused():
    with pytest.raises(ValueError, match="needs standard normal draws"):
        EtaGaussian(0.1).measure(0.0, A.IDENTITY)


TRAP_ALPHA = 0.2


def _trap_run(controller, horizon=30.0):
    x0 = np.stack([pose(e) for e in (0.15, 0.05, -0.05, -0.15)])
    traj, summary = numpy_batch(controller, x0, horizon, 0.01, measurement=AdversarialTrap(TRAP_ALPHA), seed=0)
    return traj, summary


def test_adversarial_trap_holds_the_discontinuous_law():
    traj, summary = _trap_run(Discontinuous(1.0))
    assert np.max(np.abs(traj.x[:, :, 0])) <= TRAP_ALPHA + 1e-12
    assert np.all(summary.n_switches > 100)


@pytest.mark.parametrize("delta", [0.21, 0.3, 0.4])
def test_hybrid_with_delta_above_alpha_escapes_the_trap(delta):
    traj, summary = _trap_run(HybridHysteresis(1.0, 1.0, delta))
    np.testing.assert_allclose(np.abs(traj.x[-1, :, 0]), 1.0, atol=1e-6)
    assert np.all(summary.n_switches <= 1)


@pytest.mark.parametrize("delta", [0.1, 0.19])
def test_hybrid_with_delta_below_alpha_stays_trapped(delta):
    traj, summary = _trap_run(HybridHysteresis(1.0, 1.0, delta))
    assert np.max(np.abs(traj.x[-1, :, 0])) <= TRAP_ALPHA + 1e-12
    assert np.all(summary.n_switches > 100)


def test_discontinuous_switches_far_more_than_hybrid_under_random_noise():
    # eta0 = 0.001 (near the discontinuity), std 0.1 noise on eta, 200 seeds each.
    x0 = pose(0.001)
    noise = EtaGaussian(0.1)
    n = 200
    disc = numpy_batch(
        Discontinuous(2.0), x0, 5.0, 0.01, measurement=noise, seed=11, trial_ids=np.arange(n), summaries_only=True
    )
    hyb = numpy_batch(
        HybridHysteresis(2.0, 2.0, 0.3),
        x0,
        5.0,
        0.01,
        measurement=noise,
        seed=11,
        trial_ids=np.arange(n),
        summaries_only=True,
    )
    from scipy.stats import mannwhitneyu

    # One-sided rank test: p < 1e-9 cannot happen by luck if the two laws
    # switched alike; the mean must also differ by an order of magnitude.
    p = mannwhitneyu(disc.n_switches, hyb.n_switches, alternative="greater").pvalue
    assert p < 1e-9
    assert disc.n_switches.mean() > 10 * max(hyb.n_switches.mean(), 0.1)
