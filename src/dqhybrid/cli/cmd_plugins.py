"""``dqhybrid plugins``: the plugins found by entry point, and what each registered.

A plugin is an entry point of the group ``dqhybrid.plugins`` (:mod:`dqhybrid.plugins`). The
command loads them as any registry would, then prints one line per plugin and one per
registration; a plugin that could not be loaded is shown with why, and the exit status is 1.

Conventions: ``docs/conventions.md``; writing a plugin: ``docs/plugins.md``.
"""

from __future__ import annotations

import argparse
import importlib

#: The modules that hold the shipped registrations, imported before the plugins load so that a
#: plugin's clash with a shipped name shows here (the experiments' registry imports every component's).
SHIPPED = ("dqhybrid.experiments.paper",)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plugins",
        help="list the plugins (entry points of the group dqhybrid.plugins) and what each registered",
        description="Load the plugins (entry points of the group dqhybrid.plugins) and list what each registered: "
        "controllers, noise models, plants, references, robots, experiments.",
    )
    p.set_defaults(command="plugins")
    return p


def run(args: argparse.Namespace) -> int:
    from dqhybrid import plugins

    for name in SHIPPED:
        importlib.import_module(name)
    found = plugins.load()
    if not found:
        print(f"no plugins: no installed distribution declares an entry point of the group {plugins.GROUP!r}")
        return 0
    for p in found:
        print(f"{p.name} = {p.value}  ({p.distribution})")
        if not p.ok:
            print(f"  not loaded: {p.error}")
            continue
        if not p.registered:
            print("  registered nothing")
        for what, name in p.registered:
            print(f"  {what}: {name}")
    return 0 if all(p.ok for p in found) else 1
