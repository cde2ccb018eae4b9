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
is reported. No plotting here. Every name below is importable from this package, as from the
single module it was. See ``docs/conventions.md``.
"""

from dqhybrid.montecarlo.bench.common import _REPEATS as _REPEATS  # the timed runs of each compiled measurement
from dqhybrid.montecarlo.bench.common import SIZES, machine
from dqhybrid.montecarlo.bench.dynamics import DYNAMICS, format_dynamics_table, run_dynamics_bench
from dqhybrid.montecarlo.bench.kinematic import run_kinematic_bench
from dqhybrid.montecarlo.bench.stepper import STEPPER_CASES, format_stepper_table, run_stepper_bench
from dqhybrid.montecarlo.bench.suite import format_table, run_bench
from dqhybrid.montecarlo.bench.sweep import SWEEP_FILES, format_sweep_table, run_sweep_bench
from dqhybrid.montecarlo.bench.torque import TORQUE_PARTS, format_torque_table, run_torque_bench

__all__ = [
    "machine",
    "run_bench",
    "run_kinematic_bench",
    "run_dynamics_bench",
    "run_sweep_bench",
    "format_table",
    "format_dynamics_table",
    "format_sweep_table",
    "run_torque_bench",
    "format_torque_table",
    "run_stepper_bench",
    "format_stepper_table",
    "STEPPER_CASES",
    "TORQUE_PARTS",
    "SIZES",
    "DYNAMICS",
    "SWEEP_FILES",
]
