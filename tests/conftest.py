"""Shared pytest configuration: hypothesis is derandomised in CI; the suite runs in parallel (pytest-xdist).

``addopts`` in pyproject.toml runs the suite on every CPU (``--numprocesses=auto``, counted by
:func:`pytest_xdist_auto_num_workers`) with ``--dist=loadgroup``.
:func:`pytest_collection_modifyitems` puts every test that shares an expensive fixture with another
test (a session or package fixture of the tests, such as ``quick_report``, or a module or class
fixture of its file) into one ``xdist_group``, so that the fixture is built once, on one worker,
whatever test files exist: a new test file needs no mark (a session fixture used by more than a
quarter of the suite groups nothing: each worker builds its own). Without xdist (``-p no:xdist``, or
``-n 0``) the same suite runs in one process, in file order.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use("Agg")

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=60)
settings.register_profile("dev", deadline=None, max_examples=60)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

TESTS = Path(__file__).resolve().parent


def pytest_addoption(parser: pytest.Parser, pluginmanager: pytest.PytestPluginManager) -> None:
    """Accept (and ignore) the ``--numprocesses`` and ``--dist`` of ``addopts`` where xdist is off (``-p no:xdist``)."""
    if pluginmanager.has_plugin("xdist"):
        return
    group = parser.getgroup("xdist (disabled)")
    group.addoption("--numprocesses", dest="numprocesses", default=None, help="ignored: xdist is disabled")
    group.addoption("--dist", dest="dist", default="no", help="ignored: xdist is disabled")


@pytest.hookimpl(optionalhook=True)  # an xdist hook: unknown where xdist is off
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """``-n auto``: one worker per CPU this process may run on (its affinity, within a cgroup's CPU quota).

    xdist's own count is psutil's physical cores, which is 1 on a two-vCPU machine with SMT and the
    host's count inside a container limited to two. ``PYTEST_XDIST_AUTO_NUM_WORKERS`` still overrides.
    """
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS") or config.option.numprocesses != "auto":
        return None  # xdist decides (the variable, or -n logical)
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    try:  # cgroup v2: "max 100000" or "<quota> <period>"
        quota, period = Path("/sys/fs/cgroup/cpu.max").read_text().split()
        if quota != "max":
            n = min(n, max(1, math.ceil(int(quota) / int(period))))
    except (OSError, ValueError):
        pass
    return max(1, n)


def _shared_keys(item: pytest.Item) -> list[str]:
    """What ``item`` shares with other tests: its non-function fixtures defined under tests/, its xdist groups."""
    keys = [
        f"mark:{m.args[0] if m.args else m.kwargs.get('name', 'default')}" for m in item.iter_markers("xdist_group")
    ]
    info = getattr(item, "_fixtureinfo", None)
    if info is None:  # not a python test function (a doctest, ...)
        return keys
    for name in info.names_closure:
        defs = info.name2fixturedefs.get(name)
        if not defs:
            continue
        fdef = defs[-1]
        if fdef.scope == "function":
            continue
        code = getattr(fdef.func, "__code__", None)
        if code is None or not Path(code.co_filename).resolve().is_relative_to(TESTS):
            continue  # pytest's own (tmp_path_factory, ...) and the plugins' fixtures cost nothing to share
        if fdef.scope in ("module", "class"):
            keys.append(f"file:{item.nodeid.split('::')[0]}")
        else:  # session, package: one key per fixture definition
            keys.append(f"fixture:{Path(code.co_filename).resolve().relative_to(TESTS).as_posix()}:{name}")
    return keys


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Give the tests that share an expensive fixture one ``xdist_group`` (connected components of sharing)."""
    if not config.pluginmanager.has_plugin("xdist"):  # the xdist_group mark is xdist's (--strict-markers)
        return
    parent: dict[str, str] = {}

    def find(k: str) -> str:
        while parent.setdefault(k, k) != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    item_keys = [_shared_keys(item) for item in items]
    # a session fixture that a large part of the suite uses is cheaper built once per worker than
    # all its tests on one worker: it groups nothing
    users: dict[str, int] = {}
    for keys in item_keys:
        for k in set(keys):
            users[k] = users.get(k, 0) + 1
    widely_used = {k for k, n in users.items() if k.startswith("fixture:") and n > max(50, len(items) // 4)}
    item_keys = [[k for k in keys if k not in widely_used] for keys in item_keys]
    for keys in item_keys:
        for k in keys[1:]:
            ra, rb = find(keys[0]), find(k)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    # xdist's group of a test is "_".join(sorted(names of its xdist_group marks)): every test of a
    # component gets the union of the component's explicit names (or one name made from its root)
    explicit: dict[str, set[str]] = {}
    for keys in item_keys:
        for k in keys:
            if k.startswith("mark:"):
                explicit.setdefault(find(k), set()).add(k[5:])
    for item, keys in zip(items, item_keys):
        if not keys:
            continue
        root = find(keys[0])
        names = explicit.get(root) or {"shared:" + root}
        have = {m.args[0] if m.args else m.kwargs.get("name", "default") for m in item.iter_markers("xdist_group")}
        for name in sorted(names - have):
            item.add_marker(pytest.mark.xdist_group(name))
