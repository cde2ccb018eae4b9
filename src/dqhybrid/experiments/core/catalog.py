r"""The one catalog of the reproduction: the report's sections in rank order and their experiments.

A **section** is a package of :mod:`dqhybrid.experiments` (``paper``,
``dynamics``, ``tracking``, ``torque``, ...) whose ``__init__`` calls
:func:`register_section` once and then :func:`discover`, which imports every
module of the package whose name does not start with ``_``; each of those
modules defines one or more :class:`~dqhybrid.experiments.core.Experiment`
subclasses decorated with :func:`register_experiment`. Nothing lists the
sections or the experiments: :meth:`Catalog.load` imports every subpackage of
:mod:`dqhybrid.experiments` (a package that registers no section, as
``core`` and ``report``, is just imported), so a new experiment is one module
(and its scenario files) and a new section one package.

:data:`EXPERIMENTS` holds the experiments in report order: by their section's
rank, then their :attr:`~dqhybrid.experiments.core.Experiment.order`, then
their module's name, then registration order (within a module), whatever the
order the packages and modules are imported in.

The section of rank 0 is the report's **main** section (the paper's): its
title heads the report, its ``intro`` follows the title, its :attr:`Section.notes`
(the paper's "ambiguities of the text") and :attr:`Section.closing` end the
report, and its :attr:`Section.settings` makes the run's settings.

See ``docs/architecture.md`` ("How to add an experiment") and ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib
import itertools
import math
import pkgutil
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from dqhybrid.experiments.core.experiment import Experiment
from dqhybrid.experiments.core.settings import Settings
from dqhybrid.experiments.scenario import builtin_scenarios
from dqhybrid.params import Registry

__all__ = [
    "Section",
    "Catalog",
    "CATALOG",
    "EXPERIMENTS",
    "SECTIONS",
    "register_section",
    "register_experiment",
    "discover",
]

#: The package whose subpackages :meth:`Catalog.load` imports.
EXPERIMENTS_PACKAGE = "dqhybrid.experiments"

_E = TypeVar("_E", bound=Experiment)


@dataclass(frozen=True)
class Section:
    """One section of the report: a package of experiments.

    Attributes
    ----------
    key : str
        What its experiments' ``section`` names (``"paper"``, ``"dynamics"``).
    title : str
        Its heading (for the main section: the report's title).
    intro : str
        The paragraph under the heading (Markdown).
    rank : float
        Its place among the sections (the main section's is 0).
    package : str
        The package that registered it (an experiment defined there joins it without naming it).
    short : str
        How ``dqhybrid reproduce --help`` names it (default: the title).
    notes : callable or None
        ``notes(settings) -> [(title, text)]``: the report's numbered notes after the sections (the
        paper's "ambiguities of the text and how they are resolved"; read from the main section).
    notes_title : str
        Their heading.
    notes_toc : str
        Their entry in the HTML page's table of contents (default: :attr:`notes_title`).
    closing : tuple of (str, str) or None
        ``(heading, text)`` of the report's last section (read from the main section).
    settings : callable or None
        ``settings(quick) -> Settings``: the run's settings (read from the main section).
    settings_type : type or None
        The dataclass of those settings, to read them back from ``report.json``.
    """

    key: str
    title: str
    intro: str
    rank: float
    package: str = ""
    short: str = ""
    notes: Callable[[Settings], list[tuple[str, str]]] | None = None
    notes_title: str = "Notes"
    notes_toc: str = ""
    closing: tuple[str, str] | None = None
    settings: Callable[[bool], Settings] | None = None
    settings_type: type | None = None

    @property
    def name(self) -> str:
        """:attr:`short`, or the title."""
        return self.short or self.title


class Catalog:
    """The sections in rank order and the experiments in report order (one instance: :data:`CATALOG`)."""

    def __init__(self) -> None:
        self.experiments = Registry("experiment")
        self._sections: dict[str, Section] = {}
        self._registered_at: dict[str, int] = {}
        self._sequence = itertools.count()
        self._loaded = False

    # ------------------------------------------------------------ sections
    @property
    def sections(self) -> dict[str, Section]:
        """``{key: Section}`` in rank order (a copy)."""
        return dict(self._sections)

    @property
    def main(self) -> Section:
        """The main section (the lowest rank; the paper's).

        Raises
        ------
        LookupError
            If no section is registered.
        """
        if not self._sections:
            raise LookupError("no report section is registered (expected dqhybrid.experiments.paper's)")
        return next(iter(self._sections.values()))

    def add_section(self, section: Section) -> Section:
        """Register ``section``; see :func:`register_section`."""
        if not isinstance(section.key, str) or not section.key.isidentifier():
            raise ValueError(f"Expected a section key that is an identifier, got {section.key!r}")
        if section.key in self._sections:
            raise ValueError(f"Expected a new section key, got {section.key!r} (taken: {list(self._sections)})")
        if not (isinstance(section.rank, (int, float)) and math.isfinite(section.rank) and section.rank >= 0):
            raise ValueError(f"Expected a section rank >= 0 and finite (the main section's is 0), got {section.rank!r}")
        taken = {s.rank: k for k, s in self._sections.items()}
        if section.rank in taken:
            raise ValueError(
                f"Expected a rank no other section has, got {section.rank!r} (section {taken[section.rank]!r})"
            )
        items = {**self._sections, section.key: section}
        self._sections = dict(sorted(items.items(), key=lambda kv: kv[1].rank))
        self._sort()
        return section

    def section_of(self, experiment: Experiment | str) -> str:
        """The section key of an experiment (or of a registered name; the main section's for an unknown name)."""
        if isinstance(experiment, str):
            if experiment not in self.experiments:
                return self.main.key if self._sections else ""
            experiment = self.experiments[experiment]
        if experiment.section is not None:
            return experiment.section
        module = type(experiment).__module__
        for key, s in self._sections.items():
            if s.package and (module == s.package or module.startswith(s.package + ".")):
                return key
        return self.main.key if self._sections else ""

    def groups(self, names: Iterable[str]) -> dict[str, list[str]]:
        """``{section key: [names]}`` of ``names`` (in their order), sections in rank order, empty ones left out."""
        by: dict[str, list[str]] = {}
        for n in names:
            by.setdefault(self.section_of(n), []).append(n)
        return {k: by[k] for k in [*self._sections, *by] if k in by}

    # ------------------------------------------------------------ experiments
    def add_experiment(self, cls: type[_E]) -> type[_E]:
        """Register one instance of ``cls``; see :func:`register_experiment`."""
        if not (isinstance(cls, type) and issubclass(cls, Experiment)):
            raise TypeError(f"Expected an Experiment subclass, got {cls!r}")
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"Expected {cls.__name__}.name to be a non-empty str, got {name!r}")
        shipped = builtin_scenarios()
        unknown = [s for s in cls.scenarios if s not in shipped]
        if unknown:
            raise ValueError(f"{cls.__name__}.scenarios: expected shipped scenario names, got {unknown}")
        self.experiments.register(cls(), name=name)
        self._registered_at[name] = next(self._sequence)
        self._sort()
        return cls

    def _sort(self) -> None:
        ranks = {k: s.rank for k, s in self._sections.items()}
        self.experiments.sort(
            lambda name, exp: (
                ranks.get(self.section_of(exp), math.inf),
                exp.order,
                type(exp).__module__,
                self._registered_at.get(name, math.inf),
            )
        )

    # ------------------------------------------------------------ loading and settings
    def load(self) -> Catalog:
        """Import every subpackage of :mod:`dqhybrid.experiments` once (each section registers itself), and
        the plugins' sections and experiments (:mod:`dqhybrid.plugins`; deferred while dqhybrid is imported).

        Returns the catalog. Cheap after the first call.
        """
        if not self._loaded:
            self._loaded = True  # first: a section's package may ask for the catalog while it is imported
            parent = importlib.import_module(EXPERIMENTS_PACKAGE)
            for m in sorted(pkgutil.iter_modules(parent.__path__), key=lambda m: m.name):
                if m.ispkg and not m.name.startswith("_"):
                    importlib.import_module(f"{EXPERIMENTS_PACKAGE}.{m.name}")
        len(self.experiments)  # listing the registry loads the plugins (once), which may add sections
        return self

    def settings(self, quick: bool = False) -> Settings:
        """The run's settings, made by the main section (full, or ``quick``).

        Raises
        ------
        LookupError
            If the main section declares no settings.
        """
        make = self.main.settings
        if make is None:
            raise LookupError(f"the main section {self.main.key!r} declares no settings")
        return make(quick)

    def __iter__(self) -> Iterator[Section]:
        return iter(list(self._sections.values()))

    def __repr__(self) -> str:
        return f"Catalog(sections={list(self._sections)}, experiments={list(self.experiments)})"


#: The one catalog.
CATALOG = Catalog()

#: The registered experiments by name, in report order (``CATALOG.experiments``).
EXPERIMENTS = CATALOG.experiments


class _SectionsView(Mapping[str, tuple[str, str]]):
    """``{key: (title, intro)}`` of the sections beyond the main one, in rank order (the old ``SECTIONS``)."""

    def _items(self) -> dict[str, tuple[str, str]]:
        secs = CATALOG.sections
        main = next(iter(secs), None)
        return {k: (s.title, s.intro) for k, s in secs.items() if k != main}

    def __getitem__(self, key: str) -> tuple[str, str]:
        return self._items()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items())

    def __len__(self) -> int:
        return len(self._items())


#: The sections beyond the main one: key -> (title, intro), in rank order (read-only, live).
SECTIONS: Mapping[str, tuple[str, str]] = _SectionsView()


def register_section(key: str, title: str, intro: str, rank: float, **more: Any) -> Section:
    """Declare the report section of the calling package (an experiment of the package joins it).

    Parameters
    ----------
    key : str
        The section's key (an identifier, unique).
    title, intro : str
        Its heading and its introduction (Markdown).
    rank : float
        Its place (``>= 0``, unique; rank 0 is the main section, the paper's).
    **more
        The other fields of :class:`Section` (``package``: pass ``__name__``; ``short``, ``notes``,
        ``notes_title``, ``closing``, ``settings``, ``settings_type``).

    Returns
    -------
    Section

    Raises
    ------
    ValueError
        If the key is taken or not an identifier, or the rank is negative, not finite or taken.
    """
    return CATALOG.add_section(Section(key, title, intro, rank, **more))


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
    return CATALOG.add_experiment(cls)


def discover(package: str, path: Iterable[str]) -> list[str]:
    """Import every module of ``package`` (its ``__path__``) whose name does not start with ``_``, in name order.

    A section's ``__init__`` calls ``discover(__name__, __path__)`` after :func:`register_section`;
    each module registers its experiments. Returns the imported modules' names.
    """
    names = sorted(m.name for m in pkgutil.iter_modules(list(path)) if not m.name.startswith("_") and not m.ispkg)
    for n in names:
        importlib.import_module(f"{package}.{n}")
    return [f"{package}.{n}" for n in names]
