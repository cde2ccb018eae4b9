r"""Plots of hybrid arcs in hybrid time (HyEQ's ``plotFlows``, ``plotJumps``, ``plotHybrid``).

Every function takes an optional ``ax`` (a new figure is made when it is
``None``), draws with matplotlib only, and returns a ``dict`` of the artists it
drew, keyed by role. Flows are drawn as lines *broken at every jump* (a line
never joins the two ends of a jump, so no false vertical segment appears),
and jumps as markers: filled at the point a jump leaves, hollow where it
lands. See ``docs/conventions.md``.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.hybrid.arc import HybridArc

__all__ = ["plot_flows", "plot_jumps", "plot_hybrid_arc", "plot_hybrid_time_domain"]


def _check_arc(arc: HybridArc) -> None:
    if not isinstance(arc, HybridArc):
        raise TypeError(f"Expected arc to be a dqhybrid.hybrid.HybridArc, got {type(arc).__name__}")


def _axes(ax: Any, three_d: bool = False) -> Any:
    from matplotlib.axes import Axes

    if ax is None:
        import matplotlib.pyplot as plt  # pyplot only when we must make a figure

        fig = plt.figure()
        return fig.add_subplot(projection="3d" if three_d else None)
    if not isinstance(ax, Axes):
        raise TypeError(f"Expected ax to be a matplotlib Axes or None, got {type(ax).__name__}")
    if three_d and getattr(ax, "name", "") != "3d":
        raise ValueError(
            "Expected ax to be a 3D Axes (projection='3d') or None, got a "
            f"{getattr(ax, 'name', type(ax).__name__)!r} Axes"
        )
    return ax


def _components(arc: HybridArc, components: Any) -> list[int]:
    n = arc.state_size
    if components is None:
        return list(range(n))
    if isinstance(components, numbers.Integral) and not isinstance(components, bool):
        components = [components]
    try:
        comps = [int(c) for c in components]
    except (TypeError, ValueError) as exc:
        raise TypeError(f"Expected components to be None, an int or a sequence of ints, got {components!r}") from exc
    for c in comps:
        if not 0 <= c < n:
            raise ValueError(f"Expected components in range(0, {n}) (the state size), got {c}")
    return comps


def _broken(arc: HybridArc, columns: Sequence[NDArray[np.float64]]) -> list[NDArray[np.float64]]:
    """Concatenate the flow intervals of ``columns`` with a NaN row between them."""
    pieces: list[NDArray[np.float64]] = []
    for start, stop in arc.flow_intervals:
        if pieces:
            pieces.append(np.full((1, len(columns)), np.nan))
        pieces.append(np.stack([col[start:stop] for col in columns], axis=1))
    data = np.concatenate(pieces, axis=0)
    return [data[:, i] for i in range(len(columns))]


def _label_if_empty(ax: Any, xlabel: str, ylabel: str, zlabel: str | None = None) -> None:
    if not ax.get_xlabel():
        ax.set_xlabel(xlabel)
    if not ax.get_ylabel():
        ax.set_ylabel(ylabel)
    if zlabel is not None and not ax.get_zlabel():
        ax.set_zlabel(zlabel)


def plot_flows(
    arc: HybridArc,
    ax: Any = None,
    components: Any = None,
    *,
    jump_markers: bool = True,
    labels: Sequence[str] | None = None,
    **line_kwargs: Any,
) -> dict[str, Any]:
    r"""Plot state components against ordinary time ``t`` (HyEQ's ``plotFlows``).

    Each component is one line broken at every jump (NaN between flow
    intervals), so no segment joins the two ends of a jump.

    Parameters
    ----------
    arc : HybridArc
        The arc, ``x`` of shape ``(N, n)``.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure when ``None``.
    components : int or sequence of int, optional
        Indices into the last axis of ``arc.x``; default all ``n``.
    jump_markers : bool, optional
        Mark the start (filled) and end (hollow) of each jump (default ``True``).
    labels : sequence of str, optional
        Legend labels, one per component; default ``x0, x1, ...``.
    **line_kwargs
        Passed to ``Axes.plot`` for the flow lines.

    Returns
    -------
    dict
        ``"flows"``: one ``Line2D`` per component; ``"jumps_from"``,
        ``"jumps_to"``: one marker ``Line2D`` per component (empty lists when
        ``jump_markers`` is false or the arc has no jumps).

    Raises
    ------
    TypeError, ValueError
        On a wrong ``arc``, ``ax``, ``components`` or ``labels``.
    """
    _check_arc(arc)
    ax = _axes(ax)
    comps = _components(arc, components)
    if labels is not None:
        labels = [str(s) for s in labels]
        if len(labels) != len(comps):
            raise ValueError(f"Expected {len(comps)} labels (one per component), got {len(labels)}")
    else:
        labels = [f"x{c}" for c in comps]
    out: dict[str, Any] = {"flows": [], "jumps_from": [], "jumps_to": []}
    k = arc.jump_indices
    for c, label in zip(comps, labels):
        t_b, x_b = _broken(arc, [arc.t, arc.x[:, c]])
        (line,) = ax.plot(t_b, x_b, label=label, **line_kwargs)
        out["flows"].append(line)
        if jump_markers and k.size:
            color = line.get_color()
            (pre,) = ax.plot(arc.t[k], arc.x[k, c], linestyle="none", marker="o", color=color, markersize=4)
            (post,) = ax.plot(
                arc.t[k + 1],
                arc.x[k + 1, c],
                linestyle="none",
                marker="o",
                markerfacecolor="none",
                color=color,
                markersize=4,
            )
            out["jumps_from"].append(pre)
            out["jumps_to"].append(post)
    _label_if_empty(ax, "t", "x")
    return out


def plot_jumps(
    arc: HybridArc, ax: Any = None, components: Any = None, *, jump_lines: bool = True, **line_kwargs: Any
) -> dict[str, Any]:
    r"""Plot state components against the jump count ``j`` (HyEQ's ``plotJumps``).

    A flow keeps ``j`` fixed, so it is drawn at abscissa ``j`` over the values
    it sweeps; a jump goes from ``(j, x_k)`` (filled marker) to
    ``(j + 1, x_{k+1})`` (hollow marker), optionally joined by a dashed line.

    Parameters
    ----------
    arc : HybridArc
        The arc.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure when ``None``.
    components : int or sequence of int, optional
        Indices into the last axis of ``arc.x``; default all.
    jump_lines : bool, optional
        Draw a dashed line for each jump (default ``True``).
    **line_kwargs
        Passed to ``Axes.plot`` for the flow lines.

    Returns
    -------
    dict
        ``"flows"``, ``"jumps_from"``, ``"jumps_to"``, ``"jump_lines"``: lists of
        ``Line2D``, one per component (the last three empty without jumps).
    """
    _check_arc(arc)
    ax = _axes(ax)
    comps = _components(arc, components)
    out: dict[str, Any] = {"flows": [], "jumps_from": [], "jumps_to": [], "jump_lines": []}
    k = arc.jump_indices
    j_float = arc.j.astype(np.float64)
    for c in comps:
        j_b, x_b = _broken(arc, [j_float, arc.x[:, c]])
        (line,) = ax.plot(j_b, x_b, label=f"x{c}", **line_kwargs)
        out["flows"].append(line)
        if k.size:
            color = line.get_color()
            (pre,) = ax.plot(j_float[k], arc.x[k, c], linestyle="none", marker="o", color=color, markersize=4)
            (post,) = ax.plot(
                j_float[k + 1],
                arc.x[k + 1, c],
                linestyle="none",
                marker="o",
                markerfacecolor="none",
                color=color,
                markersize=4,
            )
            out["jumps_from"].append(pre)
            out["jumps_to"].append(post)
            if jump_lines:
                jx = np.stack([j_float[k], j_float[k + 1], np.full(k.size, np.nan)], 1).ravel()
                jy = np.stack([arc.x[k, c], arc.x[k + 1, c], np.full(k.size, np.nan)], 1).ravel()
                (dash,) = ax.plot(jx, jy, linestyle="--", linewidth=0.8, color=color)
                out["jump_lines"].append(dash)
    _label_if_empty(ax, "j", "x")
    return out


def plot_hybrid_arc(
    arc: HybridArc, component: int = 0, ax: Any = None, *, jump_lines: bool = True, **line_kwargs: Any
) -> dict[str, Any]:
    r"""Plot one component over the hybrid time domain in 3D: ``(t, j, x)``.

    Parameters
    ----------
    arc : HybridArc
        The arc.
    component : int, optional
        Index into the last axis of ``arc.x`` (default 0).
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        A 3D axes (``projection="3d"``); a new figure when ``None``.
    jump_lines : bool, optional
        Draw each jump as a dashed line from ``(t, j, x_k)`` to
        ``(t, j + 1, x_{k+1})`` (default ``True``).
    **line_kwargs
        Passed to ``Axes3D.plot`` for the flow line.

    Returns
    -------
    dict
        ``"flows"``: ``[Line3D]`` (broken at jumps); ``"jumps_from"``,
        ``"jumps_to"``, ``"jump_lines"``: lists of ``Line3D`` (empty without
        jumps).

    Raises
    ------
    ValueError
        If ``ax`` is not a 3D axes or ``component`` is out of range.
    """
    _check_arc(arc)
    ax = _axes(ax, three_d=True)
    (c,) = _components(arc, component)
    j_float = arc.j.astype(np.float64)
    t_b, j_b, x_b = _broken(arc, [arc.t, j_float, arc.x[:, c]])
    (line,) = ax.plot(t_b, j_b, x_b, **line_kwargs)
    out = {"flows": [line], "jumps_from": [], "jumps_to": [], "jump_lines": []}
    k = arc.jump_indices
    if k.size:
        color = line.get_color()
        (pre,) = ax.plot(arc.t[k], j_float[k], arc.x[k, c], linestyle="none", marker="o", color=color, markersize=4)
        (post,) = ax.plot(
            arc.t[k + 1],
            j_float[k + 1],
            arc.x[k + 1, c],
            linestyle="none",
            marker="o",
            markerfacecolor="none",
            color=color,
            markersize=4,
        )
        out["jumps_from"].append(pre)
        out["jumps_to"].append(post)
        if jump_lines:
            gap = np.full(k.size, np.nan)
            jt = np.stack([arc.t[k], arc.t[k + 1], gap], 1).ravel()
            jj = np.stack([j_float[k], j_float[k + 1], gap], 1).ravel()
            jx = np.stack([arc.x[k, c], arc.x[k + 1, c], gap], 1).ravel()
            (dash,) = ax.plot(jt, jj, jx, linestyle="--", linewidth=0.8, color=color)
            out["jump_lines"].append(dash)
    _label_if_empty(ax, "t", "j", f"x{c}")
    return out


def plot_hybrid_time_domain(
    arc: HybridArc, ax: Any = None, *, jump_lines: bool = True, **line_kwargs: Any
) -> dict[str, Any]:
    r"""Plot the hybrid time domain :math:`E = \bigcup_j [t_j, t_{j+1}] \times \{j\}`.

    Each flow interval is a horizontal segment at height ``j`` with markers at
    its ends (a degenerate interval is a single marker); jumps are optionally
    joined by dotted vertical lines (a jump changes ``j`` at fixed ``t``).

    Parameters
    ----------
    arc : HybridArc
        The arc.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; a new figure when ``None``.
    jump_lines : bool, optional
        Draw a dotted line for each jump (default ``True``).
    **line_kwargs
        Passed to ``Axes.plot`` for the intervals.

    Returns
    -------
    dict
        ``"intervals"``: ``[Line2D]`` (one line, broken between intervals);
        ``"endpoints"``: ``[Line2D]`` markers at the interval ends;
        ``"jump_lines"``: ``[Line2D]`` or ``[]``.
    """
    _check_arc(arc)
    ax = _axes(ax)
    starts = np.array([a for a, _ in arc.flow_intervals])
    stops = np.array([b - 1 for _, b in arc.flow_intervals])
    gap = np.full(starts.size, np.nan)
    t_seg = np.stack([arc.t[starts], arc.t[stops], gap], 1).ravel()[:-1]
    j_seg = np.stack([arc.j[starts], arc.j[stops], gap], 1).ravel()[:-1].astype(np.float64)
    kwargs = {"linewidth": 2.0, **line_kwargs}
    (line,) = ax.plot(t_seg, j_seg, **kwargs)
    color = line.get_color()
    ends = np.union1d(starts, stops)
    (marks,) = ax.plot(
        arc.t[ends], arc.j[ends].astype(np.float64), linestyle="none", marker="o", color=color, markersize=4
    )
    out = {"intervals": [line], "endpoints": [marks], "jump_lines": []}
    k = arc.jump_indices
    if jump_lines and k.size:
        g = np.full(k.size, np.nan)
        jt = np.stack([arc.t[k], arc.t[k + 1], g], 1).ravel()
        jj = np.stack([arc.j[k], arc.j[k + 1], g], 1).ravel().astype(np.float64)
        (dots,) = ax.plot(jt, jj, linestyle=":", linewidth=0.8, color="0.5")
        out["jump_lines"].append(dots)
    _label_if_empty(ax, "t", "j")
    return out
