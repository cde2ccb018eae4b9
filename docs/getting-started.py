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
# # Getting started
#
# ## Install
#
# dqhybrid needs Python ≥ 3.11 (numpy, scipy, numba, matplotlib, pandas, pyarrow, dask, and
# MuJoCo and Pinocchio for the torque-level manipulator; all from PyPI). From a clone of the
# repository:
#
# ```bash
# pip install -e .                 # the library and the dqhybrid command
# pip install -e ".[test]"         # + the test suite: pytest, hypothesis, mypy, the DQ Robotics oracle
# pip install -e ".[docs]"         # + this site: mkdocs build --strict
# ```
#
# ## The main job: reproduce the paper
#
# ```bash
# dqhybrid reproduce --out results            # every experiment, figure and verdict: ~2 min on 2 cores
# dqhybrid reproduce --quick --out quick      # fewer seeds, coarser sampling: ~1.5 min
# dqhybrid reproduce --only exp4 --out r4     # one experiment
# ```
#
# `results/report.md` answers each claim of the paper's section "Numerical simulations" with
# measured numbers, a stated rule and a verdict, figures inline; `report.json` holds the same
# for programs. The Reproduction section of this site is such a report, made by a quick run
# while the site was built. Other commands: `dqhybrid scenarios` (the shipped scenario files),
# `dqhybrid run SCENARIO --out DIR` (one run: trajectory, metrics, figures),
# `dqhybrid sweep SWEEP.toml --out DIR` (a Monte Carlo parameter sweep),
# `dqhybrid bench` (the speed of the kernels).
#
# ## A first simulation
#
# A pose error three radians about z and one metre along x; the hybrid hysteresis law with
# gains 2 and band δ = 0.3; noise on the measured `η`; a sample period of 10 ms.

# %%
import numpy as np

from dqhybrid import algebra as A
from dqhybrid.analysis import metrics
from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.systems import RigidBodyKinematics, SaveAt, simulate

x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 3.0), [1, 0, 0], frame="body")
law = HybridHysteresis(k1=2.0, k2=2.0, delta=0.3)
run = simulate(RigidBodyKinematics(), law, x0, 10.0, period=0.01, measurement=EtaGaussian(std=0.1), seed=1)

m = metrics(run.t, run.x, run.memory[:, 0], run.u)
print(
    run.backend,
    "backend;",
    m["n_switches"],
    "switches; equilibrium",
    m["equilibrium"],
    "; converged at",
    m["convergence_time"],
    "s",
)

# %% [markdown]
# `run` is a `Solution`: `run.t`, `run.x` (the state, here the pose), `run.error` (the pose
# error), `run.memory` (the law's `h`), `run.u` (the body twist `[w, v]` held over each sample:
# one row fewer than `run.t`, as is `run.y`), `run.summary` (switches, convergence time, effort),
# `run.to_pandas()`, and `run.save("run.npz")` (`Solution.load` reads it back). A batch of initial
# states is one call, with one noise stream per trial:

# %%
rng = np.random.default_rng(0)
X0 = A.normalize(rng.normal(size=(1000, 8)))
batch = simulate(
    RigidBodyKinematics(),
    law,
    X0,
    10.0,
    period=0.01,
    measurement=EtaGaussian(std=0.1),
    seed=1,
    saveat=SaveAt(save="summary"),
)
s = batch.summary
print(
    f"1000 trials: {np.mean(np.isfinite(s.convergence_time)):.1%} converged, "
    f"median switches {np.median(s.n_switches):g}, max {s.n_switches.max()}"
)

# %% [markdown]
# ## A first plot
#
# `Solution.plot()` draws `η` of the pose error (true and measured) and the memory over time.

# %%
import matplotlib.pyplot as plt

out = run.plot(label="true eta")
out["axes"][0].set_title("hybrid hysteresis law, noise std 0.1 on eta")
plt.show()

# %% [markdown]
# Next: the Concepts page (the double cover, hybrid time, why hysteresis), the tutorials, and
# the API reference, layer by layer.
