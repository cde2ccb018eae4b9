"""The sampled-data loop of dqhybrid.systems.simulate (numpy backend): exact propagation, reproducibility, batching."""

import numpy as np
import pytest
from helpers import numpy_batch

from dqhybrid import algebra as A
from dqhybrid.control import Discontinuous, EtaGaussian, HybridHysteresis, NormalizedRandom
from dqhybrid.systems import RigidBodyKinematics, rigid_body_step, simulate
from dqhybrid.testing import random_unit_dual_quaternions


def simulate_sampled(controller, x0, horizon, period, *, measurement=None, seed=None, trial=0):
    """One trajectory on the numpy backend, trial ``trial`` of ``seed``."""
    return simulate(
        RigidBodyKinematics(),
        controller,
        x0,
        horizon,
        period=period,
        measurement=measurement,
        seed=seed,
        trial_ids=trial,
        backend="numpy",
    )


def _compiled_constant_twist_run():
    # The per-component kernels are numba-compatible by design; compiling them
    # here lets a million sequential steps run in well under a second.
    import numba

    from dqhybrid.algebra import _kernels as K

    mul = numba.njit(K.dqmul)
    expp = numba.njit(K.dq_exp_pure)
    ren = numba.njit(K.dq_renormalize)

    @numba.njit
    def run(x, w, T, n):
        e = expp(0.5 * T * w[0], 0.5 * T * w[1], 0.5 * T * w[2], 0.5 * T * w[3], 0.5 * T * w[4], 0.5 * T * w[5])
        s = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7])
        for _ in range(n):
            m = mul(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7])
            s = ren(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7])
        return np.array(s)

    return run


def test_constant_twist_over_a_million_steps_stays_unit_and_exact():
    x0 = A.normalize(np.array([0.3, 0.1, -0.7, 0.2, 1.0, 0.5, -0.2, 0.3]))
    w = np.array([0.3, -0.2, 0.5, 1.0, -0.4, 0.2])
    T, n = 1e-3, 1_000_000
    x = _compiled_constant_twist_run()(x0, w, T, n)
    r, d = x[:4], x[4:]
    assert abs(r @ r - 1.0) <= 1e-12 and abs(r @ d) <= 1e-12
    exact = A.mul(x0, A.exp(A.from_vec6(0.5 * n * T * w)))
    np.testing.assert_allclose(x, exact, atol=1e-9)
    # the numpy step is the same map
    xs = x0[None]
    for _ in range(1000):
        xs = rigid_body_step(xs, w[None], T)
    np.testing.assert_allclose(xs[0], A.mul(x0, A.exp(A.from_vec6(0.5 * 1000 * T * w))), atol=1e-12)


@pytest.mark.parametrize(
    "controller", [HybridHysteresis(2.0, 2.0, 0.1), Discontinuous(2.0)], ids=lambda c: type(c).__name__
)
@pytest.mark.parametrize("noise", [EtaGaussian(0.2), NormalizedRandom(0.05)], ids=lambda m: m.kind)
def test_batch_equals_single_trajectory_trial_by_trial(controller, noise):
    rng = np.random.default_rng(5)
    x0 = random_unit_dual_quaternions(rng, (7,))
    ids = np.arange(10, 17)
    traj, summary = numpy_batch(controller, x0, 1.0, 0.01, measurement=noise, seed=42, trial_ids=ids, chunk_steps=13)
    for i, trial in enumerate(ids):
        one = simulate_sampled(controller, x0[i], 1.0, 0.01, measurement=noise, seed=42, trial=trial)
        np.testing.assert_allclose(one.x, traj.x[:, i], atol=1e-12, rtol=0)
        np.testing.assert_array_equal(one.memory[:, 0], traj.memory[:, i])
        assert one.n_switches == summary.n_switches[i]


def test_same_trial_same_result_in_batches_of_1_7_64():
    c = HybridHysteresis(2.0, 2.0, 0.1)
    noise = EtaGaussian(0.3)
    x0 = A.normalize(np.array([0.05, 0.7, 0.1, 0.7, 0.3, -0.2, 0.1, 0.4]))
    results = {}
    for size in (1, 7, 64):
        ids = np.arange(3, 3 + size)
        s = numpy_batch(c, x0, 2.0, 0.01, measurement=noise, seed=9, trial_ids=ids, summaries_only=True)
        results[size] = (s.final_x[0], s.n_switches[0])
    for size in (7, 64):
        np.testing.assert_array_equal(results[size][0], results[1][0])
        assert results[size][1] == results[1][1]


def test_streaming_summary_matches_full_record():
    c = Discontinuous(1.0)
    x0 = A.normalize(np.array([0.01, 0.7, 0.1, 0.7, 0.3, -0.2, 0.1, 0.4]))
    traj, s = numpy_batch(c, x0, 3.0, 0.01, measurement=EtaGaussian(0.1), seed=1, trial_ids=[0, 1, 2])
    s2 = numpy_batch(c, x0, 3.0, 0.01, measurement=EtaGaussian(0.1), seed=1, trial_ids=[0, 1, 2], summaries_only=True)
    np.testing.assert_array_equal(s.n_switches, s2.n_switches)
    np.testing.assert_array_equal(s.n_switches, traj.j[-1])
    np.testing.assert_array_equal(s.final_x, traj.x[-1])


def test_bad_arguments():
    c = HybridHysteresis(1.0, 1.0, 0.3)
    with pytest.raises(ValueError, match="period > 0"):
        simulate_sampled(c, A.IDENTITY, 1.0, 0.0)
    with pytest.raises(ValueError, match="horizon > 0"):
        simulate_sampled(c, A.IDENTITY, -1.0, 0.1)
    # a stochastic measurement without a seed draws fresh entropy, recorded for a rerun
    run = simulate_sampled(c, A.IDENTITY, 1.0, 0.1, measurement=EtaGaussian(0.1))
    np.testing.assert_array_equal(
        simulate_sampled(c, A.IDENTITY, 1.0, 0.1, measurement=EtaGaussian(0.1), seed=run.seed).y, run.y
    )
    with pytest.raises(ValueError, match="unit dual quaternion"):
        simulate_sampled(c, 2 * A.IDENTITY, 1.0, 0.1)
