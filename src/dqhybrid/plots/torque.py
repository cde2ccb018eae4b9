r"""Figures of the torque-level experiments (:mod:`dqhybrid.experiments.torque`).

Registered in :data:`dqhybrid.plots.figures.FIGURES` like the paper's. Each run's
series (``t``, ``eta``, ``h``, ``lyapunov``, ``ee_rotation``, ``tau``, ``t_tau``,
``state``, ``x_d``) is keyed ``"<structure>.<law>"`` (``ct``: computed torque,
``tsid``: task-space inverse dynamics); the figures are

* :func:`fig_torque_eta`: ``eta`` (with ``h`` dotted) and the end effector's rotation so
  far, one column per structure;
* :func:`fig_torque_tau`: the joint torques over time as fractions of their limits
  (``tau_j / tau_max,j``; the limits are the lines at +-1);
* :func:`fig_torque_lyapunov`: ``eta``, ``h`` and the paper's Lyapunov value ``V``.

The animations are GIFs (and MP4s where ffmpeg exists) of MuJoCo's off-screen renders (:func:`dqhybrid.plots.mujoco_render.render_mujoco`,
with the target frame drawn), or the matplotlib skeleton where there is no GL (a
warning says why). See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from dqhybrid.plots.figures import register_figures
from dqhybrid.plots.style import LAW_COLORS, _new

if TYPE_CHECKING:
    from dqhybrid.experiments.paper import ExperimentResult

__all__ = ["fig_torque_eta", "fig_torque_tau", "fig_torque_lyapunov", "animate_torque", "STRUCTURE_TITLES"]

#: The structures' titles, by the series' key prefix.
STRUCTURE_TITLES = {"ct": "computed torque (kinematic law)", "tsid": "task-space inverse dynamics (wrench law)"}
#: The joints' torque limits of the Panda (N m), for the normalised torque plots.
_LIMITS = np.array([87.0] * 4 + [12.0] * 3)
_COLORS = {**LAW_COLORS, "shortest_path": "tab:orange", "hybrid_offset": "tab:cyan", "continuous_offset": "tab:olive"}


def _color(law: str) -> str:
    return _COLORS.get(law, _COLORS.get(law.split("_")[0], "0.3"))


def _by_structure(res: ExperimentResult) -> dict[str, list[tuple[str, dict[str, Any]]]]:
    out: dict[str, list[tuple[str, dict[str, Any]]]] = {}
    for key, ser in res.series.items():
        if "." in key and "eta" in ser:
            s, law = key.split(".", 1)
            out.setdefault(s, []).append((law, ser))
    return out


def fig_torque_eta(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """``eta`` and ``h`` (top) and the end effector's rotation so far (bottom), one column per structure."""
    groups = _by_structure(res)
    fig, axes = _new(fig, 2, max(1, len(groups)), figsize=(5.2 * max(1, len(groups)), 6.0), sharex="col")
    arts: list[Any] = []
    for j, (s, runs) in enumerate(groups.items()):
        top, bottom = axes[0, j], axes[1, j]
        for law, ser in runs:
            c = _color(law)
            arts += top.plot(ser["t"], ser["eta"], color=c, lw=1.1, label=law)
            arts += top.step(ser["t"], ser["h"], color=c, lw=0.7, ls=":", where="post")
            arts += bottom.plot(ser["t"], ser["ee_rotation"], color=c, lw=1.1, label=law)
        top.set_title(f"{STRUCTURE_TITLES.get(s, s)}: η_e (solid), h (dotted)", fontsize=9)
        top.set_ylim(-1.1, 1.1)
        top.set_ylabel("η_e")
        bottom.set_ylabel("end-effector rotation so far (rad)")
        bottom.axhline(2 * np.pi, color="0.5", lw=0.6, ls="--")
        bottom.set_xlabel("t (s)")
        top.legend(fontsize=7, loc="lower right")
    return fig, arts


def _tau_keys(res: ExperimentResult) -> list[str]:
    keys = res.settings.get("torque_figure_runs") or [k for k, s in res.series.items() if "tau" in s]
    return [k for k in keys if k in res.series and "tau" in res.series[k]]


def fig_torque_tau(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """The applied joint torques of the chosen runs as fractions of their limits (the limits at +-1)."""
    keys = _tau_keys(res)
    fig, axes = _new(fig, max(1, len(keys)), 1, figsize=(7.5, 2.1 * max(1, len(keys))), sharex=True)
    arts: list[Any] = []
    cmap = [f"C{i}" for i in range(7)]
    for i, key in enumerate(keys):
        ax = axes[i, 0]
        ser = res.series[key]
        frac = np.asarray(ser["tau"]) / _LIMITS[: np.shape(ser["tau"])[-1]]
        for jnt in range(frac.shape[-1]):
            arts += ax.plot(ser["t_tau"], frac[:, jnt], color=cmap[jnt], lw=0.8, label=f"joint {jnt + 1}")
        for y in (-1.0, 1.0):
            ax.axhline(y, color="k", lw=0.8, ls="--")
        ax.set_ylim(-1.15, 1.15)
        ax.set_ylabel("τ / τ_max")
        ax.set_title(key, fontsize=9)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=6, ncol=7, loc="upper center", bbox_to_anchor=(0.5, 1.45))
    return fig, arts


def fig_torque_lyapunov(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """``eta``, ``h`` and ``V`` of every run (``V`` on the right axis), one panel per structure."""
    groups = _by_structure(res)
    fig, axes = _new(fig, max(1, len(groups)), 1, figsize=(7.5, 3.0 * max(1, len(groups))))
    arts: list[Any] = []
    for i, (s, runs) in enumerate(groups.items()):
        ax = axes[i, 0]
        right = ax.twinx()
        for law, ser in runs:
            c = _color(law)
            arts += ax.plot(ser["t"], ser["eta"], color=c, lw=1.0, label=f"{law}: η_e")
            arts += ax.step(ser["t"], ser["h"], color=c, lw=0.6, ls=":", where="post")
            arts += right.plot(ser["t"], ser["lyapunov"], color=c, lw=0.8, ls="--")
        ax.set_ylim(-1.1, 1.1)
        ax.set_ylabel("η_e, h (dotted)")
        right.set_ylabel("V (dashed)")
        ax.set_title(STRUCTURE_TITLES.get(s, s), fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    axes[-1, 0].set_xlabel("t (s)")
    return fig, arts


def animate_torque(res: ExperimentResult, out_dir: str | Path, keys: Iterable[str] | None = None) -> list[Path]:
    """A GIF of each chosen run (``res.settings["animate_runs"]``, else every run with a ``state``)."""
    from dqhybrid.plots.mujoco_render import render_mujoco

    chosen = list(keys) if keys is not None else res.settings.get("animate_runs") or list(res.series)
    paths = []
    for key in chosen:
        ser = res.series.get(key, {})
        if "state" not in ser:
            continue
        state = np.asarray(ser["state"])
        every = max(1, len(state) // 60)
        x_d = np.asarray(ser["x_d"])
        x_d = x_d[::every] if x_d.ndim == 2 else x_d
        p = Path(out_dir) / f"{res.name}_{key.replace('.', '_')}.gif"
        frames = state[::every] if x_d.ndim == 1 else state[::every][: len(x_d)]
        t = ser.get("t_state")
        look: dict[str, Any] = {
            "x_d": x_d,
            "fps": 12,
            "width": 360,
            "height": 270,
            "times": None if t is None else np.asarray(t)[::every][: len(frames)],
            "title": key.replace(".", ", "),  # the run's key names its law (and structure)
        }
        out = render_mujoco(frames, p, **look)
        if out.renderer != "mujoco":
            warnings.warn(f"{p.name}: drawn with matplotlib, not MuJoCo: {out.reason}", RuntimeWarning, stacklevel=2)
        paths.append(Path(out.path))
        if out.renderer == "mujoco" and shutil.which("ffmpeg"):  # and a video where ffmpeg exists
            paths.append(Path(render_mujoco(frames, p.with_suffix(".mp4"), **look).path))
    return paths


_ANIMATION = (
    "The {law} run rendered by MuJoCo (off-screen): the arm, its flange frame (thin) and the target frame "
    "x_d (arrows: x red, y green, z blue)."
)

register_figures(
    "torque_hold",
    (
        "fig_torque_hold_eta",
        fig_torque_eta,
        "η_e and h (dotted) of every run, and the hand's rotation so far: the hybrid and discontinuous laws hold "
        "still at x_d = -x_m, the continuous laws turn the hand a full turn (dashed line: 2π) (TQ5a, TQ5b).",
    ),
    (
        "fig_torque_hold_tau",
        fig_torque_tau,
        "Joint torques as fractions of their limits (dashed: the limits) of the unwinding runs and of the hybrid "
        "contrast: the pseudoinverse law saturates while it unwinds.",
    ),
    (
        "fig_torque_hold_lyapunov",
        fig_torque_lyapunov,
        "η_e, h and the paper's Lyapunov value V (dashed, right axis) of every run.",
    ),
    animate=animate_torque,
    animation_caption=_ANIMATION,
)
register_figures(
    "torque_chatter",
    (
        "fig_torque_chatter_eta",
        fig_torque_eta,
        "η_e and h (dotted) of seed 0 under noise from η_e = 0.05: the memoryless laws' h flips with the noise, "
        "the hybrid laws' does not (TQ6a).",
    ),
    (
        "fig_torque_chatter_tau",
        fig_torque_tau,
        "Joint torques of seed 0 as fractions of their limits (dashed): the memoryless laws' switches show as "
        "torque chattering (TQ6b).",
    ),
    animate=animate_torque,
    animation_caption=_ANIMATION,
)
register_figures(
    "torque_flip",
    (
        "fig_torque_flip_eta",
        fig_torque_eta,
        "η_e and h (dotted) of seed 0 tracking a path through 200°, and the hand's rotation so far (TQ7a).",
    ),
    (
        "fig_torque_flip_tau",
        fig_torque_tau,
        "Joint torques of seed 0 as fractions of their limits (dashed) (TQ7b).",
    ),
    (
        "fig_torque_flip_lyapunov",
        fig_torque_lyapunov,
        "η_e, h and the paper's Lyapunov value V (dashed, right axis) of seed 0 of every law.",
    ),
    animate=animate_torque,
    animation_caption=_ANIMATION,
)
register_figures(
    "torque_disturbance",
    (
        "fig_torque_disturbance_eta",
        fig_torque_eta,
        "η_e and h (dotted) through the pulse (the first 0.5 s) and after, and the hand's rotation so far: the "
        "hybrid law comes back the way it was pushed, the memoryless law goes on to η_e = -1 (TQ8a, TQ8b).",
    ),
    (
        "fig_torque_disturbance_tau",
        fig_torque_tau,
        "Joint torques as fractions of their limits (dashed) through the pulse and the recovery.",
    ),
    (
        "fig_torque_disturbance_lyapunov",
        fig_torque_lyapunov,
        "η_e, h and the paper's Lyapunov value V (dashed, right axis) of every run.",
    ),
    animate=animate_torque,
    animation_caption=_ANIMATION,
)
