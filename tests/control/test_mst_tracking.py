"""Mayhew-Sanfelice-Teel's attitude law with its feed-forward Xi, tracking a moving attitude reference."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from dqhybrid.control.wrench import MayhewSanfeliceTeel
from dqhybrid.params import param
from dqhybrid.systems import Reference, ReferenceSample, RigidBodyDynamics, simulate

J = ((3.0, 0.2, -0.1), (0.2, 4.0, 0.3), (-0.1, 0.3, 5.0))
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0


def _spin_kernel(t, prm, r):
    # theta = a sin(t) + b t about AXIS: q_d = (cos th/2, sin th/2 AXIS), w_d = th' AXIS, w_d' = th'' AXIS
    a, b = prm[0], prm[1]
    th, dth, ddth = a * math.sin(t) + b * t, a * math.cos(t) + b, -a * math.sin(t)
    r[0] = math.cos(0.5 * th)
    s = math.sin(0.5 * th)
    ax = (1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0)
    for c in range(3):
        r[1 + c] = s * ax[c]
        r[8 + c] = dth * ax[c]
        r[14 + c] = ddth * ax[c]
    for c in (4, 5, 6, 7, 11, 12, 13, 17, 18, 19):
        r[c] = 0.0


@dataclass(frozen=True)
class Spin(Reference):
    """A test-only attitude reference turning about a fixed axis at a varying rate (theta = a sin t + b t)."""

    a: float = param(doc="amplitude")
    b: float = param(doc="mean rate")

    kind: ClassVar[str] = "test_spin"
    kernels: ClassVar[dict] = {"sample": _spin_kernel}

    def sample(self, t):
        r = np.zeros(20)
        _spin_kernel(t, np.array([self.a, self.b]), r)
        return ReferenceSample(r[:8].copy(), r[8:14].copy(), r[14:].copy())


def test_the_spin_reference_is_consistent():
    ref, h = Spin(0.7, 0.4), 1e-6
    for t in (0.3, 1.7, 4.0):
        s = ref.sample(t)
        q = lambda u: ref.sample(u).x_d[:4]  # noqa: E731
        dq = (q(t + h) - q(t - h)) / (2 * h)
        w = 2 * np.array([s.x_d[0] * dq[1:] - dq[0] * s.x_d[1:4] - np.cross(s.x_d[1:4], dq[1:])])[0]
        np.testing.assert_allclose(w, s.xi_d[:3], atol=1e-8)  # q' = 1/2 q (0, w_d): w_d = 2 q* q'
        dw = (ref.sample(t + h).xi_d - ref.sample(t - h).xi_d) / (2 * h)
        np.testing.assert_allclose(dw, s.dxi_d, atol=1e-7)


def _v_and_dissipation(sol, law):
    e, h = np.asarray(sol.error), np.asarray(sol.memory)[:, 0]
    w = e[:, 8:11]
    V = 2 * law.c * (1 - h * e[:, 0]) + 0.5 * np.einsum("ti,ij,tj->t", w, np.array(J), w)
    return V, law.k_omega * np.sum(w * w, axis=-1)


def _state0():
    q = np.array([0.3, -0.6, 0.5, 0.55])
    q /= np.linalg.norm(q)
    return np.concatenate([q, np.zeros(4), [0.4, -0.3, 0.2], np.zeros(3)])


def _identity_gap(law, max_step):
    """|V(T) - V(0) + int K_w |w~|^2 dt| / int K_w |w~|^2 dt over a continuous-time run (the integral by
    the trapezoid rule over the solver's points, at most ``max_step`` apart), the run's last error, max dV."""
    sol = simulate(
        RigidBodyDynamics(mass=1.0, inertia=J),
        law,
        _state0(),
        10.0,
        reference=Spin(0.8, 0.5),
        rtol=1e-11,
        atol=1e-12,
        max_step=max_step,
    )
    t = np.asarray(sol.t)
    V, d = _v_and_dissipation(sol, law)
    flows = np.diff(np.asarray(sol.j)) == 0
    dV = np.diff(V)[flows]
    integral = (0.5 * np.diff(t) * (d[1:] + d[:-1]))[flows]
    return abs(np.sum(dV + integral)) / np.sum(integral), np.asarray(sol.error)[-1], dV.max()


def test_feedforward_makes_V_decrease_as_at_a_set_point():
    # continuous time, no noise, a reference turning at a varying rate: with Xi, V(T) - V(0) =
    # -int K_w |w~|^2 dt up to the quadrature's error, which falls 4x per halving of the spacing (so the
    # identity itself is exact); without Xi the reference's motion pumps V and the identity fails
    law = MayhewSanfeliceTeel(c=5.0, k_omega=5.0, delta=0.4, h0=1, inertia=J)
    gap, e, dv_max = _identity_gap(law, 0.02)
    gap_half, _, _ = _identity_gap(law, 0.01)
    assert gap < 3e-4 and 3.0 < gap / gap_half < 5.0
    assert dv_max <= 1e-12  # V never rises on flows
    assert 1 - abs(e[0]) < 1e-4 and np.linalg.norm(e[8:11]) < 0.02  # it tracks the reference
    plain = MayhewSanfeliceTeel(c=5.0, k_omega=5.0, delta=0.4, h0=1)
    gap, e_plain, dv_max = _identity_gap(plain, 0.02)
    assert gap > 0.1 and dv_max > 1e-3
    assert 1 - abs(e_plain[0]) > 100 * (1 - abs(e[0]))  # the set-point law lags the moving reference


def test_feedforward_is_the_same_on_numpy_and_compiled():
    law = MayhewSanfeliceTeel(c=2.0, k_omega=3.0, delta=0.4, inertia=J)
    plant, ref = RigidBodyDynamics(mass=1.0, inertia=J), Spin(0.8, 0.5)
    x0 = np.stack([_state0(), -_state0()])
    a = simulate(plant, law, x0, 5.0, period=1e-2, reference=ref, backend="numpy")
    b = simulate(plant, law, x0, 5.0, period=1e-2, reference=ref, backend="compiled")
    np.testing.assert_allclose(b.u, a.u, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(b.x, a.x, rtol=1e-10, atol=1e-12)
    assert np.any(np.abs(np.asarray(a.u)[:, :, 3:]) > 0.1)


def test_the_set_point_law_is_unchanged_and_inertia_is_checked():
    y = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0])
    with_model = MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4, inertia=J)
    plain = MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4)
    still = ReferenceSample(np.eye(8)[0], np.zeros(6), np.zeros(6))
    np.testing.assert_array_equal(with_model.output(0.0, y, [1.0], still), plain.output(0.0, y, [1.0]))
    with pytest.raises(ValueError, match="I1 \\+ I2 >= I3"):
        MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4, inertia=((1, 0, 0), (0, 1, 0), (0, 0, 3)))
