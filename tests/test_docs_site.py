"""The documentation site's sources, checked without building it (CI runs ``mkdocs build --strict``).

(a) Every public name, every entry of the ``__all__`` of a subpackage or top-level module, has a
mkdocstrings entry (``::: dotted.path``) on an API reference page of ``docs/api/``, and each entry
resolves to that very object; the site's layer pages cover every layer of ``tests/test_layers.py``.
(b) Every executed page (tutorials, Getting started, Concepts, How to add a component) is a
jupytext percent-format file that mkdocs.yml includes and the nav lists; the slow check runs
each one as a script. (c) The docstrings' Sphinx roles become cross-references or plain code at build
time (``docs/_hooks/sphinx_roles.py``), and ``docs/_hooks/check_site.py`` fails on a raw role left in a
built site (and checks ``site/`` where one has been built). (d) The quick-run report page compares
its verdicts with the golden full report's. See ``docs/conventions.md``.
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


# --- (c) Sphinx roles in docstrings ---------------------------------------------------------------------

if (DOCS / "_hooks" / "sphinx_roles.py").is_file():
    import check_site  # noqa: E402
    import sphinx_roles  # noqa: E402


def _fake_resolve(target):
    known = {
        "Plant": "dqhybrid.systems.Plant",
        "dqhybrid.systems.Plant": "dqhybrid.systems.Plant",
        "dqhybrid.systems.simulate": "dqhybrid.systems.simulate",
        "simulate": "dqhybrid.systems.simulate",
        "Solution.summary": "dqhybrid.systems.Solution.summary",
        "dqhybrid.params.Param.coerce": "dqhybrid.params.Param.coerce",
        "Param.n_fields": "dqhybrid.params.Param.n_fields",
        "PLANTS": "dqhybrid.systems.PLANTS",
        "dqhybrid.systems": "dqhybrid.systems",
        "RunTooLargeError": "dqhybrid.systems.simulate.RunTooLargeError",
        "IDENTITY": "dqhybrid.algebra.IDENTITY",
    }
    return known.get(target)


@pytest.mark.parametrize(
    "text, expected",
    [
        (":class:`Plant`", "[`Plant`][dqhybrid.systems.Plant]"),
        (":func:`~dqhybrid.systems.simulate`", "[`simulate`][dqhybrid.systems.simulate]"),
        (":func:`dqhybrid.systems.simulate`", "[`dqhybrid.systems.simulate`][dqhybrid.systems.simulate]"),
        (":func:`.simulate`", "[`simulate`][dqhybrid.systems.simulate]"),
        (":meth:`Solution.summary`", "[`Solution.summary`][dqhybrid.systems.Solution.summary]"),
        (
            ":meth:`Param.coerce <dqhybrid.params.Param.coerce>`",
            "[`Param.coerce`][dqhybrid.params.Param.coerce]",
        ),
        (":attr:`Param.n_fields`", "[`Param.n_fields`][dqhybrid.params.Param.n_fields]"),
        (":data:`PLANTS`", "[`PLANTS`][dqhybrid.systems.PLANTS]"),
        (":mod:`dqhybrid.systems`", "[`dqhybrid.systems`][dqhybrid.systems]"),
        (":exc:`RunTooLargeError`", "[`RunTooLargeError`][dqhybrid.systems.simulate.RunTooLargeError]"),
        (":obj:`IDENTITY`", "[`IDENTITY`][dqhybrid.algebra.IDENTITY]"),
        (":const:`IDENTITY`", "[`IDENTITY`][dqhybrid.algebra.IDENTITY]"),
        (":py:class:`Plant`", "[`Plant`][dqhybrid.systems.Plant]"),
        (":class:`!Plant`", "`Plant`"),  # Sphinx's "do not link"
        (":func:`numpy.linalg.norm`", "`numpy.linalg.norm`"),  # not rendered: plain code, never a broken link
        (":func:`~os.replace`", "`replace`"),
        (":meth:`plant.step(x,\n    u) <dqhybrid.systems.Plant>`", "[`plant.step(x, u)`][dqhybrid.systems.Plant]"),
        (":math:`x^+ = G(x)`", r"\(x^+ = G(x)\)"),
        (":ref:`conventions`", "`conventions`"),  # a role of no object: plain code
        # the type of a numpy item is shown as code: a role there is its bare title
        (
            "frames : see :func:`simulate`\n    As :func:`simulate`.",
            "frames : see simulate\n    As [`simulate`][dqhybrid.systems.simulate].",
        ),
        ("*args, **kw : :class:`~dqhybrid.systems.Plant`", "*args, **kw : Plant"),
        (":c:func:`malloc`", "`malloc`"),  # another domain
        ("a ``literal`` and a `code` span, a:b:`c`", "a ``literal`` and a `code` span, a:b:`c`"),  # untouched
        (
            "see :func:`simulate` and :class:`Plant`.",
            "see [`simulate`][dqhybrid.systems.simulate] and [`Plant`][dqhybrid.systems.Plant].",
        ),
    ],
)
def test_sphinx_roles_convert(text, expected):
    out = sphinx_roles.convert(text, _fake_resolve)
    assert out == expected
    assert not sphinx_roles.ROLE_RE.search(out)


def test_sphinx_roles_resolve_against_the_package():
    """Short, relative and full names resolve to the identifiers the API pages render; others do not."""
    import griffe  # the test extra installs it (with mkdocstrings-python), as the docs extra does

    loader = griffe.GriffeLoader(search_paths=[str(ROOT / "src")], docstring_parser=griffe.Parser.numpy)
    pkg = loader.load("dqhybrid")
    resolver = sphinx_roles.Resolver(loader.modules_collection, sphinx_roles.rendered(loader.modules_collection))
    solution = pkg["systems.solution.Solution"]
    assert resolver.resolve("Solution", solution) == "dqhybrid.systems.Solution"  # its own module, re-exported
    assert resolver.resolve("dqhybrid.systems.simulate", solution) == "dqhybrid.systems.simulate"
    assert resolver.resolve("Plant", pkg["hybrid.solver"]) == "dqhybrid.systems.Plant"  # by the rendered names
    assert resolver.resolve("dqhybrid.params.Param.coerce", solution) == "dqhybrid.params.Param.coerce"
    assert resolver.resolve("dqhybrid.plots.plot_solution", solution) == "dqhybrid.plots.solution.plot_solution"
    assert resolver.resolve("dqhybrid.systems", solution) == "dqhybrid.systems"  # its [](){#...} anchor
    # Class.member from a module that does not import the class: by the rendered names it ends
    assert resolver.resolve("Solution.summary", pkg["hybrid"]) == "dqhybrid.systems.Solution.summary"
    assert resolver.resolve("simulate", pkg["plots"]) is None  # hybrid's or systems'? ambiguous: plain code
    assert resolver.resolve("numpy.random.Generator", solution) is None
    assert resolver.resolve("dqhybrid.algebra._kernels.exp_series", solution) is None  # private: not rendered
    # the whole package: no role is left in any docstring
    sphinx_roles.convert_package(pkg, loader.modules_collection)
    left, seen = [], set()

    def walk(obj):
        if obj.is_alias or id(obj) in seen:
            return
        seen.add(id(obj))
        if obj.docstring is not None and sphinx_roles.ROLE_RE.search(obj.docstring.value):
            left.append(obj.path)
        for member in obj.members.values():
            walk(member)

    walk(pkg)
    assert not left, left


def test_every_module_section_of_the_api_pages_has_its_anchor():
    """A module's entry has no heading of its own (show_root_heading: false): ``[](){#path}`` is what links to it."""
    anchors = set(sphinx_roles.anchors())
    for path, _, heading in sphinx_roles.directives():
        if not heading:
            assert path in anchors, f"docs/api/: add '[](){{#{path}}}' above the heading of '::: {path}'"


def test_mkdocs_loads_the_extension():
    config = MKDOCS.read_text(encoding="utf-8")
    assert "docs/_hooks/sphinx_roles.py:SphinxRoles" in config
    assert "pymdownx.arithmatex" in config  # the :math: roles
    assert "\n  - autorefs\n" in config  # registers the module anchors


def test_check_site_fails_on_a_raw_role(tmp_path, capsys):
    page = tmp_path / "api" / "systems" / "index.html"
    page.parent.mkdir(parents=True)
    page.write_text(
        '<p>Runs a <a href="#x"><code>Plant</code></a> with <code>x[:, :3]</code>; write <code>:class:`Plant`</code>.</p>',
        encoding="utf-8",
    )
    assert check_site.main(["check_site", str(tmp_path)]) == 0  # a link, and a role quoted as code
    for raw in [
        "<p>Runs a :class:<code>Plant</code>.</p>",
        "<p>see :py:func:<code>simulate</code></p>",
        "<td>:math:<code>x</code></td>",
    ]:
        page.write_text(raw, encoding="utf-8")
        assert check_site.main(["check_site", str(tmp_path)]) == 1
        assert "api/systems/index.html" in capsys.readouterr().err
    assert check_site.main(["check_site", str(tmp_path / "nothing")]) == 2


@pytest.mark.skipif(not (ROOT / "site" / "api").is_dir(), reason="no built site/ (mkdocs build --strict)")
def test_the_built_site_has_no_raw_role():
    assert check_site.raw_roles(ROOT / "site") == {}


# --- (d) the quick-run report page -------------------------------------------------------------------


def test_the_quick_report_page_shows_the_full_runs_verdicts():
    import json

    import reproduce

    golden = ROOT / "benchmarks" / "golden"
    quick = json.loads((golden / "quick" / "report.json").read_text(encoding="utf-8"))
    full = json.loads(reproduce.GOLDEN_FULL.read_text(encoding="utf-8"))
    table, differ = reproduce.full_verdicts(quick, full)
    assert {"C1b", "C1d", "C2a"} <= set(differ)
    assert "C2b" not in differ  # the same verdict, each at its own main period
    assert f"| C1b (differs) | exp1 | **{next(v['verdict'] for v in full['verdicts'] if v['id'] == 'C1b')}** |" in table
    assert table.count("\n") == len(full["verdicts"]) + 1
