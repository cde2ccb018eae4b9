"""Plugins by entry point (dqhybrid.plugins): a package outside the tree, found by its entry point.

The end-to-end test builds the toy package of ``tests/plugins/toy_package`` (the one
``docs/plugins.md`` walks through) in a temporary folder, with a ``*.dist-info`` whose
``entry_points.txt`` comes from the package's own ``pyproject.toml``, and runs its controller,
measurement model, plant, robot and experiment through ``simulate``, ``dqhybrid run``,
``dqhybrid sweep``, ``dqhybrid reproduce --only`` and ``dqhybrid plugins`` in a fresh interpreter
(``end_to_end.py``), with no edit to dqhybrid. The other tests check the loader itself in this
process, on tiny plugins written into ``tmp_path``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
import tomllib
import warnings
from pathlib import Path

import pytest

import dqhybrid
from dqhybrid import plugins
from dqhybrid.control import CONTROLLERS
from dqhybrid.params import Registry

HERE = Path(__file__).parent
TOY = HERE / "toy_package"


def write_dist_info(site: Path, name: str, version: str, entry_points: dict[str, str]) -> Path:
    """What ``pip install`` would leave for a distribution's metadata: METADATA and entry_points.txt."""
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n", encoding="utf-8")
    lines = [f"[{plugins.GROUP}]", *(f"{k} = {v}" for k, v in entry_points.items())]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return info


@pytest.fixture
def toy_site(tmp_path):
    """The toy package "installed" into ``tmp_path/site``: its module and its dist-info."""
    project = tomllib.loads((TOY / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    site = tmp_path / "site"
    shutil.copytree(TOY / "dqhybrid_toy", site / "dqhybrid_toy", ignore=shutil.ignore_patterns("__pycache__"))
    write_dist_info(site, project["name"], project["version"], project["entry-points"][plugins.GROUP])
    return site


@pytest.mark.slow
def test_the_toy_plugin_runs_everywhere_with_no_edit_to_dqhybrid(toy_site, tmp_path):
    src = Path(dqhybrid.__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), str(toy_site)])}
    done = subprocess.run(
        [sys.executable, str(HERE / "end_to_end.py"), str(toy_site / "dqhybrid_toy" / "scenarios"), str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert done.returncode == 0 and done.stdout.splitlines()[-1] == "OK", done.stdout[-3000:] + done.stderr[-3000:]
    assert "Traceback" not in done.stderr, done.stderr


# --- the loader, in this process --------------------------------------------------------------


@pytest.fixture
def site(tmp_path, monkeypatch):
    """An empty folder on sys.path; the plugins' state is set aside and restored around the test."""
    saved = (plugins._done, list(plugins._loaded), dict(plugins._failed_late), dict(plugins._made))
    folder = tmp_path / "site"
    folder.mkdir()
    monkeypatch.syspath_prepend(str(folder))
    plugins._reset()
    yield folder
    plugins._reset()
    plugins._done, plugins._loaded[:] = saved[0], saved[1]
    plugins._failed_late.update(saved[2])
    plugins._made.update(saved[3])


def module(folder: Path, name: str, source: str) -> None:
    (folder / f"{name}.py").write_text(textwrap.dedent(source), encoding="utf-8")


CONTROLLER = """\
from dataclasses import dataclass
from typing import ClassVar

from dqhybrid.control import CONTROLLERS, Controller


@CONTROLLERS.register
@dataclass(frozen=True)
class {cls}(Controller):
    kind: ClassVar[str] = {kind!r}
"""


def test_a_broken_plugin_is_left_out_whole_with_one_warning_and_the_others_load(site):
    module(site, "plug_good", CONTROLLER.format(cls="Good", kind="plug_good_law"))
    # registers one controller, then fails: the registration it made is removed again
    module(site, "plug_bad", CONTROLLER.format(cls="Half", kind="plug_half_law") + "\nraise ImportError('no gadget')\n")
    write_dist_info(site, "plug-good", "1.0", {"good": "plug_good"})
    write_dist_info(site, "plug-bad", "2.3", {"bad": "plug_bad"})
    try:
        with pytest.warns(plugins.PluginWarning) as caught:
            found = plugins.load()
        assert len(caught) == 1
        message = str(caught[0].message)
        assert "entry point 'bad' (plug_bad) of plug-bad 2.3 was not loaded: ImportError: no gadget" in message
        assert "plug_bad.py:" in message and "\n" not in message
        bad, good = found
        assert (bad.ok, good.ok) == (False, True)
        assert good.registered == (("controller", "plug_good_law"),) and bad.registered == ()
        assert "plug_good_law" in CONTROLLERS and "plug_half_law" not in CONTROLLERS
        assert plugins.load() == found  # once: a second call loads nothing again
    finally:
        CONTROLLERS.unregister("plug_good_law")
        CONTROLLERS.unregister("plug_half_law")


def test_a_plugins_name_that_dqhybrid_ships_is_an_error_naming_both(site):
    module(site, "plug_clash", CONTROLLER.format(cls="Impostor", kind="hybrid"))
    write_dist_info(site, "plug-clash", "0.1", {"clash": "plug_clash"})
    shipped = CONTROLLERS["hybrid"]
    with pytest.warns(plugins.PluginWarning, match=r"plug-clash 0.1 .* named 'hybrid' \(plug_clash.Impostor\)") as w:
        (p,) = plugins.load()
    assert f"which dqhybrid ships ({shipped.__module__}.{shipped.__qualname__})" in str(w[0].message)
    assert f"(at {site / 'plug_clash.py'}:7)" in str(w[0].message)  # the plugin's line, not the registry's
    assert not p.ok and CONTROLLERS["hybrid"] is shipped and CONTROLLERS.origin("hybrid") == "dqhybrid"


def test_two_plugins_with_one_name_the_second_is_left_out_naming_the_first(site):
    module(site, "plug_one", CONTROLLER.format(cls="One", kind="plug_same"))
    module(site, "plug_two", CONTROLLER.format(cls="Two", kind="plug_same"))
    write_dist_info(site, "plug-one", "1", {"a_one": "plug_one"})
    write_dist_info(site, "plug-two", "1", {"b_two": "plug_two"})
    try:
        with pytest.warns(plugins.PluginWarning, match=r"which entry point 'a_one' \(plug_one\) of plug-one 1 regis"):
            one, two = plugins.load()
        assert one.ok and not two.ok and CONTROLLERS["plug_same"].__module__ == "plug_one"
    finally:
        CONTROLLERS.unregister("plug_same")


def test_an_entry_point_may_name_a_callable_called_once(site):
    module(
        site,
        "plug_call",
        """\
        from dqhybrid.params import Registry

        GADGETS = Registry("gadget")
        CALLS = []


        def register():
            CALLS.append(1)
            GADGETS.register(len, name="size")
        """,
    )
    write_dist_info(site, "plug-call", "1", {"call": "plug_call:register"})
    import plug_call

    assert plug_call.CALLS == [] and plugins.plugins() == ()  # importing it is not loading it
    assert list(plug_call.GADGETS) == ["size"]  # listing a registry loads the plugins
    assert plug_call.CALLS == [1] and plugins.plugins()[0].registered == (("gadget", "size"),)
    assert list(plug_call.GADGETS) == ["size"] and plug_call.CALLS == [1]


def test_an_entry_point_naming_neither_a_module_nor_a_callable_is_refused(site):
    module(site, "plug_value", "NUMBER = 3\n")
    write_dist_info(site, "plug-value", "1", {"value": "plug_value:NUMBER"})
    with pytest.warns(plugins.PluginWarning, match="expected the entry point to name a module or a callable, got int"):
        (p,) = plugins.load()
    assert not p.ok


def test_a_shipped_registration_after_the_plugin_leaves_the_plugin_out(site):
    module(
        site,
        "plug_early",
        """\
        from dqhybrid.params import Registry

        GADGETS = Registry("gadget")
        GADGETS.register(min, name="early_other")
        GADGETS.register(max, name="taken_later")
        """,
    )
    write_dist_info(site, "plug-early", "1", {"early": "plug_early"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # it loads cleanly
        (p,) = plugins.load()
    gadgets = sys.modules["plug_early"].GADGETS
    assert p.ok and gadgets.origin("taken_later") == p.label

    def shipped():
        """A dqhybrid module's registration (registered after the plugin loaded)."""

    shipped.__module__ = "dqhybrid.gadgets"
    with pytest.warns(plugins.PluginWarning, match=r"its gadget named 'taken_later' \(builtins.max\) is one dqhybrid"):
        gadgets.register(shipped, name="taken_later")
    assert gadgets["taken_later"] is shipped and "early_other" not in gadgets
    assert not plugins.plugins()[0].ok


def test_the_cli_shows_a_broken_plugin_as_one_line(site, capsys):
    from dqhybrid.cli.main import main

    module(site, "plug_broken", "import a_module_that_is_not_there\n")
    write_dist_info(site, "plug-broken", "0.2", {"broken": "plug_broken"})
    assert main(["plugins"]) == 1
    out, err = capsys.readouterr()
    assert err.splitlines() == [
        "dqhybrid plugins: warning: plugin entry point 'broken' (plug_broken) of plug-broken 0.2 was not loaded: "
        f"ModuleNotFoundError: No module named 'a_module_that_is_not_there' (at {site / 'plug_broken.py'}:1)"
    ]
    assert out.splitlines()[0] == "broken = plug_broken  (plug-broken 0.2)"
    assert out.splitlines()[1].startswith("  not loaded: ModuleNotFoundError")


def test_no_plugins_is_said_plainly(site, capsys, monkeypatch):
    import importlib.metadata

    from dqhybrid.cli.main import main

    monkeypatch.setattr(importlib.metadata, "entry_points", lambda group: ())
    assert main(["plugins"]) == 0
    assert capsys.readouterr().out.startswith("no plugins: no installed distribution declares an entry point")


def test_a_registry_loads_the_plugins_only_when_listed_or_missing_a_name(site):
    module(site, "plug_lazy", CONTROLLER.format(cls="Lazy", kind="plug_lazy_law"))
    write_dist_info(site, "plug-lazy", "1", {"lazy": "plug_lazy"})
    toys = Registry("toy")
    toys.register(len, name="size")
    try:
        assert toys["size"] is len and "plug_lazy" not in sys.modules  # a name it has: no loading
        with pytest.raises(KeyError, match=r"no toy named 'other'; expected one of \['size'\]"):
            toys["other"]  # a name it lacks: the plugins load first, then the error
        assert "plug_lazy" in sys.modules and "plug_lazy_law" in CONTROLLERS
    finally:
        CONTROLLERS.unregister("plug_lazy_law")


def test_the_docs_page_shows_the_toy_package_as_it_is():
    page = (HERE.parents[1] / "docs" / "plugins.md").read_text(encoding="utf-8")
    blocks = dict(re.findall(r'^```\w+ title="([^"]+)"\n(.*?)^```$', page, flags=re.S | re.M))
    files = sorted(
        str(p.relative_to(TOY)) for p in TOY.rglob("*") if p.suffix in (".py", ".toml") and "__pycache__" not in p.parts
    )
    assert sorted(blocks) == files
    for name, text in blocks.items():
        assert text == (TOY / name).read_text(encoding="utf-8"), f"docs/plugins.md's {name} differs from the file"
