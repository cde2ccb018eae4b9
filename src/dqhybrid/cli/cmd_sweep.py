"""``dqhybrid sweep SWEEP.toml --out DIR``: a Monte Carlo parameter sweep (see dqhybrid.montecarlo.sweep).

See ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, cast

if TYPE_CHECKING:
    import pandas as pd


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser("sweep", help="run a Monte Carlo parameter sweep from a TOML file")
    p.add_argument("sweep_file", metavar="SWEEP.toml")
    p.add_argument("--out", required=True, metavar="DIR", help="result directory (chunks/, summary.*, heat maps)")
    p.add_argument("--backend", choices=("local", "processes", "dask"), default="local")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="existing Dask scheduler (with --backend dask); it must answer within 10 s",
    )
    p.add_argument("--workers", type=int, default=None, metavar="N", help="processes or loopback Dask workers")
    p.add_argument(
        "--chunk-trials",
        type=int,
        default=None,
        metavar="N",
        help="trials per chunk, overriding the file's chunk_trials (default: sized by work)",
    )
    p.add_argument("--resume", action="store_true", help="skip chunks already written in DIR")
    p.add_argument("--no-plots", action="store_true", help="do not write heat-map PNGs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(command="sweep")
    return p


def run(args: argparse.Namespace) -> int:
    from dqhybrid.cli.main import UsageError
    from dqhybrid.montecarlo import sweep as S

    if args.scheduler and args.backend != "dask":
        raise UsageError("--scheduler needs --backend dask")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.chunk_trials is not None and args.chunk_trials < 1:
        raise UsageError(f"--chunk-trials must be >= 1, got {args.chunk_trials}")
    try:
        spec = S.load_sweep(args.sweep_file)
    except S.SweepError as exc:
        raise UsageError(str(exc)) from None
    try:
        summary = cast(
            "pd.DataFrame",
            S.run_sweep(  # write_summary=True: a summary, not None
                spec,
                args.out,
                backend=args.backend,
                workers=args.workers,
                scheduler=args.scheduler,
                resume=args.resume,
                chunk_trials=args.chunk_trials,
                quiet=args.quiet,
            ),
        )
    except (FileExistsError, ValueError, S.SchedulerError) as exc:  # (SweepError, OutDirError are ValueErrors)
        raise UsageError(str(exc)) from None
    paths = []
    if not args.no_plots:
        from dqhybrid.plots.sweep import write_sweep_heatmaps

        paths = write_sweep_heatmaps(summary, [k for k, _ in spec.grid], args.out, threshold=spec.chattering_threshold)
    cols = [k for k, _ in spec.grid] + ["switches_mean", "p_chattering", "fraction_nearer", "convergence_time_q50"]
    print(summary[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"wrote {args.out}/summary.parquet, summary.csv, {len(paths)} heat map(s)", file=sys.stderr)
    return 0
