r"""Pose controllers on the unit dual quaternions.

A controller maps a *measured* pose error ``y`` (a unit dual quaternion, or a
perturbed one, ``(..., 8)``) and its memory ``m`` (``(...)`` floats, e.g. the
hysteresis state ``h``) to a body twist ``w`` (a pure dual quaternion
``(..., 8)``) for the error kinematics ``q_e' = 1/2 q_e w`` (the paper's eq.
``DQ_kinematics``). Its flow and jump sets are given as margins (``>= 0``
inside), so the same object drives the continuous-time hybrid solver and the
sampled-data loop (where :meth:`Controller.update` applies the jump map at
each sample).

The per-component formulas live in :mod:`dqhybrid.control._laws` and are
shared with the compiled Monte Carlo kernel. See ``docs/conventions.md``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import normalize
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq
from dqhybrid.control import _laws as L
from dqhybrid.params import Component, Registry, param

__all__ = [
    "Controller",
    "RigidBodyLaw",
    "OUTPUT_KINDS",
    "HybridHysteresis",
    "Discontinuous",
    "ShortestPath",
    "Continuous",
    "ContinuousLog",
    "HybridAttitude",
    "CONTROLLERS",
]


_A = NDArray[np.float64]


def _components(y: NDArray[np.float64]) -> tuple[_A, _A, _A, _A, _A, _A, _A, _A]:
    return y[..., 0], y[..., 1], y[..., 2], y[..., 3], y[..., 4], y[..., 5], y[..., 6], y[..., 7]


def _pure(w6: tuple[RealArrayLike, ...]) -> NDArray[np.float64]:
    w = np.broadcast_arrays(*w6)
    z = np.zeros(w[0].shape)
    return np.stack([z, w[0], w[1], w[2], z, w[3], w[4], w[5]], axis=-1)


#: Controllers by their ``kind`` (the name in scenario and sweep files).
CONTROLLERS = Registry("controller")

#: The gain declarations shared by the laws (``1/s``: the laws are rates).
_GAIN: dict[str, Any] = {"gt": 0, "unit": "1/s", "noun": "a gain"}
_DELTA_DOC = "hysteresis width delta of the jump set h eta <= -delta"
_H0_DOC = "initial memory h; none: sgn(eta) of the first measurement"


#: Output kinds a controller may have (what a plant's input must be): a body twist
#: ``[w_r, w_d]`` (vec6, angular first), a task-space pose rate ``vec8(x')``, a body wrench,
#: joint velocities, joint torques. See ``docs/conventions.md``.
OUTPUT_KINDS = ("body_twist", "pose_rate", "wrench", "joint_velocities", "joint_torques")


def _memory(m: RealArrayLike, n: int = 1) -> NDArray[np.float64]:
    m = np.asarray(m, dtype=np.float64)
    if m.ndim == 0 or m.shape[-1] != n:
        raise ValueError(f"Expected the memory m to have shape (..., {n}), got {m.shape}")
    return m


class Controller(Component, ABC):
    r"""A controller: memory, the jump logic, and an output (the protocol every controller follows).

    Every method takes the time ``t``, the measured output ``y (..., n_y)``
    (its first 8 components are the measured pose error ``x_d^* x``; see
    :mod:`dqhybrid.systems`), the memory ``m (..., n_memory)`` and the
    reference sample ``ref`` (a :class:`dqhybrid.systems.ReferenceSample`
    with ``x_d``, ``xi_d``, ``dxi_d``; ``None`` for a constant identity
    target, which regulation laws ignore anyway):

    * :meth:`initial_memory` ``(t, y, ref) -> (..., n_memory)``: the memory before the first sample;
    * :meth:`update` ``(t, y, m, ref) -> (..., n_memory)``: the memory after a sample of the
      sampled-data loop (the jump map where ``y`` is in the jump set, else ``m``);
    * :meth:`output` ``(t, y, m, ref) -> (..., n_output)``: the command, of kind :attr:`output_kind`;
    * :meth:`flow_margin`, :meth:`jump_margin` ``(t, y, m, ref) -> (...)`` (``>= 0`` inside the
      flow / jump set) and :meth:`jump` ``(t, y, m, ref)``: the same logic for the continuous-time
      hybrid solver.

    Subclasses are frozen dataclasses and final; their parameters are declared
    with :func:`dqhybrid.params.param` and checked on construction. A
    controller that can run in the compiled backend names its per-element
    kernels in :attr:`kernels` (see :mod:`dqhybrid.systems.compiled`).
    """

    #: The name in scenario and sweep files (and in :data:`CONTROLLERS`).
    kind: ClassVar[str]
    #: What :meth:`output` returns (one of :data:`OUTPUT_KINDS`).
    output_kind: ClassVar[str] = "body_twist"
    #: Components of the output (6 for a body twist).
    n_output: ClassVar[int] = 6
    #: Components of the memory.
    n_memory: ClassVar[int] = 1
    #: Per-element kernels for the compiled backend (``{"init": fn, "update": fn, "output": fn,
    #: "lyapunov": fn}``), or None: the numpy backend only.
    kernels: ClassVar[dict[str, Callable[..., Any]] | None] = None
    #: The optional parameters a law needs to *track* a moving reference (its feed-forward of the
    #: reference's twist, e.g. ``("mass", "inertia")``); without them it acts as a set-point law, and
    #: :func:`dqhybrid.systems.simulate` warns (``MissingFeedforwardWarning``) under a moving reference.
    feedforward_parameters: ClassVar[tuple[str, ...]] = ()

    def initial_memory(self, t: float, y: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """Memory ``(..., n_memory)`` before the first sample. Default: ones."""
        y = np.asarray(y, dtype=np.float64)
        return np.ones(y.shape[:-1] + (self.n_memory,))

    def update(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """Memory after a sample of the sampled-data loop: the jump map where in D. Default: unchanged."""
        m = _memory(m, self.n_memory)
        return m + 0.0 * np.asarray(y, dtype=np.float64)[..., :1]

    @abstractmethod
    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """The command ``(..., n_output)`` of kind :attr:`output_kind` for measurement ``y`` and memory ``m``."""

    def flow_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """Flow-set margin ``(...)``, ``>= 0`` where the controller may flow. Default: always."""
        m = _memory(m, self.n_memory)
        return np.ones(np.broadcast_shapes(np.shape(y)[:-1], m.shape[:-1]))

    def jump_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """Jump-set margin ``(...)``, ``>= 0`` where the memory must jump. Default: never."""
        m = _memory(m, self.n_memory)
        return -np.ones(np.broadcast_shapes(np.shape(y)[:-1], m.shape[:-1]))

    def jump(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """Memory after a jump of the continuous-time loop. Default: unchanged."""
        return self.update(t, y, m, ref)


class RigidBodyLaw(Controller):
    r"""A law on the measured pose error ``y[..., :8]`` with one memory component ``h = m[..., 0]``.

    Its equation is :meth:`twist` ``(y, h)``: the body twist as a pure dual
    quaternion ``(..., 8)``; :meth:`output` is its vec6 ``[w_r, w_d]``.
    """

    @abstractmethod
    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        """Body twist ``(..., 8)`` (pure dual quaternion) for the measured error ``y`` and memory ``h (...)``."""

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        """The body twist vec6 ``[w_r, w_d]``; with a moving reference plus its feed-forward
        ``x_e^-1 xi_d x_e``, so that the error moves as the regulation loop does (``docs/conventions.md``)."""
        y = as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")
        u = self.twist(y, _memory(m)[..., 0])[..., [1, 2, 3, 5, 6, 7]]
        xi_d = None if ref is None else np.asarray(ref.xi_d, dtype=np.float64)
        if xi_d is not None and np.any(xi_d):
            f = L.twist_feedforward(*(y[..., i] for i in range(8)), *(xi_d[i] for i in range(6)))
            u = u + np.stack(np.broadcast_arrays(*f), axis=-1)
        return u


class _Hysteresis:
    """The hysteresis logic on ``h eta`` shared by :class:`HybridHysteresis` and :class:`HybridAttitude`."""

    # Declared (as fields) by the dataclasses that mix this in.
    delta: float
    h0: int | None

    def update(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        eta = as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")[..., 0]
        return L.hysteresis_update(eta, _memory(m)[..., 0], self.delta)[..., None]

    def flow_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        eta = as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")[..., 0]
        return L.hysteresis_flow_margin(eta, _memory(m)[..., 0], self.delta)

    def jump_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        eta = as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")[..., 0]
        return L.hysteresis_jump_margin(eta, _memory(m)[..., 0], self.delta)

    def jump(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        eta = as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")[..., 0]
        return (L.sgn_bar(eta) + 0.0 * _memory(m)[..., 0])[..., None]

    def initial_memory(self, t: float, y: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        eta = as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")[..., 0]
        if self.h0 is None:
            return L.sgn_bar(eta)[..., None]
        return np.full(eta.shape + (1,), float(self.h0))


@CONTROLLERS.register
@dataclass(frozen=True)
class HybridHysteresis(_Hysteresis, RigidBodyLaw):
    r"""The paper's hybrid hysteresis pose controller.

    Eq. ``hybrid control law - twist`` and ``hysteresis_parameter_def``::

        w = -k1 h mu - e k2 eta mu'
        h' = 0           while h eta >= -delta   (flow set C)
        h+ in sgn(eta)   when  h eta <= -delta   (jump set D)

    Parameters
    ----------
    k1, k2 : float
        Positive gains on the rotation and translation parts.
    delta : float
        Hysteresis width in ``(0, 1)``.

    Examples
    --------
    >>> c = HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)
    >>> c.update(0.0, [-0.5, 0.866, 0, 0, 0, 0, 0, 0], [1.0])  # h eta = -0.5 <= -0.3: jump
    array([-1.])
    """

    k1: float = param(doc="gain on the rotation part (the paper's k1)", **_GAIN)
    k2: float = param(doc="gain on the translation part (the paper's k2)", **_GAIN)
    delta: float = param(gt=0, lt=1, doc=_DELTA_DOC)
    h0: int | None = param(None, kind="choice", choices=(-1, 1), doc=_H0_DOC)

    kind: ClassVar[str] = "hybrid"
    kernels: ClassVar[dict] = {
        "init": L.hybrid_init_kernel,
        "update": L.hybrid_update_kernel,
        "output": L.hybrid_output_kernel,
        "lyapunov": L.paper_lyapunov_kernel,
    }
    shorthands: ClassVar[dict] = {"k": ("k1", "k2")}

    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        y = as_dq(y, "y")
        return _pure(L.hybrid_twist(*_components(y), np.asarray(h, dtype=np.float64), self.k1, self.k2))


@CONTROLLERS.register
@dataclass(frozen=True)
class HybridAttitude(_Hysteresis, RigidBodyLaw):
    r"""Mayhew, Sanfelice and Teel (2011) hybrid kinematic attitude law.

    ``w = -k h mu`` with the same hysteresis on ``h eta`` as
    :class:`HybridHysteresis`; the translation is not controlled (``w_d = 0``).
    The paper's law generalises this one to the full pose.
    """

    k: float = param(doc="gain on the rotation part", **_GAIN)
    delta: float = param(gt=0, lt=1, doc=_DELTA_DOC)
    h0: int | None = param(None, kind="choice", choices=(-1, 1), doc=_H0_DOC)

    kind: ClassVar[str] = "hybrid_attitude"
    kernels: ClassVar[dict] = {
        "init": L.attitude_init_kernel,
        "update": L.attitude_update_kernel,
        "output": L.attitude_output_kernel,
        "lyapunov": L.paper_lyapunov_kernel,
    }

    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        y = as_dq(y, "y")
        return _pure(L.attitude_twist(*_components(y), np.asarray(h, dtype=np.float64), self.k))


class _Branch:
    """A memoryless law's branch ``b = sgn(eta)`` of the measurement as its memory (every change counts as a
    switch); in continuous time a memory state with flow set ``b eta >= 0`` and jump set ``b eta <= 0``."""

    def _eta(self, y: RealArrayLike) -> NDArray[np.float64]:
        return as_dq(np.asarray(y, dtype=np.float64)[..., :8], "y")[..., 0]

    def flow_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return _memory(m)[..., 0] * self._eta(y)

    def jump_margin(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return -_memory(m)[..., 0] * self._eta(y)

    def jump(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        eta = self._eta(y)
        h = _memory(m)[..., 0]
        return np.where(eta == 0.0, -h, L.sgn_bar(eta))[..., None]

    def update(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return (L.branch_update(self._eta(y)) + 0.0 * _memory(m)[..., 0])[..., None]

    def initial_memory(self, t: float, y: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        return L.branch_update(self._eta(y))[..., None]


@CONTROLLERS.register
@dataclass(frozen=True)
class Discontinuous(_Branch, RigidBodyLaw):
    r"""The discontinuous law of Han, Wang and Li (eq. ``Han_controller``).

    ``w = -2k[(acos(eta) - pi [eta < 0]) mu/|mu| + e v]``,
    ``v = eta mu' - eta' mu - mu x mu'``. The memory is the branch
    ``b = sgn(eta)`` in use; every change of branch counts as a switch.
    See :func:`dqhybrid.control._laws.discontinuous_twist` for how a measured
    ``eta`` outside ``[-1, 1]`` and ``mu -> 0`` are handled.

    In the continuous-time solver the branch is a memory state with flow set
    ``b eta >= 0`` and jump set ``b eta <= 0``; at ``eta = 0`` exactly the law
    is not well posed (a Filippov sliding point) and the solver's Zeno guard
    reports it.
    """

    k: float = param(doc="gain (the law is -2k [angle mu/|mu| + e v])", **_GAIN)

    kind: ClassVar[str] = "discontinuous"
    kernels: ClassVar[dict] = {
        "init": L.branch_init_kernel,
        "update": L.branch_update_kernel,
        "output": L.discontinuous_output_kernel,
        "lyapunov": L.paper_lyapunov_kernel,
    }

    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        y = as_dq(y, "y")
        return _pure(L.discontinuous_twist(*_components(y), np.asarray(h, dtype=np.float64), self.k))


@CONTROLLERS.register
@dataclass(frozen=True)
class ShortestPath(_Branch, RigidBodyLaw):
    r"""The memoryless shortest-path law: the hybrid law's feedback on the error taken to ``eta >= 0``.

    ``w = -k1 b mu - e k2 eta mu'`` with ``b = sgn(eta)`` of each measurement: what a user gets by
    flipping a quaternion difference to its shortest representative (``scipy``'s rotation
    difference, MuJoCo's ``mju_subQuat``) before a continuous feedback. It never unwinds, but it
    has no memory: near ``eta = 0`` noise flips ``b`` at every sample (chattering). ``b`` is its
    memory only so that its switches are counted.
    """

    k1: float = param(doc="gain on the rotation part", **_GAIN)
    k2: float = param(doc="gain on the translation part", **_GAIN)

    kind: ClassVar[str] = "shortest_path"
    kernels: ClassVar[dict] = {
        "init": L.branch_init_kernel,
        "update": L.branch_update_kernel,
        "output": L.hybrid_output_kernel,
    }
    shorthands: ClassVar[dict] = {"k": ("k1", "k2")}

    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        y = as_dq(y, "y")
        return _pure(L.hybrid_twist(*_components(y), np.asarray(h, dtype=np.float64), self.k1, self.k2))


@CONTROLLERS.register
@dataclass(frozen=True)
class Continuous(RigidBodyLaw):
    r"""The hybrid law with ``h`` frozen at ``+1`` and no jumps: ``w = -k1 mu - e k2 eta mu'``.

    A continuous feedback that ignores the double cover: from ``eta < 0`` it
    drives the error to ``+1`` the long way round (unwinding).
    """

    k1: float = param(doc="gain on the rotation part", **_GAIN)
    k2: float = param(doc="gain on the translation part", **_GAIN)

    kind: ClassVar[str] = "continuous"
    kernels: ClassVar[dict] = {
        "init": L.constant_init_kernel,
        "update": L.constant_update_kernel,
        "output": L.continuous_output_kernel,
        "lyapunov": L.paper_lyapunov_kernel,
    }
    shorthands: ClassVar[dict] = {"k": ("k1", "k2")}

    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        y = as_dq(y, "y")
        return _pure(L.hybrid_twist(*_components(y), 1.0, self.k1, self.k2))


@CONTROLLERS.register
@dataclass(frozen=True)
class ContinuousLog(RigidBodyLaw):
    r"""``w = -2k log(y)`` with the sign-preserving group logarithm.

    The measurement is renormalised (:func:`dqhybrid.algebra.normalize`) before
    the log. Closed loop: ``q(t) = exp(e^{-kt} log q0)``, the geodesic to
    ``+1``; from ``eta < 0`` it unwinds. Undefined at ``eta = -1`` exactly.
    """

    k: float = param(doc="gain (w = -2k log y)", **_GAIN)

    kind: ClassVar[str] = "continuous_log"
    kernels: ClassVar[dict] = {
        "init": L.constant_init_kernel,
        "update": L.constant_update_kernel,
        "output": L.log_output_kernel,
        "lyapunov": L.paper_lyapunov_kernel,
    }

    def twist(self, y: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
        y = normalize(as_dq(y, "y"))
        if np.any(y[..., 0] == -1.0):
            raise ValueError("ContinuousLog is undefined at eta = -1 exactly (log of -1)")
        w = _pure(L.log_twist(*_components(y), self.k))
        return w + 0.0 * np.asarray(h, dtype=np.float64)[..., None]
