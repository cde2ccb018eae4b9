# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A manipulator run and its GIF
#
# The kinematic laws command an end-effector body twist; on a serial arm the plant
# `ManipulatorKinematics` turns it into joint rates through the damped pseudoinverse of the pose
# Jacobian. This tutorial drives a Franka Panda (seven joints, the numbers of the shipped
# scenario `panda_hybrid`) to a goal about half a turn away, with noise on `η`, under the hybrid
# hysteresis law, and draws the run: snapshots, then an animated GIF.

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dqhybrid import algebra as A
from dqhybrid.analysis import metrics
from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.robots import ROBOTS, ManipulatorKinematics
from dqhybrid.systems import ConstantPose, simulate

robot = ROBOTS["franka_panda"]()
theta0 = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.9, 0.8])
goal = A.normalize([0.68728424, -0.22553109, -0.69021165, 0.01959519, -0.12087812, 0.13125120, -0.15029955, 0.45625226])
error0 = A.mul(A.conj(goal), robot.fkm(theta0))  # x_e = x_d* x_m
print(robot.n_joints, "joints; eta of the initial error:", round(float(error0[0]), 3))

# %%
arm = ManipulatorKinematics("franka_panda", damping=0.01)
law = HybridHysteresis(k1=2.0, k2=2.0, delta=0.3)
run = simulate(
    arm,
    law,
    theta0,
    8.0,
    period=0.01,
    reference=ConstantPose(tuple(goal)),
    measurement=EtaGaussian(std=0.05),
    seed=11,
    backend="numpy",
)  # arms run on numpy
m = metrics(run.t, run.error, run.memory[:, 0], run.u)
print(
    f"backend {run.backend}; {m['n_switches']} switches; equilibrium {m['equilibrium']:+d}; "
    f"converged at {m['convergence_time']} s"
)
print("samples outside the joint limits:", int(arm.limit_violations(run.x).sum()))

# %% [markdown]
# `run.x` holds the joints over time, `run.error` the pose error of the end effector. The
# law steers to whichever of `±1` its memory picks; started with `η ≈ 0.05 > 0`, it keeps
# `h = +1` and converges without a switch as long as the noise does not push `h η` below `-δ`.

# %%
from dqhybrid.plots import plot_manipulator_snapshots

fig = plt.figure(figsize=(10, 4.2))
ax3 = fig.add_subplot(1, 2, 1, projection="3d")
plot_manipulator_snapshots(robot, run.x, ax=ax3, n_snapshots=6, desired_pose=goal)
ax3.set_title("Panda: six snapshots, goal dashed")
ax = fig.add_subplot(1, 2, 2)
ax.plot(run.t, run.error[:, 0], label="eta of the error")
ax.plot(run.t, A.translation_norm(run.error), label="|p| of the error (m)")
ax.set_xlabel("t (s)")
ax.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# ## The GIF
#
# `animate_manipulator` writes a GIF with Pillow (an MP4 with ffmpeg, if the path says so),
# headless; here it goes to a temporary file. The object it returns shows itself inline in a
# notebook, as the last expression of a cell.

# %%
from dqhybrid.plots import animate_manipulator

gif = Path(tempfile.mkdtemp()) / "panda.gif"
anim = animate_manipulator(
    robot, run.x, gif, times=run.t, desired_pose=goal, fps=12, max_frames=48, dpi=60, title="hybrid law, Franka Panda"
)
print(f"{anim.n_frames} frames at {anim.fps:g} fps, {gif.stat().st_size / 1e3:.0f} kB")
anim  # a notebook shows the returned animation inline (its _repr_html_)
