"""Random streams (layer 0): the per-trial noise of every simulation.

Two sources, both keyed by ``(seed, trial id)``: per-trial PCG64 generators
(``SeedSequence(seed, spawn_key=(trial,))``) and a counter-based stream
(Philox4x32-10 + ziggurat) whose normal ``n`` of a trial is computable in any
order. See ``docs/conventions.md``.
"""
