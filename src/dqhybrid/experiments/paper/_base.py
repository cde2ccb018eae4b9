r"""What an experiment of the reproduction is: :class:`Experiment`, its registry, and the loop that runs them.

An experiment is one registered object that knows its shipped scenario
files, how many progress ticks it reports, how to run, and which claims of
the paper its result answers. :data:`EXPERIMENTS` holds them in report order
(registration order); ``dqhybrid reproduce`` takes its ``--only`` choices,
its progress total and the report's sections from it.

See ``docs/reproduction.md`` ("How to add an experiment") and ``docs/conventions.md``.
"""

from __future__ import annotations

import abc
import itertools
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar, cast

from dqhybrid.experiments.claims import not_run
from dqhybrid.experiments.paper import _runs
from dqhybrid.experiments.run import MissingComponentError
from dqhybrid.experiments.scenario import (
    Scenario,
    builtin_scenario_path,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
)
from dqhybrid.params import Registry

if TYPE_CHECKING:
    from dqhybrid.experiments.paper._shared import PrintedNoise

__all__ = [
    "PaperSettings",
    "paper_settings",
    "ExperimentResult",
    "Experiment",
    "EXPERIMENTS",
    "register_experiment",
    "run_experiment",
    "run_all",
    "n_ticks",
    "SECTIONS",
    "register_section",
]


@dataclass(frozen=True)
class PaperSettings:
    """How much of the reproduction to run.

    Attributes
    ----------
    quick : bool
        Fewer seeds and coarser sampling (the test suite's end-to-end run).
    n_seeds : int
        Seeds per Monte Carlo cell (``>= 100`` in the full run).
    periods : tuple of float
        Controller sample periods of the sensitivity study (s).
    period : float
        Default sample period (s) of the representative runs and main claims.
    delta_grid : tuple of float
        Hysteresis widths of experiment 3.
    manipulator_period : float
        Sample period of the manipulator runs under noise (experiment 6, s).
    exp5_period : float
        Sample period of experiment 5 (s): DQ Robotics' pseudoinverse law
        leaves ``x_d = -x_m`` with a large joint rate, so the period must
        resolve it (the report checks the largest per-sample rotation).
    n_time_seeds : int
        Seeds whose switching signal is kept for "switches over time" (Fig. 4).
    animations : bool
        Whether the plots layer renders a GIF of each manipulator run.
    seed : int
        Root seed of the Monte Carlo cells (trial ``i`` draws from ``SeedSequence(seed, spawn_key=(i,))``).
    """

    quick: bool = False
    n_seeds: int = 100
    periods: tuple[float, ...] = (0.1, 0.01, 0.001)
    period: float = 0.01
    delta_grid: tuple[float, ...] = (0.01, 0.03, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    manipulator_period: float = 0.01
    exp5_period: float = 0.001
    n_time_seeds: int = 50
    animations: bool = True
    seed: int = 20170128

    def to_dict(self) -> dict[str, Any]:
        """The settings as a plain dict (for manifests and ``report.json``)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def paper_settings(quick: bool = False) -> PaperSettings:
    """The full run's settings, or the quick run's (``quick=True``)."""
    if quick:
        return PaperSettings(
            quick=True,
            n_seeds=24,
            periods=(0.1, 0.02),
            period=0.02,
            delta_grid=(0.02, 0.1, 0.2, 0.3),
            manipulator_period=0.05,
            exp5_period=0.002,
            n_time_seeds=12,
            animations=False,
        )
    return PaperSettings()


@dataclass(frozen=True)
class ExperimentResult:
    """What one experiment produced.

    Attributes
    ----------
    name, title : str
        The experiment's registered name and its report heading.
    status : str
        ``"ok"``, ``"partial (...)"`` or ``"not run (missing component: ...)"``.
    settings : dict
        What was run (gains, initial state and its projection distance, noise
        readings, sample periods, seeds, horizons), JSON-ready.
    measured : dict
        Plain numbers (JSON-ready) from which the experiment's claims are judged.
    series : dict
        Arrays for the figures (drawn by :mod:`dqhybrid.plots.paper`).
    elapsed_s : float
        Wall time of the run (s).
    """

    name: str
    title: str
    status: str
    settings: dict[str, Any] = field(default_factory=dict)
    measured: dict[str, Any] = field(default_factory=dict)
    series: dict[str, Any] = field(default_factory=dict)
    elapsed_s: float = 0.0


class Experiment(abc.ABC):
    """One experiment of the reproduction (abstract; each experiment is a final subclass).

    A subclass sets the class attributes and implements :meth:`n_ticks`,
    :meth:`run`, :meth:`statements` and :meth:`judge`, and is registered once
    with :func:`register_experiment`. Every parameter it runs with comes from
    its scenario files (:meth:`load`); thresholds are named constants of its
    module, from which both the rules and the statements are formatted.

    Attributes
    ----------
    name : str
        The name in ``--only``, ``report.json`` and ``experiments/NAME.json``.
    title : str
        The report's heading.
    label : str
        How the paper's text and the report's notes refer to it (``"#1"``).
    scenarios : tuple of str
        The shipped scenario files it uses (file stems).
    printed_noise : PrintedNoise or None
        The noise number the paper prints for it, if any (see :mod:`._shared`).
    horizon_note : str
        A word on its horizon in the report's notes (``"stated"``: the text gives it).
    section : str
        The report's section: ``"paper"`` (the paper's experiments) or a key of :data:`SECTIONS`
        (beyond the paper: ``"dynamics"``, ``"tracking"``).
    """

    name: ClassVar[str]
    title: ClassVar[str]
    label: ClassVar[str] = ""
    scenarios: ClassVar[tuple[str, ...]] = ()
    printed_noise: ClassVar[PrintedNoise | None] = None
    horizon_note: ClassVar[str] = ""
    section: ClassVar[str] = "paper"

    # ------------------------------------------------------------ interface
    @abc.abstractmethod
    def n_ticks(self, settings: PaperSettings) -> int:
        """How many times :meth:`run` calls ``tick`` under ``settings`` (the progress bar's share)."""

    @abc.abstractmethod
    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        """Run the experiment; call ``tick()`` after each unit of work (:meth:`n_ticks` in all).

        Every simulation goes through :mod:`dqhybrid.experiments.paper._runs`.
        """

    @abc.abstractmethod
    def statements(self) -> dict[str, str]:
        """``{claim id: statement}`` of every claim the experiment answers, in report order."""

    @abc.abstractmethod
    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        """The claim entries (:func:`dqhybrid.experiments.claims.claim`) of a result that can be judged."""

    def tables(self, result: ExperimentResult) -> list[str]:
        """Markdown lines the report shows under the experiment's claims (default: none)."""
        return []

    # ------------------------------------------------------------ shared behaviour
    def judgeable(self, result: ExperimentResult) -> bool:
        """Whether ``result`` holds what :meth:`judge` needs (default: it ran, status ``"ok"``)."""
        return result.status == "ok"

    def claims(self, result: ExperimentResult) -> list[dict[str, Any]]:
        """The claim entries of ``result``: judged, or "not run" entries naming its status."""
        if not self.judgeable(result):
            return [not_run(cid, self.name, st, result.status) for cid, st in self.statements().items()]
        return self.judge(result)

    def load(self, name: str, **overrides: Any) -> Scenario:
        """One of :attr:`scenarios`, with ``{"section.key": value}`` or ``{"section": table}`` overrides.

        The overridden document is validated again like a file.

        Raises
        ------
        ValueError
            If ``name`` is not one of the experiment's :attr:`scenarios`.
        """
        if name not in self.scenarios:
            raise ValueError(f"Expected one of {self.name}'s scenarios {list(self.scenarios)}, got {name!r}")
        base = load_scenario(builtin_scenario_path(name))
        if not overrides:
            return base
        data = {k: dict(v) for k, v in cast("dict[str, Any]", base.raw).items()}  # a parsed file has its raw
        for dotted, value in overrides.items():
            if "." not in dotted:  # a whole section, e.g. {"noise": {"kind": "none"}}
                data[dotted] = dict(value)
                continue
            sec, key = dotted.split(".", 1)
            data.setdefault(sec, {})[key] = value
        return parse_scenario(data, source=f"{base.source} (+ overrides {sorted(overrides)})")

    def horizons(self) -> list[float]:
        """The distinct horizons (s) of its scenario files, in file order."""
        return list(dict.fromkeys(self.load(n).horizon for n in self.scenarios))

    def robots(self) -> list[str | None]:
        """The robots (names in :mod:`dqhybrid.robots`) of its manipulator scenarios."""
        plants = [self.load(n).plant for n in self.scenarios]
        return list(dict.fromkeys(p.robot for p in plants if p.kind == "manipulator"))

    def result(
        self,
        status: str = "ok",
        settings: dict[str, Any] | None = None,
        measured: dict[str, Any] | None = None,
        series: dict[str, Any] | None = None,
    ) -> ExperimentResult:
        """An :class:`ExperimentResult` with this experiment's name and title."""
        return ExperimentResult(self.name, self.title, status, settings or {}, measured or {}, series or {})

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


_E = TypeVar("_E", bound="Experiment")

#: The registered experiments by name, in report order.
EXPERIMENTS = Registry("experiment")

#: The report's sections beyond the paper, in report order (their rank): key -> (title, introduction).
SECTIONS: dict[str, tuple[str, str]] = {}
_SECTION_RANK: dict[str, float] = {"paper": 0.0}
_SEQUENCE = itertools.count()
_REGISTERED_AT: dict[str, int] = {}


def register_section(key: str, title: str, intro: str, rank: float) -> None:
    """Declare a report section beyond the paper (an experiment joins it with ``section = key``).

    ``rank`` (> 0; the paper's experiments are rank 0) orders the sections and their experiments in
    :data:`EXPERIMENTS` and the report, whatever the order the packages are imported in.
    """
    if key in _SECTION_RANK:
        raise ValueError(f"Expected a new section key, got {key!r} (taken: {list(_SECTION_RANK)})")
    if not rank > 0:
        raise ValueError(f"Expected a rank > 0 (the paper's is 0), got {rank!r}")
    _SECTION_RANK[key] = float(rank)
    SECTIONS[key] = (title, intro)
    ordered = sorted(SECTIONS, key=lambda k: _SECTION_RANK[k])
    items = dict(SECTIONS)
    SECTIONS.clear()
    SECTIONS.update({k: items[k] for k in ordered})
    _sort_experiments()


def _sort_experiments() -> None:
    """The registry in report order: by section rank, then in registration order within a section."""
    EXPERIMENTS.sort(
        lambda name, exp: (
            _SECTION_RANK.get(getattr(exp, "section", "paper"), math.inf),
            _REGISTERED_AT.get(name, math.inf),
        )
    )


def register_experiment(cls: type[_E]) -> type[_E]:
    """Class decorator: register one instance of an :class:`Experiment` subclass under its ``name``.

    Returns the class. Remove a registration with ``EXPERIMENTS.unregister(name)``.

    Raises
    ------
    TypeError
        If ``cls`` is not a concrete :class:`Experiment` subclass with a name.
    ValueError
        If another experiment has that name, or a scenario it names is not shipped.
    """
    if not (isinstance(cls, type) and issubclass(cls, Experiment)):
        raise TypeError(f"Expected an Experiment subclass, got {cls!r}")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name:
        raise TypeError(f"Expected {cls.__name__}.name to be a non-empty str, got {name!r}")
    shipped = builtin_scenarios()
    unknown = [s for s in cls.scenarios if s not in shipped]
    if unknown:
        raise ValueError(f"{cls.__name__}.scenarios: expected shipped scenario names, got {unknown}")
    EXPERIMENTS.register(cls(), name=name)
    _REGISTERED_AT[name] = next(_SEQUENCE)
    _sort_experiments()
    return cls


def n_ticks(settings: PaperSettings, name: str) -> int:
    """Progress units the experiment ``name`` reports (for a progress bar's total)."""
    return EXPERIMENTS[name].n_ticks(settings)


def run_experiment(name: str, settings: PaperSettings, tick: Callable[[], object] | None = None) -> ExperimentResult:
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
    settings: PaperSettings,
    only: Iterable[str] | None = None,
    tick: Callable[[], object] | None = None,
    on_start: Callable[[str], object] | None = None,
) -> tuple[dict[str, ExperimentResult], dict[str, str]]:
    """Run the experiments (all registered, or those named in ``only``); returns ``(results, backend_info)``.

    ``tick()`` is called after each unit of work (progress bars), ``on_start(name)``
    before each experiment. ``backend_info`` names what ran the Monte Carlo
    cells (``{"monte_carlo_backend": ..., "note": ...}``).
    """
    names = list(EXPERIMENTS) if not only else list(only)
    robots = {n: EXPERIMENTS[n].robots() for n in names}
    warm = None
    if any(robots.values()) and not all(robots.values()):
        from dqhybrid.experiments.warmup import start_robot_warmup

        # the second core compiles the robot kernels while the first runs the other experiments
        warm = start_robot_warmup(sorted({r for rs in robots.values() for r in rs}))
    results: dict[str, ExperimentResult] = {}
    with _runs.backend_log() as used:
        for n in names:
            if robots[n] and warm is not None:
                warm.join(timeout=60)
                warm = None
            if on_start is not None:
                on_start(n)
            results[n] = run_experiment(n, settings, tick)
    backends = list(dict.fromkeys(used))
    return results, {"monte_carlo_backend": " + ".join(backends) or "none used", "note": ""}
