"""Heat maps of sweep summaries (plots layer; the only place that imports matplotlib).

See ``docs/conventions.md``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["plot_sweep_heatmap", "heatmap_axes", "write_sweep_heatmaps"]


def heatmap_axes(grid_keys: Sequence[str]) -> tuple[str, str, list[str]] | None:
    """Choose ``(x, y, facets)`` for a grid: ``controller.delta`` x the noise level, one map per other key.

    Falls back to the first two grid keys. Returns None for grids of fewer than two keys.
    """
    keys = list(grid_keys)
    if len(keys) < 2:
        return None
    x = "controller.delta" if "controller.delta" in keys else keys[0]
    noise = [k for k in keys if k.startswith("noise.") and k != x]
    y = noise[0] if noise else next(k for k in keys if k != x)
    return x, y, [k for k in keys if k not in (x, y)]


def plot_sweep_heatmap(summary: pd.DataFrame, x: str, y: str, value: str = "switches_mean", ax: Any = None,
                       **imshow_kw: Any) -> Any:
    """Draw ``value`` of a summary table over ``x`` (columns) and ``y`` (rows).

    Parameters
    ----------
    summary : pandas.DataFrame
        Rows of one facet (one row per ``(x, y)`` pair; duplicates are averaged).
    x, y, value : str
        Column names.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.image.AxesImage
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    table = summary.pivot_table(index=y, columns=x, values=value, aggfunc="mean")
    im = ax.imshow(table.to_numpy(dtype=float), origin="lower", aspect="auto", **imshow_kw)
    ax.set_xticks(range(table.shape[1]), [f"{v:g}" for v in table.columns])
    ax.set_yticks(range(table.shape[0]), [f"{v:g}" for v in table.index])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    for (i, j), v in np.ndenumerate(table.to_numpy(dtype=float)):
        ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=7, color="w")
    ax.figure.colorbar(im, ax=ax, label=value)
    return im


def write_sweep_heatmaps(summary: pd.DataFrame, grid_keys: Sequence[str], out_dir: str | Path,
                         value: str = "switches_mean") -> list[Path]:
    """Write one PNG per facet (e.g. per sample period) under ``out_dir``; return the paths."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    axes = heatmap_axes(grid_keys)
    if axes is None:
        return []
    x, y, facets = axes
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    levels = [sorted(summary[f].unique()) for f in facets]
    for combo in itertools.product(*levels) if facets else [()]:
        sel = summary
        for f, v in zip(facets, combo):
            sel = sel[sel[f] == v]
        fig, ax = plt.subplots(figsize=(6, 4.5))
        plot_sweep_heatmap(sel, x, y, value=value, ax=ax)
        title = ", ".join(f"{f} = {v:g}" for f, v in zip(facets, combo))
        ax.set_title(f"{value}" + (f" ({title})" if title else ""))
        name = "heatmap_" + value + "".join(f"_{f.replace('.', '-')}{v:g}" for f, v in zip(facets, combo)) + ".png"
        fig.tight_layout()
        fig.savefig(out_dir / name, dpi=100)
        plt.close(fig)
        paths.append(out_dir / name)
    return paths
