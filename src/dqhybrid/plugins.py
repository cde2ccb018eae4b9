r"""Components and experiments from other packages, found by entry point (layer 0).

A package extends dqhybrid by naming, in its ``pyproject.toml``, one entry point of the
group :data:`GROUP` (``"dqhybrid.plugins"``)::

    [project.entry-points."dqhybrid.plugins"]
    toy = "dqhybrid_toy"                  # a module, imported for its registrations
    # toy = "dqhybrid_toy:register"       # or a callable, called once with no arguments

Its controllers, measurement models, plants, references, robots and experiments register as
the shipped ones do (``@CONTROLLERS.register``, ``@ROBOTS.register(name=...)``,
``@register_experiment``), and scenario files, sweeps and the CLI accept them by name.

Every entry point of the group is loaded **once, lazily**: the first time a registry
(:class:`dqhybrid.params.Registry`) is listed or asked for a name it does not have — never at
``import dqhybrid``. A plugin that fails (its import raises, its callable raises, or a name it
registers is taken) is left out whole (what it had registered is removed again), with one
:class:`PluginWarning` that names its distribution and entry point; the others load.
:func:`plugins` says what loaded and what each registered (``dqhybrid plugins`` prints it).

This module imports nothing of dqhybrid: the registries call :func:`load`, ask :func:`current`
which plugin is loading and tell it what they register (:func:`note`; :func:`forget` when a
shipped registration arrives after a plugin took its name), so the imports run one way,
``params`` -> ``plugins``.

See ``docs/plugins.md`` ("Writing a plugin"), ``docs/architecture.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import sys
import threading
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import importlib.metadata

__all__ = ["GROUP", "Plugin", "PluginWarning", "load", "plugins"]

#: The entry-point group a plugin declares.
GROUP = "dqhybrid.plugins"


class PluginWarning(UserWarning):
    """A plugin could not be loaded (it is left out; the others load)."""


class _Registry(Protocol):
    """What this module needs of a :class:`dqhybrid.params.Registry` (duck-typed: no import)."""

    what: str

    def unregister(self, name: str) -> None: ...


@dataclass(frozen=True)
class Plugin:
    """One entry point of the group :data:`GROUP` and what loading it did.

    Attributes
    ----------
    name : str
        The entry point's name (``toy`` in ``toy = "dqhybrid_toy"``).
    value : str
        What it names: a module (``"dqhybrid_toy"``) or a callable (``"dqhybrid_toy:register"``).
    distribution : str
        The distribution that declares it, with its version (``"dqhybrid-toy 0.1.0"``).
    registered : tuple of (str, str)
        ``(sort, name)`` of each registration it made, in order (``("controller", "toy_p")``).
    error : str or None
        Why it was left out (one line), or ``None`` if it loaded.
    """

    name: str
    value: str
    distribution: str
    registered: tuple[tuple[str, str], ...] = ()
    error: str | None = None

    @property
    def ok(self) -> bool:
        """Whether it loaded."""
        return self.error is None

    @property
    def label(self) -> str:
        """How messages name it: ``entry point 'toy' (dqhybrid_toy) of dqhybrid-toy 0.1.0``."""
        return f"entry point {self.name!r} ({self.value}) of {self.distribution}"


@dataclass
class _Loading:
    """The entry point being loaded, and the registrations it has made so far."""

    plugin: Plugin
    made: list[tuple[_Registry, str]] = field(default_factory=list)


_lock = threading.RLock()
_done = False
_active: list[_Loading] = []  # a stack: one entry while a plugin loads
_loaded: list[Plugin] = []
_failed_late: dict[str, str] = {}  # a plugin's label -> the error found after it loaded
_made: dict[str, list[tuple[_Registry, str]]] = {}  # a loaded plugin's label -> its registrations


def _distribution(ep: importlib.metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "an unknown distribution"
    name = dist.metadata["Name"] if dist.metadata is not None else None
    return f"{name or dist.name} {dist.version}"


def _one_line(exc: BaseException) -> str:
    """``ValueError: ...`` on one line, with the place in the plugin's code it was raised (the innermost
    frame outside dqhybrid and importlib: for a name a registry refuses, the plugin's registration)."""
    text = " ".join(str(exc).split()) or "(no message)"
    frames = traceback.extract_tb(exc.__traceback__)
    here = str(Path(__file__).resolve().parent)
    theirs = [f for f in frames if not f.filename.startswith(("<", here)) and "importlib" not in f.filename]
    frame = theirs[-1] if theirs else frames[-1] if frames else None
    where = f" (at {frame.filename}:{frame.lineno})" if frame is not None else ""
    return f"{type(exc).__name__}: {text}{where}"


def _warn(plugin: Plugin) -> None:
    warnings.warn(
        f"plugin {plugin.label} was not loaded: {plugin.error}",
        PluginWarning,
        stacklevel=2,
    )


def _load_one(ep: importlib.metadata.EntryPoint) -> Plugin:
    plugin = Plugin(ep.name, ep.value, _distribution(ep))
    state = _Loading(plugin)
    _active.append(state)
    try:
        target = ep.load()
        if not isinstance(target, ModuleType):
            if not callable(target):
                raise TypeError(f"expected the entry point to name a module or a callable, got {type(target).__name__}")
            target()
    except Exception as exc:
        for registry, name in reversed(state.made):  # a plugin is in whole or not at all
            registry.unregister(name)
        plugin = Plugin(ep.name, ep.value, plugin.distribution, (), _one_line(exc))
        _warn(plugin)
    else:
        made = tuple((registry.what, name) for registry, name in state.made)
        plugin = Plugin(ep.name, ep.value, plugin.distribution, made)
        _made[plugin.label] = list(state.made)
    finally:
        _active.pop()
    return plugin


def _importing_dqhybrid() -> bool:
    """Whether a module of dqhybrid is being imported now (a registry listed at import time, as
    ``NOISE_READINGS`` is): a plugin importing that half-made module would fail, so the plugins wait
    for the next listing."""
    for name, module in list(sys.modules.items()):
        if name.split(".")[0] == "dqhybrid" and getattr(getattr(module, "__spec__", None), "_initializing", False):
            return True
    return False


def load() -> tuple[Plugin, ...]:
    """Load every entry point of :data:`GROUP` (the first call only); returns what each did.

    Called by every registry before it lists its names or reports a name missing; a call while
    the plugins load (a plugin's import lists a registry), or while a module of dqhybrid is being
    imported, returns at once without loading. The entry points are loaded in the order of their
    names, each at most once per process.

    Returns
    -------
    tuple of Plugin
        One per entry point, loaded or not (:attr:`Plugin.error` says why not).
    """
    global _done
    with _lock:
        if _done or _importing_dqhybrid():
            return plugins()
        _done = True
        import importlib.metadata  # here, not at import: ``import dqhybrid`` reads no metadata

        found = importlib.metadata.entry_points(group=GROUP)
        seen: set[tuple[str, str]] = set()
        for ep in sorted(found, key=lambda e: (e.name, e.value)):
            if (ep.name, ep.value) in seen:  # the same distribution twice on sys.path
                continue
            seen.add((ep.name, ep.value))
            _loaded.append(_load_one(ep))
        return plugins()


def plugins() -> tuple[Plugin, ...]:
    """The plugins loaded so far (none before the first :func:`load`), with what each registered."""
    out = []
    for p in _loaded:
        late = _failed_late.get(p.label)
        out.append(p if late is None else Plugin(p.name, p.value, p.distribution, (), late))
    return tuple(out)


def current() -> str | None:
    """The label of the plugin being loaded now (:attr:`Plugin.label`), or ``None``."""
    return _active[-1].plugin.label if _active else None


def note(registry: _Registry, name: str) -> None:
    """A registry records that the plugin being loaded registered ``name`` (nothing if none is)."""
    if _active:
        _active[-1].made.append((registry, name))


def plugin_of(label: str) -> Plugin | None:
    """The loaded plugin of that :attr:`Plugin.label`, if any."""
    return next((p for p in plugins() if p.label == label), None)


def forget(label: str, error: str) -> None:
    """Leave out a loaded plugin after the fact (a shipped component registered later took one of its names).

    Its registrations are removed and one :class:`PluginWarning` says why.
    """
    p = plugin_of(label)
    if p is None or not p.ok:
        return
    for registry, name in reversed(_made.pop(label, [])):
        registry.unregister(name)
    _failed_late[label] = error
    _warn(Plugin(p.name, p.value, p.distribution, (), error))


def _reset() -> None:
    """Forget every loaded plugin so that the next :func:`load` looks again (tests only; registrations stay)."""
    global _done
    with _lock:
        _done = False
        _loaded.clear()
        _failed_late.clear()
        _made.clear()
