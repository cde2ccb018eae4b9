"""``dqhybrid`` command-line entry point (top layer).

Each sub-command lives in its own module ``dqhybrid.cli.cmd_<name>`` that
exposes ``add_parser(subparsers)`` and ``run(args) -> int``. User mistakes are
reported as one line on stderr with exit status 2 (:class:`UsageError`), never
as a traceback.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType
from typing import Any

__all__ = ["main", "UsageError", "COMMANDS"]

#: Sub-commands in the order ``--help`` lists them.
COMMANDS = ("demo", "scenarios", "run", "reproduce", "report", "sweep", "bench", "plugins")


class UsageError(Exception):
    """A mistake in what the user asked for; printed as one line, exit status 2."""


def _load(name: str) -> ModuleType:
    return importlib.import_module(f"dqhybrid.cli.cmd_{name}")


def build_parser() -> argparse.ArgumentParser:
    from dqhybrid import __version__

    parser = argparse.ArgumentParser(
        prog="dqhybrid",
        description=(
            "Rigid-body pose control with unit dual quaternions: the hybrid hysteresis "
            "controller of Kussaba et al. (2017), its comparisons, and a reproduction of the paper."
        ),
    )
    parser.add_argument("--version", action="version", version=f"dqhybrid {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = _load(name)
        except ModuleNotFoundError as exc:  # a command not shipped in this build
            if exc.name != f"dqhybrid.cli.cmd_{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def _notes_as_one_line(command: str) -> None:
    """Print the library's notices (e.g. "ran on numpy") as one line, not as a Python warning."""
    from dqhybrid.experiments.run import RunWarning
    from dqhybrid.mechanics import ImplausibleInertiaWarning
    from dqhybrid.plugins import PluginWarning
    from dqhybrid.systems import CompiledBackendUnavailable, MissingFeedforwardWarning

    shown = warnings.showwarning

    def show(
        message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: str | None = None
    ) -> None:
        if issubclass(category, CompiledBackendUnavailable):
            print(f"dqhybrid {command}: note: {str(message).removeprefix('simulate: ')}", file=sys.stderr)
        elif issubclass(category, (RunWarning, ImplausibleInertiaWarning, MissingFeedforwardWarning, PluginWarning)):
            print(f"dqhybrid {command}: warning: {str(message).removeprefix('simulate: ')}", file=sys.stderr)
        else:
            shown(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        with warnings.catch_warnings():
            _notes_as_one_line(args.command)
            return int(_load(args.command).run(args) or 0)
    except UsageError as exc:
        print(f"dqhybrid {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `dqhybrid scenarios | head`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"dqhybrid {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
