"""Throughput of the compiled Monte Carlo kernel against its baselines.

Usage: ``python benchmarks/bench_montecarlo.py [--quick] [--json FILE]``
(the same as ``dqhybrid bench``).
"""

import sys

from dqhybrid.cli.main import main

if __name__ == "__main__":
    raise SystemExit(main(["bench", *sys.argv[1:]]))
