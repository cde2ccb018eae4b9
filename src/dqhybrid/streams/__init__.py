"""Random streams (layer 0): the per-trial noise of every simulation.

Two sources, both keyed by ``(seed, trial id)``: per-trial PCG64 generators
(``SeedSequence(seed, spawn_key=(trial,))``, :mod:`dqhybrid.streams.pcg`) and
a counter-based stream (Philox4x32-10 + ziggurat,
:mod:`dqhybrid.streams.counter`) whose normal ``n`` of a trial is computable
in any order; :mod:`dqhybrid.streams.sources` names them and draws a chunk of
the counter stream in the loops' layout, :mod:`dqhybrid.streams.fill` is the
compiled fill of such a chunk for a block of lanes. See ``docs/conventions.md``.
"""

from dqhybrid.streams.counter import standard_normal, standard_normals, trial_keys, trial_normals
from dqhybrid.streams.fill import fill_counter
from dqhybrid.streams.pcg import trial_rng
from dqhybrid.streams.sources import NOISE_SOURCES, TrialNormals, check_noise_source, check_seed, counter_normals

__all__ = [
    "trial_rng",
    "trial_keys",
    "trial_normals",
    "standard_normal",
    "standard_normals",
    "counter_normals",
    "TrialNormals",
    "fill_counter",
    "NOISE_SOURCES",
    "check_noise_source",
    "check_seed",
]
