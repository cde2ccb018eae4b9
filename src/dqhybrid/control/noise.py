r"""Measurement models: what the controller sees instead of the true error.

Every model maps the plant's true output ``x (..., n)`` at sample time ``t``
to a measurement ``y (..., n)``. The output starts with the pose error (8
components); a torque-driven body adds its twist error (6 more,
:class:`dqhybrid.systems.RigidBodyDynamics`). A *pose* model perturbs the first
8 components and passes the rest through; a *twist* model
(:attr:`MeasurementModel.acts_on` ``== "twist"``) perturbs components 8..13;
:class:`Sensors` chains models (e.g. a pose model and a twist model). Stochastic models consume ``n_normals`` standard
normal draws per sample, handed to them by the simulation loop as
``z (..., n_normals)``; the loop draws them from explicit
:class:`numpy.random.Generator` streams (one per trial), so a model never
owns randomness and the compiled kernel can be fed the very same draws.
Models with memory (coloured noise) carry a ``state (..., n_state)``.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from scipy.special import erfc as _erfc

from dqhybrid.algebra import exp as dq_exp
from dqhybrid.algebra import mul, normalize
from dqhybrid.algebra._kernels import qmul as _qmul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.control import _measure as _M
from dqhybrid.params import Component, Registry, param

__all__ = [
    "MeasurementModel",
    "NoNoise",
    "EtaGaussian",
    "ManifoldGaussian",
    "NormalizedRandom",
    "OrnsteinUhlenbeckEta",
    "AdversarialTrap",
    "EtaSinusoid",
    "TwistGaussian",
    "MSTQuaternion",
    "Sensors",
    "MEASUREMENTS",
]


#: Measurement models by their ``kind`` (the name in scenario and sweep files).
MEASUREMENTS = Registry("noise")


class MeasurementModel(Component, ABC):
    """Abstract measurement model (see the module docstring).

    Subclasses are frozen dataclasses and final; their parameters are declared
    with :func:`dqhybrid.params.param` and checked on construction.
    """

    kind: ClassVar[str]
    #: Standard normal draws consumed per sample and trajectory.
    n_normals: ClassVar[int] = 0
    #: Size of the model's own state per trajectory.
    n_state: ClassVar[int] = 0
    #: Per-element kernel for the compiled backend (``{"measure": fn}``), or None: numpy only.
    kernels: ClassVar[dict[str, Callable[..., Any]] | None] = None
    #: What the model perturbs: ``"pose"`` (components 0..7) or ``"twist"`` (8..13, a torque-driven plant).
    acts_on: ClassVar[str] = "pose"

    @property
    def min_output(self) -> int:
        """Components the plant's output must have for this model (8, or 14 for a twist model)."""
        return 14 if self.acts_on == "twist" else 8

    @property
    def stochastic(self) -> bool:
        return self.n_normals > 0

    def initial_state(self, batch_shape: tuple[int, ...] = ()) -> NDArray[np.float64]:
        """The model's state before the first sample, ``batch_shape + (n_state,)``."""
        return np.zeros(tuple(batch_shape) + (self.n_state,))

    @abstractmethod
    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Return ``(y, state)``: the measurement ``(..., 8)`` and the updated state."""

    def _output(self, x: RealArrayLike) -> NDArray[np.float64]:
        """The true output ``(..., n >= min_output)`` as float64, else ``ValueError``."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 0 or x.shape[-1] < self.min_output:
            what = "the pose error (..., 8)" if self.min_output == 8 else "the pose and twist errors (..., 14)"
            raise ValueError(
                f"{type(self).__name__} measures {what}: expected x of shape (..., >= {self.min_output}), got {x.shape}"
            )
        return x

    def _need_z(self, z: RealArrayLike | None, x: NDArray[np.float64]) -> NDArray[np.float64]:
        if z is None:
            raise ValueError(
                f"{type(self).__name__} is stochastic and needs standard normal draws z of shape "
                f"(..., {self.n_normals}); it cannot be used where no noise stream exists "
                "(e.g. the continuous-time solver)"
            )
        z = np.asarray(z, dtype=np.float64)
        if z.shape[-1:] != (self.n_normals,):
            raise ValueError(f"Expected z to have shape (..., {self.n_normals}), got {z.shape}")
        return z


@MEASUREMENTS.register
@dataclass(frozen=True)
class NoNoise(MeasurementModel):
    """The true error is measured: ``y = x``."""

    kind: ClassVar[str] = "none"
    kernels: ClassVar[dict] = {"measure": _M.none_kernel}

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        return self._output(x).copy(), state


def _with_pose(x: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[pose, x[..., 8:]]``: a new pose part with the rest of the output passed through (broadcast)."""
    if x.shape[-1] == 8:
        return pose
    shape = np.broadcast_shapes(pose.shape[:-1], x.shape[:-1])
    rest = np.broadcast_to(x[..., 8:], shape + (x.shape[-1] - 8,))
    return np.concatenate([np.broadcast_to(pose, shape + (8,)), rest], axis=-1)


@MEASUREMENTS.register
@dataclass(frozen=True)
class EtaGaussian(MeasurementModel):
    r"""Gaussian noise on the scalar part ``eta`` only: ``y0 = eta + std z``.

    This is the paper's noise ("measurement noise over eta"). With
    ``renormalize=False`` (the default, what the text implies: only ``eta`` is
    perturbed) the other seven components are left as they are, so ``y`` is
    not unit; with ``renormalize=True`` the perturbed ``y`` is projected back
    with :func:`dqhybrid.algebra.normalize`.

    Parameters
    ----------
    std : float
        Standard deviation (``>= 0``). The paper's "N(0, 0.16)" read as a
        variance is ``std = 0.4``; read as a standard deviation, ``0.16``.

    Examples
    --------
    >>> import numpy as np
    >>> y, _ = EtaGaussian(0.1).measure(0.0, np.eye(8)[0], z=np.array([2.0]))
    >>> y  # only eta is perturbed: 1 + 0.1 * 2
    array([1.2, 0. , 0. , 0. , 0. , 0. , 0. , 0. ])
    """

    std: float = param(ge=0, doc="standard deviation of the noise on eta")
    renormalize: bool = param(False, kind="bool", doc="project the perturbed measurement back with normalize")

    kind: ClassVar[str] = "eta_gaussian"
    kernels: ClassVar[dict] = {"measure": _M.eta_gaussian_kernel}
    n_normals: ClassVar[int] = 1

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        x = self._output(x)
        z = self._need_z(z, x)
        y = np.array(np.broadcast_to(x, np.broadcast_shapes(x.shape, z.shape[:-1] + x.shape[-1:])))
        y[..., 0] = y[..., 0] + self.std * z[..., 0]
        if self.renormalize:
            y[..., :8] = normalize(y[..., :8])
        return y, state


@MEASUREMENTS.register
@dataclass(frozen=True)
class ManifoldGaussian(MeasurementModel):
    r"""Noise on the manifold: ``y = x exp(1/2 (dtheta + e dp))``.

    ``dtheta ~ N(0, std_rotation^2 I3)`` (rad, a body-frame rotation vector) and
    ``dp ~ N(0, std_translation^2 I3)``; ``y`` stays a unit dual quaternion.
    """

    std_rotation: float = param(ge=0, unit="rad", doc="standard deviation of each body rotation-vector component")
    std_translation: float = param(0.0, ge=0, unit="m", doc="standard deviation of each body translation component")

    kind: ClassVar[str] = "manifold_gaussian"
    kernels: ClassVar[dict] = {"measure": _M.manifold_gaussian_kernel}
    n_normals: ClassVar[int] = 6

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        x = self._output(x)
        z = self._need_z(z, x)
        scale = 0.5 * np.array([self.std_rotation] * 3 + [self.std_translation] * 3)
        return _with_pose(x, mul(x[..., :8], dq_exp(z * scale))), state


@MEASUREMENTS.register
@dataclass(frozen=True)
class NormalizedRandom(MeasurementModel):
    r"""``y = normalize(x + m e)`` with ``e`` uniform on the unit sphere of R^8.

    The perturbation used by the hybrid dual-quaternion examples of the HyEQ
    lab; ``e = z / |z|`` from eight standard normals.
    """

    magnitude: float = param(ge=0, doc="length m of the perturbation m e before normalising")

    kind: ClassVar[str] = "normalized_random"
    kernels: ClassVar[dict] = {"measure": _M.normalized_random_kernel}
    n_normals: ClassVar[int] = 8

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        x = self._output(x)
        z = self._need_z(z, x)
        e = z / np.linalg.norm(z, axis=-1, keepdims=True)
        return _with_pose(x, normalize(x[..., :8] + self.magnitude * e)), state


@MEASUREMENTS.register
@dataclass(frozen=True)
class OrnsteinUhlenbeckEta(MeasurementModel):
    r"""Coloured (Ornstein-Uhlenbeck) noise on ``eta``: ``y0 = eta + n``.

    Exact discretisation over the sample period ``dt``::

        n+ = a n + std sqrt(1 - a^2) z,    a = exp(-dt / tau)

    so ``n`` has stationary standard deviation ``std`` and correlation time
    ``tau``. It starts at ``n = 0`` (stationary after a few ``tau``).
    """

    std: float = param(ge=0, doc="stationary standard deviation of the noise on eta")
    tau: float = param(gt=0, unit="s", doc="correlation time")

    kind: ClassVar[str] = "ou_eta"
    kernels: ClassVar[dict] = {"measure": _M.ou_eta_kernel}
    n_normals: ClassVar[int] = 1
    n_state: ClassVar[int] = 1

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        x = self._output(x)
        z = self._need_z(z, x)
        if dt is None or not dt > 0:
            raise ValueError(f"OrnsteinUhlenbeckEta needs the sample period dt > 0, got {dt!r}")
        if state is None:
            state = self.initial_state(x.shape[:-1])
        a = math.exp(-dt / self.tau)
        n = a * state[..., 0] + self.std * math.sqrt(1.0 - a * a) * z[..., 0]
        y = np.array(np.broadcast_to(x, np.broadcast_shapes(x.shape, n.shape + x.shape[-1:])))
        y[..., 0] += n
        return y, n[..., None]


@MEASUREMENTS.register
@dataclass(frozen=True)
class AdversarialTrap(MeasurementModel):
    r"""Bounded adversarial noise ``e = -alpha sgn(eta)`` on ``eta`` (Mayhew-Sanfelice-Teel).

    ``y0 = eta - alpha sgn(eta)`` (with ``sgn(0) = 1``): whenever
    ``|eta| < alpha`` the measured sign is the opposite of the true one, which
    holds a sign-based (discontinuous) law near ``eta = 0`` forever, while a
    hysteresis law with ``delta > alpha`` never jumps on it and escapes.
    """

    alpha: float = param(ge=0, doc="size of the bounded noise -alpha sgn(eta)")

    kind: ClassVar[str] = "adversarial_trap"
    kernels: ClassVar[dict] = {"measure": _M.adversarial_trap_kernel}

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        y = self._output(x).copy()
        y[..., 0] -= self.alpha * np.where(y[..., 0] >= 0.0, 1.0, -1.0)
        return y, state


@MEASUREMENTS.register
@dataclass(frozen=True)
class EtaSinusoid(MeasurementModel):
    r"""Deterministic disturbance ``y0 = eta + amplitude sin(2 pi frequency_hz t + phase)``.

    Usable in the continuous-time solver, where no random stream exists.
    """

    amplitude: float = param(ge=0, doc="amplitude of the disturbance on eta")
    frequency_hz: float = param(ge=0, unit="Hz", doc="frequency")
    phase: float = param(0.0, unit="rad", doc="phase at t = 0")

    kind: ClassVar[str] = "eta_sinusoid"
    kernels: ClassVar[dict] = {"measure": _M.eta_sinusoid_kernel}

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        y = self._output(x).copy()
        y[..., 0] += self.amplitude * np.sin(2.0 * np.pi * self.frequency_hz * np.asarray(t) + self.phase)
        return y, state


@MEASUREMENTS.register
@dataclass(frozen=True)
class TwistGaussian(MeasurementModel):
    r"""Gyro and velocity noise on the measured body twist: ``w_m = w + b_w + s_w z``, ``v_m = v + b_v + s_v z``.

    White Gaussian noise, drawn fresh at each sample (six normals), plus an
    optional constant bias. Acts on components 8..13 of the output of a
    torque-driven plant (:class:`dqhybrid.systems.RigidBodyDynamics`); chain it
    with a pose model in :class:`Sensors`.

    Examples
    --------
    >>> y, _ = TwistGaussian(0.1, bias_omega=(0.01, 0.0, 0.0)).measure(0.0, np.r_[1.0, np.zeros(13)],
    ...                                                                  z=np.ones(6))
    >>> y[8:]  # w + b + 0.1 z; v has no noise by default
    array([0.11, 0.1 , 0.1 , 0.  , 0.  , 0.  ])
    """

    std_omega: float = param(ge=0, unit="rad/s", doc="standard deviation of each angular-velocity component")
    std_v: float = param(0.0, ge=0, unit="m/s", doc="standard deviation of each linear-velocity component")
    bias_omega: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), kind="vector", size=3, unit="rad/s", doc="constant gyro bias (body axes)"
    )
    bias_v: tuple[float, ...] = param(
        (0.0, 0.0, 0.0), kind="vector", size=3, unit="m/s", doc="constant velocity bias (body axes)"
    )

    kind: ClassVar[str] = "twist_gaussian"
    kernels: ClassVar[dict] = {"measure": _M.twist_gaussian_kernel}
    n_normals: ClassVar[int] = 6
    acts_on: ClassVar[str] = "twist"

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        x = self._output(x)
        z = self._need_z(z, x)
        y = np.array(np.broadcast_to(x, np.broadcast_shapes(x.shape, z.shape[:-1] + x.shape[-1:])))
        y[..., 8:11] += np.array(self.bias_omega) + self.std_omega * z[..., 0:3]
        y[..., 11:14] += np.array(self.bias_v) + self.std_v * z[..., 3:6]
        return y, state


@MEASUREMENTS.register
@dataclass(frozen=True)
class MSTQuaternion(MeasurementModel):
    r"""Mayhew-Sanfelice-Teel (2011) attitude noise: ``r_m = (r + m e) / |r + m e|``.

    ``e`` uniform on the unit sphere S^3 (four normals, normalised) and
    ``m ~ U[0, m_max]`` (``m = m_max Phi(z_5)``, ``Phi`` the normal CDF of a
    fifth normal), drawn fresh at each sample. The position in the reference
    frame ``p = 2 x' r^*`` is kept (a separate sensor measures it): the
    measured pose is ``r_m + e 1/2 p r_m``.
    """

    m_max: float = param(ge=0, doc="largest size m of the perturbation m e before normalising")

    kind: ClassVar[str] = "mst_quaternion"
    kernels: ClassVar[dict] = {"measure": _M.mst_quaternion_kernel}
    n_normals: ClassVar[int] = 5

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        x = self._output(x)
        z = self._need_z(z, x)
        pose = np.array(np.broadcast_to(x[..., :8], np.broadcast_shapes(x.shape[:-1], z.shape[:-1]) + (8,)))
        r = pose[..., :4]
        e = z[..., :4] / np.linalg.norm(z[..., :4], axis=-1, keepdims=True)
        m = self.m_max * 0.5 * _erfc(-z[..., 4] / math.sqrt(2.0))
        rm = r + m[..., None] * e
        rm = rm / np.linalg.norm(rm, axis=-1, keepdims=True)
        a: list[Any] = [pose[..., 4 + i] for i in range(4)] + [r[..., 0], -r[..., 1], -r[..., 2], -r[..., 3]]
        half_p = np.stack(_qmul(*a), axis=-1)  # 1/2 p = x' r^*
        b: list[Any] = [half_p[..., i] for i in range(4)] + [rm[..., i] for i in range(4)]
        dm = np.stack(_qmul(*b), axis=-1)
        return _with_pose(x, np.concatenate([rm, dm], axis=-1)), state


@dataclass(frozen=True)
class Sensors(MeasurementModel):
    r"""Several measurement models applied in turn: e.g. a pose model, then a twist model.

    ``Sensors(EtaGaussian(0.1), TwistGaussian(0.01))``: each model draws its
    own normals (the sample's normals are split in order) and keeps its own
    state. A scenario file writes one ``[[noise]]`` table per model.

    Examples
    --------
    >>> s = Sensors(EtaGaussian(0.1), TwistGaussian(0.2))
    >>> s.n_normals, s.min_output
    (7, 14)
    >>> y, _ = s.measure(0.0, np.r_[1.0, np.zeros(13)], z=np.ones(7))
    >>> y[[0, 8, 13]]
    array([1.1, 0.2, 0. ])
    """

    models: tuple[MeasurementModel, ...] = ()

    kind: ClassVar[str] = "sensors"

    def __init__(self, *models: MeasurementModel) -> None:
        if len(models) == 1 and isinstance(models[0], (tuple, list)):
            models = tuple(models[0])
        for m in models:
            if not isinstance(m, MeasurementModel) or isinstance(m, Sensors):
                raise TypeError(f"Expected Sensors of measurement models (not nested Sensors), got {m!r}")
        if not models:
            raise ValueError("Expected at least one measurement model in Sensors")
        object.__setattr__(self, "models", tuple(models))

    @property  # per instance: the sum over the models
    def n_normals(self) -> int:  # type: ignore[override]
        return sum(m.n_normals for m in self.models)

    @property
    def n_state(self) -> int:  # type: ignore[override]
        return sum(m.n_state for m in self.models)

    @property
    def min_output(self) -> int:
        return max(m.min_output for m in self.models)

    @property
    def kernels(self) -> dict[str, Any] | None:  # type: ignore[override]
        """``{"stages": (measure kernel of each model, ...)}`` if every model has one (the compiled
        backend chains them), else None."""
        ks = [(m.kernels or {}).get("measure") for m in self.models]
        return None if any(k is None for k in ks) else {"stages": tuple(ks)}

    def kernel_vector(self) -> NDArray[np.float64]:
        """The models' kernel parameters, concatenated in order (:func:`dqhybrid.params.kernel_parameters`)."""
        from dqhybrid.params import kernel_parameters

        return np.concatenate([kernel_parameters(m) for m in self.models] + [np.zeros(0)])

    def stage_sizes(self) -> tuple[tuple[int, int, int], ...]:
        """``(n_normals, n_state, n_parameters)`` of each model, in order."""
        from dqhybrid.params import kernel_parameters

        return tuple((m.n_normals, m.n_state, kernel_parameters(m).size) for m in self.models)

    def parameters(self) -> dict[str, Any]:
        return {"models": [{"kind": m.kind, **m.parameters()} for m in self.models]}

    def initial_state(self, batch_shape: tuple[int, ...] = ()) -> NDArray[np.float64]:
        return np.concatenate([m.initial_state(batch_shape) for m in self.models], axis=-1)

    def measure(
        self,
        t: float,
        x: RealArrayLike,
        z: RealArrayLike | None = None,
        state: NDArray[np.float64] | None = None,
        dt: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        y = self._output(x)
        if self.n_normals:
            z = self._need_z(z, y)
        states = []
        iz = js = 0
        for m in self.models:
            zm = None if not m.n_normals else np.asarray(z)[..., iz : iz + m.n_normals]
            sm = None if state is None else state[..., js : js + m.n_state]
            y, sm = m.measure(t, y, zm, sm, dt)
            iz += m.n_normals
            js += m.n_state
            if sm is not None:
                states.append(sm)
        new_state = np.concatenate(states, axis=-1) if state is not None and states else state
        return y, new_state
