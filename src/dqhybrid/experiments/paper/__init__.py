r"""The paper's section "Numerical simulations": experiments 1-6, the trap, the sensitivity study.

Each experiment is one module of this package that defines an
:class:`Experiment` subclass and registers it with
:func:`register_experiment` into :data:`EXPERIMENTS`. The package imports
every module whose name does not start with ``_`` in name order
(``exp1 ... exp6, trap``), which is the report's order; nothing else lists
the experiments. A run returns an :class:`ExperimentResult` holding

* ``measured``: plain numbers (JSON-ready) from which the experiment's
  ``claims`` computes the verdicts of the paper's claims;
* ``series``: arrays for the figures (drawn by :mod:`dqhybrid.plots.paper`,
  whose figure registry is keyed by the experiment's name);
* ``settings``: what was run (gains, initial state and its projection
  distance, noise readings, sample periods, seeds, horizons), every
  parameter read from the experiment's scenario files.

Every simulation goes through :mod:`._runs`; Monte Carlo cells (one
controller, one noise level, one sample period, ``N`` seeds) run on the
compiled kernel :func:`dqhybrid.montecarlo.kernel.run_batch` (trial ``i``
draws from ``trial_rng(seed, i)``). Shared thresholds and statistics are in
:mod:`._shared`.

See ``docs/reproduction.md`` ("How to add an experiment") and ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib
import pkgutil

from dqhybrid.experiments.paper._base import (
    EXPERIMENTS,
    SECTIONS,
    Experiment,
    ExperimentResult,
    PaperSettings,
    n_ticks,
    paper_settings,
    register_experiment,
    run_all,
    run_experiment,
)
from dqhybrid.experiments.paper._shared import (
    CALM_MAX_SWITCHES,
    CHATTER_MIN_SWITCHES,
    PrintedNoise,
    cell_statistics,
    reading_std,
)

__all__ = [
    "PaperSettings",
    "ExperimentResult",
    "Experiment",
    "EXPERIMENTS",
    "SECTIONS",
    "register_experiment",
    "paper_settings",
    "run_experiment",
    "run_all",
    "n_ticks",
    "cell_statistics",
    "reading_std",
    "PrintedNoise",
    "NOISE_READINGS",
    "CHATTER_MIN_SWITCHES",
    "CALM_MAX_SWITCHES",
]

# Import every experiment module (each registers itself), in name order: the report's order.
for _module in sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")):
    importlib.import_module(f"{__name__}.{_module}")

# The experiments beyond the paper register after the paper's (the report's order).
importlib.import_module("dqhybrid.experiments.dynamics")
importlib.import_module("dqhybrid.experiments.tracking")
importlib.import_module("dqhybrid.experiments.torque")

#: The printed noise number of each shipped experiment with Monte Carlo, and what the text says it is.
NOISE_READINGS = {
    name: {"printed": e.printed_noise.printed, "text": e.printed_noise.text}
    for name, e in EXPERIMENTS.items()
    if e.printed_noise is not None
}
