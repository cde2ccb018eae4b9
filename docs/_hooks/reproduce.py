"""MkDocs hook: the Reproduction report page is the report of a ``dqhybrid reproduce --quick`` run made by the build.

During ``on_files`` it runs ``python -m dqhybrid reproduce --quick --no-animations --quiet``
into a temporary folder (about 35 s on two cores) and adds that run's ``report.md`` as the
page ``reproduction/report.md``, its figures under ``reproduction/figures/`` (the report's own
relative links, unchanged) and ``report.json`` / ``manifest.json`` next to it. A failing run
fails the build. Setting ``DQHYBRID_DOCS_REPORT=DIR`` uses an existing run's folder instead
(for ``mkdocs serve`` while writing; a clean build runs it). Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import logging
import os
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


def _header(run: Path) -> str:
    manifest = json.loads((run / "manifest.json").read_text(encoding="utf-8"))
    versions = ", ".join(f"{k} {v}" for k, v in manifest.get("versions", {}).items())
    return (
        '!!! info "Made by this build"\n'
        "    This page is the `report.md` of `dqhybrid reproduce --quick --no-animations`, run while the\n"
        "    site was built (fewer seeds and coarser sampling than the full run; how each experiment is\n"
        "    run and how to read the verdicts: [How the experiments are run](../reproduction.md)).\n"
        f"    Versions: {versions}. The run's [report.json](report.json) and\n"
        "    [manifest.json](manifest.json) are next to this page.\n\n"
    )


def on_files(files: Files, config: MkDocsConfig) -> Files:
    existing = os.environ.get("DQHYBRID_DOCS_REPORT")
    run = Path(existing) if existing else _run()
    if not (run / "report.md").is_file():
        raise PluginError(f"no report.md in {run}")
    text = (run / "report.md").read_text(encoding="utf-8")
    title, _, body = text.partition("\n")
    files.append(File.generated(config, PAGE, content=f"{title}\n\n{_header(run)}{body}"))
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
