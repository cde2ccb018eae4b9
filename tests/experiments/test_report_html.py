"""report.html of a quick reproduction, read as HTML (no browser): one verdict row per claim, every image a file
of the folder, no external resource, every figure captioned; and the small Markdown converter it uses."""

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from dqhybrid.experiments.report.format import fmt as _fmt
from dqhybrid.experiments.report.html import inline_markdown, markdown_to_html, verdict_class


class _Page(HTMLParser):
    """The parts of a page the tests look at: every tag with its attributes, figure captions, verdict rows."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags = []  # (tag, attrs)
        self.ids = set()
        self.rows = []  # verdict rows: {"class", "claim", "cells": [text], "links": [href]}
        self.captions = []
        self.style = ""
        self._row = None
        self._cell = None
        self._caption = None
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "tr" and "verdict" in (a.get("class") or "").split():
            self._row = {"class": a["class"], "claim": a.get("data-claim"), "cells": [], "links": []}
        elif tag == "td" and self._row is not None:
            self._cell = []
        elif tag == "a" and self._row is not None:
            self._row["links"].append(a.get("href"))
        elif tag == "figcaption":
            self._caption = []
        elif tag == "style":
            self._in_style = True

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self._row["cells"].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        elif tag == "figcaption":
            self.captions.append("".join(self._caption).strip())
            self._caption = None
        elif tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._caption is not None:
            self._caption.append(data)
        if self._in_style:
            self.style += data


@pytest.fixture(scope="module")
def page(quick_report):
    out, doc = quick_report
    p = _Page()
    p.feed((out / "report.html").read_text(encoding="utf-8"))
    return out, doc, p


def test_the_verdict_table_has_one_row_per_claim_coloured_by_its_verdict(page):
    _, doc, p = page
    claim_ids = list(dict.fromkeys(c["id"] for c in doc["claims"]))
    assert [r["claim"] for r in p.rows] == [v["id"] for v in doc["verdicts"]]
    assert sorted(r["claim"] for r in p.rows) == sorted(claim_ids)
    by_id = {v["id"]: v["verdict"] for v in doc["verdicts"]}
    seen = set()
    for r in p.rows:
        verdict = by_id[r["claim"]]
        assert r["cells"][3] == verdict
        assert verdict_class(verdict) in r["class"].split()
        seen.add(verdict_class(verdict))
        # the claim's and the experiment's links go to anchors of the page
        assert r["links"] and all(h.startswith("#") and h[1:] in p.ids for h in r["links"]), r
    assert {"holds", "fails"} <= seen  # the quick run has claims that hold and claims that do not


def test_every_experiment_has_a_section_with_its_settings_and_numbers(page):
    out, doc, p = page
    html = (out / "report.html").read_text(encoding="utf-8")
    for name in doc["settings"]["status"]:
        assert f"exp-{name}" in p.ids, name
        title = json.loads((out / "experiments" / f"{name}.json").read_text())["title"]
        assert title.replace("&", "&amp;").replace("<", "&lt;") in html
    assert html.count("<h4>Settings</h4>") == len(doc["settings"]["status"])
    # a measured number of a claim is on the page as report.md prints it
    c = next(c for c in doc["claims"] if c["id"] == "C3a")
    key, value = next(iter(c["measured"].items()))
    assert isinstance(value, float)
    assert f"<code>{key}</code> = {_fmt(value)}" in html


def test_every_image_is_a_file_of_the_folder_and_every_figure_is_shown_and_captioned(page):
    out, doc, p = page
    srcs = [a["src"] for t, a in p.tags if t == "img"]
    assert srcs and all((out / s).is_file() for s in srcs), [s for s in srcs if not (out / s).is_file()]
    shown = {Path(s).name for s in srcs}
    on_disk = {f.name for f in (out / "figures").iterdir() if f.suffix in (".png", ".gif")}
    assert shown == on_disk
    assert any(s.endswith(".gif") for s in shown)  # --animations: the GIFs play inline
    assert len(p.captions) == len(srcs) and all(len(c) > 40 for c in p.captions), p.captions
    recorded = {f["file"]: f["caption"] for fs in doc["figures"].values() for f in fs}
    assert all(recorded[s] for s in srcs)


def test_the_page_uses_no_external_resource(page):
    out, _, p = page
    for tag, a in p.tags:
        for attr in ("src", "href"):
            v = a.get(attr)
            if v is None:
                continue
            assert not re.match(r"^[a-z][a-z0-9+.-]*:", v, re.I), (tag, v)  # no http(s):, file:, data: ... URLs
            assert v.startswith("#") or (out / v).exists(), (tag, v)
    assert not any(t in ("script", "link", "iframe", "object", "embed") for t, _ in p.tags)
    assert "url(" not in p.style and "@import" not in p.style and "@font-face" not in p.style


def test_report_md_shows_each_figure_with_its_caption(quick_report):
    out, doc = quick_report
    md = (out / "report.md").read_text(encoding="utf-8")
    for fs in doc["figures"].values():
        for f in fs:
            if f["file"].endswith((".png", ".gif")):
                assert f"]({f['file']})\n\n*{f['caption']}*" in md, f["file"]


def test_markdown_tables_and_inline_markup_are_escaped_html():
    html = markdown_to_html(
        ["intro with `a<b` and **bold**", "", "| a | b \\| c |", "|---|---|", "| *x* | <y> |", "", "- one", "- two"]
    )
    assert "<p>intro with <code>a&lt;b</code> and <strong>bold</strong></p>" in html
    assert "<th>b | c</th>" in html and "<td><em>x</em></td><td>&lt;y&gt;</td>" in html
    assert "<ul><li>one</li><li>two</li></ul>" in html
    assert inline_markdown("x_d* x_m and 2 * 3") == "x_d* x_m and 2 * 3"  # lone stars are not emphasis
    assert [
        verdict_class(v)
        for v in ("holds", "holds only at T = 0.1 s (std reading)", "does not hold", "not run (missing component)")
    ] == ["holds", "partial", "fails", "notrun"]
