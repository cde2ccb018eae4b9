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
# # The dynamic level: a torque-driven body and wrench laws
#
# The paper controls velocities; its future work is the dynamic level, where the controller
# commands a body wrench `[f, τ]` and the plant integrates Newton–Euler. Here the chaser
# spacecraft of Filipe and Tsiotras (2015) (100 kg, their inertia) starts from their initial
# attitude *negated*: the same physical attitude, with `η(0) < 0`. Their continuous pose law
# drives `x_e` to `+1` and so turns the long way round (unwinding); the hybrid pose law at the
# wrench level, with gains matching the continuous law's linearisation (the scenario files
# `spacecraft_*_negated`), goes to whichever of `±1` is nearer.

# %%
import matplotlib.pyplot as plt
import numpy as np

from dqhybrid import algebra as A
from dqhybrid.control import FilipeTsiotras, HybridPoseWrench
from dqhybrid.systems import RigidBodyDynamics, simulate

mass, inertia = 100.0, [[22.0, 0.2, 0.5], [0.2, 20.0, 0.4], [0.5, 0.4, 23.0]]
body = RigidBodyDynamics(mass=mass, inertia=inertia)
pose0 = A.normalize([-0.3320, -0.4618, -0.1917, -0.7999, 1.4534, 0.2762, -0.6701, -0.6021])
x0 = np.concatenate([pose0, [0.1] * 6])  # state: [pose (8), body twist [w, v] (6)]
print("state size", body.n_state, "; eta(0) =", round(float(pose0[0]), 4))

laws = {
    "continuous (Filipe-Tsiotras)": FilipeTsiotras(
        k_r=0.05, k_q=0.25, k_v=15.0, k_omega=15.0, mass=mass, inertia=inertia
    ),
    "hybrid pose wrench law": HybridPoseWrench(c=4.75, k_p=1.75, k_omega=15.0, k_v=17.5, delta=0.4),
}
runs = {name: simulate(body, law, x0, 300.0, period=0.01, seed=2015) for name, law in laws.items()}
for name, run in runs.items():
    turned = A.geodesic_angle(A.mul(A.conj(run.x[:-1, :8]), run.x[1:, :8])).sum()
    print(
        f"{name:>30}: final eta {run.x[-1, 0]:+.4f}, rotation travelled {turned:.2f} rad, "
        f"|p| at the end {A.translation_norm(run.x[-1, :8]):.1e} m, backend {run.backend}"
    )

# %% [markdown]
# Both reach the target attitude; the continuous one through `η = +1`, after turning by
# more than π, the hybrid one through `η = -1`, the short way.

# %%
fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
for name, run in runs.items():
    axes[0].plot(run.t, run.x[:, 0], label=name)
    axes[1].plot(run.t, A.translation_norm(run.x[:, :8]), label=name)
    axes[2].plot(run.t[:-1], np.linalg.norm(run.u[:, 3:], axis=-1), label=name)
axes[0].set_ylabel("eta")
axes[1].set_ylabel("|p| (m)")
axes[2].set_ylabel("|torque| (N m)")
axes[2].set_yscale("log")
for ax in axes:
    ax.set_xlabel("t (s)")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# The same plant is checked against MuJoCo in the test suite (`tests/systems/test_mujoco_oracle.py`);
# the Dynamic-level page explains the laws, the Lie-group integrator and the speed of the
# compiled backend.
