"""``dqhybrid bench [--quick] [--json FILE]``: throughput of the Monte Carlo kernel and its baselines.

Also the blocks of :func:`dqhybrid.montecarlo.bench.run_bench`: dynamic level, sweeps and the
torque-level loop (real-time factor and per-sample split; when MuJoCo and Pinocchio are importable),
and the per-call latency of :class:`dqhybrid.control.Stepper` against a bare call of its compiled kernels.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bench",
        help="measure trajectory-steps/s of the kernel, numpy path and baselines, kinematic and dynamic; "
        "the sweep's end to end; the torque-level loop's real-time factor and split; "
        "the Stepper's per-call latency against a bare call of its compiled kernels",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="small sizes (under a minute; longer the first time, while the kernels compile)",
    )
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    p.set_defaults(command="bench")
    return p


def run(args: argparse.Namespace) -> int:
    from dqhybrid.cli.main import UsageError
    from dqhybrid.montecarlo.bench import format_table, run_bench

    if args.json:
        try:
            open(args.json, "a").close()
        except OSError as exc:
            raise UsageError(f"cannot write --json {args.json}: {exc.strerror}") from None
    result = run_bench(quick=args.quick, progress=lambda m: print(f"bench: {m} ...", file=sys.stderr))
    print(format_table(result))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0
