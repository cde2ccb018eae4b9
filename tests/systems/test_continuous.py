"""The continuous-time backend of simulate (the closed loop as a hybrid system, event located) against closed forms."""

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.analysis import lyapunov, lyapunov_monitor
from dqhybrid.control import AdversarialTrap, Continuous, EtaGaussian, EtaSinusoid, HybridHysteresis
from dqhybrid.hybrid import TerminationCause, check_hybrid_arc
from dqhybrid.systems import RigidBodyKinematics, closed_loop_system, simulate


def pose(eta0, p=(1.0, 2.0, 3.0)):
    return A.from_rotation_translation(A.quat_from_axis_angle([1, -1, 2], 2 * np.arccos(eta0)), p, frame="body")


def run(controller, eta0, h0, horizon, measurement=None, **kw):
    sol = simulate(
        RigidBodyKinematics(),
        controller,
        pose(eta0),
        horizon,
        measurement=measurement,
        memory0=h0,
        rtol=1e-12,
        atol=1e-13,
        max_jumps=50,
        **kw,
    )
    system, arc = sol.hybrid_system(), sol.hybrid_arc()
    check_hybrid_arc(arc, system)
    return system, arc


@pytest.mark.parametrize("eta0,h0", [(-0.6, 1.0), (0.2, 1.0), (0.7, -1.0), (-0.2, -1.0)])
def test_eta_closed_form_with_constant_h(eta0, h0):
    k1 = 1.7
    _, arc = run(HybridHysteresis(k1, 0.9, 0.8), eta0, h0, 6.0)
    assert arc.n_jumps == 0 and arc.termination is TerminationCause.T_END
    exact = np.tanh(0.5 * k1 * h0 * arc.t + np.arctanh(eta0))
    np.testing.assert_allclose(arc.x[:, 0], exact, atol=1e-9)
    r, d = arc.x[:, :4], arc.x[:, 4:8]
    assert np.max(np.abs(np.sum(r * r, 1) - 1)) <= 1e-12
    assert np.max(np.abs(np.sum(r * d, 1))) <= 1e-12


def test_jump_then_closed_form_and_lyapunov_jump():
    k1, delta = 1.0, 0.3
    system, arc = run(HybridHysteresis(k1, 1.0, delta), -0.5, 1.0, 8.0)
    assert arc.n_jumps == 1
    after = arc.j == 1
    exact = np.tanh(-0.5 * k1 * arc.t[after] + np.arctanh(-0.5))
    np.testing.assert_allclose(arc.x[after, 0], exact, atol=1e-9)
    rep = lyapunov_monitor(arc.x[:, :8], arc.x[:, 8], jump_indices=arc.jump_indices)
    np.testing.assert_allclose(rep.jump_deltas, rep.jump_predicted, atol=1e-12)
    assert np.all(rep.jump_deltas < 0) and rep.flow_increases == 0


def test_jump_located_on_the_hysteresis_boundary_under_a_disturbance():
    # eta0 = 0.05 with h = 1 under a slow sinusoid on eta: the measured eta
    # crosses -delta and the jump happens exactly on the boundary h y0 = -delta.
    delta = 0.3
    meas = EtaSinusoid(amplitude=0.5, frequency_hz=0.25, phase=np.pi)
    c = HybridHysteresis(0.2, 0.2, delta)
    system, arc = run(c, 0.05, 1.0, 3.0, measurement=meas)
    assert arc.n_jumps >= 1
    k = arc.jump_indices[0]
    y, _ = meas.measure(arc.t[k], arc.x[k, :8])
    assert arc.x[k, 8] * y[0] == pytest.approx(-delta, abs=1e-9)


def test_V_nonincreasing_along_noise_free_flows():
    for eta0, h0 in [(0.3, 1.0), (-0.9, 1.0), (0.95, -1.0)]:
        _, arc = run(HybridHysteresis(2.0, 0.5, 0.2), eta0, h0, 5.0)
        V = lyapunov(arc.x[:, :8], arc.x[:, 8])
        flows = np.ones(len(V) - 1, bool)
        flows[arc.jump_indices] = False
        assert np.all(np.diff(V)[flows] <= 1e-10)


@pytest.mark.parametrize("delta,expected", [(0.15, -1.0), (0.95, 1.0)])
def test_unwinding_versus_delta_continuous_time(delta, expected):
    _, arc = run(HybridHysteresis(5.0, 5.0, delta), -0.9, 1.0, 8.0)
    assert arc.x[-1, 0] == pytest.approx(expected, abs=1e-6)


def test_continuous_law_unwinds_continuous_time():
    _, arc = run(Continuous(5.0, 5.0), -0.9, None, 8.0)
    assert arc.x[-1, 0] == pytest.approx(1.0, abs=1e-6)


def test_adversarial_trap_continuous_time_hybrid_escapes():
    _, arc = run(HybridHysteresis(1.0, 1.0, 0.3), 0.05, 1.0, 20.0, measurement=AdversarialTrap(0.2))
    assert arc.x[-1, 0] == pytest.approx(1.0, abs=1e-6)


def test_stochastic_noise_is_refused_in_continuous_time():
    with pytest.raises(ValueError, match="deterministic measurement model"):
        closed_loop_system(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), EtaGaussian(0.1))
