"""The wrench-level Lyapunov claims, checked numerically (they are a synthesis, not a published theorem).

HybridPoseWrench: V = 2c(1 - h eta) + k_p/4 |p_b|^2 + 1/2 w^T J w + 1/2 m |v|^2 has
dV/dt = -k_omega |w|^2 - k_v |v|^2 along flows and V+ - V = 4 c h eta at jumps. Noise-free
continuous-time runs (event location) from many random initial states, eta_0 near -1 and both h0.
"""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.algebra import normalize
from dqhybrid.algebra._kernels import qmul
from dqhybrid.control import FilipeTsiotras, HybridPoseWrench, MayhewSanfeliceTeel
from dqhybrid.control.lyapunov import wrench_lyapunov, wrench_lyapunov_monitor
from dqhybrid.systems import RigidBodyDynamics, simulate

J = np.array([[2.0, 0.1, 0.2], [0.1, 3.0, 0.3], [0.2, 0.3, 4.0]])


def pose(r, p):
    r = np.asarray(r, dtype=np.float64) / np.linalg.norm(r)
    return np.r_[r, 0.5 * np.array(qmul(*r, 0.0, *p))]


def initial_states(rng, n):
    """A third with eta_0 in (-1, -0.9); a third anywhere; a third with eta_0 in (-0.25, 0.3) and a spin
    about the rotation's own axis that drives eta down, across the jump set h eta <= -delta under h = 1."""
    out = []
    for i in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        twist = rng.uniform(-1.5, 1.5, 6)
        if i % 3 == 0:
            eta = rng.uniform(-1.0, -0.9)
        elif i % 3 == 1:
            eta = rng.uniform(-1.0, 1.0)
        else:
            eta = rng.uniform(-0.25, 0.3)
            twist[:3] = rng.uniform(2.0, 4.0) * axis  # eta' = -1/2 mu . w < 0
        r = np.r_[eta, np.sqrt(1 - eta**2) * axis]
        out.append(np.r_[pose(r, rng.uniform(-2, 2, 3)), twist])
    return out


def test_hybrid_pose_law_lyapunov_identities_on_flows_and_jumps():
    rng = np.random.default_rng(21)
    body = RigidBodyDynamics(mass=2.0, inertia=J)
    mid_flight_jumps = 0
    for i, x0 in enumerate(initial_states(rng, 24)):
        c, k_p, k_omega, k_v = rng.uniform(0.5, 3.0, 4)
        if i % 3 == 2:
            k_omega = rng.uniform(0.2, 0.5)  # light damping: the spin carries eta below -delta
        delta = 0.3
        h0 = 1 if i % 3 == 2 else (1, -1)[i % 4 // 2]
        law = HybridPoseWrench(c=c, k_p=k_p, k_omega=k_omega, k_v=k_v, delta=delta, h0=h0)
        sol = simulate(body, law, x0, 15.0, rtol=1e-10, atol=1e-12)
        rep = wrench_lyapunov_monitor(sol, c=c, k_p=k_p, k_omega=k_omega, k_v=k_v)
        assert rep.rate_error <= 1e-6, (i, rep.rate_error)
        assert rep.flow_increases == 0, (i, rep.max_flow_increase)
        np.testing.assert_allclose(rep.jump_deltas, rep.jump_predicted, rtol=1e-12, atol=1e-12)
        assert np.all(rep.jump_predicted <= -4 * c * delta + 1e-9)  # each jump lowers V by >= 4 c delta
        mid_flight_jumps += int(np.sum(sol.t[np.nonzero(np.diff(sol.j))[0]] > 0))
    assert mid_flight_jumps >= 3  # not only jumps at t = 0


def test_the_attitude_law_of_mst_has_the_same_identities_with_a_free_translation():
    rng = np.random.default_rng(22)
    body = RigidBodyDynamics(mass=1.0, inertia=np.diag([10.0, 20.0, 30.0]))
    for x0 in initial_states(rng, 6):
        law = MayhewSanfeliceTeel(c=1.0, k_omega=4.0, delta=0.4, h0=1)
        sol = simulate(body, law, x0, 10.0, rtol=1e-10, atol=1e-12)
        rep = wrench_lyapunov_monitor(sol, c=1.0, k_p=0.0, k_omega=4.0, k_v=0.0)
        assert rep.rate_error <= 1e-6 and rep.flow_increases == 0
        np.testing.assert_allclose(rep.jump_deltas, rep.jump_predicted, rtol=1e-12, atol=1e-12)


def test_the_hybrid_law_ends_at_the_nearer_of_plus_and_minus_one_and_filipe_tsiotras_unwinds():
    body = RigidBodyDynamics(mass=100.0, inertia=[[22, 0.2, 0.5], [0.2, 20, 0.4], [0.5, 0.4, 23]])
    q = np.array([-0.3320, 0.4618, 0.1917, 0.7999])  # Filipe-Tsiotras's attitude, negated: eta_0 < 0
    x0 = np.r_[pose(q, (2.0, 2.0, 2.0)), [0.1] * 6]
    ft = FilipeTsiotras(k_r=0.05, k_q=0.25, k_v=15.0, k_omega=15.0, mass=100.0, inertia=body.inertia)
    hyb = HybridPoseWrench(c=5.0, k_p=5.0, k_omega=30.0, k_v=40.0, delta=0.4)
    a = simulate(body, ft, x0, 300.0, period=0.01, backend="compiled")
    b = simulate(body, hyb, x0, 300.0, period=0.01, backend="compiled")
    assert a.x[-1, 0] == pytest.approx(1.0, abs=1e-6)  # Filipe-Tsiotras: to +1, the long way round
    assert b.x[-1, 0] == pytest.approx(-1.0, abs=1e-6)  # the hybrid law: to -1, the nearer one
    angle = lambda s: float(np.sum(np.linalg.norm(s.x[1:, 8:11], axis=-1)) * 0.01)  # noqa: E731
    assert angle(a) > 2 * np.arccos(abs(q[0]) / np.linalg.norm(q)) + 1.0  # longer than the short way
    assert np.max(np.linalg.norm(b.x[-1:, 5:8], axis=-1)) < 1e-6  # and the position converges too


def test_wrench_lyapunov_needs_the_twist():
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 14\)"):
        wrench_lyapunov(np.eye(8)[0], 1.0, c=1.0, k_p=1.0, mass=1.0, inertia=np.eye(3))
    e = np.r_[normalize(np.ones(8)), np.zeros(6)]
    assert wrench_lyapunov(e, 1.0, c=1.0, k_p=0.0, mass=1.0, inertia=np.eye(3)) == pytest.approx(2 * (1 - e[0]))
