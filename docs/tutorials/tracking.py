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
# # Tracking a moving reference
#
# Every law also tracks a moving reference `x_d(t)`: the plant's output is the pose error
# `x_e = x_d* x`, and the reference supplies its twist as a feedforward. Here the reference is a
# screw motion (a spin of 1 rad/s about z with a drift of 0.1 m/s along its x axis, about
# three turns in 20 s), and the body starts with `η_e = -0.1`: close to the discontinuity, the
# case of the shipped scenarios `track_spin_*`. Four laws under the same noise on `η` (std 0.1):
# the hybrid hysteresis law, the continuous law that ignores the double cover, the memoryless
# shortest-path law and the sign-based discontinuous law.

# %%
import matplotlib.pyplot as plt
import numpy as np

from dqhybrid import algebra as A
from dqhybrid.control import Continuous, Discontinuous, EtaGaussian, HybridHysteresis, ShortestPath
from dqhybrid.systems import RigidBodyKinematics, ScrewMotion, simulate

reference = ScrewMotion(twist=(0.0, 0.0, 1.0, 0.1, 0.0, 0.0))  # body twist [w, v]: 1 rad/s about z, 0.1 m/s along x
x0 = A.normalize([-0.1, 0.99498743710662, 0.0, 0.0, -0.248746859276655, -0.025, -0.099498743710662, -0.01])
laws = {
    "hybrid": HybridHysteresis(k1=1.0, k2=1.0, delta=0.3),
    "continuous": Continuous(k1=1.0, k2=1.0),
    "shortest path": ShortestPath(k1=1.0, k2=1.0),
    "discontinuous": Discontinuous(k=0.5),
}
print("reference pose at t = pi s:", reference.x_d(np.pi).round(3))

# %% [markdown]
# ## One run each
#
# With no reference given, `simulate` regulates to the identity; with `reference=`, the
# output is the tracking error (the same for a manipulator's end effector, or at the dynamic
# level, where the reference also supplies its twist rate).

# %%
runs = {
    name: simulate(
        RigidBodyKinematics(),
        law,
        x0,
        20.0,
        period=0.01,
        reference=reference,
        measurement=EtaGaussian(std=0.1),
        seed=13,
    )
    for name, law in laws.items()
}
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
for name, run in runs.items():
    axes[0].plot(run.t, run.error[:, 0], label=name)
    axes[1].plot(run.t, A.translation_norm(run.error), label=name)
axes[0].set_ylabel("eta of the tracking error")
axes[1].set_ylabel("|p| of the tracking error (m)")
for ax in axes:
    ax.set_xlabel("t (s)")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# ## Over 64 noise seeds
#
# Which of `±1` each law brings the error to, in how long (within 0.01 rad and 0.01 m), and how
# far the error turns on the way: from `η_e = -0.1` the short way is to `-1`, about
# 2 acos(0.1) ≈ 2.94 rad; going to `+1` (unwinding) turns about 3.34 rad.

# %%
X0 = np.broadcast_to(x0, (64, 8))
print(f"{'law':>14} {'switches':>9} {'to -1':>6} {'time (s)':>9} {'error turned (rad)':>19}   (medians)")
for name, law in laws.items():
    run = simulate(
        RigidBodyKinematics(),
        law,
        X0,
        20.0,
        period=0.01,
        reference=reference,
        measurement=EtaGaussian(std=0.1),
        seed=13,
    )
    e = run.error  # (K + 1, 64, 8): time first, then the batch
    turned = A.geodesic_angle(A.mul(A.conj(e[:-1]), e[1:])).sum(axis=0)
    s = run.summary
    print(
        f"{name:>14} {np.median(s.n_switches):9.0f} {100 * np.mean(e[-1, :, 0] < 0):5.0f}% "
        f"{np.nanmedian(s.convergence_time):9.2f} {np.median(turned):19.2f}"
    )

# %% [markdown]
# The continuous law always unwinds; the hybrid law goes the short way unless the noise flips
# its memory at the start, and switches rarely after; the memoryless laws go the short way but
# switch on noisy readings near `η = 0`. The Reproduction pages judge these runs (and a chaser
# tracking a tumbling target at the dynamic level, and a Comau arm following ScLERP waypoints)
# against stated rules.
