r"""Pose and attitude controllers at the wrench level (the dynamic level the paper names as future work).

They drive a torque-driven rigid body (:class:`dqhybrid.systems.RigidBodyDynamics`):
the measured output ``y (..., 14)`` is the pose error ``x_e = x_d^* x`` (8)
and the body twist error ``[w, v]`` (6); the output is the body wrench
``[f, tau]`` (force first, body axes, about the centre of mass).

* :class:`MayhewSanfeliceTeel`: the hybrid attitude law of Mayhew, Sanfelice and
  Teel (2011), ``tau = -c h eps - K_w w``, with the paper's hysteresis on
  ``h eta``; ``delta = 0`` is the discontinuous law ``h = sgn(eta)``, and
  ``delta > 1`` never jumps (with ``h0 = 1``: the continuous law that unwinds).
* :class:`HybridPoseWrench`: a dual-quaternion hybrid pose law,
  ``tau = -c h mu - K_w w``, ``f = -1/2 k_p p_b - K_v v``, same hysteresis.
  **A synthesis** of MST (2011), Filipe-Tsiotras (2015) and the HybridSystemsLab
  set-point controller, **not a published theorem**: its Lyapunov function
  ``V = 2c(1 - h eta) + k_p/4 |p_b|^2 + 1/2 w^T J w + 1/2 m |v|^2`` (with
  ``V' = -w^T K_w w - v^T K_v v`` on flows, ``V+ - V = 4 c h eta`` at jumps)
  is checked numerically by the tests, not proved here (``docs/dynamics.md``).
* :class:`FilipeTsiotras`: the continuous, model-based pose law of Filipe
  and Tsiotras (2015, eq. 35 without the orbital terms): the continuous anchor;
  from ``eta < 0`` it unwinds.
* :class:`ConstantWrench`: an open-loop constant wrench.

Every law takes optional per-axis limits ``force_limit`` and ``torque_limit``
(actuator saturation, applied last); the hysteresis logic does not change
under saturation. The formulas live in :mod:`dqhybrid.control._wrench`. See
``docs/conventions.md`` and ``docs/dynamics.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.control import _wrench as W
from dqhybrid.control.controllers import CONTROLLERS, Controller, _Hysteresis
from dqhybrid.mechanics import check_inertia
from dqhybrid.params import param

__all__ = ["WrenchLaw", "ConstantWrench", "MayhewSanfeliceTeel", "HybridPoseWrench", "FilipeTsiotras"]

_GAIN: dict[str, Any] = {"gt": 0, "noun": "a gain"}
_H0_DOC = "initial memory h; none: sgn(eta) of the first measurement"


def _limit(unit: str, what: str) -> Any:
    return param(None, gt=0, unit=unit, doc=f"per-axis {what} limit (saturation); none: unlimited")


class WrenchLaw(Controller):
    """A law whose output is a body wrench ``[f, tau]`` from the measured pose and twist ``y (..., 14)``."""

    output_kind: ClassVar[str] = "wrench"
    n_output: ClassVar[int] = 6

    # Declared by every subclass (a dataclass field).
    force_limit: float | None
    torque_limit: float | None

    def _measured(self, y: RealArrayLike) -> tuple[NDArray[np.float64], ...]:
        y = np.asarray(y, dtype=np.float64)
        if y.ndim == 0 or y.shape[-1] < 14:
            raise ValueError(
                f"{type(self).__name__} needs the measured pose error and body twist y (..., 14) "
                f"of a torque-driven plant (RigidBodyDynamics), got shape {y.shape}"
            )
        return tuple(y[..., i] for i in range(14))

    @staticmethod
    def _tracked(
        y: RealArrayLike, ref: Any, u: tuple[Any, ...], mass: float, inertia: tuple[tuple[float, ...], ...]
    ) -> tuple[Any, ...]:
        """``u`` plus the tracking feed-forward of a moving reference
        (:func:`dqhybrid.control._wrench.tracking_feedforward`); ``u`` itself at a set point."""
        if ref is None:
            return u
        r = np.asarray(ref.as_vector(), dtype=np.float64)
        if not np.any(r[8:]):
            return u
        y = np.asarray(y, dtype=np.float64)
        J = tuple(float(v) for row in inertia for v in row)
        yy = np.moveaxis(y, -1, 0)
        f = W.tracking_feedforward(yy, r, mass, J)
        return tuple(a + b for a, b in zip(u, f))

    def _saturated(self, f: tuple[Any, ...], tau: tuple[Any, ...]) -> NDArray[np.float64]:
        fl = np.nan if self.force_limit is None else self.force_limit
        tl = np.nan if self.torque_limit is None else self.torque_limit
        out = [W.clip_axis(np.asarray(c, dtype=np.float64), fl) for c in f]
        out += [W.clip_axis(np.asarray(c, dtype=np.float64), tl) for c in tau]
        return np.stack(np.broadcast_arrays(*out), axis=-1)


@CONTROLLERS.register
@dataclass(frozen=True)
class ConstantWrench(WrenchLaw):
    """An open-loop constant body wrench ``[f, tau]`` (torque-free motion with the default zero)."""

    wrench: tuple[float, ...] = param(
        (0.0,) * 6, kind="vector", size=6, unit="N, N m", doc="body wrench [f_x, f_y, f_z, tau_x, tau_y, tau_z]"
    )
    force_limit: float | None = _limit("N", "force")
    torque_limit: float | None = _limit("N m", "torque")

    kind: ClassVar[str] = "constant_wrench"
    kernels: ClassVar[dict] = {
        "init": W.no_memory_init_kernel,
        "update": W.no_memory_update_kernel,
        "output": W.constant_wrench_output_kernel,
    }

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        shape = np.shape(y)[:-1]
        u = np.broadcast_to(np.array(self.wrench), shape + (6,))
        return self._saturated(tuple(u[..., i] for i in range(3)), tuple(u[..., 3 + i] for i in range(3)))


@CONTROLLERS.register
@dataclass(frozen=True)
class MayhewSanfeliceTeel(_Hysteresis, WrenchLaw):
    r"""Mayhew, Sanfelice and Teel (2011) hybrid attitude law: ``tau = Xi - c h eps - K_w w``, ``f = 0``.

    Hysteresis as in the paper: ``C = {h eta >= -delta}``, ``D = {h eta <= -delta}``,
    ``h+ = sgn(eta)``. ``delta = 0``: the discontinuous law; ``delta > 1``: no jump ever
    (with ``h0 = 1``, the continuous law, which unwinds). The translation is not controlled.

    ``eps`` and ``w`` are the attitude and angular-velocity errors of the plant's output
    (``q~ = q_d* q``, ``w~ = w - R~^T w_d``). At a set point ``Xi = 0``. To track a moving
    attitude reference give the model's ``inertia``: then
    ``Xi = J R~^T w_d' + (R~^T w_d) x J R~^T w_d`` (MST's feed-forward, from the reference's
    ``xi_d`` and ``xi_d'``), and ``V = 2c(1 - h eta~) + 1/2 w~^T J w~`` decreases along flows
    as at a set point (``V' = -K_w |w~|^2``).

    Examples
    --------
    >>> law = MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4)
    >>> y = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0])
    >>> law.output(0.0, y, [1.0]) + 0.0  # tau = -c h eps - K_w w
    array([ 0. ,  0. ,  0. , -1.3,  0. ,  0. ])
    """

    c: float = param(doc="gain c on the attitude error", unit="N m", **_GAIN)
    k_omega: float = param(doc="angular damping K_w (times the identity)", unit="N m s", **_GAIN)
    delta: float = param(ge=0, doc="hysteresis width (0: discontinuous; > 1: never jumps)")
    h0: int | None = param(None, kind="choice", choices=(-1, 1), doc=_H0_DOC)
    force_limit: float | None = _limit("N", "force")
    torque_limit: float | None = _limit("N m", "torque")
    inertia: tuple[tuple[float, ...], ...] | None = param(
        None,
        kind="matrix",
        size=3,
        unit="kg m^2",
        doc="the model's inertia, for the feed-forward of a moving attitude reference; none: set-point law",
    )

    kind: ClassVar[str] = "mst_attitude"
    feedforward_parameters: ClassVar[tuple[str, ...]] = ("inertia",)
    kernels: ClassVar[dict] = {"init": W.mst_init_kernel, "update": W.mst_update_kernel, "output": W.mst_output_kernel}

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        c = self._measured(y)
        h = np.asarray(m, dtype=np.float64)[..., 0]
        tau = W.mst_torque(c[0], c[1], c[2], c[3], c[8], c[9], c[10], h, self.c, self.k_omega)
        if self.inertia is not None and ref is not None:
            xi_d, dxi_d = np.asarray(ref.xi_d, dtype=np.float64), np.asarray(ref.dxi_d, dtype=np.float64)
            if np.any(xi_d[:3]) or np.any(dxi_d[:3]):
                J = tuple(float(v) for row in self.inertia for v in row)
                xi = W.mst_feedforward(
                    c[0], c[1], c[2], c[3], xi_d[0], xi_d[1], xi_d[2], dxi_d[0], dxi_d[1], dxi_d[2], J
                )
                tau = tuple(a + b for a, b in zip(tau, xi))
        z = 0.0 * (c[0] + h)
        return self._saturated((z, z, z), tau)

    def check(self) -> None:
        super().check()
        if self.inertia is not None:
            check_inertia(self.inertia)


@CONTROLLERS.register
@dataclass(frozen=True)
class HybridPoseWrench(_Hysteresis, WrenchLaw):
    r"""A dual-quaternion hybrid pose law at the wrench level (a synthesis, not a published theorem).

    ``tau = -c h mu - K_w w``, ``f = -1/2 k_p p_b - K_v v`` with ``p_b = 2 r^* x'``
    the position in body axes, and the paper's hysteresis on ``h eta`` (``delta = 0``: the
    discontinuous law ``h = sgn(eta)``, memoryless like a shortest-path error). Its
    Lyapunov function is :func:`dqhybrid.control.lyapunov.wrench_lyapunov`.

    Examples
    --------
    >>> law = HybridPoseWrench(c=1.0, k_p=2.0, k_omega=1.0, k_v=1.0, delta=0.4)
    >>> y = np.array([1.0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0, 0])  # p_b = (1, 0, 0), at rest
    >>> law.output(0.0, y, [1.0]) + 0.0  # f = -1/2 k_p p_b
    array([-1.,  0.,  0.,  0.,  0.,  0.])
    """

    c: float = param(doc="gain c on the attitude error", unit="N m", **_GAIN)
    k_p: float = param(doc="gain k_p on the position error", unit="N/m", **_GAIN)
    k_omega: float = param(doc="angular damping K_w (times the identity)", unit="N m s", **_GAIN)
    k_v: float = param(doc="linear damping K_v (times the identity)", unit="N s/m", **_GAIN)
    delta: float = param(
        ge=0, lt=1, doc="hysteresis width delta of the jump set h eta <= -delta (0: the discontinuous h = sgn(eta))"
    )
    h0: int | None = param(None, kind="choice", choices=(-1, 1), doc=_H0_DOC)
    force_limit: float | None = _limit("N", "force")
    torque_limit: float | None = _limit("N m", "torque")
    mass: float | None = param(
        None, gt=0, unit="kg", doc="the model's mass, for tracking a moving reference; none: set-point law"
    )
    inertia: tuple[tuple[float, ...], ...] | None = param(
        None,
        kind="matrix",
        size=3,
        unit="kg m^2",
        doc="the model's inertia, for tracking a moving reference; none: set-point law",
    )

    kind: ClassVar[str] = "hybrid_wrench"
    feedforward_parameters: ClassVar[tuple[str, ...]] = ("mass", "inertia")
    kernels: ClassVar[dict] = {
        "init": W.wrench_hysteresis_init_kernel,
        "update": W.wrench_hysteresis_update_kernel,
        "output": W.hybrid_wrench_output_kernel,
    }

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        c = self._measured(y)
        h = np.asarray(m, dtype=np.float64)[..., 0]
        args: list[Any] = [*c, h, self.c, self.k_p, self.k_omega, self.k_v]
        u = W.hybrid_wrench(*args)
        if self.mass is not None and self.inertia is not None:
            u = self._tracked(y, ref, u, self.mass, self.inertia)
        return self._saturated(u[:3], u[3:])

    def check(self) -> None:
        super().check()
        if (self.mass is None) != (self.inertia is None):
            raise ValueError(
                "Expected mass and inertia both given (the model, for tracking) or neither, got "
                f"mass={self.mass!r}, inertia={self.inertia!r}"
            )
        if self.inertia is not None:
            check_inertia(self.inertia)


@CONTROLLERS.register
@dataclass(frozen=True)
class FilipeTsiotras(WrenchLaw):
    r"""Filipe and Tsiotras (2015) continuous pose law (model-based, non-adaptive, eq. 35 without orbit).

    With ``s_w = w + K_q mu`` and ``s_v = v + 1/2 K_r p_b``::

        f   = -1/2 p_b - K_v s_v + m w x v - 1/2 m K_r (v - w x p_b)
        tau = -mu - K_w s_w + w x J w - 1/2 K_q J (eta w + mu x w)

    Lyapunov: ``V = (x_e - 1)o(x_e - 1) + 1/2 (s^s)o(M * s^s)`` (their eq. 29),
    ``V' = -K_q |mu|^2 - K_r/4 |p_b|^2 - K_v |s_v|^2 - K_w |s_w|^2``. Continuous:
    it drives ``x_e`` to ``+1``, the long way round from ``eta < 0`` (unwinding).
    ``mass`` and ``inertia`` are the controller's model of the plant.
    """

    k_r: float = param(doc="position gain K_r (times the identity)", unit="1/s", **_GAIN)
    k_q: float = param(doc="attitude gain K_q (times the identity)", unit="1/s", **_GAIN)
    k_v: float = param(doc="linear gain K_v on s_v (times the identity)", unit="N s/m", **_GAIN)
    k_omega: float = param(doc="angular gain K_w on s_w (times the identity)", unit="N m s", **_GAIN)
    mass: float = param(gt=0, unit="kg", doc="the model's mass")
    inertia: tuple[tuple[float, ...], ...] = param(
        kind="matrix", size=3, unit="kg m^2", doc="the model's inertia about the centre of mass, body axes"
    )
    force_limit: float | None = _limit("N", "force")
    torque_limit: float | None = _limit("N m", "torque")

    kind: ClassVar[str] = "filipe_tsiotras"
    kernels: ClassVar[dict] = {
        "init": W.no_memory_init_kernel,
        "update": W.no_memory_update_kernel,
        "output": W.filipe_tsiotras_output_kernel,
    }

    def check(self) -> None:
        check_inertia(self.inertia)

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        c = self._measured(y)
        J = tuple(float(v) for row in self.inertia for v in row)
        args: list[Any] = [*c, self.k_r, self.k_q, self.k_v, self.k_omega, self.mass, J]
        u = self._tracked(y, ref, W.filipe_tsiotras_wrench(*args), self.mass, self.inertia)
        return self._saturated(u[:3], u[3:])
