"""The compiled kernel on the counter stream of dqhybrid.streams.counter, and the exp series its fast loop uses."""

import numpy as np
import pytest
from helpers import numpy_batch

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra import normalize
from dqhybrid.control import Continuous, EtaGaussian, HybridHysteresis, ManifoldGaussian
from dqhybrid.montecarlo import run_batch


def test_exp_series_accuracy():
    from fractions import Fraction

    for s in (0.0, 1e-8, 1e-4, 3e-3, K.EXP_SERIES_BOUND):
        fs = Fraction(s)
        terms = range(30)
        fact = [1]
        for i in range(1, 64):
            fact.append(fact[-1] * i)
        sinc = sum(Fraction((-1) ** n, fact[2 * n + 1]) * fs**n for n in terms)
        cos = sum(Fraction((-1) ** n, fact[2 * n]) * fs**n for n in terms)
        c2 = sum(Fraction((-1) ** n * 2 * n, fact[2 * n + 1]) * fs ** (n - 1) for n in range(1, 30))
        got = K.exp_series(s)
        for g, ref in zip(got, (sinc, c2, cos)):
            assert abs(g - float(ref)) <= 4e-16 * abs(float(ref))


def test_dq_exp_uses_series_bit_identically():
    a = np.array([1e-3, -2e-3, 4e-2])
    e1 = K.dq_exp_pure(*a, 0.3, -0.1, 0.2)
    e2 = K.dq_exp_pure_small(*a, 0.3, -0.1, 0.2)
    assert all(float(p) == float(q) for p, q in zip(e1, e2))


@pytest.mark.parametrize(
    "controller,measurement",
    [
        (HybridHysteresis(1.0, 0.8, 0.3), EtaGaussian(0.3)),
        (Continuous(1.0, 0.8), EtaGaussian(0.2)),
        (HybridHysteresis(1.0, 0.8, 0.3), ManifoldGaussian(0.2, 0.1)),
    ],
)
def test_kernel_matches_numpy_on_counter_stream(controller, measurement):
    x0 = normalize(np.random.default_rng(3).standard_normal((24, 8)))
    ref = numpy_batch(
        controller, x0, 2.0, 0.01, measurement=measurement, seed=11, summaries_only=True, noise_source="counter"
    )
    got = run_batch(controller, measurement, x0, 2.0, 0.01, seed=11, block=7, chunk_steps=33, noise_source="counter")
    np.testing.assert_array_equal(ref.n_switches, got.n_switches)
    np.testing.assert_allclose(ref.final_x, got.final_x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.effort, got.effort, rtol=1e-12)
    np.testing.assert_array_equal(ref.convergence_time, got.convergence_time)
    other = run_batch(controller, measurement, x0, 2.0, 0.01, seed=11, block=128, threads=2, noise_source="counter")
    for f in ("n_switches", "final_x", "effort", "convergence_time", "v_increases", "first_switch_time"):
        np.testing.assert_array_equal(getattr(got, f), getattr(other, f))


def test_simulate_counter_matches_batch():
    from dqhybrid.systems import RigidBodyKinematics, simulate

    x0 = normalize(np.random.default_rng(1).standard_normal((3, 8)))
    c, m = HybridHysteresis(1.0, 1.0, 0.2), EtaGaussian(0.4)
    traj = simulate(
        RigidBodyKinematics(),
        c,
        x0,
        0.5,
        period=0.01,
        measurement=m,
        seed=4,
        trial_ids=[5, 6, 7],
        noise_source="counter",
        backend="numpy",
    )
    s = numpy_batch(
        c,
        x0,
        0.5,
        0.01,
        measurement=m,
        seed=4,
        trial_ids=[5, 6, 7],
        summaries_only=True,
        noise_source="counter",
        chunk_steps=9,
    )
    np.testing.assert_array_equal(traj.x[-1], s.final_x)


def test_noise_source_errors():
    x0 = np.eye(8)[0]
    with pytest.raises(ValueError, match="noise_source"):
        numpy_batch(HybridHysteresis(1, 1, 0.3), x0, 1.0, 0.1, measurement=EtaGaussian(0.1), noise_source="x")
    with pytest.raises(ValueError, match="noise_source"):
        run_batch(HybridHysteresis(1, 1, 0.3), EtaGaussian(0.1), x0, 1.0, 0.1, seed=0, noise_source="mt")
    from dqhybrid.streams import TrialNormals

    with pytest.raises(ValueError, match="noise_source"):
        TrialNormals(0, [1], 1, "philox")


def _exact_series(s):
    from fractions import Fraction

    fs = Fraction(s)
    fact = [1]
    for i in range(1, 64):
        fact.append(fact[-1] * i)
    sinc = sum(Fraction((-1) ** n, fact[2 * n + 1]) * fs**n for n in range(30))
    cos = sum(Fraction((-1) ** n, fact[2 * n]) * fs**n for n in range(30))
    c2 = sum(Fraction((-1) ** n * 2 * n, fact[2 * n + 1]) * fs ** (n - 1) for n in range(1, 30))
    return sinc, c2, cos


def test_short_exp_series_accuracy():
    # exact rationals: the degree-3 series is as accurate as the degree-6 one within its bound
    assert K.EXP_SHORT_BOUND < K.EXP_SERIES_BOUND
    for s in (0.0, 2.5e-7, 1e-5, 1e-4, K.EXP_SHORT_BOUND):
        for g, ref in zip(K.exp_series_short(s), _exact_series(s)):
            assert abs(g - float(ref)) <= 4e-16 * abs(float(ref))
    # and it is really truncated: beyond its bound it is not (guards a too-generous bound)
    s = 0.05
    assert abs(K.exp_series_short(s)[2] - float(_exact_series(s)[2])) > 1e-12


def test_dq_exp_uses_short_series_bit_identically():
    rng = np.random.default_rng(5)
    for scale in (1e-4, 1e-3, 0.02):  # |a|^2 within EXP_SHORT_BOUND for the first two scales
        a = rng.standard_normal((50, 3)) * scale
        a = a[np.sum(a * a, axis=1) <= K.EXP_SHORT_BOUND]
        b = rng.standard_normal((a.shape[0], 3))
        e1 = K.dq_exp_pure(*a.T, *b.T)
        e2 = K.dq_exp_pure_short(*a.T, *b.T)
        for p, q in zip(e1, e2):
            np.testing.assert_array_equal(p, q)
    # above the short bound dq_exp_pure keeps the degree-6 series
    a = np.array([1e-3, -2e-3, 4e-2])
    e3 = K.dq_exp_pure(*a, 0.3, -0.1, 0.2)
    assert all(float(p) == float(q) for p, q in zip(e3, K.dq_exp_pure_small(*a, 0.3, -0.1, 0.2)))


@pytest.mark.parametrize("noise_source", ["counter", "pcg64"])  # one entry point, or one per loop
@pytest.mark.parametrize("period", [0.01, 0.06])  # the fast loop with the short and the long exp series
def test_fast_path_series_choices_match_numpy(period, noise_source):
    x0 = normalize(np.random.default_rng(8).standard_normal((16, 8)))
    c, m = HybridHysteresis(1.0, 0.8, 0.3), EtaGaussian(0.3)
    ref = numpy_batch(c, x0, 1.2, period, measurement=m, seed=2, summaries_only=True, noise_source=noise_source)
    got = run_batch(c, m, x0, 1.2, period, seed=2, noise_source=noise_source)
    assert got.n_switches.sum() > 0
    np.testing.assert_array_equal(got.n_switches, ref.n_switches)
    np.testing.assert_allclose(got.final_x, ref.final_x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.effort, ref.effort, rtol=1e-12)
