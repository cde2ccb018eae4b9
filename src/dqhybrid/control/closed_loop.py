r"""Closed loops of a plant, a controller and a measurement model.

:func:`closed_loop_system` builds the continuous-time hybrid system of the
paper's eq. ``hybrid sets`` (for the hybrid law) — state ``[q (8), m (1)]``,
flow map ``(1/2 q w(y, m), 0)``, flow/jump sets from the controller's margins
evaluated at the measurement ``y`` — for :func:`dqhybrid.hybrid.simulate`.
Only deterministic measurement models (``n_normals == 0``, e.g.
:class:`~dqhybrid.control.noise.EtaSinusoid` or
:class:`~dqhybrid.control.noise.AdversarialTrap`) fit a continuous-time ODE.

:func:`simulate_closed_loop` runs the *sampled-data* loop
(:func:`dqhybrid.hybrid.sampled.simulate_sampled`) with the same objects.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra import normalize
from dqhybrid.control.noise import NoNoise
from dqhybrid.hybrid import HybridSystem
from dqhybrid.hybrid.sampled import simulate_sampled

__all__ = ["closed_loop_system", "simulate_closed_loop", "initial_state"]


def initial_state(controller, q0, h0=None, measurement=None):
    """The hybrid system's state ``[q0, m0]`` (9,) with the controller's initial memory."""
    measurement = NoNoise() if measurement is None else measurement
    q0 = np.asarray(q0, dtype=np.float64)
    y, _ = measurement.measure(0.0, q0)
    m0 = float(np.asarray(controller.initial_memory(0.0, y))[..., 0]) if h0 is None else float(h0)
    return np.concatenate([q0, [m0]])


def closed_loop_system(controller, measurement=None, *, project=True):
    """The rigid-body closed loop as a :class:`~dqhybrid.hybrid.HybridSystem` (state ``(9,)``).

    Parameters
    ----------
    controller : Controller
    measurement : MeasurementModel, optional
        Deterministic only; default: the true error.
    project : bool
        If True, accepted flow steps are projected back onto the unit dual
        quaternions (:func:`dqhybrid.algebra.normalize`), removing the
        integrator's drift.
    """
    measurement = NoNoise() if measurement is None else measurement
    if getattr(measurement, "n_normals", 0):
        raise ValueError(
            f"closed_loop_system needs a deterministic measurement model, got {type(measurement).__name__} "
            "(stochastic noise belongs to the sampled-data loop: simulate_closed_loop)"
        )

    def measured(t, s):
        y, _ = measurement.measure(t, s[:8])
        return y

    def flow_map(t, j, s):
        y = measured(t, s)
        w = controller.twist(y, s[8])  # the law itself (pure dual quaternion (8,))
        # The unvalidated kernel: this runs at every stage of every ODE step.
        out = np.empty(9)
        out[:8] = K.dqmul(*s[:8], *w)
        out[:8] *= 0.5
        out[8] = 0.0
        return out

    def jump_map(t, j, s):
        y = measured(t, s)
        return np.concatenate([s[:8], [float(controller.jump(t, y, s[8:9])[..., 0])]])

    def flow_set(t, j, s):
        return float(controller.flow_margin(t, measured(t, s), s[8:9]))

    def jump_set(t, j, s):
        return float(controller.jump_margin(t, measured(t, s), s[8:9]))

    def proj(s):
        return np.concatenate([normalize(s[:8]), s[8:]])

    return HybridSystem(
        flow_map=flow_map,
        jump_map=jump_map,
        flow_set=flow_set,
        jump_set=jump_set,
        state_size=9,
        project=proj if project else None,
        name=f"rigid body + {type(controller).__name__}",
    )


def simulate_closed_loop(controller, x0, horizon, period, *, measurement=None, rng=None, h0=None):
    """The sampled-data rigid-body loop; see :func:`dqhybrid.hybrid.sampled.simulate_sampled`."""
    return simulate_sampled(controller, x0, horizon, period, measurement=measurement, rng=rng, h0=h0)
