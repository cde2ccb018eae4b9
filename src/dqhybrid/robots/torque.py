r"""The torque-controlled manipulator: MuJoCo physics, Pinocchio dynamics, one URDF.

:class:`ManipulatorDynamics` is a serial arm driven at the joint torques, simulated
by MuJoCo (``implicitfast`` integrator, each control period split into equal steps
of at most ``timestep``, torques held over the period: a zero-order hold) on the model
:mod:`dqhybrid.robots.engines` ships. Its state is ``[q (n), q_dot (n)]``; its pose
the flange's ``x_m = fkm(q)`` (dqhybrid's sign-preserving forward kinematics,
checked against both engines to 1e-15), its output ``[x_e, xi_e] (..., 14)``: the
pose error ``x_d^* x_m`` and the flange's body twist ``xi = [w, v] = J_b(q) q_dot``
relative to the reference's (``xi - x_e^* xi_d x_e``), the output of the torque-driven
rigid body (:class:`dqhybrid.systems.RigidBodyDynamics`).

It takes one of three inputs (``input=``), each turned into joint torques at every
control sample from the sampled state (Pinocchio: ``crba``, ``nonLinearEffects``,
``rnea``, the LOCAL frame Jacobian and its bias acceleration):

* ``"body_twist"`` (every kinematic law, unchanged): a **computed-torque inner loop**
  tracks ``q_dot_d = J_b^+ xi_d``:
  ``tau = M(q) K_v (q_dot_d - q_dot) + C(q, q_dot) q_dot + g(q)`` (``q_ddot_d = 0``:
  the command is held);
* ``"pose_rate"`` (DQ Robotics' pseudoinverse law): the same inner loop with
  ``q_dot_d = J^+ u``, ``J`` the pose Jacobian (``vec8(x_m') = J q_dot``);
* ``"wrench"`` (the wrench-level laws, :mod:`dqhybrid.control.wrench`): **task-space
  inverse dynamics**. The hand is made to move as the torque-driven rigid body with
  unit mass and inertia (:class:`~dqhybrid.systems.RigidBodyDynamics` with ``m = 1``,
  ``J = I``) under the law's body wrench ``[f, tau_u]``: its desired body acceleration
  is ``xi_dot* = [tau_u, f - w x v]`` (the law's gains are then accelerations), and
  ``q_ddot* = J_b^+ (xi_dot* - J_b_dot q_dot) +
  N (-k_posture (q - q_0) - 2 sqrt(k_posture) q_dot)`` with ``N = I - J_b^+ J_b``
  the null space of the redundant joint, and ``tau = rnea(q, q_dot, q_ddot*)``;
* ``"joint_torques"``: ``tau = u``.

``J_b^+`` is the damped pseudoinverse (``damping``). With ``limit_torques`` (the
default) each torque is clipped to the model's limits before it is applied;
:meth:`ManipulatorDynamics.joint_torques` recomputes the commanded and the applied
torques of a run from its saved states and inputs, and so counts saturations.
MuJoCo enforces the joints' position limits (its limit constraints); contacts are
off (the collision shapes are crude cylinders). ``external_wrench`` applies a
constant wrench to the flange body (MuJoCo's ``xfrc_applied``: world axes, at the
body's centre of mass), for disturbance experiments.

The loop's per-element functions (:meth:`ManipulatorDynamics.hosted`) are plain
Python calling the engines: :func:`dqhybrid.systems.simulate` runs this plant on its
``hosted`` backend, with the other components' compiled kernels. See
``docs/conventions.md`` and ``docs/dynamics.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numba
import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.params import FileFail, param
from dqhybrid.robots.engines import FLANGE_FRAME, URDF_MODELS, mujoco_model, pinocchio_model
from dqhybrid.robots.plant import (
    ARM_SERIES,
    JOINT_START_KEYS,
    arm_metrics,
    arm_series,
    check_joint_start,
    joint_start_state,
)
from dqhybrid.robots.protocol import ROBOTS
from dqhybrid.systems import PLANTS, Plant
from dqhybrid.systems import _kernels as _SK
from dqhybrid.systems.compiled.generic import compile_kernel
from dqhybrid.systems.reference import Reference, ReferenceSample

if TYPE_CHECKING:
    from dqhybrid.systems.solution import Solution

__all__ = ["ManipulatorDynamics", "TORQUE_INPUTS", "NEUTRAL_POSTURES", "LIMIT_SLACK"]

#: The inputs a torque-controlled manipulator takes.
TORQUE_INPUTS = ("body_twist", "pose_rate", "wrench", "joint_torques")

#: The null-space posture ``q_0`` of each robot (rad): Franka's "ready" configuration.
NEUTRAL_POSTURES = {"franka_panda": (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)}

#: The largest ``k_v T`` the computed-torque loop allows (its discrete velocity error
#: ``e+ = (1 - k_v T) e`` is stable for ``k_v T < 2``; beyond 1 it overshoots at every sample).
MAX_KV_PERIOD = 1.0

#: How far (rad) a state's joint may be beyond a position limit and still be a state of the plant:
#: MuJoCo's limit constraints are soft, so a joint pushed at its torque limit rests up to ~0.08 rad
#: beyond (a user's initial joints, :meth:`ManipulatorDynamics.from_joints`, must be within exactly).
LIMIT_SLACK = 0.2


@dataclass
class _Engines:
    """The engines of one plant value (not part of it): models, data, indices, limits."""

    pin_model: Any
    pin_data: Any
    frame: int
    mj_model: Any
    mj_data: Any
    body: int
    tau_limit: NDArray[np.float64]
    arm: Any  # the robot's kinematic model (dqhybrid.robots.ROBOTS)
    fkm: Callable[[NDArray[np.float64], NDArray[np.float64]], None]
    output: Any  # the torque-driven body's compiled output kernel: [x_e, xi_e] of [x_m, xi]
    last: list[Any]  # [q's bytes, J_b] of the last Jacobian (a sample asks for it twice: output, then step)
    posture: NDArray[np.float64]  # q_0 of the wrench input's null-space term


@PLANTS.register
@dataclass(frozen=True)
class ManipulatorDynamics(Plant):
    """A serial arm at the torque level, simulated by MuJoCo (see the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> arm = ManipulatorDynamics()
    >>> arm.n_state, arm.input_kind, arm.n_output
    (14, 'body_twist', 14)
    >>> x0 = arm.from_joints(NEUTRAL_POSTURES["franka_panda"])
    >>> x1 = arm.step(x0, np.zeros(6), 0.001)  # hold still: gravity compensated
    >>> bool(np.max(np.abs(x1[7:])) < 1e-9)
    True
    """

    robot: str = param(
        "franka_panda",
        kind="choice",
        choices=tuple(URDF_MODELS),
        doc="the robot (a shipped URDF model); from Python also its Manipulator object (franka_panda())",
    )
    input: str = param(
        "body_twist",
        kind="choice",
        choices=TORQUE_INPUTS,
        doc="what the controller commands: a body twist (computed torque), a wrench (task-space ID), torques",
    )
    k_v: float = param(
        50.0, gt=0, le=1000, unit="1/s", doc="velocity gain K_v of the computed-torque inner loop (body_twist)"
    )
    k_posture: float = param(
        25.0, ge=0, le=1e4, unit="1/s^2", doc="null-space posture stiffness (wrench); damping 2 sqrt(k_posture)"
    )
    damping: float = param(1e-3, ge=0, le=1, doc="damping lambda of the damped pseudoinverse of J_b")
    timestep: float = param(
        0.001, gt=0, le=0.01, unit="s", doc="MuJoCo's longest timestep (a period is split into equal steps)"
    )
    limit_torques: bool = param(True, kind="bool", doc="clip each torque to the model's limit before applying it")
    external_wrench: tuple[float, ...] = param(
        (0.0,) * 6,
        kind="vector",
        size=6,
        unit="N, N m",
        doc="constant wrench [f, tau] on the flange body (world axes, at its centre of mass)",
    )
    _eng: list[_Engines] = field(default_factory=list, init=False, repr=False, compare=False)

    kind: ClassVar[str] = "manipulator_dynamics"
    state_kind: ClassVar[str] = "joints"
    n_output: ClassVar[int] = 14
    # what a run of it is (see dqhybrid.systems.plant): an arm's start, series and figures, and its
    # joint torques (commanded and applied) with their metrics
    scenario_keys: ClassVar[tuple[str, ...]] = JOINT_START_KEYS
    pose_start: ClassVar[bool] = False
    series: ClassVar[Mapping[str, Mapping[str, Any]]] = {
        "tau": {
            "prefix": "tau",
            "unit": "N·m",
            "doc": "a torque-level arm's applied joint torques, after the limits (K, n)",
        },
        "tau_commanded": {"prefix": "tau", "unit": "N·m", "doc": "the joint torques its loop asked for (K, n)"},
        **ARM_SERIES,
    }
    lyapunov_monitor: ClassVar[str | None] = "pose_error"
    figures: ClassVar[tuple[str, ...]] = ("pose", "snapshots")

    def __post_init__(self) -> None:
        if not isinstance(self.robot, str):  # a Manipulator object: accepted if it is a shipped URDF model's arm
            object.__setattr__(self, "robot", _urdf_robot_of(self.robot))
        super().__post_init__()

    def check(self) -> None:
        self._engines()

    def __reduce__(self) -> tuple[Any, ...]:
        # the engines' objects are not part of the value: a copy (another process) rebuilds them
        return (_rebuild, (type(self), self.parameters()))

    def _engines(self) -> _Engines:
        if self._eng:
            return self._eng[0]
        import mujoco

        pm = pinocchio_model()
        mm = mujoco_model()
        arm = ROBOTS[self.robot]()
        mm.opt.timestep = self.timestep
        mm.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        # no contacts (crude shapes); no warm start, so that a step depends on the state alone
        mm.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
        eng = _Engines(
            pin_model=pm,
            pin_data=pm.createData(),
            frame=pm.getFrameId(FLANGE_FRAME),
            mj_model=mm,
            mj_data=mujoco.MjData(mm),
            body=mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, FLANGE_FRAME),
            tau_limit=np.array(pm.effortLimit, dtype=np.float64),
            arm=arm,
            fkm=arm.fkm_into,
            output=compile_kernel(_SK.rigid_body_dynamics_output_kernel, "plant", "output"),
            last=[],
            posture=np.array(NEUTRAL_POSTURES[self.robot]),
        )
        self._eng.append(eng)
        return eng

    # ------------------------------------------------------------------ shape of the state
    @property
    def n_joints(self) -> int:
        return int(self._engines().pin_model.nq)

    @property
    def model(self) -> Any:
        """The robot's kinematic model (:data:`dqhybrid.robots.ROBOTS`), as the kinematic plant's."""
        return self._engines().arm

    @property
    def input_kind(self) -> str:  # type: ignore[override]  # a property where Plant has a ClassVar
        return self.input

    @property
    def n_input(self) -> int:  # type: ignore[override]  # a property where Plant has a ClassVar
        return {"joint_torques": self.n_joints, "pose_rate": 8}.get(self.input, 6)

    @property
    def n_state(self) -> int:
        return 2 * self.n_joints

    @property
    def state_names(self) -> tuple[str, ...]:
        n = self.n_joints
        return tuple(f"q{i + 1}" for i in range(n)) + tuple(f"qd{i + 1}" for i in range(n))

    @property
    def torque_limits(self) -> NDArray[np.float64]:
        """``(n,)``: the model's joint torque limits (N m)."""
        return self._engines().tau_limit.copy()

    @property
    def joint_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper) (n,)``: the model's joint position limits (rad), which MuJoCo enforces."""
        pm = self._engines().pin_model
        return np.array(pm.lowerPositionLimit, dtype=np.float64), np.array(pm.upperPositionLimit, dtype=np.float64)

    @property
    def posture(self) -> NDArray[np.float64]:
        """``q_0 (n,)``: the null-space posture of the wrench input."""
        return self._engines().posture.copy()

    def gravity_torques(self, q: RealArrayLike) -> NDArray[np.float64]:
        """``g(q) (..., n)``: the gravity torques (Pinocchio's ``computeGeneralizedGravity``) at joints ``q``."""
        import pinocchio as pin

        e = self._engines()
        qa = np.asarray(q, dtype=np.float64)
        rows = [pin.computeGeneralizedGravity(e.pin_model, e.pin_data, qk) for qk in qa.reshape(-1, self.n_joints)]
        return np.array(rows).reshape(qa.shape)

    def with_input(self, kind: str) -> ManipulatorDynamics:
        if kind not in TORQUE_INPUTS:
            raise ValueError(f"the manipulator_dynamics plant takes one of {list(TORQUE_INPUTS)}, not {kind}")
        return type(self)(**{**self.parameters(), "input": kind})

    def from_joints(self, q: RealArrayLike, q_dot: RealArrayLike | None = None) -> NDArray[np.float64]:
        """The state ``[q, q_dot] (..., 2n)`` of a user's joints: within the position limits exactly and the
        velocity limits (``q_dot`` defaults to rest), else ``ValueError``."""
        qa = np.asarray(q, dtype=np.float64)
        qd = np.zeros_like(qa) if q_dot is None else np.asarray(q_dot, dtype=np.float64)
        shape = np.broadcast_shapes(qa.shape, qd.shape)
        x = np.concatenate([np.broadcast_to(qa, shape), np.broadcast_to(qd, shape)], axis=-1)
        return self.check_state(x, slack=0.0, velocities=True)

    def check_state(
        self, x0: RealArrayLike, name: str = "x0", *, slack: float | None = None, velocities: bool = False
    ) -> NDArray[np.float64]:
        """``x0 (..., 2n)`` as float64 if finite with its joints within the position limits widened by
        ``slack`` (default :data:`LIMIT_SLACK`: MuJoCo's limits are soft, so a state of a run may rest just
        beyond one) and, with ``velocities``, its rates within the velocity limits; else ``ValueError``."""
        slack = LIMIT_SLACK if slack is None else slack
        n = self.n_joints
        try:
            x = np.asarray(x0, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"Expected {name} to be array-like of real numbers, got {type(x0).__name__}") from None
        if x.ndim == 0 or x.shape[-1] != 2 * n:
            raise ValueError(f"Expected {name} to have shape (..., {2 * n}) ([q ({n}), q_dot ({n})]), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"Expected {name} to be finite, got NaN or inf")
        pm = self._engines().pin_model
        lo, hi, vmax = (
            np.asarray(a, dtype=np.float64) for a in (pm.lowerPositionLimit, pm.upperPositionLimit, pm.velocityLimit)
        )
        q, qd = x[..., :n], x[..., n:]
        out = (q < lo - slack) | (q > hi + slack)
        if np.any(out):
            i = int(np.argmax(np.any(out, axis=tuple(range(out.ndim - 1)))))
            bad = float(np.ravel(q[..., i])[np.argmax(np.ravel(out[..., i]))])
            raise ValueError(
                f"Expected the joints of {name} within the {self.robot}'s limits, got q{i + 1} = {bad:.6g} "
                f"outside [{lo[i]:.6g}, {hi[i]:.6g}] rad" + (f" by more than {slack:g} rad" if slack else "")
            )
        fast = np.abs(qd) > vmax
        if velocities and np.any(fast):
            i = int(np.argmax(np.any(fast, axis=tuple(range(fast.ndim - 1)))))
            raise ValueError(
                f"Expected the joint rates of {name} within the {self.robot}'s velocity limits, got |qd{i + 1}| "
                f"above {vmax[i]:.6g} rad/s"
            )
        return x

    # ------------------------------------------------------------------ per configuration (the engines)
    def _jacobian(self, q: NDArray[np.float64], qd: NDArray[np.float64] | None) -> NDArray[np.float64]:
        """The body Jacobian ``J_b (6, n)``, rows ``[w, v]``; with ``qd``, Pinocchio's data also holds the
        velocities and the bias accelerations (``q_ddot = 0``) of ``(q, qd)``."""
        import pinocchio as pin

        e = self._engines()
        if e.last and e.last[0] == q.tobytes():  # the Jacobian of the sample's output
            if qd is not None:
                pin.forwardKinematics(e.pin_model, e.pin_data, q, qd, np.zeros_like(qd))
            return e.last[1]
        pin.computeJointJacobians(e.pin_model, e.pin_data, q)
        if qd is not None:
            pin.forwardKinematics(e.pin_model, e.pin_data, q, qd, np.zeros_like(qd))
        pin.updateFramePlacements(e.pin_model, e.pin_data)
        J = pin.getFrameJacobian(e.pin_model, e.pin_data, e.frame, pin.LOCAL)
        Jb = np.concatenate([J[3:], J[:3]])
        e.last[:] = [q.tobytes(), Jb]
        return Jb

    def _output_one(self, x: NDArray[np.float64], r: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """``[x_e, xi_e]`` of one state ``x (2n,)`` at the reference sample vector ``r (20,)``."""
        n = self.n_joints
        e = self._engines()
        s = np.empty(14)
        e.fkm(np.ascontiguousarray(x[:n]), s[:8])
        s[8:] = self._jacobian(x[:n], None) @ x[n:]
        e.output(s, r, _NO_PARAMETERS, out)

    def _command_one(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The commanded joint torques ``(n,)`` of input ``u`` at one state ``x`` (before any limit)."""
        import pinocchio as pin

        n = self.n_joints
        q, qd = x[:n], x[n:]
        e = self._engines()
        if self.input == "joint_torques":
            return np.array(u, dtype=np.float64)
        lam2 = self.damping * self.damping
        if self.input in ("body_twist", "pose_rate"):  # M K_v (qd_d - qd) + C qd + g: rnea at that acceleration
            if self.input == "body_twist":
                qd_d = _resolve(self._jacobian(q, None), lam2, np.asarray(u, dtype=np.float64), _ZEROS7[:n])
            else:  # DQ Robotics' task-space velocity vec8(x_m'), through the pose Jacobian
                qd_d = _resolve(e.arm.pose_jacobian(q), lam2, np.asarray(u, dtype=np.float64), _ZEROS7[:n])
            return np.asarray(pin.rnea(e.pin_model, e.pin_data, q, qd, self.k_v * (qd_d - qd)), dtype=np.float64)
        J = self._jacobian(q, qd)
        a = pin.getFrameAcceleration(e.pin_model, e.pin_data, e.frame, pin.LOCAL).vector  # J_dot q_dot (lin, ang)
        kd = 2.0 * math.sqrt(self.k_posture)
        qdd = _task_acceleration(J, lam2, np.asarray(u, dtype=np.float64), a, q, qd, e.posture, self.k_posture, kd)
        return np.asarray(pin.rnea(e.pin_model, e.pin_data, q, qd, qdd), dtype=np.float64)

    def _applied(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self.limit_torques:
            return tau
        lim = self._engines().tau_limit
        return np.minimum(np.maximum(tau, -lim), lim)

    def _step_one(
        self, x: NDArray[np.float64], u: NDArray[np.float64], period: float, out: NDArray[np.float64]
    ) -> None:
        """One control period from state ``x`` under input ``u`` held; the next state into ``out``."""
        import mujoco

        n = self.n_joints
        e = self._engines()
        tau = self._applied(self._command_one(x, u))
        d = e.mj_data
        d.qpos[:] = x[:n]
        d.qvel[:] = x[n:]
        d.qacc_warmstart[:] = 0.0
        d.qfrc_applied[:] = tau
        d.xfrc_applied[e.body] = self.external_wrench
        steps = self._substeps(period)
        e.mj_model.opt.timestep = period / steps
        for _ in range(steps):
            mujoco.mj_step(e.mj_model, d)
        out[:n] = d.qpos
        out[n:] = d.qvel

    def check_period(self, period: float) -> None:
        """The computed-torque loop's velocity error ``e+ = (1 - k_v T) e`` needs ``k_v T <= 1`` (no
        overshoot at each sample; above 2 it diverges)."""
        if not (period > 0.0 and math.isfinite(period)):
            raise ValueError(f"Expected a period > 0 and finite, got {period!r}")
        if self.input in ("body_twist", "pose_rate") and self.k_v * period > MAX_KV_PERIOD:
            raise ValueError(
                f"Expected k_v * period <= {MAX_KV_PERIOD:g} (the computed-torque loop at this sample rate), got "
                f"k_v = {self.k_v:g} 1/s at period = {period:g} s; lower k_v or sample faster"
            )

    def _substeps(self, period: float) -> int:
        """MuJoCo steps per control period: ``ceil(period / timestep)``, each ``period / substeps`` long."""
        self.check_period(period)
        return max(1, math.ceil(period / self.timestep * (1.0 - 1e-12)))

    def hosted(self) -> dict[str, Callable[..., None]]:
        """Per-element functions for the ``hosted`` backend: ``output(x, r, e_out)``, ``step(x, u, T, x_out)``."""
        return {"output": self._output_one, "step": self._step_one}

    # ------------------------------------------------------------------ the Plant protocol (batched)
    def _lanes(self, x: RealArrayLike) -> NDArray[np.float64]:
        return np.asarray(x, dtype=np.float64).reshape(-1, self.n_state)

    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        xa = np.asarray(x, dtype=np.float64)
        return np.asarray(self._engines().arm.fkm(xa[..., : self.n_joints]), dtype=np.float64)

    def body_twist(self, x: RealArrayLike) -> NDArray[np.float64]:
        """The flange's body twist ``[w, v] (..., 6)`` of state ``x``."""
        xa = np.asarray(x, dtype=np.float64)
        n = self.n_joints
        rows = [self._jacobian(s[:n], None) @ s[n:] for s in self._lanes(xa)]
        return np.array(rows).reshape(xa.shape[:-1] + (6,))

    def output(self, x: RealArrayLike, ref: ReferenceSample) -> NDArray[np.float64]:
        xa = np.asarray(x, dtype=np.float64)
        r = np.asarray(ref.as_vector(), dtype=np.float64)
        lanes = self._lanes(xa)
        out = np.empty((lanes.shape[0], 14))
        for i, s in enumerate(lanes):
            self._output_one(s, r, out[i])
        return out.reshape(xa.shape[:-1] + (14,))

    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        xa = np.asarray(x, dtype=np.float64)
        ua = np.broadcast_to(np.asarray(u, dtype=np.float64), xa.shape[:-1] + (self.n_input,)).reshape(-1, self.n_input)
        lanes = self._lanes(xa)
        out = np.empty_like(lanes)
        for i, s in enumerate(lanes):
            self._step_one(s, ua[i], period, out[i])
        return out.reshape(xa.shape)

    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        """``[q_dot, q_ddot]``: Pinocchio's forward dynamics (``aba``) under the applied torques of ``u``.

        The model MuJoCo integrates, without its joint-limit constraints: for the continuous-time
        solver and for checks (a sampled run steps MuJoCo).
        """
        import pinocchio as pin

        xa = np.asarray(x, dtype=np.float64)
        n = self.n_joints
        e = self._engines()
        _, tau = self.joint_torques(xa, u)
        lanes, taus = self._lanes(xa), tau.reshape(-1, n)
        out = np.empty_like(lanes)
        for i, s in enumerate(lanes):
            out[i, :n] = s[n:]
            out[i, n:] = pin.aba(e.pin_model, e.pin_data, s[:n], s[n:], taus[i])
        return out.reshape(xa.shape)

    def joint_torques(self, x: RealArrayLike, u: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(commanded, applied)`` joint torques ``(..., n)`` of inputs ``u`` at states ``x`` (the
        loop's own computation: over a run's saved ``x[:-1]`` and ``u`` they are its torques)."""
        xa = np.asarray(x, dtype=np.float64)
        ua = np.broadcast_to(np.asarray(u, dtype=np.float64), xa.shape[:-1] + (self.n_input,)).reshape(-1, self.n_input)
        cmd = np.array([self._command_one(s, ua[i]) for i, s in enumerate(self._lanes(xa))])
        cmd = cmd.reshape(xa.shape[:-1] + (self.n_joints,))
        return cmd, self._applied(cmd)

    def limit_violations(self, x: RealArrayLike) -> NDArray[np.bool_]:
        """``(...,)``: whether the joints of states ``x`` are outside the position limits."""
        xa = np.asarray(x, dtype=np.float64)[..., : self.n_joints]
        pm = self._engines().pin_model
        return np.any((xa < pm.lowerPositionLimit) | (xa > pm.upperPositionLimit), axis=-1)

    # ------------------------------------------------------------------ a run of it
    def check_start(self, start: Mapping[str, Any], fail: FileFail, *, reference: bool) -> dict[str, Any]:
        """:func:`~dqhybrid.robots.plant.check_joint_start`, the joints as :meth:`from_joints` takes them."""

        def check(joints: NDArray[np.float64]) -> None:
            try:
                self.from_joints(joints)
            except ValueError as exc:
                raise ValueError(str(exc).replace("Expected the joints of x0", "joints")) from None

        return check_joint_start(start, fail, reference=reference, n_joints=self.n_joints, check_joints=check)

    def start_state(
        self, start: Mapping[str, Any], rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """At rest at the start's joints (:func:`~dqhybrid.robots.plant.joint_start_state`); random joints
        uniform within the position limits (MuJoCo enforces them)."""
        return joint_start_state(
            start, rng, model=self.model, draw=lambda rng: rng.uniform(*self.joint_limits), state_of=self.from_joints
        )

    def start_varies(self, start: Mapping[str, Any]) -> bool:
        """Joints drawn at random (``initial_joints = "random"``)."""
        return start.get("initial_joints") == "random"

    def applied_twist(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The hand's own body twist (its input is only what an inner loop tracks)."""
        return np.asarray(self.body_twist(x))

    def run_series(self, solution: Solution, reference: Reference) -> dict[str, NDArray[Any]]:
        """The applied and commanded torques (:meth:`joint_torques` of the saved states and inputs), the
        state and input (the Solution's ``x``, ``u``) and the arm's series."""
        x, u = np.asarray(solution.x), np.asarray(solution.u)
        cmd, applied = self.joint_torques(x[:-1], u)
        return {
            "tau": applied,
            "tau_commanded": cmd,
            "state": x,
            "u": u,
            **arm_series(solution, reference, self.n_joints),
        }

    def run_metrics(self, solution: Solution, series: Mapping[str, NDArray[Any]]) -> dict[str, Any]:
        """Its torques' saturation, effort ``sqrt(int |tau|^2 dt)``, total variation and largest values,
        and the arm's joint and end-effector motion."""
        cmd, applied = np.asarray(series["tau_commanded"]), np.asarray(series["tau"])
        sat = np.abs(cmd) > self.torque_limits
        dt = np.diff(np.asarray(solution.t))[: len(applied)]
        m: dict[str, Any] = {
            "torque_saturated_samples": int(np.sum(np.any(sat, axis=-1))),
            "torque_saturation_events": int(np.sum(sat)),
            "torque_effort": float(np.sqrt(np.sum(dt * np.sum(applied**2, axis=-1)))),
            "torque_total_variation": float(np.sum(np.abs(np.diff(applied, axis=0)))),
            "max_abs_torque": np.max(np.abs(applied), axis=0).tolist() if len(applied) else [],
        }
        hint = "MuJoCo's limit constraints are soft: a torque at its limit holds a joint slightly beyond"
        return {**m, **arm_metrics(series, solution, self.limit_violations(series["theta"]), hint)}


_ZEROS7 = np.zeros(7)
_NO_PARAMETERS = np.zeros(0)


@numba.njit(cache=True)
def _task_acceleration(J: Any, lam2: float, u: Any, a: Any, q: Any, qd: Any, q0: Any, kp: float, kd: float) -> Any:
    """``q_ddot*`` of the wrench input (see the module docstring): the hand a unit rigid body under
    ``u = [f, tau]`` (``w_dot = tau``, ``v_dot = f - w x v``) less the bias ``a = J_dot q_dot``
    (Pinocchio's ``(lin, ang)``), and the posture ``-kp (q - q0) - kd q_dot`` in the null space.
    """  # pragma: no cover - compiled
    xi = J @ qd
    w, v = xi[:3], xi[3:]
    rhs = np.empty(6)
    rhs[0] = u[3] - a[3]
    rhs[1] = u[4] - a[4]
    rhs[2] = u[5] - a[5]
    rhs[3] = u[0] - (w[1] * v[2] - w[2] * v[1]) - a[0]
    rhs[4] = u[1] - (w[2] * v[0] - w[0] * v[2]) - a[1]
    rhs[5] = u[2] - (w[0] * v[1] - w[1] * v[0]) - a[2]
    return _resolve(J, lam2, rhs, -kp * (q - q0) - kd * qd)


@numba.njit(cache=True)
def _resolve(J: Any, lam2: float, v: Any, p: Any) -> Any:  # pragma: no cover - compiled
    """``J^+ (v - J p) + p`` with ``J^+ = J^T (J J^T + lam2 I)^{-1}``: the joint vector of task vector ``v``
    whose null-space part is ``p``'s. Hand-written in numba: at one 6x7 matrix a call of numpy's or
    scipy's solver costs more than the arithmetic (about 25 us against 1 us)."""
    if lam2 == 0.0:
        return np.linalg.pinv(J) @ (v - J @ p) + p
    A = J @ J.T
    for i in range(A.shape[0]):
        A[i, i] += lam2
    return J.T @ np.linalg.solve(A, v - J @ p) + p


def _urdf_robot_of(arm: object) -> str:
    """The name of the shipped URDF model whose kinematics ``arm`` (a :class:`Manipulator`) has, else a
    one-line ``TypeError`` / ``ValueError``: the torque level needs the robot's dynamics (masses,
    inertias, torque limits), which only a URDF model gives, and a kinematic model has none."""
    from dqhybrid.params import _shown
    from dqhybrid.robots.protocol import Manipulator

    if not isinstance(arm, Manipulator):
        raise TypeError(
            f"Expected robot to be the name of a shipped URDF model (one of {list(URDF_MODELS)}) or its "
            f"dqhybrid.robots.Manipulator, got {_shown(arm)}"
        )
    probe = np.random.default_rng(0).uniform(-1.0, 1.0, (3, int(arm.n_joints)))
    for name in URDF_MODELS:
        model = ROBOTS[name]()
        if model.n_joints == arm.n_joints and np.allclose(arm.fkm(probe), model.fkm(probe), rtol=0.0, atol=1e-12):
            return name
    raise ValueError(
        f"Expected robot to be a robot with a URDF model (one of {list(URDF_MODELS)}): the torque level needs its "
        f"masses, inertias and torque limits; got {_shown(arm)}, a kinematic model without one "
        "(use ManipulatorKinematics for it)"
    )


def _rebuild(cls: type[ManipulatorDynamics], params: dict[str, Any]) -> ManipulatorDynamics:
    return cls(**params)
