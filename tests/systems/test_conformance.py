"""One conformance suite over every registered controller, measurement model, plant and reference.

A new component joins these checks by being registered (components registered by other tests
are unregistered again, so this runs over the shipped ones, the robots' ones (imported here)
plus whatever a user registered). The checks themselves are :mod:`dqhybrid.testing`'s
``check_plant``, ``check_controller``, ``check_measurement`` and ``check_reference`` (a plugin
author runs the same on a component); ``tests/test_conformance_planted.py`` shows each can fail.
A test id names what does not apply to a component (``numpy-only``, ``hosted``) and the test
asserts that exactly that was skipped.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

import dqhybrid.robots  # noqa: F401 - the robots' plants and laws join the registries, so the suites cover them
from dqhybrid import algebra as A
from dqhybrid.control import (
    CONTROLLERS,
    MEASUREMENTS,
    OUTPUT_KINDS,
    EtaGaussian,
    HybridHysteresis,
    HybridPoseWrench,
    Sensors,
    TwistGaussian,
)
from dqhybrid.hybrid import check_hybrid_arc
from dqhybrid.params import Component, param
from dqhybrid.systems import (
    PLANTS,
    REFERENCES,
    ConstantPose,
    RigidBodyDynamics,
    RigidBodyKinematics,
    ScrewMotion,
    simulate,
)
from dqhybrid.testing import (
    SUMMARY_FIELDS,
    check_controller,
    check_measurement,
    check_plant,
    check_reference,
    example_component,
    random_unit_dual_quaternions,
)

RNG = np.random.default_rng(17)
NUMPY_ONLY = "compiled kernels: none (numpy only)"
HOSTED = "compiled kernels: none (engine-stepped: the hosted functions are checked instead)"


def _example(cls):
    """An instance built from its declaration (:func:`dqhybrid.testing.example_component`)."""
    return example_component(cls)


def _paths(cls) -> str:
    """What a component's paths are, for its test id: compiled, hosted (an engine steps it) or numpy only."""
    obj = _example(cls)  # an instance: a block (dqhybrid.systems.blocks) has kernels only around a component
    if obj.kernels:
        return "compiled"
    return "hosted-no-kernels" if callable(getattr(obj, "hosted", None)) else "numpy-only-no-kernels"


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
    # numpy against compiled, at the identity and under moving references: test_controller_conforms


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
    # numpy against compiled, at the identity and under moving references: test_controller_conforms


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


# --- plants ------------------------------------------------------------------------------


def _plant_cases():
    """Every registered plant with every input kind it takes, its id naming its paths."""
    for kind, cls in PLANTS.items():
        plant = _example(cls)
        for input_kind in OUTPUT_KINDS:
            try:
                plant.with_input(input_kind)
            except ValueError:
                continue
            yield pytest.param(kind, input_kind, id=f"{kind}-{input_kind}-{_paths(cls)}")


@pytest.mark.parametrize("kind, input_kind", list(_plant_cases()))
def test_plant_conforms(kind, input_kind):
    # compiled (or hosted) output and step equal numpy's on random states, inputs and moving references;
    # the step is its flow over a period (solve_ivp); distinct names for the state and output
    cls = PLANTS[kind]
    plant = _example(cls).with_input(input_kind)
    skipped = check_plant(plant, rng=np.random.default_rng([ord(c) for c in kind + input_kind]))
    assert skipped == {"compiled": [], "hosted-no-kernels": [HOSTED]}.get(_paths(cls), [NUMPY_ONLY])


@pytest.mark.parametrize("kind", sorted(PLANTS))
def test_plant_protocol_basics(kind):
    plant = _example(PLANTS[kind])
    n = plant.n_state
    assert plant.with_input(plant.input_kind).input_kind == plant.input_kind
    with pytest.raises(ValueError):
        plant.check_state(np.zeros(n + 1))


# --- controllers -------------------------------------------------------------------------


def _compiled_plant_for(controller):
    """The first registered plant with compiled kernels that takes the controller's output, or None."""
    for cls in PLANTS.values():
        if cls.kernels:
            try:
                return _example(cls).with_input(controller.output_kind)
            except ValueError:
                continue
    return None


def _any_plant_for(controller):
    for cls in PLANTS.values():
        try:
            return _example(cls).with_input(controller.output_kind)
        except ValueError:
            continue
    raise AssertionError(f"no registered plant takes {controller.output_kind} inputs")


def _tracking(controller, plant):
    """The controller with the plant's model as its feed-forward parameters (mass, inertia), where it has them."""
    model = {p: getattr(plant, p) for p in controller.feedforward_parameters if hasattr(plant, p)}
    return dataclasses.replace(controller, **model) if model else controller


def _controller_id(kind):
    c = _example(CONTROLLERS[kind])
    if not c.kernels:
        return f"{kind}-numpy-only-no-kernels"
    return f"{kind}-compiled" if _compiled_plant_for(c) else f"{kind}-no-compiled-plant-takes-it"


LOOP_FIELDS = tuple(f for f in SUMMARY_FIELDS if f != "v_increases")  # v_increases: its own test below


@pytest.mark.parametrize("kind", sorted(CONTROLLERS), ids=_controller_id)
def test_controller_conforms(kind):
    # compiled init, update and output equal numpy's element by element under moving references, and the
    # numpy and compiled closed loops (identity, screw motion, waypoints; with and without noise) are one run
    c = _example(CONTROLLERS[kind])
    plant = _compiled_plant_for(c)
    if not c.kernels or plant is None:
        plant = _any_plant_for(c)  # numpy only: its closed loop under a moving reference is a hybrid arc
        ref = ScrewMotion(twist=(0.2, 0.0, 0.3, 0.1, 0.0, 0.0))
        x0 = plant.check_state(np.zeros(plant.n_state)) if plant.state_kind == "joints" else A.IDENTITY
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = simulate(plant, _tracking(c, plant), x0, 0.1, period=0.01, reference=ref, backend="numpy")
        assert np.all(np.isfinite(sol.u))
        check_hybrid_arc(sol.hybrid_arc(), sol.hybrid_system())
        assert check_controller(c, plant) == ([NUMPY_ONLY] if not c.kernels else [])
        return
    assert check_controller(_tracking(c, plant), plant, summary_fields=LOOP_FIELDS) == []


def _lyapunov_case(kind):
    cls = CONTROLLERS[kind]
    if cls.kernels and "lyapunov" in cls.kernels and not callable(getattr(cls, "lyapunov", None)):
        reason = (
            "numpy reports summary.v_increases = -1 (no Lyapunov monitor: the law has a compiled 'lyapunov' "
            "kernel but no numpy lyapunov method), compiled counts them (0 here): a difference of 1 per trajectory"
        )
        return pytest.param(kind, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason))
    return kind


@pytest.mark.parametrize("kind", [_lyapunov_case(k) for k in sorted(CONTROLLERS) if CONTROLLERS[k].kernels])
def test_controller_summaries_agree_on_lyapunov_increases(kind):
    c = _example(CONTROLLERS[kind])
    plant = _compiled_plant_for(c)
    if plant is None:
        pytest.skip(f"no registered plant with compiled kernels takes {c.output_kind}")
    refs = [ConstantPose()]
    check_controller(_tracking(c, plant), plant, references=refs, measurements=[EtaGaussian(0.05)])


# --- measurement models --------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(MEASUREMENTS), ids=lambda k: f"{k}-{_paths(MEASUREMENTS[k])}")
def test_measurement_conforms(kind):
    # the compiled measure kernel equals numpy's measure on the same normals, its state carried alike
    model = _example(MEASUREMENTS[kind])
    assert check_measurement(model) == ([] if model.kernels else [NUMPY_ONLY])


def test_a_chain_of_measurement_models_conforms():
    assert check_measurement(Sensors(EtaGaussian(0.1), TwistGaussian(0.05, 0.02))) == []


# --- references ----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(REFERENCES), ids=lambda k: f"{k}-{_paths(REFERENCES[k])}")
def test_reference_conforms(kind):
    # unit, consistent with its twist and twist rate, arrays of times row for row, compiled sample = numpy's
    cls = REFERENCES[kind]
    assert check_reference(_example(cls)) == ([] if cls.kernels else [NUMPY_ONLY])


def test_a_screw_motion_from_another_start_conforms():
    start = tuple(float(v) for v in random_unit_dual_quaternions(np.random.default_rng(5), ()))
    assert check_reference(ScrewMotion(twist=(-0.4, 0.3, 0.9, 0.2, -0.5, 0.1), start=start)) == []


# --- the checks' own input errors ----------------------------------------------------------


def test_the_checks_name_what_they_cannot_use():
    class OddState(RigidBodyKinematics):
        state_kind = "quaternion_and_spin"

    with pytest.raises(
        ValueError, match=r"state_kind 'quaternion_and_spin'; expected 'pose', 'pose_twist' or 'joints'"
    ):
        check_plant(OddState())
    assert check_plant(OddState(), states=random_unit_dual_quaternions(RNG, (3,))) == []  # its own states
    with pytest.raises(TypeError, match="Expected rng to be a numpy.random.Generator or None, got int"):
        check_measurement(EtaGaussian(0.1), rng=3)
    with pytest.raises(ValueError, match="the rigid_body plant takes body_twist inputs, not wrench"):
        check_controller(_example(CONTROLLERS["hybrid_wrench"]), RigidBodyKinematics())

    @dataclasses.dataclass(frozen=True)
    class NeedsRows(Component):
        poses: tuple = param(kind="rows", size=3, doc="rows of 3")

    with pytest.raises(ValueError, match=r"required parameter 'poses' is of kind 'rows'; expected real, int"):
        example_component(NeedsRows)
