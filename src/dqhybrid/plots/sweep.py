"""Heat maps of sweep summaries (plots layer; the only place that imports matplotlib).

See ``docs/conventions.md``.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "plot_sweep_heatmap",
    "heatmap_axes",
    "write_sweep_heatmaps",
    "axis_label",
    "heatmap_norm",
    "text_color",
    "AXIS_SYMBOLS",
    "VALUE_LABELS",
    "LOG_DECADES",
]


def heatmap_axes(grid_keys: Sequence[str]) -> tuple[str, str, list[str]] | None:
    """Choose ``(x, y, facets)`` for a grid: ``controller.delta`` x the noise level, one map per other key.

    Falls back to the first two grid keys. Returns None for grids of fewer than two keys.
    """
    keys = list(grid_keys)
    if len(keys) < 2:
        return None
    x = "controller.delta" if "controller.delta" in keys else keys[0]
    noise = [k for k in keys if k.startswith(("noise.", "noise[")) and k != x]  # (noise[i].: a chain of models)
    y = noise[0] if noise else next(k for k in keys if k != x)
    return x, y, [k for k in keys if k not in (x, y)]


#: Axis symbols and units of grid keys (:func:`axis_label`); other keys fall back to their last part.
AXIS_SYMBOLS: dict[str, tuple[str, str]] = {
    "controller.delta": ("δ", ""),
    "controller.k": ("k", ""),
    "controller.k1": ("k₁", ""),
    "controller.k2": ("k₂", ""),
    "noise.std": ("σ", ""),
    "noise.m_max": ("m_max", ""),
    "noise.alpha": ("α", ""),
    "period": ("T", "s"),
    "horizon": ("horizon", "s"),
    "initial.translation_scale": ("translation scale", "m"),
}

#: Colour-bar labels of summary columns; other columns fall back to their name with spaces.
VALUE_LABELS: dict[str, str] = {
    "switches_mean": "mean switches",
    "p_chattering": "fraction chattering",
    "fraction_nearer": "fraction nearer",
    "convergence_time_q50": "median convergence time (s)",
}

#: The colour of a cell without a value (NaN: e.g. ``fraction_nearer`` where no trial converged),
#: drawn hatched and labelled "no data": a light grey that no viridis value takes.
NO_DATA_COLOR = "0.88"

#: A colour scale is logarithmic when the positive values span more than this many decades.
LOG_DECADES = 2.0


def axis_label(key: str) -> str:
    """The axis label of a grid key: ``"controller.delta"`` -> ``"δ"``, ``"period"`` -> ``"T (s)"``.

    Keys not in :data:`AXIS_SYMBOLS` give their last dotted part with spaces (``"noise.foo_bar"`` -> ``"foo bar"``).
    """
    sym, unit = _symbol(key)
    return f"{sym} ({unit})" if unit else sym


def _symbol(key: str) -> tuple[str, str]:
    """A grid key's symbol and unit; a model of a noise chain (``noise[1].std``) as its own (``noise.std``)."""
    plain = re.sub(r"^noise\[\d+\]\.", "noise.", key)
    return AXIS_SYMBOLS.get(plain, (key.rsplit(".", 1)[-1].replace("_", " "), ""))


def _facet_text(key: str, value: float) -> str:
    sym, unit = _symbol(key)
    return f"{sym} = {value:g}" + (f" {unit}" if unit else "")


def heatmap_norm(values: Any) -> Any:
    """A :class:`~matplotlib.colors.LogNorm` when the positive finite ``values`` span more than
    :data:`LOG_DECADES` decades, else a linear :class:`~matplotlib.colors.Normalize` over the finite values."""
    from matplotlib.colors import LogNorm, Normalize

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    pos = v[v > 0]
    if pos.size >= 2 and np.log10(pos.max() / pos.min()) > LOG_DECADES:
        return LogNorm(vmin=float(pos.min()), vmax=float(pos.max()))
    if v.size == 0:
        return Normalize(0.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    return Normalize(lo, hi if hi > lo else lo + 1.0)


def text_color(rgba: Any) -> str:
    """``"k"`` on light cells, ``"w"`` on dark ones: by the cell's relative luminance (WCAG), threshold 0.4."""
    r, g, b = (c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgba[:3])
    return "k" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.4 else "w"


def plot_sweep_heatmap(
    summary: pd.DataFrame,
    x: str,
    y: str,
    value: str = "switches_mean",
    ax: Any = None,
    threshold: float | None = None,
    **imshow_kw: Any,
) -> Any:
    """Draw ``value`` of a summary table over ``x`` (columns) and ``y`` (rows).

    The colour scale is logarithmic where the values span decades (:func:`heatmap_norm`;
    cells <= 0 then take the lowest colour; cells without a value, NaN, are grey, hatched and labelled
    "no data"), each cell is labelled with its value in a colour
    that contrasts with the cell (:func:`text_color`), the axes are labelled with symbols and
    units (:func:`axis_label`), and ``threshold`` (e.g. the sweep's chattering threshold of
    ``switches_mean``) is drawn as a dashed contour. ``vmin``/``vmax`` (as for ``imshow``) fix a
    linear range instead (e.g. 0 to 1 for a probability).

    Parameters
    ----------
    summary : pandas.DataFrame
        Rows of one facet (one row per ``(x, y)`` pair; duplicates are averaged).
    x, y, value : str
        Column names.
    ax : matplotlib.axes.Axes, optional
    threshold : float, optional
        A level of ``value`` to outline (drawn where the map has cells on both sides of it).

    Returns
    -------
    matplotlib.image.AxesImage
    """
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots()
    # dropna=False: a cell whose value is undefined (NaN: fraction_nearer where nothing converged)
    # keeps its place in the grid and is drawn as "no data", not dropped or coloured as 0
    table = summary.pivot_table(index=y, columns=x, values=value, aggfunc="mean", dropna=False)
    z = table.to_numpy(dtype=float)
    nodata = ~np.isfinite(z)
    vmin, vmax = imshow_kw.pop("vmin", None), imshow_kw.pop("vmax", None)
    norm = imshow_kw.pop("norm", None)
    if norm is None and (vmin is not None or vmax is not None):  # a fixed range: linear over it
        from matplotlib.colors import Normalize

        norm = Normalize(vmin, vmax)
    norm = norm or heatmap_norm(z)
    cmap = matplotlib.colormaps[imshow_kw.pop("cmap", "viridis")].with_extremes(bad=NO_DATA_COLOR)
    log = type(norm).__name__ == "LogNorm"
    # on a log scale the cells <= 0 take the lowest colour (clipped to vmin); NaN stays "bad": no data
    shown = np.where(nodata, np.nan, np.where(z > 0, z, norm.vmin)) if log else z
    im = ax.imshow(shown, origin="lower", aspect="auto", norm=norm, cmap=cmap, **imshow_kw)
    for i, j in zip(*np.nonzero(nodata)):  # hatched too, so that "no data" reads without colour
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", edgecolor="0.6", linewidth=0))
    ax.set_xticks(range(table.shape[1]), [f"{v:g}" for v in table.columns])
    ax.set_yticks(range(table.shape[0]), [f"{v:g}" for v in table.index])
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y))
    for (i, j), v in np.ndenumerate(z):
        if not np.isfinite(v):
            ax.text(j, i, "no data", ha="center", va="center", fontsize=7, color="k")
            continue
        rgba = cmap(norm(v)) if (v > 0 or not log) else cmap(0.0)
        ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=7, color=text_color(rgba))
    outlined = False
    if threshold is not None and min(z.shape) >= 2:
        finite = z[np.isfinite(z)]
        if finite.size and finite.min() < threshold <= finite.max():
            # a light halo under a dark dashed line: visible on dark and on light cells
            for color, lw, ls in (("w", 1.8, "-"), ("k", 0.8, "--")):
                ax.contour(
                    np.arange(z.shape[1]),
                    np.arange(z.shape[0]),
                    np.ma.masked_invalid(z),
                    levels=[threshold],
                    colors=color,
                    linewidths=lw,
                    linestyles=ls,
                )
            outlined = True
    label = VALUE_LABELS.get(value, value.replace("_", " "))
    if type(norm).__name__ == "LogNorm":
        label += " (log scale)"
    if outlined:
        label += f"\ndashed: {threshold:g} (chattering threshold)"
    cbar = ax.figure.colorbar(im, ax=ax, label=label)
    if outlined:
        cbar.ax.axhline(threshold, color="k", lw=1.0, ls="--")
    return im


def write_sweep_heatmaps(
    summary: pd.DataFrame,
    grid_keys: Sequence[str],
    out_dir: str | Path,
    value: str = "switches_mean",
    threshold: float | None = None,
) -> list[Path]:
    """Write one PNG per facet (e.g. per sample period) under ``out_dir``; return the paths.

    ``threshold`` is outlined on each map (:func:`plot_sweep_heatmap`): pass the sweep's
    ``chattering_threshold`` with ``value="switches_mean"``.
    """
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
        plot_sweep_heatmap(sel, x, y, value=value, ax=ax, threshold=threshold)
        title = ", ".join(_facet_text(f, v) for f, v in zip(facets, combo))
        ax.set_title(VALUE_LABELS.get(value, value.replace("_", " ")) + (f" ({title})" if title else ""), pad=14)
        name = "heatmap_" + value + "".join(f"_{f.replace('.', '-')}{v:g}" for f, v in zip(facets, combo)) + ".png"
        fig.tight_layout()
        fig.savefig(out_dir / name, dpi=100)
        plt.close(fig)
        paths.append(out_dir / name)
    return paths
