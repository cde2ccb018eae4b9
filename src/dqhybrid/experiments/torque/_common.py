r"""What the torque-level experiments share: a run's numbers, its figure series, a Monte Carlo trial.

:func:`arm_run` runs one scenario file of a torque-level arm
(:func:`dqhybrid.experiments.run.run_scenario`) and returns the numbers the
claims read and the series the figures draw; :func:`run_cells` runs the Monte
Carlo cells of an experiment through :func:`dqhybrid.montecarlo.map_trials`
with the trial function :func:`dqhybrid.experiments.torque.torque_trials`.
See ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.experiments.torque._trials import torque_reversals, torque_trials

__all__ = [
    "arm_run",
    "base_settings",
    "MC_METRICS",
    "cell_trials",
    "run_monte_carlo",
    "calm_against_chattering",
    "cell_of",
    "run_cells",
    "mc_stats",
    "mc_backend",
    "STRUCTURES",
    "lyapunov_values",
    "rotation_error",
    "step_rotations",
]

#: The per-trial numbers of ``torque_trials`` whose medians an experiment reports.
MC_METRICS = (
    "torque_tv",
    "torque_reversals",
    "torque_l2",
    "saturations",
    "rotation_rms",
    "translation_rms",
    "final_eta",
    "ee_rotation_travelled",
)

#: The two control structures, by the plant's input.
STRUCTURES = {
    "body_twist": "computed torque (kinematic law)",
    "pose_rate": "computed torque (kinematic law)",
    "wrench": "task-space inverse dynamics (wrench law)",
}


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
    dyn = tau - plant.gravity_torques(q[:-1])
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
        "final_eta": float(a["x_e"][-1, 0]),
        "final_rotation_error": float(rotation_error(a["x_e"][-1])),
        "max_abs_torque": m["max_abs_torque"],
    }
    keep = slice(None, None, max(1, len(t) // 1000))  # ~1000 points a curve
    series = {
        "t": t[keep],
        "eta": np.asarray(a["x_e"])[keep, 0],
        "h": np.asarray(a["h"])[keep],
        "ee_rotation": np.concatenate([[0.0], np.cumsum(step_rotations(np.asarray(a["x_m"])))])[keep],
        "tau": tau[keep],
        "t_tau": t[:-1][keep],
        "theta": q,
        "x_d": np.asarray(a["x_d"]),
        "lyapunov": lyapunov_values(np.asarray(a["x_e"]), np.asarray(a["h"]))[keep],
        "state": np.asarray(a["state"]),
        "t_state": t,  # the time of each state (the animations' frame labels)
    }
    return numbers, series


def step_rotations(x_m: NDArray[np.float64]) -> NDArray[np.float64]:
    from dqhybrid.algebra import conj, mul
    from dqhybrid.analysis.metrics import rotation_angle_error

    return np.asarray(rotation_angle_error(mul(conj(x_m[:-1]), x_m[1:])), dtype=np.float64)


def lyapunov_values(x_e: NDArray[np.float64], h: NDArray[np.float64]) -> NDArray[np.float64]:
    """The paper's Lyapunov value ``V(x_e, h)`` (:func:`dqhybrid.control.lyapunov.lyapunov`) along the run,
    with ``h = 1`` for a law without that memory."""
    from dqhybrid.control.lyapunov import lyapunov

    hh = np.where(np.abs(h) == 1.0, h, 1.0)
    return np.asarray(lyapunov(x_e, hh), dtype=np.float64)


def cell_trials(job_ids: Any, *, cells: tuple[dict[str, Any], ...], n: int) -> dict[str, NDArray[Any]]:
    """Jobs ``j`` of several cells at once: cell ``j // n``, trial ``j % n``
    (:func:`~dqhybrid.experiments.torque.torque_trials` with the cell's keyword arguments), so that one
    pool of workers runs an experiment's every cell."""
    ids = np.asarray(job_ids, dtype=np.int64).reshape(-1)
    parts = []
    for c in np.unique(ids // n):
        mine = ids[ids // n == c]
        parts.append(torque_trials(mine % n, **cells[int(c)]))
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def base_settings(scn: Any, **more: Any) -> dict[str, Any]:
    """The settings every torque-level experiment reports, from its first scenario, and ``more``."""
    return {
        "robot": scn.plant.robot,
        "structures": {"ct": STRUCTURES["body_twist"], "tsid": STRUCTURES["wrench"]},
        "horizon_s": scn.horizon,
        "period_s": scn.sampling.period,
        **more,
    }


def mc_backend(quick: bool) -> str:
    """The Monte Carlo backend of a reproduction: worker processes on a full run with two or more CPUs
    (the results do not depend on it), this process on a quick one (no pool to start)."""
    import os

    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return "processes" if not quick and cpus >= 2 else "local"


def run_cells(cells: dict[str, dict[str, Any]], n: int, backend: str) -> dict[str, dict[str, NDArray[Any]]]:
    """``torque_trials`` of ``n`` trials of every cell, in one :func:`~dqhybrid.montecarlo.map_trials` call."""
    from dqhybrid.montecarlo import map_trials

    keys = list(cells)
    fn = functools.partial(cell_trials, cells=tuple(cells[k] for k in keys), n=n)
    out = map_trials(fn, np.arange(n * len(keys)), backend=backend, chunk_trials=max(1, n // 4))
    return {k: {m: v[i * n : (i + 1) * n] for m, v in out.items()} for i, k in enumerate(keys)}


def cell_of(scn: Any, seed: int) -> dict[str, Any]:
    """The keyword arguments of ``torque_trials`` for scenario ``scn`` (root seed ``seed``)."""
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


def run_monte_carlo(
    exp: Any,
    cells: dict[str, str],
    settings: Any,
    tick: Any,
    *,
    n_seeds: int,
    figure_runs: list[str],
    animate_runs: list[str],
    **more: Any,
) -> Any:
    """The run of a Monte Carlo torque experiment: ``n_seeds`` trials of every cell (scenario files
    ``cells``), their statistics (:func:`mc_stats`), the figure runs at the root seed, and the result
    with :func:`base_settings` and ``more``."""
    scns = {k: exp.load(v) for k, v in cells.items()}
    backend = mc_backend(settings.quick)
    raw = run_cells({k: cell_of(s, settings.seed) for k, s in scns.items()}, n_seeds, backend)
    measured: dict[str, Any] = {k: mc_stats(r) for k, r in raw.items()}
    tick()
    series: dict[str, Any] = {key: arm_run(scns[key], seed=settings.seed)[1] for key in figure_runs}
    tick()
    first = scns[next(iter(cells))]
    info = base_settings(
        first,
        n_seeds=n_seeds,
        noise=f"eta_gaussian std = {dict(first.noise.params)['std']:g}",
        **more,
        monte_carlo_backend=backend,
        controllers={k: dict(s.controller.params) for k, s in scns.items()},
        torque_figure_runs=figure_runs,
        animate_runs=animate_runs,
    )
    return exp.result("ok", info, measured, series)


def calm_against_chattering(
    cid: str, exp: Any, statement: str, stats: dict[str, Any], structure: str, laws: Any, period: float
) -> dict[str, Any]:
    """The claim "the hybrid law is calm and each memoryless law of ``laws`` chatters" in ``structure``."""
    from dqhybrid.experiments.core.claims import claim
    from dqhybrid.experiments.core.criteria import FRACTION

    m: dict[str, Any] = {"hybrid.frac_calm": stats[f"{structure}.hybrid"]["frac_calm"]}
    rules: list[dict[str, Any]] = [{"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION}]
    for law in laws:
        m[f"{law}.frac_chattering"] = stats[f"{structure}.{law}"]["frac_chattering"]
        rules.append({"left": f"{law}.frac_chattering", "op": ">=", "right": FRACTION})
    return claim(cid, exp.name, statement, m, rules, reading=structure, period=period)


def mc_stats(r: dict[str, NDArray[Any]]) -> dict[str, Any]:
    """Medians, maxima and fractions of a cell's trials (the claims' numbers)."""
    from dqhybrid.experiments.core.criteria import CALM_MAX_SWITCHES, CHATTER_MIN_SWITCHES

    sw = np.asarray(r["n_switches"], dtype=np.float64)
    out: dict[str, Any] = {
        "n_seeds": int(sw.size),
        "switches_median": float(np.median(sw)),
        "switches_max": float(np.max(sw)),
        "frac_chattering": float(np.mean(sw >= CHATTER_MIN_SWITCHES)),
        "frac_calm": float(np.mean(sw <= CALM_MAX_SWITCHES)),
    }
    for k in MC_METRICS:
        out[f"{k}_median"] = float(np.median(r[k]))
    out["saturations_total"] = int(np.sum(r["saturations"]))
    return out
