"""The documentation site's sources, checked without building it (CI runs ``mkdocs build --strict``).

(a) Every public name, every entry of the ``__all__`` of a subpackage or top-level module, has a
mkdocstrings entry (``::: dotted.path``) on an API reference page of ``docs/api/``, and each entry
resolves to that very object; the site's layer pages cover every layer of ``tests/test_layers.py``.
(b) Every executed page (tutorials, Getting started, Concepts, How to add a component) is a
jupytext percent-format file that mkdocs.yml includes and the nav lists; the slow check runs
each one as a script. See ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MKDOCS = ROOT / "mkdocs.yml"

pytestmark = pytest.mark.skipif(
    not (DOCS / "_hooks" / "api_names.py").is_file() or not MKDOCS.is_file(), reason="docs/ not shipped with this copy"
)

if (DOCS / "_hooks").is_dir():
    sys.path.insert(0, str(DOCS / "_hooks"))
    import api_names  # noqa: E402
else:  # pragma: no cover
    api_names = None

#: The executed pages: jupytext percent-format Python files run during the build.
NOTEBOOKS = sorted([*DOCS.glob("*.py"), *(DOCS / "tutorials").glob("*.py")])


def _public():
    return api_names.public_names() if api_names else []


def test_the_public_modules_are_every_module_with_an_all():
    """A new subpackage with an ``__all__`` must be added to PUBLIC_MODULES (and so to the API pages)."""
    import dqhybrid

    src = Path(dqhybrid.__file__).resolve().parent
    found = set()
    for init in src.rglob("__init__.py"):
        name = ".".join(["dqhybrid", *init.parent.relative_to(src).parts])
        if getattr(importlib.import_module(name), "__all__", None):
            found.add(name)
    for path in src.glob("*.py"):
        if path.stem not in ("__init__", "__main__") and getattr(
            importlib.import_module(f"dqhybrid.{path.stem}"), "__all__", None
        ):
            found.add(f"dqhybrid.{path.stem}")
    assert found == set(api_names.PUBLIC_MODULES), (
        f"modules with an __all__ not in docs/_hooks/api_names.py PUBLIC_MODULES: {sorted(found - set(api_names.PUBLIC_MODULES))}; "
        f"listed there without one: {sorted(set(api_names.PUBLIC_MODULES) - found)}"
    )


def test_there_are_public_names():
    names = _public()
    assert len(names) > 150
    assert ("dqhybrid.algebra", "mul") in names and ("dqhybrid.plots", "plot_solution") in names


@pytest.mark.parametrize("module, name", _public(), ids=lambda v: v)
def test_every_public_name_has_an_api_entry(module, name):
    paths = api_names.directives()
    entry = api_names.entry_of(module, name, paths)
    assert entry is not None, (
        f"{module}.{name} is in {module}.__all__ but not in the API reference: "
        f"add a line '::: {module}.{name}' to the page of its layer in docs/api/"
    )
    owner, _, attr = entry.rpartition(".")
    assert getattr(importlib.import_module(owner), attr) is getattr(importlib.import_module(module), name), (
        f"{entry} (docs/api/{paths[entry]}) is not the object {module}.{name}"
    )


def test_every_api_entry_names_something_that_exists():
    for path, page in api_names.directives().items():
        owner, _, attr = path.rpartition(".")
        try:
            importlib.import_module(path)
            continue
        except ImportError:
            pass
        assert hasattr(importlib.import_module(owner), attr), f"docs/api/{page}: '::: {path}' does not exist"


def test_the_checks_can_fail(tmp_path):
    (tmp_path / "page.md").write_text("# x\n\n::: dqhybrid.algebra.mul\n\n::: dqhybrid.plots.hybrid.plot_flows\n")
    paths = api_names.directives(tmp_path)
    assert api_names.entry_of("dqhybrid.algebra", "mul", paths) == "dqhybrid.algebra.mul"
    assert api_names.entry_of("dqhybrid.plots", "plot_flows", paths) == "dqhybrid.plots.hybrid.plot_flows"
    assert api_names.entry_of("dqhybrid.algebra", "conj", paths) is None
    assert api_names.entry_of("dqhybrid.control", "mul", paths) is None  # another module's name


def test_the_api_pages_cover_every_layer_and_are_in_the_nav():
    from test_layers import RANKS

    nav = MKDOCS.read_text(encoding="utf-8")
    documented = {m.split(".")[1] for m in api_names.PUBLIC_MODULES}
    without_all = {"cli", "__main__"}  # the command: described in Getting started and --help
    assert set(RANKS) - without_all <= documented, sorted(set(RANKS) - without_all - documented)
    for page in sorted((DOCS / "api").glob("*.md")):
        assert f"api/{page.name}" in nav, f"docs/api/{page.name} is not in the nav of mkdocs.yml"


# --- (b) the executed pages ---------------------------------------------------------------------------


def test_the_executed_pages_are_there():
    names = {p.relative_to(DOCS).as_posix() for p in NOTEBOOKS}
    for required in [
        "getting-started.py",
        "concepts.py",
        "adding-a-component.py",
        "tutorials/algebra.py",
        "tutorials/experiment1.py",
        "tutorials/sweep.py",
        "tutorials/manipulator.py",
        "tutorials/dynamics.py",
        "tutorials/tracking.py",
    ]:
        assert required in names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.relative_to(DOCS).as_posix())
def test_each_executed_page_is_jupytext_percent_format(path):
    import jupytext  # in the test extra (tests/test_docs_requirements.py states the rule)

    text = path.read_text(encoding="utf-8")
    assert jupytext.formats.guess_format(text, ".py")[0] == "percent", f"{path.name} is not in percent format"
    nb = jupytext.reads(text, fmt="py:percent")
    kinds = [c.cell_type for c in nb.cells]
    assert kinds.count("code") >= 1 and kinds.count("markdown") >= 2, kinds
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.lstrip().startswith("# "), (
        f"{path.name}: the first cell must be markdown with the page's '# title'"
    )
    assert nb.metadata.get("kernelspec", {}).get("language") == "python"
    assert all("# %%" not in c.source for c in nb.cells), "a cell marker was not recognised"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.relative_to(DOCS).as_posix())
def test_each_executed_page_is_included_and_in_the_nav(path):
    rel = path.relative_to(DOCS).as_posix()
    config = MKDOCS.read_text(encoding="utf-8")
    include = re.search(r"include: \[(.*?)\]", config).group(1)
    patterns = [p.strip().strip('"') for p in include.split(",")]
    assert any(Path(rel).match(p) for p in patterns), f"{rel} is not in mkdocs-jupyter's include of mkdocs.yml"
    assert f": {rel}" in config, f"{rel} is not in the nav of mkdocs.yml"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.relative_to(DOCS).as_posix())
def test_each_executed_page_runs(path, tmp_path):
    """As the build runs it (a fresh interpreter), minus the notebook display: a few seconds each."""
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.run(
        [sys.executable, str(path)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, f"{path.name} failed:\n{proc.stderr[-3000:]}"
