"""Closed loops of a plant, a controller, a measurement model and a reference (layer 2.5).

The four protocols every component follows -- :class:`Plant` (here),
:class:`Controller` and :class:`MeasurementModel` (defined in
:mod:`dqhybrid.control`, re-exported here), :class:`Reference` (here) --,
the plant of the paper (:class:`RigidBodyKinematics`), the torque-driven
rigid body of the dynamic level (:class:`RigidBodyDynamics`), the references
(:class:`ConstantPose`, :class:`ScrewMotion`, :class:`Waypoints`,
:class:`SampledTrajectory`), the composable blocks (:class:`ActuatorLag`,
:class:`InputDelay`, :class:`Saturation`, :class:`MeasurementDelay`), one :func:`simulate`
with its option objects (:class:`SaveAt`, :class:`SolverOptions`, :class:`Convergence`,
:class:`Execution`) and its :class:`Solution`, and the backends that run it (numpy, compiled,
hosted, continuous time) behind one :class:`Backend` protocol. See ``docs/conventions.md`` and
``docs/architecture.md``.
"""

from dqhybrid.control.controllers import Controller
from dqhybrid.control.noise import MeasurementModel
from dqhybrid.systems._continuous import closed_loop_system
from dqhybrid.systems.backend import Backend
from dqhybrid.systems.dynamics import RigidBodyDynamics, dual_inertia_acceleration
from dqhybrid.systems.options import Convergence, Execution, SaveAt, SolverOptions
from dqhybrid.systems.plant import PLANTS, Plant, RigidBodyKinematics, rigid_body_step
from dqhybrid.systems.reference import REFERENCES, ConstantPose, Reference, ReferenceSample, pose_error
from dqhybrid.systems.simulate import (
    CompiledBackendUnavailable,
    MissingFeedforwardWarning,
    check_period_horizon,
    simulate,
)
from dqhybrid.systems.solution import Solution, Summary
from dqhybrid.systems.trajectories import SampledTrajectory, ScrewMotion, Waypoints

__all__ = [
    "Plant",
    "Controller",
    "MeasurementModel",
    "Reference",
    "ReferenceSample",
    "RigidBodyKinematics",
    "RigidBodyDynamics",
    "dual_inertia_acceleration",
    "ConstantPose",
    "ScrewMotion",
    "Waypoints",
    "SampledTrajectory",
    "ActuatorLag",
    "InputDelay",
    "Saturation",
    "MeasurementDelay",
    "PLANTS",
    "REFERENCES",
    "simulate",
    "SaveAt",
    "SolverOptions",
    "Convergence",
    "Execution",
    "Backend",
    "closed_loop_system",
    "Solution",
    "Summary",
    "CompiledBackendUnavailable",
    "MissingFeedforwardWarning",
    "pose_error",
    "rigid_body_step",
    "check_period_horizon",
]

# registered after the components they wrap (their order in the registries and the docs' tables)
from dqhybrid.systems.blocks import ActuatorLag, InputDelay, MeasurementDelay, Saturation  # noqa: E402
