"""One conformance suite over every registered controller, measurement model, plant and reference.

A new component joins these checks by being registered (components registered by other tests
are unregistered again, so this runs over the shipped ones plus whatever a user registered).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import CONTROLLERS, MEASUREMENTS, EtaGaussian, HybridHysteresis, HybridPoseWrench
from dqhybrid.hybrid import check_hybrid_arc
from dqhybrid.params import REQUIRED, schema
from dqhybrid.systems import PLANTS, REFERENCES, ConstantPose, RigidBodyDynamics, RigidBodyKinematics, simulate
from dqhybrid.testing import random_unit_dual_quaternions

RNG = np.random.default_rng(17)


def _example(cls):
    """An instance built from its declaration: required reals at a value inside their range."""
    kw = {}
    for p in schema(cls):
        if p.default is not REQUIRED:
            continue
        if p.kind in ("real", "int"):
            lo = p.gt if p.gt is not None else p.ge if p.ge is not None else 0.0
            hi = p.lt if p.lt is not None else p.le if p.le is not None else lo + 2.0
            v = lo + 0.3 * (hi - lo)
            kw[p.name] = int(round(v)) if p.kind == "int" else v
        elif p.kind == "choice":
            kw[p.name] = next(iter(p.choices))
        elif p.kind == "bool":
            kw[p.name] = False
        elif p.kind == "matrix":  # an inertia-like matrix: symmetric positive definite
            kw[p.name] = np.diag(np.linspace(1.0, 1.5, p.size))
        elif p.kind == "vector":
            kw[p.name] = tuple(np.linspace(0.1, 0.6, p.size))
        elif p.kind == "list":  # times
            kw[p.name] = (-1.0, 1.0, 2.5, 10.0)
        elif p.kind == "rows" and p.size == 8:  # unit dual quaternions, one per time
            kw[p.name] = tuple(tuple(A.normalize(np.arange(8.0) + k)) for k in range(4))
        elif p.kind == "component":  # a block (dqhybrid.systems.blocks): around the first registered one
            kw[p.name] = _example(p.choices[next(iter(p.choices))])
        else:
            pytest.skip(f"cannot build an example of {cls.__name__}: required {p.kind} parameter {p.name}")
    return cls(**kw)


BODY_TWIST_LAWS = sorted(k for k, c in CONTROLLERS.items() if c.output_kind == "body_twist")


@pytest.mark.parametrize("kind", BODY_TWIST_LAWS)
def test_controller_shapes_and_jump_logic(kind):
    c = _example(CONTROLLERS[kind])
    y = random_unit_dual_quaternions(RNG, (4, 3))
    m = c.initial_memory(0.0, y, None)
    assert m.shape == (4, 3, c.n_memory)
    assert c.update(0.0, y, m, None).shape == m.shape
    u = c.output(0.0, y, m, None)
    assert u.shape == (4, 3, c.n_output) and np.all(np.isfinite(u))
    # the sampled update is the jump map where y is strictly inside D, and no change strictly outside
    for mem in (np.ones_like(m), -np.ones_like(m)):
        jm = np.asarray(c.jump_margin(0.0, y, mem, None))
        upd = c.update(0.0, y, mem, None)
        inside, outside = jm > 1e-12, jm < -1e-12
        np.testing.assert_array_equal(upd[inside], np.asarray(c.jump(0.0, y, mem, None))[inside])
        np.testing.assert_array_equal(upd[outside], mem[outside])


@pytest.mark.parametrize("kind", BODY_TWIST_LAWS)
def test_controller_runs_alike_on_every_backend_it_has(kind):
    c = _example(CONTROLLERS[kind])
    x0 = random_unit_dual_quaternions(RNG, (5,))
    a = simulate(RigidBodyKinematics(), c, x0, 0.5, period=0.01, measurement=EtaGaussian(0.2), seed=2, backend="numpy")
    check_hybrid_arc(a[0].hybrid_arc(), a[0].hybrid_system())
    if not c.kernels:
        return
    b = simulate(
        RigidBodyKinematics(), c, x0, 0.5, period=0.01, measurement=EtaGaussian(0.2), seed=2, backend="compiled"
    )
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.memory, a.memory)


WRENCH_LAWS = sorted(k for k, c in CONTROLLERS.items() if c.output_kind == "wrench")


@pytest.mark.parametrize("kind", WRENCH_LAWS)
def test_wrench_laws_shapes_jump_logic_and_backends(kind):
    c = _example(CONTROLLERS[kind])
    plant = RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 1.2, 1.5]))
    x = np.concatenate([random_unit_dual_quaternions(RNG, (4, 3)), RNG.uniform(-1, 1, (4, 3, 6))], axis=-1)
    y = plant.output(x, ConstantPose().sample(0.0))
    m = c.initial_memory(0.0, y, None)
    assert m.shape == (4, 3, c.n_memory)
    u = c.output(0.0, y, m, None)
    assert u.shape == (4, 3, 6) and np.all(np.isfinite(u))
    for mem in (np.ones_like(m), -np.ones_like(m)):
        jm = np.asarray(c.jump_margin(0.0, y, mem, None))
        upd = c.update(0.0, y, mem, None)
        inside, outside = jm > 1e-12, jm < -1e-12
        np.testing.assert_array_equal(upd[inside], np.asarray(c.jump(0.0, y, mem, None))[inside])
        np.testing.assert_array_equal(upd[outside], mem[outside])
    a = simulate(plant, c, x[0], 0.5, period=0.01, measurement=EtaGaussian(0.2), seed=2, backend="numpy")
    check_hybrid_arc(a[0].hybrid_arc(), a[0].hybrid_system())
    if c.kernels:
        b = simulate(plant, c, x[0], 0.5, period=0.01, measurement=EtaGaussian(0.2), seed=2, backend="compiled")
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(b.memory, a.memory)


@pytest.mark.parametrize("kind", sorted(MEASUREMENTS))
def test_measurement_shapes_draws_and_backends(kind):
    m = _example(MEASUREMENTS[kind])
    x = random_unit_dual_quaternions(RNG, (6,))
    plant, law = RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3)
    if m.min_output > 8:  # a twist model: the output of a torque-driven body, [pose, twist]
        plant, law = RigidBodyDynamics(), HybridPoseWrench(1.0, 1.0, 1.0, 1.0, 0.3)
        x = np.concatenate([x, RNG.uniform(-1.0, 1.0, (6, 6))], axis=-1)
        with pytest.raises(ValueError, match=r"expected x of shape \(\.\.\., >= 14\)"):
            m.measure(0.0, x[:, :8], np.zeros((6, m.n_normals)) if m.n_normals else None)
    z = RNG.standard_normal((6, m.n_normals)) if m.n_normals else None
    y, state = m.measure(0.3, x, z, m.initial_state((6,)), 0.01)
    assert y.shape == x.shape and np.all(np.isfinite(y))
    assert m.initial_state((6,)).shape == (6, m.n_state)
    if not m.n_normals:  # deterministic: a second call gives the same
        np.testing.assert_array_equal(m.measure(0.3, x, None, m.initial_state((6,)), 0.01)[0], y)
    if m.min_output == 8:  # a pose model passes the rest of a longer output through
        xl = np.concatenate([x, RNG.uniform(-1.0, 1.0, (6, 6))], axis=-1)
        yl, _ = m.measure(0.3, xl, z, m.initial_state((6,)), 0.01)
        np.testing.assert_array_equal(yl[:, 8:], xl[:, 8:])
        np.testing.assert_allclose(yl[:, :8], y, rtol=0, atol=1e-15)
    if m.kernels:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = simulate(
                plant,
                law,
                plant.check_state(x) if m.min_output > 8 else x,
                0.3,
                period=0.01,
                measurement=m,
                seed=3,
                backend="numpy",
            )
            b = simulate(plant, law, x, 0.3, period=0.01, measurement=m, seed=3, backend="compiled")
        np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", sorted(PLANTS))
def test_plant_step_is_the_flow_over_a_short_period(kind):
    plant = _example(PLANTS[kind])
    n = plant.n_state
    if plant.state_kind == "pose":
        x = random_unit_dual_quaternions(RNG, ())
    elif plant.state_kind == "pose_twist":  # a pose, then n - 8 velocities
        x = np.concatenate([random_unit_dual_quaternions(RNG, ()), RNG.uniform(-1.0, 1.0, n - 8)])
    else:
        x = RNG.uniform(-1.0, 1.0, n)
        lo, hi = (getattr(plant.model, f"{s}_joint_limits", None) for s in ("lower", "upper"))
        if lo is not None:  # joints (the first n_joints) inside the robot's limits
            k = len(lo)
            with np.errstate(invalid="ignore"):  # a joint without limits: inf - inf
                finite = np.isfinite(lo) & np.isfinite(hi)
                mid = np.where(finite, 0.5 * (lo + hi), 0.0)
                half = np.where(finite, np.minimum(0.4 * (hi - lo), 1.0), 1.0)
            x[:k] = mid + half * x[:k]
    x = plant.check_state(x)
    u = 0.3 * RNG.standard_normal(plant.n_input)
    errs = []
    for T in (1e-3, 5e-4):
        errs.append(np.max(np.abs((plant.step(x, u, T) - x) / T - plant.flow(0.0, x, u))))
    assert errs[1] < 0.6 * errs[0] + 1e-12  # the step is the flow to first order (or exactly)
    ref = ConstantPose().sample(0.0)
    e = plant.output(x, ref)
    assert e.shape == (plant.n_output,)
    # the names results files give the state and output components: one distinct name each
    for names, size in ((plant.state_names, n), (plant.output_names, plant.n_output)):
        assert len(names) == len(set(names)) == size
    np.testing.assert_allclose(e[:8], plant.pose(x), atol=1e-15)  # identity reference: the error is the pose
    assert plant.with_input(plant.input_kind).input_kind == plant.input_kind
    with pytest.raises(ValueError):
        plant.check_state(np.zeros(n + 1))


@pytest.mark.parametrize("kind", sorted(REFERENCES))
def test_reference_is_unit_and_consistent_with_its_twist(kind):
    ref = _example(REFERENCES[kind])
    h = 1e-6
    for t in (0.0, 0.7, 2.3):
        s = ref.sample(t)
        assert s.x_d.shape == (8,) and s.xi_d.shape == (6,) and s.dxi_d.shape == (6,)
        assert bool(A.is_unit(s.x_d))
        dx = (ref.x_d(t + h) - ref.x_d(t - h)) / (2 * h)
        np.testing.assert_allclose(dx, 0.5 * A.mul(s.x_d, A.from_vec6(s.xi_d)), atol=1e-7)
        np.testing.assert_allclose((ref.xi_d(t + h) - ref.xi_d(t - h)) / (2 * h), s.dxi_d, atol=1e-5)
