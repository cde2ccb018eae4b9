r"""Figures of the tracking experiments beyond the paper (:mod:`dqhybrid.experiments.tracking`).

Registered in :data:`dqhybrid.plots.figures.FIGURES` like the paper's: the error's
``eta_e`` and the memory ``h`` of one seed for each law and gain reading, and the
rotation error. See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

from dqhybrid.plots.figures import register_figures
from dqhybrid.plots.style import LAW_COLORS, _new, robot_named

if TYPE_CHECKING:
    from dqhybrid.experiments.paper import ExperimentResult

__all__ = ["fig_tracking", "fig_chaser", "fig_comau_waypoints", "fig_frames_3d"]

_COLORS = {**LAW_COLORS, "shortest_path": "tab:orange"}


#: How each law's curve is drawn in the tracking figure: the hybrid law on top, thick, so that a law
#: whose curve coincides with it (shortest path, from the same side) stays visible beneath as dashes.
_STYLE = {
    "hybrid": {"lw": 2.4, "ls": "-", "zorder": 4, "alpha": 0.55},
    "shortest_path": {"lw": 1.2, "ls": "--", "zorder": 5},
    "discontinuous": {"lw": 1.1, "ls": "-.", "zorder": 3},
    "continuous": {"lw": 1.1, "ls": "-", "zorder": 2},
}


def fig_tracking(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Per gain reading: ``eta_e`` (top) and ``h`` (middle, one band a law) of seed 0 over the first quarter,
    the rotation error over the whole run (bottom, log)."""
    import numpy as np

    readings = list(res.settings.get("readings", {})) or sorted({k.rsplit(".", 1)[0] for k in res.series})
    fig, axes = _new(fig, 3, len(readings), figsize=(5.5 * len(readings), 8.0), height_ratios=(1.0, 0.8, 1.0))
    arts: list[Any] = []
    for j, reading in enumerate(readings):
        top, mid, bottom = axes[0, j], axes[1, j], axes[2, j]
        laws = [(key.rsplit(".", 1)[1], ser) for key, ser in res.series.items() if key.rsplit(".", 1)[0] == reading]
        for rank, (law, ser) in enumerate(laws):
            color = _COLORS.get(law, "0.3")
            style = _STYLE.get(law, {"lw": 1.0})
            arts += top.plot(ser["t"], ser["eta"], color=color, label=law, **style)
            h = np.asarray(ser["h"], dtype=float)
            flips = int(np.count_nonzero(np.diff(h)))
            base = -3.0 * rank  # each law's h in a band of its own: h = +1 above the band's centre, -1 below
            arts += mid.step(ser["t"], base + 0.8 * h, color=color, lw=1.0, where="post")
            mid.text(
                0.995,
                base + 0.05,
                f"{law}: {flips} flip{'' if flips == 1 else 's'}",
                transform=mid.get_yaxis_transform(),
                ha="right",
                va="bottom",
                fontsize=7,
                color=color,
            )
            arts += bottom.semilogy(ser["t"], ser["angle"] + 1e-12, color=color, label=law, **style)
        top.set_title(f"gains {reading}: seed 0, first quarter of the run", fontsize=9)
        top.set_ylim(-1.1, 1.1)
        top.set_ylabel("η_e")
        mid.set_yticks([-3.0 * r + d for r in range(len(laws)) for d in (-0.8, 0.8)])
        mid.set_yticklabels(["h = −1", "h = +1"] * len(laws), fontsize=6)
        mid.set_ylim(-3.0 * max(len(laws) - 1, 0) - 1.2, 1.2)
        ends = [float(s["t"][-1]) for _, s in laws]
        if ends:
            top.set_xlim(0.0, 0.25 * max(ends))
            mid.set_xlim(0.0, 0.25 * max(ends))
        for ax in (top, mid, bottom):
            ax.set_xlabel("t (s)")
        bottom.set_ylabel("rotation error (rad)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    axes[2, 0].legend(fontsize=7)
    return fig, arts


def fig_chaser(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """The chaser's ``eta_e`` and ``h`` (seed 0) for the hybrid pose law and Filipe-Tsiotras's continuous law."""
    fig, axes = _new(fig, 1, 1, figsize=(7.0, 3.5))
    ax = axes[0, 0]
    arts: list[Any] = []
    for law, ser in res.series.items():
        color = _COLORS.get(law, "0.3")
        arts += ax.plot(ser["t"], ser["eta"], color=color, lw=1.2, label=f"{law}: η_e")
        arts += ax.step(ser["t"], ser["h"], color=color, lw=0.7, ls=":", where="post")
    ax.set_ylim(-1.1, 1.1)
    ax.set_xlabel("t (s)")
    ax.set_title("chaser tracking a tumbling target from η_e0 < 0 (seed 0): η_e (solid), h (dotted)", fontsize=9)
    ax.legend(fontsize=8)
    return fig, arts


def fig_comau_waypoints(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Reference and actual end-effector position over time (hybrid law), and every law's rotation error."""
    fig, axes = _new(fig, 2, 1, figsize=(7.0, 6.0), sharex=True)
    arts: list[Any] = []
    ser = res.series.get("hybrid")
    if ser is not None:
        for c, color in zip(range(3), ("tab:red", "tab:green", "tab:blue")):
            arts += axes[0, 0].plot(ser["t"], ser["p_d"][:, c], color=color, lw=1.0, ls="--", label=f"p_d,{'xyz'[c]}")
            arts += axes[0, 0].plot(ser["t"], ser["p_m"][:, c], color=color, lw=1.4, label=f"p,{'xyz'[c]}")
    for t in res.settings.get("waypoint_times_s", []):
        arts += [axes[0, 0].axvline(t, color="0.7", lw=0.6)]
    axes[0, 0].set_ylabel("position (reference frame)")
    axes[0, 0].set_title(
        "Comau following ScLERP waypoints: reference (dashed) and end effector (hybrid law)", fontsize=9
    )
    axes[0, 0].legend(fontsize=7, ncol=3)
    for law, s in res.series.items():
        arts += axes[1, 0].semilogy(s["t"], s["angle"] + 1e-12, color=_COLORS.get(law, "0.3"), lw=1.1, label=law)
    axes[1, 0].set_ylabel("rotation error (rad)")
    axes[1, 0].set_xlabel("t (s)")
    axes[1, 0].legend(fontsize=7)
    return fig, arts


def _axes_of(q: Any) -> Any:
    """The rotation matrix of the unit quaternion ``q = (w, x, y, z)`` (columns: the frame's axes)."""
    import numpy as np

    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def fig_frames_3d(res: ExperimentResult, fig: Figure | None = None, n_frames: int = 7) -> tuple[Figure, list[Any]]:
    """A 3-D view of the reference frame (thin) and the end-effector frame (thick) along the path (hybrid law)."""
    import numpy as np

    fig = Figure(figsize=(6.5, 6.0), constrained_layout=True) if fig is None else fig
    ax = fig.add_subplot(projection="3d")
    arts: list[Any] = []
    ser = res.series.get("hybrid")
    if ser is None:
        return fig, arts
    p_d, p_m = np.asarray(ser["p_d"]), np.asarray(ser["p_m"])
    arts += ax.plot(*p_d.T, color="0.5", lw=1.0, ls="--", label="reference path")
    arts += ax.plot(*p_m.T, color="k", lw=1.2, label="end effector")
    size = 0.25 * max(float(np.ptp(np.concatenate([p_d, p_m]), axis=0).max()), 1e-3)
    for k in np.linspace(0, len(p_d) - 1, n_frames).astype(int):
        for p, q, lw in ((p_d[k], ser["r_d"][k], 0.8), (p_m[k], ser["r_m"][k], 2.0)):
            R = _axes_of(q)
            for c, color in enumerate(("tab:red", "tab:green", "tab:blue")):
                arts += ax.plot(*np.stack([p, p + size * R[:, c]]).T, color=color, lw=lw)
    from dqhybrid.plots.manipulator import tidy_3d_axes

    tidy_3d_axes(ax)
    ax.set_title("reference frame (thin) and end-effector frame (thick) along the path", fontsize=9)
    ax.legend(fontsize=7)
    return fig, arts


def _animate_waypoints(res: ExperimentResult, out_dir: Any) -> list[Any]:
    """The robot GIF of the hybrid law's run with the moving reference frame (dashed)."""
    from pathlib import Path

    from dqhybrid.plots.manipulator import animate_manipulator

    ser = res.series.get("hybrid")
    if ser is None or "theta" not in ser:
        return []
    p = Path(out_dir) / f"{res.name}_hybrid.gif"
    animate_manipulator(
        robot_named(res.settings["robot"]),
        ser["theta"],
        p,
        times=ser["t"],
        desired_pose=ser["x_d"],
        max_frames=60,
        fps=12,
        title=f"{res.name}: hybrid",
    )
    return [p]


register_figures(
    "tracking",
    (
        "fig_tracking",
        fig_tracking,
        "Top: η_e of every law, seed 0, over the first quarter of the run (the hybrid law thick and pale, "
        "the shortest-path law dashed on it where they coincide); middle: each law's memory or branch h in a "
        "band of its own, its flips counted – under noise near η_e = 0 a memoryless law's branch may flip; "
        "bottom: the rotation error (log) – all laws end equally accurate (TK1-TK3).",
    ),
)
register_figures(
    "comau_waypoints",
    (
        "fig_comau_waypoints",
        fig_comau_waypoints,
        "Top: reference (dashed) and end-effector position (solid, hybrid law), waypoint times in grey – "
        "they overlap once converged; bottom: every law's rotation error (log), <= 0.01 rad after 5 s "
        "(TW1).",
    ),
    (
        "fig_frames_3d",
        fig_frames_3d,
        "The reference frame (thin) and the end-effector frame (thick) along the path: after the first "
        "waypoint the two coincide.",
    ),
    animate=_animate_waypoints,
    animation_caption="The Comau arm following the moving reference frame (dashed) with the hybrid "
    "law; watch the end-effector frame (solid) catch it and stay on it.",
)
register_figures(
    "chaser",
    (
        "fig_chaser",
        fig_chaser,
        "The chaser's η_e (solid) and h (dotted) from η_e0 < 0: the continuous law crosses to "
        "+1 (unwinds), the hybrid pose law goes to the nearer -1 (TC1, TC2).",
    ),
)
