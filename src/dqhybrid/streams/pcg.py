"""Per-trial PCG64 streams: the default noise source of every simulation.

Trial ``t`` under root seed ``seed`` draws its standard normals from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(t,)))`` in time
order, so its result depends on ``(seed, t)`` alone, never on the batch,
thread or worker it runs in. The counter-based stream of
:mod:`dqhybrid.streams.counter` uses the same seed tree for its keys.
See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["trial_rng"]


def trial_rng(seed: int | Sequence[int] | None, trial: int) -> np.random.Generator:
    """The noise stream of trial ``trial``: ``default_rng(SeedSequence(seed, spawn_key=(trial,)))``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(trial),)))
