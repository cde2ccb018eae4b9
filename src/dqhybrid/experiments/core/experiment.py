r"""What an experiment of the reproduction is: the abstract :class:`Experiment`.

An experiment is one registered object (:func:`~dqhybrid.experiments.core.register_experiment`)
that knows its shipped scenario files, how many progress ticks it reports, how
to run, which claims its result answers, and what the report shows under its
claims (:meth:`Experiment.report_tables`, a hook: the report knows no
experiment by name). It lives in one module of a section package
(:mod:`dqhybrid.experiments.core.catalog`), which is all that adding one takes.

See ``docs/architecture.md`` ("How to add an experiment") and ``docs/conventions.md``.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar, cast

from dqhybrid.experiments.core.claims import not_run
from dqhybrid.experiments.core.result import ExperimentResult
from dqhybrid.experiments.core.settings import Settings
from dqhybrid.experiments.scenario import (
    Scenario,
    builtin_scenario_path,
    load_scenario,
    parse_scenario,
)

if TYPE_CHECKING:
    from dqhybrid.experiments.core.criteria import PrintedNoise

__all__ = ["Experiment"]

#: The settings an experiment reads: :class:`~dqhybrid.experiments.core.Settings`, or its section's own type.
S = TypeVar("S", bound=Settings)


class Experiment(abc.ABC, Generic[S]):
    """One experiment of the reproduction (abstract; each experiment is a final subclass).

    The type parameter is the settings it reads: ``Experiment[Settings]`` reads what every run has
    (``quick``, ``n_seeds``, ``seed``, ``animations``), ``Experiment[PaperSettings]`` the paper's
    sample periods too. A subclass sets the class attributes and implements :meth:`n_ticks`,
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
        The noise number the paper prints for it, if any (see :mod:`.criteria`).
    horizon_note : str
        A word on its horizon in the report's notes (``"stated"``: the text gives it).
    section : str or None
        The key of its report section (:data:`~dqhybrid.experiments.core.CATALOG`). ``None`` (the
        default): the section whose package holds the class's module, else the main section (rank 0).
    order : float
        Its place within its section (then its module's name, then registration order): the report's
        order, ``--only``'s.
    """

    name: ClassVar[str]
    title: ClassVar[str]
    label: ClassVar[str] = ""
    scenarios: ClassVar[tuple[str, ...]] = ()
    printed_noise: ClassVar[PrintedNoise | None] = None
    horizon_note: ClassVar[str] = ""
    section: ClassVar[str | None] = None
    order: ClassVar[float] = 0.0

    # ------------------------------------------------------------ interface
    @abc.abstractmethod
    def n_ticks(self, settings: S) -> int:
        """How many times :meth:`run` calls ``tick`` under ``settings`` (the progress bar's share)."""

    @abc.abstractmethod
    def run(self, settings: S, tick: Callable[[], object]) -> ExperimentResult:
        """Run the experiment; call ``tick()`` after each unit of work (:meth:`n_ticks` in all).

        Every simulation goes through :mod:`dqhybrid.experiments.core.runs`.
        """

    @abc.abstractmethod
    def statements(self) -> dict[str, str]:
        """``{claim id: statement}`` of every claim the experiment answers, in report order."""

    @abc.abstractmethod
    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        """The claim entries (:func:`dqhybrid.experiments.claims.claim`) of a result that can be judged."""

    def tables(self, result: ExperimentResult) -> list[str]:
        """Markdown lines the report shows under the claims of a result with status ``"ok"`` (default: none)."""
        return []

    def report_tables(self, result: ExperimentResult) -> list[str]:
        """Every Markdown line the report shows under the experiment's claims (the report's hook).

        Default: :meth:`tables` of a result with status ``"ok"``, none otherwise. An experiment that
        shows something whatever its status (a table of what a partial run measured) overrides this.
        """
        return self.tables(result) if result.status == "ok" else []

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
