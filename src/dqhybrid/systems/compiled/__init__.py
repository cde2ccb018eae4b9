r"""Compiled (numba) loops of the sampled-data rigid-body closed loop.

They run exactly the loop of
:func:`dqhybrid.hybrid.sampled.simulate_sampled_batch` (the numpy reference
path) on blocks of lanes, with the per-component laws and kernels compiled as
they are (:mod:`~dqhybrid.systems.compiled.common`):

* :mod:`~dqhybrid.systems.compiled.general`: every law and measurement model,
  component-major ``(8, L)`` state, the time loop outside the lane loops;
* :mod:`~dqhybrid.systems.compiled.fast`: the common case (hybrid or
  continuous twist, eta-Gaussian noise), 128 lanes packed in one array, one
  branch-free vectorised pass per step;
* :func:`step_span`, called from Python chunk by chunk
  (:func:`dqhybrid.montecarlo.kernel.run_batch` draws or fills each chunk's
  normals), picks the loop: the general one for step 0 (the initial memory is
  chosen there) and wherever the fast one does not apply.

Metrics are streamed (the fields of
:class:`~dqhybrid.hybrid.sampled.SampledSummary` plus ``v_increases``), so
memory is ``O(N + threads x block x chunk_steps)``, never ``O(N x steps)``.

Numba's on-disk cache does not notice edits of called functions in other
files, so every compiled entry point carries in its cache name the
:func:`dqhybrid.jit.source_tag` of all the files whose code it compiles
(each module's ``_SOURCES``; a test checks them against the functions the
entry points reach). There is one entry point per loop (general, fast with
each series, the counter fill of :mod:`dqhybrid.streams.fill`), so a cold run
compiles only the loops it uses: ~7 s for the common case on the PCG64
stream, ~9 s on the counter stream, instead of ~12.5 s and ~18 s for entry
points holding every loop.

See ``docs/conventions.md``.
"""

from dqhybrid.systems.compiled.common import FLUSH_EVERY, LANES, SUBNORMAL_FLUSH, V_INCREASE_TOL, final_bad, finish
from dqhybrid.systems.compiled.fast import N_FIELDS, block_buffers, fast_long_entry, fast_short_entry
from dqhybrid.systems.compiled.general import (
    MEAS_ADVERSARIAL,
    MEAS_ETA_GAUSSIAN,
    MEAS_ETA_GAUSSIAN_RENORM,
    MEAS_MANIFOLD,
    MEAS_NONE,
    MEAS_NORMALIZED_RANDOM,
    MEAS_OU_ETA,
    general_entry,
)

__all__ = [
    "step_span",
    "block_buffers",
    "finish",
    "final_bad",
    "general_entry",
    "fast_short_entry",
    "fast_long_entry",
    "FAST_NONE",
    "FAST_LONG",
    "FAST_SHORT",
    "LANES",
    "N_FIELDS",
    "FLUSH_EVERY",
    "SUBNORMAL_FLUSH",
    "V_INCREASE_TOL",
    "MEAS_NONE",
    "MEAS_ETA_GAUSSIAN",
    "MEAS_ETA_GAUSSIAN_RENORM",
    "MEAS_MANIFOLD",
    "MEAS_NORMALIZED_RANDOM",
    "MEAS_OU_ETA",
    "MEAS_ADVERSARIAL",
]

# Loop choices of step_span: general, fast with exp_series, fast with exp_series_short.
FAST_NONE = 0
FAST_LONG = 1
FAST_SHORT = 2


def step_span(fast, law, meas, prm, mprm, period, k0, nsteps, z, zoff, nz, x, sl, h0, y, S, angle_tol,
              translation_tol):
    """Advance ``nsteps`` samples from ``k0``: the fast loop where allowed, else the general one.

    ``sl`` holds the block's metric arrays, ``y`` (8, L) is scratch of the
    general loop, ``S`` (``N_FIELDS * LANES``, :func:`block_buffers`) the packed state of the fast loop,
    kept by the caller for the whole run. Returns the fast loop's count of
    steps beyond its series bound (0).
    """
    first = 0
    if not fast or k0 == 0:  # the initial memory is chosen at step 0: general path
        first = nsteps if not fast else 1
        general_entry(law, meas, prm, mprm, period, k0, first, z, zoff, nz, x, sl["m"], sl["ms"], h0, sl["n_sw"],
                      sl["first_sw"], sl["last_sw"], sl["effort"], sl["rot"], sl["last_bad"], sl["v_inc"], y,
                      angle_tol, translation_tol)
    if first >= nsteps:
        return 0
    if k0 + first == 1:  # x_1 (the fast loop checks every later state itself)
        final_bad(x, sl["last_bad"], 1, angle_tol, translation_tol)
    entry = fast_short_entry if fast == FAST_SHORT else fast_long_entry
    return entry(prm, mprm[0], period, k0 + first, nsteps - first, z, zoff + first * nz, nz, x, sl["m"], sl["n_sw"],
                 sl["first_sw"], sl["last_sw"], sl["effort"], sl["rot"], sl["last_bad"], sl["v_inc"], S, angle_tol,
                 translation_tol)
