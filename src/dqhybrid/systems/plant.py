r"""Plants: what the controller drives, and the kinematic rigid body.

A :class:`Plant` has a state ``x (..., n_state)`` (components last; its
layout named by :attr:`Plant.state_names`), a pose ``pose(x) (..., 8)``, an
input of one kind (:data:`dqhybrid.control.OUTPUT_KINDS`: body twist,
pose rate, wrench, joint velocities, joint torques) and

* ``output(x, ref) (..., n_output)``: what a sensor would give the
  controller before any noise; its first 8 components are the pose error
  ``x_d^* pose(x)`` (:func:`~dqhybrid.systems.reference.pose_error`);
* ``step(x, u, T)``: the state after a period ``T`` with ``u`` held
  (zero-order hold), exact where the plant allows;
* ``flow(t, x, u)``: ``dx/dt`` for the continuous-time solver, and
  ``project(x)``, which puts an integrated state back on its manifold.

:class:`RigidBodyKinematics` is the paper's plant: the state is the pose
``x``, the input a body twist ``w = [w_r, w_d]`` and ``x' = 1/2 x w``
(eq. ``DQ_kinematics``); its step ``x exp(1/2 w T)`` is exact. See
``docs/conventions.md``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra import normalize
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.params import Component, Registry
from dqhybrid.systems import _kernels as _SK
from dqhybrid.systems.reference import ReferenceSample, pose_error

__all__ = ["Plant", "RigidBodyKinematics", "PLANTS", "rigid_body_step", "pure_from_vec6", "DQ_NAMES"]

#: Plants by their ``kind`` (the name in scenario files).
PLANTS = Registry("plant")

#: Names of the eight components of a dual quaternion ``eta + mu + e (eta' + mu')``.
DQ_NAMES = ("eta", "mu_x", "mu_y", "mu_z", "eta'", "mu'_x", "mu'_y", "mu'_z")


def pure_from_vec6(v: RealArrayLike) -> NDArray[np.float64]:
    """The pure dual quaternion ``(..., 8)`` of a vec6 ``[a, b]`` ``(..., 6)`` (zeros as ``+0.0``)."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros(v.shape[:-1] + (8,))
    out[..., 1:4] = v[..., :3]
    out[..., 5:8] = v[..., 3:]
    return out


def rigid_body_step(q: NDArray[np.float64], twist6: NDArray[np.float64], period: float) -> NDArray[np.float64]:
    """Exact rigid-body step ``q exp(1/2 w T)`` for a held body twist ``w`` (vec6 ``(..., 6)``).

    The product is followed by :func:`dqhybrid.algebra._kernels.dq_renormalize`
    (a Newton step of the projection, ``O(e^2)`` for a round-off deviation
    ``e``) so that the unit constraints do not drift over millions of steps.
    """
    h = 0.5 * period
    e = K.dq_exp_pure(*(h * twist6[..., i] for i in range(6)))
    out = K.dq_renormalize(*K.dqmul(*(q[..., i] for i in range(8)), *e))
    return np.stack(np.broadcast_arrays(*out), axis=-1)


class Plant(Component, ABC):
    """A plant (the protocol every plant follows; see the module docstring).

    Subclasses are frozen dataclasses with declared parameters
    (:mod:`dqhybrid.params`), registered in :data:`PLANTS`. A plant that can
    run in the compiled backend names its per-element kernels in
    :attr:`kernels`: ``{"output": fn(x, r, prm, e), "step": fn(x, u, T, prm, x_next)}``
    (see :mod:`dqhybrid.systems.compiled`).
    """

    kind: ClassVar[str]
    #: The input kind the plant takes (a controller's ``output_kind`` must match).
    input_kind: ClassVar[str]
    #: Components of the input.
    n_input: ClassVar[int]
    #: Components of :meth:`output` (the first 8 are the pose error).
    n_output: ClassVar[int] = 8
    #: Per-element kernels for the compiled backend, or None.
    kernels: ClassVar[dict[str, Callable[..., Any]] | None] = None
    #: How a scenario file gives the initial state: ``"pose"`` (``initial_pose``, the state is a pose)
    #: or ``"joints"`` (``initial_joints``, or an ``initial_pose`` reached by inverse kinematics).
    state_kind: ClassVar[str] = "pose"

    @property
    @abstractmethod
    def n_state(self) -> int:
        """Components of the state."""

    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state's components (for tables)."""

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of :meth:`output`'s components (for tables and results files).

        Default: the pose error's :data:`DQ_NAMES`, then for a 14-component output the twist
        error's ``w_x, w_y, w_z, v_x, v_y, v_z``; generic ``e0, e1, ...`` for any other size.
        """
        if self.n_output == 8:
            return DQ_NAMES
        if self.n_output == 14:
            return DQ_NAMES + ("w_x", "w_y", "w_z", "v_x", "v_y", "v_z")
        return tuple(f"e{i}" for i in range(self.n_output))

    @abstractmethod
    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        """``x0 (..., n_state)`` as float64 if it is a valid state, else ``ValueError``."""

    @abstractmethod
    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        """The pose ``(..., 8)`` of state ``x``."""

    def output(self, x: RealArrayLike, ref: ReferenceSample) -> NDArray[np.float64]:
        """``(..., n_output)``: the pose error ``x_d^* pose(x)`` (and, for richer plants, more)."""
        pose = self.pose(x)
        return np.asarray(pose, dtype=np.float64) if ref.is_identity else pose_error(ref.x_d, pose)

    @abstractmethod
    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        """The state after ``period`` with input ``u`` held (zero-order hold)."""

    @abstractmethod
    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        """``dx/dt`` at ``(t, x)`` under input ``u``."""

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``x`` put back on the state manifold (after an integrator step). Default: unchanged."""
        return x

    def check_period(self, period: float) -> None:
        """``ValueError`` if the plant cannot be sampled at ``period`` (e.g. an inner loop too stiff
        for it); :func:`~dqhybrid.systems.simulate` asks before it runs. Default: any period."""

    def with_input(self, kind: str) -> Plant:
        """This plant driven by inputs of ``kind`` (itself if it takes them), else ``ValueError``."""
        if kind == self.input_kind:
            return self
        raise ValueError(f"the {self.kind} plant takes {self.input_kind} inputs, not {kind}")


@PLANTS.register
@dataclass(frozen=True)
class RigidBodyKinematics(Plant):
    r"""The kinematic rigid body of the paper: state = pose ``x``, input = body twist, ``x' = 1/2 x w``.

    With the default reference (the identity) the state *is* the pose error.
    ``step`` is the exact Lie-group step :func:`rigid_body_step`; ``project``
    is :func:`dqhybrid.algebra.normalize`.

    Examples
    --------
    >>> import numpy as np
    >>> body = RigidBodyKinematics()
    >>> x = body.step(np.eye(8)[0], np.array([0.0, 0.0, np.pi, 0.0, 0.0, 0.0]), 1.0)
    >>> x.round(12) + 0.0  # a half turn about z
    array([0., 0., 0., 1., 0., 0., 0., 0.])
    """

    kind: ClassVar[str] = "rigid_body"
    input_kind: ClassVar[str] = "body_twist"
    n_input: ClassVar[int] = 6
    kernels: ClassVar[dict] = {"output": _SK.rigid_body_output_kernel, "step": _SK.rigid_body_step_kernel}

    @property
    def n_state(self) -> int:
        return 8

    @property
    def state_names(self) -> tuple[str, ...]:
        return DQ_NAMES

    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        x0 = as_dq(x0, name)
        check_unit_dq(x0, name)
        return x0

    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        return np.asarray(x, dtype=np.float64)

    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        return rigid_body_step(np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64), period)

    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        # x' = 1/2 x w, with the unvalidated kernel: this runs at every stage of every ODE step
        u = np.asarray(u, dtype=np.float64)
        if x.ndim == 1:  # one state (the continuous-time solver): scalars, no broadcasting
            out = np.array(
                K.dqmul(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], 0.0, u[0], u[1], u[2], 0.0, u[3], u[4], u[5])
            )
        else:
            w = pure_from_vec6(u)
            out = np.stack(
                np.broadcast_arrays(*K.dqmul(*(x[..., i] for i in range(8)), *(w[..., i] for i in range(8)))), axis=-1
            )
        out *= 0.5
        return out

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return normalize(x)
