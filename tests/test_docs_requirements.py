"""The executed documentation pages need nothing the README's test command does not install.

The rule is one thing: every module an executed page (``docs/*.py``, ``docs/tutorials/*.py``)
imports is the standard library's, dqhybrid's, or one that a core dependency or the ``test``
extra of ``pyproject.toml`` declares by name. ``test_each_executed_page_runs`` then runs on a
machine where nothing was installed by hand, and a page that imports, say, IPython fails here
(on every machine, also one where IPython happens to be installed) rather than on a new
user's. The check reads the pages' import statements (``ast``, also imports inside functions)
and maps each top-level module to the distributions that provide it
(:func:`importlib.metadata.packages_distributions`, with the names of the declared
dependencies that are not installed here matched on their own names).
"""

from __future__ import annotations

import ast
import functools
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted([*DOCS.glob("*.py"), *(DOCS / "tutorials").glob("*.py")])

pytestmark = pytest.mark.skipif(not PAGES, reason="docs/ not shipped with this copy")


def _normal(name: str) -> str:
    """A distribution's name as PEP 503 compares them."""
    return re.sub(r"[-_.]+", "-", name).lower()


def declared(extras: tuple[str, ...] = ("test",)) -> set[str]:
    """The normalised names of the core dependencies and of ``extras``."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    reqs = list(project["dependencies"])
    for extra in extras:
        reqs += project["optional-dependencies"][extra]
    return {_normal(re.match(r"[A-Za-z0-9._-]+", r.strip()).group(0)) for r in reqs}


def imported_modules(source: str) -> set[str]:
    """The top-level names of every absolute import in ``source``."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


@functools.cache
def _providers() -> dict[str, set[str]]:
    """Top-level module -> the normalised names of the installed distributions that provide it.

    :func:`importlib.metadata.packages_distributions`, and the packages a distribution installs
    in a nested ``site-packages`` of its own (``pin`` puts ``pinocchio`` under ``cmeel.prefix``).
    """
    out: dict[str, set[str]] = {}
    for mod, dists in importlib.metadata.packages_distributions().items():
        out.setdefault(mod, set()).update(_normal(d) for d in dists)
    for dist in importlib.metadata.distributions():
        for f in dist.files or []:
            parts = f.parts  # e.g. ('cmeel.prefix', 'lib', 'python3.11', 'site-packages', 'pinocchio', '__init__.py')
            if len(parts) > 3 and parts[-3] == "site-packages" and parts[-1] == "__init__.py":
                out.setdefault(parts[-2], set()).add(_normal(dist.metadata["Name"]))
    return out


def undeclared(modules: set[str], allowed: set[str]) -> list[str]:
    """The modules of ``modules`` that neither the standard library, dqhybrid nor ``allowed`` provides."""
    providers = _providers()
    bad = []
    for mod in sorted(modules):
        if mod in sys.stdlib_module_names or mod == "dqhybrid":
            continue
        dists = providers.get(mod) or {_normal(mod)}
        if not dists & allowed:
            bad.append(mod)
    return bad


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(DOCS).as_posix())
def test_each_executed_page_imports_only_declared_dependencies(page):
    modules = imported_modules(page.read_text(encoding="utf-8"))
    for extra in ("test", "docs"):  # the tests run each page; the docs build executes it
        bad = undeclared(modules, declared((extra,)))
        assert not bad, (
            f"{page.relative_to(ROOT)} imports {bad}, which neither the core dependencies nor the {extra} extra "
            "of pyproject.toml install: add them to both extras, or do without them"
        )


def test_the_check_can_fail():
    allowed = declared()
    assert "numpy" in allowed and "pin" in allowed and "jupytext" in allowed
    assert undeclared({"numpy", "os", "dqhybrid", "PIL", "pinocchio"}, allowed) == []
    assert undeclared({"IPython", "not_a_module_anywhere"}, allowed) == ["IPython", "not_a_module_anywhere"]
    assert imported_modules("import a.b\nfrom c.d import e\nfrom . import f\ndef g():\n    import h\n") == {
        "a",
        "c",
        "h",
    }
