"""Moving references: each checked against central finite differences of its own x_d, over random parameters."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.systems import REFERENCES, RigidBodyKinematics, SampledTrajectory, ScrewMotion, Waypoints, simulate

RNG = np.random.default_rng(20261215)


def pose():
    return tuple(A.normalize(RNG.standard_normal(8)))


def fd_twist(ref, t, h=1e-6):
    """``xi = 2 x_d^* x_d'`` by central differences; also the scalar parts (0 for a consistent x_d)."""
    dx = (ref.x_d(t + h) - ref.x_d(t - h)) / (2 * h)
    xi = 2 * A.mul(A.conj(ref.x_d(t)), dx)
    return xi[[1, 2, 3, 5, 6, 7]], xi[[0, 4]]


def fd_rate(ref, t, h=1e-5):
    return (ref.xi_d(t + h) - ref.xi_d(t - h)) / (2 * h)


def relative(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


def random_references():
    out = []
    for _ in range(4):
        out.append(ScrewMotion(twist=tuple(RNG.standard_normal(6)), start=pose()))
        n = int(RNG.integers(2, 7))
        ts = np.concatenate([[0.0], np.cumsum(RNG.uniform(0.3, 2.0, n - 1))]) + RNG.uniform(-0.5, 0.0)
        poses = tuple(pose() for _ in range(n))
        out.append(Waypoints(times=tuple(ts), poses=poses))
        out.append(SampledTrajectory(times=tuple(ts), poses=poses))
    return out


@pytest.mark.parametrize("ref", random_references(), ids=lambda r: type(r).__name__)
def test_twist_and_rate_match_finite_differences_of_the_pose(ref):
    t0, t1 = ref.span
    t0, t1 = (0.0, 5.0) if not np.isfinite(t0) else (t0, t1)
    worst_xi = worst_rate = 0.0
    for t in RNG.uniform(t0 + 1e-3, t1 - 1e-3, 25):
        s = ref.sample(t)
        xi, scalar = fd_twist(ref, t)
        assert np.abs(scalar).max() < 1e-8  # x_d stays unit: x_d^* x_d' is pure
        worst_xi = max(worst_xi, relative(xi, s.xi_d))
        worst_rate = max(worst_rate, relative(fd_rate(ref, t), s.dxi_d))
        np.testing.assert_allclose(A.norm(s.x_d), [1.0, 0.0], atol=1e-12)
    assert worst_xi <= 1e-7 and worst_rate <= 1e-5, (worst_xi, worst_rate)


def test_piecewise_references_pass_through_their_poses_with_the_signs_given():
    ts = (0.0, 1.0, 2.0, 3.5)
    P = [pose() for _ in ts]
    P[2] = tuple(-np.array(P[2]))  # the same pose, the other sign: kept, so the segments turn the other way
    for cls in (Waypoints, SampledTrajectory):
        ref = cls(times=ts, poses=tuple(P))
        for t, p in zip(ts, P):
            np.testing.assert_allclose(ref.x_d(t), p, atol=1e-14)
        for t in ts[1:-1]:  # the twist is continuous across a sample
            np.testing.assert_allclose(ref.xi_d(t - 1e-9), ref.xi_d(t + 1e-9), atol=1e-6)
    wp = Waypoints(times=ts, poses=tuple(P))
    for t in ts:  # rest to rest
        np.testing.assert_allclose(wp.xi_d(t), 0.0, atol=1e-12)
        np.testing.assert_allclose(wp.dxi_d(t), 0.0, atol=1e-9)
    # quintic timing: the twist's peak is 15/8 of the mean rate, mid-segment
    mid = wp.xi_d(0.5)
    mean = 2 * A.log(A.mul(A.conj(np.array(P[0])), np.array(P[1])))[[1, 2, 3, 5, 6, 7]] / 1.0
    np.testing.assert_allclose(mid, 15 / 8 * mean, rtol=1e-12, atol=1e-14)


def test_a_sampled_screw_motion_is_reproduced_exactly():
    screw = ScrewMotion(twist=tuple(RNG.standard_normal(6)), start=pose())
    ts = np.sort(RNG.uniform(0.0, 4.0, 9))
    ts[0] = 0.0
    ref = SampledTrajectory(times=tuple(ts), poses=tuple(tuple(screw.x_d(t)) for t in ts))
    for t in RNG.uniform(ts[0], ts[-1], 20):
        s, e = ref.sample(t), screw.sample(t)
        np.testing.assert_allclose(s.x_d, e.x_d, atol=1e-13)
        np.testing.assert_allclose(s.xi_d, e.xi_d, atol=1e-12)
        np.testing.assert_allclose(s.dxi_d, 0.0, atol=1e-10)


@pytest.mark.parametrize("cls", [ScrewMotion, Waypoints, SampledTrajectory])
def test_compiled_kernels_give_the_numpy_samples(cls):
    ts = (0.0, 0.7, 1.9, 3.0)
    ref = (
        ScrewMotion(twist=(0.3, -0.2, 0.5, 0.1, 0.2, -0.1), start=pose())
        if cls is ScrewMotion
        else cls(times=ts, poses=tuple(pose() for _ in ts))
    )
    x0 = np.stack([A.normalize(RNG.standard_normal(8)) for _ in range(3)])
    kw = dict(period=0.01, reference=ref, measurement=EtaGaussian(0.1), seed=1)
    a = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 3.0, backend="numpy", **kw)
    b = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 3.0, backend="compiled", **kw)
    np.testing.assert_allclose(b.u, a.u, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(b.error, a.error, rtol=1e-12, atol=1e-13)


def test_bad_references_get_clear_errors():
    P = (pose(), pose(), pose())
    with pytest.raises(ValueError, match="times to be strictly increasing, got times\\[1\\] = 1 >= times\\[2\\] = 1"):
        Waypoints(times=(0.0, 1.0, 1.0), poses=P)
    with pytest.raises(ValueError, match="poses\\[1\\]"):
        SampledTrajectory(times=(0.0, 1.0, 2.0), poses=(P[0], (1.0, 1.0, 0, 0, 0, 0, 0, 0), P[2]))
    with pytest.raises(ValueError, match="at least 2 entries \\(one per pose\\), got 1"):
        SampledTrajectory(times=(0.0,), poses=P[:1])
    with pytest.raises(ValueError, match="as many as the times, got 3 poses and 2 times"):
        Waypoints(times=(0.0, 1.0), poses=P)
    with pytest.raises(ValueError, match="twist to be 6 finite numbers"):
        ScrewMotion(twist=(1.0, 2.0))
    ref = Waypoints(times=(0.0, 1.0, 2.0), poses=P)
    with pytest.raises(ValueError, match="defined on \\[0, 2\\] s, which does not cover the run's \\[0, 3\\] s"):
        simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.eye(8)[0], 3.0, period=0.01, reference=ref)
    late = Waypoints(times=(0.5, 1.0, 4.0), poses=P)
    with pytest.raises(ValueError, match="does not cover"):
        simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.eye(8)[0], 3.0, reference=late)


def test_references_are_registered_for_scenario_files():
    assert {"constant", "screw", "waypoints", "sampled"} <= set(REFERENCES)


def _vector_cases():
    from dqhybrid.systems import ConstantPose

    turn = (np.cos(0.5), 0.0, 0.0, np.sin(0.5), 0.0, 0.0, 0.0, 0.0)
    screw = ScrewMotion(twist=(0.1, -0.2, 0.3, 0.5, 0.0, -0.4), start=pose())
    ts = np.linspace(0.0, 2.0, 5)
    return [
        ConstantPose(pose()),
        screw,
        Waypoints(times=(0.0, 1.0, 2.5), poses=((1, 0, 0, 0, 0, 0, 0, 0), turn, pose())),
        SampledTrajectory(times=tuple(ts), poses=tuple(tuple(screw.x_d(t)) for t in ts)),
    ]


@pytest.mark.parametrize("ref", _vector_cases(), ids=lambda r: type(r).__name__)
@pytest.mark.parametrize("shape", [(2,), (0,), (3, 1, 2)], ids=str)
def test_an_array_of_times_gives_the_scalar_calls_row_for_row(ref, shape):
    t = np.linspace(0.0, 2.0, int(np.prod(shape))).reshape(shape)
    flat = t.reshape(-1)
    for name, k in (("x_d", 8), ("xi_d", 6), ("dxi_d", 6)):
        got = getattr(ref, name)(t)
        assert got.shape == (*shape, k), name
        want = np.array([getattr(ref, name)(float(v)) for v in flat]).reshape(*shape, k)
        assert np.array_equal(got, want), name  # bit for bit
    s = ref.sample(t)
    assert s.x_d.shape == (*shape, 8) and s.xi_d.shape == (*shape, 6) and s.dxi_d.shape == (*shape, 6)
    assert s.as_vector().shape == (*shape, 20)
    assert np.array_equal(ref.x_d(np.array([0.0, 0.1]))[1], ref.x_d(0.1))  # the call


def test_a_user_reference_that_takes_only_floats_still_answers_arrays():
    from dqhybrid.systems import ConstantPose, ReferenceSample

    class Scalar(ConstantPose):
        def sample(self, t):
            assert isinstance(t, float)
            return ReferenceSample(np.array(self.pose), np.full(6, t), np.zeros(6))

    ref = Scalar()
    assert ref.xi_d(np.array([0.0, 0.5]))[:, 0].tolist() == [0.0, 0.5]


@pytest.mark.parametrize("bad", ["0.1", [True, False], object()], ids=["str", "bools", "object"])
def test_times_that_are_not_numbers_are_one_line_type_errors(bad):
    with pytest.raises(TypeError, match=r"Expected t to be a time in s \(a real number or an array of them\)") as info:
        ScrewMotion(twist=(0.0,) * 6).x_d(bad)
    assert "\n" not in str(info.value)
