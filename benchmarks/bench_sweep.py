"""End-to-end ``dqhybrid sweep`` throughput against the kernel's own on the same trials, in one run.

Usage: ``python benchmarks/bench_sweep.py [--trials N] [--repeats R] [--cli] [--json FILE]``

For each shipped sweep file (``hysteresis_map.toml``, ``discontinuous_map.toml``)
it prints the end-to-end traj-steps/s of ``run_sweep`` (local backend,
default chunking, summary written; after an untimed warm-up run), the
traj-steps/s of ``run_batch`` alone on the same cells, trials and initial
poses, and their ratio (see :func:`dqhybrid.montecarlo.bench.run_sweep_bench`).
``--cli`` also times ``python -m dqhybrid sweep FILE --out TMP --quiet --no-plots``
(interpreter start and imports included). Timings are only compared within one run.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from dqhybrid.montecarlo.bench import SWEEP_FILES, format_sweep_table, run_sweep_bench


def cli_wall_time(name: str) -> float:
    path = resources.files("dqhybrid.montecarlo").joinpath("sweeps", name)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "dqhybrid",
                "sweep",
                str(path),
                "--out",
                os.path.join(tmp, "o"),
                "--quiet",
                "--no-plots",
            ],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=None, help="trials per cell (default: the files')")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cli", action="store_true", help="also time the CLI in a subprocess")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args()
    result = run_sweep_bench(
        trials=args.trials, repeats=args.repeats, progress=lambda m: print(f"bench: {m} ...", file=sys.stderr)
    )
    print(format_sweep_table(result))
    if args.cli:
        result["cli_wall_s"] = {name: cli_wall_time(name) for name in SWEEP_FILES}
        for name, s in result["cli_wall_s"].items():
            print(f"CLI wall time, {name}: {s:.2f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
