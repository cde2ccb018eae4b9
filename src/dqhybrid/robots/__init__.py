"""Serial manipulators in unit dual quaternions (layer 3: above control).

:class:`SerialManipulator` gives batched forward kinematics ``fkm`` and the
pose Jacobian ``pose_jacobian`` (DQ Robotics' ``vec8(x_dot) = J theta_dot``)
from a standard or modified DH table; :mod:`dqhybrid.robots.models` holds the
Comau SMART SiX of the paper and two other arms from DQ Robotics' published
models. See ``docs/conventions.md``.
"""

from dqhybrid.robots.control import (
    ManipulatorRun,
    PseudoinverseControl,
    damped_pseudoinverse,
    manipulator_metrics,
    simulate_manipulator,
)
from dqhybrid.robots.models import comau_smart_six, franka_panda, kuka_lwr4
from dqhybrid.robots.serial import PARALLEL_MIN_BATCH, PRISMATIC, REVOLUTE, SerialManipulator

__all__ = [
    "SerialManipulator",
    "REVOLUTE",
    "PRISMATIC",
    "PARALLEL_MIN_BATCH",
    "comau_smart_six",
    "kuka_lwr4",
    "franka_panda",
    "PseudoinverseControl",
    "ManipulatorRun",
    "damped_pseudoinverse",
    "simulate_manipulator",
    "manipulator_metrics",
]
