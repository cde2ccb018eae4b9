"""MuJoCo videos of the torque-level Panda: frames, the target frame's pixels, the matplotlib fallback, bad inputs.

The MuJoCo test renders only where a GL backend works here (:func:`mujoco_gl_backend`,
probed in a child process); the fallback is forced, so both paths run everywhere.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

from dqhybrid.plots import mujoco_render as mr  # noqa: E402
from dqhybrid.robots import NEUTRAL_POSTURES, franka_panda  # noqa: E402

SRC = Path(mr.__file__).resolve().parents[2]
Q0 = np.asarray(NEUTRAL_POSTURES["franka_panda"])


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def states():
    """20 states ``[q, q_dot]`` of a slow motion away from the neutral posture."""
    q = Q0 + np.linspace(0.0, 0.6, 20)[:, None] * np.array([1.0, 0.3, 0.0, -0.4, 0.0, 0.3, 0.0])
    return np.hstack([q, np.zeros_like(q)])


@pytest.fixture(scope="module")
def target():
    return franka_panda().fkm(Q0 + np.array([0.6, 0.3, 0.0, -0.3, 0.0, 0.2, 0.0]))


def _frames(path):
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB"), dtype=np.int16))
        return im.size, out


def _gl():
    backend, why = mr.mujoco_gl_backend()
    if backend is None:
        pytest.skip(f"no OpenGL backend for MuJoCo on this machine: {why}")
    return backend


def test_mujoco_renders_the_kept_frames_and_the_target_frame_shows(states, target, tmp_path):
    _gl()
    with_target = mr.render_mujoco(
        states, tmp_path / "a.gif", x_d=target, every=2, width=160, height=120, renderer="mujoco"
    )
    without = mr.render_mujoco(states, tmp_path / "b.gif", every=2, width=160, height=120, renderer="mujoco")
    assert with_target.renderer == without.renderer == "mujoco"
    assert with_target.reason == without.reason == ""
    assert with_target.n_frames == 10 and with_target.path == tmp_path / "a.gif"
    size, frames_a = _frames(with_target.path)
    _, frames_b = _frames(without.path)
    assert size == (160, 120) and len(frames_a) == len(frames_b) == 10
    # the arm moves between the first and last frame
    assert np.mean(np.abs(frames_b[0] - frames_b[-1])) > 0.5
    # the target's arrows change pixels of every frame (a few hundred at this size)
    changed = [int(np.sum(np.any(np.abs(a - b) > 40, axis=-1))) for a, b in zip(frames_a, frames_b)]
    assert min(changed) > 50, changed
    # coloured: the x axis is drawn red somewhere in the picture with the target, not without
    red = [int(np.sum((f[..., 0] > 150) & (f[..., 1] < 80) & (f[..., 2] < 80))) for f in (frames_a[0], frames_b[0])]
    assert red[0] > red[1], red
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_a_moving_target_and_joint_positions_only(states, target, tmp_path):
    _gl()
    x_d = np.tile(target, (20, 1))
    out = mr.render_mujoco(states[:, :7], tmp_path / "m.gif", x_d=x_d, every=7, width=64, height=48)
    assert out.renderer == "mujoco" and out.n_frames == 3  # samples 0, 7, 14
    assert _frames(out.path)[0] == (64, 48)


def test_mujoco_imported_before_with_another_backend_still_renders_or_falls_back(tmp_path):
    """``import mujoco`` with MUJOCO_GL unset (GLFW, no display), then render: a second call works too."""
    script = textwrap.dedent(
        f"""
        import mujoco, numpy as np
        from dqhybrid.plots.mujoco_render import render_mujoco, mujoco_gl_backend
        for k in range(2):
            r = render_mujoco(np.zeros((2, 14)), {str(tmp_path)!r} + f"/s{{k}}.gif", width=32, height=24)
            print(r.renderer, r.n_frames, r.reason)
        print("backend", mujoco_gl_backend()[0])
        """
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")])
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 3 and (tmp_path / "s1.gif").is_file()
    expected = "matplotlib" if lines[-1] == "backend None" else "mujoco"
    for line in lines[:2]:
        assert line.startswith(f"{expected} 2"), done.stdout


def test_a_broken_mujoco_gl_falls_back_without_crashing(tmp_path):
    """MUJOCO_GL names a backend that cannot work (osmesa without libOSMesa raises on ``import mujoco``)."""
    script = textwrap.dedent(
        f"""
        import numpy as np
        from dqhybrid.plots.mujoco_render import render_mujoco
        r = render_mujoco(np.zeros((2, 14)), {str(tmp_path)!r} + "/b.gif", width=32, height=24)
        print(r.renderer, r.n_frames, r.reason)
        """
    )
    env = {**os.environ, "MUJOCO_GL": "not-a-backend"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")])
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("matplotlib 2 MUJOCO_GL=not-a-backend:"), done.stdout
    assert "invalid value for environment variable MUJOCO_GL" in done.stdout
    assert (tmp_path / "b.gif").is_file()


def test_the_forced_fallback_writes_the_skeleton_and_says_why(states, target, tmp_path):
    out = mr.render_mujoco(
        states, tmp_path / "f.gif", x_d=target, every=2, width=160, height=120, renderer="matplotlib"
    )
    assert out.renderer == "matplotlib" and "matplotlib" in out.reason
    assert out.n_frames == 10
    size, frames = _frames(out.path)
    assert size == (160, 120) and len(frames) == 10


def test_no_gl_falls_back_and_renderer_mujoco_raises(states, tmp_path, monkeypatch):
    monkeypatch.setattr(mr, "mujoco_gl_backend", lambda: (None, "no OpenGL backend for MuJoCo (test)"))
    monkeypatch.setattr(mr, "_FAILED_IN_PROCESS", [])
    out = mr.render_mujoco(states[:3], tmp_path / "n.gif", width=64, height=48)
    assert (out.renderer, out.reason, out.n_frames) == ("matplotlib", "no OpenGL backend for MuJoCo (test)", 3)
    assert out.path.is_file()
    with pytest.raises(RuntimeError, match="MuJoCo cannot render here: no OpenGL backend"):
        mr.render_mujoco(states[:3], tmp_path / "r.gif", width=64, height=48, renderer="mujoco")
    assert not (tmp_path / "r.gif").exists()


def test_a_failing_mujoco_renderer_falls_back(states, tmp_path, monkeypatch):
    mujoco = pytest.importorskip("mujoco")
    backend = _gl()

    def broken(*args, **kwargs):
        raise mujoco.FatalError("an OpenGL platform library has not been loaded into this process")

    monkeypatch.setattr(mr, "_FAILED_IN_PROCESS", [])
    monkeypatch.setattr(mujoco, "Renderer", broken)
    out = mr.render_mujoco(states[:2], tmp_path / "x.gif", width=64, height=48)
    assert out.renderer == "matplotlib" and out.n_frames == 2
    assert out.reason.startswith(f"mujoco.Renderer failed with MUJOCO_GL={backend}: FatalError: an OpenGL platform")
    # MuJoCo may abort on a second failed context in one process: it is not tried again
    again = mr.render_mujoco(states[:2], tmp_path / "y.gif", width=64, height=48)
    assert again.renderer == "matplotlib" and again.reason.startswith("an earlier MuJoCo GL context failed")


def test_a_failed_write_leaves_no_file_and_keeps_the_old_one(states, tmp_path, monkeypatch):
    import dqhybrid.plots.manipulator as mp

    def half_written(robot, thetas, path, **kwargs):
        Path(path).write_bytes(b"GIF89a half")
        raise OSError("disk full")

    monkeypatch.setattr(mp, "animate_manipulator", half_written)
    old = tmp_path / "old.gif"
    old.write_bytes(b"old")
    for path in (tmp_path / "new.gif", old):
        with pytest.raises(OSError, match="disk full"):
            mr.render_mujoco(states[:2], path, renderer="matplotlib")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.gif"] and old.read_bytes() == b"old"


def test_mp4_without_ffmpeg_writes_the_gif_next_to_it(states, tmp_path, monkeypatch):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.warns(UserWarning, match="ffmpeg was not found"):
        out = mr.render_mujoco(states[:2], tmp_path / "v.mp4", width=64, height=48, renderer="matplotlib")
    assert out.path == tmp_path / "v.gif" and out.path.is_file() and not (tmp_path / "v.mp4").exists()


def test_mp4_when_ffmpeg_is_present(states, tmp_path):
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        pytest.skip("ffmpeg is not on PATH")
    out = mr.render_mujoco(states[:4], tmp_path / "v.mp4", width=64, height=48)
    assert out.path == tmp_path / "v.mp4" and out.path.stat().st_size > 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"states": np.zeros((3, 6))}, r"states to have shape \(K, 14\) or \(K, 7\)"),
        ({"states": np.zeros(14)}, r"states to have shape"),
        ({"states": np.zeros((0, 14))}, r"with K >= 1, got \(0, 14\)"),
        ({"states": np.full((2, 14), np.nan)}, "states to be finite"),
        ({"states": [["a"] * 14]}, "states to be a real array"),
        ({"fps": 0}, "fps to be a positive int"),
        ({"fps": 2.5}, "fps to be a positive int"),
        ({"every": True}, "every to be a positive int"),
        ({"width": -1}, "width to be a positive int"),
        ({"height": "120"}, "height to be a positive int"),
        ({"path": "a.png"}, r"path to end in '\.gif' or '\.mp4'"),
        ({"path": "a"}, r"path to end in '\.gif' or '\.mp4'"),
        ({"x_d": np.zeros(8)}, "x_d to be unit dual quaternion"),
        ({"x_d": np.tile([1.0, 0, 0, 0, 0, 0, 0, 0], (3, 1))}, r"x_d to have shape \(8,\) or \(2, 8\)"),
        ({"robot": "kuka_lwr4"}, "robot to be a robot with a shipped URDF"),
        ({"renderer": "povray"}, "renderer to be one of"),
    ],
)
def test_bad_inputs_are_one_line_value_errors(kwargs, match, tmp_path):
    args = {"states": np.zeros((2, 14)), "path": "a.gif", **kwargs}
    args["path"] = tmp_path / args["path"]
    with pytest.raises(ValueError, match=match) as info:
        mr.render_mujoco(args.pop("states"), args.pop("path"), **args)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_folder_is_a_value_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    for path in (blocker / "a.gif", blocker / "sub" / "a.gif"):
        with pytest.raises(ValueError, match="Cannot write") as info:
            mr.render_mujoco(np.zeros((2, 14)), path)
        assert "\n" not in str(info.value)
    (tmp_path / "dir.gif").mkdir()
    with pytest.raises(ValueError, match="it is a folder"):
        mr.render_mujoco(np.zeros((2, 14)), tmp_path / "dir.gif")
    if os.geteuid() != 0:  # root may write anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        with pytest.raises(ValueError, match="not a writable folder"):
            mr.render_mujoco(np.zeros((2, 14)), ro / "a.gif")


def test_frames_are_labelled_with_the_time_and_the_title(tmp_path):
    kept = np.array([0, 2])
    assert mr._labels(kept, None, 3, None) == ["sample 0", "sample 2"]
    labels = mr._labels(kept, [0.0, 0.5, 1.25], 3, "hybrid law")
    assert labels == ["hybrid law   t = 0.00 s", "hybrid law   t = 1.25 s"]
    with pytest.raises(ValueError, match="Expected times to be 3 finite numbers"):
        mr._labels(kept, [0.0, 1.0], 3, None)
    states = np.zeros((3, 14))
    out = mr.render_mujoco(
        states, tmp_path / "t.gif", times=[0.0, 0.1, 0.2], title="hybrid", renderer="matplotlib", width=64, height=48
    )
    assert out.path.exists() and out.n_frames == 3
    with pytest.raises(ValueError, match="Expected times"):
        mr.render_mujoco(states, tmp_path / "u.gif", times=[0.0, np.nan, 0.2], renderer="matplotlib")
