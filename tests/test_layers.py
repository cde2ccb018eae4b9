"""The folder tree is the architecture: modules import only from their own or lower layers.

Every module under ``src/dqhybrid`` is parsed with :mod:`ast` (imports inside
functions included) and checked against the rank table below. A subpackage
or top-level module missing from the table fails the test: add it to
``RANKS`` with its layer. Nothing below ``plots`` may import matplotlib.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import dqhybrid

PACKAGE = "dqhybrid"
SRC = Path(dqhybrid.__file__).resolve().parent

#: Layer of each subpackage / top-level module (lower imports nothing higher).
RANKS = {
    "algebra": 0,
    "streams": 0,  # random streams: per-trial PCG64 and the counter-based stream
    "jit": 0,  # the compile helper of the per-element kernels (numba)
    "kernels": 0,  # the public kernel toolkit: ABI, registration, per-element algebra, validation
    "params": 0,  # parameter declarations and component registries
    "plugins": 0,  # entry points of the group dqhybrid.plugins, loaded lazily by the registries; imports no dqhybrid
    "mechanics": 0,  # rigid-body facts: inertia tensors
    "testing": 2.5,  # public test helpers and the conformance checks: they drive systems.simulate and the kernels
    "hybrid": 1,
    "control": 2,
    "analysis": 2,
    "systems": 2.5,  # protocols, plants, references, simulate / Solution and their backends
    "robots": 3,
    "experiments": 4,
    "montecarlo": 4,
    "plots": 5,
    "cli": 6,
    "__main__": 6,
}
ROOT = "<root>"  # dqhybrid/__init__.py: rank 0, imports no subpackage at all
#: Upward imports by name (``importlib.import_module("dqhybrid....")``) that are allowed, with why.
#: ``Solution.plot()`` hands off to the plots layer, as python-control's results do; matplotlib is
#: imported only when it is called.
SANCTIONED_HOOKS = {("dqhybrid.systems.solution", "dqhybrid.plots.solution")}
MATPLOTLIB_MIN_RANK = RANKS["plots"]


def layer_of(module: str) -> str:
    """``dqhybrid.control.laws`` -> ``control``; ``dqhybrid`` -> ``<root>``."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        raise ValueError(f"not a {PACKAGE} module: {module}")
    return parts[1] if len(parts) > 1 else ROOT


def rank_of(layer: str) -> float:
    if layer == ROOT:
        return 0
    if layer not in RANKS:
        raise KeyError(
            f"'{layer}' is not in the layer table of tests/test_layers.py: add "
            f"RANKS[{layer!r}] = <rank> (algebra=0 ... cli=6) so that its imports are checked"
        )
    return RANKS[layer]


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = [PACKAGE, *rel.parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(module: str, source: str, is_package: bool):
    """Absolute names of everything ``source`` imports, with the line numbers.

    ``from dqhybrid import algebra`` counts as importing ``dqhybrid.algebra``;
    ``from dqhybrid import __version__`` as importing the package root.
    """
    tree = ast.parse(source)
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and node.args[0].value.startswith(PACKAGE + ".")
        ):
            if (module, node.args[0].value) not in SANCTIONED_HOOKS:  # an import by name counts as an import
                yield node.args[0].value, node.lineno
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                if node.level > 1:
                    base = base[: -(node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            if target == PACKAGE:
                for alias in node.names:
                    sub = alias.name in RANKS or (SRC / alias.name).is_dir() or (SRC / f"{alias.name}.py").is_file()
                    yield (f"{PACKAGE}.{alias.name}" if sub else PACKAGE), node.lineno
            else:
                yield target, node.lineno


def violations(module: str, source: str, is_package: bool = False):
    """Human-readable list of layer violations of one module's source."""
    src_layer = layer_of(module)
    src_rank = rank_of(src_layer)
    found = []
    for target, line in imported_modules(module, source, is_package):
        top = target.split(".")[0]
        if top == "matplotlib" and src_rank < MATPLOTLIB_MIN_RANK:
            found.append(f"{module}:{line} imports matplotlib below the plots layer")
        if top != PACKAGE:
            continue
        dst_layer = layer_of(target)
        if src_layer == ROOT:
            if dst_layer != ROOT:
                found.append(f"{module}:{line} (package root) imports {target}; the root imports no subpackage")
            continue
        if rank_of(dst_layer) > src_rank:
            found.append(
                f"{module}:{line} imports {target}: layer '{dst_layer}' (rank {rank_of(dst_layer)}) "
                f"is above '{src_layer}' (rank {src_rank})"
            )
    return found


def _modules():
    return sorted(SRC.rglob("*.py"))


def test_source_tree_found():
    names = [module_name(p) for p in _modules()]
    assert "dqhybrid.algebra.dualquat" in names
    assert "dqhybrid" in names


def test_every_subpackage_has_a_layer():
    unknown = sorted({layer_of(module_name(p)) for p in _modules()} - set(RANKS) - {ROOT})
    assert not unknown, f"subpackages/modules without a layer: {unknown}; add them to RANKS in tests/test_layers.py"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: module_name(p))
def test_imports_only_downward(path):
    module = module_name(path)
    found = violations(module, path.read_text(encoding="utf-8"), path.name == "__init__.py")
    assert not found, "\n".join(found)


# --- the checker itself can fail --------------------------------------------


@pytest.mark.parametrize(
    "module, source, expected",
    [
        ("dqhybrid.algebra.x", "from dqhybrid.control import laws", "above 'algebra'"),
        ("dqhybrid.algebra.x", "import dqhybrid.hybrid.arc", "above 'algebra'"),
        ("dqhybrid.hybrid.x", "def f():\n    from dqhybrid.robots import comau\n", "above 'hybrid'"),
        ("dqhybrid.control.x", "from ..experiments import runner", "above 'control'"),
        ("dqhybrid.robots.x", "from dqhybrid import plots", "above 'robots'"),
        ("dqhybrid.experiments.x", "import matplotlib.pyplot as plt", "matplotlib below the plots layer"),
        ("dqhybrid.hybrid.x", "from matplotlib import pyplot", "matplotlib below the plots layer"),
        ("dqhybrid.testing", "from dqhybrid.robots import ROBOTS", "above 'testing'"),
        ("dqhybrid", "from dqhybrid.algebra import mul", "imports no subpackage"),
        ("dqhybrid", "from . import algebra", "imports no subpackage"),
        (
            "dqhybrid.control.x",
            "import importlib\nimportlib.import_module('dqhybrid.plots.solution')",
            "above 'control'",
        ),
    ],
)
def test_checker_catches_violations(module, source, expected):
    is_package = module == "dqhybrid"
    found = violations(module, source, is_package)
    assert found and expected in found[0], found


@pytest.mark.parametrize(
    "module, source",
    [
        ("dqhybrid.control.x", "from dqhybrid.algebra import mul\nfrom dqhybrid.hybrid import arc"),
        ("dqhybrid.control.x", "from dqhybrid.analysis import lyapunov"),  # same rank
        ("dqhybrid.control.x", "from . import _laws\nfrom .. import algebra"),
        ("dqhybrid.plots.x", "import matplotlib.pyplot as plt\nfrom dqhybrid.experiments import run"),
        ("dqhybrid.cli.x", "from dqhybrid.plots import figure\nfrom dqhybrid import __version__"),
        ("dqhybrid.testing", "from dqhybrid.algebra import from_rotation_translation"),
        ("dqhybrid.testing", "from dqhybrid.systems.compiled.generic import compile_kernel"),
    ],
)
def test_checker_accepts_downward_imports(module, source):
    assert violations(module, source) == []


def test_unknown_subpackage_fails_with_instructions():
    with pytest.raises(KeyError, match=r"'estimation' is not in the layer table .* add RANKS\['estimation'\]"):
        violations("dqhybrid.estimation.kalman", "from dqhybrid.algebra import mul")


# --- no import cycle inside a package ---------------------------------------
#
# The modules of one layer's package (``dqhybrid.experiments`` and everything under it, ``dqhybrid.plots``,
# ...) import each other in one direction only: the graph of their imports has no cycle. Every import
# counts, as for the layers above: at module level, inside functions (a function's import runs when it
# is called, and then it is the same circle) and under ``TYPE_CHECKING`` (the type checker follows
# those). ``from dqhybrid.x import y`` is an import of the module ``dqhybrid.x.y`` if that is a module,
# else of the package ``dqhybrid.x`` (its ``__init__``); a package's ``__init__`` that its submodules
# import is one node of the graph like any module.

#: Cycles allowed, each named with its reason (none today). The test fails on a cycle through any other
#: module, and on an entry here that is in no cycle any more (strike it out).
ALLOWED_CYCLES: dict[str, str] = {
    # none: the circles of issue 23 (experiments, report, plots, systems/compiled, solution <-> _results)
    # are gone; a new entry names its modules and why the circle must stay
}


def _module_names() -> set[str]:
    return {module_name(p) for p in _modules()}


def import_graph(sources: dict[str, tuple[str, bool]], known: set[str]) -> dict[str, set[str]]:
    """``{module: modules of the same layer package it imports}`` of ``{module: (source, is_package)}``."""
    graph: dict[str, set[str]] = {m: set() for m in sources}
    for module, (source, is_package) in sources.items():
        layer = layer_of(module)
        tree = ast.parse(source)
        names = {  # "from PKG import a, b": the submodules a, b where they are modules
            (node.lineno, alias.name)
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom)
            for alias in node.names
        }
        for target, line in imported_modules(module, source, is_package):
            if target.split(".")[0] != PACKAGE or layer_of(target) != layer or layer == ROOT:
                continue
            subs = [f"{target}.{n}" for ln, n in names if ln == line and f"{target}.{n}" in known]
            for dst in subs or [target]:
                while dst not in known and "." in dst:  # "import a.b.c" of a name inside a module
                    dst = dst.rpartition(".")[0]
                if dst != module and dst in known:
                    graph[module].add(dst)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _tree_cycles() -> list[list[str]]:
    sources = {module_name(p): (p.read_text(encoding="utf-8"), p.name == "__init__.py") for p in _modules()}
    return cycles(import_graph(sources, set(sources)))


def test_no_import_cycle_inside_a_package():
    bad = [c for c in _tree_cycles() if not set(c) <= set(ALLOWED_CYCLES)]
    assert not bad, "import cycles inside a package (make the imports run one way):\n" + "\n".join(
        " <-> ".join(c) for c in bad
    )


def test_every_allowed_cycle_is_still_one():
    cyclic = {m for c in _tree_cycles() for m in c}
    stale = sorted(set(ALLOWED_CYCLES) - cyclic)
    assert not stale, f"no longer in an import cycle: {stale}; remove them from ALLOWED_CYCLES"


def test_the_experiments_have_no_cycle_and_none_allowed():
    assert not [m for m in ALLOWED_CYCLES if layer_of(m) == "experiments"]
    assert not [c for c in _tree_cycles() if layer_of(c[0]) == "experiments"]


@pytest.mark.parametrize(
    "sources, expected",
    [
        # two siblings at module level
        (
            {
                "dqhybrid.experiments.a": "from dqhybrid.experiments import b",
                "dqhybrid.experiments.b": "import dqhybrid.experiments.a",
            },
            [["dqhybrid.experiments.a", "dqhybrid.experiments.b"]],
        ),
        # a package's __init__ and its submodule, through a function's import and a relative one
        (
            {"dqhybrid.plots": "from dqhybrid.plots.x import f", "dqhybrid.plots.x": "def f():\n    from . import g\n"},
            [["dqhybrid.plots", "dqhybrid.plots.x"]],
        ),
        # three modules, one import under TYPE_CHECKING
        (
            {
                "dqhybrid.control.a": "from dqhybrid.control.b import B",
                "dqhybrid.control.b": "from dqhybrid.control.c import C",
                "dqhybrid.control.c": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from dqhybrid.control.a import A\n",
            },
            [["dqhybrid.control.a", "dqhybrid.control.b", "dqhybrid.control.c"]],
        ),
        # one way only, and across layers (not a package's own cycle): none
        (
            {
                "dqhybrid.control.a": "from dqhybrid.control import b",
                "dqhybrid.control.b": "from dqhybrid.algebra import x",
            },
            [],
        ),
    ],
)
def test_the_cycle_check_can_fail(sources, expected):
    known = set(sources) | {"dqhybrid.algebra"}
    graph = import_graph({m: (s, m.count(".") == 1) for m, s in sources.items()}, known)
    assert cycles(graph) == expected
