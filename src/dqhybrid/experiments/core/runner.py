r"""The loop that runs the catalog's experiments: :func:`run_experiment`, :func:`run_all`.

``dqhybrid reproduce`` calls :func:`run_all` with the run's settings
(:meth:`~dqhybrid.experiments.core.Catalog.settings`); a missing library
component gives an experiment the status "not run (...)" instead of an error.
While the Monte Carlo experiments run, a second process compiles the robot
kernels (:mod:`.warmup`) when the run has manipulator experiments too.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import TYPE_CHECKING

from dqhybrid.experiments.core import runs
from dqhybrid.experiments.core.catalog import CATALOG, EXPERIMENTS
from dqhybrid.experiments.run import MissingComponentError

if TYPE_CHECKING:
    from dqhybrid.experiments.core.result import ExperimentResult
    from dqhybrid.experiments.core.settings import Settings

__all__ = ["n_ticks", "run_experiment", "run_all"]


def n_ticks(settings: Settings, name: str) -> int:
    """Progress units the experiment ``name`` reports (for a progress bar's total)."""
    return EXPERIMENTS[name].n_ticks(settings)


def run_experiment(name: str, settings: Settings, tick: Callable[[], object] | None = None) -> ExperimentResult:
    """Run one registered experiment; a missing library component gives status "not run (...)"."""
    exp = EXPERIMENTS[name]
    tick = (lambda: None) if tick is None else tick
    t0 = time.perf_counter()
    try:
        res = exp.run(settings, tick)
    except MissingComponentError as exc:
        res = exp.result(f"not run (missing component: {exc})")
    return replace(res, elapsed_s=time.perf_counter() - t0)


def run_all(
    settings: Settings,
    only: Iterable[str] | None = None,
    tick: Callable[[], object] | None = None,
    on_start: Callable[[str], object] | None = None,
) -> tuple[dict[str, ExperimentResult], dict[str, str]]:
    """Run the experiments (all registered, or those named in ``only``); returns ``(results, backend_info)``.

    ``tick()`` is called after each unit of work (progress bars), ``on_start(name)``
    before each experiment. ``backend_info`` names what ran the Monte Carlo
    cells (``{"monte_carlo_backend": ..., "note": ...}``).
    """
    CATALOG.load()
    names = list(EXPERIMENTS) if not only else list(only)
    robots = {n: EXPERIMENTS[n].robots() for n in names}
    warm = None
    if any(robots.values()) and not all(robots.values()):
        from dqhybrid.experiments.core.warmup import start_robot_warmup

        # the second core compiles the robot kernels while the first runs the other experiments
        warm = start_robot_warmup(sorted({r for rs in robots.values() for r in rs}))
    results: dict[str, ExperimentResult] = {}
    with runs.backend_log() as used:
        for n in names:
            if robots[n] and warm is not None:
                warm.join(timeout=60)
                warm = None
            if on_start is not None:
                on_start(n)
            results[n] = run_experiment(n, settings, tick)
    backends = list(dict.fromkeys(used))
    return results, {"monte_carlo_backend": " + ".join(backends) or "none used", "note": ""}
