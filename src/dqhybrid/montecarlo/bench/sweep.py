"""Parameter sweeps: end-to-end throughput against the kernel's on the same trials (the ``sweep`` block).

* ``end_to_end``: :func:`dqhybrid.montecarlo.sweep.run_sweep` of the shipped
  sweep files (local backend, default chunking: cells, initial poses,
  kernel, Parquet chunks, summary), in this process after a warm-up run;
* ``kernel``: :func:`~dqhybrid.montecarlo.run_batch` alone on the same cells,
  trials and initial poses (one call per cell), and their ratio.

Also ``benchmarks/bench_sweep.py``. See ``docs/conventions.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from dqhybrid.montecarlo.bench.common import _REPEATS, machine

__all__ = ["SWEEP_FILES", "run_sweep_bench", "format_sweep_table"]


#: The shipped sweep files that :func:`run_sweep_bench` runs (``dqhybrid/montecarlo/sweeps/``).
SWEEP_FILES = ("hysteresis_map.toml", "discontinuous_map.toml")


def _sweep_kernel_pass(spec: Any) -> tuple[int, float]:
    """``run_batch`` alone on every cell of ``spec`` (all its trials, the sweep's initial poses): (traj-steps, s)."""
    from dqhybrid.control.controllers import CONTROLLERS
    from dqhybrid.control.noise import MEASUREMENTS
    from dqhybrid.montecarlo import sweep as S
    from dqhybrid.montecarlo.kernel import run_batch

    ids = np.arange(spec.trials)
    x0 = S._initial_states(spec, spec.seed, ids)  # not timed: the sweep's poses, the kernel's input
    cells = []
    for c in range(spec.n_cells):
        p = S.cell_parameters(spec, c)
        kw = {
            pre: {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith(pre + ".") and k != pre + ".kind"}
            for pre in ("controller", "noise")
        }
        ctrl = CONTROLLERS[p["controller.kind"]](**kw["controller"])
        cells.append((ctrl, MEASUREMENTS[p["noise.kind"]](**kw["noise"]), p))
    steps = 0
    t = time.perf_counter()
    for ctrl, meas, p in cells:
        h0 = spec.base["h0"] if spec.base["h0"] is not None else getattr(ctrl, "h0", None)
        run_batch(
            ctrl,
            meas,
            x0,
            p["horizon"],
            p["period"],
            seed=spec.seed,
            trial_ids=ids,
            h0=h0,
            angle_tol=spec.angle_tol,
            translation_tol=spec.translation_tol,
            noise_source=spec.noise_source,
        )
        steps += spec.trials * S._steps(p["period"], p["horizon"])
    return steps, time.perf_counter() - t


def run_sweep_bench(
    files: Sequence[str] = SWEEP_FILES,
    trials: int | None = None,
    repeats: int = _REPEATS,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """End-to-end sweep throughput against the kernel's on the same trials, measured in one run.

    Parameters
    ----------
    files : sequence of str
        Shipped sweep files (names in ``dqhybrid/montecarlo/sweeps/``) or paths.
    trials : int, optional
        Trials per cell (default: the file's).
    repeats : int
        Timed runs of each path, alternated; the best of each is reported.

    Returns
    -------
    dict
        ``{name: {"traj_steps", "end_to_end_traj_steps_per_s", "kernel_traj_steps_per_s", "ratio", "repeats":
        {"end_to_end": [...], "kernel": [...]}, "cells", "trials"}}`` plus ``machine``. ``ratio`` is
        end-to-end over kernel (best against best).
    """
    import dataclasses
    import shutil
    import tempfile
    from importlib import resources
    from pathlib import Path

    from dqhybrid.montecarlo import sweep as S

    say = progress or (lambda msg: None)
    out: dict[str, Any] = {}
    for f in files:
        path = Path(f)
        if not path.exists():
            path = Path(str(resources.files("dqhybrid.montecarlo").joinpath("sweeps", f)))
        spec = S.load_sweep(path)
        if trials is not None:
            spec = dataclasses.replace(spec, trials=int(trials))
        say(f"sweep {path.name}")
        tmp = Path(tempfile.mkdtemp(prefix="dqhybrid-bench-sweep-"))
        try:
            S.run_sweep(spec, tmp / "warmup")  # compile or load the kernels, import what the summary needs; not timed
            e2e: list[float] = []
            kern: list[float] = []
            steps = 0
            for r in range(repeats):
                steps, dt = _sweep_kernel_pass(spec)
                kern.append(steps / dt)
                t = time.perf_counter()
                S.run_sweep(spec, tmp / f"run{r}")
                e2e.append(steps / (time.perf_counter() - t))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        out[path.name] = {
            "traj_steps": steps,
            "cells": spec.n_cells,
            "trials": spec.trials,
            "end_to_end_traj_steps_per_s": max(e2e),
            "kernel_traj_steps_per_s": max(kern),
            "ratio": max(e2e) / max(kern),
            "repeats": {"end_to_end": e2e, "kernel": kern},
        }
    return {"files": out, "machine": machine()}


def format_sweep_table(result: Mapping[str, Any]) -> str:
    """The table of :func:`run_sweep_bench`'s result: end-to-end and kernel traj-steps/s and their ratio."""
    lines = [f"{'sweep (local)':<26} {'cells x trials':>15} {'end-to-end/s':>13} {'kernel/s':>11} {'ratio':>6}"]
    for name, r in result["files"].items():
        size = f"{r['cells']} x {r['trials']}"
        lines.append(
            f"{name:<26} {size:>15} {r['end_to_end_traj_steps_per_s']:>13.3e} "
            f"{r['kernel_traj_steps_per_s']:>11.3e} {r['ratio']:>6.2f}"
        )
    return "\n".join(lines)
