r"""The paper's section "Numerical simulations": experiments 1-6, the trap, the sensitivity study.

The report's main section (rank 0): its title heads the report, its
:class:`PaperSettings` are the run's settings, and its notes (the text's
ambiguities, :mod:`._notes`) and closing end the report. Each experiment is
one module of this package, found by :func:`dqhybrid.experiments.core.discover`
(every module whose name does not start with ``_``, in name order:
``exp1 ... exp6, trap``, the report's order); nothing else lists them. A run
returns an :class:`ExperimentResult` holding

* ``measured``: plain numbers (JSON-ready) from which the experiment's
  ``claims`` computes the verdicts of the paper's claims;
* ``series``: arrays for the figures (drawn by :mod:`dqhybrid.plots.paper`,
  whose figure registry is keyed by the experiment's name);
* ``settings``: what was run (gains, initial state and its projection
  distance, noise readings, sample periods, seeds, horizons), every
  parameter read from the experiment's scenario files.

Every simulation goes through :mod:`dqhybrid.experiments.core.runs`; Monte
Carlo cells (one controller, one noise level, one sample period, ``N`` seeds)
run on the compiled kernel :func:`dqhybrid.montecarlo.kernel.run_batch` (trial
``i`` draws from ``trial_rng(seed, i)``). The statistics of the sensitivity
study are in :mod:`._stats`, the thresholds in :mod:`dqhybrid.experiments.core.criteria`.

Importing this package loads the whole catalog, so that :data:`EXPERIMENTS`
here holds every section's experiments, as it always has.

See ``docs/architecture.md`` ("How to add an experiment") and ``docs/conventions.md``.
"""

from __future__ import annotations

from dqhybrid.experiments.core import (
    CATALOG,
    EXPERIMENTS,
    SECTIONS,
    Experiment,
    ExperimentResult,
    discover,
    n_ticks,
    register_experiment,
    register_section,
    run_all,
    run_experiment,
)
from dqhybrid.experiments.core.criteria import (
    CALM_MAX_SWITCHES,
    CHATTER_MIN_SWITCHES,
    PrintedNoise,
    reading_std,
)
from dqhybrid.experiments.paper._notes import AMBIGUITIES, NOT_REPRODUCED, NOTES_TITLE, ambiguities  # noqa: F401
from dqhybrid.experiments.paper._settings import PaperSettings, paper_settings
from dqhybrid.experiments.paper._stats import cell_statistics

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

#: The report's main section.
SECTION = register_section(
    "paper",
    'Reproduction of Kussaba et al. (2017), section "Numerical simulations"',
    "H. T. M. Kussaba, L. F. C. Figueredo, J. Y. Ishihara, B. V. Adorno, *Hybrid Kinematic Control for Rigid "
    "Body Pose Stabilization using Dual Quaternions*, J. Franklin Inst., 2017 (doi:10.1016/j.jfranklin.2017.01.028).",
    rank=0,
    package=__name__,
    short="the paper",
    notes=ambiguities,
    notes_title=NOTES_TITLE,
    notes_toc="Ambiguities of the text",
    closing=("Not reproduced numerically", NOT_REPRODUCED),
    settings=paper_settings,
    settings_type=PaperSettings,
)

discover(__name__, __path__)
CATALOG.load()  # the sections beyond the paper: EXPERIMENTS here is the whole catalog

#: The printed noise number of each shipped experiment with Monte Carlo, and what the text says it is.
NOISE_READINGS = {
    name: {"printed": e.printed_noise.printed, "text": e.printed_noise.text}
    for name, e in EXPERIMENTS.items()
    if e.printed_noise is not None
}
