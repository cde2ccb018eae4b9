"""The toy plugin end to end, in a fresh interpreter (run by test_plugins.py with the plugin on sys.path).

Usage: ``python end_to_end.py SCENARIO_DIR OUT_DIR``. Prints ``OK`` last; any failed check raises.
dqhybrid is not edited: the plugin's entry point is all that tells dqhybrid about it.
"""

import contextlib
import io
import json
import sys
import warnings
from pathlib import Path

import numpy as np

scenarios, out = Path(sys.argv[1]), Path(sys.argv[2])

# --- lazily: importing dqhybrid and its registries loads no plugin, nor does a name they have
import dqhybrid  # noqa: E402
import dqhybrid.experiments.paper  # noqa: E402, F401 - lists EXPERIMENTS while it is imported: the plugins wait
from dqhybrid import plugins  # noqa: E402
from dqhybrid.control import CONTROLLERS  # noqa: E402

assert CONTROLLERS["hybrid"] is not None
assert "dqhybrid_toy" not in sys.modules and plugins.plugins() == (), plugins.plugins()
# the first name the registry lacks loads every plugin, once
assert "toy_latch" in CONTROLLERS and "dqhybrid_toy" in sys.modules
(toy,) = plugins.plugins()
assert toy.ok and toy.distribution == "dqhybrid-toy 0.1.0", toy
assert sorted(toy.registered) == [
    ("controller", "toy_latch"),
    ("experiment", "toy_lag"),
    ("noise", "toy_bias"),
    ("plant", "lagged_body"),
    ("robot", "toy_arm"),
], toy.registered
assert CONTROLLERS.origin("toy_latch") == toy.label and CONTROLLERS.origin("hybrid") == "dqhybrid"
assert dqhybrid.__file__  # the tree under test

# --- the Python API: simulate with each component
from dqhybrid.control import MEASUREMENTS  # noqa: E402
from dqhybrid.robots import ROBOTS, ManipulatorKinematics  # noqa: E402
from dqhybrid.systems import PLANTS, RigidBodyKinematics, simulate  # noqa: E402
from dqhybrid.testing import random_unit_dual_quaternions  # noqa: E402

law, noise = CONTROLLERS["toy_latch"](gain=1.5, band=0.25), MEASUREMENTS["toy_bias"](bias=0.05, std=0.3)
x0 = random_unit_dual_quaternions(np.random.default_rng(8), (6,))
with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # the numpy backend's notices
    runs = {
        b: simulate(RigidBodyKinematics(), law, x0, 1.0, period=0.01, measurement=noise, seed=2, backend=b)
        for b in ("numpy", "compiled")
    }
    assert runs["compiled"].backend == "compiled"  # the plugin's kernels compiled, from outside the tree
    np.testing.assert_allclose(runs["compiled"].x, runs["numpy"].x, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(runs["compiled"].memory, runs["numpy"].memory)

    lagged = PLANTS["lagged_body"](tau=0.2)
    state = np.concatenate([x0, np.zeros((6, 6))], axis=-1)
    sol = simulate(lagged, law, state, 6.0, period=0.02, seed=2)
    assert sol.x.shape[-1] == 14 and np.all(np.abs(sol.error[-1, :, 0]) > 0.99), sol.error[-1, :, 0]
    # the lag: a constant command reaches the twist as 1 - exp(-t / tau)
    step = lagged.step(np.r_[np.eye(8)[0], np.zeros(6)], np.r_[1.0, 0, 0, 0, 0, 0], 0.2)
    np.testing.assert_allclose(step[8], 1.0 - np.exp(-1.0), rtol=1e-14)

    arm = ROBOTS["toy_arm"](reach=0.5)
    assert arm.n_joints == 3 and ROBOTS.schema("toy_arm")[0].name == "reach"
    theta = np.array([0.3, -0.4, 0.5])
    sol = simulate(ManipulatorKinematics(arm), law, theta, 0.2, period=0.01, seed=1)
    assert sol.x.shape[-1] == 3 and np.all(np.isfinite(sol.x))

# --- the CLI, in this process: a scenario file, a sweep, reproduce --only, the plugins listing
from dqhybrid.cli.main import main  # noqa: E402


def cli(*argv):
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        rc = main(list(argv))
    assert rc == 0, (argv, rc, text.getvalue())
    return text.getvalue()


for name in ("toy_lag", "toy_arm"):
    cli("run", str(scenarios / f"{name}.toml"), "--out", str(out / name), "--no-figures", "--quiet")
    metrics = json.loads((out / name / "metrics.json").read_text())
    assert "n_switches" in json.dumps(metrics), metrics
manifest = json.loads((out / "toy_lag" / "manifest.json").read_text())
assert "lagged_body" in json.dumps(manifest) and "toy_latch" in json.dumps(manifest)

cli("sweep", str(scenarios / "toy_sweep.toml"), "--out", str(out / "sweep"), "--no-plots", "--quiet")
import pandas as pd  # noqa: E402

table = pd.read_csv(out / "sweep" / "summary.csv")
assert sorted(zip(table["controller.gain"], table["plant.tau"])) == [(0.5, 0.05), (0.5, 0.2), (2.0, 0.05), (2.0, 0.2)]

cli("reproduce", "--only", "toy_lag", "--quick", "--out", str(out / "report"), "--quiet")
report = json.loads((out / "report" / "report.json").read_text())
(verdict,) = [v for v in report["verdicts"] if v["id"] == "TOY1"]
assert verdict["experiment"] == "toy_lag" and "holds" in verdict["verdict"], verdict
assert "## Beyond the paper: the toy plugin" in (out / "report" / "report.md").read_text()

listing = cli("plugins")
assert listing.splitlines()[0] == "toy = dqhybrid_toy  (dqhybrid-toy 0.1.0)", listing
for line in ("controller: toy_latch", "noise: toy_bias", "plant: lagged_body", "robot: toy_arm", "experiment: toy_lag"):
    assert f"  {line}" in listing.splitlines(), listing
print("OK")
