"""The types and limits of a sweep: :class:`SweepSpec`, the errors, the size limits and the backends.

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

__all__ = [
    "BACKENDS",
    "MAX_STEPS_PER_TRIAL",
    "MAX_TRIALS",
    "MAX_TRAJ_STEPS",
    "MAX_CHUNKS",
    "CHUNK_TRAJ_STEPS",
    "MIN_CHUNK_TRIALS",
    "SweepError",
    "OutDirError",
    "SweepSpec",
]

BACKENDS = ("local", "processes", "dask")

#: Most samples per trial, ``round(horizon / period)``, in any cell.
MAX_STEPS_PER_TRIAL = 10**9
#: Most trials per cell.
MAX_TRIALS = 10**9
#: Most trajectory-steps of a sweep (trials x samples, summed over the cells): about a day at 1e8 per second.
MAX_TRAJ_STEPS = 10**13
#: Most chunks of a sweep (one Parquet file each; a cell is at least one chunk).
MAX_CHUNKS = 10**6
#: Default chunk size: enough trials for this many trajectory-steps (trials x samples)...
CHUNK_TRAJ_STEPS = 2**24
#: ... and at least this many trials (or all of the cell's); a file's ``chunk_trials`` overrides both.
MIN_CHUNK_TRIALS = 256


class SweepError(ValueError):
    """A bad sweep file; the message is one line naming file, key, value and what is allowed."""


class OutDirError(ValueError):
    """A result directory that cannot take a sweep's results; one line naming the path and why."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (see the module docstring). Picklable; hashable content via :attr:`digest`."""

    source: str
    seed: int
    trials: int
    chunk_trials: int | None  # None: sized by work (see chunk_plan)
    chattering_threshold: int
    angle_tol: float
    translation_tol: float
    base: dict[str, Any]
    grid: tuple[tuple[str, tuple[Any, ...]], ...]  # ((key, (values...)), ...)
    noise_source: str = "pcg64"

    @property
    def n_cells(self) -> int:
        return math.prod(len(v) for _, v in self.grid)  # (a Python int: no overflow however large the grid)

    @property
    def digest(self) -> str:
        """Hash of everything that determines the results (not the chunking)."""
        payload = {
            "seed": self.seed,
            "trials": self.trials,
            "base": self.base,
            "grid": [[k, list(v)] for k, v in self.grid],
            "tol": [self.angle_tol, self.translation_tol],
        }
        if self.noise_source != "pcg64":  # (digests of pcg64 sweeps are those of files without the key)
            payload["noise_source"] = self.noise_source
        initial = self.base["initial"] or {}  # (None: an arm, which starts from its plant table)
        if initial.get("kind") == "uniform_random":  # the random poses' stream (not the PCG64 one of old)
            payload["initial_stream"] = "counter"
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]
