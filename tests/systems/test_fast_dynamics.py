"""The packed fast loop of the dynamic level (FastRigidBodyDynamics) against the generic compiled loop and numpy."""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid.algebra import normalize
from dqhybrid.control import EtaGaussian
from dqhybrid.control.noise import NoNoise, OrnsteinUhlenbeckEta, Sensors, TwistGaussian
from dqhybrid.control.wrench import HybridPoseWrench, MayhewSanfeliceTeel
from dqhybrid.systems import ConstantPose, RigidBodyDynamics, simulate
from dqhybrid.systems.compiled import fast_dynamics
from dqhybrid.systems.compiled.special_dynamics import FastRigidBodyDynamics

FIELDS = (
    "n_switches",
    "first_switch_time",
    "last_switch_time",
    "final_x",
    "final_memory",
    "effort",
    "convergence_time",
    "v_increases",
)
BODY = RigidBodyDynamics(mass=2.0, inertia=((2.0, 0.1, 0.0), (0.1, 3.0, 0.2), (0.0, 0.2, 4.0)))
LAW = HybridPoseWrench(c=1.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=0.3)
BOTH = Sensors(EtaGaussian(0.3), TwistGaussian(0.02, 0.05, bias_omega=(0.01, 0.0, -0.01), bias_v=(0.0, 0.02, 0.0)))


def states(n, seed=1, spin=0.3):
    g = np.random.default_rng(seed)
    return np.concatenate([normalize(g.standard_normal((n, 8))), spin * g.standard_normal((n, 6))], axis=-1)


@pytest.fixture
def spy(monkeypatch):
    """Counts the runs the fast loop takes; ``spy.off()`` sends every run to the generic loop."""
    calls = []
    plan = FastRigidBodyDynamics.plan

    def counted(*args):
        p = plan(*args)
        calls.append(p is not None)
        return p

    class Spy:
        taken = calls

        @staticmethod
        def off():
            monkeypatch.setattr(FastRigidBodyDynamics, "plan", staticmethod(lambda *a: None))

        @staticmethod
        def on():
            monkeypatch.setattr(FastRigidBodyDynamics, "plan", staticmethod(counted))

    Spy.on()
    return Spy


def run(x0, horizon, period, plant=BODY, law=LAW, meas=BOTH, **kw):
    kw.setdefault("seed", 5)
    return simulate(
        plant, law, x0, horizon, period=period, measurement=meas, save="summary", backend="compiled", **kw
    ).summary


def same(a, b, rtol=1e-11, atol=1e-12):
    for f in FIELDS:
        va, vb = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        if va.dtype.kind == "f":
            np.testing.assert_allclose(va, vb, rtol=rtol, atol=atol, err_msg=f)
        else:
            np.testing.assert_array_equal(va, vb, err_msg=f)


@pytest.mark.parametrize("noise_source", ["counter", "pcg64"])
@pytest.mark.parametrize(
    "meas",
    [
        NoNoise(),
        EtaGaussian(0.3),
        TwistGaussian(0.05, 0.05),
        BOTH,
        Sensors(TwistGaussian(0.05), NoNoise(), EtaGaussian(0.4)),
    ],
    ids=["none", "eta", "twist", "both", "twist-then-eta"],
)
def test_fast_loop_gives_the_generic_loop_results(spy, meas, noise_source):
    x0 = states(300)  # two full blocks and a partial one
    fast = run(x0, 3.0, 1e-2, meas=meas, noise_source=noise_source)
    assert spy.taken == [True]
    spy.off()
    ref = run(x0, 3.0, 1e-2, meas=meas, noise_source=noise_source)
    if "EtaGaussian" in repr(meas):
        assert fast.n_switches.sum() > 0  # the comparison sees the hysteresis act
    same(fast, ref)


def test_fast_loop_matches_numpy_switches_and_convergence(spy):
    x0 = states(64, seed=3)
    fast = run(x0, 8.0, 1e-2)
    ref = simulate(BODY, LAW, x0, 8.0, period=1e-2, measurement=BOTH, seed=5, save="summary", backend="numpy").summary
    assert spy.taken == [True] and np.isfinite(ref.convergence_time).sum() < 64  # noise: most never settle
    np.testing.assert_array_equal(fast.n_switches, ref.n_switches)
    np.testing.assert_allclose(fast.final_x, ref.final_x, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(fast.effort, ref.effort, rtol=1e-10)


@pytest.mark.parametrize("noise_source", ["counter", "pcg64"])
def test_fast_loop_does_not_depend_on_chunks_blocks_threads(spy, noise_source):
    x0 = states(200, seed=7)
    a = run(x0, 1.5, 1e-2, threads=1, block=128, chunk_steps=1000, noise_source=noise_source)
    assert a.n_switches.sum() > 0
    for kw in (
        dict(threads=2, block=5, chunk_steps=7),
        dict(threads=1, block=24, chunk_steps=1),
        dict(threads=2, block=128, chunk_steps=3),
    ):
        b = run(x0, 1.5, 1e-2, noise_source=noise_source, **kw)
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f"{f} {kw}")
    assert all(spy.taken)


def test_saturation_substeps_and_fast_spins(spy):
    # saturated wrench, three CF4 substeps per sample, and lanes spinning beyond the branch-free
    # exponential series (|w| T / 2 far above its bound: the exact scalar exponential steps them)
    x0 = states(150, seed=2, spin=1.0)
    x0[:40, 8:11] *= 40.0
    assert np.sum(np.linalg.norm(x0[:, 8:11], axis=-1) * 1e-2 / 4 > 0.1) > 20  # CF4 exponent beyond the series
    plant = RigidBodyDynamics(mass=2.0, inertia=BODY.inertia, substeps=3)
    law = HybridPoseWrench(c=2.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=0.3, force_limit=0.5, torque_limit=0.8)
    for p in (plant, BODY):
        fast = run(x0, 2.0, 1e-2, plant=p, law=law)
        spy.off()
        ref = run(x0, 2.0, 1e-2, plant=p, law=law)
        spy.on()
        same(fast, ref, rtol=1e-10, atol=1e-11)
    assert spy.taken == [True, True]
    assert np.max(np.abs(fast.final_x[:40, 8:11])) > 20.0  # they still spin: the torque is saturated


def test_diverging_lanes_are_flushed_and_the_others_unharmed(spy):
    # lanes spinning at |w| T >> 2.8 (beyond RK4's stability) overflow within a few samples: they end
    # NaN in both loops (a flush of subnormals must not turn a NaN into 0, a silent "at rest"), and
    # the run is reported NONFINITE; the other lanes run on
    x0 = states(40, seed=4)
    x0[:5, 8:11] = 3000.0
    fast = run(x0, 1.0, 1e-2, meas=NoNoise())
    spy.off()
    ref = run(x0, 1.0, 1e-2, meas=NoNoise())
    assert spy.taken == [True]
    for r in (fast, ref):
        assert not np.any(np.all(np.isfinite(r.final_x[:5]), axis=-1))
        assert np.all(np.isfinite(r.final_x[5:]))
    # (before they overflow the diverging lanes amplify round-off: their switch counts may differ)
    for f in FIELDS:
        np.testing.assert_allclose(getattr(fast, f)[5:], getattr(ref, f)[5:], rtol=1e-11, atol=1e-12, err_msg=f)


def test_the_fast_loop_declines_what_it_does_not_implement(spy):
    x0 = states(8)
    moved = ConstantPose(normalize(np.array([0.9, 0.1, 0, 0, 0, 0.1, 0, 0])))
    run(x0, 0.1, 1e-2, reference=moved)
    run(x0, 0.1, 1e-2, meas=OrnsteinUhlenbeckEta(0.1, 1.0))
    run(x0, 0.1, 1e-2, law=MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4))
    run(x0, 0.1, 1e-2, meas=EtaGaussian(0.1, renormalize=True))
    run(x0, 0.1, 1e-2, meas=Sensors(EtaGaussian(0.1), EtaGaussian(0.1)))
    assert spy.taken == [False] * 5
    simulate(BODY, LAW, x0, 0.1, period=1e-2, measurement=BOTH, seed=0, backend="compiled")  # every sample kept
    assert spy.taken == [False] * 6


def test_packed_fields_are_distinct_and_the_parameters_fill_their_vector():
    offsets = {name: v for name, v in vars(fast_dynamics).items() if name.startswith("F_")}
    assert sorted(offsets.values()) == list(range(fast_dynamics.N_FIELDS))
    prm = {name: v for name, v in vars(fast_dynamics).items() if name.startswith("P_")}
    assert max(prm.values()) < fast_dynamics.N_PARAMETERS and len(set(prm.values())) == len(prm)
