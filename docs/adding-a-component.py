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
# # How to add a component
#
# A controller, a measurement model, a plant, a reference, a robot or an experiment is one
# module (or one class) and one registration; nothing else in the library is edited. The
# checklist for each kind is in the Architecture page, section "How to add a component"; this
# page does it once, end to end, for a controller defined right here: a toy hysteresis law with
# its own band, declared with `param`, registered in `CONTROLLERS`, then run by `simulate` and
# from a scenario file. (Without per-element kernels it runs on the numpy backend; adding
# `kernels = {...}` makes the compiled backend pick it up, as `tests/systems/test_toy_components.py`
# shows.)

# %%
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dqhybrid.control import CONTROLLERS, Controller
from dqhybrid.params import param


@CONTROLLERS.register
@dataclass(frozen=True)
class ToyLatch(Controller):
    """A toy hysteresis law: w = -gain [h mu, eta mu'], h flips when h eta < -band."""

    gain: float = param(gt=0, unit="1/s", noun="a gain", doc="the law's gain")
    band: float = param(0.2, gt=0, lt=1, doc="hysteresis band")

    kind: ClassVar[str] = "toy_latch"  # the name scenario and sweep files use

    def initial_memory(self, t, y, ref=None):
        return np.where(np.asarray(y)[..., :1] >= 0.0, 1.0, -1.0)

    def update(self, t, y, m, ref=None):  # the jump logic, once per sample
        m = np.asarray(m, dtype=np.float64)
        return np.where(m * np.asarray(y)[..., :1] < -self.band, -m, m)

    def output(self, t, y, m, ref=None):  # the body twist [w, v]
        y = np.asarray(y, dtype=np.float64)
        a = -self.gain * np.asarray(m)[..., 0]
        b = -self.gain * y[..., 0]
        return np.concatenate([a[..., None] * y[..., 1:4], b[..., None] * y[..., 5:8]], axis=-1)


# %% [markdown]
# The one declaration checks construction, with the message every component gives:

# %%
try:
    ToyLatch(gain=-1.0)
except ValueError as exc:
    print(exc)

# %% [markdown]
# ## Run it

# %%
from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian
from dqhybrid.systems import RigidBodyKinematics, simulate

x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 3.0), [1, 0, 0], frame="body")
run = simulate(
    RigidBodyKinematics(),
    ToyLatch(gain=1.5, band=0.25),
    x0,
    8.0,
    period=0.01,
    measurement=EtaGaussian(std=0.1),
    seed=1,
    backend="numpy",
)
print(run.backend, "| switches:", int(run.n_switches), "| final eta:", round(float(run.x[-1, 0]), 4))

# %% [markdown]
# ## From a scenario file
#
# Scenario (and sweep) files accept whatever is registered, validated from the same
# declaration; a wrong value is one line naming the file, the key and what is allowed.

# %%
from dqhybrid.experiments import ScenarioError, loads_scenario, run_scenario

SCENARIO = """
[scenario]
name = "toy"
horizon = 8.0
seed = 1

[plant]
kind = "rigid_body"
initial_pose = [0.0707372, 0.0, 0.0, 0.99749499, -0.03536860, 0.49874750, 0.0, 0.0]
project_initial_pose = true

[controller]
kind = "toy_latch"
gain = 1.5
band = 0.25

[sampling]
period = 0.01
backend = "numpy"

[noise]
kind = "eta_gaussian"
std = 0.1
"""
result = run_scenario(loads_scenario(SCENARIO, "toy.toml"))
print({k: result.metrics[k] for k in ("n_switches", "equilibrium", "convergence_time")})
try:
    loads_scenario(SCENARIO.replace("band = 0.25", "band = 1.5"), "toy.toml")
except ScenarioError as exc:
    print(exc)

# %% [markdown]
# The parameter table of the Components page is generated from the same declarations
# (`python -m dqhybrid.experiments.components`), and so would list `toy_latch` if it were
# registered in the package. Unregister it when done (here, to leave the registry as found):

# %%
CONTROLLERS.unregister("toy_latch")
"toy_latch" in CONTROLLERS
