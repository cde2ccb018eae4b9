"""``dqhybrid report DIR``: re-render ``report.md`` and ``report.html`` of a ``dqhybrid reproduce`` folder.

Nothing is run again: both files are rendered from the folder's
``report.json``, ``experiments/*.json`` and the figures recorded in
``report.json`` (:func:`dqhybrid.experiments.report.render_report`), exactly
as ``dqhybrid reproduce`` rendered them, and each is replaced atomically. A
``DIR`` that is missing or is not such a folder is one line on stderr, exit
status 2.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse

from dqhybrid.cli.main import UsageError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "report",
        help="re-render report.md and report.html of a reproduce folder (runs nothing)",
        description="Re-render report.md and report.html of a folder written by dqhybrid reproduce "
        "from its report.json, experiments/*.json and figures, without running anything.",
    )
    p.add_argument("dir", metavar="DIR", help="a folder written by dqhybrid reproduce --out")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(command="report")
    return p


def run(args: argparse.Namespace) -> int:
    from dqhybrid.experiments.report import ReportError, render_report

    try:
        paths = render_report(args.dir)
    except ReportError as exc:
        raise UsageError(f"{exc}; expected a folder written by dqhybrid reproduce --out") from None
    except OSError as exc:  # e.g. a folder that cannot be written to
        raise UsageError(f"cannot write the report into {args.dir!r}: {exc.strerror or exc}") from None
    if not args.quiet:
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0
