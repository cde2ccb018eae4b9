"""``dqhybrid reproduce --out DIR``: every experiment, figure and claim of the paper.

Writes ``report.md`` (claims, measured numbers, computed verdicts, figures
inline with their captions, ambiguities), ``report.html`` (the same as one
self-contained page: verdict table coloured by verdict, GIFs playing inline),
``report.json``, ``figures/`` (PNG + SVG; GIFs of the manipulator runs in the
full run, or with ``--animations``), ``experiments/*.json`` (every measured
number and setting) and ``manifest.json`` into ``DIR`` atomically.
``dqhybrid report DIR`` re-renders ``report.md`` and ``report.html`` from those
files.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import textwrap
import time

from dqhybrid.cli.main import UsageError


def _registry_text() -> tuple[str, str]:
    """The description and ``--only`` help, from the catalog (loaded only to show help or to run)."""
    from dqhybrid.experiments.core import CATALOG, EXPERIMENTS

    CATALOG.load()
    sections = CATALOG.sections
    groups = CATALOG.groups(EXPERIMENTS)
    main = CATALOG.main
    beyond = [sections[k].name for k in groups if k != main.key]
    description = (
        f"Run the experiments of {main.name} ("
        + ", ".join(groups.get(main.key, []))
        + f") and, beyond {main.name}, "
        + ", ".join(beyond)
        + "; write report.md, report.html, report.json and the figures into --out."
    )
    only = "run only this registered experiment (repeatable): " + "; ".join(
        f"{sections[k].name if k in sections else k}: {', '.join(names)}" for k, names in groups.items()
    )
    return description, only


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "reproduce",
        help="run the paper's experiments and write the claims-vs-measurements report",
        description="Run the registered experiments (the paper's and, beyond it, the registered sections) "
        "and write the report into --out.",
    )
    p.add_argument("--out", required=True, help="output directory (must not exist unless --force)")
    p.add_argument("--quick", action="store_true", help="fewer seeds and coarser sampling (about 1.5 min on two cores)")
    only = p.add_argument("--only", action="append", metavar="NAME", help="run only this registered experiment")
    p.add_argument("--force", action="store_true", help="replace an existing output directory")
    p.add_argument("--no-animations", action="store_true", help="skip the GIFs of the manipulator runs")
    p.add_argument(
        "--animations",
        action="store_true",
        help="write the GIFs of the manipulator runs in a --quick run too (the full run always does)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.set_defaults(command="reproduce")

    def format_help() -> str:
        # the registry is imported (about 2 s) only when the help is shown, not for every command line
        p.description, only.help = _registry_text()
        return argparse.ArgumentParser.format_help(p)

    p.format_help = format_help  # type: ignore[method-assign]
    return p


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from dqhybrid.experiments.core import CATALOG, EXPERIMENTS, run_all
    from dqhybrid.experiments.output import OutputError, atomic_output_dir, check_output_dir, write_json
    from dqhybrid.experiments.report import write_report
    from dqhybrid.experiments.run import manifest

    only = args.only or []
    CATALOG.load()
    for name in only:
        if name not in EXPERIMENTS:
            raise UsageError(f"--only {name!r}: expected one of {list(EXPERIMENTS)}")
    try:
        check_output_dir(args.out, args.force)
    except OutputError as exc:
        raise UsageError(str(exc)) from None
    from dqhybrid.plots.paper import figure_captions, n_figures, render_all

    settings = CATALOG.settings(quick=args.quick)
    names = only or list(EXPERIMENTS)
    total = sum(EXPERIMENTS[n].n_ticks(settings) for n in names) + n_figures(names)
    t0 = time.perf_counter()
    with tqdm(
        total=total, file=sys.stderr, disable=args.quiet, desc="reproduce", unit="step", dynamic_ncols=True
    ) as bar:
        results, backend_info = run_all(settings, names, tick=lambda: bar.update(1), on_start=bar.set_postfix_str)
        t_sim = time.perf_counter() - t0
        try:
            with atomic_output_dir(args.out, force=args.force) as tmp:
                bar.set_postfix_str("figures")
                figures = render_all(
                    results,
                    tmp / "figures",
                    root=tmp,
                    animations=(settings.animations or args.animations) and not args.no_animations,
                    on_figure=lambda: bar.update(1),
                    formats=("png",) if settings.quick else ("png", "svg"),
                )
                timing = {"simulation_s": t_sim, "total_s": time.perf_counter() - t0}
                doc = write_report(
                    tmp,
                    results,
                    settings,
                    figures,
                    timing=timing,
                    backend=backend_info,
                    captions=figure_captions(figures),
                )
                write_json(
                    tmp / "manifest.json",
                    manifest({"paper_settings": settings.to_dict(), "only": only}, settings.seed, {"timing": timing}),
                )
        except OutputError as exc:
            raise UsageError(str(exc)) from None
    if not args.quiet:
        print(f"report: {args.out}/report.md, {args.out}/report.html ({time.perf_counter() - t0:.1f} s)")
        width = shutil.get_terminal_size((110, 24)).columns
        for v in doc["verdicts"]:
            print(claim_line(v, width))
    return 0


def claim_line(verdict: dict[str, str], width: int = 110) -> str:
    """One claim of the summary on one line of ``width`` columns: its statement cut at a word, with an ellipsis."""
    head = f"  {verdict['id']:<4} {verdict['verdict']:<36} "
    room = max(width - len(head) - 1, 20)
    return head + textwrap.shorten(" ".join(str(verdict["statement"]).split()), width=room, placeholder=" …")
