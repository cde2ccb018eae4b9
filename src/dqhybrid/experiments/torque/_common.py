r"""What the torque-level experiments share: a run's numbers, its figure series, a Monte Carlo trial.

:func:`arm_run` runs one scenario file of a torque-level arm
(:func:`dqhybrid.experiments.run.run_scenario`) and returns the numbers the
claims read and the series the figures draw. :func:`trial_metrics` is the
Monte Carlo trial function (a top-level function, so that
:func:`dqhybrid.montecarlo.map_trials` can send it to other processes): per
trial, the switches, the joint torques' total variation and reversals, the
saturations and the tracking error. See ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "arm_run",
    "trial_metrics",
    "cell_trials",
    "cell_of",
    "run_cells",
    "mc_stats",
    "mc_backend",
    "torque_reversals",
    "REVERSAL_BAND",
    "STRUCTURES",
    "gravity_torques",
    "lyapunov_values",
    "rotation_error",
    "step_rotations",
]

#: A joint torque's sign reversal counts only between values at least this fraction of the joint's
#: limit away from zero (its dynamic part, the torque less gravity): round-off near 0 is not a reversal.
REVERSAL_BAND = 0.01

#: The two control structures, by the plant's input.
STRUCTURES = {
    "body_twist": "computed torque (kinematic law)",
    "pose_rate": "computed torque (kinematic law)",
    "wrench": "task-space inverse dynamics (wrench law)",
}


def torque_reversals(tau_dynamic: NDArray[np.float64], limits: NDArray[np.float64]) -> int:
    """Sign changes of each joint's dynamic torque ``(K, n)`` outside the band ``REVERSAL_BAND * limit``,
    summed over the joints (a value inside the band keeps the last sign outside it)."""
    band = REVERSAL_BAND * np.asarray(limits)
    s = np.where(tau_dynamic > band, 1, np.where(tau_dynamic < -band, -1, 0))
    total = 0
    for j in range(s.shape[1]):
        col = s[:, j][s[:, j] != 0]
        total += int(np.sum(col[1:] != col[:-1]))
    return total


@functools.lru_cache(maxsize=1)
def _pinocchio() -> tuple[Any, Any]:
    from dqhybrid.robots import pinocchio_model

    pm = pinocchio_model()
    return pm, pm.createData()


def gravity_torques(plant: Any, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``g(q_k) (K, n)``: the gravity torques (Pinocchio) at joints ``q (K, n)``."""
    import pinocchio as pin

    pm, pd = _pinocchio()
    return np.array([pin.computeGeneralizedGravity(pm, pd, qk) for qk in q]).reshape(len(q), -1)


def rotation_error(x_e: NDArray[np.float64]) -> NDArray[np.float64]:
    """The error's rotation angle ``2 acos |eta|`` (the nearer representative), rad."""
    return 2.0 * np.arccos(np.clip(np.abs(x_e[..., 0]), 0.0, 1.0))


def arm_run(scn: Any, *, seed: int | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """One torque-level run of scenario ``scn``: ``(numbers, series)``."""
    from dqhybrid.experiments.run import run_scenario

    r = run_scenario(scn, seed=seed)
    a, m = r.arrays, r.metrics
    plant = scn.plant.build()
    n = plant.n_joints
    q = np.asarray(a["state"])[:, :n]
    tau = np.asarray(a["tau"])
    dyn = tau - gravity_torques(plant, q[:-1])
    t = np.asarray(a["t"])
    numbers = {
        "ee_rotation_travelled": m["ee_rotation_travelled"],
        "joint_travel": m["joint_travel"],
        "torque_effort": m["torque_effort"],
        "torque_total_variation": m["torque_total_variation"],
        "torque_reversals": torque_reversals(dyn, plant.torque_limits),
        "torque_saturated_samples": m["torque_saturated_samples"],
        "torque_saturation_events": m["torque_saturation_events"],
        "joint_limit_samples": m["joint_limit_violations"],
        "n_switches": m["n_switches"],
        "final_eta": float(a["x"][-1, 0]),
        "final_rotation_error": float(rotation_error(a["x"][-1])),
        "max_abs_torque": m["max_abs_torque"],
    }
    keep = slice(None, None, max(1, len(t) // 1000))  # ~1000 points a curve
    series = {
        "t": t[keep],
        "eta": np.asarray(a["x"])[keep, 0],
        "h": np.asarray(a["h"])[keep],
        "ee_rotation": np.concatenate([[0.0], np.cumsum(step_rotations(np.asarray(a["x_m"])))])[keep],
        "tau": tau[keep],
        "t_tau": t[:-1][keep],
        "theta": q,
        "x_d": np.asarray(a["x_d"]),
        "lyapunov": lyapunov_values(scn, np.asarray(a["x"]), np.asarray(a["h"]))[keep],
        "state": np.asarray(a["state"]),
    }
    return numbers, series


def step_rotations(x_m: NDArray[np.float64]) -> NDArray[np.float64]:
    from dqhybrid.algebra import conj, mul
    from dqhybrid.analysis.metrics import rotation_angle_error

    return np.asarray(rotation_angle_error(mul(conj(x_m[:-1]), x_m[1:])), dtype=np.float64)


def lyapunov_values(scn: Any, x_e: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64]:
    """The paper's Lyapunov value ``V(x_e, h)`` (:func:`dqhybrid.control.lyapunov.lyapunov`) along the run,
    with ``h = 1`` for a law without that memory."""
    from dqhybrid.control.lyapunov import lyapunov

    hh = np.where(np.abs(h) == 1.0, h, 1.0)
    return np.asarray(lyapunov(x_e, hh), dtype=np.float64)


def trial_metrics(
    trial_ids: Any,
    *,
    plant: Any,
    controller: Any,
    measurement: Any,
    x0: Any,
    reference: Any,
    horizon: float,
    period: float,
    seed: int,
) -> dict[str, NDArray[Any]]:
    """The Monte Carlo trial function (use with :func:`functools.partial` and :func:`map_trials`).

    Per trial: ``n_switches``, ``torque_total_variation`` (``sum |tau_{k+1} - tau_k|``),
    ``torque_reversals`` (:func:`torque_reversals`), ``torque_effort`` (``sqrt(int |tau|^2 dt)``),
    ``saturated_samples``, ``rotation_rms`` and ``translation_rms`` (the tracking error, rad and m),
    ``final_eta``, ``ee_rotation_travelled``. Each from the trial's own arrays, so that it does not
    depend on the chunk it ran in.
    """
    from dqhybrid.algebra import translation
    from dqhybrid.systems import simulate

    ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    x0a = np.asarray(x0, dtype=np.float64)
    sol = simulate(
        plant,
        controller,
        np.broadcast_to(x0a, (ids.size, x0a.shape[-1])).copy(),
        horizon,
        period=period,
        measurement=measurement,
        reference=reference,
        seed=seed,
        trial_ids=ids,
        save="all",
    )
    n = plant.n_joints
    keys = (
        "n_switches",
        "torque_total_variation",
        "torque_reversals",
        "torque_effort",
        "saturated_samples",
        "rotation_rms",
        "translation_rms",
        "final_eta",
        "ee_rotation_travelled",
    )
    out: dict[str, list[Any]] = {k: [] for k in keys}
    for i in range(ids.size):
        x = np.ascontiguousarray(np.asarray(sol.x)[:, i])
        u = np.ascontiguousarray(np.asarray(sol.u)[:, i])
        e = np.ascontiguousarray(np.asarray(sol.error)[:, i, :8])
        cmd, tau = plant.joint_torques(x[:-1], u)
        dyn = tau - gravity_torques(plant, x[:-1, :n])
        mem = np.asarray(sol.memory)[:, i, 0]
        out["n_switches"].append(int(np.sum(mem[1:] != mem[:-1])))
        out["torque_total_variation"].append(float(np.sum(np.abs(np.diff(tau, axis=0)))))
        out["torque_reversals"].append(torque_reversals(dyn, plant.torque_limits))
        out["torque_effort"].append(float(np.sqrt(period * np.sum(tau * tau))))
        out["saturated_samples"].append(int(np.sum(np.any(np.abs(cmd) > plant.torque_limits, axis=-1))))
        out["rotation_rms"].append(float(np.sqrt(np.mean(rotation_error(e) ** 2))))
        out["translation_rms"].append(float(np.sqrt(np.mean(np.sum(translation(e, frame="body") ** 2, axis=-1)))))
        out["final_eta"].append(float(e[-1, 0]))
        out["ee_rotation_travelled"].append(float(np.sum(step_rotations(np.asarray(plant.pose(x))))))
    return {k: np.asarray(v) for k, v in out.items()}


def cell_trials(job_ids: Any, *, cells: tuple[dict[str, Any], ...], n: int) -> dict[str, NDArray[Any]]:
    """Jobs ``j`` of several cells at once: cell ``j // n``, trial ``j % n`` (:func:`trial_metrics` with the
    cell's keyword arguments), so that one pool of workers runs an experiment's every cell."""
    ids = np.asarray(job_ids, dtype=np.int64).reshape(-1)
    parts = []
    for c in np.unique(ids // n):
        mine = ids[ids // n == c]
        parts.append(trial_metrics(mine % n, **cells[int(c)]))
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def mc_backend(quick: bool) -> str:
    """The Monte Carlo backend of a reproduction: worker processes on a full run with two or more CPUs
    (the results do not depend on it), this process on a quick one (no pool to start)."""
    import os

    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return "processes" if not quick and cpus >= 2 else "local"


def run_cells(cells: dict[str, dict[str, Any]], n: int, backend: str) -> dict[str, dict[str, NDArray[Any]]]:
    """:func:`trial_metrics` of ``n`` trials of every cell, in one :func:`~dqhybrid.montecarlo.map_trials` call."""
    from dqhybrid.montecarlo import map_trials

    keys = list(cells)
    fn = functools.partial(cell_trials, cells=tuple(cells[k] for k in keys), n=n)
    out = map_trials(fn, np.arange(n * len(keys)), backend=backend, chunk_trials=max(1, n // 4))
    return {k: {m: v[i * n : (i + 1) * n] for m, v in out.items()} for i, k in enumerate(keys)}


def cell_of(scn: Any, seed: int) -> dict[str, Any]:
    """The keyword arguments of :func:`trial_metrics` for scenario ``scn`` (root seed ``seed``)."""
    from dqhybrid.experiments.run import initial_state, reference_of

    controller = scn.controller.build()
    plant = scn.plant.build(controller.output_kind)
    x0, _ = initial_state(scn, plant, scn.seed)
    return {
        "plant": plant,
        "controller": controller,
        "measurement": scn.noise.build(),
        "x0": x0,
        "reference": reference_of(scn, plant, x0),
        "horizon": scn.horizon,
        "period": scn.sampling.period,
        "seed": seed,
    }


def mc_stats(r: dict[str, NDArray[Any]]) -> dict[str, Any]:
    """Medians, maxima and fractions of a cell's trials (the claims' numbers)."""
    from dqhybrid.experiments.paper._shared import CALM_MAX_SWITCHES, CHATTER_MIN_SWITCHES

    sw = np.asarray(r["n_switches"], dtype=np.float64)
    out: dict[str, Any] = {
        "n_seeds": int(sw.size),
        "switches_median": float(np.median(sw)),
        "switches_max": float(np.max(sw)),
        "frac_chattering": float(np.mean(sw >= CHATTER_MIN_SWITCHES)),
        "frac_calm": float(np.mean(sw <= CALM_MAX_SWITCHES)),
    }
    for k in (
        "torque_total_variation",
        "torque_reversals",
        "torque_effort",
        "saturated_samples",
        "rotation_rms",
        "translation_rms",
        "final_eta",
        "ee_rotation_travelled",
    ):
        out[f"{k}_median"] = float(np.median(r[k]))
    out["saturated_samples_total"] = int(np.sum(r["saturated_samples"]))
    return out
