r"""Composable blocks: an actuator lag, an input delay, input saturation and a measurement delay (layer 2.5).

Each block wraps *any* component of its sort and is itself one: a frozen
dataclass with declared parameters (:mod:`dqhybrid.params`; the wrapped
component is a ``"component"`` parameter, a nested table in scenario files),
registered in its registry, and it runs wherever the component it wraps runs:

* :class:`ActuatorLag` wraps a plant (``PLANTS``): a first-order lag
  ``u_act' = (u_cmd - u_act) / tau`` on its input; state ``[inner state, u_act]``.
* :class:`InputDelay` wraps a controller (``CONTROLLERS``): its output delayed by ``n``
  samples; memory ``[inner memory, u_{k-n}, ..., u_k]``.
* :class:`Saturation` wraps a controller: its output saturated (norm or element-wise).
* :class:`MeasurementDelay` wraps a measurement model (``MEASUREMENTS``): its measurement
  delayed by ``n`` samples; state ``[inner state, filled flag, y_{k-n}, ..., y_{k-1}]``.

**Backends.** The numpy methods call the inner component's numpy methods. The
compiled kernels (the ABI of :mod:`dqhybrid.systems.compiled.generic`) are made
by a kernel factory (``dqhybrid.systems.block_kernels``) that closes over the
inner component's *compiled* kernels
(:func:`~dqhybrid.systems.compiled.generic.compile_kernel`, or the chain of a
:class:`~dqhybrid.control.Sensors`), memoised per inner kernel table and sizes,
so a block of a block compiles too. A block's parameter vector (``kernel_vector``)
is the inner component's followed by the block's own numbers. A lag on a plant
that an engine steps (``hosted()``) is hosted too; the controller and measurement
blocks have kernels wherever the inner one has them, so they run on the hosted
backend with any hosted plant. Delays count samples: they refuse the
continuous-time loop.

**Files** (``docs/blocks.md``)::

    [controller]
    kind = "input_delay"
    n = 2
    controller = {kind = "hybrid", k = 1.0, delta = 0.4}

Hand-written; python-control's ``interconnect`` and HyEQ's zero-order-hold blocks
compose systems in general, these wrap one slot of the fixed four-slot loop of
:func:`~dqhybrid.systems.simulate`. See ``docs/blocks.md``, ``docs/conventions.md`` and
``docs/architecture.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.control.controllers import CONTROLLERS, Controller
from dqhybrid.control.noise import MEASUREMENTS, MeasurementModel
from dqhybrid.params import Delegated, FileFail, param
from dqhybrid.systems import block_kernels as BK
from dqhybrid.systems.plant import PLANTS, Plant

if TYPE_CHECKING:
    from dqhybrid.systems.reference import ReferenceSample

__all__ = ["ActuatorLag", "InputDelay", "Saturation", "MeasurementDelay"]

#: Most samples a delay may hold (its buffer lives in every trajectory's memory or state).
MAX_DELAY = 10_000


class _PerInstance:
    """A class attribute computed from the instance (``fn(obj)``); ``None`` on the class, where no inner
    component exists yet (the registries and file checks that read a class see "not known until built")."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn
        self.__doc__ = fn.__doc__

    def __get__(self, obj: object | None, owner: type | None = None) -> Any:
        return None if obj is None else self.fn(obj)


# ---------------------------------------------------------------------------------------------- the plant
@PLANTS.register
@dataclass(frozen=True)
class ActuatorLag(Plant):
    r"""A first-order lag on any plant's input: ``u_act' = (u_cmd - u_act) / tau`` drives the plant.

    The state is the inner plant's followed by the actual input ``u_act`` (``n_input``
    components, named ``u_act0, u_act1, ...``); the commanded input ``u_cmd`` is what the
    controller outputs, held over each period. The output, the pose and the input kind are
    the inner plant's.

    **The step** over a period ``T`` with ``u_cmd`` held is the exact zero-order-hold step
    of the lag, ``u_act <- u_cmd + (u_act - u_cmd) e^{-T/tau}``, and the inner plant's own
    step driven by the **period average** of the actual input,
    ``u_cmd + (u_act - u_cmd) (tau/T)(1 - e^{-T/tau})`` (held). For the kinematic body
    turning about a fixed axis this is exact: the angle after the step is the integral
    of the lagged rate, ``w (t - tau (1 - e^{-t/tau}))`` from rest under a constant
    command ``w``; otherwise it is second-order accurate in ``T`` (an input that varies
    within the period is replaced by its mean). ``flow`` is the exact vector field
    ``[inner flow at u_act, (u_cmd - u_act) / tau]`` (the continuous-time loop).

    An initial state of the inner plant's size starts the lag at rest (``u_act = 0``);
    ``[inner state, u_act]`` starts it at ``u_act``.

    Parameters
    ----------
    plant : Plant
        The plant whose input lags (a nested ``plant = {kind = ...}`` table in files).
    tau : float
        Time constant of the lag (s), ``> 0``.

    Examples
    --------
    >>> from dqhybrid.systems import RigidBodyKinematics
    >>> lag = ActuatorLag(RigidBodyKinematics(), tau=0.5)
    >>> lag.n_state, lag.input_kind
    (14, 'body_twist')
    >>> x = lag.step(lag.check_state(np.eye(8)[0]), np.array([0, 0, 1.0, 0, 0, 0]), 0.5)
    >>> bool(abs(x[10] - (1 - np.exp(-1.0))) < 1e-15)  # u_act = 1 - e^{-t/tau}
    True
    """

    plant: Plant = param(kind="component", choices=PLANTS, doc="the plant whose input lags")
    tau: float = param(gt=0, unit="s", doc="time constant of the lag")

    kind: ClassVar[str] = "actuator_lag"
    input_kind = Delegated[str]("plant")
    n_input = Delegated[int]("plant")
    n_output = Delegated[int]("plant")
    state_kind = Delegated[str]("plant")

    @property
    def n_state(self) -> int:
        return int(self.plant.n_state) + int(self.n_input)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(self.plant.state_names) + tuple(f"u_act{i}" for i in range(self.n_input))

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(self.plant.output_names)

    def _split(self, x: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        x = np.asarray(x, dtype=np.float64)
        n = int(self.plant.n_state)
        return x[..., :n], x[..., n:]

    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        x0 = np.asarray(x0, dtype=np.float64)
        n, nu = int(self.plant.n_state), int(self.n_input)
        if x0.ndim == 0 or x0.shape[-1] not in (n, n + nu):
            raise ValueError(
                f"Expected {name} of shape (..., {n}) (the {type(self.plant).__name__} state: the lag starts at "
                f"rest) or (..., {n + nu}) (that state, then the actual input), got {x0.shape}"
            )
        inner = np.asarray(self.plant.check_state(x0[..., :n], name), dtype=np.float64)
        act = x0[..., n:] if x0.shape[-1] == n + nu else np.zeros(x0.shape[:-1] + (nu,))
        return np.concatenate([inner, np.broadcast_to(act, inner.shape[:-1] + (nu,))], axis=-1)

    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        return np.asarray(self.plant.pose(self._split(x)[0]), dtype=np.float64)

    def output(self, x: RealArrayLike, ref: ReferenceSample) -> NDArray[np.float64]:
        return np.asarray(self.plant.output(self._split(x)[0], ref), dtype=np.float64)

    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        inner, act = self._split(x)
        u = np.asarray(u, dtype=np.float64)
        decay = math.exp(-period / self.tau)
        mean = -math.expm1(-period / self.tau) * self.tau / period
        held = u + (act - u) * mean
        nxt = np.asarray(self.plant.step(inner, held, period), dtype=np.float64)
        act_next = u + (act - u) * decay
        return np.concatenate([nxt, np.broadcast_to(act_next, nxt.shape[:-1] + act_next.shape[-1:])], axis=-1)

    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        inner, act = self._split(x)
        u = np.asarray(u, dtype=np.float64)
        dx = np.asarray(self.plant.flow(t, inner, act), dtype=np.float64)
        return np.concatenate([dx, (u - act) / self.tau], axis=-1)

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        inner, act = self._split(x)
        return np.concatenate([np.asarray(self.plant.project(inner), dtype=np.float64), act], axis=-1)

    def check_period(self, period: float) -> None:
        self.plant.check_period(period)

    def check_start(self, start: Mapping[str, Any], fail: FileFail, *, reference: bool) -> dict[str, Any]:
        """The inner plant's start must be a pose (:attr:`Plant.pose_start`): the lag adds its state after it."""
        if not self.plant.pose_start:
            fail("plant.kind", self.kind, "a block around a plant whose initial state is a pose (not a joint state)")
        return super().check_start(start, fail, reference=reference)

    def with_input(self, kind: str) -> ActuatorLag:
        return self if kind == self.input_kind else replace(self, plant=self.plant.with_input(kind))

    def kernel_vector(self) -> NDArray[np.float64]:
        """The inner plant's kernel parameters, then ``tau``."""
        return np.concatenate([BK.inner_vector(self.plant), [self.tau]])

    @_PerInstance
    def kernels(self) -> dict[str, Callable[..., Any]] | None:
        """``output`` and ``step`` around the inner plant's compiled ones (None if it has none)."""
        key = BK.table_key(self.plant)
        if key is None:
            return None
        nx, nu, npar = int(self.plant.n_state), int(self.n_input), BK.inner_vector(self.plant).size
        return BK.kernel_table(
            ("lag", key, nx, nu, npar),
            lambda: BK.lag_kernels(
                BK.compiled_kernel(self.plant, "plant", "output"),
                BK.compiled_kernel(self.plant, "plant", "step"),
                nx,
                nu,
                npar,
            ),
        )

    @_PerInstance
    def hosted(self) -> Callable[[], dict[str, Callable[..., None]]] | None:
        """For a hosted inner plant (an engine's): ``hosted()`` giving the per-element ``output`` and ``step``
        around the inner plant's; None otherwise (the ``hosted`` backend then does not apply)."""
        inner = getattr(self.plant, "hosted", None)
        if not callable(inner):
            return None
        nx, tau = int(self.plant.n_state), float(self.tau)

        def functions() -> dict[str, Callable[..., None]]:
            fns = inner()
            out_1, step_1 = fns["output"], fns["step"]

            def output(x: NDArray[np.float64], r: NDArray[np.float64], e: NDArray[np.float64]) -> None:
                out_1(x[:nx], r, e)

            def step(x: NDArray[np.float64], u: NDArray[np.float64], T: float, x_out: NDArray[np.float64]) -> None:
                act = x[nx:]
                held = u + (act - u) * (-math.expm1(-T / tau) * tau / T)
                x_out[nx:] = u + (act - u) * math.exp(-T / tau)
                step_1(x[:nx], held, T, x_out[:nx])

            return {"output": output, "step": step}

        return functions


# ---------------------------------------------------------------------------------------------- controllers
def _sampled_only(block: Any) -> None:
    raise ValueError(
        f"{type(block).__name__} counts samples: it runs only in a sampled loop (simulate(..., period=T)), "
        "not in the continuous-time one"
    )


@CONTROLLERS.register
@dataclass(frozen=True)
class InputDelay(Controller):
    r"""Any controller's output delayed by ``n`` samples: ``u_k = u^inner_{k-n}``.

    The memory is the inner controller's followed by a buffer of its last ``n + 1``
    outputs ``[u_{k-n}, ..., u_k]`` (``(n + 1) n_output`` components; the first is
    applied). Before the first ``n`` samples the output is ``initial`` (zeros by
    default). The inner law runs undelayed on each sample's measurement; only its
    output waits. The memory's first components are the inner one's, so a saved run's
    ``memory[..., 0]`` is still the inner law's logic variable.

    Caveats: the sampled loop counts a *switch* wherever any memory component changes,
    so under a delay the buffer's changes count too; no Lyapunov monitor is declared
    (the inner law's certificate is not one for the delayed loop); a delay runs only
    in a sampled loop.

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis
    >>> d = InputDelay(HybridHysteresis(k1=1.0, k2=1.0, delta=0.4), n=2)
    >>> d.n_memory, d.output_kind
    (19, 'body_twist')
    """

    controller: Controller = param(kind="component", choices=CONTROLLERS, doc="the controller whose output waits")
    n: int = param(kind="int", ge=1, le=MAX_DELAY, noun="an integer", doc="delay in samples")
    initial: tuple[float, ...] | None = param(
        None, kind="list", doc="the output before the first n samples (n_output numbers); none: zeros"
    )

    kind: ClassVar[str] = "input_delay"
    output_kind = Delegated[str]("controller")
    n_output = Delegated[int]("controller")

    def check(self) -> None:
        if self.initial is not None and len(self.initial) != self.n_output:
            raise ValueError(
                f"Expected initial to have {self.n_output} numbers (the output of the "
                f"{type(self.controller).__name__}), got {len(self.initial)}"
            )

    @_PerInstance
    def n_memory(self) -> int:
        """The inner memory and ``n + 1`` outputs."""
        return int(self.controller.n_memory) + (self.n + 1) * int(self.n_output)

    def _u0(self) -> NDArray[np.float64]:
        return np.zeros(self.n_output) if self.initial is None else np.array(self.initial, dtype=np.float64)

    def _split(self, m: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        m = np.asarray(m, dtype=np.float64)
        if m.ndim == 0 or m.shape[-1] != self.n_memory:
            raise ValueError(f"Expected the memory m to have shape (..., {self.n_memory}), got {m.shape}")
        nm = int(self.controller.n_memory)
        return m[..., :nm], m[..., nm:].reshape(m.shape[:-1] + (self.n + 1, int(self.n_output)))

    def initial_memory(self, t: float, y: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        inner = np.asarray(self.controller.initial_memory(t, y, ref), dtype=np.float64)
        buf = np.broadcast_to(np.tile(self._u0(), self.n + 1), inner.shape[:-1] + ((self.n + 1) * self.n_output,))
        return np.concatenate([inner, buf], axis=-1)

    def update(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        inner, buf = self._split(m)
        new = np.asarray(self.controller.update(t, y, inner, ref), dtype=np.float64)
        u = np.asarray(self.controller.output(t, y, new, ref), dtype=np.float64)
        shape = np.broadcast_shapes(new.shape[:-1], buf.shape[:-2], u.shape[:-1])
        buf = np.broadcast_to(buf, shape + buf.shape[-2:])
        moved = np.concatenate([buf[..., 1:, :], np.broadcast_to(u, shape + u.shape[-1:])[..., None, :]], axis=-2)
        return np.concatenate([np.broadcast_to(new, shape + new.shape[-1:]), moved.reshape(shape + (-1,))], axis=-1)

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return np.array(self._split(m)[1][..., 0, :])

    def flow_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        _sampled_only(self)
        raise AssertionError  # pragma: no cover - _sampled_only raises

    def kernel_vector(self) -> NDArray[np.float64]:
        """The inner controller's kernel parameters, then ``initial`` (``n_output`` numbers)."""
        return np.concatenate([BK.inner_vector(self.controller), self._u0()])

    @_PerInstance
    def kernels(self) -> dict[str, Callable[..., Any]] | None:
        """``init``, ``update`` and ``output`` around the inner controller's (None if it has none)."""
        key = BK.table_key(self.controller)
        if key is None:
            return None
        c = self.controller
        n, nm, nu, npar = self.n, int(c.n_memory), int(self.n_output), BK.inner_vector(c).size
        return BK.kernel_table(
            ("delay", key, n, nm, nu, npar),
            lambda: BK.delay_kernels(
                BK.compiled_kernel(c, "controller", "init"),
                BK.compiled_kernel(c, "controller", "update"),
                BK.compiled_kernel(c, "controller", "output"),
                n,
                nm,
                nu,
                npar,
            ),
        )


@CONTROLLERS.register
@dataclass(frozen=True)
class Saturation(Controller):
    r"""Any controller's output saturated at ``limit``.

    ``mode = "norm"``: the whole output is scaled down to the Euclidean norm ``limit``
    where it is longer (its direction kept); ``mode = "element"``: each component is
    clipped to ``[-limit, limit]``. An output within the limit is unchanged, bit for bit.
    The memory, the jump logic, the margins of the continuous-time loop and the Lyapunov
    monitor are the inner controller's (the monitor then watches the saturated loop).

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis
    >>> s = Saturation(HybridHysteresis(k1=10.0, k2=10.0, delta=0.4), limit=0.5)
    >>> y = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0])
    >>> round(float(np.linalg.norm(s.output(0.0, y, [1.0]))), 12)
    0.5
    """

    controller: Controller = param(kind="component", choices=CONTROLLERS, doc="the controller whose output saturates")
    limit: float = param(gt=0, doc="the largest norm (or component) of the output, in its unit")
    mode: str = param("norm", kind="choice", choices=("norm", "element"), doc="saturate the norm or each component")

    kind: ClassVar[str] = "saturation"
    output_kind = Delegated[str]("controller")
    n_output = Delegated[int]("controller")
    n_memory = Delegated[int]("controller")

    def saturate(self, u: RealArrayLike) -> NDArray[np.float64]:
        """``u (..., n_output)`` saturated (a new array)."""
        u = np.array(u, dtype=np.float64)
        if self.mode == "element":
            return np.minimum(np.maximum(u, -self.limit), self.limit)
        s = np.sqrt(np.sum(u * u, axis=-1, keepdims=True))
        return np.where(s > self.limit, u * (self.limit / np.where(s > self.limit, s, 1.0)), u)

    def initial_memory(self, t: float, y: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return np.asarray(self.controller.initial_memory(t, y, ref), dtype=np.float64)

    def update(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return np.asarray(self.controller.update(t, y, m, ref), dtype=np.float64)

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return self.saturate(self.controller.output(t, y, m, ref))

    def flow_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return np.asarray(self.controller.flow_margin(t, y, m, ref), dtype=np.float64)

    def jump_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return np.asarray(self.controller.jump_margin(t, y, m, ref), dtype=np.float64)

    def jump(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return np.asarray(self.controller.jump(t, y, m, ref), dtype=np.float64)

    @_PerInstance
    def lyapunov(self) -> Callable[..., NDArray[np.float64]] | None:
        """The inner controller's Lyapunov monitor ``lyapunov(e, m)``, or None."""
        return getattr(self.controller, "lyapunov", None)

    def kernel_vector(self) -> NDArray[np.float64]:
        """The inner controller's kernel parameters, then ``limit``."""
        return np.concatenate([BK.inner_vector(self.controller), [self.limit]])

    @_PerInstance
    def kernels(self) -> dict[str, Callable[..., Any]] | None:
        """The inner controller's kernels with the output saturated (None if it has none)."""
        key = BK.table_key(self.controller)
        if key is None:
            return None
        c = self.controller
        norm, nu, npar = self.mode == "norm", int(self.n_output), BK.inner_vector(c).size
        return BK.kernel_table(
            ("saturation", key, norm, nu, npar),
            lambda: BK.saturation_kernels(
                BK.compiled_kernel(c, "controller", "init"),
                BK.compiled_kernel(c, "controller", "update"),
                BK.compiled_kernel(c, "controller", "output"),
                BK.compiled_kernel(c, "controller", "lyapunov"),
                norm,
                nu,
                npar,
            ),
        )


# ---------------------------------------------------------------------------------------------- measurement
@MEASUREMENTS.register
@dataclass(frozen=True)
class MeasurementDelay(MeasurementModel):
    r"""Any measurement model's measurement delayed by ``n`` samples: ``y_k = y^inner_{k-n}``.

    The inner model measures every sample (drawing its normals, keeping its state); the
    first ``width`` components of its measurement wait ``n`` samples (8: the pose error;
    14: the pose and twist errors), any further ones pass undelayed. Before sample ``n``
    the measurement is the first one, ``y_0`` (the sensor's first reading, repeated).
    The state is the inner model's, a flag (0 before the first sample) and ``n``
    slots of ``width`` components. A delay runs only in a sampled loop.

    Examples
    --------
    >>> from dqhybrid.control import NoNoise
    >>> d = MeasurementDelay(NoNoise(), n=1)
    >>> s = d.initial_state()
    >>> y0, s = d.measure(0.0, np.eye(8)[0], state=s)
    >>> y1, s = d.measure(0.01, np.eye(8)[1], state=s)
    >>> y1[:2]  # still the first reading
    array([1., 0.])
    """

    model: MeasurementModel = param(kind="component", choices=MEASUREMENTS, doc="the measurement model that lags")
    n: int = param(kind="int", ge=1, le=MAX_DELAY, noun="an integer", doc="delay in samples")
    width: int = param(8, kind="choice", choices=(8, 14), doc="components delayed: 8 the pose error, 14 and the twist")

    kind: ClassVar[str] = "measurement_delay"
    n_normals = Delegated[int]("model")
    acts_on = Delegated[str]("model")

    @_PerInstance
    def n_state(self) -> int:
        """The inner state, the flag and ``n width`` buffered components."""
        return int(self.model.n_state) + 1 + self.n * self.width

    @property
    def min_output(self) -> int:
        return max(int(self.model.min_output), self.width)

    def initial_state(self, batch_shape: tuple[int, ...] = ()) -> NDArray[np.float64]:
        inner = np.asarray(self.model.initial_state(batch_shape), dtype=np.float64)
        return np.concatenate([inner, np.zeros(tuple(batch_shape) + (1 + self.n * self.width,))], axis=-1)

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        if state is None:
            _sampled_only(self)
        state = np.asarray(state, dtype=np.float64)
        if state.ndim == 0 or state.shape[-1] != self.n_state:
            raise ValueError(f"Expected the state to have shape (..., {self.n_state}), got {state.shape}")
        ns, w = int(self.model.n_state), self.width
        y, inner = self.model.measure(t, x, z, state[..., :ns] if ns else None, dt)
        y = np.array(y, dtype=np.float64)
        if y.shape[-1] < w:
            raise ValueError(f"Expected a measurement of at least width = {w} components, got {y.shape}")
        shape = np.broadcast_shapes(y.shape[:-1], state.shape[:-1])
        y = np.array(np.broadcast_to(y, shape + y.shape[-1:]))
        state = np.broadcast_to(state, shape + state.shape[-1:])
        buf = state[..., ns + 1 :].reshape(shape + (self.n, w))
        fresh = state[..., ns] == 0.0
        buf = np.where(fresh[..., None, None], y[..., None, :w], buf)
        now = y[..., :w].copy()
        y[..., :w] = buf[..., 0, :]
        moved = np.concatenate([buf[..., 1:, :], now[..., None, :]], axis=-2)
        inner_state = (
            np.broadcast_to(np.asarray(inner, dtype=np.float64), shape + (ns,)) if ns else np.zeros(shape + (0,))
        )
        new = np.concatenate([inner_state, np.ones(shape + (1,)), moved.reshape(shape + (-1,))], axis=-1)
        return y, new

    def kernel_vector(self) -> NDArray[np.float64]:
        """The inner model's kernel parameters (the delay's own are sizes, fixed in its kernel)."""
        return BK.inner_vector(self.model)

    @_PerInstance
    def kernels(self) -> dict[str, Callable[..., Any]] | None:
        """``measure`` around the inner model's compiled one (a chain's too); None if it has none."""
        key = BK.table_key(self.model)
        if key is None:
            return None
        ns, npar = int(self.model.n_state), BK.inner_vector(self.model).size
        return BK.kernel_table(
            ("measurement_delay", key, self.n, ns, self.width, npar),
            lambda: BK.measurement_delay_kernels(
                BK.compiled_kernel(self.model, "measurement", "measure"), self.n, ns, self.width, npar
            ),
        )
