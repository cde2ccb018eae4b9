"""Closed-loop metrics: switching (chattering), convergence, unwinding, effort (layer 2).

See ``docs/conventions.md`` and :mod:`dqhybrid.analysis.metrics` for the definitions.
"""

from dqhybrid.analysis.metrics import (
    chattering_windows,
    convergence_time,
    equilibrium_reached,
    metrics,
    rotation_angle_error,
    translation_error,
)
from dqhybrid.control.lyapunov import lyapunov, lyapunov_monitor, lyapunov_rate

__all__ = [
    "chattering_windows",
    "convergence_time",
    "equilibrium_reached",
    "lyapunov",
    "lyapunov_monitor",
    "lyapunov_rate",
    "metrics",
    "rotation_angle_error",
    "translation_error",
]
