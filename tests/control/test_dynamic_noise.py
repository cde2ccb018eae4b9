"""Measurements at the dynamic level: twist noise, Mayhew-Sanfelice-Teel's quaternion noise, chains of models."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from dqhybrid.algebra import normalize
from dqhybrid.algebra._kernels import qmul
from dqhybrid.control import EtaGaussian, HybridHysteresis, MayhewSanfeliceTeel, OrnsteinUhlenbeckEta
from dqhybrid.control.noise import MSTQuaternion, Sensors, TwistGaussian
from dqhybrid.systems import RigidBodyDynamics, RigidBodyKinematics, simulate

RNG = np.random.default_rng(11)


def outputs(n):
    pose = normalize(RNG.normal(size=(n, 8)))
    return np.concatenate([pose, RNG.normal(size=(n, 6))], axis=-1)


def test_twist_gaussian_adds_bias_and_white_noise_to_the_twist_only():
    model = TwistGaussian(0.05, 0.2, bias_omega=(0.01, -0.02, 0.03), bias_v=(0.1, 0.0, -0.1))
    x = np.broadcast_to(outputs(1), (20000, 14))
    z = RNG.standard_normal((20000, 6))
    y, _ = model.measure(0.0, x, z)
    np.testing.assert_array_equal(y[:, :8], x[:, :8])
    dw, dv = y[:, 8:11] - x[:, 8:11], y[:, 11:] - x[:, 11:]
    np.testing.assert_allclose(dw, [0.01, -0.02, 0.03] + 0.05 * z[:, :3], atol=1e-15)
    np.testing.assert_allclose(dv, [0.1, 0.0, -0.1] + 0.2 * z[:, 3:], atol=1e-15)
    assert abs(np.std(dw[:, 0]) / 0.05 - 1) < 0.03


def test_mst_quaternion_noise_moves_the_rotation_within_its_bound_and_keeps_the_position():
    model = MSTQuaternion(0.2)
    x = outputs(5000)
    z = RNG.standard_normal((5000, 5))
    y, _ = model.measure(0.0, x, z)
    r, rm = x[:, :4], y[:, :4]
    np.testing.assert_allclose(np.linalg.norm(rm, axis=-1), 1.0, atol=1e-15)
    # by hand: normalize(r + m e), e = z / |z|, m = m_max Phi(z5)
    e = z[:, :4] / np.linalg.norm(z[:, :4], axis=-1, keepdims=True)
    m = 0.2 * stats.norm.cdf(z[:, 4])
    want = r + m[:, None] * e
    np.testing.assert_allclose(rm, want / np.linalg.norm(want, axis=-1, keepdims=True), atol=1e-14)
    # the angle between r and r + m e is at most asin(m) <= asin(m_max)
    cos = np.abs(np.sum(r * rm, axis=-1))
    assert np.all(np.arccos(np.minimum(cos, 1.0)) <= np.arcsin(0.2) + 1e-12)
    # m is uniform on [0, m_max] (Kolmogorov-Smirnov)
    assert stats.kstest(m / 0.2, "uniform").pvalue > 1e-3

    # the reference-frame position p = 2 x' r* is kept, the twist passed through
    def position(q):
        return 2 * np.stack(qmul(*(q[:, 4 + i] for i in range(4)), q[:, 0], -q[:, 1], -q[:, 2], -q[:, 3]), -1)

    np.testing.assert_allclose(position(y), position(x), atol=1e-12)
    np.testing.assert_array_equal(y[:, 8:], x[:, 8:])
    np.testing.assert_allclose(MSTQuaternion(0.0).measure(0.0, x, z)[0], x, atol=1e-15)


def test_sensors_split_the_normals_and_states_in_order():
    s = Sensors(EtaGaussian(0.1), OrnsteinUhlenbeckEta(0.2, 1.0), TwistGaussian(0.3))
    assert (s.n_normals, s.n_state, s.min_output) == (8, 1, 14)
    x = outputs(4)
    z = RNG.standard_normal((4, 8))
    st = s.initial_state((4,))
    y, st2 = s.measure(0.0, x, z, st, 0.01)
    a, _ = EtaGaussian(0.1).measure(0.0, x, z[:, :1])
    b, sb = OrnsteinUhlenbeckEta(0.2, 1.0).measure(0.0, a, z[:, 1:2], st[:, :1], 0.01)
    c, _ = TwistGaussian(0.3).measure(0.0, b, z[:, 2:])
    np.testing.assert_array_equal(y, c)
    np.testing.assert_array_equal(st2, sb)
    assert s.parameters()["models"][0] == {"kind": "eta_gaussian", "std": 0.1, "renormalize": False}
    with pytest.raises(TypeError, match="not nested Sensors"):
        Sensors(s)
    with pytest.raises(ValueError, match="at least one"):
        Sensors()


def test_sensors_run_alike_on_numpy_and_compiled():
    body = RigidBodyDynamics(mass=1.0, inertia=np.diag([10.0, 20.0, 30.0]))
    v = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    x0 = body.initial_state(np.r_[0.0, v, 0.0, 0.0, 0.0, 0.0])
    law = MayhewSanfeliceTeel(c=1.0, k_omega=4.0, delta=0.4, h0=1)
    meas = Sensors(MSTQuaternion(0.2), TwistGaussian(0.01, 0.0, bias_omega=(0.001, 0.0, 0.0)))
    a = simulate(body, law, np.stack([x0] * 3), 2.0, period=1e-3, measurement=meas, seed=3, backend="numpy")
    b = simulate(body, law, np.stack([x0] * 3), 2.0, period=1e-3, measurement=meas, seed=3, backend="compiled")
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
    assert not np.allclose(a.y[:, 0], a.y[:, 1])  # each trajectory its own stream


def test_a_twist_model_needs_a_plant_with_a_twist_output():
    with pytest.raises(
        ValueError, match=r"needs a plant output of >= 14 components.*RigidBodyKinematics plant gives 8"
    ):
        simulate(
            RigidBodyKinematics(),
            HybridHysteresis(1.0, 1.0, 0.3),
            np.eye(8)[0],
            1.0,
            period=0.1,
            measurement=Sensors(EtaGaussian(0.1), TwistGaussian(0.1)),
            seed=1,
        )
