r"""The figures of one ``dqhybrid run``: :func:`render_run` (pose panels, and the arm's snapshots).

A run that diverged or ended early is drawn up to its last drawable sample
(:func:`drawable_samples`), the end marked and a :class:`RunFiguresWarning` raised where it
diverged. Drawn with the shared style (:mod:`dqhybrid.plots.style`) and saved by
:func:`dqhybrid.plots.figures.save_figure`. See ``docs/conventions.md``.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from dqhybrid.experiments.run import RunWarning
from dqhybrid.plots.figures import save_figure
from dqhybrid.plots.style import _pose_panels, robot_named

if TYPE_CHECKING:
    from dqhybrid.experiments.run import RunResult

__all__ = ["render_run", "drawable_samples", "RunFiguresWarning"]


class RunFiguresWarning(RunWarning):
    """A run's figures stop before its end (it diverged) or were not drawn at all; the message says why."""


def drawable_samples(x: NDArray[np.float64]) -> int:
    """How many leading samples of the pose errors ``x (K + 1, 8)`` can be drawn.

    A sample can be drawn while every component is finite and the pose is still a unit dual
    quaternion (within ``1e-6``, the algebra's tolerance): a run that diverged leaves the unit
    dual quaternions (huge but finite values) before its arithmetic overflows.
    """
    from dqhybrid.algebra._validation import UNIT_ATOL, unit_violation

    x = np.asarray(x, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        ok = np.all(np.isfinite(x), axis=-1)
        ok[ok] = unit_violation(x[ok]) <= UNIT_ATOL
    bad = np.flatnonzero(~ok)
    return int(bad[0]) if bad.size else len(x)


def _mark_end(fig: Figure, t_end: float, why: str) -> None:
    """A dashed vertical line at ``t_end`` on every axes of ``fig``, and why the curves stop there."""
    axes = [ax for ax in fig.axes if ax.name == "rectilinear"]
    for ax in axes:
        ax.axvline(t_end, color="tab:red", linestyle="--", linewidth=1.0)
    if axes:
        axes[0].text(0.99, 0.04, why, transform=axes[0].transAxes, ha="right", va="bottom", fontsize=8, color="tab:red")


def _figure_families(result: RunResult) -> tuple[str, ...]:
    """The figure families the run's plant declares (:attr:`dqhybrid.systems.Plant.figures`)."""
    from dqhybrid.systems import PLANTS

    kind = result.scenario.plant.kind
    return tuple(PLANTS[kind].figures) if kind in PLANTS else ("pose",)


def render_run(result: RunResult, fig_dir: str | Path) -> list[Path]:
    """Figures of one ``dqhybrid run``: pose panels (eta, mu, switching, translation) as PNG and SVG.

    A run that diverged or ended early is drawn up to its last drawable sample
    (:func:`drawable_samples`), the end marked by a dashed red line and its cause, and a
    :class:`RunFiguresWarning` says so when it diverged; where not even two samples can be drawn,
    no figure is made and the warning says why.
    """
    from dqhybrid.algebra import translation

    a = result.arrays
    n = drawable_samples(a["x_e"])
    cause = str(result.info.get("termination", result.metrics.get("termination", "T_END")))
    t = np.asarray(a["t"])
    if n < 2:
        warnings.warn(
            f"{result.scenario.name}: no figures: the pose error is not a finite unit dual quaternion "
            f"from t = {float(t[n]) if n < len(t) else float('nan'):g} s on (the run diverged)",
            RunFiguresWarning,
            stacklevel=2,
        )
        return []
    why = ""
    if n < len(t):
        why = f"the run diverged at t = {float(t[n]):.4g} s: drawn up to t = {float(t[n - 1]):.4g} s"
        warnings.warn(
            f"{result.scenario.name}: figures drawn up to t = {float(t[n - 1]):.4g} s: from t = {float(t[n]):.4g} s "
            "on the pose error is not a finite unit dual quaternion (the run diverged)",
            RunFiguresWarning,
            stacklevel=2,
        )
    elif cause != "T_END":
        why = f"the run ended early at t = {float(t[-1]):.4g} s ({cause})"
    ser = {  # the pose panels' series: "x" is the pose error (the run's x_e)
        "t": t[:n],
        "x": a["x_e"][:n],
        "h": a["h"][:n],
        "switches": a["switches"][:n],
        "eta_measured": a["eta_measured"][: n - 1] if n < len(t) else a["eta_measured"],
        "translation_body": translation(a["x_e"][:n], frame="body"),
    }
    fig, _ = _pose_panels(ser, None, f"{result.scenario.name}: {result.scenario.controller.kind} law")
    if why:
        _mark_end(fig, float(t[n - 1]), why)
    paths = save_figure(fig, fig_dir, "pose")
    if "snapshots" in _figure_families(result):  # an arm: drawn at instants of its run
        from dqhybrid.plots.manipulator import plot_manipulator_snapshots

        theta = np.asarray(a["theta"])[:n]
        finite = np.all(np.isfinite(theta), axis=-1)
        m = n if finite.all() else int(np.argmin(finite))  # joints drawn up to the first non-finite one
        if m >= 1:
            x_d = a.get("x_d")
            if x_d is not None and np.ndim(x_d) == 2:
                x_d = np.asarray(x_d)[:m]
            fig = Figure(figsize=(5, 5), constrained_layout=True)
            ax = fig.add_subplot(1, 1, 1, projection="3d")
            plot_manipulator_snapshots(
                robot_named(cast(str, result.scenario.plant.robot)), theta[:m], ax=ax, desired_pose=x_d
            )
            if why:
                ax.set_title(why, fontsize=8, color="tab:red")
            paths += save_figure(fig, fig_dir, "snapshots")
    return paths
