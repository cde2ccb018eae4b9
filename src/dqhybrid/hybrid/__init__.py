"""Hybrid-system simulation in the HyEQ vocabulary (layer 1, above ``algebra``).

A :class:`HybridSystem` ``(C, F, D, G)`` has a flow map, a jump map and flow/jump
sets given by margins (``>= 0`` inside), all with the callback signature
``(t, j, x)``. :func:`simulate` computes a :class:`HybridArc` (samples
``(t, j, x)`` on a hybrid time domain with a :class:`TerminationCause`),
resolving ``C \\cap D`` by a :class:`Priority`; :func:`check_hybrid_arc`
validates an arc against its system. Closed loops of plants and controllers,
sampled or in continuous time, are built on it in :mod:`dqhybrid.systems`.
See ``docs/conventions.md``.
"""

from dqhybrid.hybrid.arc import HybridArc, TerminationCause
from dqhybrid.hybrid.solver import simulate
from dqhybrid.hybrid.system import HybridSystem, Priority
from dqhybrid.hybrid.validate import HybridArcError, check_hybrid_arc

__all__ = [
    "HybridSystem",
    "Priority",
    "simulate",
    "HybridArc",
    "TerminationCause",
    "check_hybrid_arc",
    "HybridArcError",
]
