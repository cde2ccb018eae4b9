"""Scenario files, single runs and the reproduction of the paper (layer 4, with ``montecarlo``).

:mod:`~dqhybrid.experiments.scenario` loads and validates scenario TOML files,
:mod:`~dqhybrid.experiments.run` simulates one and writes its results,
:mod:`~dqhybrid.experiments.core` is the experiment framework and its catalog of
sections, peers that import only it: :mod:`~dqhybrid.experiments.paper` (the
paper's six experiments and the sensitivity study), ``dynamics``, ``tracking``
and ``torque``; :mod:`~dqhybrid.experiments.report` turns their measurements
into claims with computed verdicts. Nothing here imports matplotlib (figures
live in :mod:`dqhybrid.plots.paper`). See ``docs/reproduction.md`` and
``docs/conventions.md``.
"""

from dqhybrid.experiments.output import OutputExistsError, atomic_output_dir
from dqhybrid.experiments.run import MissingComponentError, RunResult, run_scenario, write_run
from dqhybrid.experiments.scenario import (
    Scenario,
    ScenarioError,
    builtin_scenario_path,
    builtin_scenarios,
    load_scenario,
    loads_scenario,
    parse_scenario,
    project_initial_pose,
)

__all__ = [
    "MissingComponentError",
    "OutputExistsError",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "atomic_output_dir",
    "builtin_scenario_path",
    "builtin_scenarios",
    "load_scenario",
    "loads_scenario",
    "parse_scenario",
    "project_initial_pose",
    "run_scenario",
    "write_run",
]
