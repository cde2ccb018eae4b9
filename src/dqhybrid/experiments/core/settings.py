r"""What every experiment may read of a run's settings: the :class:`Settings` protocol.

A run of ``dqhybrid reproduce`` has one settings object, made by the main
section (the one of rank 0, the paper's:
:class:`dqhybrid.experiments.paper.PaperSettings`) through
:meth:`dqhybrid.experiments.core.Catalog.settings`. Every experiment may read
the fields of :class:`Settings` (how much to run, the root seed); the fields a
section adds are its own, and only its experiments read them. A section whose
experiments need a number of their own that the main section's settings do
not hold declares it in its own package (the torque section's
:data:`dqhybrid.experiments.torque.CONTROL_PERIOD`), not as a field of
another section's settings.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import Any, Protocol

__all__ = ["Settings"]


class Settings(Protocol):
    """What every experiment may read of a run's settings (a frozen dataclass in practice).

    Attributes
    ----------
    quick : bool
        The quick run (fewer seeds and coarser sampling; the test suite's end-to-end run).
    n_seeds : int
        Seeds per Monte Carlo cell.
    seed : int
        Root seed of the Monte Carlo cells (trial ``i`` draws from the stream of ``(seed, i)``).
    animations : bool
        Whether the plots layer renders a GIF of each manipulator run.
    """

    @property
    def quick(self) -> bool: ...

    @property
    def n_seeds(self) -> int: ...

    @property
    def seed(self) -> int: ...

    @property
    def animations(self) -> bool: ...

    def to_dict(self) -> dict[str, Any]:
        """The settings as a plain dict (``report.json``'s ``settings.paper``)."""
        ...

    def describe(self) -> str:
        """What the report's run line says of the settings beyond the seeds (sample periods, ...)."""
        ...
