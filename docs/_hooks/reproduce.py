"""MkDocs hook: the Reproduction report page is the report of a ``dqhybrid reproduce --quick`` run made by the build.

During ``on_files`` it runs ``python -m dqhybrid reproduce --quick --no-animations --quiet``
into a temporary folder (about 35 s on two cores) and adds that run's ``report.md`` as the
page ``reproduction/report.md``, its figures under ``reproduction/figures/`` (the report's own
relative links, unchanged) and ``report.json`` / ``manifest.json`` next to it. A failing run
fails the build. The page opens with a warning that it is the quick run (its settings against the
full run's) and a table of every claim's verdict in the full run, read from the golden full report
``benchmarks/golden/full/report.json`` at build time, next to this run's (``full_verdicts``). Setting ``DQHYBRID_DOCS_REPORT=DIR`` uses an existing run's folder instead
(for ``mkdocs serve`` while writing; a clean build runs it). Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import logging
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

log = logging.getLogger("mkdocs.hooks.reproduce")

PAGE = "reproduction/report.md"
_TMP: tempfile.TemporaryDirectory[str] | None = None


def _run() -> Path:
    """Run the quick reproduction into a fresh temporary folder; return that folder."""
    global _TMP
    _TMP = tempfile.TemporaryDirectory(prefix="dqhybrid-docs-")
    out = Path(_TMP.name) / "run"
    cmd = [sys.executable, "-m", "dqhybrid", "reproduce", "--quick", "--no-animations", "--quiet", "--out", str(out)]
    log.info("running %s", " ".join(cmd[1:]))
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise PluginError(f"dqhybrid reproduce --quick failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    log.info("dqhybrid reproduce --quick took %.1f s", time.perf_counter() - start)
    return out


GOLDEN_FULL = Path(__file__).resolve().parents[2] / "benchmarks" / "golden" / "full" / "report.json"


def _settings_line(quick: dict, full: dict) -> str:
    """The quick run's seeds and sample periods against the full run's (``settings.paper`` of each report.json)."""

    def periods(s: dict) -> str:
        return ", ".join(f"{p:g}" for p in s.get("periods", []))

    return (
        f"{quick.get('n_seeds')} seeds per Monte Carlo cell instead of {full.get('n_seeds')}, "
        f"sample periods T = {periods(quick)} s instead of {periods(full)} s (main period {quick.get('period'):g} s "
        f"instead of {full.get('period'):g} s), {len(quick.get('delta_grid', []))} values of δ instead of "
        f"{len(full.get('delta_grid', []))}"
    )


_MAIN_PERIOD = re.compile(r" \(at the main period T = [\d.e-]+ s\)")


def full_verdicts(quick_doc: dict, full_doc: dict) -> tuple[str, list[str]]:
    """The Markdown table of every claim's verdict, full run against this quick run; the ids that differ."""
    quick = {v["id"]: v["verdict"] for v in quick_doc["verdicts"]}
    rows, differ = [], []
    for v in full_doc["verdicts"]:
        here = quick.get(v["id"], "not run")
        same = _MAIN_PERIOD.sub("", here) == _MAIN_PERIOD.sub("", v["verdict"])  # each run has its main period
        if not same:
            differ.append(v["id"])
        mark = "" if same else " (differs)"
        rows.append(f"| {v['id']}{mark} | {v['experiment']} | **{v['verdict']}** | {here} |")
    table = "\n".join(
        ["| claim | experiment | verdict of the full run | verdict of this quick run |", "|---|---|---|---|", *rows]
    )
    return table, differ


def _header(run: Path) -> str:
    manifest = json.loads((run / "manifest.json").read_text(encoding="utf-8"))
    versions = ", ".join(f"{k} {v}" for k, v in manifest.get("versions", {}).items())
    quick_doc = json.loads((run / "report.json").read_text(encoding="utf-8"))
    full_doc = json.loads(GOLDEN_FULL.read_text(encoding="utf-8"))
    table, differ = full_verdicts(quick_doc, full_doc)
    settings = _settings_line(quick_doc["settings"]["paper"], full_doc["settings"]["paper"])
    differs = (
        f"Here the verdicts of {', '.join(differ)} differ from the full run's."
        if differ
        else "Here every verdict is the full run's."
    )
    indented = "\n".join("    " + line for line in table.splitlines())
    return (
        '!!! warning "The quick run, not the full report"\n'
        "    This page is the `report.md` of `dqhybrid reproduce --quick --no-animations`, run while the\n"
        f"    site was built: {settings}. Its verdicts may therefore differ from those of the full\n"
        f"    `dqhybrid reproduce`. {differs} The full run's verdict of every claim, from the golden\n"
        "    full report (`benchmarks/golden/full/report.json`, read when the site was built), is in the table\n"
        "    below. How each experiment is run and how to read the verdicts:\n"
        "    [How the experiments are run](../reproduction.md).\n"
        f"    Versions: {versions}. This run's [report.json](report.json) and\n"
        "    [manifest.json](manifest.json) are next to this page.\n\n"
        '???+ note "Verdicts of the full run (golden report), against this quick run"\n'
        f"{indented}\n\n"
    )


def on_files(files: Files, config: MkDocsConfig) -> Files:
    existing = os.environ.get("DQHYBRID_DOCS_REPORT")
    run = Path(existing) if existing else _run()
    if not (run / "report.md").is_file():
        raise PluginError(f"no report.md in {run}")
    text = (run / "report.md").read_text(encoding="utf-8")
    title, _, body = text.partition("\n")
    files.append(File.generated(config, PAGE, content=f"{title}: the quick run\n\n{_header(run)}{body}"))
    for name in ("report.json", "manifest.json"):
        files.append(File.generated(config, f"reproduction/{name}", abs_src_path=str(run / name)))
    for fig in sorted((run / "figures").glob("*.png")):
        files.append(File.generated(config, f"reproduction/figures/{fig.name}", abs_src_path=str(fig)))
    return files


def on_post_build(config: MkDocsConfig) -> None:
    global _TMP
    if _TMP is not None:
        _TMP.cleanup()
        _TMP = None
