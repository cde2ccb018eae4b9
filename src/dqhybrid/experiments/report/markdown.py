r"""``report.md``: the claims, measured numbers, verdicts, figures and the main section's notes, in Markdown.

See ``docs/reproduction.md``.

See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from dqhybrid.experiments.core import CATALOG, ExperimentResult
from dqhybrid.experiments.output import to_jsonable
from dqhybrid.experiments.report.format import (
    VERDICT_LEGEND,
    experiment_tables,
    fmt,
    fmt_seconds,
    holds_under,
    holds_word,
    listed_claims,
    projection_cells,
    run_line,
)
from dqhybrid.experiments.report.model import ReportData, section_groups

__all__ = ["render_markdown"]


_VERDICT_HEAD = [
    "| claim | experiment | statement | verdict | holds under (reading: T in s) |",
    "|---|---|---|---|---|",
]


def _verdict_rows(verdicts: Iterable[dict[str, Any]]) -> list[str]:
    """The verdict table's rows."""
    L = []
    for v in verdicts:
        stmt = v["statement"].replace("|", "\\|")  # a bare | would end the table cell
        L.append(f"| {v['id']} | {v['experiment']} | {stmt} | **{v['verdict']}** | {holds_under(v)} |")
    return L


def _figure_lines(name: str, figures: Iterable[Mapping[str, str]]) -> list[str]:
    """The figures of one experiment in Markdown: each PNG and GIF, its caption under it (SVGs are not shown)."""
    L: list[str] = []
    for f in figures:
        path = f["file"]
        if path.endswith((".png", ".gif")):
            L += ["", f"![{name}: {Path(path).stem}]({path})"]
            if f.get("caption"):
                L += ["", f"*{f['caption']}*"]
    return L


def _settings_text(settings: Mapping[str, Any]) -> str:
    return "; ".join(
        f"{k} = {fmt(v) if not isinstance(v, (dict, list)) else to_jsonable(v)}"
        for k, v in settings.items()
        if k != "initial_state"
    )


def _experiment_sections(
    names: Iterable[str],
    results: Mapping[str, ExperimentResult],
    claims: list[dict[str, Any]],
    figures: Mapping[str, list[dict[str, str]]],
) -> list[str]:
    """One subsection per experiment: status, settings, its claims' main entries, tables, figures."""
    L: list[str] = []
    for name in names:
        res = results[name]
        L += [f"### {res.title}", "", f"Status: {res.status}. Time: {fmt_seconds(res.elapsed_s)} s.", ""]
        if res.settings:
            L.append("Settings: " + _settings_text(res.settings))
            L.append("")
        for c in listed_claims(claims, name):
            rd = f" [{c['reading']} reading]" if c["reading"] else ""
            meas = ", ".join(f"{k} = {fmt(v)}" for k, v in c["measured"].items())
            L.append(
                f"- **{c['id']}**{rd}: {c['statement']}. Measured: {meas}. Rule: `{c['rule_text']}` → "
                f"**{holds_word(c['holds'])}**."
            )
        L += experiment_tables(res)
        L += _figure_lines(name, figures.get(name, []))
        L.append("")
    return L


def render_markdown(data: ReportData) -> str:
    """``report.md`` of a results folder (:func:`load_report`): claims, numbers, verdicts, figures, notes.

    The main section (:attr:`dqhybrid.experiments.core.Catalog.main`) gives the title, the introduction,
    the notes and the closing; every other section with experiments in the run follows its verdicts and
    experiments with its own heading, introduction and verdict table.
    """
    doc, results, settings, figures = data.doc, data.results, data.settings, data.figures
    claims, verdicts = doc["claims"], doc["verdicts"]
    timing = doc["settings"].get("timing") or {}
    backend = doc["settings"].get("monte_carlo") or {}
    groups = section_groups(results)
    main = CATALOG.main
    where = {n: s.key for s, names in groups for n in names}
    L = [
        f"# {main.title}",
        "",
        main.intro,
        "",
        run_line(settings, timing, backend),
        "",
        "Every verdict below is computed from the measured numbers by the stated rule (see report.json: each "
        "claim entry has its `measured` numbers, its `rule` and `holds`).",
        "",
        "## Verdicts",
        "",
        VERDICT_LEGEND,
        "",
        *_VERDICT_HEAD,
    ]
    L += _verdict_rows([v for v in verdicts if where.get(v["experiment"], main.key) == main.key])
    L += ["", "## Experiments", ""]
    L += _experiment_sections([n for s, ns in groups if s.key == main.key for n in ns], results, claims, figures)
    for sec, names in groups:
        if sec.key == main.key:
            continue
        L += [f"## {sec.title}", "", sec.intro, "", *_VERDICT_HEAD]
        L += _verdict_rows([v for v in verdicts if where.get(v["experiment"], main.key) == sec.key])
        L += [""]
        L += _experiment_sections(names, results, claims, figures)
    if main.notes is not None:
        L += [f"## {main.notes_title}", ""]
        for i, (title, text) in enumerate(main.notes(settings), 1):
            L.append(f"{i}. **{title}.** {text}")
        L += [
            "",
            "### Projection of the rounded initial states",
            "",
            "| experiment | printed | projected | distance | printed |r|² | printed r·d |",
            "|---|---|---|---|---|---|",
        ]
        for name, cells in projection_cells(results):
            L.append("| " + " | ".join([name, *cells]) + " |")
        L.append("")
    if main.closing is not None:
        L += [f"## {main.closing[0]}", "", main.closing[1], ""]
    return "\n".join(L)
