r"""The compiled backend of :func:`dqhybrid.systems.simulate` (numba).

* :mod:`~dqhybrid.systems.compiled.generic`: one loop for every combination
  of plant, controller, measurement model and reference that has per-element
  kernels, which it calls as first-class functions: compiled once, a new
  component needs no change here;
* :mod:`~dqhybrid.systems.compiled.run`: the driver: blocks of lanes on
  threads, the per-trial noise chunk by chunk, saved samples or streaming
  summaries (memory ``O(N + threads x block x chunk_steps)``), and the
  registered special cases;
* :mod:`~dqhybrid.systems.compiled.job`: what the driver and the special
  cases share: the job of a call, the compiled kernels of a combination, the
  registry :data:`~dqhybrid.systems.compiled.job.SPECIAL_CASES`, the
  summaries (imports run one way: ``run`` -> ``special*`` -> ``job``);
* :mod:`~dqhybrid.systems.compiled.special` registers the paper's common case
  (kinematic rigid body, hybrid or continuous law, eta-Gaussian noise) on
  :mod:`~dqhybrid.systems.compiled.fast`, 128 lanes packed in one array, one
  branch-free vectorised pass per step; :mod:`~dqhybrid.systems.compiled.special_dynamics`
  the dynamic level's on :mod:`~dqhybrid.systems.compiled.fast_dynamics`;
* :mod:`~dqhybrid.systems.compiled.common`: what the loops share (the compiled
  laws, the convergence test, the subnormal flush).

Numba's on-disk cache does not notice edits of called functions in other
files, so every compiled entry point carries in its cache name the
:func:`dqhybrid.jit.source_tag` of all the files whose code it compiles
(each module's ``_SOURCES``; a test checks them against the functions the
entry points reach); a kernel of a registered kernel module carries the tag
of the sources it compiles in (:func:`dqhybrid.jit.kernel_sources`). A cold
run compiles only what it uses.

See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from dqhybrid.systems.compiled.common import FLUSH_EVERY, LANES, SUBNORMAL_FLUSH, V_INCREASE_TOL, final_bad, finish
from dqhybrid.systems.compiled.fast import N_FIELDS, block_buffers, fast_long_entry, fast_short_entry

__all__ = [
    "block_buffers",
    "finish",
    "final_bad",
    "fast_short_entry",
    "fast_long_entry",
    "LANES",
    "N_FIELDS",
    "FLUSH_EVERY",
    "SUBNORMAL_FLUSH",
    "V_INCREASE_TOL",
]
