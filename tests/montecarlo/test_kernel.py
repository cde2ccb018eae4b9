"""The compiled backend (run_batch) against the numpy reference path (simulate(..., backend="numpy"))."""

import tracemalloc
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from helpers import numpy_batch

from dqhybrid.algebra import normalize, translation_norm
from dqhybrid.control import (
    AdversarialTrap,
    Continuous,
    ContinuousLog,
    Discontinuous,
    EtaGaussian,
    EtaSinusoid,
    HybridAttitude,
    HybridHysteresis,
    ManifoldGaussian,
    MeasurementModel,
    NoNoise,
    NormalizedRandom,
    OrnsteinUhlenbeckEta,
)
from dqhybrid.montecarlo import run_batch
from dqhybrid.systems.compiled import V_INCREASE_TOL

CONTROLLERS = [
    HybridHysteresis(1.0, 0.8, 0.3),
    Discontinuous(0.7),
    Continuous(1.0, 0.8),
    ContinuousLog(0.7),
    HybridAttitude(1.2, 0.2),
]
MEASUREMENTS = [
    EtaGaussian(0.3),
    NoNoise(),
    EtaGaussian(0.2, renormalize=True),
    ManifoldGaussian(0.2, 0.1),
    NormalizedRandom(0.1),
    OrnsteinUhlenbeckEta(0.3, 0.05),
    AdversarialTrap(0.1),
    EtaSinusoid(0.2, 3.0),
]


@pytest.fixture(scope="module")
def x0():
    return normalize(np.random.default_rng(3).standard_normal((24, 8)))


def _same(a, b):
    np.testing.assert_array_equal(a.n_switches, b.n_switches)
    np.testing.assert_array_equal(a.first_switch_time, b.first_switch_time)
    np.testing.assert_array_equal(a.last_switch_time, b.last_switch_time)
    np.testing.assert_array_equal(a.final_memory, b.final_memory)
    np.testing.assert_array_equal(a.convergence_time, b.convergence_time)
    np.testing.assert_allclose(a.final_x, b.final_x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.effort, b.effort, rtol=1e-12)
    np.testing.assert_allclose(a.rotation_travelled, b.rotation_travelled, rtol=1e-12)


@pytest.mark.parametrize("measurement", MEASUREMENTS, ids=lambda m: type(m).__name__ + str(m.parameters()))
@pytest.mark.parametrize("controller", CONTROLLERS, ids=lambda c: c.kind)
def test_kernel_matches_numpy_path_on_the_same_noise(controller, measurement, x0):
    ref = numpy_batch(controller, x0, 2.0, 0.01, measurement=measurement, seed=11, summaries_only=True)
    got = run_batch(controller, measurement, x0, 2.0, 0.01, seed=11, block=7, chunk_steps=33)
    _same(ref, got)
    np.testing.assert_array_equal(got.trial_ids, np.arange(24))


def test_switches_happen_in_the_comparison(x0):
    # guard: the comparison above must include trajectories that switch
    s = run_batch(HybridHysteresis(1.0, 0.8, 0.3), EtaGaussian(0.3), x0, 2.0, 0.01, seed=11)
    assert s.n_switches.sum() > 10


def test_h0_and_trial_ids_match_numpy_path(x0):
    c = HybridHysteresis(1.0, 1.0, 0.2)
    ids = np.array([5, 900, 3, 17])
    ref = numpy_batch(
        c, x0[:4], 1.0, 0.02, measurement=EtaGaussian(0.4), seed=(1, 2), trial_ids=ids, h0=-1.0, summaries_only=True
    )
    got = run_batch(c, EtaGaussian(0.4), x0[:4], 1.0, 0.02, seed=(1, 2), trial_ids=ids, h0=-1.0)
    _same(ref, got)


def test_metrics_match_a_full_trajectory(x0):
    c = HybridHysteresis(1.0, 1.0, 0.25)
    meas = EtaGaussian(0.3)
    traj, _ = numpy_batch(c, x0, 3.0, 0.01, measurement=meas, seed=4)
    got = run_batch(c, meas, x0, 3.0, 0.01, seed=4, threads=2, block=5)
    np.testing.assert_array_equal(got.n_switches, traj.j[-1])
    for i in range(x0.shape[0]):
        st = traj.t[:-1][traj.memory[1:, i] != traj.memory[:-1, i]]
        assert got.first_switch_time[i] == (st[0] if st.size else np.nan) or (
            np.isnan(got.first_switch_time[i]) and not st.size
        )
    np.testing.assert_allclose(got.final_x, traj.x[-1], atol=1e-12, rtol=0)
    np.testing.assert_allclose(got.effort, 0.01 * np.linalg.norm(traj.twist, axis=-1).sum(0), rtol=1e-12)
    # V of the true state, held memory m_{k+1} over [t_k, t_{k+1}]
    h = traj.memory[1:]
    x = traj.x

    def V(xk, hk):
        return 2 * (1 - hk * xk[..., 0]) + np.sum(xk[..., 4:] ** 2, -1)

    inc = (V(x[1:], h) - V(x[:-1], h) > V_INCREASE_TOL) & (traj.memory[1:] == traj.memory[:-1])
    np.testing.assert_array_equal(got.v_increases, inc.sum(0))
    # convergence time from the arc
    ang = 2 * np.arctan2(np.linalg.norm(x[..., 1:4], axis=-1), np.abs(x[..., 0]))
    bad = (ang > 1e-2) | (translation_norm(x) > 1e-2)
    for i in range(x0.shape[0]):
        idx = np.nonzero(bad[:, i])[0]
        last = idx[-1] if idx.size else -1
        expect = np.nan if last == len(traj.t) - 1 else traj.t[last + 1]
        np.testing.assert_equal(got.convergence_time[i], expect)


def test_results_do_not_depend_on_threads_block_or_batch(x0):
    c, m = Discontinuous(1.0), EtaGaussian(0.2)
    a = run_batch(c, m, x0, 1.0, 0.01, seed=9, threads=1, block=64, chunk_steps=1024)
    b = run_batch(c, m, x0, 1.0, 0.01, seed=9, threads=2, block=3, chunk_steps=7)
    for f in ("n_switches", "final_x", "effort", "convergence_time", "v_increases"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    sub = run_batch(c, m, x0[[7, 2]], 1.0, 0.01, seed=9, trial_ids=[7, 2])
    np.testing.assert_array_equal(sub.final_x, a.final_x[[7, 2]])


def test_subnormals_are_flushed():
    # a converged state decays geometrically; after 2e4 steps it would be ~1e-600
    s = run_batch(
        Continuous(50.0, 50.0), NoNoise(), normalize(np.array([0.9, 0.3, 0.1, 0, 0, 0.2, 0, 0.1])), 400.0, 0.02, seed=0
    )
    tiny = np.abs(s.final_x[0, 1:])
    assert np.all((tiny == 0.0) | (tiny >= 1e-200))  # never subnormal
    assert np.all(tiny[[0, 1, 2, 4, 5, 6]] == 0.0)  # mu, mu' decayed past 1e-200 and were flushed
    assert abs(s.final_x[0, 0] - 1.0) < 1e-12


def test_fast_path_subnormals_are_flushed():
    # hybrid law + eta noise with (T/2 k1)^2 <= 1e-2: the vectorised fast loop, which flushes every
    # FLUSH_EVERY steps and at the end (10003 steps: not a multiple of it); mu decays ~0.9x per step
    x0 = normalize(np.array([0.9, 0.3, 0.1, 0, 0, 0.2, 0, 0.1]))
    for src in ("pcg64", "counter"):
        s = run_batch(HybridHysteresis(19.0, 19.0, 0.3), EtaGaussian(0.1), x0, 100.03, 0.01, seed=0, noise_source=src)
        tiny = np.abs(s.final_x[0, 1:])
        assert np.all((tiny == 0.0) | (tiny >= 1e-200))  # never subnormal
        assert np.all(tiny[[0, 1, 2, 4, 5, 6]] == 0.0)  # mu, mu' decayed past 1e-200 and were flushed
        assert abs(abs(s.final_x[0, 0]) - 1.0) < 1e-12


@pytest.mark.parametrize("noise_source", ["pcg64", "counter"])
def test_fast_path_does_not_depend_on_chunks_blocks_threads(x0, noise_source):
    c, m = HybridHysteresis(1.0, 0.8, 0.3), EtaGaussian(1.0)
    a = run_batch(c, m, x0, 1.5, 0.01, seed=9, threads=1, block=128, chunk_steps=1000, noise_source=noise_source)
    assert a.n_switches.sum() > 0 and a.v_increases.sum() > 0  # the comparison sees both
    for kw in (dict(threads=2, block=5, chunk_steps=7), dict(threads=1, block=24, chunk_steps=16)):
        b = run_batch(c, m, x0, 1.5, 0.01, seed=9, noise_source=noise_source, **kw)
        for f in (
            "n_switches",
            "first_switch_time",
            "last_switch_time",
            "final_x",
            "effort",
            "rotation_travelled",
            "convergence_time",
            "v_increases",
        ):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_fast_path_convergence_at_zero_translation_tolerance():
    # pure rotations keep d = 0 exactly: with translation_tol = 0 every lane sits on the translation
    # threshold, which the fast loop leaves to its exact scalar test
    q = np.random.default_rng(5).standard_normal((12, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    x0 = np.concatenate([q, np.zeros((12, 4))], axis=1)
    c, m = HybridHysteresis(2.0, 0.8, 0.3), EtaGaussian(0.2)
    ref = numpy_batch(c, x0, 10.0, 0.01, measurement=m, seed=2, summaries_only=True, translation_tol=0.0)
    got = run_batch(c, m, x0, 10.0, 0.01, seed=2, translation_tol=0.0)
    assert np.any(np.isfinite(ref.convergence_time))
    np.testing.assert_array_equal(got.convergence_time, ref.convergence_time)


def _peak(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_peak_memory_is_O_N_not_O_N_steps():
    c, m = HybridHysteresis(1.0, 1.0, 0.3), EtaGaussian(0.1)
    x0 = np.eye(8)[0]
    # both horizons exceed one noise chunk (chunk_steps samples), whose buffer is a constant
    short = _peak(lambda: run_batch(c, m, x0, 2.0, 0.001, seed=0, trial_ids=range(300), threads=1))
    long = _peak(lambda: run_batch(c, m, x0, 20.0, 0.001, seed=0, trial_ids=range(300), threads=1))
    assert long < 1.2 * short  # 10x the steps
    few = _peak(lambda: run_batch(c, NoNoise(), x0, 0.01, 0.001, seed=0, trial_ids=range(1000), threads=1))
    many = _peak(lambda: run_batch(c, NoNoise(), x0, 0.01, 0.001, seed=0, trial_ids=range(100_000), threads=1))
    assert many / 100_000 < 400  # bytes per trial: the O(N) summaries only
    assert many / few < 100


@dataclass(frozen=True)
class NumpyOnly(MeasurementModel):
    """A measurement model without a compiled kernel."""

    kind: ClassVar[str] = "numpy_only"

    def measure(self, t, x, z=None, state=None, dt=None):
        return x, state


def test_errors_name_the_argument(x0):
    with pytest.raises(ValueError, match="the measurement NumpyOnly has no compiled kernels"):
        run_batch(HybridHysteresis(1, 1, 0.3), NumpyOnly(), x0, 1.0, 0.1, seed=0)
    with pytest.raises(TypeError, match="controller"):
        run_batch(object(), NoNoise(), x0, 1.0, 0.1, seed=0)
    with pytest.raises(ValueError, match="h0"):
        run_batch(HybridHysteresis(1, 1, 0.3), NoNoise(), x0, 1.0, 0.1, seed=0, h0=0.5)
    with pytest.raises(ValueError, match="period"):
        run_batch(HybridHysteresis(1, 1, 0.3), NoNoise(), x0, 1.0, -0.1, seed=0)
    with pytest.raises(ValueError, match="rows"):
        run_batch(HybridHysteresis(1, 1, 0.3), NoNoise(), x0[:3], 1.0, 0.1, seed=0, trial_ids=[1, 2])
    with pytest.raises(ValueError, match="threads"):
        run_batch(HybridHysteresis(1, 1, 0.3), NoNoise(), x0, 1.0, 0.1, seed=0, threads=0)


@pytest.mark.parametrize("controller", [HybridHysteresis(1.0, 0.8, 0.3), Discontinuous(0.7)])  # fast and general
def test_angle_tolerance_at_or_beyond_pi_ignores_rotation(controller):
    # a half turn (eta = 0) is not "bad" for angle_tol >= pi: no rotation angle exceeds pi
    x0 = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.6, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0]])
    for tol in (np.pi, np.inf):
        ref = numpy_batch(
            controller,
            x0,
            0.3,
            0.01,
            measurement=EtaGaussian(0.1),
            seed=3,
            summaries_only=True,
            angle_tol=tol,
            translation_tol=np.inf,
        )
        got = run_batch(controller, EtaGaussian(0.1), x0, 0.3, 0.01, seed=3, angle_tol=tol, translation_tol=np.inf)
        np.testing.assert_array_equal(ref.convergence_time, [0.0, 0.0])
        np.testing.assert_array_equal(got.convergence_time, ref.convergence_time)


@pytest.mark.parametrize("noise_source", ["pcg64", "counter"])
def test_full_blocks_read_their_normals_in_place(noise_source):
    # 128 trials fill a block: the fast loop reads the normals where they were drawn; odd chunk
    # lengths make the counter fill start a row late (zoff = 1) and chunk_steps=1 starts the fast
    # loop in a call of its own
    x0 = normalize(np.random.default_rng(12).standard_normal((128, 8)))
    c, m = HybridHysteresis(1.0, 0.8, 0.3), EtaGaussian(0.5)
    a = run_batch(c, m, x0, 0.8, 0.01, seed=4, chunk_steps=1000, noise_source=noise_source)
    assert a.n_switches.sum() > 0
    for cs in (1, 3, 7):
        b = run_batch(c, m, x0, 0.8, 0.01, seed=4, chunk_steps=cs, noise_source=noise_source, threads=2)
        for f in (
            "n_switches",
            "first_switch_time",
            "last_switch_time",
            "final_x",
            "effort",
            "rotation_travelled",
            "convergence_time",
            "v_increases",
        ):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    ref = numpy_batch(c, x0, 0.8, 0.01, measurement=m, seed=4, summaries_only=True, noise_source=noise_source)
    np.testing.assert_array_equal(a.n_switches, ref.n_switches)
    np.testing.assert_array_equal(a.convergence_time, ref.convergence_time)
    np.testing.assert_allclose(a.final_x, ref.final_x, rtol=0, atol=1e-12)
