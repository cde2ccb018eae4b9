r"""The continuous-time backend of :func:`dqhybrid.systems.simulate`: the closed loop as a hybrid system.

:func:`closed_loop_system` builds the :class:`~dqhybrid.hybrid.HybridSystem`
of a plant, a controller, a deterministic measurement and a reference: state
``[x (n_x), m (n_m)]``, flow ``(plant.flow(t, x, u), 0)`` with
``u = controller.output(t, y, m, ref)``, flow and jump sets from the
controller's margins at the measurement ``y``, and jump
``(x, controller.jump(t, y, m, ref))`` -- the paper's eq. ``hybrid sets`` for
the hybrid law. :func:`dqhybrid.hybrid.simulate` solves it with event
location, so hysteresis jumps are located exactly. See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.hybrid import HybridArc, HybridSystem
from dqhybrid.hybrid import simulate as hybrid_simulate

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference, ReferenceSample

__all__ = ["closed_loop_system", "run_continuous"]


def _sampler(reference: Reference) -> Callable[[float], ReferenceSample]:
    if getattr(reference, "constant", False):
        fixed = reference.sample(0.0)
        return lambda t: fixed
    return reference.sample


def closed_loop_system(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel | None = None,
    reference: Reference | None = None,
    *,
    project: bool = True,
) -> HybridSystem:
    """The closed loop as a hybrid system (state ``[x, m]``, size ``n_state + n_memory``).

    ``measurement`` (default: the true output) must be deterministic
    (``n_normals == 0``): a continuous-time ODE has no noise stream;
    ``reference`` defaults to the identity. ``project``: put accepted flow
    steps back on the plant's manifold (:meth:`~dqhybrid.systems.Plant.project`).
    """
    if measurement is None:
        from dqhybrid.control.noise import NoNoise

        measurement = NoNoise()
    if reference is None:
        from dqhybrid.systems.reference import ConstantPose

        reference = ConstantPose()
    if getattr(measurement, "n_normals", 0):
        raise ValueError(
            f"the continuous-time loop needs a deterministic measurement model, got {type(measurement).__name__} "
            "(stochastic noise belongs to the sampled-data loop: pass period=)"
        )
    nx = plant.n_state
    sample = _sampler(reference)

    def measured(t: float, s: NDArray[np.float64]) -> tuple[NDArray[np.float64], ReferenceSample]:
        ref = sample(t)
        y, _ = measurement.measure(t, plant.output(s[:nx], ref))
        return y, ref

    def flow_map(t: float, j: int, s: NDArray[np.float64]) -> NDArray[np.float64]:
        y, ref = measured(t, s)
        u = controller.output(t, y, s[nx:], ref)
        return np.concatenate([plant.flow(t, s[:nx], u), np.zeros(s.shape[0] - nx)])

    def jump_map(t: float, j: int, s: NDArray[np.float64]) -> NDArray[np.float64]:
        y, ref = measured(t, s)
        return np.concatenate([s[:nx], np.asarray(controller.jump(t, y, s[nx:], ref), dtype=np.float64)])

    def flow_set(t: float, j: int, s: NDArray[np.float64]) -> float:
        y, ref = measured(t, s)
        return float(controller.flow_margin(t, y, s[nx:], ref))

    def jump_set(t: float, j: int, s: NDArray[np.float64]) -> float:
        y, ref = measured(t, s)
        return float(controller.jump_margin(t, y, s[nx:], ref))

    def proj(s: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate([plant.project(s[:nx]), s[nx:]])

    return HybridSystem(
        flow_map=flow_map,
        jump_map=jump_map,
        flow_set=flow_set,
        jump_set=jump_set,
        state_size=nx + controller.n_memory,
        project=proj if project else None,
        name=f"{type(plant).__name__} + {type(controller).__name__}",
    )


def run_continuous(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel,
    reference: Reference,
    x0: NDArray[np.float64],
    horizon: float,
    *,
    memory0: NDArray[np.float64] | None,
    rtol: float,
    atol: float,
    max_step: float,
    max_jumps: int,
) -> tuple[dict[str, NDArray[Any]], HybridArc, HybridSystem]:
    """Solve the closed loop from ``x0``; returns ``(arrays, arc, system)``."""
    system = closed_loop_system(plant, controller, measurement, reference)
    sample = _sampler(reference)
    ref0 = sample(0.0)
    y0, _ = measurement.measure(0.0, plant.output(x0, ref0))
    m0 = memory0 if memory0 is not None else np.asarray(controller.initial_memory(0.0, y0, ref0), dtype=np.float64)
    s0 = np.concatenate([x0, np.broadcast_to(m0, (controller.n_memory,))])
    arc = hybrid_simulate(system, s0, (0.0, horizon), (0, max_jumps), rtol=rtol, atol=atol, max_step=max_step)
    t = np.asarray(arc.t)
    nx = plant.n_state
    x = np.asarray(arc.x)[:, :nx]
    mem = np.asarray(arc.x)[:, nx:]
    refs = [sample(ti) for ti in t]
    err = np.stack([plant.output(xi, r) for xi, r in zip(x, refs)])
    y = np.stack([measurement.measure(ti, ei)[0] for ti, ei in zip(t, err)])
    u = np.stack(
        [np.asarray(controller.output(ti, yi, mi, r), dtype=np.float64) for ti, yi, mi, r in zip(t, y, mem, refs)]
    )
    return {"t": t, "j": np.asarray(arc.j), "x": x, "error": err, "memory": mem, "u": u, "y": y}, arc, system
