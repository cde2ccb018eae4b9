"""A controller and a measurement model defined only in this file run everywhere, with no library edit.

Each declares its parameters once (dqhybrid.params) and registers once; from
that, the numpy backend, the compiled backend (their per-element kernels),
scenario files, sweep files, validation messages and the docs tables all
accept them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from dqhybrid.control import CONTROLLERS, MEASUREMENTS, Controller, MeasurementModel
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import ScenarioError, loads_scenario
from dqhybrid.hybrid import check_hybrid_arc
from dqhybrid.params import param
from dqhybrid.systems import RigidBodyKinematics, simulate
from dqhybrid.testing import random_unit_dual_quaternions

# --- the toy controller: a latch on the sign of eta, with its own band, driving w = -gain h [mu, eta mu'] ---


def latch_init(t, y, r, prm, m):
    m[0] = 1.0 if y[0] >= 0.0 else -1.0


def latch_update(t, y, m, r, prm, mn):
    mn[0] = -m[0] if m[0] * y[0] < -prm[1] else m[0]


def latch_output(t, y, m, r, prm, u):
    a = -prm[0] * m[0]
    b = -prm[0] * y[0]
    u[0] = a * y[1]
    u[1] = a * y[2]
    u[2] = a * y[3]
    u[3] = b * y[5]
    u[4] = b * y[6]
    u[5] = b * y[7]


def latch_lyapunov(e, m, prm):
    return 1.0 - m[0] * e[0]


@dataclass(frozen=True)
class ToyLatch(Controller):
    """A toy hysteresis law (defined in a test file)."""

    gain: float = param(gt=0, unit="1/s", noun="a gain", doc="the law's gain")
    band: float = param(0.2, gt=0, lt=1, doc="hysteresis band")

    kind: ClassVar[str] = "toy_latch"
    kernels: ClassVar[dict] = {
        "init": latch_init,
        "update": latch_update,
        "output": latch_output,
        "lyapunov": latch_lyapunov,
    }

    def initial_memory(self, t, y, ref=None):
        return np.where(np.asarray(y)[..., :1] >= 0.0, 1.0, -1.0)

    def update(self, t, y, m, ref=None):
        m = np.asarray(m, dtype=np.float64)
        return np.where(m * np.asarray(y)[..., :1] < -self.band, -m, m)

    def output(self, t, y, m, ref=None):
        y = np.asarray(y, dtype=np.float64)
        a = -self.gain * np.asarray(m)[..., 0]
        b = -self.gain * y[..., 0]
        return np.concatenate([a[..., None] * y[..., 1:4], b[..., None] * y[..., 5:8]], axis=-1)

    def lyapunov(self, e, m):
        return 1.0 - np.asarray(m)[..., 0] * np.asarray(e)[..., 0]


# --- the toy measurement model: a bias and Gaussian noise on eta ---


def bias_measure(t, e, z, s, prm, dt, y):
    for c in range(y.shape[0]):
        y[c] = e[c]
    y[0] = e[0] + prm[0] + prm[1] * z[0]


@dataclass(frozen=True)
class ToyBias(MeasurementModel):
    """A bias plus Gaussian noise on eta (defined in a test file)."""

    bias: float = param(doc="constant bias on eta")
    std: float = param(0.0, ge=0, doc="noise standard deviation")

    kind: ClassVar[str] = "toy_bias"
    n_normals: ClassVar[int] = 1
    kernels: ClassVar[dict] = {"measure": bias_measure}

    def measure(self, t, x, z=None, state=None, dt=None):
        y = np.array(np.broadcast_to(x, np.broadcast_shapes(np.shape(x), np.shape(z)[:-1] + (8,))))
        y[..., 0] = y[..., 0] + self.bias + self.std * np.asarray(z)[..., 0]
        return y, state


@pytest.fixture(autouse=True)
def registered():
    CONTROLLERS.register(ToyLatch)
    MEASUREMENTS.register(ToyBias)
    yield
    CONTROLLERS.unregister("toy_latch")
    MEASUREMENTS.unregister("toy_bias")


X0 = random_unit_dual_quaternions(np.random.default_rng(8), (16,))


def _run(backend, **kw):
    return simulate(
        RigidBodyKinematics(),
        ToyLatch(1.5, 0.25),
        X0,
        2.0,
        period=0.01,
        measurement=ToyBias(0.05, 0.3),
        seed=21,
        backend=backend,
        **kw,
    )


def test_the_toy_components_run_on_numpy_and_compiled_alike():
    a = _run("numpy")
    b = _run("compiled")
    assert (a.backend, b.backend) == ("numpy", "compiled")
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(b.memory, a.memory)
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-12)
    assert a.n_switches.sum() > 0  # the comparison includes switches
    for f in ("n_switches", "convergence_time", "first_switch_time", "v_increases"):
        np.testing.assert_array_equal(getattr(b.summary, f), getattr(a.summary, f))
    np.testing.assert_allclose(b.summary.effort, a.summary.effort, rtol=1e-12)
    s = _run("compiled", save="summary", noise_source="pcg64")
    np.testing.assert_array_equal(s.summary.n_switches, b.summary.n_switches)
    check_hybrid_arc(a[3].hybrid_arc(), a[3].hybrid_system())


def test_auto_picks_the_compiled_backend_for_them():
    assert _run("auto").backend == "compiled"


def test_their_declarations_check_construction():
    with pytest.raises(ValueError, match=r"Expected gain > 0 and finite, got -1\.0"):
        ToyLatch(-1.0)
    with pytest.raises(ValueError, match=r"Expected band in \(0, 1\) and finite"):
        ToyLatch(1.0, band=2.0)
    with pytest.raises(ValueError, match=r"Expected std >= 0 and finite"):
        ToyBias(0.1, -1.0)


SCENARIO = """
[scenario]
name = "toy"
horizon = 2.0
seed = 21

[plant]
kind = "rigid_body"
initial_pose = {pose}

[controller]
kind = "toy_latch"
gain = 1.5
band = 0.25

[sampling]
period = 0.01
backend = "{backend}"

[noise]
kind = "toy_bias"
bias = 0.05
std = 0.3
"""


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_they_run_from_a_scenario_file(backend):
    text = SCENARIO.format(pose=[float(v) for v in X0[0]], backend=backend)
    r = run_scenario(loads_scenario(text, "toy.toml"))
    ref = simulate(
        RigidBodyKinematics(),
        ToyLatch(1.5, 0.25),
        X0[0],
        2.0,
        period=0.01,
        measurement=ToyBias(0.05, 0.3),
        seed=21,
        backend=backend,
    )
    np.testing.assert_array_equal(r.arrays["x_e"], ref.x)
    assert r.info["backend"] == backend and r.metrics["n_switches"] == ref.n_switches
    # the file is validated from the declarations too
    with pytest.raises(ScenarioError, match=r"^bad\.toml: controller\.band = 1\.5: expected a number in \(0, 1\)$"):
        loads_scenario(text.replace("band = 0.25", "band = 1.5"), "bad.toml")
    with pytest.raises(ScenarioError, match=r"^bad\.toml: noise\.bias = None: expected a number \(missing\)$"):
        loads_scenario(text.replace("bias = 0.05\n", ""), "bad.toml")
    with pytest.raises(ScenarioError, match=r"controller\.gian = 1\.5: expected one of the keys \['band', 'gain'\]"):
        loads_scenario(text.replace("gain = 1.5", "gian = 1.5"), "bad.toml")


def test_they_run_in_a_sweep_file(tmp_path):
    from dqhybrid.montecarlo import sweep as S

    text = """
seed = 3
trials = 4
chunk_trials = 2

[base]
controller = { kind = "toy_latch", gain = 1.5 }
noise = { kind = "toy_bias", bias = 0.05, std = 0.3 }
period = 0.01
horizon = 0.5
initial = { kind = "uniform_random", translation_scale = 0.5 }

[grid]
"controller.band" = [0.1, 0.4]
"noise.bias" = [0.0, 0.1]
"""
    spec = S.parse_sweep(text, "toy_sweep.toml")
    assert spec.n_cells == 4
    S.run_sweep(spec, tmp_path / "o")
    df = S.read_results(tmp_path / "o").to_pandas()
    assert len(df) == 16 and set(df["controller.band"]) == {0.1, 0.4}
    with pytest.raises(S.SweepError, match=r"grid\.controller\.band = 1\.2: expected a number in \(0, 1\)"):
        S.parse_sweep(text.replace("[0.1, 0.4]", "[0.1, 1.2]"), "bad.toml")


def test_the_docs_tables_list_them():
    md = CONTROLLERS.markdown()
    assert "### `toy_latch`: ToyLatch" in md and "| `band` | real in (0, 1) | – | `0.2` | hysteresis band |" in md
    assert "| `bias` | real | – | required | constant bias on eta |" in MEASUREMENTS.markdown()
