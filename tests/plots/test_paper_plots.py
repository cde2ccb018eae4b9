"""The paper's figures draw the robot and the numbers their result records (Agg backend, tests/conftest.py)."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from dqhybrid.experiments.paper import ExperimentResult
from dqhybrid.plots import paper as pp
from dqhybrid.robots import kuka_lwr4


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_robot_named_looks_the_model_up_by_name():
    assert pp.robot_named("kuka_lwr4").n_joints == kuka_lwr4().n_joints
    with pytest.raises(
        ValueError, match=r"Expected the name of a registered robot \(one of \[.comau_smart_six.*, got .nope."
    ):
        pp.robot_named("nope")


def test_fig8_draws_the_robot_of_the_result():
    robot = kuka_lwr4()  # 7 joints: the Comau SMART SiX (6) could not draw these joint paths
    theta = np.linspace(np.zeros(robot.n_joints), np.full(robot.n_joints, 0.5), 20)
    ser = {"t": np.linspace(0.0, 1.0, 20), "theta": theta, "x_m": robot.fkm(theta), "x_d": robot.fkm(theta[-1])}
    res = ExperimentResult(
        "exp5",
        "t",
        "ok",
        {"robot": "kuka_lwr4", "desired_offset_angle_rad": 0.02},
        {"hybrid": {"ee_rotation_travelled": 1.0}},
        {"hybrid": ser, "continuous_offset": ser},
    )
    fig, arts = pp.fig8(res)
    assert len(arts) == 2
    assert "x_d offset 0.02 rad" in " ".join(ax.get_title() for ax in fig.axes)


def test_every_shipped_experiment_has_its_figures_registered():
    from dqhybrid.experiments.paper import EXPERIMENTS

    shipped = ["exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "trap"]
    assert [n for n in pp.FIGURES if n in shipped] == shipped and set(shipped) <= set(EXPERIMENTS)
    assert pp.n_figures(shipped) == 16
    assert pp.FIGURES["exp5"].animate is not None and pp.FIGURES["exp1"].animate is None
