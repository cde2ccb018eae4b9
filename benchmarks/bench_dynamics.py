"""Throughput of the dynamic-level loop: the torque-driven rigid body under the hybrid pose wrench law.

Reports, in one process (trajectory-steps per second, compilation excluded),
Filipe and Tsiotras's spacecraft (``RigidBodyDynamics``, one CF4 step per
sample, T = 1 ms) under ``HybridPoseWrench``:

- ``dynamics``: the compiled backend's packed fast loop with Gaussian noise on
  the measured ``eta`` and on the measured body twist (counter noise stream);
- ``dynamics_physics``: the same without noise;
- ``dynamics_pcg64``: the same noise drawn per trial by numpy's PCG64;
- ``dynamics_numpy``: the noisy case on the numpy backend (the baseline);

and the ratios of ``dynamics`` over each. ``dqhybrid bench`` reports the same
measurements in its ``dynamics`` block.

Run: ``python benchmarks/bench_dynamics.py [--quick] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import sys

from dqhybrid.montecarlo.bench import format_dynamics_table, machine, run_dynamics_bench


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes (a few seconds)")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = p.parse_args(argv)
    result = run_dynamics_bench(quick=args.quick, progress=lambda m: print(f"bench: {m} ...", file=sys.stderr))
    result["machine"] = machine()
    print(format_dynamics_table(result))
    m = result["machine"]
    print(f"machine: {m['cpu']}, {m['cpus_available']} CPUs, load average {m.get('loadavg')}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
