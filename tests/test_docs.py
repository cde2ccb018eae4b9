"""Documentation checks: the docstring examples of the algebra run, the examples in
docs/conventions.md run, every module docstring points to docs/conventions.md,
and every public algebra function is documented with its shapes."""

from __future__ import annotations

import ast
import doctest
import importlib
import inspect
from pathlib import Path

import numpy as np
import pytest

import dqhybrid
from dqhybrid import algebra as A

SRC = Path(dqhybrid.__file__).resolve().parent
DOCS = Path(__file__).resolve().parents[1] / "docs" / "conventions.md"
FLAGS = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS


def _module_names():
    """Every module of the package (its examples are run), by dotted name."""
    out = []
    for path in sorted(SRC.rglob("*.py")):
        parts = ["dqhybrid", *path.relative_to(SRC).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        if parts[-1] != "__main__":
            out.append(".".join(parts))
    return out


#: Every module's docstring examples run (a module with none passes trivially; the list below must have some).
DOCTEST_MODULES = _module_names()
#: Modules of the public API whose examples are the first a user reads: each must have some.
EXAMPLE_MODULES = [
    "dqhybrid.algebra.dualquat",
    "dqhybrid.algebra.quaternion",
    "dqhybrid.algebra.value",
    "dqhybrid.params",
    "dqhybrid.streams.sources",
    "dqhybrid.jit",
    "dqhybrid.control.controllers",
    "dqhybrid.control.noise",
    "dqhybrid.control.lyapunov",
    "dqhybrid.analysis.metrics",
    "dqhybrid.systems.simulate",
    "dqhybrid.systems.solution",
    "dqhybrid.systems.plant",
    "dqhybrid.systems.reference",
    "dqhybrid.robots.plant",
    "dqhybrid.robots.control",
    "dqhybrid.robots.ik",
    "dqhybrid.experiments.scenario",
    "dqhybrid.montecarlo.kernel",
    "dqhybrid.montecarlo.sweep",
    "dqhybrid.testing",
]


@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=FLAGS, extraglobs={"np": np}, verbose=False)
    assert result.failed == 0, f"{result.failed} docstring example(s) of {name} failed (run doctest on it)"


@pytest.mark.parametrize("name", EXAMPLE_MODULES)
def test_the_public_modules_have_examples(name):
    tests = doctest.DocTestFinder().find(importlib.import_module(name))
    assert sum(len(t.examples) for t in tests) > 0, f"{name} has no docstring example"


@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ not shipped with this copy")
def test_conventions_examples_run():
    result = doctest.testfile(str(DOCS), module_relative=False, optionflags=FLAGS, verbose=False)
    assert result.attempted > 5
    assert result.failed == 0


@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ not shipped with this copy")
def test_conventions_cover_the_required_topics():
    text = DOCS.read_text(encoding="utf-8").lower()
    for topic in [
        "components last",
        "hamilton",
        "frame=",
        "body twist",
        "spatial twist",
        "vec6",
        "log_decoupled",
        "log_shortest",
        "singular point",
        "[0, 2π]",
        "normalize",
        "double cover",
        "hybrid time",
        "margins",
        "x_d* x_m",
        "hamiplus8",
        "pose_jacobian",
        "fkm",
        "scipy",
        "pytransform3d",
    ]:
        assert topic.lower() in text, f"docs/conventions.md does not mention {topic!r}"


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_module_docstring_points_to_conventions(path):
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    assert "docs/conventions.md" in doc, (
        f"{path.relative_to(SRC.parent)}: module docstring must point to docs/conventions.md"
    )


@pytest.mark.parametrize("name", sorted(n for n in A.__all__ if callable(getattr(A, n)) and not n.isupper()))
def test_public_algebra_functions_are_documented(name):
    obj = getattr(A, name)
    doc = inspect.getdoc(obj) or ""
    assert len(doc) > 20, f"dqhybrid.algebra.{name} has no real docstring"
    if inspect.isfunction(obj) and name not in ("check_unit_dq",):
        assert "(..." in doc or "(...)" in doc, f"dqhybrid.algebra.{name}: docstring does not state the array shapes"


@pytest.mark.parametrize("name", [n for n in DOCTEST_MODULES if "__all__" in vars(importlib.import_module(n))])
def test_all_lists_only_public_objects_that_exist(name):
    module = importlib.import_module(name)
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.__all__ names {attr!r}, which does not exist"
        assert not inspect.ismodule(getattr(module, attr)), f"{name}.__all__ leaks the module {attr!r}"
        assert not attr.startswith("_"), f"{name}.__all__ names the private {attr!r}"


COMPONENTS = Path(__file__).resolve().parents[1] / "docs" / "components.md"


@pytest.mark.skipif(not COMPONENTS.is_file(), reason="docs/ not shipped with this copy")
def test_the_components_page_is_the_one_the_declarations_render():
    from dqhybrid.experiments.components import components_markdown

    assert COMPONENTS.read_text(encoding="utf-8") == components_markdown(), (
        "docs/components.md is out of date: python -m dqhybrid.experiments.components > docs/components.md"
    )
