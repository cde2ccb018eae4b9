"""Monte Carlo at scale (experiments layer): the compiled batch kernel and parameter sweeps.

:func:`run_batch` simulates many sampled-data trajectories with the numba
kernel; :mod:`dqhybrid.montecarlo.sweep` expands a sweep file into cells and
chunks, distributes them (in-process, processes or Dask) and writes Parquet;
:func:`map_trials` runs any picklable trial function over trial ids on the same
backends (:mod:`dqhybrid.montecarlo.trials`), for plants off the compiled kernel.
See ``docs/conventions.md``.
"""

from dqhybrid.montecarlo.kernel import run_batch
from dqhybrid.montecarlo.trials import map_trials

__all__ = ["run_batch", "map_trials"]
