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
# # Concepts
#
# Three ideas carry the library: unit dual quaternions and their double cover; hybrid systems
# and hybrid time; and why a hysteresis law beats both the sign-based and the continuous laws.
# Each comes with one figure, computed by the package while this page was built (the code is
# shown; the exact conventions are on the Conventions page).
#
# ## 1. Unit dual quaternions and their double cover
#
# A rigid-body pose (a rotation `r`, a translation `p`) is the unit dual quaternion
# `x = r + ε ½ p r`: eight numbers, `[w, x, y, z, w', x', y', z']`, with `|x| = 1`. Poses
# compose by multiplication, `x_ab = x_a x_b`; a pose error is `x_e = x_d* x`, and the goal is
# `x_e = 1`. But `x` and `-x` are *the same pose*: the unit dual quaternions cover the rigid
# motions twice. Turn a body once about an axis: it is back where it started, yet its
# quaternion reached `-1`; only a second turn brings it to `+1`. So the goal pose is two points,
# `±1`, and `η`, the scalar part of `x_e`, says which one is nearer: `η > 0`, `+1`; `η < 0`,
# `-1`; `η = 0`, both equally far (half a turn away).

# %%
import matplotlib.pyplot as plt
import numpy as np

from dqhybrid import algebra as A

angle = np.linspace(0, 4 * np.pi, 401)
x = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], angle), [0.0, 0.0, 0.0])
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(angle / (2 * np.pi), x[:, 0], label="η = w, the scalar part of x")
ax.plot(angle / (2 * np.pi), A.geodesic_angle(x) / np.pi, label="angle to the identity in SO(3) / π")
ax.axhline(0, color="0.7", lw=0.8)
ax.set_xlabel("turns about z")
ax.set_xticks([0, 0.5, 1, 1.5, 2])
ax.legend(loc="lower left", fontsize=8)
ax.set_title("one turn brings the body back, and its dual quaternion to -1")
fig.tight_layout()
plt.show()

# %% [markdown]
# The algebra keeps the sign (`log(-x)` is not `log(x)`, `exp(log(-x)) = -x`) so that a
# controller can tell on which side of the cover an error lies.
#
# ## 2. Hybrid systems and hybrid time
#
# A hybrid system has a state that *flows* (an ODE, while the state is in the flow set `C`) and
# *jumps* (a map, when it is in the jump set `D`). Here the state is the pose error and the
# controller's memory `h ∈ {-1, +1}`: the pose flows under the twist the law commands, and `h`
# jumps to `-h` when the measured `h η` falls to `-δ`. A solution lives on a hybrid time
# domain: pairs `(t, j)`, with `t` the time and `j` the number of jumps so far; a jump changes
# `j` at a fixed `t`. Below, the hysteresis law (δ = 0.3) runs in continuous time from
# `η(0) = 0.05` while a sinusoidal disturbance of amplitude 0.5 on the measured `η` pushes
# `h η` past the band again and again: every crossing is a jump.

# %%
from dqhybrid.control import EtaSinusoid, HybridHysteresis
from dqhybrid.plots import plot_hybrid_arc, plot_hybrid_time_domain
from dqhybrid.systems import RigidBodyKinematics, simulate

x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 2 * np.arccos(0.05)), [0.5, 0, 0])
run = simulate(
    RigidBodyKinematics(),
    HybridHysteresis(k1=0.1, k2=0.1, delta=0.3),
    x0,
    20.0,
    measurement=EtaSinusoid(amplitude=0.5, frequency_hz=0.25, phase=np.pi),
)  # no period: continuous time
arc = run.hybrid_arc()
print(f"backend {run.backend}; {int(arc.j.max())} jumps in {arc.t.max():g} s")

fig = plt.figure(figsize=(11, 3.8))
ax1 = fig.add_subplot(1, 2, 1)
plot_hybrid_time_domain(arc, ax=ax1)
ax1.set_title("the hybrid time domain: flows (t) and jumps (j)")
ax2 = fig.add_subplot(1, 2, 2, projection="3d")
plot_hybrid_arc(arc, component=0, ax=ax2)
ax2.set_title("η over (t, j)")
ax2.set_zlabel("η")
fig.tight_layout()
plt.show()

# %% [markdown]
# `dqhybrid.hybrid` is the solver (flow and jump sets as margins, event location, priorities);
# a sampled-data run is a hybrid system too, with a jump at every sample, and
# `check_hybrid_arc` checks any solution against its system.
#
# ## 3. Why hysteresis beats the sign-based and the continuous laws
#
# Two ways to deal with `±1`, and their failures:
#
# * A **continuous** law treats `+1` as the goal and ignores the cover: from `η < 0` it turns
#   the long way round, by up to a full turn (*unwinding*).
# * A **sign-based** (discontinuous) law steers to `sgn(η)`: the short way, but near `η = 0` an
#   arbitrarily small measurement error flips its direction. Mayhew, Sanfelice and Teel's
#   bounded noise `e = -α sgn(η)` holds it at `η = 0` forever; Gaussian noise makes it chatter.
# * The **hybrid hysteresis** law (Kussaba et al. 2017) keeps a memory `h` and changes it only
#   when `h η ≤ -δ`: it goes the short way up to a margin δ, and a noise smaller than δ cannot
#   flip it.
#
# Left: the adversarial trap (α = 0.2) from `η(0) = 0.1`. Right: no noise, from `η(0) = -0.9`,
# a small rotation away from `-1`.

# %%
from dqhybrid.control import AdversarialTrap, Continuous, Discontinuous

laws = {
    "sign-based (discontinuous)": Discontinuous(k=0.5),
    "continuous": Continuous(k1=1.0, k2=1.0),
    "hybrid hysteresis, δ = 0.3": HybridHysteresis(k1=1.0, k2=1.0, delta=0.3, h0=1),
}
trap_x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 2 * np.arccos(0.1)), [0.2, 0.1, 0])
near_x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 2 * np.arccos(-0.9)), [0.2, 0.1, 0])

fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
for name, law in laws.items():
    trapped = simulate(RigidBodyKinematics(), law, trap_x0, 10.0, period=0.01, measurement=AdversarialTrap(alpha=0.2))
    if name.startswith("hybrid"):
        law = HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)  # its memory starts at the measured side
    free = simulate(RigidBodyKinematics(), law, near_x0, 10.0, period=0.01)
    turned = A.geodesic_angle(A.mul(A.conj(free.x[:-1]), free.x[1:])).sum()
    style = {"linestyle": "--", "linewidth": 2.5} if name.startswith("hybrid") else {}
    axes[0].plot(trapped.t, trapped.x[:, 0], label=name, **style)
    axes[1].plot(free.t, free.x[:, 0], label=f"{name}: turns {turned:.2f} rad", **style)
axes[0].set_title("bounded noise -0.2 sgn(η), η(0) = 0.1")
axes[1].set_title("no noise, η(0) = -0.9")
axes[0].set_ylabel("η")
for ax in axes:
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# The hysteresis law (dashed) follows the better of the other two in each panel. The sign-based
# law is trapped at `η = 0`; the continuous law escapes the trap but unwinds
# from `η = -0.9`, turning by nearly a full turn instead of the small rotation to `-1`; the
# hysteresis law does neither. The price is the band δ: a larger δ resists larger noise and
# allows more unwinding (up to `η = -δ`). The paper's experiments 3 and 4 measure both sides of
# that trade, and the Monte Carlo tutorial maps it.
