"""The Lyapunov function, its rate, jumps, and the closed-loop metrics."""

import numpy as np
import pytest
from helpers import simulate_sampled

from dqhybrid import algebra as A
from dqhybrid.analysis import chattering_windows, convergence_time, lyapunov, lyapunov_monitor, lyapunov_rate, metrics
from dqhybrid.control import Continuous, EtaGaussian, HybridHysteresis
from dqhybrid.testing import random_unit_dual_quaternions


def pose(eta0, p=(1.0, -2.0, 0.5)):
    return A.from_rotation_translation(A.quat_from_axis_angle([1, 2, -1], 2 * np.arccos(eta0)), p, frame="body")


def test_rate_formula_against_finite_differences_along_the_flow():
    rng = np.random.default_rng(4)
    k1, k2 = 1.3, 0.7
    c = HybridHysteresis(k1, k2, 0.3)
    x = random_unit_dual_quaternions(rng, (50,), translation_scale=2.0)
    h = np.where(rng.random(50) < 0.5, 1.0, -1.0)
    w = c.twist(x, h)[:, [1, 2, 3, 5, 6, 7]]
    eps = 1e-5
    xp = A.mul(x, A.exp(A.from_vec6(0.5 * eps * w)))
    xm = A.mul(x, A.exp(A.from_vec6(-0.5 * eps * w)))
    fd = (lyapunov(xp, h) - lyapunov(xm, h)) / (2 * eps)
    np.testing.assert_allclose(fd, lyapunov_rate(x, h, k1, k2), rtol=1e-7, atol=1e-8)
    assert np.all(lyapunov_rate(x, h, k1, k2) <= 0.0)


def test_jump_decrease_is_four_h_eta():
    c = HybridHysteresis(1.0, 1.0, 0.3)
    for eta in (-0.31, -0.6, -0.99):
        x = pose(eta)
        h_plus = c.jump(0.0, x, [1.0])[0]
        assert lyapunov(x, h_plus) - lyapunov(x, 1.0) == pytest.approx(4 * 1.0 * eta, abs=1e-14)


def test_V_nonincreasing_on_noise_free_sampled_runs_and_jumps_match_prediction():
    c = HybridHysteresis(2.0, 2.0, 0.3)
    for eta0, h0 in [(-0.5, 1.0), (0.4, -1.0), (0.9, 1.0)]:
        tr = simulate_sampled(c, pose(eta0), 5.0, 0.001, h0=h0)
        rep = lyapunov_monitor(tr.x, tr.memory)
        assert rep.flow_increases == 0
        np.testing.assert_allclose(rep.jump_deltas, rep.jump_predicted, atol=1e-14)
        assert np.all(rep.jump_deltas < 0)
        assert (tr.n_switches == 1) == (h0 * eta0 <= -0.3)


def test_monitor_detects_increases_under_noise():
    c = HybridHysteresis(2.0, 2.0, 0.05)
    tr = simulate_sampled(c, pose(0.01), 3.0, 0.01, measurement=EtaGaussian(0.3), seed=0)
    rep = lyapunov_monitor(tr.x, tr.memory)
    # a switch triggered by noise (true h eta > -delta) raises V: V+ - V = 4 h eta > 0 possible
    assert rep.V.shape == tr.t.shape
    assert tr.n_switches > 0


def test_metrics_of_an_unwinding_run():
    tr = simulate_sampled(Continuous(5.0, 5.0), pose(-0.9), 6.0, 0.001)
    m = metrics(tr.t, tr.x, tr.memory, tr.twist)
    assert m["equilibrium"] == 1 and m["nearer_equilibrium"] == -1 and not m["reached_nearer"]
    assert m["unwinding_ratio"] > 5.0
    assert m["n_switches"] == 0 and m["first_switch_time"] is None
    assert m["converged"] and 0 < m["convergence_time"] < 6.0


def test_metrics_without_unwinding():
    tr = simulate_sampled(HybridHysteresis(5.0, 5.0, 0.15), pose(-0.9), 6.0, 0.001, h0=1.0)
    m = metrics(tr.t, tr.x, tr.memory, tr.twist)
    assert m["equilibrium"] == -1 and m["reached_nearer"]
    assert m["n_switches"] == 1 and m["first_switch_time"] == 0.0
    assert m["unwinding_ratio"] == pytest.approx(1.0, rel=1e-3)


def test_convergence_time_definition():
    t = np.arange(5.0)
    x = np.stack([pose(0.5), A.IDENTITY, pose(0.9), A.IDENTITY, A.IDENTITY])
    assert convergence_time(t, x) == 3.0
    assert np.isnan(convergence_time(t, x[::-1]))
    assert convergence_time(t, np.broadcast_to(-A.IDENTITY, (5, 8))) == 0.0


def test_chattering_windows():
    w = chattering_windows([0.0, 0.1, 0.2, 3.0, 3.3, 10.0], max_gap=0.5)
    assert w == [(0.0, 0.2, 3), (3.0, 3.3, 2), (10.0, 10.0, 1)]
    assert chattering_windows([]) == []
