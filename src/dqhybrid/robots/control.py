r"""Manipulator pose control: the rigid-body laws applied to an end effector.

The end effector of a :class:`~dqhybrid.robots.protocol.Manipulator` (such as a
:class:`~dqhybrid.robots.serial.SerialManipulator`) is the rigid body. With the measured pose ``x_m = fkm(theta)`` and the desired pose
``x_d``, the error is

.. math:: x_e = x_d^* x_m ,

the choice whose kinematics are exactly ``x_e' = 1/2 x_e w`` with ``w`` the end
effector's body twist (``x_m' = 1/2 x_m w``). The paper writes
``x_m^* x_d = x_e^*``, the conjugate: it has the same ``eta`` (so the same
switching) and its body twist is ``-w`` expressed in the desired frame.

A rigid-body controller of :mod:`dqhybrid.control` turns the (measured) error
into ``w``; the desired ``vec8(x_m') = 1/2 H+(x_m) vec8(w)`` is mapped to joint
rates by the damped pseudoinverse of the pose Jacobian,

.. math:: \dot\theta = J^T (J J^T + \lambda^2 I)^{-1} \mathrm{vec8}(x_m'),

and the joint rates are held over the controller's sample period (the
kinematic plant ``theta_{k+1} = theta_k + T theta_dot_k`` is exact for held
joint velocities). The continuous comparison law is DQ Robotics'
pseudoinverse controller ``theta_dot = J^+ K vec8(x_d - x_m)``
(:class:`PseudoinverseControl`), which ignores the double cover.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from dqhybrid.algebra import conj, hamiplus8, mul
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.analysis.metrics import rotation_angle_error, translation_error
from dqhybrid.control.controllers import CONTROLLERS, Controller
from dqhybrid.hybrid.sampled import check_period_horizon
from dqhybrid.params import Component, param

__all__ = [
    "PseudoinverseControl",
    "ManipulatorRun",
    "damped_pseudoinverse",
    "simulate_manipulator",
    "manipulator_metrics",
]


@CONTROLLERS.register
@dataclass(frozen=True)
class PseudoinverseControl(Component):
    """DQ Robotics' task-space law ``theta_dot = J^+ K vec8(x_d - x_m)`` with scalar gain ``k``.

    Continuous in ``x_m`` and blind to the double cover: asked to reach
    ``x_d = -x_m`` (the same pose) it turns the end effector through ``2 pi``.
    """

    k: float = param(gt=0, unit="1/s", noun="a gain", doc="gain K = k I of the task-space law")
    kind: ClassVar[str] = "pseudoinverse"


def damped_pseudoinverse(J, damping):
    r"""``J^T (J J^T + damping^2 I)^{-1}`` for ``J (..., m, n)``, shape ``(..., n, m)``.

    With ``damping = 0`` and a full-row-rank ``J`` this is the Moore-Penrose
    pseudoinverse; a positive damping bounds ``|theta_dot|`` by
    ``|v| / (2 damping)`` near singular configurations.
    """
    J = np.asarray(J, dtype=np.float64)
    if damping == 0.0:
        return np.linalg.pinv(J)
    m = J.shape[-2]
    JJt = J @ np.swapaxes(J, -1, -2) + (damping * damping) * np.eye(m)
    return np.swapaxes(np.linalg.solve(JJt, J), -1, -2)


@dataclass(frozen=True)
class ManipulatorRun:
    """A sampled-data manipulator run, time first.

    Attributes
    ----------
    t : (K + 1,) sample instants.
    theta : (K + 1, n) joint angles.
    x_m : (K + 1, 8) end-effector pose ``fkm(theta)``.
    x_e : (K + 1, 8) true error ``x_d^* x_m``.
    y : (K, 8) measured error used at each sample.
    memory : (K + 1,) controller memory (``memory[k+1]`` after the update at sample ``k``).
    twist : (K, 6) commanded end-effector body twist (vec6; for the
        pseudoinverse law, the twist its joint rates produce).
    theta_dot : (K, n) joint rates held over each period.
    desired_pose : (8,) ``x_d``.
    period : the controller's sample period.
    """

    t: np.ndarray
    theta: np.ndarray
    x_m: np.ndarray
    x_e: np.ndarray
    y: np.ndarray
    memory: np.ndarray
    twist: np.ndarray
    theta_dot: np.ndarray
    desired_pose: np.ndarray
    period: float
    robot: object = field(repr=False, default=None)

    def __post_init__(self):
        for name in ("t", "theta", "x_m", "x_e", "y", "memory", "twist", "theta_dot", "desired_pose"):
            getattr(self, name).setflags(write=False)

    @property
    def n_switches(self) -> int:
        return int(np.sum(self.memory[1:] != self.memory[:-1]))


def simulate_manipulator(
    robot,
    controller,
    theta0,
    desired_pose,
    horizon,
    period,
    *,
    measurement=None,
    rng=None,
    h0=None,
    damping=1e-3,
):
    r"""Run a manipulator's end-effector pose loop.

    Parameters
    ----------
    robot : Manipulator
        Any :class:`~dqhybrid.robots.protocol.Manipulator` (a
        :class:`~dqhybrid.robots.serial.SerialManipulator`, ``ROBOTS[name]()``).
    controller : Controller or PseudoinverseControl
        A rigid-body law (acting on the error ``x_d^* x_m``) or DQ Robotics'
        pseudoinverse law.
    theta0 : array_like (n,)
        Initial joint angles (rad; metres for prismatic joints).
    desired_pose : array_like (8,)
        Unit dual quaternion ``x_d``; ``-fkm(theta0)`` asks to hold the pose
        "the other way round" (the paper's experiment 5).
    horizon, period : float
        Simulated time and the controller's sample period.
    measurement : MeasurementModel, optional
        Applied to the error ``x_e``; ``rng`` (a Generator) is required when
        it is stochastic.
    damping : float
        ``lambda`` of :func:`damped_pseudoinverse` (``>= 0``).

    Returns
    -------
    ManipulatorRun
    """
    period, horizon, n = check_period_horizon(period, horizon)
    damping = float(damping)
    if not (math.isfinite(damping) and damping >= 0):
        raise ValueError(f"Expected damping >= 0 and finite, got {damping!r}")
    if not isinstance(controller, (Controller, PseudoinverseControl)):
        raise TypeError(
            f"Expected controller to be a dqhybrid.control.Controller or PseudoinverseControl, "
            f"got {type(controller).__name__}"
        )
    theta = robot.check_joints(theta0, "theta0").astype(np.float64).copy()
    if theta.ndim != 1:
        raise ValueError(f"Expected theta0 to have shape ({robot.n_joints},), got {theta.shape}")
    xd = as_dq(desired_pose, "desired_pose")
    check_unit_dq(xd, "desired_pose")
    xd_conj = conj(xd)
    nz = int(getattr(measurement, "n_normals", 0)) if measurement is not None else 0
    if nz and not isinstance(rng, np.random.Generator):
        raise TypeError(f"measurement is stochastic: pass rng=numpy.random.Generator, got {type(rng).__name__}")
    nj = robot.n_joints
    thetas = np.empty((n + 1, nj))
    xms = np.empty((n + 1, 8))
    xes = np.empty((n + 1, 8))
    ys = np.empty((n, 8))
    mem = np.empty(n + 1)
    tw = np.empty((n, 6))
    qd = np.empty((n, nj))
    ms = measurement.initial_state(()) if measurement is not None else None
    m = None
    for k in range(n + 1):
        x_m, J = robot.fkm_and_pose_jacobian(theta)
        x_e = mul(xd_conj, x_m)
        thetas[k], xms[k], xes[k] = theta, x_m, x_e
        if k == n:
            break
        if measurement is None:
            y = x_e
        else:
            z = rng.standard_normal(nz) if nz else None
            y, ms = measurement.measure(k * period, x_e, z, ms, period)
        Jp = damped_pseudoinverse(J, damping)
        if isinstance(controller, PseudoinverseControl):
            m = mem[0] = 1.0
            # DQ Robotics' law on the measured pose x_d y (= x_m without noise).
            x_meas = mul(xd, y)
            theta_dot = Jp @ (controller.k * (xd - x_meas))
            xdot = J @ theta_dot
            w = 2.0 * mul(conj(x_m), xdot)  # body twist actually produced
        else:
            if m is None:
                m = float(np.asarray(controller.initial_memory(k * period, y))[0]) if h0 is None else float(h0)
                mem[0] = m
            m = float(np.asarray(controller.update(k * period, y, [m]))[0])
            w = controller.twist(y, m)
            theta_dot = Jp @ (0.5 * hamiplus8(x_m) @ w)
        mem[k + 1] = m
        ys[k], tw[k], qd[k] = y, w[[1, 2, 3, 5, 6, 7]], theta_dot
        theta = theta + period * theta_dot
    return ManipulatorRun(
        t=period * np.arange(n + 1), theta=thetas, x_m=xms, x_e=xes, y=ys, memory=mem, twist=tw,
        theta_dot=qd, desired_pose=xd.copy(), period=period, robot=robot,
    )


def manipulator_metrics(run: ManipulatorRun, *, angle_tol=1e-2, translation_tol=1e-2) -> dict:
    """Joint-space path length and excursion, end-effector rotation travelled, final error, switches.

    ``ee_rotation_travelled`` sums the rotation angle between consecutive
    end-effector poses (rad): about ``2 pi`` for a full needless turn.
    """
    dtheta = np.diff(run.theta, axis=0)
    rel = mul(conj(run.x_m[:-1]), run.x_m[1:])
    step_angle = rotation_angle_error(rel)
    return {
        "joint_path_length": float(np.sum(np.linalg.norm(dtheta, axis=-1))),
        "joint_total_motion": float(np.sum(np.abs(dtheta))),
        "max_joint_excursion": float(np.max(np.abs(run.theta - run.theta[0]))),
        "ee_rotation_travelled": float(np.sum(step_angle)),
        "ee_translation_travelled": float(np.sum(translation_error(rel))),
        "final_rotation_error": float(rotation_angle_error(run.x_e[-1])),
        "final_translation_error": float(translation_error(run.x_e[-1])),
        "final_eta": float(run.x_e[-1, 0]),
        "n_switches": run.n_switches,
        "converged": bool(
            rotation_angle_error(run.x_e[-1]) <= angle_tol and translation_error(run.x_e[-1]) <= translation_tol
        ),
    }
