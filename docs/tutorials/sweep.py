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
# # A Monte Carlo sweep and its heat map
#
# How many times does the hysteresis law switch, as a function of its band δ and of the noise
# on `η`? A sweep file names a base scenario, a grid and a number of trials per cell; every
# cell reuses the same noise streams and initial poses (common random numbers), so
# neighbouring cells differ only by their parameters. `dqhybrid sweep FILE --out DIR` runs one
# from the command line; here it is run from Python, small enough for a few seconds (the
# shipped `src/dqhybrid/montecarlo/sweeps/hysteresis_map.toml` is the full-size one).

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from dqhybrid.montecarlo import sweep

SWEEP = """
seed = 2017
trials = 64
noise_source = "counter"      # the counter-based stream generated inside the compiled kernel
chattering_threshold = 10     # a trial with >= 10 switches counts as chattering

[base]
controller = { kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }
noise = { kind = "eta_gaussian", std = 0.1 }
period = 0.01
horizon = 10.0
initial = { kind = "uniform_random", translation_scale = 1.0 }

[grid]
"controller.delta" = [0.05, 0.1, 0.2, 0.3, 0.5]
"noise.std" = [0.0, 0.05, 0.1, 0.2, 0.4]
"""
spec = sweep.parse_sweep(SWEEP, "tutorial.toml")
print(spec.n_cells, "cells x", spec.trials, "trials")

# %% [markdown]
# `run_sweep` writes one Parquet file per chunk of trials (atomically, so an interrupted sweep
# resumes with `resume=True`) and returns the per-cell summary: mean switches with a 95 %
# confidence interval (its lower bound clipped at 0: a count is never negative), the fraction of
# chattering trials (a Wilson interval within [0, 1]), convergence (`fraction_converged` and the
# count `n_converged`) and `fraction_nearer`, which is NaN (`null` in `summary.csv`, "no data" on a
# heat map) where no trial converged within the horizon: undefined, not "always the wrong way".

# %%
out = Path(tempfile.mkdtemp()) / "hysteresis_map"
summary = sweep.run_sweep(spec, out)
print(sorted(p.name for p in out.iterdir()))
summary[["controller.delta", "noise.std", "switches_mean", "switches_ci_low", "switches_ci_high", "p_chattering"]].head(
    10
)

# %% [markdown]
# ## The heat map
#
# `dqhybrid.plots.sweep.plot_sweep_heatmap` draws one summary column over two grid keys
# (`dqhybrid sweep` writes the same maps as PNG files next to the results).

# %%
from dqhybrid.plots.sweep import plot_sweep_heatmap

fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
plot_sweep_heatmap(summary, "controller.delta", "noise.std", "switches_mean", ax=axes[0], cmap="viridis")
axes[0].set_title("mean switches in 10 s")
plot_sweep_heatmap(summary, "controller.delta", "noise.std", "p_chattering", ax=axes[1], cmap="magma", vmin=0, vmax=1)
axes[1].set_title("fraction of trials with >= 10 switches")
fig.tight_layout()
plt.show()

# %% [markdown]
# Without noise the law does not switch here; with noise, switching falls as the
# band δ grows past the noise level: the trade-off the paper's experiment 3 measures. Every
# trial's numbers are in the Parquet files:

# %%
table = sweep.read_results(out)
table.num_rows, table.column_names[:8]
