"""Tracking at the dynamic level: the model-based feed-forward makes the error system the regulated body."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian, FilipeTsiotras, HybridPoseWrench
from dqhybrid.control._laws import twist_feedforward
from dqhybrid.control.lyapunov import wrench_lyapunov_monitor
from dqhybrid.control.noise import Sensors, TwistGaussian
from dqhybrid.systems import RigidBodyDynamics, SampledTrajectory, ScrewMotion, simulate

RNG = np.random.default_rng(8)
J = ((3.0, 0.2, -0.1), (0.2, 4.0, 0.3), (-0.1, 0.3, 5.0))
M = 2.0
BODY = RigidBodyDynamics(mass=M, inertia=J)
TIMES = (0.0, 1.5, 3.0, 5.0)
REFS = [
    ScrewMotion(twist=(0.3, -0.2, 0.5, 0.1, 0.2, -0.1), start=tuple(A.normalize(RNG.standard_normal(8)))),
    SampledTrajectory(times=TIMES, poses=tuple(tuple(A.normalize(RNG.standard_normal(8))) for _ in TIMES)),
]
GAINS = dict(c=2.0, k_p=1.0, k_omega=3.0, k_v=2.0, delta=0.3, h0=1)
LAWS = [
    (HybridPoseWrench(**GAINS, mass=M, inertia=J), HybridPoseWrench(**GAINS)),
    (FilipeTsiotras(k_r=0.5, k_q=0.5, k_v=3.0, k_omega=3.0, mass=M, inertia=J),) * 2,
]


def error0():
    q = np.array([-0.5, 0.6, -0.5, 0.0])
    q[3] = np.sqrt(1 - q @ q)  # eta0 = -0.5 with h0 = 1: the hybrid law jumps at once
    return np.concatenate(
        [A.from_rotation_translation(q, [0.3, -0.2, 0.5], frame="body"), [0.2, -0.1, 0.3, 0.1, 0.0, -0.2]]
    )


def tracking_state(ref, e0):
    """The body's state whose error from ``ref`` at t = 0 is ``e0``: x = x_d x_e, xi = xi_e + x_e^-1 xi_d x_e."""
    s = ref.sample(0.0)
    return np.concatenate([A.mul(s.x_d, e0[:8]), e0[8:] + np.array(twist_feedforward(*e0[:8], *s.xi_d))])


@pytest.mark.parametrize("ref", REFS, ids=lambda r: type(r).__name__)
@pytest.mark.parametrize("laws", LAWS, ids=lambda p: type(p[0]).__name__)
def test_the_tracking_error_moves_as_the_regulated_body(ref, laws):
    # continuous time, noise-free: [x_e, xi_e] of the tracking run equals the regulation run's state
    tracking, regulation = laws
    e0 = error0()
    worst = 0.0
    for horizon in (0.7, 2.0, 4.9):
        tr = simulate(BODY, tracking, tracking_state(ref, e0), horizon, reference=ref, rtol=1e-12, atol=1e-13)
        rg = simulate(BODY, regulation, e0, horizon, rtol=1e-12, atol=1e-13)
        worst = max(worst, np.abs(np.asarray(tr.error)[-1] - np.asarray(rg.error)[-1]).max())
        assert np.asarray(tr.j)[-1] == np.asarray(rg.j)[-1]
    assert worst <= 1e-9, worst


def test_the_error_systems_lyapunov_monitor_holds_while_tracking():
    law = HybridPoseWrench(**GAINS, mass=M, inertia=J)
    ref = REFS[1]
    sol = simulate(BODY, law, tracking_state(ref, error0()), 5.0, reference=ref, rtol=1e-11, atol=1e-12, max_step=0.05)
    rep = wrench_lyapunov_monitor(sol, c=2.0, k_p=1.0, k_omega=3.0, k_v=2.0)
    assert rep.rate_error < 1e-6 and rep.flow_increases == 0
    assert rep.jump_deltas.size == 1
    np.testing.assert_allclose(rep.jump_deltas, rep.jump_predicted, rtol=1e-9)
    assert rep.V[-1] < 0.2 * rep.V[1]  # converging
    # without the model (the set-point law) the error system's V is pumped by the reference's motion
    plain = simulate(
        BODY,
        HybridPoseWrench(**GAINS),
        tracking_state(ref, error0()),
        5.0,
        reference=ref,
        rtol=1e-11,
        atol=1e-12,
        max_step=0.05,
    )
    assert wrench_lyapunov_monitor(plain, c=2.0, k_p=1.0, k_omega=3.0, k_v=2.0).rate_error > 1e-2


def test_tracking_under_noise_is_the_same_on_numpy_and_compiled():
    law = HybridPoseWrench(**GAINS, mass=M, inertia=J, torque_limit=2.0)
    ref = REFS[1]
    x0 = np.stack([tracking_state(ref, error0()), tracking_state(ref, -error0())])
    meas = Sensors(EtaGaussian(0.05), TwistGaussian(0.01, 0.01))
    a = simulate(BODY, law, x0, 5.0, period=0.01, reference=ref, measurement=meas, seed=2, backend="numpy")
    b = simulate(BODY, law, x0, 5.0, period=0.01, reference=ref, measurement=meas, seed=2, backend="compiled")
    np.testing.assert_allclose(b.u, a.u, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(b.x, a.x, rtol=1e-10, atol=1e-11)
    f = simulate(
        BODY,
        FilipeTsiotras(k_r=0.5, k_q=0.5, k_v=3.0, k_omega=3.0, mass=M, inertia=J),
        x0,
        5.0,
        period=0.01,
        reference=ref,
        measurement=meas,
        seed=2,
        backend="compiled",
    )
    g = simulate(
        BODY,
        FilipeTsiotras(k_r=0.5, k_q=0.5, k_v=3.0, k_omega=3.0, mass=M, inertia=J),
        x0,
        5.0,
        period=0.01,
        reference=ref,
        measurement=meas,
        seed=2,
        backend="numpy",
    )
    np.testing.assert_allclose(f.u, g.u, rtol=1e-10, atol=1e-11)


def test_the_model_is_both_mass_and_inertia_or_neither():
    with pytest.raises(ValueError, match="mass and inertia both given"):
        HybridPoseWrench(**GAINS, mass=M)
    with pytest.raises(ValueError, match="I1 \\+ I2 >= I3"):
        HybridPoseWrench(**GAINS, mass=M, inertia=((1, 0, 0), (0, 1, 0), (0, 0, 3)))
