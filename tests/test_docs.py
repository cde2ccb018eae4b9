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

DOCTEST_MODULES = [
    "dqhybrid.algebra",
    "dqhybrid.algebra.dualquat",
    "dqhybrid.algebra.quaternion",
    "dqhybrid.algebra.interop",
    "dqhybrid.algebra.value",
    "dqhybrid.algebra._kernels",
    "dqhybrid.algebra._validation",
    "dqhybrid.streams.sources",
    "dqhybrid.jit",
    "dqhybrid.testing",
]


@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=FLAGS, extraglobs={"np": np}, verbose=False)
    assert result.failed == 0, f"{result.failed} docstring example(s) of {name} failed (run doctest on it)"


def test_the_main_modules_have_examples():
    for name in ("dqhybrid.algebra.dualquat", "dqhybrid.algebra.quaternion", "dqhybrid.algebra.value"):
        tests = doctest.DocTestFinder().find(importlib.import_module(name))
        assert sum(len(t.examples) for t in tests) > 0, name


@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ not shipped with this copy")
def test_conventions_examples_run():
    result = doctest.testfile(str(DOCS), module_relative=False, optionflags=FLAGS, verbose=False)
    assert result.attempted > 5
    assert result.failed == 0


@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ not shipped with this copy")
def test_conventions_cover_the_required_topics():
    text = DOCS.read_text(encoding="utf-8").lower()
    for topic in [
        "components last", "hamilton", "frame=", "body twist", "spatial twist", "vec6",
        "log_decoupled", "log_shortest", "singular point", "[0, 2π]", "normalize", "double cover",
        "hybrid time", "margins", "x_d* x_m", "hamiplus8", "pose_jacobian", "fkm",
        "scipy", "pytransform3d",
    ]:
        assert topic.lower() in text, f"docs/conventions.md does not mention {topic!r}"


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_module_docstring_points_to_conventions(path):
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    assert "docs/conventions.md" in doc, f"{path.relative_to(SRC.parent)}: module docstring must point to docs/conventions.md"


@pytest.mark.parametrize("name", sorted(n for n in A.__all__ if callable(getattr(A, n)) and not n.isupper()))
def test_public_algebra_functions_are_documented(name):
    obj = getattr(A, name)
    doc = inspect.getdoc(obj) or ""
    assert len(doc) > 20, f"dqhybrid.algebra.{name} has no real docstring"
    if inspect.isfunction(obj) and name not in ("check_unit_dq",):
        assert "(..." in doc or "(...)" in doc, f"dqhybrid.algebra.{name}: docstring does not state the array shapes"
