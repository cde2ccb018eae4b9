"""``dqhybrid scenarios``: list the shipped scenario files, or print one.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse

from dqhybrid.cli.main import UsageError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "scenarios",
        help="list the shipped scenario files (or print one with --show)",
        description="List the scenario files shipped with dqhybrid; `dqhybrid run NAME --out DIR` runs one.",
    )
    p.add_argument("--show", metavar="NAME", help="print the TOML text of one scenario")
    p.add_argument("--paths", action="store_true", help="print the file paths instead of the descriptions")
    p.set_defaults(command="scenarios")
    return p


def run(args: argparse.Namespace) -> int:
    from dqhybrid.experiments.scenario import ScenarioError, builtin_scenario_path, builtin_scenarios, load_scenario

    if args.show:
        try:
            path = builtin_scenario_path(args.show)
        except ScenarioError as exc:
            raise UsageError(str(exc)) from None
        print(path.read_text(encoding="utf-8"), end="")
        return 0
    table = builtin_scenarios()
    width = max(len(n) for n in table) if table else 0
    for name, path in table.items():
        if args.paths:
            print(f"{name:<{width}}  {path}")
            continue
        try:
            desc = load_scenario(path).description
        except ScenarioError as exc:  # a broken shipped file is a bug; say so, keep listing
            desc = f"(invalid: {exc})"
        print(f"{name:<{width}}  {desc}")
    return 0
