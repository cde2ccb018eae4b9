"""Plots (top layer; the only one that imports matplotlib).

Every plot function takes ``ax=None`` and returns what it drew. Submodules are
imported on first use, so ``import dqhybrid.plots`` stays light:

* :mod:`dqhybrid.plots.hybrid`: hybrid arcs in hybrid time,
  :func:`plot_flows`, :func:`plot_jumps`, :func:`plot_hybrid_arc`,
  :func:`plot_hybrid_time_domain`.
* :mod:`dqhybrid.plots.solution`: :func:`plot_solution`, what
  ``dqhybrid.systems.Solution.plot()`` draws.

See ``docs/conventions.md``.
"""

import importlib
from typing import Any

# name -> submodule that defines it (re-exported lazily, PEP 562).
_EXPORTS = {
    "plot_flows": "dqhybrid.plots.hybrid",
    "plot_jumps": "dqhybrid.plots.hybrid",
    "plot_hybrid_arc": "dqhybrid.plots.hybrid",
    "plot_hybrid_time_domain": "dqhybrid.plots.hybrid",
    "plot_manipulator": "dqhybrid.plots.manipulator",
    "plot_manipulator_snapshots": "dqhybrid.plots.manipulator",
    "animate_manipulator": "dqhybrid.plots.manipulator",
    "ManipulatorAnimation": "dqhybrid.plots.manipulator",
    "plot_solution": "dqhybrid.plots.solution",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dqhybrid.plots' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
