r"""The kinematic manipulator as a plant of :func:`dqhybrid.systems.simulate`.

The state is the joint vector ``theta (n,)`` (rad; m for prismatic joints),
the pose its end effector's ``x_m = fkm(theta)``, the output the pose error
``x_e = x_d^* x_m`` (:func:`~dqhybrid.systems.pose_error`), which obeys
``x_e' = 1/2 x_e w`` with ``w`` the end effector's body twist. The plant is
driven at the joint velocities (kinematic control: they are held over the
controller's period, so ``theta_{k+1} = theta_k + T theta_dot_k`` is exact)
and takes one of three inputs (``input=``):

* ``"body_twist"`` (the rigid-body laws): the commanded end-effector body
  twist ``w`` is resolved into joint rates by the damped pseudoinverse of the
  pose Jacobian, ``theta_dot = J^+ vec8(1/2 x_m w)``;
* ``"pose_rate"`` (DQ Robotics' pseudoinverse law): a task-space velocity
  ``vec8(x_m')``, ``theta_dot = J^+ v``;
* ``"joint_velocities"``: ``theta_dot = u``.

``J^+ = J^T (J J^T + lambda^2 I)^{-1}`` (:func:`damped_pseudoinverse`), with
``lambda`` the plant's ``damping`` (``0``: the Moore-Penrose pseudoinverse).
A start outside the robot's position limits is refused (:meth:`ManipulatorKinematics.check_state`:
usually joints given in degrees); during a run the joints may leave them (a kinematic model does
not stop them; :meth:`ManipulatorKinematics.limit_violations` says where, and a scenario run warns
``JointLimitWarning``), unless ``clamp_joints=True``, which clips each step to the limits.
``joint_limits="none"`` drops the limits: DQ Robotics' models as the paper's experiments ran them.
See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import conj, hamiplus8, mul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.params import _shown, param, schema
from dqhybrid.robots.protocol import ROBOTS, Manipulator
from dqhybrid.systems import PLANTS, Plant, pose_error
from dqhybrid.systems.plant import pure_from_vec6
from dqhybrid.systems.reference import ReferenceSample

__all__ = ["ManipulatorKinematics", "damped_pseudoinverse", "MANIPULATOR_INPUTS", "JOINT_LIMIT_MODES"]

#: The inputs a kinematic manipulator takes.
MANIPULATOR_INPUTS = ("body_twist", "pose_rate", "joint_velocities")

#: ``joint_limits`` of :class:`ManipulatorKinematics`: the robot model's position limits, or none.
JOINT_LIMIT_MODES = ("robot", "none")


def damped_pseudoinverse(J: RealArrayLike, damping: float) -> NDArray[np.float64]:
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


def _apply(A: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``A @ v`` for one matrix (BLAS, as a single call) or a batch of them."""
    return A @ v if A.ndim == 2 else (A @ v[..., None])[..., 0]


@PLANTS.register
@dataclass(frozen=True)
class ManipulatorKinematics(Plant):
    """A serial manipulator driven at the joint velocities (see the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> arm = ManipulatorKinematics("franka_panda")
    >>> arm.n_state, arm.input_kind
    (7, 'body_twist')
    >>> theta = np.zeros(7)
    >>> bool(np.all(arm.step(theta, np.zeros(6), 0.01) == theta))
    True
    >>> from dqhybrid.robots import franka_panda
    >>> ManipulatorKinematics(franka_panda())  # a Manipulator object instead of a name
    ManipulatorKinematics(robot=a SerialManipulator 'Franka Emika Panda', damping=0.001, input='body_twist', clamp_joints=False, joint_limits='robot')
    """

    robot: str | Manipulator = param(
        "comau_smart_six",
        kind="choice",
        choices=ROBOTS,
        doc="the robot: a registered name (dqhybrid.robots.ROBOTS) or, from Python, a Manipulator object",
    )
    damping: float = param(1e-3, ge=0, doc="damping lambda of the damped pseudoinverse (0: Moore-Penrose)")
    input: str = param(
        "body_twist",
        kind="choice",
        choices=MANIPULATOR_INPUTS,
        doc="what the controller commands: an end-effector body twist, a pose rate, joint rates",
    )
    clamp_joints: bool = param(
        False, kind="bool", doc="hold the joints within the robot's position limits (each step clips them)"
    )
    joint_limits: str = param(
        "robot",
        kind="choice",
        choices=JOINT_LIMIT_MODES,
        doc="'robot': the model's position limits (a start outside them is refused); "
        "'none': no limits (DQ Robotics' models as the paper ran them)",
    )
    model: Manipulator = field(  # type: ignore[assignment]  # None: set in check()
        default=None, init=False, repr=False, compare=False
    )
    #: The last (x, fkm, pose Jacobian), see _kinematics; not part of the value.
    _last: list[Any] = field(default_factory=list, init=False, repr=False, compare=False)

    kind: ClassVar[str] = "manipulator"
    state_kind: ClassVar[str] = "joints"

    def __post_init__(self) -> None:
        if isinstance(self.robot, str):
            super().__post_init__()
            return
        if not isinstance(self.robot, Manipulator):
            raise TypeError(
                f"Expected robot to be a registered robot's name (one of {list(ROBOTS)}) or a "
                f"dqhybrid.robots.Manipulator, got {_shown(self.robot)}"
            )
        for p in schema(type(self)):  # the other parameters as usual; the robot is the user's model
            if p.name != "robot":
                object.__setattr__(self, p.name, p.coerce(getattr(self, p.name)))
        self.check()

    def check(self) -> None:
        model = ROBOTS[self.robot]() if isinstance(self.robot, str) else self.robot
        object.__setattr__(self, "model", model)

    def __repr__(self) -> str:  # a Manipulator object by its name, not its whole table
        robot = repr(self.robot) if isinstance(self.robot, str) else _shown(self.robot)
        return (
            f"ManipulatorKinematics(robot={robot}, "
            f"damping={self.damping!r}, input={self.input!r}, clamp_joints={self.clamp_joints!r}, "
            f"joint_limits={self.joint_limits!r})"
        )

    @property
    def robot_name(self) -> str:
        """The robot's registered name, or the ``name`` of a :class:`Manipulator` object given instead."""
        return self.robot if isinstance(self.robot, str) else str(self.model.name)

    @property
    def input_kind(self) -> str:  # type: ignore[override]  # a property where Plant has a ClassVar
        return self.input

    @property
    def n_input(self) -> int:  # type: ignore[override]  # a property where Plant has a ClassVar
        return {"body_twist": 6, "pose_rate": 8}.get(self.input, self.model.n_joints)

    @property
    def n_state(self) -> int:
        return self.model.n_joints

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(f"theta{i + 1}" for i in range(self.model.n_joints))

    def with_input(self, kind: str) -> ManipulatorKinematics:
        if kind not in MANIPULATOR_INPUTS:
            raise ValueError(f"the manipulator plant takes one of {list(MANIPULATOR_INPUTS)}, not {kind}")
        return ManipulatorKinematics(self.robot, self.damping, kind, self.clamp_joints, self.joint_limits)

    @property
    def lower_joint_limits(self) -> NDArray[np.float64]:
        """``(n,)``: the lower position limits in force (the model's, or ``-inf`` with ``joint_limits='none'``)."""
        n = self.model.n_joints
        return np.full(n, -np.inf) if self.joint_limits == "none" else np.asarray(self.model.lower_joint_limits)

    @property
    def upper_joint_limits(self) -> NDArray[np.float64]:
        """``(n,)``: the upper position limits in force (the model's, or ``+inf`` with ``joint_limits='none'``)."""
        n = self.model.n_joints
        return np.full(n, np.inf) if self.joint_limits == "none" else np.asarray(self.model.upper_joint_limits)

    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        """``x0 (..., n)`` as float64 if finite and within the position limits in force, else ``ValueError``.

        A start outside the limits is refused (one line naming the joint, its value and the limits, in
        radians): the usual cause is joints given in degrees. During a run the joints may leave the
        limits (a kinematic model does not stop them): a scenario run then warns ``JointLimitWarning``.
        """
        theta = self.model.check_joints(x0, name).astype(np.float64)
        if theta.ndim == 0 or theta.shape[-1] != self.model.n_joints:
            raise ValueError(f"Expected {name} to have shape (..., {self.model.n_joints}), got {theta.shape}")
        lo, hi = self.lower_joint_limits, self.upper_joint_limits
        out = (theta < lo) | (theta > hi)
        if np.any(out):
            i = int(np.argmax(np.any(out.reshape(-1, out.shape[-1]), axis=0)))
            bad = float(theta.reshape(-1, out.shape[-1])[np.argmax(out.reshape(-1, out.shape[-1])[:, i]), i])
            raise ValueError(
                f"Expected {name} within the {self.model.name}'s joint limits (rad), got theta{i + 1} = {bad:.6g} "
                f"outside [{lo[i]:.6g}, {hi[i]:.6g}]; joints are in radians, not degrees "
                "(joint_limits='none' runs the model without limits)"
            )
        return theta

    def _kinematics(self, x: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``fkm_and_pose_jacobian(x)``, remembered for the last ``x`` (a sample asks for it twice: the
        output, then the step). The cache holds copies and is exact: the same ``x`` bit for bit."""
        xa = np.asarray(x, dtype=np.float64)
        last = self._last
        if last and last[0].shape == xa.shape and np.array_equal(last[0], xa):
            return last[1], last[2]
        x_m, J = self.model.fkm_and_pose_jacobian(xa)
        last[:] = [xa.copy(), x_m, J]
        return x_m, J

    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        return self._kinematics(x)[0]

    def output(self, x: RealArrayLike, ref: ReferenceSample) -> NDArray[np.float64]:
        return pose_error(ref.x_d, self._kinematics(x)[0])

    def joint_rates(self, x: RealArrayLike, u: RealArrayLike) -> NDArray[np.float64]:
        """``theta_dot (..., n)`` that input ``u`` commands at joints ``x``."""
        if self.input == "joint_velocities":
            return np.asarray(u, dtype=np.float64)
        x_m, J = self._kinematics(x)
        Jp = damped_pseudoinverse(J, self.damping)
        if self.input == "pose_rate":
            return _apply(Jp, np.asarray(u, dtype=np.float64))
        return _apply(Jp, 0.5 * _apply(hamiplus8(x_m), pure_from_vec6(u)))

    def realized_twist(self, x: RealArrayLike, u: RealArrayLike) -> NDArray[np.float64]:
        """The end-effector body twist vec6 ``(..., 6)`` the joint rates of ``u`` produce: ``2 x_m^* J theta_dot``."""
        x_m, J = self._kinematics(x)
        w = 2.0 * mul(conj(x_m), _apply(J, self.joint_rates(x, u)))
        return w[..., [1, 2, 3, 5, 6, 7]]

    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        x_next = x + period * self.joint_rates(x, u)
        if self.clamp_joints:
            return np.clip(x_next, self.lower_joint_limits, self.upper_joint_limits)
        return x_next

    def limit_violations(self, x: RealArrayLike) -> NDArray[np.bool_]:
        """``(...,)``: whether joints ``x (..., n)`` are outside the position limits in force."""
        xa = np.asarray(x, dtype=np.float64)
        return np.any((xa < self.lower_joint_limits) | (xa > self.upper_joint_limits), axis=-1)

    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        return self.joint_rates(x, u)
