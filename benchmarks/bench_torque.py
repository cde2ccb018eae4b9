"""One torque-level closed loop (Franka Panda, 1 kHz, MuJoCo physics, Pinocchio dynamics): real time and split.

Usage: ``python benchmarks/bench_torque.py [--horizon S] [--repeats R] [--json FILE]``

For each structure of :class:`dqhybrid.robots.ManipulatorDynamics` (``body_twist``:
the computed-torque inner loop under ``HybridHysteresis``; ``wrench``: task-space
inverse dynamics under ``HybridPoseWrench``) it prints the real-time factor of
``simulate`` on the ``hosted`` backend (simulated time over wall time, best of the
repeats, after an untimed warm-up run) and each sample's microseconds split into
MuJoCo physics, Pinocchio dynamics and kinematics, the law's compiled kernels and
the rest, each part replayed alone on the run's saved values in the same process
(see :func:`dqhybrid.montecarlo.bench.run_torque_bench`). One thread: the loop is
Python, one sample after another. ``(cpu)`` is the real-time factor on the thread's CPU time
(the same on free CPUs; higher where other processes share them). Timings are only compared
within one run.
"""

import argparse
import json
import sys
from pathlib import Path

from dqhybrid.montecarlo.bench import format_torque_table, run_torque_bench


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizon", type=float, default=5.0, help="simulated seconds per run (default 5)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    result = run_torque_bench(
        horizon=args.horizon, repeats=args.repeats, progress=lambda m: print(f"bench: {m} ...", file=sys.stderr)
    )
    print(format_torque_table(result))
    m = result["machine"]
    print(f"machine: {m['cpu']}, {m['cpus_available']} CPUs, load average {m.get('loadavg')}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
