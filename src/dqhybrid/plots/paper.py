r"""The paper's figures (counterparts of Figs. 1-9), the trap figure and the sensitivity figures.

Each ``fig*`` function takes an :class:`~dqhybrid.experiments.paper.ExperimentResult`
(and optionally a ``fig``, a :class:`matplotlib.figure.Figure` to draw into)
and returns ``(fig, artists)``; gains, widths and robots in titles and
pictures come from the result's ``settings`` (its scenario files). Each
experiment's figures are registered here into
:data:`dqhybrid.plots.figures.FIGURES` (:func:`~dqhybrid.plots.figures.register_figures`,
once per experiment), drawn with the shared style of :mod:`dqhybrid.plots.style`.

Importing this module registers every shipped section's figures: the paper's here, the
others' by importing their modules (:mod:`~dqhybrid.plots.dynamics`,
:mod:`~dqhybrid.plots.torque`, :mod:`~dqhybrid.plots.tracking`) at its end; they import
only :mod:`~dqhybrid.plots.style` and :mod:`~dqhybrid.plots.figures`, never this module.
For the callers of this module's former contents, it re-exports the registry and its render
functions (:func:`~dqhybrid.plots.figures.render_all`, ...), the style's public names and
the run's figures (:func:`~dqhybrid.plots.run.render_run`, ...). See
``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from dqhybrid.plots.figures import (
    FIGURES,
    FigureSet,
    MeasuredFigure,
    figure_captions,
    n_figures,
    register_figures,
    render_all,
    save_figure,
)
from dqhybrid.plots.run import RunFiguresWarning, drawable_samples, render_run
from dqhybrid.plots.style import (
    LAW_COLORS,
    MAX_POINTS,
    _legend_outside,
    _new,
    _pose_panels,
    _switch_steps,
    _thin,
    robot_named,
    switches_label,
)

if TYPE_CHECKING:
    from dqhybrid.experiments.paper import ExperimentResult

__all__ = [
    "fig1",
    "fig2",
    "fig3",
    "fig4",
    "fig5",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "fig_trap",
    "fig_sensitivity",
    "ARM_ANIMATION_CAPTION",
    # re-exported: the registry and its render functions (dqhybrid.plots.figures)
    "FIGURES",
    "FigureSet",
    "MeasuredFigure",
    "register_figures",
    "figure_captions",
    "n_figures",
    "save_figure",
    "render_all",
    # re-exported: a single run's figures (dqhybrid.plots.run)
    "render_run",
    "drawable_samples",
    "RunFiguresWarning",
    # re-exported: the shared style (dqhybrid.plots.style)
    "MAX_POINTS",
    "LAW_COLORS",
    "robot_named",
    "switches_label",
]


def fig1(res: ExperimentResult, fig: Figure | None = None, reading: str = "variance") -> tuple[Figure, list[Any]]:
    """Fig. 1: discontinuous law under noise: eta, mu, switching signal and translation."""
    k = res.settings["controllers"]["discontinuous"]["k"]
    return _pose_panels(
        res.series[f"discontinuous/{reading}"],
        fig,
        f"Fig. 1 – discontinuous law, k = {k:g}, std "
        f"{res.settings['noise_std_by_reading'][reading]:.3g} ({reading} reading)",
    )


def fig2(res: ExperimentResult, fig: Figure | None = None, reading: str = "variance") -> tuple[Figure, list[Any]]:
    """Fig. 2: the same for the hybrid law."""
    c = res.settings["controllers"]["hybrid"]
    return _pose_panels(
        res.series[f"hybrid/{reading}"],
        fig,
        f"Fig. 2 – hybrid law, k = {c['k1']:g}, δ = {c['delta']:g}, std "
        f"{res.settings['noise_std_by_reading'][reading]:.3g} ({reading} reading)",
    )


def fig3(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 3: eta over time for both laws, both noise readings."""
    fig, axes = _new(fig, 2, 1, figsize=(7.0, 5.5), sharex=True)
    arts = []
    for ax, reading in zip(axes[:, 0], ("std", "variance")):
        for law in ("discontinuous", "hybrid"):
            ser = res.series[f"{law}/{reading}"]
            t, x = _thin(ser["t"], ser["x"])
            arts += ax.plot(
                t, x[:, 0], color=LAW_COLORS[law], lw=1.2, label=f"{law} ({switches_label(ser['switches'][-1])})"
            )
        ax.set_ylabel("η")
        ax.set_title(
            f"Fig. 3 – k = {res.settings['controllers']['hybrid']['k1']:g}, std "
            f"{res.settings['noise_std_by_reading'][reading]:.3g} ({reading} reading)",
            fontsize=10,
        )
        _legend_outside(ax, fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    return fig, arts


def fig4(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 4: switches vs delta (mean, 95% CI) and mean switches over time for several delta."""
    fig, axes = _new(fig, 2, 2, figsize=(10.0, 7.0))
    arts = []
    for col, reading in enumerate(("std", "variance")):
        ax = axes[0, col]
        rows = res.series["vs_delta"][reading]
        d = np.array([r["delta"] for r in rows])
        m = np.array([r["switches_mean"] for r in rows])
        lo = np.array([r["switches_ci95"][0] for r in rows])
        hi = np.array([r["switches_ci95"][1] for r in rows])
        arts.append(ax.errorbar(d, m, yerr=[m - lo, hi - m], fmt="o-", color="tab:blue", capsize=3))
        ax.set_xlabel("δ")
        ax.set_ylabel("switches (mean, 95% CI)")
        ax.set_title(f"switches vs δ ({reading} reading)", fontsize=10)
        ax = axes[1, col]
        for dk, c in res.series["time_curves"][reading].items():
            t, j = _thin(c["t"], c["mean_switches"])
            arts += ax.plot(t, j, lw=1.2, label=f"δ = {dk}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("mean switches so far")
        ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 4 – hybrid law, k = {res.settings['controller']['k1']:g}")
    return fig, arts


def fig5(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 5: eta for the small vs the large delta (0.15 vs 0.95) from eta0 = -0.9, h0 = 1 (unwinding)."""
    fig, axes = _new(fig, 2, 1, figsize=(7.0, 5.5), sharex=True)
    arts = []
    small, large = (f"delta_{d:g}" for d in res.settings["deltas"])
    for label, color in ((small, "tab:blue"), (large, "tab:orange"), (f"{large}_continuous_time", "k")):
        if label not in res.series:
            continue
        ser = res.series[label]
        ls = ":" if "continuous" in label else "-"
        arts += axes[0, 0].plot(
            ser["t"],
            ser["x"][:, 0],
            ls,
            color=color,
            lw=1.4,
            label=label.replace("delta_", "δ = ").replace("_continuous_time", " (event-located solver)"),
        )
        if "continuous" not in label:
            w = np.linalg.norm(ser["twist"][:, :3], axis=-1)  # (K, 6): one per interval
            trav = np.concatenate([[0.0], np.cumsum(w * np.diff(ser["t"]))])
            arts += axes[1, 0].plot(ser["t"], trav, color=color, lw=1.4)
    axes[0, 0].set_ylabel("η")
    _legend_outside(axes[0, 0], fontsize=8)
    c = res.settings["controller"]
    noise = "no noise" if res.settings["noise"] == "none" else f"noise {res.settings['noise']}"
    axes[0, 0].set_title(f"Fig. 5 – k = {c['k1']:g}, η0 = {res.settings['initial_eta']:g}, h0 = {c['h0']}, {noise}")
    axes[1, 0].set_ylabel("rotation travelled (rad)")
    axes[1, 0].set_xlabel("t (s)")
    return fig, arts


_EXP5_LABELS = {
    "pseudoinverse": "pseudoinverse law (DQ Robotics)",
    "continuous": "h = 1 law",
    "discontinuous": "discontinuous",
    "hybrid": "hybrid",
    "continuous_offset": "h = 1 law, x_d offset {offset:g} rad (variant)",
    "discontinuous_offset": "discontinuous, offset (variant)",
    "hybrid_offset": "hybrid, offset (variant)",
}


def _exp5_label(res: ExperimentResult, law: str) -> str:
    return _EXP5_LABELS.get(law, law).format(offset=res.settings["desired_offset_angle_rad"])


def _exp5_style(res: ExperimentResult, law: str) -> dict[str, Any]:
    base = law.replace("_offset", "")
    offset = law.endswith("_offset")
    return {
        "color": LAW_COLORS.get(base),
        "ls": "--" if offset else "-",
        "lw": 1.0 if offset else 1.6,
        "label": _exp5_label(res, law),
    }


def _ee_rotation_so_far(ser: dict[str, Any]) -> NDArray[np.float64]:
    """Cumulative end-effector rotation (rad) from consecutive poses x_m."""
    from dqhybrid.algebra import conj, mul
    from dqhybrid.analysis.metrics import rotation_angle_error

    xm = ser["x_m"]
    step = rotation_angle_error(mul(conj(xm[:-1]), xm[1:]))
    return np.concatenate([[0.0], np.cumsum(step)])


def fig6(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 6: rotation of the end effector under x_d = -x_m: eta of the error and rotation travelled."""
    fig, axes = _new(fig, 2, 1, figsize=(10.0, 6.0), sharex=True)
    arts = []
    for law, ser in res.series.items():
        if law.endswith("_offset") and law != "continuous_offset":
            continue  # they move by the offset only: indistinguishable from the main runs at this scale
        st = _exp5_style(res, law)
        arts += axes[0, 0].plot(ser["t"], ser["x"][:, 0], **st)
        arts += axes[1, 0].plot(ser["t"], _ee_rotation_so_far(ser), **{**st, "label": None})
    axes[0, 0].set_ylabel("η of x_d* x_m")
    axes[0, 0].set_ylim(-1.1, 1.1)
    _legend_outside(axes[0, 0], fontsize=7)
    axes[0, 0].set_title(
        f"Fig. 6 – manipulator, x_d = -x_m exactly (k = {res.settings['gains']:g}, "
        f"δ = {res.settings['delta']:g})\n"
        "discontinuous, hybrid and h = 1 laws stay at η = -1 (lines on top of each other)",
        fontsize=9,
    )
    axes[1, 0].axhline(2 * np.pi, color="0.6", lw=0.8, ls=":")
    axes[1, 0].text(0.0, 2 * np.pi, "2π", va="bottom", fontsize=8, color="0.4")
    axes[1, 0].set_ylabel("end-effector rotation\ntravelled (rad)")
    axes[1, 0].set_xlabel("t (s)")
    return fig, arts


def fig7(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 7: the end effector's displacement under x_d = -x_m, and the largest joint excursion."""
    from dqhybrid.algebra import translation

    fig, axes = _new(fig, 2, 1, figsize=(10.0, 5.5), sharex=True)
    arts = []
    for law, ser in res.series.items():
        if law.endswith("_offset") and law != "continuous_offset":
            continue
        st = _exp5_style(res, law)
        pos = translation(ser["x_m"], frame="reference")
        arts += axes[0, 0].plot(ser["t"], np.linalg.norm(pos - pos[0], axis=-1), **st)
        arts += axes[1, 0].plot(
            ser["t"], np.max(np.abs(ser["theta"] - ser["theta"][0]), axis=-1), **{**st, "label": None}
        )
    axes[0, 0].set_ylabel("|p_m(t) - p_m(0)| (m)\n(= |p| of the error)")
    _legend_outside(axes[0, 0], fontsize=7)
    axes[0, 0].set_title("Fig. 7 – end-effector position and joint excursion, x_d = -x_m exactly", fontsize=9)
    axes[1, 0].set_ylabel("max joint excursion\n|θ(t) - θ(0)| (rad)")
    axes[1, 0].set_xlabel("t (s)")
    return fig, arts


def _moving_part(theta: Any, n_samples: int = 240) -> Any:
    """Sample indices spread evenly along the joint-space path (the moving part of a run).

    A run that does not move gives its first and last samples.
    """
    d = np.linalg.norm(np.diff(theta, axis=0), axis=-1)
    s = np.concatenate([[0.0], np.cumsum(d)])
    if s[-1] <= 1e-9:
        return np.array([0, len(theta) - 1])
    idx = np.searchsorted(s, np.linspace(0.0, s[-1], n_samples))
    return np.unique(np.clip(idx, 0, len(theta) - 1))


def fig8(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 8: snapshots of the manipulator for each law (start light red, intermediate ones shaded).

    Snapshots are spread along the joint-space path, so a law that moves
    shows its intermediate configurations; one that holds still shows its
    start and end configurations on top of each other.
    """
    from dqhybrid.plots.manipulator import plot_manipulator_snapshots, tidy_3d_axes

    robot = robot_named(res.settings["robot"])
    order = ["pseudoinverse", "continuous_offset", "continuous", "discontinuous", "hybrid"]
    laws = [k for k in order if k in res.series]
    # a grid of at most three columns: five panels in one row left each one tiny in a wide canvas
    ncols = min(len(laws), 3)
    nrows = -(-len(laws) // ncols) if laws else 1
    fig = Figure(figsize=(4.2 * ncols, 4.0 * nrows), constrained_layout=True) if fig is None else fig
    arts = []
    for i, law in enumerate(laws):
        ax = fig.add_subplot(nrows, ncols, i + 1, projection="3d")
        ser = res.series[law]
        idx = _moving_part(ser["theta"])
        moves = len(idx) > 2
        arts.append(
            plot_manipulator_snapshots(
                robot, ser["theta"][idx], ax=ax, n_snapshots=7 if moves else 2, desired_pose=ser.get("x_d")
            )
        )
        m = res.measured.get(law, {})
        rot = m.get("ee_rotation_travelled")
        sub = f"\nrotation travelled {rot:.2f} rad" if rot is not None else ""
        ax.set_title(
            _exp5_label(res, law).replace(", x_d", ",\nx_d") + ("" if moves else " (holds still)") + sub, fontsize=8
        )
        tidy_3d_axes(ax)  # x, y, z in metres, few short ticks
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    engine = fig.get_layout_engine()
    if isinstance(engine, ConstrainedLayoutEngine):  # it leaves no room for the 3-D z labels by itself
        engine.set(w_pad=0.2)
    fig.suptitle("Fig. 8 – snapshots, x_d = -x_m (start: light red; intermediate configurations shaded)", fontsize=10)
    return fig, arts


def fig9(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Fig. 9: the manipulator under noise: eta for both laws, and each law's switching signal."""
    fig, axes = _new(fig, 3, 1, figsize=(7.0, 7.0), sharex=True)
    arts = []
    for row, law in ((1, "discontinuous"), (2, "hybrid")):
        if law not in res.series:
            continue
        ser = res.series[law]
        t, x = _thin(ser["t"], ser["x"])
        arts += axes[0, 0].plot(
            t, x[:, 0], color=LAW_COLORS[law], lw=1.2, label=f"{law} ({switches_label(ser['switches'][-1])})"
        )
        ts, hs = _switch_steps(ser["t"], ser["h"])
        arts += axes[row, 0].step(ts, hs, where="post", color=LAW_COLORS[law], lw=0.6)
        axes[row, 0].set_ylim(-1.3, 1.3)
        axes[row, 0].set_ylabel("branch sgn(η)" if law == "discontinuous" else "h")
        axes[row, 0].set_title(f"{law} law: {switches_label(ser['switches'][-1])}", fontsize=9)
    axes[0, 0].set_ylabel("η of x_d* x_m")
    _legend_outside(axes[0, 0], fontsize=8)
    axes[0, 0].set_title(
        f"Fig. 9 – manipulator under noise, k = {res.settings['controllers']['hybrid']['k1']:g}, std "
        f"{res.settings['noise_std_by_reading']['variance']:.3g} (variance reading)",
        fontsize=10,
    )
    axes[2, 0].set_xlabel("t (s)")
    return fig, arts


def fig_trap(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """The adversarial trap: eta of both laws under e = -alpha sgn(eta)."""
    fig, axes = _new(fig, 1, 1, figsize=(7.0, 3.5))
    ax = axes[0, 0]
    arts = []
    for law, ser in res.series.items():
        t, x = _thin(ser["t"], ser["x"])
        arts += ax.plot(t, x[:, 0], color=LAW_COLORS.get(law), lw=1.3, label=law)
    a = res.settings["alpha"]
    arts += [ax.axhspan(-a, a, color="0.9", zorder=0)]
    ax.set_ylabel("η")
    ax.set_xlabel("t (s)")
    ax.set_title(f"Adversarial trap, α = {a}, δ = {res.settings['delta']} (shaded: |η| < α)")
    _legend_outside(ax, fontsize=8)
    return fig, arts


def fig_sensitivity(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Switch counts (mean, 95% CI) and convergence delay (median under noise minus noise-free, 95% CI)
    against the sample period, per reading and law."""
    sens = res.measured["sensitivity"]
    fig, axes = _new(fig, 2, 2, figsize=(10.0, 6.5))
    arts = []
    for col, reading in enumerate(("variance", "std")):
        by_period = sens[reading]
        periods = sorted(by_period, key=float)
        T = np.array([float(p) for p in periods])
        laws = list(by_period[periods[0]])
        for law in laws:
            m = np.array([by_period[p][law]["switches_mean"] for p in periods])
            lo = np.array([by_period[p][law]["switches_ci95"][0] for p in periods])
            hi = np.array([by_period[p][law]["switches_ci95"][1] for p in periods])
            arts.append(
                axes[0, col].errorbar(
                    T, m + 1, yerr=[m - lo, hi - m], fmt="o-", capsize=3, color=LAW_COLORS.get(law), label=law
                )
            )
            cells = [by_period[p][law] for p in periods]
            if all("delay" in c for c in cells):  # delay: median under noise minus noise-free time
                dm = np.array([c["delay"] for c in cells])
                dlo = np.array([c["delay_ci95"][0] for c in cells])
                dhi = np.array([c["delay_ci95"][1] for c in cells])
                arts.append(
                    axes[1, col].errorbar(
                        T, dm, yerr=[dm - dlo, dhi - dm], fmt="o-", capsize=3, color=LAW_COLORS.get(law), label=law
                    )
                )
            else:
                cm = np.array([c["convergence_median_or_horizon"] for c in cells])
                arts += axes[1, col].plot(T, cm, "o-", color=LAW_COLORS.get(law), label=law)
        axes[0, col].set_xscale("log")
        axes[0, col].set_yscale("log")
        axes[0, col].set_ylabel("switches + 1 (mean, 95% CI)")
        axes[0, col].set_title(f"{res.name}: {reading} reading", fontsize=10)
        axes[0, col].legend(fontsize=8)
        axes[1, col].set_xscale("log")
        axes[1, col].set_xlabel("controller sample period T (s)")
        axes[1, col].axhline(0.0, color="0.6", lw=0.8, ls=":")
        axes[1, col].set_ylabel("delay (s): median convergence\nunder noise - noise-free (95% CI)")
        axes[1, col].legend(fontsize=8)
    return fig, arts


#: The caption of an animation of a manipulator run (:func:`_animate`).
ARM_ANIMATION_CAPTION = (
    "The {law} run, animated: the arm (grey), its end-effector frame (solid) and the desired "
    "frame (dashed); watch whether the end effector turns a full turn on the way or holds still."
)


def _animate(res: ExperimentResult, out_dir: str | Path, skip: Iterable[str] = ()) -> list[Path]:
    """A GIF of each manipulator run of ``res`` (series with ``theta``), but those in ``skip``."""
    from dqhybrid.plots.manipulator import animate_manipulator

    robot = robot_named(res.settings["robot"])
    paths = []
    for law, ser in res.series.items():
        if "theta" not in ser or law in skip:
            continue
        p = Path(out_dir) / f"{res.name}_{law}.gif"
        animate_manipulator(
            robot,
            ser["theta"],
            p,
            times=ser["t"],
            desired_pose=ser.get("x_d"),
            max_frames=60,
            fps=12,
            title=f"{res.name}: {law}",
        )
        paths.append(p)
    return paths


register_figures(
    "exp1",
    (
        "fig1_discontinuous_noise",
        fig1,
        "Discontinuous law under noise (variance reading): look at the third panel – dense flips of the branch "
        "sgn(η) while the measured η (grey) hovers near 0 are the chattering (claim C1a); its count is printed there.",
    ),
    (
        "fig2_hybrid_noise",
        fig2,
        "Hybrid law under the same noise (variance reading): compare its switching signal h (third panel) with "
        "Fig. 1's – the hysteresis δ is meant to absorb the noise (claim C1d).",
    ),
    (
        "fig1_discontinuous_noise_std_reading",
        lambda r, fig=None: fig1(r, fig, "std"),
        "As Fig. 1 under the std reading (noise std = the printed number, larger): the branch's switch count.",
    ),
    (
        "fig2_hybrid_noise_std_reading",
        lambda r, fig=None: fig2(r, fig, "std"),
        "As Fig. 2 under the std reading (larger noise): the hybrid law's switch count against Fig. 1's.",
    ),
    (
        "sensitivity_exp1",
        MeasuredFigure("sensitivity", fig_sensitivity),
        "Against the sample period T (log axes): switch counts of each law (top) and the delay noise adds to its "
        "convergence (bottom, 0 = none); the gap between the red and blue curves is the chattering.",
    ),
)
register_figures(
    "exp2",
    (
        "fig3_eta_both_laws",
        fig3,
        "η of both laws under each noise reading (one panel each): how fast each reaches ±1; the legend gives "
        "each run's switch count (claims C2a, C2b).",
    ),
    (
        "sensitivity_exp2",
        MeasuredFigure("sensitivity", fig_sensitivity),
        "Switches and convergence delay against the sample period T for experiment 2's initial pose.",
    ),
)
register_figures(
    "exp3",
    (
        "fig4_switches_vs_delta",
        fig4,
        "Top: mean switches against the hysteresis width δ (claim C3a: fewer for larger δ). Bottom: mean "
        "switches so far over time, one curve per δ – flat tails mean the switches die out (C3b).",
    ),
    (
        "sensitivity_exp3",
        MeasuredFigure("sensitivity", fig_sensitivity),
        "Switches and convergence delay against the sample period T for the hybrid law of experiment 3.",
    ),
)
register_figures(
    "exp4",
    (
        "fig5_unwinding_vs_delta",
        fig5,
        "From η0 = -0.9 with h0 = 1: which δ ends at η = -1 (the short way) and which unwinds to +1 (top), and "
        "the rotation each travels (bottom; claims C4a, C4b).",
    ),
)
# the offset variants of these two laws move by the offset only: no GIF
register_figures(
    "exp5",
    (
        "fig6_manipulator_rotation",
        fig6,
        "x_d = -x_m exactly: which laws leave η = -1 (top) and how far the end effector turns (bottom; the dotted "
        "line is a full turn 2π) – unwinding is a curve reaching it (claim C5a).",
    ),
    (
        "fig7_manipulator_translation",
        fig7,
        "The same runs: the end effector's displacement (m) and the largest joint excursion (rad); a law that holds "
        "the pose stays at 0 in both (claim C5b).",
    ),
    (
        "fig8_manipulator_snapshots",
        fig8,
        "Snapshots along each law's joint path (start light red, later configurations shaded, desired frame "
        "dashed): a law that unwinds sweeps the arm round, one that holds shows a single configuration.",
    ),
    animate=lambda res, out_dir: _animate(res, out_dir, skip=("discontinuous_offset", "hybrid_offset")),
    animation_caption=ARM_ANIMATION_CAPTION,
)
register_figures(
    "exp6",
    (
        "fig9_manipulator_noise",
        fig9,
        "The manipulator under noise: η of both laws (top) and their switching signals (middle: discontinuous "
        "branch, bottom: hybrid h) – chattering shows as dense flips (claim C6a).",
    ),
    (
        "sensitivity_exp6",
        MeasuredFigure("sensitivity", fig_sensitivity),
        "Switches and convergence delay of the manipulator runs against the sample period T.",
    ),
    animate=_animate,
    animation_caption=ARM_ANIMATION_CAPTION,
)
register_figures(
    "trap",
    (
        "fig_trap",
        fig_trap,
        "Under the adversarial measurement error e = -α sgn(η): whether each law stays inside the shaded band "
        "|η| < α (trapped) or leaves it and converges (claim CT).",
    ),
)


# The other sections' figures register themselves on import; each imports only style and figures.
from dqhybrid.plots import dynamics as _dynamics  # noqa: E402,F401 - registers the figures beyond the paper
from dqhybrid.plots import torque as _torque  # noqa: E402,F401 - registers the torque-level figures
from dqhybrid.plots import tracking as _tracking  # noqa: E402,F401 - registers the tracking figures
