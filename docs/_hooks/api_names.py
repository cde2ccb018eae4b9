"""The public names of dqhybrid and where the API reference pages document them.

Shared by the MkDocs hook ``api_count.py`` (which counts what the built site shows) and
``tests/test_docs_site.py`` (which checks, without a build, that every name has its entry).
A public name is one listed in the ``__all__`` of a subpackage or top-level module
(``PUBLIC_MODULES``); its entry is a mkdocstrings ``::: dotted.path`` line in ``docs/api/*.md``
whose path is ``dqhybrid.<module>.<name>`` or, for the lazily re-exported names of
``dqhybrid.plots``, the submodule that defines it. Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

API_DIR = Path(__file__).resolve().parents[1] / "api"

#: Every module whose ``__all__`` is the public API, by layer (README's "What is in it" table).
PUBLIC_MODULES = (
    "dqhybrid.algebra",
    "dqhybrid.streams",
    "dqhybrid.jit",
    "dqhybrid.kernels",
    "dqhybrid.params",
    "dqhybrid.plugins",
    "dqhybrid.mechanics",
    "dqhybrid.testing",
    "dqhybrid.hybrid",
    "dqhybrid.control",
    "dqhybrid.analysis",
    "dqhybrid.systems",
    "dqhybrid.systems.compiled",
    "dqhybrid.robots",
    "dqhybrid.experiments",
    "dqhybrid.experiments.core",
    "dqhybrid.experiments.paper",
    "dqhybrid.experiments.report",
    "dqhybrid.montecarlo",
    "dqhybrid.plots",
)

_DIRECTIVE = re.compile(r"^::: *([A-Za-z_][\w.]*)\s*$", re.M)


def public_names() -> list[tuple[str, str]]:
    """``(module, name)`` for every name of every ``PUBLIC_MODULES`` entry's ``__all__``."""
    return [(m, n) for m in PUBLIC_MODULES for n in importlib.import_module(m).__all__]


def directives(api_dir: Path = API_DIR) -> dict[str, str]:
    """Every ``::: path`` of the API pages -> the page (file name) it is on."""
    out: dict[str, str] = {}
    for page in sorted(api_dir.glob("*.md")):
        for path in _DIRECTIVE.findall(page.read_text(encoding="utf-8")):
            out[path] = page.name
    return out


def entry_of(module: str, name: str, paths: dict[str, str]) -> str | None:
    """The documented path of ``module.name`` among ``paths``, or None if it has no entry."""
    direct = f"{module}.{name}"
    if direct in paths:
        return direct
    for path in paths:  # a re-export documented where it is defined (dqhybrid.plots.hybrid.plot_flows)
        if path.startswith(module + ".") and path.rpartition(".")[2] == name:
            return path
    return None
