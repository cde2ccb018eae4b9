"""Throughput and latency benchmarks (used by ``dqhybrid bench`` and ``benchmarks/``).

One module per benchmark, each with its ``run_*_bench`` and ``format_*_table``:

* :mod:`~dqhybrid.montecarlo.bench.kinematic`: trajectory-steps per second of the
  kinematic sampled-data loop (the compiled kernel, counter and PCG64 noise) against the numpy
  path, a DQ Robotics loop and ``solve_ivp`` restarted at every sample;
* :mod:`~dqhybrid.montecarlo.bench.dynamics`: the same at the dynamic level (the ``dynamics``
  block: a spacecraft under the hybrid wrench law);
* :mod:`~dqhybrid.montecarlo.bench.sweep`: a sweep end to end against its kernel (``sweep``);
* :mod:`~dqhybrid.montecarlo.bench.torque`: the torque-level Panda's real-time factor and
  per-sample split (``torque``, where MuJoCo and Pinocchio are importable);
* :mod:`~dqhybrid.montecarlo.bench.stepper`: the per-call latency of
  :class:`dqhybrid.control.Stepper` against a bare call of its kernels (``stepper``);

and the shared code: :mod:`~dqhybrid.montecarlo.bench.common` (:data:`SIZES`, the cases, the
repeats, :func:`machine`) and :mod:`~dqhybrid.montecarlo.bench.suite` (:func:`run_bench`, every
block in one run, and :func:`format_table`, its report). Other processes may load the machine:
each compiled measurement is repeated (best kept, every run in the JSON) and the load average
is reported. No plotting here. Every name of the single module this package was is importable
from it (re-exported by name, ``import x as x``: the package has no ``__all__``, since it is not part
of the documented API, ``docs/_hooks/api_names.py``). See ``docs/conventions.md``.
"""

from dqhybrid.montecarlo.bench.common import _REPEATS as _REPEATS
from dqhybrid.montecarlo.bench.common import SIZES as SIZES
from dqhybrid.montecarlo.bench.common import machine as machine
from dqhybrid.montecarlo.bench.dynamics import DYNAMICS as DYNAMICS
from dqhybrid.montecarlo.bench.dynamics import format_dynamics_table as format_dynamics_table
from dqhybrid.montecarlo.bench.dynamics import run_dynamics_bench as run_dynamics_bench
from dqhybrid.montecarlo.bench.kinematic import (
    run_kinematic_bench as run_kinematic_bench,
)
from dqhybrid.montecarlo.bench.stepper import STEPPER_CASES as STEPPER_CASES
from dqhybrid.montecarlo.bench.stepper import format_stepper_table as format_stepper_table
from dqhybrid.montecarlo.bench.stepper import run_stepper_bench as run_stepper_bench
from dqhybrid.montecarlo.bench.suite import format_table as format_table
from dqhybrid.montecarlo.bench.suite import run_bench as run_bench
from dqhybrid.montecarlo.bench.sweep import SWEEP_FILES as SWEEP_FILES
from dqhybrid.montecarlo.bench.sweep import format_sweep_table as format_sweep_table
from dqhybrid.montecarlo.bench.sweep import run_sweep_bench as run_sweep_bench
from dqhybrid.montecarlo.bench.torque import TORQUE_PARTS as TORQUE_PARTS
from dqhybrid.montecarlo.bench.torque import format_torque_table as format_torque_table
from dqhybrid.montecarlo.bench.torque import run_torque_bench as run_torque_bench
