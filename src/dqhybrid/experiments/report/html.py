r"""``report.html``: the reproduction report as one self-contained page.

Rendered from the same data as ``report.md`` (:class:`~dqhybrid.experiments.report.ReportData`:
``report.json``, ``experiments/NAME.json`` and the figures recorded in ``report.json``),
never by running anything. The page has no external resources: its style is
inline, it has no scripts, and its figures (PNG, GIF) are the files beside it
in the results folder, linked by relative paths. It shows

* a verdict table, one row per claim, coloured by verdict, each row linking
  to its claim and its experiment's section;
* per experiment: status, settings, the main entries of its claims with their
  measured numbers and rule, its tables, and its figures with their captions
  (GIFs play inline);
* the ambiguities of the paper's text and the projection of its initial states.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import re
import string
from collections.abc import Iterable, Mapping, Sequence
from html import escape
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dqhybrid.experiments.core import CATALOG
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
from dqhybrid.experiments.report.model import section_groups

if TYPE_CHECKING:
    from dqhybrid.experiments.report.model import ReportData

__all__ = ["render_html", "verdict_class", "markdown_to_html", "inline_markdown"]

#: ``experiments/NAME.json`` is shown inline (collapsed) up to this size; larger ones are linked only.
MAX_INLINE_JSON = 60_000

_STYLE = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       color: #1d232a; background: #fff; max-width: 1180px; margin: 0 auto; padding: 1.2em 1.6em 4em; }
h1 { font-size: 1.6em; margin-bottom: .3em; } h2 { margin-top: 2em; border-bottom: 2px solid #d6dbe0; }
h3 { margin-top: 1.8em; } h4 { margin: 1.1em 0 .3em; font-size: 1em; color: #3c4650; }
code { font: .9em ui-monospace, "DejaVu Sans Mono", monospace; background: #f2f4f6; padding: 0 .2em; }
table { border-collapse: collapse; margin: .5em 0 1em; font-size: .9em; }
th, td { border: 1px solid #c9d0d6; padding: .25em .5em; vertical-align: top; text-align: left; }
thead th { background: #e9edf1; }
table.verdicts { width: 100%; } table.verdicts td.verdict { font-weight: 600; width: 17em; }
table.verdicts td:nth-child(3) { width: auto; } table.verdicts td:nth-child(5) { width: 13em; }
tr.holds td.verdict, span.holds { background: #c8ecc9; color: #104a14; }
tr.partial td.verdict, span.partial { background: #ffe3a3; color: #5a3c00; }
tr.fails td.verdict, span.fails { background: #f7c1c1; color: #6b0d0d; }
tr.notrun td.verdict, span.notrun { background: #dcdfe3; color: #39414a; }
tr.section-row th { background: #fafbfc; font-size: 1.05em; padding-top: .6em; }
span.holds, span.partial, span.fails, span.notrun { padding: 0 .35em; border-radius: 3px; font-weight: 600; }
table.kv th { white-space: nowrap; background: #f6f8fa; font-weight: 600; }
ul.claims li { margin: .35em 0; } ul.claims .measured { color: #3c4650; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #e3e7ea; }
figcaption { font-size: .92em; color: #3c4650; margin-top: .3em; max-width: 60em; }
.legend { font-size: .9em; color: #3c4650; }
details { margin: .5em 0; } pre { font-size: .8em; background: #f6f8fa; padding: .6em; overflow-x: auto; }
nav.toc { font-size: .92em; } nav.toc li { margin: .1em 0; }
"""

_PAGE = string.Template("""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>$title</title>
<style>$style</style>
</head>
<body>
$body
</body>
</html>
""")


def verdict_class(verdict: str) -> str:
    """The CSS class of a verdict: ``holds``, ``partial`` (holds only under/at ...), ``notrun`` or ``fails``."""
    if verdict == "holds":
        return "holds"
    if verdict.startswith("holds only"):
        return "partial"
    if verdict.startswith("not run"):
        return "notrun"
    return "fails"


_INLINE = re.compile(r"`([^`]+)`|\*\*(.+?)\*\*|(?<![\w*])\*(?=\S)(.+?)(?<=\S)\*(?![\w*])")


def inline_markdown(text: str) -> str:
    """HTML of one line of the report's Markdown: escaped, with `code`, **bold** and *emphasis*."""
    out: list[str] = []
    pos = 0
    for m in _INLINE.finditer(text):
        out.append(escape(text[pos : m.start()]))
        if m.group(1) is not None:
            out.append(f"<code>{escape(m.group(1))}</code>")
        elif m.group(2) is not None:
            out.append(f"<strong>{inline_markdown(m.group(2))}</strong>")
        else:
            out.append(f"<em>{inline_markdown(m.group(3))}</em>")
        pos = m.end()
    out.append(escape(text[pos:]))
    return "".join(out)


_CELL_SPLIT = re.compile(r"(?<!\\)\|")
_RULE_ROW = re.compile(r"^\|?(\s*:?-+:?\s*\|)+\s*:?-*:?\s*$")


def _cells(row: str) -> list[str]:
    parts = _CELL_SPLIT.split(row.strip())
    if parts and parts[0].strip() == "":
        parts = parts[1:]
    if parts and parts[-1].strip() == "":
        parts = parts[:-1]
    return [p.strip().replace("\\|", "|") for p in parts]


def _table(rows: Sequence[str]) -> str:
    head, body = rows[0], [r for r in rows[1:] if not _RULE_ROW.match(r)]
    L = [
        "<table>",
        "<thead><tr>" + "".join(f"<th>{inline_markdown(c)}</th>" for c in _cells(head)) + "</tr></thead>",
        "<tbody>",
    ]
    L += ["<tr>" + "".join(f"<td>{inline_markdown(c)}</td>" for c in _cells(r)) + "</tr>" for r in body]
    L.append("</tbody></table>")
    return "\n".join(L)


def markdown_to_html(lines: Iterable[str]) -> str:
    """HTML of the Markdown the experiments' tables and texts use: pipe tables, ``- `` lists, paragraphs."""
    lines = list(lines)
    html: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
        elif line.lstrip().startswith("|"):
            j = i
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                j += 1
            html.append(_table(lines[i:j]))
            i = j
        elif line.startswith("- "):
            j = i
            while j < len(lines) and lines[j].startswith("- "):
                j += 1
            html.append("<ul>" + "".join(f"<li>{inline_markdown(x[2:])}</li>" for x in lines[i:j]) + "</ul>")
            i = j
        else:
            j = i
            while (
                j < len(lines)
                and lines[j].strip()
                and not lines[j].lstrip().startswith("|")
                and not lines[j].startswith("- ")
            ):
                j += 1
            html.append(f"<p>{inline_markdown(' '.join(x.strip() for x in lines[i:j]))}</p>")
            i = j
    return "\n".join(html)


def _anchor(kind: str, name: str) -> str:
    return f"{kind}-" + re.sub(r"[^A-Za-z0-9_-]", "_", name)


def _value(v: Any) -> str:
    if isinstance(v, (dict, list)):
        return f"<code>{escape(json.dumps(v, ensure_ascii=False))}</code>"
    return escape(fmt(v))


def _verdict_table(
    verdicts: Sequence[Mapping[str, Any]], groups: Sequence[tuple[str, Sequence[str]]], claim_anchors: set[str]
) -> str:
    """One table of every verdict, grouped by section; each row links to its claim and its experiment."""
    L = [
        '<table class="verdicts">',
        "<thead><tr><th>claim</th><th>experiment</th><th>statement</th><th>verdict</th>"
        "<th>holds under (reading: T in s)</th></tr></thead>",
        "<tbody>",
    ]
    for title, names in groups:
        rows = [v for v in verdicts if v["experiment"] in names]
        if not rows:
            continue
        L.append(f'<tr class="section-row"><th colspan="5">{escape(title)}</th></tr>')
        for v in rows:
            cid, exp = str(v["id"]), str(v["experiment"])
            target = _anchor("claim", cid) if _anchor("claim", cid) in claim_anchors else _anchor("exp", exp)
            L.append(
                f'<tr class="verdict {verdict_class(v["verdict"])}" data-claim="{escape(cid)}">'
                f'<td><a href="#{target}">{escape(cid)}</a></td>'
                f'<td><a href="#{_anchor("exp", exp)}">{escape(exp)}</a></td>'
                f"<td>{escape(v['statement'])}</td>"
                f'<td class="verdict">{escape(v["verdict"])}</td>'
                f"<td>{inline_markdown(holds_under(v))}</td></tr>"
            )
    L.append("</tbody></table>")
    return "\n".join(L)


def _figures(name: str, figures: Sequence[Mapping[str, str]]) -> list[str]:
    """``<figure>`` of each PNG and GIF (its SVG linked beside it), captioned."""
    svgs = {Path(f["file"]).with_suffix("").as_posix(): f["file"] for f in figures if f["file"].endswith(".svg")}
    L = []
    for f in figures:
        path = f["file"]
        if not path.endswith((".png", ".gif")):
            continue
        stem = Path(path).stem
        kind = "animation" if path.endswith(".gif") else "figure"
        svg = svgs.get(Path(path).with_suffix("").as_posix())
        extra = f' <a href="{escape(svg)}">SVG</a>' if svg else ""
        cap = escape(f.get("caption") or "")
        L.append(
            f'<figure class="{kind}" id="{_anchor("fig", stem)}">'
            f'<img src="{escape(path)}" alt="{escape(f"{name}: {stem}")}">'
            f"<figcaption><code>{escape(stem)}</code> – {cap}{extra}</figcaption></figure>"
        )
    return L


def _experiment(data: ReportData, name: str, claim_anchors: set[str]) -> list[str]:
    res = data.results[name]
    aid = _anchor("exp", name)
    L = [
        f'<section class="experiment" id="{aid}">',
        f"<h3>{escape(res.title)}</h3>",
        f"<p>Status: {escape(res.status)}. Time: {fmt_seconds(res.elapsed_s)} s. "
        f'Every number: <a href="experiments/{escape(name)}.json">experiments/{escape(name)}.json</a>.</p>',
    ]
    if res.settings:
        L.append("<h4>Settings</h4>")
        L.append(
            '<table class="kv"><tbody>'
            + "".join(
                f"<tr><th>{escape(str(k))}</th><td>{_value(v)}</td></tr>"
                for k, v in res.settings.items()
                if k != "initial_state"
            )
            + "</tbody></table>"
        )
    listed = listed_claims(data.doc["claims"], name)
    if listed:
        L += ["<h4>Claims: measured numbers and rule</h4>", '<ul class="claims">']
        for c in listed:
            cid = _anchor("claim", str(c["id"]))
            idattr = ""
            if cid not in claim_anchors:
                claim_anchors.add(cid)
                idattr = f' id="{cid}"'
            rd = f" [{escape(c['reading'])} reading]" if c["reading"] else ""
            meas = ", ".join(f"<code>{escape(str(k))}</code> = {escape(fmt(v))}" for k, v in c["measured"].items())
            word = holds_word(c["holds"])
            cls = {"holds": "holds", "not run": "notrun"}.get(word, "fails")
            L.append(
                f"<li{idattr}><strong>{escape(str(c['id']))}</strong>{rd}: {escape(c['statement'])}. "
                f'<span class="measured">Measured: {meas}.</span> Rule: <code>{escape(c["rule_text"])}</code> '
                f'→ <span class="{cls}">{word}</span></li>'
            )
        L.append("</ul>")
    tables = experiment_tables(res)
    if tables:
        L.append(markdown_to_html(tables))
    if res.measured:
        text = json.dumps(res.measured, indent=1, ensure_ascii=False)
        if len(text) <= MAX_INLINE_JSON:
            L.append(f"<details><summary>All measured numbers</summary><pre>{escape(text)}</pre></details>")
    L += _figures(name, data.figures.get(name, []))
    L.append("</section>")
    return L


def render_html(data: ReportData) -> str:
    """``report.html`` of a results folder (:func:`dqhybrid.experiments.report.load_report`): one page, no
    external resources.

    Parameters
    ----------
    data : ReportData

    Returns
    -------
    str
        The page.
    """
    doc, results, settings = data.doc, data.results, data.settings
    groups_of = section_groups(results)
    main = CATALOG.main
    paper = [n for s, ns in groups_of if s.key == main.key for n in ns]
    extra = [(s.key, s.title, s.intro, ns) for s, ns in groups_of if s.key != main.key]
    groups: list[tuple[str, Sequence[str]]] = [(f"{main.name[:1].upper()}{main.name[1:]}'s experiments", paper)]
    groups += [(title, names) for _, title, _, names in extra]
    # claim anchors are given out while the sections are drawn; the table above them links to them
    anchors: set[str] = set()
    sections: list[str] = ['<h2 id="experiments">Experiments</h2>']
    for n in paper:
        sections += _experiment(data, n, anchors)
    for key, title, intro, names in extra:
        sections += [f'<h2 id="{_anchor("section", key)}">{escape(title)}</h2>', markdown_to_html([intro])]
        for n in names:
            sections += _experiment(data, n, anchors)
    toc = [
        '<nav class="toc"><ul>',
        '<li><a href="#verdicts">Verdicts</a></li>',
        '<li><a href="#experiments">Experiments</a>: '
        + ", ".join(f'<a href="#{_anchor("exp", n)}">{escape(n)}</a>' for n in paper)
        + "</li>",
    ]
    toc += [
        f'<li><a href="#{_anchor("section", k)}">{escape(t)}</a>: '
        + ", ".join(f'<a href="#{_anchor("exp", n)}">{escape(n)}</a>' for n in names)
        + "</li>"
        for k, t, _, names in extra
    ]
    if main.notes is not None:
        toc.append(f'<li><a href="#ambiguities">{escape(main.notes_toc or main.notes_title)}</a></li>')
    toc.append("</ul></nav>")
    timing = doc["settings"].get("timing") or {}
    backend = doc["settings"].get("monte_carlo") or {}
    title = main.title
    body = [
        f"<h1>{escape(title)}</h1>",
        markdown_to_html([main.intro]),
        f"<p>{escape(run_line(settings, timing, backend))}</p>",
        "<p>Every verdict below is computed from the measured numbers by the stated rule (see "
        '<a href="report.json">report.json</a>: each claim entry has its <code>measured</code> numbers, its '
        "<code>rule</code> and <code>holds</code>).</p>",
        *toc,
        '<h2 id="verdicts">Verdicts</h2>',
        f'<p class="legend">{inline_markdown(VERDICT_LEGEND)}</p>',
        _verdict_table(doc["verdicts"], groups, _claim_anchor_names(doc["claims"], results)),
        *sections,
    ]
    if main.notes is not None:
        body += [f'<h2 id="ambiguities">{escape(main.notes_title)}</h2>', "<ol>"]
        body += [f"<li><strong>{escape(t)}.</strong> {inline_markdown(x)}</li>" for t, x in main.notes(settings)]
        body += [
            "</ol>",
            "<h3>Projection of the rounded initial states</h3>",
            "<table><thead><tr><th>experiment</th><th>printed</th><th>projected</th><th>distance</th>"
            "<th>printed |r|²</th><th>printed r·d</th></tr></thead><tbody>",
        ]
        body += [
            "<tr>" + "".join(f"<td>{escape(c)}</td>" for c in (n, *cells)) + "</tr>"
            for n, cells in projection_cells(results)
        ]
        body += ["</tbody></table>"]
    if main.closing is not None:
        body += [f"<h2>{escape(main.closing[0])}</h2>", f"<p>{escape(main.closing[1])}</p>"]
    return _PAGE.substitute(title=escape(title), style=_STYLE, body="\n".join(body))


def _claim_anchor_names(claims: Iterable[Mapping[str, Any]], results: Iterable[str]) -> set[str]:
    """The claim anchors the sections will carry: one per claim id that a section lists."""
    names = set(results)
    return {
        _anchor("claim", str(c["id"]))
        for c in claims
        if c["experiment"] in names and (c["main"] or c["period"] is None)
    }
