"""Monte Carlo at scale (experiments layer): the compiled batch kernel and parameter sweeps.

:func:`run_batch` simulates many sampled-data trajectories with the numba
kernel; :mod:`dqhybrid.montecarlo.sweep` expands a sweep file into cells and
chunks, distributes them (in-process, processes or Dask) and writes Parquet.
See ``docs/conventions.md``.
"""

from dqhybrid.montecarlo.kernel import run_batch

__all__ = ["run_batch"]
