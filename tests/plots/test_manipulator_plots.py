"""Manipulator pictures: artists returned, snapshots, and animation files with the right frame count."""

from __future__ import annotations

import base64
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from PIL import Image  # noqa: E402

from dqhybrid.algebra import as_matrix  # noqa: E402
from dqhybrid.plots import manipulator as mp  # noqa: E402
from dqhybrid.robots import comau_smart_six, franka_panda  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture
def robot():
    return comau_smart_six()


@pytest.fixture
def motion():
    start = np.array([0.0, 0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0])
    goal = np.array([np.pi / 2, 0.0, -np.pi / 2, 0.0, np.pi / 2, 0.0])
    return np.linspace(start, goal, 30)


def test_plot_manipulator_returns_its_artists(robot, motion):
    x_d = robot.fkm(motion[-1])
    art = mp.plot_manipulator(robot, motion[0], frames="all", desired_pose=x_d)
    assert isinstance(art["links"], Line2D) and isinstance(art["joints"], Line2D)
    assert len(art["frames"]) == 3 * (robot.n_joints + 2)
    assert len(art["desired"]) == 3
    # the links polyline passes through the chain's frame origins, ending at the effector
    xs, ys, zs = art["links"].get_data_3d()
    want = as_matrix(robot.chain_poses(motion[0]))[:, :3, 3]
    np.testing.assert_allclose(np.stack([xs, ys, zs], -1), want, atol=1e-12)
    ax = art["links"].axes
    assert ax.name == "3d"
    assert len(mp.plot_manipulator(robot, motion[0], ax, frames=False)["frames"]) == 0
    assert len(mp.plot_manipulator(robot, motion[0], ax, frames="effector")["frames"]) == 3


def test_plot_manipulator_errors(robot):
    with pytest.raises(ValueError, match=r"theta to have shape \(6,\), got \(2, 6\)"):
        mp.plot_manipulator(robot, np.zeros((2, 6)))
    with pytest.raises(ValueError, match="frames to be True, False"):
        mp.plot_manipulator(robot, np.zeros(6), frames="some")
    fig, ax2d = plt.subplots()
    with pytest.raises(ValueError, match="3D Axes"):
        mp.plot_manipulator(robot, np.zeros(6), ax2d)
    with pytest.raises(TypeError, match="SerialManipulator"):
        mp.plot_manipulator(object(), np.zeros(6))
    with pytest.raises(ValueError, match="frame_scale to be a positive number"):
        mp.plot_manipulator(robot, np.zeros(6), frame_scale=-1.0)


def test_snapshots_shade_the_start_and_accept_a_result_object(robot, motion):
    result = SimpleNamespace(theta=motion, t=np.linspace(0, 3, 30), desired_pose=robot.fkm(motion[-1]))
    art = mp.plot_manipulator_snapshots(robot, result, n_snapshots=4)
    assert len(art["snapshots"]) == 4
    start = art["snapshots"][0]["links"]
    assert matplotlib.colors.same_color(start.get_color(), mp.START_COLOR)
    assert len(art["desired"]) == 3  # taken from the result
    xs, ys, zs = art["path"].get_data_3d()
    assert len(xs) == 30
    plain = mp.plot_manipulator_snapshots(franka_panda(), np.zeros((3, 7)), n_snapshots=10, path=False)
    assert len(plain["snapshots"]) == 3 and plain["path"] is None and plain["desired"] == []
    with pytest.raises(ValueError, match="n_snapshots to be a positive int"):
        mp.plot_manipulator_snapshots(robot, motion, n_snapshots=0)
    with pytest.raises(ValueError, match=r"thetas to have shape \(T, 6\)"):
        mp.plot_manipulator_snapshots(robot, np.zeros(6))


def test_animation_gif_has_the_expected_number_of_frames(robot, motion, tmp_path):
    path = tmp_path / "sub" / "motion.gif"
    out = mp.animate_manipulator(
        robot, motion, path, times=np.linspace(0, 2, 30), desired_pose=robot.fkm(motion[-1]), fps=10, max_frames=12
    )
    assert out.path == path and path.exists()
    assert out.n_frames == 12
    assert out.indices[0] == 0 and out.indices[-1] == 29
    with Image.open(path) as im:
        assert im.n_frames == 12
    # a notebook cell ending in the result shows the GIF inline, its bytes embedded
    html = out._repr_html_()
    assert html.startswith('<img src="data:image/gif;base64,')
    assert base64.b64decode(html.split(",", 1)[1].split('"', 1)[0]) == path.read_bytes()
    mp4 = tmp_path / "v.mp4"
    mp4.write_bytes(b"\x00")
    assert mp.inline_html(mp4).startswith('<video src="data:video/mp4;base64,AA==')


def test_animation_of_a_still_robot_keeps_every_frame(robot, tmp_path):
    # identical configurations: the changing time label keeps frames distinct
    thetas = np.zeros((5, 6))
    out = mp.animate_manipulator(robot, SimpleNamespace(theta=thetas), tmp_path / "still.gif", fps=5)
    with Image.open(out.path) as im:
        assert im.n_frames == out.n_frames == 5


def test_animation_errors(robot, motion, tmp_path, monkeypatch):
    with pytest.raises(ValueError, match=r"'\.gif' or '\.mp4'"):
        mp.animate_manipulator(robot, motion, tmp_path / "a.avi")
    with pytest.raises(ValueError, match="max_frames to be a positive int"):
        mp.animate_manipulator(robot, motion, tmp_path / "a.gif", max_frames=0)
    with pytest.raises(ValueError, match="fps to be a positive number"):
        mp.animate_manipulator(robot, motion, tmp_path / "a.gif", fps=0)
    with pytest.raises(ValueError, match=r"times to have shape \(30,\)"):
        mp.animate_manipulator(robot, motion, tmp_path / "a.gif", times=np.zeros(3))
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(RuntimeError, match="MP4 needs ffmpeg"):
        mp.animate_manipulator(robot, motion, tmp_path / "a.mp4")


def test_animation_mp4_when_ffmpeg_is_present(robot, motion, tmp_path):
    from matplotlib import animation

    if not animation.writers.is_available("ffmpeg"):
        pytest.skip("ffmpeg not installed")
    out = mp.animate_manipulator(robot, motion, tmp_path / "a.mp4", max_frames=5)
    assert out.n_frames == 5 and out.path.stat().st_size > 0


def test_animation_with_a_moving_desired_frame(robot, motion, tmp_path):
    # a tracking run: one desired pose per sample; the dashed frame follows it
    moving = robot.fkm(motion[::-1])
    out = mp.animate_manipulator(robot, motion, tmp_path / "track.gif", desired_pose=moving, max_frames=6, fps=5)
    with Image.open(out.path) as im:
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(out.n_frames - 1)
        last = np.asarray(im.convert("RGB"), dtype=float)
    assert out.n_frames == 6 and np.abs(first - last).sum() > 0
    with pytest.raises(ValueError, match="one desired pose per sample"):
        mp.animate_manipulator(robot, motion, tmp_path / "bad.gif", desired_pose=moving[:-1])
