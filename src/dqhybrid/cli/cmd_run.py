"""``dqhybrid run SCENARIO --out DIR``: simulate one scenario and write its results.

Writes ``trajectory.npz`` (the run's :class:`~dqhybrid.systems.Solution`:
``Solution.load(DIR)`` reads it), ``trajectory.parquet`` (the same as a tidy table),
``metrics.json`` (with ``units``), ``manifest.json`` and
``figures/*.png|svg`` into ``DIR`` atomically (a temporary sibling moved into
place at the end); an existing ``DIR`` needs ``--force``. Exit status 0 when
the run reached its horizon; 1, with one line naming the termination cause
(e.g. ``NONFINITE``, ``ZENO``), when it ended early (what was simulated is
written); 2 for a mistake in the input.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dqhybrid.cli.main import UsageError

if TYPE_CHECKING:
    from dqhybrid.experiments import Scenario


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "run",
        help="simulate one scenario file and write its results",
        description="Simulate one scenario (a TOML file, or the name of a shipped one: "
        "see `dqhybrid scenarios`) and write trajectory.npz (Solution.load(DIR) reads it), "
        "trajectory.parquet, metrics.json, "
        "manifest.json and figures/ into --out.",
    )
    p.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    p.add_argument("--out", required=True, help="output directory (must not exist unless --force)")
    p.add_argument("--force", action="store_true", help="replace an existing output directory")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument(
        "--horizon",
        type=float,
        default=None,
        metavar="SECONDS",
        help="override the scenario's horizon (checked as the file's would be: the period must divide it)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument(
        "--summary-only",
        action="store_true",
        help="keep no samples: metrics.json holds the streaming summary (for runs too long to keep; sampled mode)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(command="run")
    return p


def resolve_scenario(spec: str) -> Scenario:
    """Load a scenario from a path or a shipped name; user errors become :class:`UsageError`."""
    from dqhybrid.experiments.scenario import ScenarioError, builtin_scenario_path, builtin_scenarios, load_scenario

    try:
        path = Path(spec)
        if not path.exists() and spec in builtin_scenarios():
            path = builtin_scenario_path(spec)
        elif not path.exists():
            raise UsageError(f"{spec}: no such scenario file or shipped scenario (see `dqhybrid scenarios`)")
        return load_scenario(path)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    from dqhybrid.experiments.output import OutputError, atomic_output_dir, check_output_dir
    from dqhybrid.experiments.run import MissingComponentError, run_scenario, write_run
    from dqhybrid.experiments.scenario import ScenarioError
    from dqhybrid.streams import check_seed

    try:  # the API's own check (simulate, run_batch, run_sweep), so both say the same
        check_seed(args.seed, "--seed")
    except (TypeError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    scenario = resolve_scenario(args.scenario)
    if args.horizon is not None:
        from dqhybrid.experiments.scenario import ScenarioError

        try:
            scenario = scenario.with_horizon(args.horizon)
        except ScenarioError as exc:
            raise UsageError(f"--horizon {args.horizon:g}: {exc}") from None
    try:
        check_output_dir(args.out, args.force)
    except OutputError as exc:
        raise UsageError(str(exc)) from None
    if args.summary_only and scenario.sampling.mode != "sampled":
        raise UsageError(f"--summary-only needs sampling.mode = 'sampled' ({scenario.name} is continuous)")
    from tqdm import tqdm

    from dqhybrid.systems.simulate import RunTooLargeError

    # a bar where the run is long enough to want one (and stderr a terminal: tqdm's disable=None)
    with tqdm(
        total=None,
        desc=scenario.name,
        unit="sample",
        file=sys.stderr,
        disable=True if args.quiet else None,
        dynamic_ncols=True,
        leave=False,
    ) as bar:

        def progress(done: int, total: int) -> None:
            if bar.total != total:
                bar.reset(total=total)
            bar.update(done - bar.n)

        try:
            result = run_scenario(
                scenario, seed=args.seed, save="summary" if args.summary_only else "all", progress=progress
            )
        except MissingComponentError as exc:
            print(f"dqhybrid run: cannot run {scenario.name}: {exc}", file=sys.stderr)
            return 1
        except ScenarioError as exc:  # a start a scenario file cannot show (random joints, inverse kinematics)
            raise UsageError(str(exc)) from None
        except RunTooLargeError as exc:
            raise UsageError(f"{scenario.name}: " + str(exc).replace("(save='summary')", "(--summary-only)")) from None
    figures: Callable[..., Any] | None = None
    if not args.no_figures and not args.summary_only:
        from dqhybrid.plots.paper import render_run as figures
    try:
        with atomic_output_dir(args.out, force=args.force) as tmp:
            write_run(result, tmp, figures=figures)
    except OutputError as exc:
        raise UsageError(str(exc)) from None
    if not args.quiet:
        m = result.metrics
        n_sw = m["n_switches"]
        eta = m["final_eta"] if args.summary_only else float(result.arrays["x_e"][-1, 0])
        print(
            f"{scenario.name}: {n_sw} switch{'' if n_sw == 1 else 'es'}, converged={m['converged']}, "
            f"final eta={'nan' if eta is None else format(eta, '.4f')} -> {args.out}"
        )
    return _report_early_end(result, args.out)


#: What an early end means, for the one line ``run`` prints (TerminationCause names).
EARLY_END = {
    "NONFINITE": "a value stopped being finite (the arithmetic overflowed: a gain or noise level far too "
    "large for the period?)",
    "ZENO": "too many jumps in too little time (the Zeno guard; raise max_jumps or widen the hysteresis)",
    "LEFT_DOMAIN": "the state left the flow and jump sets",
    "TRIVIAL": "the initial state is in neither the flow nor the jump set",
    "SOLVER_FAILED": "the ODE solver failed",
    "MAX_POINTS": "the arc reached its sample limit",
    "J_END": "the jump limit was reached",
}


def _report_early_end(result: Any, out: str) -> int:
    """A run that stopped before its horizon: one line on stderr and exit status 1 (results are written)."""
    cause = result.info.get("termination", "T_END")
    if cause == "T_END":
        return 0
    t_end = float(result.arrays["t"][-1]) if "t" in result.arrays else float("nan")
    print(
        f"dqhybrid run: {result.scenario.name} ended early at t = {t_end:.6g} s of {result.scenario.horizon:g} s: "
        f"{cause}: {EARLY_END.get(cause, cause)}; what was simulated is in {out}",
        file=sys.stderr,
    )
    return 1
