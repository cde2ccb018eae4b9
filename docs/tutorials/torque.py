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
# # The Panda at the torque level: MuJoCo physics, Pinocchio dynamics
#
# A real arm takes joint torques. `ManipulatorDynamics` is the Franka Panda of the shipped URDF
# (Gaz et al.'s identified inertias, Franka's limits), stepped by MuJoCo (`implicitfast`, 1 ms)
# with the torques computed from Pinocchio's dynamics at every 1 kHz sample. Its state is
# `[q, q̇]`, its output the pose error and the hand's body twist, like the torque-driven rigid
# body's. It takes the paper's kinematic laws through a computed-torque inner loop
# (`input="body_twist"`) and the wrench-level laws through task-space inverse dynamics
# (`input="wrench"`): the same `simulate`, the same controllers.

# %%
import matplotlib.pyplot as plt
import numpy as np

from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian, HybridHysteresis, HybridPoseWrench, ShortestPath
from dqhybrid.robots import NEUTRAL_POSTURES, ManipulatorDynamics, franka_panda
from dqhybrid.systems import ConstantPose, simulate

arm = ManipulatorDynamics()  # input="body_twist": the computed-torque loop
q0 = np.array(NEUTRAL_POSTURES["franka_panda"])
x0 = arm.from_joints(q0)  # at rest
print(arm.n_state, arm.input_kind, arm.torque_limits)

# %% [markdown]
# The target: the ready pose turned by 3.04 rad about the hand's x axis, so that the error
# starts at `η_e = +0.05`, near the double cover's watershed. Under noise on η (std 0.1 at
# every sample) the hybrid law keeps `h`; the shortest-path law (what `mju_subQuat` gives a
# MuJoCo user: the error flipped to η ≥ 0 at every sample) flips with the noise.

# %%
angle = 3.2416  # x_d = -x_m turned by this angle: eta_e(0) = -cos(angle / 2) = +0.05
x_m = franka_panda().fkm(q0)
x_d = -A.mul(x_m, np.array([np.cos(angle / 2), np.sin(angle / 2), 0, 0, 0, 0, 0, 0]))
target = ConstantPose(tuple(x_d))
laws = {"hybrid": HybridHysteresis(k1=2.0, k2=2.0, delta=0.4), "shortest path": ShortestPath(k1=2.0, k2=2.0)}
runs = {
    name: simulate(arm, law, x0, 0.6, period=0.001, reference=target, measurement=EtaGaussian(0.1), seed=3)
    for name, law in laws.items()
}
for name, sol in runs.items():
    print(f"{name:14s} backend {sol.backend}, switches {int(sol.summary.n_switches)}, final eta {sol.error[-1, 0]:.3f}")

# %% [markdown]
# The torques the inner loop applied come back from the saved states and inputs
# (`joint_torques` returns the commanded and the applied, clipped, torques): the shortest-path
# law's switches show as torque chattering.

# %%
fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True, constrained_layout=True)
for ax, (name, sol) in zip(axes, runs.items()):
    commanded, applied = arm.joint_torques(sol.x[:-1], sol.u)
    ax.plot(sol.t[:-1], applied / arm.torque_limits, lw=0.7)
    ax.axhline(1, color="k", ls="--", lw=0.8)
    ax.axhline(-1, color="k", ls="--", lw=0.8)
    variation = np.sum(np.abs(np.diff(applied, axis=0)))
    ax.set_title(f"{name}: torque / limit; total variation {variation:.0f} N m", fontsize=9)
axes[-1].set_xlabel("t (s)")
plt.show()

# %% [markdown]
# ## Task-space inverse dynamics: the hand as a unit rigid body
#
# With `input="wrench"` the law's body wrench `[f, τ]` is the wrench on a rigid body of unit
# mass and inertia that the hand is made to follow (`q̈* = J⁺(ξ̇* − J̇q̇)` plus a null-space
# posture term for the seventh joint, `τ = rnea(q, q̇, q̈*)`). The hand's pose error then moves
# as `RigidBodyDynamics(mass=1, inertia=I)` would under the same law (the tests check it to
# 3e-5), so every wrench-level law of the dynamic level runs on the arm unchanged.

# %%
tsid = arm.with_input("wrench")
law = HybridPoseWrench(c=10.0, k_p=10.0, k_omega=6.0, k_v=6.0, delta=0.4)
sol = simulate(tsid, law, x0, 2.0, period=0.001, reference=target)
commanded, applied = tsid.joint_torques(sol.x[:-1], sol.u)
print(
    "final eta",
    round(float(sol.error[-1, 0]), 4),
    "; saturated samples",
    int(np.sum(np.any(np.abs(commanded) > tsid.torque_limits, axis=-1))),
)

# %% [markdown]
# `dqhybrid reproduce` runs four experiments of this kind (section "Beyond the paper:
# torque-level manipulator"), and `dqhybrid run torque_panda_hybrid` runs the shipped scenario
# file of this plant. `dqhybrid.plots.mujoco_render.render_mujoco(sol.x, "run.gif", x_d=x_d)`
# renders a run with MuJoCo's off-screen renderer (`MUJOCO_GL=egl`), or with matplotlib
# where there is no GL.
