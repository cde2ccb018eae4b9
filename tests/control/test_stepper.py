"""``dqhybrid.control.Stepper``: the law a robot calls gives what ``simulate`` gave, sample by sample.

A run of :func:`dqhybrid.systems.simulate` (numpy and compiled backends, noisy measurements, a
constant and a moving reference, kinematic and wrench-level laws) is replayed: its saved
measurements ``run.y[k]`` fed at ``run.t[k]`` into a fresh stepper must give ``run.u[k]`` and the
memory ``run.memory[k + 1]``. Against the compiled backend bit for bit (the same kernels compiled
with the same flags); against the numpy backend bit for bit on the numpy path, within 1e-12 on
the compiled one (the paths agree to round-off, ``dqhybrid.jit``).
"""

from __future__ import annotations

import re
import tracemalloc
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import (
    Controller,
    Discontinuous,
    EtaGaussian,
    HybridHysteresis,
    HybridPoseWrench,
    MayhewSanfeliceTeel,
    Stepper,
)
from dqhybrid.control import stepper as S
from dqhybrid.control.noise import Sensors, TwistGaussian
from dqhybrid.params import param
from dqhybrid.systems import ConstantPose, RigidBodyDynamics, RigidBodyKinematics, ScrewMotion, simulate

ROOT = Path(__file__).resolve().parents[2]
INERTIA = ((1.0, 0.0, 0.0), (0.0, 1.5, 0.0), (0.0, 0.0, 2.0))
PERIOD = 0.01
# near the double cover's ambiguity (eta ~ 0.07) so that noise makes the hybrid laws switch
X0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 3.0), [1, 0, 0], frame="body")

REFERENCES = {
    "constant": ConstantPose(tuple(A.from_rotation_translation(A.quat_from_axis_angle([1, 0, 0], 0.4), [0, 1, 0]))),
    "screw": ScrewMotion(twist=(0.1, 0.2, 0.5, 0.3, 0.0, 0.1)),
}


def _kinematic(law):
    return RigidBodyKinematics(), law, X0, EtaGaussian(std=0.3)


def _wrench(law):
    body = RigidBodyDynamics(mass=2.0, inertia=INERTIA)
    return body, law, np.concatenate([X0, 0.1 * np.ones(6)]), Sensors(EtaGaussian(0.1), TwistGaussian(0.02, 0.02))


CASES = {
    "hybrid": lambda: _kinematic(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)),
    "discontinuous": lambda: _kinematic(Discontinuous(k=1.0)),
    "hybrid_wrench": lambda: _wrench(
        HybridPoseWrench(c=4.0, k_p=2.0, k_omega=3.0, k_v=3.0, delta=0.4, mass=2.0, inertia=INERTIA)
    ),
    "mst": lambda: _wrench(MayhewSanfeliceTeel(c=4.0, k_omega=3.0, delta=0.4, inertia=INERTIA, torque_limit=5.0)),
}


def _replay(stepper, run):
    u = np.empty_like(run.u)
    m = np.empty((run.u.shape[0],) + run.memory.shape[1:])
    for k in range(run.u.shape[0]):
        stepper(run.t[k], run.y[k], out=u[k])
        m[k] = stepper.memory
    return u, m


@pytest.mark.parametrize("ref", sorted(REFERENCES))
@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_the_stepper_replays_simulate(backend, case, ref):
    plant, law, x0, meas = CASES[case]()
    reference = REFERENCES[ref]
    run = simulate(plant, law, x0, 3.0, period=PERIOD, measurement=meas, reference=reference, seed=7, backend=backend)
    assert run.backend == backend and run.u.shape[0] == 300
    compiled = Stepper(law, period=PERIOD, reference=reference)
    assert compiled.compiled and compiled.backend == "compiled"
    u, m = _replay(compiled, run)
    if backend == "compiled":  # the same kernels, the same flags: the same bits
        assert np.array_equal(u, run.u) and np.array_equal(m, run.memory[1:])
    else:  # the compiled kernels against the numpy methods: round-off (0 on the machines we ran)
        np.testing.assert_allclose(u, run.u, rtol=0, atol=1e-12)
        assert np.array_equal(m, run.memory[1:])
        u, m = _replay(Stepper(law, period=PERIOD, reference=reference, backend="numpy"), run)
        assert np.array_equal(u, run.u) and np.array_equal(m, run.memory[1:])  # the very same numpy calls
    if case != "mst":  # the hybrid laws' memory moved: the replay went through jumps
        assert len(np.unique(m)) > 1 or case == "hybrid_wrench"


def test_the_default_reference_is_simulates_identity():
    plant, law, x0, meas = CASES["hybrid"]()
    run = simulate(plant, law, x0, 1.0, period=PERIOD, measurement=meas, seed=2, backend="compiled")
    u, _ = _replay(Stepper(law, period=PERIOD), run)
    assert np.array_equal(u, run.u)


def test_the_returned_array_is_reused_and_read_only():
    s = Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), period=1e-3)
    y = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0.4])
    u1 = s(0.0, y)
    first = u1.copy()
    u2 = s(1e-3, np.array([0.8, 0, 0.6, 0, 0, 0, 0, 0.1]))
    assert np.shares_memory(u1, u2) and not np.array_equal(u2, first)  # overwritten by the next call
    with pytest.raises(ValueError, match="read-only"):
        u2[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        s.memory[0] = 1.0
    out = np.empty(6)
    assert s(2e-3, y, out=out) is out and np.array_equal(out, s(3e-3, y))


def test_a_call_allocates_no_array():
    s = Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), period=1e-3)
    y = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0.4])
    times = [k * 1e-3 for k in range(2000)]
    s(0.0, y)
    s.reset()
    numpy_only = [tracemalloc.DomainFilter(True, np.lib.tracemalloc_domain)]
    transient = []
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot().filter_traces(numpy_only)
        # the peak counts every thread's allocations (pytest-xdist's I/O thread too): the least of three
        # loops is the calls' own
        for attempt in range(3):
            if attempt:
                s.reset()  # the times start again
            tracemalloc.reset_peak()
            base, _ = tracemalloc.get_traced_memory()
            for t in times:
                s(t, y)
            _, peak = tracemalloc.get_traced_memory()
            transient.append(peak - base)
        after = tracemalloc.take_snapshot().filter_traces(numpy_only)
    finally:
        tracemalloc.stop()
    assert sum(st.size for st in after.statistics("filename")) == sum(st.size for st in before.statistics("filename"))
    assert min(transient) < 512, transient  # a few transient Python objects (the call's arguments), no arrays


@pytest.mark.parametrize(
    "y, t, match",
    [
        (np.zeros(7), 0.0, r"Expected y of shape \(8,\), got \(7,\)"),
        (np.zeros((1, 8)), 0.0, r"Expected y of shape \(8,\), got \(1, 8\)"),
        (np.array([1.0, 0, 0, np.nan, 0, 0, 0, 0]), 0.0, r"finite measurement y, got y\[3\] = nan"),
        (np.array([1.0, 0, 0, 0, 0, 0, 0, np.inf]), 0.0, r"y\[7\] = inf"),
        (np.eye(8)[0], np.nan, "Expected a finite t, got nan"),
    ],
)
@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_bad_measurements_are_refused_and_change_nothing(backend, y, t, match):
    s = Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), period=1e-3, backend=backend)
    with pytest.raises(ValueError, match=match) as err:
        s(t, y)
    assert "\n" not in str(err.value)
    assert not s.initialised and np.isnan(s.memory).all() and s.samples == 0
    s(0.0, -np.eye(8)[0])  # h = sgn(-1)
    with pytest.raises(ValueError, match=match):
        s(1.0 if t == 0.0 else t, y)
    assert s.memory[0] == -1.0 and s.samples == 1


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_time_may_not_go_back(backend):
    s = Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), period=1e-3, backend=backend)
    s(1.0, np.eye(8)[0])
    s(1.0, np.eye(8)[0])  # the same instant again is allowed
    with pytest.raises(ValueError, match=r"Expected t >= the previous call's 1.0, got 0.5"):
        s(0.5, np.eye(8)[0])
    assert s.samples == 2
    s.reset()
    s(0.5, np.eye(8)[0])
    assert s.samples == 1
    with pytest.raises(AttributeError):
        s.period = 2e-3  # another period is another stepper


def test_other_array_likes_are_converted():
    s = Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), period=1e-3)
    y = np.array([0.5, 0.5, 0.5, 0.5, 0, 0, 0, 0.25])  # exact in float32 too
    expected = s(0.0, y).copy()
    for other in (list(y), y.astype(np.float32), np.stack([y, y], axis=1)[:, 0]):
        s.reset()
        assert np.array_equal(s(0, other), expected)  # a list, float32, a strided column; an int time


def test_reset_starts_again_or_from_a_given_memory():
    law = HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)
    s = Stepper(law, period=1e-3)
    y = np.array([-0.5, 0.866, 0, 0, 0, 0, 0, 0])
    first = s(0.0, y).copy()
    assert s.memory[0] == -1.0 and s.initialised
    s.reset()
    assert not s.initialised and np.isnan(s.memory).all()
    assert np.array_equal(s(0.0, y), first)
    s.reset(memory=[1.0])  # h = 1 kept: h eta = -0.5 <= -delta jumps to sgn(eta) = -1
    assert s.initialised and s.memory[0] == 1.0
    s(0.0, y)
    assert s.memory[0] == -1.0
    with pytest.raises(ValueError, match=r"Expected a finite memory of shape \(1,\)"):
        s.reset(memory=[1.0, 2.0])


@dataclass(frozen=True)
class _Proportional(Controller):
    """A law without kernels: numpy only."""

    kind: ClassVar[str] = "test_proportional_no_kernels"

    def output(self, t, y, m, ref=None):
        return -np.asarray(y, dtype=np.float64)[..., [1, 2, 3, 5, 6, 7]]


def test_a_law_without_kernels_runs_on_numpy_or_is_refused():
    s = Stepper(_Proportional(), period=1e-3)
    assert not s.compiled and s.backend == "numpy"
    y = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0.4])
    assert np.array_equal(s(0.0, y), [-0.8, 0, 0, 0, 0, -0.4])
    assert s.memory[0] == 1.0  # the protocol's default memory
    with pytest.raises(ValueError, match=r"backend='compiled' needs kernels: the controller _Proportional has no"):
        Stepper(_Proportional(), period=1e-3, backend="compiled")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"period": 0.0}, "Expected period > 0 and finite, got 0.0"),
        ({"period": np.inf}, "Expected period > 0 and finite"),
        ({"period": 1e-3, "backend": "gpu"}, "Expected backend 'auto', 'compiled' or 'numpy', got 'gpu'"),
        ({"period": 1e-3, "n_y": 6}, "Expected n_y >= 8"),
    ],
)
def test_bad_arguments_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), **kwargs)


def test_the_wrench_laws_take_the_twist_error_too():
    s = Stepper(HybridPoseWrench(c=1.0, k_p=1.0, k_omega=1.0, k_v=1.0, delta=0.3), period=1e-3)
    assert s.n_y == 14 and s.n_output == 6
    with pytest.raises(ValueError, match=r"Expected y of shape \(14,\), got \(8,\)"):
        s(0.0, np.eye(8)[0])


def test_the_kernel_abi_is_the_compiled_backends():
    from dqhybrid import kernels
    from dqhybrid.systems.compiled import generic
    from dqhybrid.systems.reference import REFERENCE_SIZE

    # one definition of the ABI and one compile path: the stepper keeps no copy of either
    assert not hasattr(S, "SIGNATURES") and generic.SIGNATURES is kernels.SIGNATURES
    assert S.compile_kernel is kernels.compile_kernel is generic.compile_kernel
    for component, role in [("reference", "sample"), ("controller", "init"), ("controller", "update"),
                            ("controller", "output")]:  # fmt: skip
        assert (component, role) in kernels.SIGNATURES
    assert S.REFERENCE_SIZE == REFERENCE_SIZE


def test_a_shipped_laws_kernels_are_the_compiled_backends_dispatchers():
    from dqhybrid import kernels
    from dqhybrid.systems.compiled.run import component_kernels

    plant, law, _, meas = CASES["hybrid"]()
    Stepper(law, period=PERIOD)
    k = component_kernels(plant, law, meas, REFERENCES["screw"])
    compiled = kernels.compile_kernel(law.kernels["update"], "controller", "update")
    assert k.update[0] is compiled  # the same machine code in both loops
    assert compiled.py_func.__qualname__.startswith(law.kernels["update"].__name__ + "_")  # disk-cached under a tag


def test_the_realtime_page_example_runs():
    page = (ROOT / "docs" / "realtime.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", page, re.S) if b.startswith("# runnable")]
    assert len(blocks) == 1
    scope: dict = {}
    exec(compile(blocks[0], "docs/realtime.md", "exec"), scope)
    assert scope["worst"] == 0.0  # the page's claim: the stepper's commands are simulate's


# --- a law whose kernels are a user's (defined here, not in the package): compiled with plain numba.njit ---


def _toy_init(t, y, r, prm, m):
    m[0] = 1.0 if y[0] >= 0.0 else -1.0


def _toy_update(t, y, m, r, prm, mn):
    mn[0] = -m[0] if m[0] * y[0] < -prm[1] else m[0]


def _toy_output(t, y, m, r, prm, u):
    a = -prm[0] * m[0]
    b = -prm[0] * y[0]
    for c in range(3):
        u[c] = a * y[1 + c]
        u[3 + c] = b * y[5 + c] + r[8 + c]  # and the reference's angular velocity, to read r


@dataclass(frozen=True)
class _ToyLatch(Controller):
    """A toy hysteresis law with its own kernels (defined in a test file)."""

    gain: float = param(gt=0, unit="1/s", noun="a gain", doc="the law's gain")
    band: float = param(0.2, gt=0, lt=1, doc="hysteresis band")

    kind: ClassVar[str] = "test_stepper_toy_latch"
    kernels: ClassVar[dict] = {"init": _toy_init, "update": _toy_update, "output": _toy_output}

    def output(self, t, y, m, ref=None):  # pragma: no cover - the compiled path is tested
        raise NotImplementedError


def kernels_of_this_file_are_registered():
    from dqhybrid.kernels import is_kernel_module

    return is_kernel_module(_toy_output.__module__)


def test_a_users_kernels_run_compiled_as_in_simulate():
    law = _ToyLatch(gain=1.5, band=0.3)
    ref = REFERENCES["screw"]
    run = simulate(RigidBodyKinematics(), law, X0, 2.0, period=PERIOD, measurement=EtaGaussian(std=0.3),
                   reference=ref, seed=4, backend="compiled")  # fmt: skip
    s = Stepper(law, period=PERIOD, reference=ref)
    assert s.compiled and not kernels_of_this_file_are_registered()
    u, m = _replay(s, run)
    assert np.array_equal(u, run.u) and np.array_equal(m, run.memory[1:]) and len(np.unique(m)) == 2


def test_a_piecewise_reference_runs_compiled_as_in_simulate():
    from dqhybrid.systems import Waypoints

    poses = [A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], a), [a, 0, 0]) for a in (0.0, 0.5, 1.2)]
    ref = Waypoints(times=(0.0, 1.0, 2.5), poses=tuple(tuple(p) for p in poses))
    plant, law, x0, meas = CASES["hybrid"]()
    run = simulate(plant, law, x0, 2.0, period=PERIOD, measurement=meas, reference=ref, seed=5, backend="compiled")
    u, _ = _replay(Stepper(law, period=PERIOD, reference=ref), run)
    assert np.array_equal(u, run.u)
