r"""The paper's settings: :class:`PaperSettings`, the run's settings (the main section makes them).

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["PaperSettings", "paper_settings"]


@dataclass(frozen=True)
class PaperSettings:
    """How much of the reproduction to run: the run's settings (the main section's, :class:`~dqhybrid.experiments.core.Settings`).

    Every experiment may read ``quick``, ``n_seeds``, ``seed`` and ``animations``; the sample periods,
    the hysteresis grid and the switching-signal seeds are the paper's experiments' own.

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

    def describe(self) -> str:
        """The report's run line on the sample periods (:meth:`dqhybrid.experiments.core.Settings.describe`)."""
        return f"default sample period {self.period} s; sensitivity periods {list(self.periods)} s"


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
