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
A scenario file starts an arm at its joints (``initial_joints``: angles or ``"random"``) or
at a pose reached by inverse kinematics, and gives its desired pose (``desired_pose``, or
``"negated_initial"``) unless it has a ``[reference]``: the scenario schema both arms declare
(:data:`JOINT_START_KEYS`, :func:`check_joint_start`, :func:`joint_start_state`); their runs
save their joints, end-effector and desired poses (:data:`ARM_SERIES`, :func:`arm_series`)
and report their joint and end-effector motion (:func:`arm_metrics`). See ``docs/conventions.md``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import conj, hamiplus8, mul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.params import FileFail, _shown, param, schema
from dqhybrid.robots.protocol import ROBOTS, Manipulator
from dqhybrid.systems import PLANTS, Plant, pose_error
from dqhybrid.systems.plant import DQ_NAMES, POSE_START_KEYS, RunWarning, pure_from_vec6, start_vector
from dqhybrid.systems.reference import Reference, ReferenceSample

if TYPE_CHECKING:
    from dqhybrid.systems.solution import Solution

__all__ = [
    "ManipulatorKinematics",
    "damped_pseudoinverse",
    "MANIPULATOR_INPUTS",
    "JOINT_LIMIT_MODES",
    "JOINT_START_KEYS",
    "ARM_SERIES",
    "JointLimitWarning",
    "check_joint_start",
    "joint_start_state",
    "arm_series",
    "arm_metrics",
]

#: The inputs a kinematic manipulator takes.
MANIPULATOR_INPUTS = ("body_twist", "pose_rate", "joint_velocities")

#: ``joint_limits`` of :class:`ManipulatorKinematics`: the robot model's position limits, or none.
JOINT_LIMIT_MODES = ("robot", "none")


class JointLimitWarning(RunWarning):
    """A manipulator's joints left the robot's position limits (``clamp_joints`` holds them within)."""


#: The ``[plant]`` keys of an arm's start: the pose keys (an ``initial_pose`` is reached by inverse
#: kinematics), ``initial_joints`` (angles, rad, or ``"random"``: drawn from the seed), ``desired_pose``
#: (8 numbers, or ``"negated_initial"``: ``-x_m(0)``) and ``desired_offset_angle`` (rad, in
#: ``[0, 2 pi]``: ``x_d = -x_m(0) exp(1/2 angle i)``, only with ``"negated_initial"``).
JOINT_START_KEYS = POSE_START_KEYS + ("initial_joints", "desired_pose", "desired_offset_angle")

_POSE_META = {"names": list(DQ_NAMES), "units": ["1"] * 4 + ["m"] * 4}

#: The series an arm's run saves (:attr:`dqhybrid.systems.Plant.series`).
ARM_SERIES: Mapping[str, Mapping[str, Any]] = {
    # joints i = 1..n: names theta1, ... (filled in for the run's n when the files are written)
    "theta": {"prefix": "theta", "unit": "rad", "doc": "a manipulator's joints (N, n)"},
    "x_m": {**_POSE_META, "doc": "a manipulator's end-effector pose (N, 8)"},
    "x_d": {**_POSE_META, "doc": "its desired pose: (8,), or (N, 8) if moving"},
}


def check_joint_start(
    start: Mapping[str, Any],
    fail: FileFail,
    *,
    reference: bool,
    n_joints: int,
    check_joints: Callable[[NDArray[np.float64]], None],
) -> dict[str, Any]:
    """An arm's start keys (:data:`JOINT_START_KEYS`) checked: ``{key: value}``.

    ``initial_joints`` is ``n_joints`` numbers that ``check_joints`` accepts (it raises ``ValueError``
    with the reason, shown after ``expected``) or ``"random"``; it or ``initial_pose`` is required;
    ``desired_pose`` is required unless the file has a ``[reference]`` (``reference``; the scenario
    parser refuses both); ``desired_offset_angle`` only with ``desired_pose = "negated_initial"``.
    """
    out = dict(start)
    if "initial_joints" in start:
        v = start["initial_joints"]
        if v != "random":
            joints = start_vector(fail, "plant.initial_joints", v, n_joints)
            try:
                check_joints(np.array(joints))
            except ValueError as exc:
                fail("plant.initial_joints", v, str(exc))
            out["initial_joints"] = joints
    if "initial_joints" not in start and "initial_pose" not in start:
        fail("plant.initial_joints", None, f'{n_joints} joint angles (rad), "random", or plant.initial_pose')
    if "desired_pose" not in start and not reference:
        fail("plant.desired_pose", None, '8 numbers or "negated_initial" (missing)')
    a = start.get("desired_offset_angle", 0.0)
    if isinstance(a, bool) or not isinstance(a, (int, float)):
        fail("plant.desired_offset_angle", a, "a number")
    if not np.isfinite(a):
        fail("plant.desired_offset_angle", a, "a finite number")
    # [0, 2 pi], not [0, pi]: on the double cover a turn beyond pi gives the other sign of the error
    # (the shipped torque_noise_* scenarios turn by 3.2416 rad to start at eta_e = +0.05); 30 is a
    # mistake of unit (degrees), refused
    if not 0 <= a <= 2 * np.pi:
        fail("plant.desired_offset_angle", a, "an angle in [0, 2 pi] in radians (not degrees)")
    if "desired_offset_angle" in start and start.get("desired_pose") != "negated_initial":
        fail(
            "plant.desired_offset_angle",
            a,
            'nothing here: it turns only desired_pose = "negated_initial" (give the turned pose '
            "as desired_pose instead)",
        )
    out["desired_offset_angle"] = float(a)
    return out


def joint_start_state(
    start: Mapping[str, Any],
    rng: np.random.Generator,
    *,
    model: Manipulator,
    draw: Callable[[np.random.Generator], NDArray[np.float64]],
    state_of: Callable[[NDArray[np.float64]], NDArray[np.float64]],
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """An arm's initial state: ``state_of(theta)`` of its start's joints, and facts about them.

    The joints are ``initial_joints``, ``draw(rng)`` (``"random"``), or joints reaching ``initial_pose`` by :func:`dqhybrid.robots.inverse_kinematics` (``info`` gives its
    residual). ``state_of`` raises ``ValueError`` for joints the arm refuses; the message then
    says where they came from.
    """
    from dqhybrid.robots.ik import inverse_kinematics

    info: dict[str, Any] = {}
    given = start.get("initial_joints")
    if isinstance(given, tuple):
        theta = np.array(given)
    elif given == "random":
        theta = draw(rng)
    else:
        theta, res = inverse_kinematics(model, np.array(start["initial_pose"]), rng)
        info["inverse_kinematics_residual"] = res
    try:
        x0 = state_of(theta)
    except ValueError as exc:
        how = "plant.initial_joints" if given is not None else "inverse kinematics of plant.initial_pose"
        raise ValueError(f"{how}: {exc}") from None
    info["initial_joints"] = x0.tolist()
    return x0, info


def arm_series(solution: Solution, reference: Reference, n_joints: int) -> dict[str, NDArray[Any]]:
    """An arm's :data:`ARM_SERIES`: its joints (the state's first ``n_joints``), end-effector and desired poses."""
    theta = np.asarray(solution.x)[:, :n_joints]
    x_d = reference.x_d(0.0)
    if not reference.constant:  # a moving reference: x_d at every sample
        x_d = np.stack([reference.x_d(float(t)) for t in np.asarray(solution.t)])
    return {"theta": theta, "x_m": np.asarray(solution.pose), "x_d": x_d}


def arm_metrics(
    series: Mapping[str, NDArray[Any]], solution: Solution, limit_violations: NDArray[np.bool_], hint: str
) -> dict[str, Any]:
    """An arm's joint and end-effector motion (``metrics.json``); :class:`JointLimitWarning` (ending
    with ``hint``) where ``limit_violations`` ``(N,)`` says its joints left the limits."""
    from dqhybrid.algebra import conj, mul
    from dqhybrid.analysis.metrics import rotation_angle_error, translation_error

    theta, x_m = np.asarray(series["theta"]), np.asarray(series["x_m"])
    outside = np.asarray(limit_violations)
    m: dict[str, Any] = {"joint_limit_violations": int(np.sum(outside))}
    if outside.any():
        warnings.warn(
            f"the joints are outside the robot's limits at {int(np.sum(outside))} of "
            f"{len(outside)} samples (first at t = {float(solution.t[int(np.argmax(outside))]):g} s); " + hint,
            JointLimitWarning,
            stacklevel=2,
        )
    m["joint_travel"] = float(np.sum(np.abs(np.diff(theta, axis=0))))
    m["max_joint_excursion"] = float(np.max(np.abs(theta - theta[0])))
    # the end effector's own motion, from consecutive poses (not from the commanded twist)
    rel = mul(conj(x_m[:-1]), x_m[1:])
    step = rotation_angle_error(rel)
    m["ee_rotation_travelled"] = float(np.sum(step))
    m["ee_max_step_rotation"] = float(np.max(step)) if step.size else 0.0
    m["ee_translation_travelled"] = float(np.sum(translation_error(rel)))
    return m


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
    # what a run of it is (see dqhybrid.systems.plant): an arm's start, series and figures; the paper's
    # kinematic V of the end effector's pose error applies (the joint rates realise the law's twist)
    scenario_keys: ClassVar[tuple[str, ...]] = JOINT_START_KEYS
    pose_start: ClassVar[bool] = False
    series: ClassVar[Mapping[str, Mapping[str, Any]]] = ARM_SERIES
    lyapunov_monitor: ClassVar[str | None] = "pose_error"
    figures: ClassVar[tuple[str, ...]] = ("pose", "snapshots")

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

    # ------------------------------------------------------------------ a run of it
    def check_start(self, start: Mapping[str, Any], fail: FileFail, *, reference: bool) -> dict[str, Any]:
        """:func:`check_joint_start`, the joints within the position limits in force (degrees are refused)."""

        def check(joints: NDArray[np.float64]) -> None:
            try:
                self.check_state(joints, "joints")
            except ValueError as exc:
                raise ValueError(str(exc).removeprefix("Expected ")) from None

        return check_joint_start(start, fail, reference=reference, n_joints=self.n_state, check_joints=check)

    def start_state(
        self, start: Mapping[str, Any], rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """:func:`joint_start_state`: the joints themselves, within the limits in force (inverse
        kinematics does not enforce them); random joints uniform in ``[-pi, pi)`` and the limits."""

        def draw(rng: np.random.Generator) -> NDArray[np.float64]:
            lo, hi = self.lower_joint_limits, self.upper_joint_limits
            if np.all(np.isinf(lo)) and np.all(np.isinf(hi)):  # no limits: [-pi, pi) (the paper's experiment 5)
                return rng.uniform(-np.pi, np.pi, self.n_state)
            return rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi))  # within the limits as well

        return joint_start_state(
            start, rng, model=self.model, draw=draw, state_of=lambda q: self.check_state(q, "the initial joints")
        )

    def start_varies(self, start: Mapping[str, Any]) -> bool:
        """Joints drawn at random (``initial_joints = "random"``)."""
        return start.get("initial_joints") == "random"

    def applied_twist(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The commanded body twist, or the one the joint rates produce (one configuration at a time, as
        they were applied: :meth:`realized_twist`)."""
        if self.input == "body_twist":
            return np.asarray(u, dtype=np.float64)
        return np.stack([self.realized_twist(xk, uk) for xk, uk in zip(x, u)])

    def run_series(self, solution: Solution, reference: Reference) -> dict[str, NDArray[Any]]:
        """:func:`arm_series`."""
        return arm_series(solution, reference, self.n_state)

    def run_metrics(self, solution: Solution, series: Mapping[str, NDArray[Any]]) -> dict[str, Any]:
        """:func:`arm_metrics` (the joints may leave the limits: a kinematic model does not stop them)."""
        outside = self.limit_violations(series["theta"])
        return arm_metrics(series, solution, outside, "plant.clamp_joints = true holds them within")
