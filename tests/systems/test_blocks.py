"""The composable blocks (dqhybrid.systems.blocks) against closed forms, on the numpy and compiled backends.

An open-loop law whose output is a known function of time (``TimeLaw``, defined here with its
kernels) makes every closed form exact: the lagged input is ``1 - e^{-t/tau}``, a delay shifts
``Solution.u`` or ``Solution.y`` by exactly ``n`` samples, and saturation clips to its limit.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest

from dqhybrid.control import (
    CONTROLLERS,
    MEASUREMENTS,
    Controller,
    EtaGaussian,
    HybridHysteresis,
    NoNoise,
    Sensors,
)
from dqhybrid.params import ComponentTable, Param, kernel_parameters, param
from dqhybrid.systems import (
    PLANTS,
    ActuatorLag,
    InputDelay,
    MeasurementDelay,
    RigidBodyKinematics,
    Saturation,
    pose_error,
    rigid_body_step,
    simulate,
)

BACKENDS = ("numpy", "compiled")
T = 0.01
IDENTITY = np.eye(8)[0]


def time_law_output(t, y, m, r, prm, u):
    for c in range(6):
        u[c] = prm[c] * (1.0 + prm[6] * t)


def time_law_init(t, y, r, prm, m):
    m[0] = 1.0


def time_law_update(t, y, m, r, prm, mn):
    mn[0] = m[0]


@dataclass(frozen=True)
class TimeLaw(Controller):
    """An open-loop law (defined in a test file): ``u(t) = twist (1 + rate t)``, whatever the measurement."""

    twist: tuple[float, ...] = param(kind="vector", size=6, doc="the body twist at t = 0")
    rate: float = param(0.0, doc="relative growth per second")

    kind: ClassVar[str] = "test_time_law"
    kernels: ClassVar[dict] = {"init": time_law_init, "update": time_law_update, "output": time_law_output}

    def output(self, t: float, y: Any, m: Any, ref: Any = None) -> np.ndarray:
        y = np.asarray(y, dtype=np.float64)
        return np.broadcast_to(np.array(self.twist) * (1.0 + self.rate * t), y.shape[:-1] + (6,)).copy()


def _run(plant, law, backend, horizon=1.0, measurement=None, x0=IDENTITY, **kw):
    return simulate(
        plant, law, x0, horizon, period=T, measurement=measurement or NoNoise(), seed=5, backend=backend, **kw
    )


# ------------------------------------------------------------------------------------------------ ActuatorLag
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_lagged_constant_twist_follows_the_closed_form(backend):
    """Under a constant commanded rate w about z, the actual rate is w (1 - e^{-t/tau}) and the body's angle is
    its integral w (t - tau (1 - e^{-t/tau})), both exactly at every sample (the inner step uses the period mean)."""
    w, tau = 0.8, 0.25
    sol = _run(ActuatorLag(RigidBodyKinematics(), tau=tau), TimeLaw(twist=(0, 0, w, 0, 0, 0)), backend)
    assert sol.backend == backend
    t = np.asarray(sol.t)
    x = np.asarray(sol.x)
    np.testing.assert_allclose(x[:, 10], w * (1.0 - np.exp(-t / tau)), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(x[:, [8, 9, 11, 12, 13]], 0.0)
    angle = w * (t - tau * (1.0 - np.exp(-t / tau)))
    np.testing.assert_allclose(x[:, 0], np.cos(angle / 2), rtol=0, atol=1e-13)
    np.testing.assert_allclose(x[:, 3], np.sin(angle / 2), rtol=0, atol=1e-13)
    assert angle[-1] < w * t[-1] - 0.9 * w * tau  # the lag shows: far behind the unlagged turn
    np.testing.assert_array_equal(np.asarray(sol.u), np.broadcast_to([0, 0, w, 0, 0, 0], (t.size - 1, 6)))


def test_the_lag_in_continuous_time_follows_the_same_closed_form():
    w, tau = 0.8, 0.25
    sol = simulate(ActuatorLag(RigidBodyKinematics(), tau=tau), TimeLaw(twist=(0, 0, w, 0, 0, 0)), IDENTITY, 1.0)
    t, x = np.asarray(sol.t), np.asarray(sol.x)
    np.testing.assert_allclose(x[:, 10], w * (1.0 - np.exp(-t / tau)), atol=1e-5)
    np.testing.assert_allclose(x[:, 3], np.sin(w * (t - tau * (1.0 - np.exp(-t / tau))) / 2), atol=1e-5)


def test_the_lag_state_the_step_and_the_protocol():
    lag = ActuatorLag(RigidBodyKinematics(), tau=0.5)
    assert (lag.n_state, lag.n_input, lag.n_output, lag.input_kind, lag.state_kind) == (14, 6, 8, "body_twist", "pose")
    assert lag.state_names[8:] == tuple(f"u_act{i}" for i in range(6))
    x0 = lag.check_state(IDENTITY)  # the inner state alone: the lag at rest
    np.testing.assert_array_equal(x0, np.r_[IDENTITY, np.zeros(6)])
    np.testing.assert_array_equal(lag.check_state(np.r_[IDENTITY, np.ones(6)])[8:], 1.0)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 8\).*or \(\.\.\., 14\)"):
        lag.check_state(np.zeros(10))
    # a step from a moving actuator: the lag's exact ZOH, and the inner step with the period mean
    x = np.r_[IDENTITY, 0.2, -0.1, 0.3, 0.0, 0.1, 0.0]
    u = np.array([1.0, 0.0, -0.5, 0.2, 0.0, 0.0])
    nxt = lag.step(x, u, 0.1)
    d = np.exp(-0.1 / 0.5)
    np.testing.assert_allclose(nxt[8:], u + (x[8:] - u) * d, rtol=1e-15)
    mean = u + (x[8:] - u) * (1 - d) * 0.5 / 0.1
    np.testing.assert_allclose(nxt[:8], rigid_body_step(IDENTITY, mean, 0.1), rtol=0, atol=1e-15)
    # the flow and the batch
    f = lag.flow(0.0, x, u)
    np.testing.assert_allclose(f[8:], (u - x[8:]) / 0.5)
    np.testing.assert_allclose(f[:8], RigidBodyKinematics().flow(0.0, IDENTITY, x[8:]))
    assert lag.step(np.stack([x, x, x]), u, 0.1).shape == (3, 14)
    assert lag.kernel_vector().tolist() == [0.5]
    # registered, and the class says "not known until built" where the inner plant decides
    assert PLANTS["actuator_lag"] is ActuatorLag
    assert ActuatorLag.input_kind is None and ActuatorLag.kernels is None and ActuatorLag.hosted is None


@dataclass(frozen=True)
class HostedBody(RigidBodyKinematics):
    """The kinematic body stepped by per-element Python functions only (as an engine's plant is)."""

    kind: ClassVar[str] = "test_hosted_body"
    kernels: ClassVar[Any] = None

    def hosted(self) -> dict[str, Any]:
        def output(x, r, e):
            e[:] = pose_error(r[:8], x)

        def step(x, u, period, x_out):
            x_out[:] = rigid_body_step(x, u, period)

        return {"output": output, "step": step}


def test_a_lag_on_a_hosted_plant_runs_hosted_and_agrees_with_numpy():
    lag = ActuatorLag(HostedBody(), tau=0.2)
    assert lag.kernels is None and callable(lag.hosted)
    law = HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)
    x0 = np.array([0.0, 0.6, 0.8, 0.0, 0.1, 0.2, -0.3, 0.4])
    x0[4:] -= x0[:4] * (x0[:4] @ x0[4:])  # the dual part orthogonal: a unit dual quaternion
    hosted = _run(lag, law, "hosted", measurement=EtaGaussian(0.05), x0=x0)
    bare = _run(lag, law, "numpy", measurement=EtaGaussian(0.05), x0=x0)
    assert hosted.backend == "hosted"
    np.testing.assert_allclose(np.asarray(hosted.x), np.asarray(bare.x), rtol=0, atol=1e-12)
    assert ActuatorLag(RigidBodyKinematics(), tau=0.2).hosted is None  # the inner plant is not hosted


# ------------------------------------------------------------------------------------------------ InputDelay
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n", [1, 3])
def test_a_delay_shifts_the_output_sequence_by_exactly_n_samples(backend, n):
    law = TimeLaw(twist=(0.1, -0.2, 0.3, 0.05, 0.0, -0.1), rate=2.0)
    bare = np.asarray(_run(RigidBodyKinematics(), law, backend).u)
    sol = _run(RigidBodyKinematics(), InputDelay(law, n=n), backend)
    u = np.asarray(sol.u)
    np.testing.assert_array_equal(u[n:], bare[:-n])
    np.testing.assert_array_equal(u[:n], 0.0)
    init = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    u0 = np.asarray(_run(RigidBodyKinematics(), InputDelay(law, n=n, initial=init), backend).u)
    np.testing.assert_array_equal(u0[:n], np.broadcast_to(init, (n, 6)))
    np.testing.assert_array_equal(u0[n:], bare[:-n])
    mem = np.asarray(sol.memory)  # [inner memory, u_{k-n}, ..., u_k] after the update of sample k
    assert mem.shape[-1] == 1 + (n + 1) * 6
    np.testing.assert_array_equal(mem[1:, 1 + n * 6 :], bare)


def test_a_delayed_closed_loop_agrees_across_backends_and_keeps_the_inner_memory_first():
    law = InputDelay(HybridHysteresis(k1=2.0, k2=2.0, delta=0.3), n=4)
    x0 = np.array([0.0, 0.6, 0.8, 0.0, 0.1, 0.2, -0.3, 0.4])
    x0[4:] -= x0[:4] * (x0[:4] @ x0[4:])
    a, b = (_run(RigidBodyKinematics(), law, be, 3.0, EtaGaussian(0.2), x0) for be in BACKENDS)
    np.testing.assert_allclose(np.asarray(a.x), np.asarray(b.x), rtol=0, atol=1e-12)
    h = np.asarray(a.memory)[:, 0]
    assert set(np.unique(h)) <= {-1.0, 1.0}  # the hybrid law's logic variable, as without the delay
    assert InputDelay.n_memory is None and law.n_memory == 1 + 5 * 6
    with pytest.raises(ValueError, match="only in a sampled loop"):
        simulate(RigidBodyKinematics(), law, x0, 1.0)


def test_a_delay_checks_its_initial_output():
    with pytest.raises(ValueError, match=r"Expected initial to have 6 numbers"):
        InputDelay(TimeLaw(twist=(0,) * 6), n=2, initial=(1.0, 2.0))
    with pytest.raises(ValueError, match=r"Expected n to be an integer in \[1, 10000\], got 0"):
        InputDelay(TimeLaw(twist=(0,) * 6), n=0)
    with pytest.raises(TypeError, match=r"Expected controller to be a controller object"):
        InputDelay("hybrid", n=2)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------------ Saturation
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("mode", ["norm", "element"])
def test_saturation_clips_to_the_limit_and_leaves_small_inputs_unchanged(backend, mode):
    law = TimeLaw(twist=(0.1, -0.2, 0.3, 0.05, 0.0, -0.1), rate=3.0)  # |u| grows from 0.39 to 1.5
    bare = np.asarray(_run(RigidBodyKinematics(), law, backend).u)
    limit = 0.25 if mode == "element" else 0.8
    u = np.asarray(_run(RigidBodyKinematics(), Saturation(law, limit=limit, mode=mode), backend).u)
    if mode == "norm":
        size = np.linalg.norm(bare, axis=-1)
        small = size <= limit
        assert small.any() and (~small).any()
        np.testing.assert_array_equal(u[small], bare[small])  # bit for bit
        np.testing.assert_allclose(np.linalg.norm(u[~small], axis=-1), limit, rtol=1e-15)
        np.testing.assert_allclose(u[~small], bare[~small] * (limit / size[~small, None]), rtol=1e-15)
    else:
        inside = np.abs(bare) <= limit
        assert inside.any() and (~inside).any()
        np.testing.assert_array_equal(u[inside], bare[inside])
        np.testing.assert_array_equal(u[~inside], np.sign(bare[~inside]) * limit)


def test_saturation_keeps_the_inner_logic_and_lyapunov_monitor():
    law = Saturation(HybridHysteresis(k1=3.0, k2=3.0, delta=0.3), limit=0.4)
    assert law.n_memory == 1 and "lyapunov" in law.kernels  # the inner law's compiled monitor
    x0 = np.array([0.0, 0.6, 0.8, 0.0, 0.1, 0.2, -0.3, 0.4])
    x0[4:] -= x0[:4] * (x0[:4] @ x0[4:])
    a, b = (_run(RigidBodyKinematics(), law, be, 3.0, EtaGaussian(0.2), x0, save="all") for be in BACKENDS)
    np.testing.assert_allclose(np.asarray(a.x), np.asarray(b.x), rtol=0, atol=1e-12)
    assert np.max(np.linalg.norm(np.asarray(a.u), axis=-1)) <= 0.4 * (1 + 1e-15)
    assert int(b.summary.v_increases) >= 0  # the compiled monitor watches the saturated loop
    assert (int(a.summary.v_increases) >= 0) == (getattr(law.controller, "lyapunov", None) is not None)
    assert law.lyapunov is getattr(law.controller, "lyapunov", None)  # the numpy monitor, where it has one
    # and in continuous time: the inner law's flow and jump sets
    c = simulate(RigidBodyKinematics(), law, x0, 2.0)
    assert np.max(np.linalg.norm(np.asarray(c.u), axis=-1)) <= 0.4 * (1 + 1e-12)
    assert "lyapunov" not in Saturation(TimeLaw(twist=(0,) * 6), limit=1.0).kernels


# ------------------------------------------------------------------------------------------------ MeasurementDelay
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n", [1, 4])
def test_a_measurement_delay_shifts_y_by_exactly_n_samples(backend, n):
    law = TimeLaw(twist=(0.1, -0.2, 0.3, 0.05, 0.0, -0.1), rate=1.0)  # open loop: the same motion
    x0 = np.stack([IDENTITY, np.array([0.0, 1.0, 0, 0, 0, 0, 0, 0])])
    bare = _run(RigidBodyKinematics(), law, backend, measurement=EtaGaussian(0.05), x0=x0)
    sol = _run(RigidBodyKinematics(), law, backend, measurement=MeasurementDelay(EtaGaussian(0.05), n=n), x0=x0)
    np.testing.assert_array_equal(np.asarray(sol.x), np.asarray(bare.x))
    y, yb = np.asarray(sol.y), np.asarray(bare.y)
    np.testing.assert_array_equal(y[n:], yb[:-n])
    np.testing.assert_array_equal(y[:n], np.broadcast_to(yb[:1], (n,) + yb.shape[1:]))  # the first reading


def test_a_delayed_chain_of_models_agrees_across_backends():
    chain = Sensors(EtaGaussian(0.05), EtaGaussian(0.02))
    law = HybridHysteresis(k1=2.0, k2=2.0, delta=0.3)
    model = MeasurementDelay(chain, n=2)
    assert model.n_normals == chain.n_normals == 2 and model.n_state == 1 + 2 * 8
    assert kernel_parameters(model).tolist() == kernel_parameters(chain).tolist()
    x0 = np.array([0.0, 0.6, 0.8, 0.0, 0.1, 0.2, -0.3, 0.4])
    x0[4:] -= x0[:4] * (x0[:4] @ x0[4:])
    a, b = (_run(RigidBodyKinematics(), law, be, 2.0, model, x0) for be in BACKENDS)
    np.testing.assert_allclose(np.asarray(a.y), np.asarray(b.y), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(a.x), np.asarray(b.x), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="only in a sampled loop"):
        simulate(RigidBodyKinematics(), law, x0, 1.0, measurement=MeasurementDelay(NoNoise(), n=1))


# ------------------------------------------------------------------------------------------------ declarations
def test_blocks_are_declared_registered_and_documented():
    assert CONTROLLERS["input_delay"] is InputDelay and CONTROLLERS["saturation"] is Saturation
    assert MEASUREMENTS["measurement_delay"] is MeasurementDelay
    md = CONTROLLERS.markdown()
    assert "| `controller` | a nested `controller` table (its `kind` and parameters) | – | required |" in md
    assert "### `input_delay`: InputDelay" in md and "### `saturation`: Saturation" in md
    assert "| `plant` | a nested `plant` table" in PLANTS.markdown()
    # a nested component's manifest entry is a nested dict; a file's validated table is hashable and JSON-ready
    d = InputDelay(Saturation(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), limit=0.5), n=2)
    p = d.parameters()
    assert p["controller"]["kind"] == "saturation" and p["controller"]["controller"]["delta"] == 0.3
    json.dumps(p)
    table = ComponentTable({"kind": "hybrid", "k": 1.0, "delta": 0.3})
    assert hash(table) == hash(ComponentTable({"delta": 0.3, "kind": "hybrid", "k": 1.0}))
    built = CONTROLLERS.build("input_delay", {"n": 2, "controller": table})
    assert built.controller == HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)
    with pytest.raises(ValueError, match="Expected a Registry as choices"):
        Param(name="inner", kind="component")


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_stepper_runs_a_block_law_and_returns_the_saved_runs_u_bit_for_bit(backend):
    from dqhybrid.control import Stepper

    law = InputDelay(Saturation(HybridHysteresis(k1=2.0, k2=2.0, delta=0.3), limit=0.5), n=3)
    x0 = np.array([0.0, 0.6, 0.8, 0.0, 0.1, 0.2, -0.3, 0.4])
    x0[4:] -= x0[:4] * (x0[:4] @ x0[4:])
    sol = _run(RigidBodyKinematics(), law, "compiled", 1.0, EtaGaussian(0.2), x0)
    stepper = Stepper(law, period=T, backend=backend)
    assert stepper.backend == backend
    u = np.array([stepper(k * T, np.asarray(sol.y)[k]).copy() for k in range(len(sol.u))])
    np.testing.assert_array_equal(u, np.asarray(sol.u))
