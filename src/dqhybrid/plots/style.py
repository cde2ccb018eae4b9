r"""The shared style of the figures: the laws' colours, thinning, legends, new figures, the pose panels.

Every figure module of this package (:mod:`~dqhybrid.plots.paper`, :mod:`~dqhybrid.plots.dynamics`,
:mod:`~dqhybrid.plots.tracking`, :mod:`~dqhybrid.plots.torque`, :mod:`~dqhybrid.plots.run`) draws
with these, so that a law has one colour in every figure. Long series are thinned to at most
``MAX_POINTS`` points for drawing (:func:`_thin`); switching signals are drawn as steps at their
switch instants (:func:`_switch_steps`), so no switch is lost. Figures are built on
:class:`matplotlib.figure.Figure` directly (no pyplot), so they run headless. This module imports
no other module of the package. See ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from dqhybrid.robots import SerialManipulator

__all__ = ["MAX_POINTS", "LAW_COLORS", "robot_named", "switches_label"]

MAX_POINTS = 3000
LAW_COLORS = {
    "discontinuous": "tab:red",
    "hybrid": "tab:blue",
    "continuous": "tab:green",
    "pseudoinverse": "tab:purple",
}


def robot_named(name: str) -> SerialManipulator:
    """The model of the robot ``name`` (a scenario's ``plant.robot``): ``dqhybrid.robots.ROBOTS[name]()``.

    Raises
    ------
    ValueError
        If no robot of that name is registered.
    """
    from dqhybrid.robots import ROBOTS

    if not isinstance(name, str) or name not in ROBOTS:
        raise ValueError(f"Expected the name of a registered robot (one of {list(ROBOTS)}), got {name!r}")
    return ROBOTS[name]()


def _thin(t: Any, *ys: Any) -> tuple[Any, ...]:
    n = len(t)
    if n <= MAX_POINTS:
        return (t,) + ys
    idx = np.unique(np.linspace(0, n - 1, MAX_POINTS).astype(int))
    return (t[idx],) + tuple(y[idx] for y in ys)


def _switch_steps(t: Any, h: Any) -> tuple[Any, Any]:
    """Step-plot points of a switching signal: every change kept, whatever the length."""
    h = np.asarray(h)
    change = np.nonzero(h[1:] != h[:-1])[0] + 1
    idx = np.concatenate([[0], change, [len(h) - 1]])
    return t[idx], h[idx]


def switches_label(n: int) -> str:
    """``"1 switch"``, ``"0 switches"``, ``"12 switches"``."""
    n = int(n)
    return f"{n} switch" if n == 1 else f"{n} switches"


def _legend_outside(ax: Any, **kw: Any) -> Any:
    """A legend to the right of ``ax``, off the data (constrained layout makes room for it)."""
    return ax.legend(
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
        fontsize=kw.pop("fontsize", 8),
        frameon=False,
        **kw,
    )


def _new(
    fig: Figure | None, nrows: int, ncols: int = 1, figsize: tuple[float, float] = (7.0, 6.0), **kw: Any
) -> tuple[Figure, Any]:
    fig = Figure(figsize=figsize, constrained_layout=True) if fig is None else fig
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _pose_panels(ser: dict[str, Any], fig: Figure | None, title: str) -> tuple[Figure, list[Any]]:
    """eta (true, measured), mu, switching signal, body-frame translation of one run."""
    fig, axes = _new(fig, 4, 1, figsize=(8.0, 8.0), sharex=True)
    t = ser["t"]
    arts = []
    ax = axes[0, 0]
    if "eta_measured" in ser:
        tm, em = _thin(t[: len(ser["eta_measured"])], ser["eta_measured"])  # (K,) in a sampled run
        arts += ax.plot(tm, em, color="0.75", lw=0.5, label="measured η")
    tt, x = _thin(t, ser["x"])
    arts += ax.plot(tt, x[:, 0], color="k", lw=1.2, label="η")
    ax.set_ylabel("η")
    ax.set_ylim(-1.6, 1.6)
    _legend_outside(ax, fontsize=8)
    ax.set_title(title)
    ax = axes[1, 0]
    for i, c in zip(range(1, 4), ("tab:red", "tab:green", "tab:blue")):
        arts += ax.plot(tt, x[:, i], color=c, lw=1.0, label=f"μ{i}")
    ax.set_ylabel("μ")
    _legend_outside(ax, fontsize=8)
    ax = axes[2, 0]
    ts, hs = _switch_steps(t, ser["h"])
    arts += ax.step(ts, hs, where="post", color="tab:purple", lw=0.8)
    ax.set_ylabel("h / branch")
    ax.set_ylim(-1.3, 1.3)
    ax.text(0.01, 0.05, switches_label(ser["switches"][-1]), transform=ax.transAxes, fontsize=8)
    ax = axes[3, 0]
    tt, p = _thin(t, ser["translation_body"])
    for i, c in zip(range(3), ("tab:red", "tab:green", "tab:blue")):
        arts += ax.plot(tt, p[:, i], color=c, lw=1.0, label=f"p{'xyz'[i]}")
    ax.set_ylabel("p (body frame)")
    ax.set_xlabel("t (s)")
    _legend_outside(ax, fontsize=8)
    return fig, arts
