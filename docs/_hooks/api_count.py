"""MkDocs hook: print how many public names the built API reference documents, of how many.

After the build it reads every public name (``api_names.public_names``), finds its entry in
``docs/api/*.md`` and checks that the built page has the anchor mkdocstrings gives it, and
whether its docstring is non-empty (griffe, the loader mkdocstrings uses). It logs
``API reference: N of M public names documented (K with a docstring)`` and fails the build
(strict mode) when a name has no entry. Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from mkdocs.config.defaults import MkDocsConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))
import api_names  # noqa: E402

log = logging.getLogger("mkdocs.hooks.api_count")


def on_post_build(config: MkDocsConfig) -> None:
    import griffe

    paths = api_directives = api_names.directives()
    site = Path(config.site_dir)
    html = {
        page: (site / "api" / Path(page).stem / "index.html").read_text(encoding="utf-8")
        for page in set(api_directives.values())
    }
    loaded = griffe.load(
        "dqhybrid", search_paths=[str(Path(config.config_file_path).parent / "src")], docstring_parser="numpy"
    )
    names = api_names.public_names()
    shown, with_doc, missing = 0, 0, []
    for module, name in names:
        entry = api_names.entry_of(module, name, paths)
        if entry is None or f'id="{entry}"' not in html[paths[entry]]:
            missing.append(f"{module}.{name}")
            continue
        shown += 1
        obj = loaded[entry.removeprefix("dqhybrid.")]
        if obj.docstring is not None and obj.docstring.value.strip():
            with_doc += 1
    log.info("API reference: %d of %d public names documented (%d with a docstring)", shown, len(names), with_doc)
    if missing:
        log.warning("API reference: no entry for %s (add a '::: path' line to docs/api/)", ", ".join(missing))
