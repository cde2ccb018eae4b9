r"""Every simulation the experiments run, in one place.

* :func:`monte_carlo_cell`: ``N`` seeded sampled-data trajectories of one law,
  one measurement model and one sample period, summaries only, by the
  compiled backend, :func:`dqhybrid.montecarlo.kernel.run_batch` (trial ``i``
  draws from its own stream of the seed, :mod:`dqhybrid.streams`);
* :func:`noise_free`: a law's convergence time without noise, same criterion;
* :func:`trajectories`: full trajectories of ``N`` seeds (experiment 3's
  switches over time), by :func:`dqhybrid.systems.simulate` on its numpy backend;
* :func:`run_scenario`: one scenario file's run (re-exported from
  :mod:`dqhybrid.experiments.run`);
* :func:`batch` and :func:`wrench_cell`: seeded batches of any closed loop (the
  dynamic level), summaries only, or per-trial metrics from full trajectories.

Experiments call only these, so that the simulation entry point they use can
change here alone. :func:`backend_log` records which backend ran the Monte
Carlo cells (the report's ``settings.monte_carlo``).

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from contextvars import ContextVar
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.experiments.run import run_scenario

if TYPE_CHECKING:
    from dqhybrid.algebra._typing import RealArrayLike
    from dqhybrid.control import Controller, MeasurementModel
    from dqhybrid.systems import Plant, Solution, Summary

__all__ = [
    "MONTE_CARLO_BACKEND",
    "monte_carlo_cell",
    "noise_free",
    "trajectories",
    "run_scenario",
    "backend_log",
    "batch",
    "summary_of",
    "wrench_cell",
]

#: How the report names the backend of :func:`monte_carlo_cell`.
MONTE_CARLO_BACKEND = "kernel"

_LOG: ContextVar[list[str] | None] = ContextVar("dqhybrid_monte_carlo_log", default=None)


@contextlib.contextmanager
def backend_log() -> Iterator[list[str]]:
    """Context manager yielding a list to which each Monte Carlo cell run inside appends its backend's name."""
    log: list[str] = []
    token = _LOG.set(log)
    try:
        yield log
    finally:
        _LOG.reset(token)


def monte_carlo_cell(
    controller: Controller,
    measurement: MeasurementModel,
    x0: RealArrayLike,
    horizon: float,
    period: float,
    *,
    seed: int,
    n: int,
    h0: int | None,
    angle_tol: float,
    translation_tol: float,
) -> Summary:
    """Summaries of ``n`` seeded trajectories (trials ``0 ... n-1``) of one closed loop.

    Parameters
    ----------
    controller : Controller
        A rigid-body law of :mod:`dqhybrid.control`.
    measurement : MeasurementModel
        What the controller measures.
    x0 : array_like, shape (8,)
        Initial unit pose error ``[w, x, y, z, w', x', y', z']``.
    horizon, period : float
        Horizon and controller sample period (s).
    seed : int
        Root seed: trial ``i`` draws from ``SeedSequence(seed, spawn_key=(i,))``.
    n : int
        Number of trials.
    h0 : int or None
        Initial memory of a hysteresis law (default ``sgn(eta)`` of the first measurement).
    angle_tol, translation_tol : float
        Rotation (rad) and translation thresholds of the convergence time.

    Returns
    -------
    SampledSummary
        Per trial: switch count, first/last switch time, convergence time, final pose, rotation travelled.
    """
    from dqhybrid.montecarlo.kernel import run_batch

    log = _LOG.get()
    if log is not None:
        log.append(MONTE_CARLO_BACKEND)
    return run_batch(
        controller,
        measurement,
        x0,
        horizon,
        period,
        seed=seed,
        trial_ids=np.arange(n),
        h0=h0,
        angle_tol=angle_tol,
        translation_tol=translation_tol,
    )


def noise_free(
    controller: Controller,
    x0: RealArrayLike,
    horizon: float,
    period: float,
    *,
    seed: int,
    h0: int | None,
    angle_tol: float,
    translation_tol: float,
) -> float:
    """Convergence time (s) of one law without noise (not converged: ``horizon``); see :func:`monte_carlo_cell`."""
    from dqhybrid.control import NoNoise

    summary = monte_carlo_cell(
        controller,
        NoNoise(),
        x0,
        horizon,
        period,
        seed=seed,
        n=1,
        h0=h0,
        angle_tol=angle_tol,
        translation_tol=translation_tol,
    )
    c = float(np.asarray(summary.convergence_time, dtype=np.float64)[0])
    return c if math.isfinite(c) else float(horizon)


def trajectories(
    controller: Controller,
    measurement: MeasurementModel,
    x0: RealArrayLike,
    horizon: float,
    period: float,
    *,
    seed: int,
    n: int,
) -> Solution:
    """Full trajectories of trials ``0 ... n-1`` from ``x0`` (numpy backend: the reference path).

    Returns
    -------
    dqhybrid.systems.Solution
        ``t (K+1,)``, ``x (K+1, n, 8)``, ``switches (K+1, n)``, ...
    """
    from dqhybrid.systems import RigidBodyKinematics, simulate

    x = np.broadcast_to(np.asarray(x0, dtype=np.float64), (n, 8))
    return simulate(
        RigidBodyKinematics(),
        controller,
        x,
        horizon,
        period=period,
        measurement=measurement,
        seed=seed,
        backend="numpy",
    )


def batch(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel,
    x0: RealArrayLike,
    horizon: float,
    period: float,
    *,
    seed: int,
    n: int,
    save: str = "summary",
    angle_tol: float = 1e-2,
    translation_tol: float = 1e-2,
    reference: Any = None,
    first: int = 0,
) -> Solution:
    """``n`` seeded trajectories (trials ``first ... first + n - 1``) of any closed loop from one initial state, by
    :func:`dqhybrid.systems.simulate` (compiled where every component has kernels); ``reference``
    default: the identity."""
    from dqhybrid.systems import Convergence, SaveAt, simulate

    log = _LOG.get()
    if log is not None:
        log.append("simulate")
    x = np.broadcast_to(np.asarray(x0, dtype=np.float64), (n, plant.n_state))
    return simulate(
        plant,
        controller,
        x,
        horizon,
        period=period,
        measurement=measurement,
        seed=seed,
        trial_ids=np.arange(first, first + n),
        saveat=SaveAt(save=save),
        convergence=Convergence(angle_tol, translation_tol),
        reference=reference,
    )


def summary_of(sol: Solution) -> Summary:
    """The streaming summary of a sampled run (every sampled :class:`~dqhybrid.systems.Solution` has one)."""
    if sol.summary is None:
        raise RuntimeError("expected a sampled run with a summary, got a continuous-time solution")
    return sol.summary


def wrench_cell(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel,
    x0: RealArrayLike,
    horizon: float,
    period: float,
    *,
    seed: int,
    n: int,
    chunk: int = 8,
    angle_tol: float = 1e-2,
    translation_tol: float = 1e-2,
) -> dict[str, NDArray[np.float64]]:
    """Per-trial metrics of ``n`` seeded runs of a torque-driven body (trials ``0 ... n-1``), from their
    full trajectories, ``chunk`` trials at a time (memory ``O(chunk x samples)``).

    Returns ``n_switches``, ``rotation_travelled`` (``sum T |w_k|``, rad), ``torque_effort`` and
    ``force_effort`` (``sqrt(sum T |tau_k|^2)``, ``sqrt(sum T |f_k|^2)``), ``convergence_time`` (NaN: not
    converged) and ``final_eta``, each ``(n,)``. Trial ``i`` is the same whatever ``chunk``.
    """
    out: dict[str, list[NDArray[np.float64]]] = {
        k: []
        for k in ("n_switches", "rotation_travelled", "torque_effort", "force_effort", "convergence_time", "final_eta")
    }
    from dqhybrid.systems import Convergence, simulate

    log = _LOG.get()
    if log is not None:
        log.append("simulate")
    for s in range(0, n, chunk):
        ids = np.arange(s, min(s + chunk, n))
        x = np.broadcast_to(np.asarray(x0, dtype=np.float64), (ids.size, plant.n_state))
        sol = simulate(
            plant,
            controller,
            x,
            horizon,
            period=period,
            measurement=measurement,
            seed=seed,
            trial_ids=ids,
            convergence=Convergence(angle_tol, translation_tol),
        )
        w, u = np.asarray(sol.x)[:-1, :, 8:11], np.asarray(sol.u)
        summary = summary_of(sol)
        out["n_switches"].append(np.asarray(summary.n_switches, dtype=np.float64))
        out["rotation_travelled"].append(period * np.sum(np.linalg.norm(w, axis=-1), axis=0))
        out["torque_effort"].append(np.sqrt(period * np.sum(u[..., 3:] ** 2, axis=(0, 2))))
        out["force_effort"].append(np.sqrt(period * np.sum(u[..., :3] ** 2, axis=(0, 2))))
        out["convergence_time"].append(np.asarray(summary.convergence_time, dtype=np.float64))
        out["final_eta"].append(np.asarray(sol.x)[-1, :, 0])
    return {k: np.concatenate(v) for k, v in out.items()}
