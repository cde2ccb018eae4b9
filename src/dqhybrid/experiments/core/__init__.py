r"""The experiment framework: the record, its settings, criteria, runs, claims, sections and the catalog.

Every section of the reproduction (:mod:`dqhybrid.experiments.paper`,
:mod:`~dqhybrid.experiments.dynamics`, :mod:`~dqhybrid.experiments.tracking`,
:mod:`~dqhybrid.experiments.torque`) is a peer that imports only this package
(and the layers below); none imports another.

* :mod:`.experiment`: :class:`Experiment`, what an experiment is;
  :mod:`.result`: :class:`ExperimentResult`, what it produced;
* :mod:`.settings`: :class:`Settings`, what every experiment may read of a run's settings;
* :mod:`.criteria`: the rules' thresholds and noise readings;
  :mod:`.claims`: claim entries and their rules;
* :mod:`.runs`: every simulation an experiment runs;
* :mod:`.catalog`: :data:`CATALOG`, the sections in rank order and :data:`EXPERIMENTS`
  in report order, :func:`register_section`, :func:`register_experiment`, :func:`discover`;
* :mod:`.runner`: :func:`run_experiment`, :func:`run_all`.

Importing this package registers nothing; :meth:`Catalog.load` (called by
:func:`run_all`, the report and the CLI) imports the sections.

See ``docs/architecture.md`` ("How to add an experiment") and ``docs/conventions.md``.
"""

from __future__ import annotations

from dqhybrid.experiments.core.catalog import (
    CATALOG,
    EXPERIMENTS,
    SECTIONS,
    Catalog,
    Section,
    discover,
    register_experiment,
    register_section,
)
from dqhybrid.experiments.core.experiment import Experiment
from dqhybrid.experiments.core.result import ExperimentResult
from dqhybrid.experiments.core.runner import n_ticks, run_all, run_experiment
from dqhybrid.experiments.core.settings import Settings

__all__ = [
    "CATALOG",
    "EXPERIMENTS",
    "SECTIONS",
    "Catalog",
    "Section",
    "Experiment",
    "ExperimentResult",
    "Settings",
    "discover",
    "register_experiment",
    "register_section",
    "n_ticks",
    "run_all",
    "run_experiment",
]
