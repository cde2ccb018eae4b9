r"""Figures of the experiments beyond the paper (the dynamic level, :mod:`dqhybrid.experiments.dynamics`).

Registered in :data:`dqhybrid.plots.figures.FIGURES` like the paper's, so that
``dqhybrid reproduce`` draws them: MST's ``h eta`` for the three laws, the
spacecraft's attitude and position, the delta x noise map. See
``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from dqhybrid.plots.figures import register_figures
from dqhybrid.plots.style import LAW_COLORS, _new, _thin

if TYPE_CHECKING:
    from dqhybrid.experiments.paper import ExperimentResult

__all__ = ["fig_mst", "fig_spacecraft", "fig_dyn_map"]

_MST_COLORS = {"hybrid": LAW_COLORS["hybrid"], "discontinuous": LAW_COLORS["discontinuous"], "unwinding": "tab:green"}


def fig_mst(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """``h eta`` over the first 15 s without noise: the three laws, both examples, both readings."""
    fig, axes = _new(fig, 2, 2, figsize=(10.0, 6.0), sharex=True)
    arts: list[Any] = []
    for i, reading in enumerate(("crassidis", "hsl")):
        for j, ex in enumerate(("ex1", "ex2")):
            ax = axes[i, j]
            for law, color in _MST_COLORS.items():
                ser = res.series.get(f"{reading}.{ex}.{law}")
                if ser is None:
                    continue
                arts += ax.plot(ser["t"], ser["h"] * ser["eta"], color=color, lw=1.2, label=law)
            d = res.settings.get("deltas", {}).get("hybrid", 0.4)
            arts += [ax.axhline(-d, color="0.6", lw=0.8, ls="--")]
            ax.set_title(f"{reading} reading, {ex} (noise-free)", fontsize=9)
            ax.set_ylabel("h η")
            if i == 1:
                ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    return fig, arts


def fig_spacecraft(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """``eta`` and the position error of the four runs (continuous vs hybrid, from q0 and -q0)."""
    fig, axes = _new(fig, 2, 1, figsize=(8.0, 6.0), sharex=True)
    arts: list[Any] = []
    styles = {"q0": "-", "-q0": "--"}
    for key, ser in res.series.items():
        law, start = key.split(".", 1)
        color = LAW_COLORS["continuous" if law == "continuous" else "hybrid"]
        t, eta, pos = _thin(ser["t"], ser["eta"], ser["position"])
        arts += axes[0, 0].plot(t, eta, color=color, ls=styles[start], lw=1.2, label=f"{law}, from {start}")
        arts += axes[1, 0].plot(t, pos, color=color, ls=styles[start], lw=1.2)
    axes[0, 0].set_ylabel("η")
    axes[1, 0].set_ylabel("|p| (m)")
    axes[1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title("Filipe-Tsiotras spacecraft at a set point", fontsize=10)
    axes[0, 0].legend(fontsize=8)
    return fig, arts


def fig_dyn_map(res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, list[Any]]:
    """Mean switches of the hybrid pose law over delta (rows) x noise std (columns)."""
    cells = res.measured["cells"]
    deltas, stds = res.settings["deltas"], res.settings["stds"]
    grid = np.array([[cells[f"delta={d:g},std={s:g}"]["switches_mean"] for s in stds] for d in deltas])
    fig, axes = _new(fig, 1, 1, figsize=(6.5, 4.5))
    ax = axes[0, 0]
    shade = np.log10(1.0 + grid)
    im = ax.imshow(shade, origin="lower", cmap="viridis", aspect="auto")
    top = max(float(shade.max()), 1e-12)
    for i in range(len(deltas)):
        for j in range(len(stds)):  # dark text on the bright (yellow) end of viridis, light elsewhere
            ax.text(
                j,
                i,
                f"{grid[i, j]:.1f}",
                ha="center",
                va="center",
                fontsize=8,
                color="k" if shade[i, j] > 0.65 * top else "w",
            )
    ax.set_xticks(range(len(stds)), [f"{s:g}" for s in stds])
    ax.set_yticks(range(len(deltas)), [f"{d:g}" for d in deltas])
    ax.set_xlabel("std of the noise on η")
    ax.set_ylabel("δ")
    ax.set_title("Hybrid pose law (wrench level): mean switches", fontsize=10)
    fig.colorbar(im, ax=ax, label="log10(1 + mean switches)")
    return fig, [im]


register_figures(
    "mst",
    (
        "fig_mst_h_eta",
        fig_mst,
        "h η of the three laws without noise, per reading and example: the unwinding law's curve "
        "crossing to the other sign is the needless full turn; dashed: -δ of the hybrid law.",
    ),
)
register_figures(
    "spacecraft",
    (
        "fig_spacecraft",
        fig_spacecraft,
        "η and |p| from q0 (solid) and from -q0 (dashed, the same pose): the continuous "
        "law's two runs differ (it unwinds from -q0), the hybrid law's coincide (FT1, FT2).",
    ),
)
register_figures(
    "dyn_robustness",
    (
        "fig_dyn_map",
        fig_dyn_map,
        "Mean switches of the hybrid pose law over δ × noise std (colour on a log "
        "scale): calm (dark) where δ is large against the noise, chattering where "
        "it is small (DM1, DM2).",
    ),
)
