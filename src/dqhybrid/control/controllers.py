r"""Pose controllers on the unit dual quaternions.

A controller maps a *measured* pose error ``y`` (a unit dual quaternion, or a
perturbed one, ``(..., 8)``) and its memory ``m`` (``(...)`` floats, e.g. the
hysteresis state ``h``) to a body twist ``w`` (a pure dual quaternion
``(..., 8)``) for the error kinematics ``q_e' = 1/2 q_e w`` (the paper's eq.
``DQ_kinematics``). Its flow and jump sets are given as margins (``>= 0``
inside), so the same object drives the continuous-time hybrid solver and the
sampled-data loop (where :meth:`Controller.update` applies the jump map at
each sample).

The per-component formulas live in :mod:`dqhybrid.control._laws` and are
shared with the compiled Monte Carlo kernel. See ``docs/conventions.md``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dqhybrid.algebra._validation import as_dq
from dqhybrid.control import _laws as L
from dqhybrid.params import Component, Registry, param

__all__ = [
    "Controller",
    "HybridHysteresis",
    "Discontinuous",
    "Continuous",
    "ContinuousLog",
    "HybridAttitude",
    "CONTROLLERS",
]


def _components(y):
    return tuple(y[..., i] for i in range(8))


def _pure(w6):
    w = np.broadcast_arrays(*w6)
    z = np.zeros(w[0].shape)
    return np.stack([z, w[0], w[1], w[2], z, w[3], w[4], w[5]], axis=-1)


#: Controllers by their ``kind`` (the name in scenario and sweep files).
CONTROLLERS = Registry("controller")

#: The gain declarations shared by the laws (``1/s``: the laws are rates).
_GAIN = {"gt": 0, "unit": "1/s", "noun": "a gain"}
_DELTA_DOC = "hysteresis width delta of the jump set h eta <= -delta"
_H0_DOC = "initial memory h; none: sgn(eta) of the first measurement"


class Controller(Component, ABC):
    """Abstract pose controller (see the module docstring for the interface).

    Subclasses are frozen dataclasses and final; their parameters are declared
    with :func:`dqhybrid.params.param` and checked on construction.
    """

    #: Identifier used in scenario files and by the compiled kernel.
    kind: ClassVar[str]
    law_id: ClassVar[int]

    @abstractmethod
    def twist(self, y, m):
        """Body twist ``(..., 8)`` (pure dual quaternion) for measurement ``y`` and memory ``m``."""

    def flow_margin(self, y, m):
        """Flow-set margin ``(...)``, ``>= 0`` where the controller may flow. Default: always."""
        y = as_dq(y, "y")
        return np.ones(np.broadcast_shapes(y.shape[:-1], np.shape(m)))

    def jump_margin(self, y, m):
        """Jump-set margin ``(...)``, ``>= 0`` where the memory must jump. Default: never."""
        y = as_dq(y, "y")
        return -np.ones(np.broadcast_shapes(y.shape[:-1], np.shape(m)))

    def jump(self, y, m):
        """Memory after a jump. Default: unchanged."""
        return np.asarray(m, dtype=np.float64) + 0.0 * as_dq(y, "y")[..., 0]

    def update(self, y, m):
        """Memory after a sample of the sampled-data loop: the jump map where in D."""
        return np.asarray(m, dtype=np.float64) + 0.0 * as_dq(y, "y")[..., 0]

    def initial_memory(self, y, h0=None):
        """Memory ``(...)`` at the first sample; ``h0`` overrides where meaningful."""
        y = as_dq(y, "y")
        return np.ones(y.shape[:-1])



@CONTROLLERS.register
@dataclass(frozen=True)
class HybridHysteresis(Controller):
    r"""The paper's hybrid hysteresis pose controller.

    Eq. ``hybrid control law - twist`` and ``hysteresis_parameter_def``::

        w = -k1 h mu - e k2 eta mu'
        h' = 0           while h eta >= -delta   (flow set C)
        h+ in sgn(eta)   when  h eta <= -delta   (jump set D)

    Parameters
    ----------
    k1, k2 : float
        Positive gains on the rotation and translation parts.
    delta : float
        Hysteresis width in ``(0, 1)``.

    Examples
    --------
    >>> c = HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)
    >>> c.update([-0.5, 0.866, 0, 0, 0, 0, 0, 0], 1.0)  # h eta = -0.5 <= -0.3: jump
    array(-1.)
    """

    k1: float = param(doc="gain on the rotation part (the paper's k1)", **_GAIN)
    k2: float = param(doc="gain on the translation part (the paper's k2)", **_GAIN)
    delta: float = param(gt=0, lt=1, doc=_DELTA_DOC)
    h0: int | None = param(None, kind="choice", choices=(-1, 1), doc=_H0_DOC)

    kind: ClassVar[str] = "hybrid"
    shorthands: ClassVar[dict] = {"k": ("k1", "k2")}
    law_id: ClassVar[int] = L.LAW_HYBRID

    def twist(self, y, m):
        y = as_dq(y, "y")
        return _pure(L.hybrid_twist(*_components(y), np.asarray(m, dtype=np.float64), self.k1, self.k2))

    def flow_margin(self, y, m):
        return L.hysteresis_flow_margin(as_dq(y, "y")[..., 0], np.asarray(m, dtype=np.float64), self.delta)

    def jump_margin(self, y, m):
        return L.hysteresis_jump_margin(as_dq(y, "y")[..., 0], np.asarray(m, dtype=np.float64), self.delta)

    def jump(self, y, m):
        eta = as_dq(y, "y")[..., 0]
        return L.sgn_bar(eta) + 0.0 * np.asarray(m, dtype=np.float64)

    def update(self, y, m):
        return L.hysteresis_update(as_dq(y, "y")[..., 0], np.asarray(m, dtype=np.float64), self.delta)

    def initial_memory(self, y, h0=None):
        y = as_dq(y, "y")
        h0 = self.h0 if h0 is None else h0
        if h0 is None:
            return L.sgn_bar(y[..., 0])
        h0 = np.asarray(h0, dtype=np.float64)
        if not np.all(np.abs(h0) == 1.0):
            raise ValueError(f"Expected h0 in {{-1, 1}}, got {h0!r}")
        return np.broadcast_to(h0, y.shape[:-1]).copy()


@CONTROLLERS.register
@dataclass(frozen=True)
class HybridAttitude(Controller):
    r"""Mayhew, Sanfelice and Teel (2011) hybrid kinematic attitude law.

    ``w = -k h mu`` with the same hysteresis on ``h eta`` as
    :class:`HybridHysteresis`; the translation is not controlled (``w_d = 0``).
    The paper's law generalises this one to the full pose.
    """

    k: float = param(doc="gain on the rotation part", **_GAIN)
    delta: float = param(gt=0, lt=1, doc=_DELTA_DOC)
    h0: int | None = param(None, kind="choice", choices=(-1, 1), doc=_H0_DOC)

    kind: ClassVar[str] = "hybrid_attitude"
    law_id: ClassVar[int] = L.LAW_HYBRID_ATTITUDE

    def twist(self, y, m):
        y = as_dq(y, "y")
        return _pure(L.attitude_twist(*_components(y), np.asarray(m, dtype=np.float64), self.k))

    flow_margin = HybridHysteresis.flow_margin
    jump_margin = HybridHysteresis.jump_margin
    jump = HybridHysteresis.jump
    update = HybridHysteresis.update
    initial_memory = HybridHysteresis.initial_memory


@CONTROLLERS.register
@dataclass(frozen=True)
class Discontinuous(Controller):
    r"""The discontinuous law of Han, Wang and Li (eq. ``Han_controller``).

    ``w = -2k[(acos(eta) - pi [eta < 0]) mu/|mu| + e v]``,
    ``v = eta mu' - eta' mu - mu x mu'``. The memory is the branch
    ``b = sgn(eta)`` in use; every change of branch counts as a switch.
    See :func:`dqhybrid.control._laws.discontinuous_twist` for how a measured
    ``eta`` outside ``[-1, 1]`` and ``mu -> 0`` are handled.

    In the continuous-time solver the branch is a memory state with flow set
    ``b eta >= 0`` and jump set ``b eta <= 0``; at ``eta = 0`` exactly the law
    is not well posed (a Filippov sliding point) and the solver's Zeno guard
    reports it.
    """

    k: float = param(doc="gain (the law is -2k [angle mu/|mu| + e v])", **_GAIN)

    kind: ClassVar[str] = "discontinuous"
    law_id: ClassVar[int] = L.LAW_DISCONTINUOUS

    def twist(self, y, m):
        y = as_dq(y, "y")
        return _pure(L.discontinuous_twist(*_components(y), np.asarray(m, dtype=np.float64), self.k))

    def flow_margin(self, y, m):
        return np.asarray(m, dtype=np.float64) * as_dq(y, "y")[..., 0]

    def jump_margin(self, y, m):
        return -np.asarray(m, dtype=np.float64) * as_dq(y, "y")[..., 0]

    def jump(self, y, m):
        eta = as_dq(y, "y")[..., 0]
        m = np.asarray(m, dtype=np.float64)
        return np.where(eta == 0.0, -m, L.sgn_bar(eta))

    def update(self, y, m):
        return L.branch_update(as_dq(y, "y")[..., 0]) + 0.0 * np.asarray(m, dtype=np.float64)

    def initial_memory(self, y, h0=None):
        return L.branch_update(as_dq(y, "y")[..., 0])


@CONTROLLERS.register
@dataclass(frozen=True)
class Continuous(Controller):
    r"""The hybrid law with ``h`` frozen at ``+1`` and no jumps: ``w = -k1 mu - e k2 eta mu'``.

    A continuous feedback that ignores the double cover: from ``eta < 0`` it
    drives the error to ``+1`` the long way round (unwinding).
    """

    k1: float = param(doc="gain on the rotation part", **_GAIN)
    k2: float = param(doc="gain on the translation part", **_GAIN)

    kind: ClassVar[str] = "continuous"
    shorthands: ClassVar[dict] = {"k": ("k1", "k2")}
    law_id: ClassVar[int] = L.LAW_CONTINUOUS

    def twist(self, y, m):
        y = as_dq(y, "y")
        return _pure(L.hybrid_twist(*_components(y), 1.0, self.k1, self.k2))


@CONTROLLERS.register
@dataclass(frozen=True)
class ContinuousLog(Controller):
    r"""``w = -2k log(y)`` with the sign-preserving group logarithm.

    The measurement is renormalised (:func:`dqhybrid.algebra.normalize`) before
    the log. Closed loop: ``q(t) = exp(e^{-kt} log q0)``, the geodesic to
    ``+1``; from ``eta < 0`` it unwinds. Undefined at ``eta = -1`` exactly.
    """

    k: float = param(doc="gain (w = -2k log y)", **_GAIN)

    kind: ClassVar[str] = "continuous_log"
    law_id: ClassVar[int] = L.LAW_CONTINUOUS_LOG

    def twist(self, y, m):
        from dqhybrid.algebra import normalize

        y = normalize(as_dq(y, "y"))
        if np.any((y[..., 0] == -1.0)):
            raise ValueError("ContinuousLog is undefined at eta = -1 exactly (log of -1)")
        w = _pure(L.log_twist(*_components(y), self.k))
        return w + 0.0 * np.asarray(m, dtype=np.float64)[..., None]
