r"""Pictures of serial manipulators: a configuration, snapshots of a motion, an animation.

The links are drawn as the polyline through the origins of the chain's frames
(:meth:`~dqhybrid.robots.SerialManipulator.chain_poses`: base, every link
frame, end effector), frames as three axis segments coloured x red, y green,
z blue. Functions take ``ax=None`` (a new 3D figure is made) and return a
``dict`` of the artists they drew, keyed by role. A trajectory is either a
plain ``(T, n)`` array of joint values or any object with ``.theta (T, n)``
and optionally ``.t (T,)`` and ``.desired_pose (8,)`` (a manipulator-control
result). Poses use the reference-frame translation; see
``docs/conventions.md``.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import as_matrix
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq

if TYPE_CHECKING:
    from dqhybrid.robots import SerialManipulator

__all__ = [
    "plot_manipulator",
    "plot_manipulator_snapshots",
    "animate_manipulator",
    "ManipulatorAnimation",
    "tidy_3d_axes",
    "MAX_3D_TICKS",
]

#: Light red of the start configuration (as in the paper's snapshot figure).
START_COLOR = "#f08080"
_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


def _check_robot(robot: SerialManipulator) -> None:
    for attr in ("chain_poses", "fkm", "n_joints"):
        if not hasattr(robot, attr):
            raise TypeError(
                f"Expected robot to be a dqhybrid.robots.SerialManipulator, got {type(robot).__name__} without .{attr}"
            )


def _axes3d(ax: Any) -> tuple[Any, bool]:
    from matplotlib.axes import Axes

    if ax is None:
        import matplotlib.pyplot as plt  # pyplot only when we must make a figure

        fig = plt.figure()
        return fig.add_subplot(projection="3d"), True
    if not isinstance(ax, Axes):
        raise TypeError(f"Expected ax to be a matplotlib Axes or None, got {type(ax).__name__}")
    if getattr(ax, "name", "") != "3d":
        raise ValueError(
            f"Expected ax to be a 3D Axes (projection='3d') or None, got a {getattr(ax, 'name', '?')!r} Axes"
        )
    return ax, False


def _trajectory(
    robot: SerialManipulator, thetas: RealArrayLike, times: RealArrayLike | None, desired_pose: RealArrayLike | None
) -> Any:
    """Unpack ``thetas`` (array or result object) into ``(theta (T, n), t (T,) | None, x_d (8,) | None)``."""
    if hasattr(thetas, "theta"):
        if times is None:
            times = getattr(thetas, "t", None)
        if desired_pose is None:
            desired_pose = getattr(thetas, "desired_pose", None)
        thetas = thetas.theta
    theta = robot.check_joints(thetas, "thetas")
    if theta.ndim != 2 or theta.shape[0] == 0:
        raise ValueError(f"Expected thetas to have shape (T, {robot.n_joints}) with T >= 1, got {theta.shape}")
    if times is not None:
        times = np.asarray(times, dtype=np.float64)
        if times.shape != (theta.shape[0],):
            raise ValueError(f"Expected times to have shape ({theta.shape[0]},), got {times.shape}")
    return theta, times, _desired(desired_pose)


def _desired(desired_pose: RealArrayLike | None) -> Any:
    if desired_pose is None:
        return None
    x = as_dq(desired_pose, "desired_pose")
    if x.shape != (8,):
        raise ValueError(f"Expected desired_pose to have shape (8,), got {x.shape}")
    check_unit_dq(x, "desired_pose")
    return x


def _moving_desired(desired_pose: RealArrayLike | None) -> NDArray[np.float64] | None:
    """``desired_pose`` of shape ``(T, 8)`` (a moving reference, one pose per sample), checked; else None."""
    if desired_pose is None or np.ndim(desired_pose) != 2:
        return None
    moving = as_dq(desired_pose, "desired_pose")
    check_unit_dq(moving, "desired_pose")
    return moving


def _reach(robot: SerialManipulator) -> float:
    """A length scale of the robot: the sum of its link offsets and lengths (at least 0.1)."""
    base_eff = np.linalg.norm(as_matrix(robot.effector)[:3, 3])
    return max(0.1, float(np.sum(np.abs(robot.a)) + np.sum(np.abs(robot.d)) + base_eff))


def _frame_segments(x: Any, scale: float) -> Any:
    """Three segments ``(3, 2, 3)`` (axis, end, xyz) of the frame of unit dual quaternion ``x``."""
    m = as_matrix(x)
    origin = m[:3, 3]
    return np.stack([np.stack([origin, origin + scale * m[:3, k]]) for k in range(3)])


def _draw_frame(
    ax: Any,
    x: Any,
    scale: float,
    *,
    linestyle: str = "-",
    alpha: float = 1.0,
    linewidth: float = 1.5,
    label: str | None = None,
) -> Any:
    lines = []
    for k, seg in enumerate(_frame_segments(x, scale)):
        (line,) = ax.plot(
            seg[:, 0],
            seg[:, 1],
            seg[:, 2],
            color=_AXIS_COLORS[k],
            linestyle=linestyle,
            alpha=alpha,
            linewidth=linewidth,
            label=label if k == 0 else None,
        )
        lines.append(line)
    return lines


def _set_frame(lines: Any, x: Any, scale: float) -> None:
    for line, seg in zip(lines, _frame_segments(x, scale)):
        line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])


def _set_limits(ax: Any, points: Any) -> None:
    pts = np.asarray(points).reshape(-1, 3)
    lo, hi = pts.min(0), pts.max(0)
    center = 0.5 * (lo + hi)
    half = max(0.5 * float(np.max(hi - lo)), 1e-3) * 1.1
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1, 1, 1))
    tidy_3d_axes(ax)


#: At most this many ticks per axis of a 3-D view (more collide in the small panels of a snapshot figure).
MAX_3D_TICKS = 4


def tidy_3d_axes(ax: Any, unit: str = "m") -> None:
    """Label a 3-D Axes ``x (m)``, ``y (m)``, ``z (m)`` with at most :data:`MAX_3D_TICKS` short ticks per axis.

    Ticks use a plain formatter (no offset, no scientific notation) with as few decimals as the
    tick step needs, small labels and pads, so that tick labels do not run into each other or
    into the axis labels.
    """
    from matplotlib.ticker import MaxNLocator, StrMethodFormatter

    for name, axis in (("x", ax.xaxis), ("y", ax.yaxis), ("z", ax.zaxis)):
        axis.set_major_locator(MaxNLocator(nbins=MAX_3D_TICKS - 1, steps=[1, 2, 2.5, 5, 10], min_n_ticks=2))
        lo, hi = sorted(getattr(ax, f"get_{name}lim")())
        ticks = [t for t in axis.get_major_locator().tick_values(lo, hi) if lo - 1e-12 <= t <= hi + 1e-12]
        step = min((b - a for a, b in zip(ticks, ticks[1:])), default=1.0)
        decimals = max(0, min(4, -int(np.floor(np.log10(step) + 1e-9)))) if step > 0 else 1
        axis.set_major_formatter(StrMethodFormatter(f"{{x:.{decimals}f}}"))
        getattr(ax, f"set_{name}label")(f"{name} ({unit})", labelpad=2, fontsize=8)
    ax.tick_params(labelsize=6, pad=0)
    ax.set_box_aspect(ax.get_box_aspect(), zoom=0.8)  # room inside the panel for the z label


def _check_frames(frames: Any) -> Any:
    if frames not in (True, False, "ends", "all", "effector"):
        raise ValueError(f"Expected frames to be True, False, 'effector', 'ends' or 'all', got {frames!r}")
    return {True: "ends", False: "none"}.get(frames, frames)


def _frame_indices(frames: bool | str, n_poses: int) -> Any:
    mode = _check_frames(frames)
    return {
        "none": [],
        "effector": [n_poses - 1],
        "ends": [0, n_poses - 1],
        "all": list(range(n_poses)),
    }[mode]


def plot_manipulator(
    robot: SerialManipulator,
    theta: RealArrayLike,
    ax: Any = None,
    *,
    frames: bool | str = True,
    frame_scale: float | None = None,
    desired_pose: RealArrayLike | None = None,
    color: str = "0.25",
    alpha: float = 1.0,
    linewidth: float = 3.0,
    label: str | None = None,
) -> dict[str, Any]:
    """Draw one configuration: links, joints and frames in 3D.

    Parameters
    ----------
    robot : dqhybrid.robots.SerialManipulator
    theta : array_like, shape (n,)
        Joint values.
    ax : matplotlib 3D Axes, optional
        Drawn into; a new figure (with equal axis scales fitted to the robot)
        when ``None``.
    frames : {True, False, "effector", "ends", "all"}, keyword-only
        Which frames to draw: ``True``/``"ends"`` the base and the end
        effector, ``"all"`` every link frame too.
    frame_scale : float, optional
        Length of the frame axes (m); default a tenth of the robot's reach.
    desired_pose : array_like, shape (8,), optional
        A unit dual quaternion drawn as a dashed frame.
    color, alpha, linewidth, label
        Style of the links.

    Returns
    -------
    dict
        ``"links"`` (Line3D), ``"joints"`` (Line3D of markers), ``"frames"``
        (list of Line3D, three per frame) and ``"desired"`` (list, empty
        without ``desired_pose``).
    """
    _check_robot(robot)
    theta = robot.check_joints(theta)
    if theta.shape != (robot.n_joints,):
        raise ValueError(f"Expected theta to have shape ({robot.n_joints},), got {theta.shape}")
    indices = _frame_indices(frames, robot.n_joints + 2)
    x_d = _desired(desired_pose)
    scale = _scale(robot, frame_scale)
    ax, new = _axes3d(ax)
    poses = robot.chain_poses(theta)
    pts = as_matrix(poses)[:, :3, 3]
    (links,) = ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color, alpha=alpha, linewidth=linewidth, label=label)
    (joints,) = ax.plot(
        pts[1:-1, 0],
        pts[1:-1, 1],
        pts[1:-1, 2],
        linestyle="",
        marker="o",
        markersize=4,
        color=color,
        alpha=alpha,
    )
    frame_lines = []
    for i in indices:
        frame_lines.extend(_draw_frame(ax, poses[i], scale, alpha=alpha))
    desired = _draw_frame(ax, x_d, scale, linestyle="--", linewidth=2.0) if x_d is not None else []
    if new:
        extra = [as_matrix(x_d)[:3, 3]] if x_d is not None else []
        _set_limits(ax, np.vstack([pts, *extra]))
    return {"links": links, "joints": joints, "frames": frame_lines, "desired": desired}


def _scale(robot: SerialManipulator, frame_scale: float | None) -> float:
    if frame_scale is None:
        return 0.1 * _reach(robot)
    if isinstance(frame_scale, bool) or not isinstance(frame_scale, numbers.Real) or not frame_scale > 0:
        raise ValueError(f"Expected frame_scale to be a positive number, got {frame_scale!r}")
    return float(frame_scale)


def _snapshot_indices(n_steps: int, n_snapshots: int) -> NDArray[np.intp]:
    if isinstance(n_snapshots, bool) or not isinstance(n_snapshots, numbers.Integral) or n_snapshots < 1:
        raise ValueError(f"Expected n_snapshots to be a positive int, got {n_snapshots!r}")
    return np.unique(np.linspace(0, n_steps - 1, min(int(n_snapshots), n_steps)).round().astype(int))


def plot_manipulator_snapshots(
    robot: SerialManipulator,
    thetas: RealArrayLike,
    ax: Any = None,
    *,
    n_snapshots: int = 5,
    desired_pose: RealArrayLike | None = None,
    frames: bool | str = "effector",
    frame_scale: float | None = None,
    color: str = "0.25",
    start_color: str = START_COLOR,
    path: Any = True,
) -> dict[str, Any]:
    """Draw a motion as overlaid configurations, the start one shaded light red.

    Parameters
    ----------
    robot : dqhybrid.robots.SerialManipulator
    thetas : array_like, shape (T, n), or a result with ``.theta``
        Joint trajectory, time first. A result's ``.desired_pose`` is used when
        ``desired_pose`` is not given.
    ax : matplotlib 3D Axes, optional
    n_snapshots : int, keyword-only
        Configurations drawn, evenly spaced in the sample index, first and last
        included (fewer when ``T`` is smaller).
    desired_pose : array_like, shape (8,) or (T, 8), optional
        Drawn as a dashed frame. A moving reference (one pose per sample) is drawn at each
        snapshot's sample (fading as the snapshots do, the last one bold) with its path dotted.
    frames : see :func:`plot_manipulator`
        Frames drawn on each snapshot (default: the end effector's).
    color : matplotlib color
        The final configuration's colour; intermediate ones fade towards it.
    start_color : matplotlib color
        The shaded start configuration (light red).
    path : bool
        Also draw the end effector's path over every sample.

    Returns
    -------
    dict
        ``"snapshots"``: list of :func:`plot_manipulator` dicts, first to last;
        ``"path"``: Line3D or ``None``; ``"desired"``: list of Line3D.
    """
    _check_robot(robot)
    moving = _moving_desired(desired_pose)
    theta, _, x_d = _trajectory(robot, thetas, None, desired_pose if moving is None else moving[-1])
    if moving is not None and moving.shape[0] != theta.shape[0]:
        raise ValueError(f"Expected one desired pose per sample ({theta.shape[0]}), got {moving.shape[0]}")
    idx = _snapshot_indices(theta.shape[0], n_snapshots)
    _check_frames(frames)
    scale = _scale(robot, frame_scale)
    ax, new = _axes3d(ax)
    snapshots = []
    for rank, k in enumerate(idx):
        if rank == 0:
            style: dict[str, Any] = {"color": start_color, "alpha": 0.6, "label": "start"}
        elif rank == len(idx) - 1:
            style = {"color": color, "alpha": 1.0, "label": "end"}
        else:
            style = {"color": color, "alpha": 0.2 + 0.5 * rank / max(len(idx) - 1, 1)}
        snapshots.append(plot_manipulator(robot, theta[k], ax, frames=frames, frame_scale=scale, **style))
    path_line = None
    pts = as_matrix(robot.chain_poses(theta[idx]))[..., :3, 3].reshape(-1, 3)
    if path:
        ee = as_matrix(robot.fkm(theta))[:, :3, 3]
        (path_line,) = ax.plot(
            ee[:, 0], ee[:, 1], ee[:, 2], color="tab:purple", linewidth=1.0, label="end-effector path"
        )
        pts = np.vstack([pts, ee])
    desired = []
    if moving is not None:  # the desired frame at each snapshot's sample, and its path over every sample
        for rank, k in enumerate(idx[:-1]):
            alpha = 0.2 + 0.5 * rank / max(len(idx) - 1, 1)
            desired += _draw_frame(ax, moving[k], scale, linestyle="--", linewidth=1.0, alpha=alpha)
        goal = as_matrix(moving)[:, :3, 3]
        desired += ax.plot(
            goal[:, 0], goal[:, 1], goal[:, 2], color="0.5", linestyle=":", linewidth=1.0, label="desired path"
        )
        pts = np.vstack([pts, goal])
    if x_d is not None:
        label = "desired" if moving is None else "desired (at the end)"
        desired += _draw_frame(ax, x_d, scale, linestyle="--", linewidth=2.0, label=label)
        pts = np.vstack([pts, as_matrix(x_d)[:3, 3]])
    if new:
        _set_limits(ax, pts)
    return {"snapshots": snapshots, "path": path_line, "desired": desired}


def inline_html(path: Path, width: int = 360) -> str:
    """An HTML element that shows the GIF or MP4 at ``path`` inline, its bytes embedded (base64).

    Notebooks (Jupyter, mkdocs-jupyter) display an object through its ``_repr_html_``; the
    animation and render results return this, so that a cell ending in one shows the
    video without importing IPython.
    """
    import base64

    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    if Path(path).suffix.lower() == ".mp4":
        return f'<video src="data:video/mp4;base64,{data}" width="{int(width)}" controls loop autoplay muted></video>'
    return f'<img src="data:image/gif;base64,{data}" width="{int(width)}">'


@dataclass(frozen=True)
class ManipulatorAnimation:
    """What :func:`animate_manipulator` wrote: ``path``, ``n_frames``, ``fps`` and the sample ``indices`` shown.

    In a notebook, a cell that ends in one shows the animation inline (``_repr_html_``).
    """

    path: Path
    n_frames: int
    fps: int
    indices: NDArray[np.intp]

    def _repr_html_(self) -> str:
        return inline_html(self.path)


def _writer(path: Any, fps: int) -> Any:
    from matplotlib import animation

    suffix = path.suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise RuntimeError(
                f"Cannot write {str(path)!r}: MP4 needs ffmpeg, which was not found on PATH "
                "(install ffmpeg, or write a .gif, which needs only Pillow)"
            )
        return animation.FFMpegWriter(fps=fps)
    raise ValueError(f"Expected path to end in '.gif' or '.mp4', got {str(path)!r}")


def animate_manipulator(
    robot: SerialManipulator,
    thetas: RealArrayLike,
    path: Any,
    *,
    times: RealArrayLike | None = None,
    desired_pose: RealArrayLike | None = None,
    fps: int = 20,
    max_frames: int = 200,
    frame_scale: float | None = None,
    dpi: float = 80,
    figsize: tuple[float, float] = (5.0, 5.0),
    title: str | None = None,
) -> ManipulatorAnimation:
    """Write an animation of a joint trajectory: GIF (Pillow) or MP4 (ffmpeg).

    Each frame shows the links, the end-effector frame (solid) and the desired
    frame (dashed) and the time. Runs headless: the figure is drawn with the
    Agg canvas, never through pyplot.

    Parameters
    ----------
    robot : dqhybrid.robots.SerialManipulator
    thetas : array_like, shape (T, n), or a result with ``.theta``
        Joint trajectory, time first; a result's ``.t`` and ``.desired_pose``
        are used when ``times`` / ``desired_pose`` are not given.
    path : str or os.PathLike
        Ends in ``.gif`` or ``.mp4``; parent folders are created.
    times : array_like, shape (T,), optional
        Sample times (s) written on each frame (else the sample index).
    desired_pose : array_like, shape (8,) or (T, 8), optional
        The desired frame, fixed or one pose per sample (a moving reference).
    fps : float, keyword-only
        Frames per second of the file.
    max_frames : int
        At most this many frames, samples evenly spaced (first and last kept).
    frame_scale : float, optional
        Frame axis length (m).
    dpi, figsize, title
        Figure settings.

    Returns
    -------
    ManipulatorAnimation
        ``path``, ``n_frames`` (frames written), ``fps`` and the sample
        ``indices`` shown.

    Raises
    ------
    ValueError
        For a suffix other than ``.gif``/``.mp4`` or bad arguments.
    RuntimeError
        For ``.mp4`` when ffmpeg is not available.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    _check_robot(robot)
    moving = _moving_desired(desired_pose)  # a desired frame that moves: one pose per sample
    theta, times, x_d = _trajectory(robot, thetas, times, desired_pose if moving is None else moving[0])
    if moving is not None and moving.shape[0] != theta.shape[0]:
        raise ValueError(f"Expected one desired pose per sample ({theta.shape[0]}), got {moving.shape[0]}")
    if isinstance(fps, bool) or not isinstance(fps, numbers.Real) or not fps > 0:
        raise ValueError(f"Expected fps to be a positive number, got {fps!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, numbers.Integral) or max_frames < 1:
        raise ValueError(f"Expected max_frames to be a positive int, got {max_frames!r}")
    path = Path(path)
    writer = _writer(path, fps)
    scale = _scale(robot, frame_scale)
    idx = _snapshot_indices(theta.shape[0], max_frames)

    poses = robot.chain_poses(theta[idx])  # (F, n + 2, 8)
    pts = as_matrix(poses)[..., :3, 3]  # (F, n + 2, 3)

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    limit_pts = [pts.reshape(-1, 3)]
    if x_d is not None:
        limit_pts.append(as_matrix(x_d)[:3, 3][None] if moving is None else as_matrix(moving[idx])[:, :3, 3])
    _set_limits(ax, np.vstack(limit_pts))
    (links,) = ax.plot(*pts[0].T, color="0.25", linewidth=3.0)
    (joints,) = ax.plot(*pts[0, 1:-1].T, linestyle="", marker="o", markersize=4, color="0.25")
    ax.plot(*pts[0].T, color=START_COLOR, linewidth=2.0, alpha=0.6)  # the start, shaded
    effector = _draw_frame(ax, poses[0, -1], scale, label="end effector")
    desired = None
    if x_d is not None:
        desired = _draw_frame(ax, x_d, scale, linestyle="--", linewidth=2.0, label="desired")
    text = ax.text2D(0.02, 0.95, "", transform=ax.transAxes)
    if title is not None:
        ax.set_title(str(title))
    elif getattr(robot, "name", None):
        ax.set_title(robot.name)

    path.parent.mkdir(parents=True, exist_ok=True)
    with writer.saving(fig, str(path), dpi):
        for f, k in enumerate(idx):
            links.set_data_3d(*pts[f].T)
            joints.set_data_3d(*pts[f, 1:-1].T)
            _set_frame(effector, poses[f, -1], scale)
            if moving is not None and desired is not None:
                _set_frame(desired, moving[k], scale)
            # The label always changes, so no two frames are identical (GIF
            # writers may merge identical consecutive frames).
            text.set_text(f"t = {times[k]:.3f} s" if times is not None else f"sample {k}")
            writer.grab_frame()
    return ManipulatorAnimation(path=path, n_frames=len(idx), fps=float(fps), indices=idx)
