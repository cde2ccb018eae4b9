r"""Videos of the torque-level Panda rendered by MuJoCo, with a matplotlib fallback where there is no GL.

:func:`render_mujoco` draws the arm of :func:`dqhybrid.robots.mujoco_model` (the
shipped URDF's cylinders) at the joint positions ``q`` of each state of a
:class:`~dqhybrid.robots.ManipulatorDynamics` run (``x = [q, q_dot]``, or plain
``q``) with MuJoCo's off-screen renderer (:class:`mujoco.Renderer`), from one fixed
free camera, with the desired frame ``x_d`` as three arrows and the flange frame
(``panda_link8``) as three thinner capsules, coloured x red, y green, z blue, and
writes a GIF (Pillow) or an MP4 (ffmpeg) with the writers of
:func:`dqhybrid.plots.manipulator.animate_manipulator`.

MuJoCo needs an OpenGL context. Its backend is read from ``MUJOCO_GL`` once, when
``mujoco`` is first imported; a failed context creation can leave MuJoCo unable to
try again in the same process, so the backends are probed in a child process
first (:func:`mujoco_gl_backend`: ``MUJOCO_GL`` if set, else ``egl``, ``osmesa``
and, with a display, ``glfw``), and ``MUJOCO_GL`` is set to the first that works
when ``mujoco`` is not imported yet. Where none works, or MuJoCo fails anyway,
``renderer="auto"`` draws the kinematic skeleton with
:func:`~dqhybrid.plots.manipulator.animate_manipulator` instead and says why in
:attr:`RenderResult.reason`. Poses are unit dual quaternions ``[w, x, y, z, w',
x', y', z']`` with the reference-frame translation; see ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
import importlib
import numbers
import os
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import as_matrix
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq

__all__ = ["render_mujoco", "RenderResult", "mujoco_gl_backend"]

#: The number of joints of the Panda: a state is ``[q (7), q_dot (7)]``.
_N = 7
_SUFFIXES = (".gif", ".mp4")
_RENDERERS = ("auto", "mujoco", "matplotlib")
_AXIS_RGBA = ((0.9, 0.1, 0.1, 1.0), (0.1, 0.75, 0.1, 1.0), (0.1, 0.3, 0.95, 1.0))
#: Backends tried, in order, when ``MUJOCO_GL`` is unset (``glfw`` only with a display).
_CANDIDATES = ("egl", "osmesa", "glfw")
_DISABLED = ("disable", "disabled", "off", "false", "0")
#: What each backend needs (on Debian), named in the reason when it fails.
_NEEDS = {
    "egl": "needs libEGL and a Mesa or GPU driver: Debian's libegl1 and libgl1-mesa-dri",
    "osmesa": "needs libOSMesa: Debian's libosmesa6",
    "glfw": "needs a display",
}
#: Set when a MuJoCo GL context failed in this process: MuJoCo may abort on a second try.
_FAILED_IN_PROCESS: list[str] = []

_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string("<mujoco/>")
r = mujoco.Renderer(m, 16, 16)
r.update_scene(mujoco.MjData(m))
r.render()
r.close()
print("ok")
"""


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_mujoco` wrote.

    ``path`` (the file), ``renderer`` (``"mujoco"`` or ``"matplotlib"``), ``reason``
    (why it fell back to matplotlib; empty when MuJoCo rendered), ``n_frames`` and ``fps``.
    """

    path: Path
    renderer: str
    reason: str
    n_frames: int = 0
    fps: int = 0

    def _repr_html_(self) -> str:
        """The video inline, in a notebook (see :func:`dqhybrid.plots.manipulator.inline_html`)."""
        from dqhybrid.plots.manipulator import inline_html

        return inline_html(self.path)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text[:200]}"


@functools.cache
def _probe(backend: str) -> str:
    """Empty if MuJoCo renders with ``MUJOCO_GL=backend`` in a child process, else why not."""
    env = {**os.environ, "MUJOCO_GL": backend}
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=60, check=False
        )
    except (OSError, subprocess.SubprocessError) as exc:
        return f"MUJOCO_GL={backend}: the probe did not run ({_one_line(exc)})"
    if done.returncode == 0 and done.stdout.strip().endswith("ok"):
        return ""
    lines = [line.strip() for line in done.stderr.splitlines() if line.strip() and "warn" not in line.lower()]
    last = lines[-1][:200] if lines else f"exit status {done.returncode}"
    needs = f" ({_NEEDS[backend]})" if backend in _NEEDS else ""
    return f"MUJOCO_GL={backend}: {last}{needs}"


def mujoco_gl_backend() -> tuple[str | None, str]:
    """The OpenGL backend MuJoCo renders with here: ``(backend, "")``, or ``(None, why not)``.

    ``MUJOCO_GL`` when it is set (only that one is tried), else the first of ``egl``,
    ``osmesa`` and (with ``DISPLAY`` or ``WAYLAND_DISPLAY`` set) ``glfw`` with which a
    child process renders a frame. The answer is cached per process. ``egl`` on Mesa
    needs Debian's ``libegl1`` and ``libgl1-mesa-dri`` (software rendering: llvmpipe);
    ``osmesa`` needs ``libosmesa6``; ``glfw`` needs a display.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen in _DISABLED:
        return None, f"MUJOCO_GL={chosen}: rendering is disabled"
    if chosen:
        why = _probe(chosen)
        return (None, why) if why else (chosen, "")
    display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    reasons = []
    for backend in _CANDIDATES:
        if backend == "glfw" and not display:
            reasons.append("glfw: no DISPLAY")
            continue
        why = _probe(backend)
        if not why:
            return backend, ""
        reasons.append(why)
    return None, "no OpenGL backend for MuJoCo (" + "; ".join(reasons) + ")"


def _styled_model(robot: str, width: int, height: int) -> Any:
    """The robot's ``mujoco.MjModel`` with an off-screen buffer of at least ``width x height`` and brighter light."""
    from dqhybrid.robots.engines import mujoco_model, urdf_path

    model = mujoco_model(urdf_path(robot))
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.headlight.ambient[:] = 0.45
    model.vis.headlight.diffuse[:] = 0.65
    for i in range(model.ngeom):  # the links alternately white and grey
        model.geom_rgba[i] = (0.93, 0.93, 0.95, 1.0) if i % 2 == 0 else (0.55, 0.56, 0.6, 1.0)
    return model


def _mujoco_renderer(robot: str, width: int, height: int) -> tuple[Any, Any, str]:
    """``(mujoco.Renderer, model, "")``, or ``(None, None, why not)``; a missing GL context never crashes.

    Nothing imports ``mujoco`` before a child process has shown that a backend works: with a
    broken ``MUJOCO_GL`` (``osmesa`` without libOSMesa), importing it raises.
    """
    if _FAILED_IN_PROCESS:
        return None, None, f"an earlier MuJoCo GL context failed in this process ({_FAILED_IN_PROCESS[0]})"
    backend, why = mujoco_gl_backend()
    if backend is None:
        return None, None, why
    if "mujoco" not in sys.modules and not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = backend  # read by mujoco when it is first imported
    try:
        import mujoco
        from mujoco.rendering.classic import gl_context
    except Exception as exc:  # not installed, or its GL backend fails on import
        return (
            None,
            None,
            f"mujoco cannot be imported with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}: {_one_line(exc)}",
        )
    model = _styled_model(robot, width, height)
    loaded = getattr(gl_context, "_MUJOCO_GL", None)  # the backend mujoco was imported with
    cls = getattr(gl_context, "GLContext", None)
    swap = None
    if loaded is not None and loaded != backend:
        # mujoco was imported before with another backend, which does not render here: load the one that does.
        try:
            module = f"mujoco.{backend}" if backend in ("egl", "osmesa") else "mujoco.glfw"
            swap = importlib.import_module(module).GLContext
        except Exception as exc:  # ImportError, or PyOpenGL already bound to another platform
            return (
                None,
                None,
                (
                    f"mujoco was imported with MUJOCO_GL={loaded or '(unset)'}, which does not render here, "
                    f"and {backend} could not be loaded after it ({_one_line(exc)}); set MUJOCO_GL={backend} "
                    "before importing mujoco"
                ),
            )
    try:
        if swap is not None:
            gl_context.GLContext = swap
        try:
            return mujoco.Renderer(model, height=height, width=width), model, ""
        finally:
            if swap is not None:
                gl_context.GLContext = cls
    except Exception as exc:  # mujoco.FatalError, ValueError, RuntimeError, OSError, ...
        _FAILED_IN_PROCESS.append(_one_line(exc))
        return None, None, f"mujoco.Renderer failed with MUJOCO_GL={backend}: {_one_line(exc)}"


# --- validation ------------------------------------------------------------------------------------------


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"Expected {name} to be a positive int, got {value!r}")
    return int(value)


def _joints(states: RealArrayLike) -> NDArray[np.float64]:
    try:
        x = np.asarray(states, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"Expected states to be a real array of shape (K, 14) or (K, 7), got {type(states).__name__}"
        ) from None
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] not in (_N, 2 * _N):
        raise ValueError(f"Expected states to have shape (K, {2 * _N}) or (K, {_N}) with K >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"Expected states to be finite, got {int(np.sum(~np.isfinite(x)))} NaN/inf value(s)")
    return np.ascontiguousarray(x[:, :_N])


def _targets(x_d: RealArrayLike | None, n_states: int) -> NDArray[np.float64] | None:
    if x_d is None:
        return None
    x = as_dq(x_d, "x_d")
    if x.shape not in ((8,), (n_states, 8)):
        raise ValueError(f"Expected x_d to have shape (8,) or ({n_states}, 8) (one pose per state), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("Expected x_d to be finite, got NaN/inf value(s)")
    check_unit_dq(x, "x_d")
    return np.broadcast_to(x, (n_states, 8))


def _output(path: Any) -> Path:
    try:
        p = Path(path)
    except TypeError:
        raise ValueError(f"Expected path to be a str or os.PathLike ending in .gif or .mp4, got {path!r}") from None
    if p.suffix.lower() not in _SUFFIXES:
        raise ValueError(f"Expected path to end in '.gif' or '.mp4', got {str(p)!r}")
    parent = p.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"Cannot write {str(p)!r}: cannot make its folder ({_one_line(exc)})") from None
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"Cannot write {str(p)!r}: {str(parent)!r} is not a writable folder")
    if p.is_dir():
        raise ValueError(f"Cannot write {str(p)!r}: it is a folder")
    return p


def _final_path(path: Path) -> Path:
    """``path``, or the ``.gif`` next to it for an ``.mp4`` without ffmpeg (with a warning)."""
    from matplotlib import animation

    if path.suffix.lower() == ".mp4" and not animation.writers.is_available("ffmpeg"):
        gif = path.with_suffix(".gif")
        warnings.warn(f"ffmpeg was not found on PATH: writing {str(gif)!r} instead of {str(path)!r}", stacklevel=3)
        return gif
    return path


class _Atomic:
    """A temporary file next to ``path`` (same suffix), moved onto ``path`` by :meth:`commit`."""

    def __init__(self, path: Path) -> None:
        self.path = path
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
        os.close(fd)
        self.tmp = Path(name)

    def commit(self) -> None:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o666 & ~umask)
        os.replace(self.tmp, self.path)

    def discard(self) -> None:
        try:
            self.tmp.unlink()
        except FileNotFoundError:
            pass


# --- drawing ---------------------------------------------------------------------------------------------


def _add_geom(scene: Any, kind: int, rgba: Any, size: Any = (0.0, 0.0, 0.0), pos: Any = (0.0, 0.0, 0.0)) -> Any:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom,
        kind,
        np.asarray(size, dtype=np.float64),
        np.asarray(pos, dtype=np.float64),
        np.eye(3).ravel(),
        np.asarray(rgba, dtype=np.float32),
    )
    scene.ngeom += 1
    return geom


def _add_frame(
    scene: Any, matrix: NDArray[np.float64], length: float, width: float, *, arrows: bool, alpha: float
) -> None:
    """Three axes of the 4x4 pose ``matrix``: arrows (the target) or capsules (the flange)."""
    import mujoco

    kind = mujoco.mjtGeom.mjGEOM_ARROW if arrows else mujoco.mjtGeom.mjGEOM_CAPSULE
    origin = matrix[:3, 3]
    for k in range(3):
        geom = _add_geom(scene, kind, (*_AXIS_RGBA[k][:3], alpha))
        if geom is not None:
            mujoco.mjv_connector(geom, kind, width, origin, origin + length * matrix[:3, k])


def _camera(positions: NDArray[np.float64]) -> Any:
    """A fixed free camera looking at the arm's workspace from the front left, slightly above."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    pts = np.vstack([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]], positions])  # the base and the arm's height
    lo, hi = pts.min(0), pts.max(0)
    cam.lookat[:] = 0.5 * (lo + hi)
    cam.distance = max(1.2, 1.6 * float(np.max(hi - lo)))
    cam.azimuth = 145.0
    cam.elevation = -20.0
    return cam


def _render_frames(
    renderer: Any, model: Any, q: NDArray[np.float64], targets: NDArray[np.float64] | None
) -> list[NDArray[np.uint8]]:
    import mujoco

    from dqhybrid.robots.engines import FLANGE_FRAME

    data = mujoco.MjData(model)
    flange = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, FLANGE_FRAME)
    flange_pos = np.empty((q.shape[0], 3))
    flange_mat = np.empty((q.shape[0], 4, 4))
    for f, qf in enumerate(q):
        data.qpos[:] = qf
        mujoco.mj_kinematics(model, data)
        flange_mat[f] = np.eye(4)
        flange_mat[f, :3, :3] = data.xmat[flange].reshape(3, 3)
        flange_mat[f, :3, 3] = data.xpos[flange]
        flange_pos[f] = data.xpos[flange]
    target_mat = as_matrix(targets) if targets is not None else None
    extra = [flange_pos] if target_mat is None else [flange_pos, target_mat[:, :3, 3]]
    cam = _camera(np.vstack(extra))
    frames = []
    for f, qf in enumerate(q):
        data.qpos[:] = qf
        mujoco.mj_kinematics(model, data)
        renderer.update_scene(data, camera=cam)
        scene = renderer.scene
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_PLANE, (0.82, 0.84, 0.86, 1.0), size=(0.9, 0.9, 0.05))
        _add_frame(scene, flange_mat[f], 0.12, 0.008, arrows=False, alpha=1.0)
        if target_mat is not None:
            _add_frame(scene, target_mat[f], 0.2, 0.016, arrows=True, alpha=1.0)
            _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (0.95, 0.75, 0.1, 1.0), (0.022,) * 3, target_mat[f, :3, 3])
        frames.append(renderer.render().copy())
    return frames


def _write_images(frames: list[NDArray[np.uint8]], path: Path, fps: int, labels: list[str]) -> None:
    """Write RGB images ``(H, W, 3)`` with :func:`~dqhybrid.plots.manipulator.animate_manipulator`'s writers."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from dqhybrid.plots.manipulator import _writer

    height, width = frames[0].shape[:2]
    dpi = 100.0
    fig = Figure(figsize=((width + 0.01) / dpi, (height + 0.01) / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    image = fig.figimage(frames[0], origin="upper")
    # The label always changes, so no two frames are identical (GIF writers may merge identical frames).
    text = fig.text(0.02, 0.97, "", va="top", fontsize=7, color="0.85")
    writer = _writer(path, fps)
    with writer.saving(fig, str(path), dpi):
        for frame, label in zip(frames, labels):
            image.set_data(frame)
            text.set_text(label)
            writer.grab_frame()


def _labels(kept: NDArray[np.intp], times: RealArrayLike | None, n: int, title: str | None) -> list[str]:
    """The text of each kept frame: the title, then its time (or its index without ``times``)."""
    if times is None:
        stamps = [f"sample {k}" for k in kept]
    else:
        t = np.asarray(times, dtype=np.float64)
        if t.shape != (n,) or not np.all(np.isfinite(t)):
            raise ValueError(f"Expected times to be {n} finite numbers (one per state), got shape {t.shape}")
        stamps = [f"t = {t[k]:.2f} s" for k in kept]
    return [stamp if not title else f"{' '.join(str(title).split())}   {stamp}" for stamp in stamps]


def render_mujoco(
    states: RealArrayLike,
    path: Any,
    *,
    x_d: RealArrayLike | None = None,
    fps: int = 30,
    every: int = 1,
    width: int = 480,
    height: int = 360,
    robot: str = "franka_panda",
    renderer: str = "auto",
    times: RealArrayLike | None = None,
    title: str | None = None,
) -> RenderResult:
    """Render a run of the torque-level Panda with MuJoCo to a GIF or MP4 (matplotlib where there is no GL).

    Parameters
    ----------
    states : array_like, shape (K, 14) or (K, 7)
        States ``[q, q_dot]`` of :class:`~dqhybrid.robots.ManipulatorDynamics` (or the
        joint positions ``q`` alone, rad), time first; ``q`` of each kept state is drawn.
    path : str or os.PathLike
        Ends in ``.gif`` (Pillow) or ``.mp4`` (ffmpeg; without ffmpeg the ``.gif``
        next to it is written instead, with a warning). Missing folders are made;
        the file is written to a temporary file in the same folder and moved into
        place, so a failure leaves no half-written file.
    x_d : array_like, shape (8,) or (K, 8), optional, keyword-only
        The desired pose (a unit dual quaternion), fixed or one per state, drawn as
        three arrows (x red, y green, z blue) with a yellow ball at its origin; the
        flange frame is drawn as three thinner capsules.
    fps : int
        Frames per second of the file.
    every : int
        Keep every ``every``-th state (the first is always kept).
    width, height : int
        Frame size in pixels.
    robot : str
        A robot with a shipped URDF (:data:`dqhybrid.robots.URDF_MODELS`) and a
        kinematic model of the same name (:data:`dqhybrid.robots.ROBOTS`, for the fallback).
    times : array_like, shape (K,), optional, keyword-only
        The time of each state (s), written on its frame (``t = 1.25 s``); without it, the
        state's index (``sample 30``).
    title : str, optional
        Written on every frame before the time: the law or the run, for instance.
    renderer : {"auto", "mujoco", "matplotlib"}
        ``"auto"``: MuJoCo where a GL backend works (:func:`mujoco_gl_backend`), else
        the matplotlib skeleton; ``"mujoco"``: MuJoCo or a ``RuntimeError``;
        ``"matplotlib"``: the skeleton (:func:`~dqhybrid.plots.manipulator.animate_manipulator`).

    Returns
    -------
    RenderResult
        ``path`` written, ``renderer`` used, ``reason`` it fell back (empty when
        MuJoCo rendered), ``n_frames`` and ``fps``.

    Raises
    ------
    ValueError
        One line, for states of the wrong shape or with NaN/inf, an ``x_d`` that is
        not unit dual quaternion(s) of shape (8,) or (K, 8), fps/every/width/height
        that are not positive ints, a suffix other than ``.gif``/``.mp4``, a folder
        that cannot be written, an unknown robot or renderer.
    RuntimeError
        ``renderer="mujoco"`` where MuJoCo cannot render.
    """
    from dqhybrid.robots import ROBOTS, URDF_MODELS

    q_all = _joints(states)
    targets_all = _targets(x_d, q_all.shape[0])
    fps = _positive_int(fps, "fps")
    every = _positive_int(every, "every")
    width = _positive_int(width, "width")
    height = _positive_int(height, "height")
    if renderer not in _RENDERERS:
        raise ValueError(f"Expected renderer to be one of {list(_RENDERERS)}, got {renderer!r}")
    if robot not in URDF_MODELS or robot not in ROBOTS:
        raise ValueError(
            f"Expected robot to be a robot with a shipped URDF model, one of {list(URDF_MODELS)}, got {robot!r}"
        )
    path = _final_path(_output(path))
    kept = np.arange(0, q_all.shape[0], every)
    q = q_all[kept]
    targets = None if targets_all is None else np.ascontiguousarray(targets_all[kept])
    labels = _labels(kept, times, q_all.shape[0], title)

    reason = "renderer='matplotlib' was asked for" if renderer == "matplotlib" else ""
    if renderer != "matplotlib":
        mj_renderer, model, reason = _mujoco_renderer(robot, width, height)
        if mj_renderer is not None:
            try:
                frames = _render_frames(mj_renderer, model, q, targets)
            except Exception as exc:  # a GL failure while drawing: fall back, never crash
                _FAILED_IN_PROCESS.append(_one_line(exc))
                reason = f"MuJoCo rendering failed: {_one_line(exc)}"
            else:
                out = _Atomic(path)
                try:
                    _write_images(frames, out.tmp, fps, labels)
                    out.commit()
                except BaseException:
                    out.discard()
                    raise
                return RenderResult(path=path, renderer="mujoco", reason="", n_frames=len(frames), fps=fps)
            finally:
                mj_renderer.close()
        if renderer == "mujoco":
            raise RuntimeError(f"MuJoCo cannot render here: {reason}")

    from dqhybrid.plots.manipulator import animate_manipulator

    out = _Atomic(path)
    try:
        anim = animate_manipulator(
            ROBOTS[robot](),
            q,
            out.tmp,
            desired_pose=targets,
            fps=fps,
            max_frames=q.shape[0],
            times=None if times is None else np.asarray(times, dtype=np.float64)[kept],
            dpi=100,
            figsize=((width + 0.01) / 100, (height + 0.01) / 100),
            title=f"{title}: {robot} (kinematic skeleton)" if title else f"{robot} (kinematic skeleton)",
        )
        out.commit()
    except BaseException:
        out.discard()
        raise
    return RenderResult(path=path, renderer="matplotlib", reason=reason, n_frames=anim.n_frames, fps=fps)
