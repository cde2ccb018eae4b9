"""Serial manipulators in unit dual quaternions (layer 3: above control).

:class:`SerialManipulator` gives batched forward kinematics ``fkm`` and the
pose Jacobian ``pose_jacobian`` (DQ Robotics' ``vec8(x_dot) = J theta_dot``)
from a standard or modified DH table; :mod:`dqhybrid.robots.models` holds the
Comau SMART SiX of the paper and two other arms from DQ Robotics' published
models; :mod:`dqhybrid.robots.engines` the Franka Panda as one URDF for Pinocchio
and MuJoCo (Gaz et al.'s dynamics). See ``docs/conventions.md``.

The interface: :class:`Manipulator`
    A runtime-checkable :class:`typing.Protocol` (:mod:`dqhybrid.robots.protocol`):
    ``name``, ``n_joints``, ``lower_joint_limits`` / ``upper_joint_limits``
    (``(n,)``, ``∓inf`` where a joint has none), ``check_joints(theta, name)``,
    ``fkm(theta) -> (..., 8)``, ``pose_jacobian(theta) -> (..., 8, n)``,
    ``fkm_and_pose_jacobian(theta)`` (both), ``chain_poses(theta) -> (..., n + 2, 8)``
    (base, every link, end effector). The plant
    :class:`ManipulatorKinematics` (a manipulator driven at the joint velocities,
    for :func:`dqhybrid.systems.simulate`), :class:`ManipulatorDynamics` (the Panda
    at the torque level: MuJoCo physics, Pinocchio dynamics), :func:`inverse_kinematics`, the plots
    and the experiments need nothing more; :class:`SerialManipulator` satisfies it.

The registry: :data:`ROBOTS`
    A :class:`dqhybrid.params.Registry` of robot factories by name
    (``comau_smart_six``, ``kuka_lwr4``, ``franka_panda``):
    ``ROBOTS["kuka_lwr4"]()`` builds the arm, ``list(ROBOTS)`` lists them.
    Every model registers itself where it is defined, and
    ``tests/robots/test_conformance.py`` runs every registered robot through
    the same checks (protocol, Jacobian against finite differences, batching,
    limits, inverse kinematics).

How to add a robot (two files: ``robots/models.py`` and a test)
    1. In ``src/dqhybrid/robots/models.py``, write its numbers as read-only
       table constants with their source, and a factory returning a
       :class:`SerialManipulator` (or any other :class:`Manipulator`) with a
       docstring. (A model in a module of its own registers when it is
       imported: import it in this ``__init__``.)
    2. Put ``@ROBOTS.register(name="my_arm")`` above the factory. If the
       factory takes parameters, give each a default and declare them once
       with :func:`declare_parameters` below the registration,
       ``@declare_parameters(Param(name="l1", gt=0, unit="m", default=0.7,
       doc="upper arm"), ...)`` (:class:`dqhybrid.params.Param`): calls are
       checked against it, and ``ROBOTS.schema("my_arm")`` and
       ``ROBOTS.markdown()`` document it.
    3. Run ``python -m pytest tests/robots``: the conformance suite
       (``tests/robots/test_conformance.py``) picks the new robot up by its
       registration. Add a test of a known pose of the real arm to
       ``tests/robots/test_models.py``: the suite checks consistency, not the
       numbers.
"""

from dqhybrid.robots.control import PseudoinverseControl, damped_pseudoinverse, manipulator_metrics
from dqhybrid.robots.engines import URDF_MODELS, mujoco_model, pinocchio_model, urdf_path
from dqhybrid.robots.ik import inverse_kinematics
from dqhybrid.robots.models import comau_smart_six, franka_panda, kuka_lwr4
from dqhybrid.robots.plant import JOINT_LIMIT_MODES, MANIPULATOR_INPUTS, ManipulatorKinematics
from dqhybrid.robots.protocol import ROBOTS, Manipulator, declare_parameters
from dqhybrid.robots.serial import PARALLEL_MIN_BATCH, PRISMATIC, REVOLUTE, SerialManipulator
from dqhybrid.robots.torque import NEUTRAL_POSTURES, TORQUE_INPUTS, ManipulatorDynamics

__all__ = [
    "Manipulator",
    "ROBOTS",
    "declare_parameters",
    "SerialManipulator",
    "REVOLUTE",
    "PRISMATIC",
    "PARALLEL_MIN_BATCH",
    "comau_smart_six",
    "kuka_lwr4",
    "franka_panda",
    "inverse_kinematics",
    "PseudoinverseControl",
    "damped_pseudoinverse",
    "manipulator_metrics",
    "ManipulatorKinematics",
    "MANIPULATOR_INPUTS",
    "JOINT_LIMIT_MODES",
    "URDF_MODELS",
    "urdf_path",
    "pinocchio_model",
    "mujoco_model",
    "ManipulatorDynamics",
    "TORQUE_INPUTS",
    "NEUTRAL_POSTURES",
]
