"""Pose controllers, measurement models and the Lyapunov function (layer 2).

See ``docs/conventions.md``.
"""

from dqhybrid.control.controllers import (
    CONTROLLERS,
    Continuous,
    ContinuousLog,
    Controller,
    Discontinuous,
    HybridAttitude,
    HybridHysteresis,
)
from dqhybrid.control.noise import (
    MEASUREMENTS,
    AdversarialTrap,
    EtaGaussian,
    EtaSinusoid,
    ManifoldGaussian,
    MeasurementModel,
    NoNoise,
    NormalizedRandom,
    OrnsteinUhlenbeckEta,
)
from dqhybrid.hybrid.sampled import RigidBody

__all__ = [name for name in dir() if not name.startswith("_")]
