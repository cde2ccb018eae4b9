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
# # The paper's experiment 1 by hand
#
# Kussaba et al. (2017), experiment 1 (their Figs. 1–2): a rigid body starts from a pose whose
# error has `η ≈ 0`, half a turn from the identity, and its controller reads `η` through
# Gaussian noise. The sign-based discontinuous law of Han–Wang–Li flips its direction with every
# noisy reading of the sign and chatters; the hybrid hysteresis law (δ = 0.3) waits until `η`
# is clearly on the other side, and does not.
#
# `dqhybrid reproduce --only exp1` runs this over many seeds; here it is built from the
# library's parts, with the numbers of the scenario files `exp1_hybrid` and
# `exp1_discontinuous`: gains k = 0.08, δ = 0.3, sample period 0.01 s, 60 s. The paper prints
# its noise as "N(0, 0.16)", which reads either as a variance (std 0.4) or as a std (0.16);
# both readings are run below, and they give different answers.

# %%
import matplotlib.pyplot as plt
import numpy as np

from dqhybrid import algebra as A
from dqhybrid.analysis import metrics
from dqhybrid.control import Discontinuous, EtaGaussian, HybridHysteresis
from dqhybrid.systems import RigidBodyKinematics, SaveAt, simulate

# The printed initial pose is rounded: project it onto the unit dual quaternions.
printed = np.array([0.001, 0.72, 0.06, 0.69, -55.15, -2.52, 36.71, -0.59])
x0 = A.normalize(printed)
print("x0 =", x0.round(4), " eta0 =", round(float(x0[0]), 4))

laws = {"discontinuous": Discontinuous(k=0.08), "hybrid": HybridHysteresis(k1=0.08, k2=0.08, delta=0.3)}
plant = RigidBodyKinematics()

# %% [markdown]
# ## One run of each law (noise std 0.16)
#
# `simulate` picks the compiled backend (every component has kernels); `seed=1` fixes the noise
# stream, the same for both laws.

# %%
noise = EtaGaussian(std=0.16)
runs = {name: simulate(plant, law, x0, 60.0, period=0.01, measurement=noise, seed=1) for name, law in laws.items()}
for name, run in runs.items():
    m = metrics(run.t, run.x, run.memory[:, 0], run.u)
    print(
        f"{name:>13}: {m['n_switches']:4d} switches, last at {m['last_switch_time']} s, "
        f"final eta {run.x[-1, 0]:+.3f}, backend {run.backend}"
    )

# %%
fig, axes = plt.subplots(2, 2, figsize=(9, 5), sharex=True, sharey="row")
for col, (name, run) in enumerate(runs.items()):
    run.plot(ax=axes[:, col], label="true eta")
    axes[0, col].set_title(name)
fig.tight_layout()
plt.show()

# %% [markdown]
# The top row is `η` of the pose error (and its noisy reading); the bottom row the controller's
# memory `h`, the side of the cover it steers to. The discontinuous law's `h` is `sgn(η)` of
# each reading: it flips for as long as `η` stays within the noise of zero. The hybrid law
# flips only when `h η` reads below `-δ`.
#
# ## Many seeds, both readings, two sample periods
#
# A batch of initial states is one call: each trial draws its own noise stream, and
# `saveat=SaveAt(save="summary")` keeps only the per-trial summary (switch counts, convergence times).

# %%
n = 32
X0 = np.broadcast_to(x0, (n, 8))
print(f"{'noise std':>9} {'T (s)':>6} {'law':>13} {'median switches':>16} {'>= 10 switches':>15}")
for std in (0.16, 0.4):
    for period in (0.1, 0.01):
        for name, law in laws.items():
            s = simulate(
                plant,
                law,
                X0,
                60.0,
                period=period,
                measurement=EtaGaussian(std=std),
                seed=1,
                saveat=SaveAt(save="summary"),
            ).summary
            print(
                f"{std:9.2f} {period:6.2f} {name:>13} {np.median(s.n_switches):16.1f} "
                f"{100 * np.mean(s.n_switches >= 10):13.0f} %"
            )

# %% [markdown]
# Under the std reading the hysteresis law switches an order of magnitude less than the
# sign-based law, and at T = 0.1 s not at all; under the variance reading the noise (std 0.4)
# is wider than the band δ = 0.3 and both laws chatter, the hybrid one less. The report of `dqhybrid reproduce`
# turns such numbers into verdicts on the paper's claims C1a–C1e, reading by reading and period
# by period; the Reproduction pages show a quick run of it.
