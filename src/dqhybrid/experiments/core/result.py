r"""What one experiment produced: :class:`ExperimentResult` (plain data, JSON-ready but for ``series``).

It imports nothing of the framework, so that the claims (:mod:`.claims`), the
experiment (:mod:`.experiment`) and the report can all name it.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["ExperimentResult"]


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
