"""Pose controllers, measurement models and the Lyapunov function (layer 2).

:class:`Controller` and :class:`MeasurementModel` are two of the protocols of
:mod:`dqhybrid.systems`; :data:`CONTROLLERS` and :data:`MEASUREMENTS` register
them by the ``kind`` scenario and sweep files use; :class:`Stepper` runs a law one sample per
call, compiled, from a robot's real-time loop (``docs/realtime.md``). See ``docs/conventions.md``
and ``docs/architecture.md``.
"""

from dqhybrid.control.controllers import (
    CONTROLLERS,
    OUTPUT_KINDS,
    Continuous,
    ContinuousLog,
    Controller,
    Discontinuous,
    HybridAttitude,
    HybridHysteresis,
    RigidBodyLaw,
    ShortestPath,
)
from dqhybrid.control.noise import (
    MEASUREMENTS,
    AdversarialTrap,
    EtaGaussian,
    EtaSinusoid,
    ManifoldGaussian,
    MeasurementModel,
    MSTQuaternion,
    NoNoise,
    NormalizedRandom,
    OrnsteinUhlenbeckEta,
    Sensors,
    TwistGaussian,
)
from dqhybrid.control.stepper import Stepper
from dqhybrid.control.wrench import (
    ConstantWrench,
    FilipeTsiotras,
    HybridPoseWrench,
    MayhewSanfeliceTeel,
    WrenchLaw,
)

__all__ = [
    "Controller",
    "RigidBodyLaw",
    "OUTPUT_KINDS",
    "CONTROLLERS",
    "HybridHysteresis",
    "HybridAttitude",
    "Discontinuous",
    "ShortestPath",
    "Continuous",
    "ContinuousLog",
    "WrenchLaw",
    "ConstantWrench",
    "MayhewSanfeliceTeel",
    "HybridPoseWrench",
    "FilipeTsiotras",
    "MeasurementModel",
    "MEASUREMENTS",
    "NoNoise",
    "EtaGaussian",
    "ManifoldGaussian",
    "NormalizedRandom",
    "OrnsteinUhlenbeckEta",
    "AdversarialTrap",
    "EtaSinusoid",
    "TwistGaussian",
    "MSTQuaternion",
    "Sensors",
    "Stepper",
]
