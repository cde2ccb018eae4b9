"""``dqhybrid bench``: every block in one run (:func:`run_bench`) and its plain-text report (:func:`format_table`).

The blocks, in the order they run: the kinematic level
(:mod:`~dqhybrid.montecarlo.bench.kinematic`), the dynamic level
(:mod:`~dqhybrid.montecarlo.bench.dynamics`), sweeps (:mod:`~dqhybrid.montecarlo.bench.sweep`),
the stepper (:mod:`~dqhybrid.montecarlo.bench.stepper`) and the torque level
(:mod:`~dqhybrid.montecarlo.bench.torque`); which run and how large come from
:data:`~dqhybrid.montecarlo.bench.common.SIZES` (full or ``--quick``) or a caller's sizes. See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from dqhybrid.montecarlo.bench.common import _PERIOD, SIZES, machine
from dqhybrid.montecarlo.bench.dynamics import format_dynamics_table, run_dynamics_bench
from dqhybrid.montecarlo.bench.kinematic import run_kinematic_bench
from dqhybrid.montecarlo.bench.stepper import format_stepper_table, run_stepper_bench
from dqhybrid.montecarlo.bench.sweep import format_sweep_table, run_sweep_bench
from dqhybrid.montecarlo.bench.torque import _torque_engines, format_torque_table, run_torque_bench

__all__ = ["run_bench", "format_table"]


def run_bench(
    quick: bool = False,
    sizes: Mapping[str, tuple[int, int]] | None = None,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """Run every measurement and return the JSON-ready result dict.

    Keys: ``kernel_traj_steps_per_s``, ``numpy_traj_steps_per_s``, ``baselines``
    (name -> traj-steps/s, including kernel and numpy), ``ratios`` (kernel over
    each other entry), ``sizes`` (name -> [trajectories, steps]), ``repeats``
    (name -> traj-steps/s of every timed run of the compiled paths; the best
    is the one reported), ``machine``, ``case`` (the kinematic block,
    :func:`~dqhybrid.montecarlo.bench.kinematic.run_kinematic_bench`); with any of
    :data:`~dqhybrid.montecarlo.bench.dynamics.DYNAMICS`
    in ``sizes`` also ``dynamics_traj_steps_per_s`` and ``dynamics`` (the
    same keys for the dynamic level: ``baselines``, ``ratios`` of
    ``dynamics`` over each other entry, ``sizes``, ``repeats``, ``case``); with
    ``sweep``, ``stepper`` or ``torque`` in ``sizes`` (the last where MuJoCo and Pinocchio
    are importable) the blocks of :func:`run_sweep_bench`, :func:`run_stepper_bench` and
    :func:`run_torque_bench`, in that order.
    """
    sizes = dict(SIZES["quick" if quick else "full"] if sizes is None else sizes)
    say = progress or (lambda msg: None)
    kin = run_kinematic_bench(quick, sizes=sizes, progress=progress)
    dyn = run_dynamics_bench(sizes=sizes, progress=progress) if "dynamics" in sizes else None
    out: dict[str, Any] = {
        "kernel_traj_steps_per_s": kin["baselines"]["kernel"],
        "numpy_traj_steps_per_s": kin["baselines"]["numpy"],
        "baselines": kin["baselines"],
        "ratios": kin["ratios"],
        "sizes": kin["sizes"],
        "repeats": kin["repeats"],
        "machine": machine(),
        "case": kin["case"],
    }
    if dyn is not None:
        out["dynamics_traj_steps_per_s"] = dyn["baselines"]["dynamics"]
        out["dynamics"] = dyn
    if "sweep" in sizes:
        say("sweep")
        out["sweep"] = run_sweep_bench(trials=sizes["sweep"][0] or None)
    if "stepper" in sizes:
        say("stepper")
        out["stepper"] = run_stepper_bench(calls=sizes["stepper"][1])
    if "torque" in sizes and _torque_engines():
        out["torque"] = run_torque_bench(horizon=sizes["torque"][1] * _PERIOD, progress=progress)
    return out


def format_table(result: Mapping[str, Any]) -> str:
    """A plain-text table of traj-steps/s and the kernel's speed-up over each path."""
    lines = [f"{'path':<20} {'trajectories x steps':>22} {'traj-steps/s':>14} {'kernel / path':>14}"]
    k = result["kernel_traj_steps_per_s"]
    for name, v in result["baselines"].items():
        n, s = result["sizes"][name]
        lines.append(f"{name:<20} {f'{n} x {s}':>22} {v:>14.3e} {k / v:>14.1f}")
    if result.get("dynamics"):
        lines.append(format_dynamics_table(result["dynamics"]))
    if result.get("sweep"):
        lines.append(format_sweep_table(result["sweep"]))
    if result.get("stepper"):
        lines.append(format_stepper_table(result["stepper"]))
    if result.get("torque"):
        lines.append(format_torque_table(result["torque"]))
    m = result["machine"]
    lines.append(
        f"machine: {m['cpu']}, {m['cpus_available']} CPUs, numba {m['numba']}, numpy {m['numpy']}, "
        f"load average {m.get('loadavg')}"
    )
    return "\n".join(lines)
