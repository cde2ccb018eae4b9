"""simulate's grouped options (SaveAt, SolverOptions, Convergence, Execution), its Backend protocol and the
deprecated keywords they replace."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian, HybridHysteresis, HybridPoseWrench, NoNoise
from dqhybrid.robots import ManipulatorKinematics
from dqhybrid.systems import (
    Backend,
    Convergence,
    Execution,
    RigidBodyDynamics,
    RigidBodyKinematics,
    SaveAt,
    Solution,
    SolverOptions,
    simulate,
)
from dqhybrid.systems.backend import ADAPTERS, Job
from dqhybrid.systems.simulate import DEPRECATED_KEYWORDS, MAX_SAVE_BYTES, RunTooLargeError

BODY = RigidBodyKinematics()
LAW = HybridHysteresis(1.0, 1.0, 0.3)
X0 = A.normalize(np.array([0.05, 0.7, 0.1, 0.7, 0.3, -0.2, 0.1, 0.4]))
BATCH = A.normalize(np.random.default_rng(3).normal(size=(5, 8)))
FIELDS = ("t", "j", "x", "error", "memory", "u", "y")


def same(a: Solution, b: Solution) -> None:
    """Bit-identical samples, summaries and termination."""
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert a.termination == b.termination and a.backend == b.backend and a.seed == b.seed
    if a.summary is not None or b.summary is not None:
        for k, v in vars(a.summary).items():
            np.testing.assert_array_equal(v, getattr(b.summary, k), err_msg=f"summary.{k}")


def deprecated(fn, *args, **kw):
    """``fn(*args, **kw)`` and the messages of the DeprecationWarnings it gave."""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        out = fn(*args, **kw)
    return out, [str(x.message) for x in w if issubclass(x.category, DeprecationWarning)]


# --- the option objects ---------------------------------------------------------------------------


def test_defaults_are_the_old_keywords_defaults():
    assert SaveAt() == SaveAt(save="all", max_bytes=MAX_SAVE_BYTES)
    assert SolverOptions() == SolverOptions(rtol=1e-9, atol=1e-12, max_step=math.inf, max_jumps=100_000)
    assert Convergence() == Convergence(angle_tol=1e-2, translation_tol=1e-2)
    assert Execution() == Execution(threads=None, block=128, chunk_steps=None, progress=None)


def test_options_are_frozen_with_a_readable_repr():
    assert repr(SaveAt(save="summary")) == "SaveAt(save='summary', max_bytes=4294967296)"
    assert (
        repr(SolverOptions(max_step=0.01)) == "SolverOptions(rtol=1e-09, atol=1e-12, max_step=0.01, max_jumps=100000)"
    )
    assert repr(Convergence(1e-3)) == "Convergence(angle_tol=0.001, translation_tol=0.01)"
    assert repr(Execution(threads=2)) == "Execution(threads=2, block=128, chunk_steps=None, progress=None)"
    with pytest.raises(dataclasses.FrozenInstanceError):
        SaveAt().save = "summary"  # type: ignore[misc]
    assert hash(Convergence()) == hash(Convergence())  # usable as a key


@pytest.mark.parametrize(
    "build, exc, match",
    [
        (lambda: SaveAt(save="some"), ValueError, r"SaveAt.save to be one of \('all', 'summary'\), got 'some'"),
        (lambda: SaveAt(save=None), ValueError, r"SaveAt.save to be one of"),
        (lambda: SaveAt(max_bytes=0), ValueError, r"SaveAt.max_bytes > 0 \(bytes; inf: no cap\), got 0"),
        (lambda: SaveAt(max_bytes="4GiB"), TypeError, r"SaveAt.max_bytes to be a real number .* got str '4GiB'"),
        (lambda: SolverOptions(rtol=0.0), ValueError, r"SolverOptions.rtol > 0, got 0.0"),
        (lambda: SolverOptions(rtol=math.nan), ValueError, r"SolverOptions.rtol > 0, got nan"),
        (lambda: SolverOptions(atol=-1e-12), ValueError, r"SolverOptions.atol >= 0, got -1e-12"),
        (lambda: SolverOptions(max_step=0), ValueError, r"SolverOptions.max_step > 0"),
        (lambda: SolverOptions(max_jumps=-1), ValueError, r"SolverOptions.max_jumps >= 0, got -1"),
        (lambda: SolverOptions(max_jumps=1.5), TypeError, r"SolverOptions.max_jumps to be an integer >= 0, got float"),
        (lambda: SolverOptions(rtol=True), TypeError, r"SolverOptions.rtol to be a real number"),
        (lambda: Convergence(angle_tol=-0.1), ValueError, r"Convergence.angle_tol >= 0 \(rad\), got -0.1"),
        (lambda: Convergence(translation_tol=math.nan), ValueError, r"Convergence.translation_tol >= 0, got nan"),
        (lambda: Execution(threads=0), ValueError, r"Execution.threads >= 1, got 0"),
        (lambda: Execution(threads=2.0), TypeError, r"Execution.threads to be an integer or None >= 1, got float"),
        (lambda: Execution(block=0), ValueError, r"Execution.block >= 1, got 0"),
        (lambda: Execution(chunk_steps=0), ValueError, r"Execution.chunk_steps >= 1, got 0"),
        (lambda: Execution(progress="bar"), TypeError, r"Execution.progress to be None or a callable"),
    ],
)
def test_bad_option_values_name_the_field_the_value_and_what_is_allowed(build, exc, match):
    with pytest.raises(exc, match=match):
        build()


def test_options_take_numpy_numbers_and_infinities():
    assert Execution(threads=np.int64(2), block=np.int32(8)).block == 8
    assert Convergence(np.float64(np.pi), math.inf).translation_tol == math.inf
    assert SaveAt(max_bytes=math.inf).max_bytes == math.inf


def test_an_option_of_the_wrong_type_is_refused():
    with pytest.raises(TypeError, match=r"Expected saveat to be a SaveAt, got str 'summary'"):
        simulate(BODY, LAW, X0, 0.1, period=0.01, saveat="summary")
    with pytest.raises(TypeError, match=r"Expected solver to be a SolverOptions, got Convergence"):
        simulate(BODY, LAW, X0, 0.1, solver=Convergence())


# --- the deprecated keywords ----------------------------------------------------------------------


def test_every_deprecated_keyword_maps_to_a_field_of_its_option():
    kinds = {"saveat": SaveAt, "solver": SolverOptions, "convergence": Convergence, "execution": Execution}
    for old, (key, field) in DEPRECATED_KEYWORDS.items():
        assert field in {f.name for f in dataclasses.fields(kinds[key])}, old
    assert len(DEPRECATED_KEYWORDS) == 12


def test_a_deprecated_keyword_warns_naming_its_option_and_gives_the_same_run():
    kw = dict(period=0.01, measurement=EtaGaussian(0.1), seed=4, backend="numpy")
    calls: list[tuple[int, int]] = []
    old, msgs = deprecated(
        simulate,
        BODY,
        LAW,
        BATCH,
        1.0,
        save="summary",
        angle_tol=4.0,
        translation_tol=math.inf,
        progress=lambda done, total: calls.append((done, total)),
        **kw,
    )
    assert msgs == [
        "simulate(save=...) is deprecated: pass saveat=SaveAt(save=...)",
        "simulate(angle_tol=...) is deprecated: pass convergence=Convergence(angle_tol=...)",
        "simulate(translation_tol=...) is deprecated: pass convergence=Convergence(translation_tol=...)",
        "simulate(progress=...) is deprecated: pass execution=Execution(progress=...)",
    ]
    assert calls and calls[-1] == (100, 100)
    new, none = deprecated(
        simulate,
        BODY,
        LAW,
        BATCH,
        1.0,
        saveat=SaveAt(save="summary"),
        convergence=Convergence(4.0, math.inf),
        **kw,
    )
    assert none == [] and new.x.shape[0] == 0
    same(old, new)
    default = simulate(BODY, LAW, BATCH, 1.0, saveat=SaveAt(save="summary"), **kw)
    assert np.all(np.isnan(default.summary.convergence_time)) and np.all(new.summary.convergence_time == 0.0)


def test_the_warning_points_at_the_caller():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        simulate(BODY, LAW, X0, 0.05, period=0.01, backend="numpy", save="summary")
    (dep,) = [x for x in w if issubclass(x.category, DeprecationWarning)]
    assert dep.filename == __file__


def test_an_old_keyword_and_its_option_together_is_an_error():
    with pytest.raises(
        TypeError, match=r"both rtol= \(deprecated\) and solver=: give solver=SolverOptions\(rtol=...\)"
    ):
        simulate(BODY, LAW, X0, 0.1, rtol=1e-6, solver=SolverOptions(atol=1e-9))
    with pytest.raises(TypeError, match=r"both save= \(deprecated\) and saveat="):
        simulate(BODY, LAW, X0, 0.1, period=0.01, save="summary", saveat=SaveAt())  # an explicit default too
    # an old keyword of one group with the option object of another is fine
    sol, msgs = deprecated(
        simulate, BODY, LAW, X0, 0.1, period=0.01, backend="numpy", save="summary", convergence=Convergence(0.5)
    )
    assert sol.x.shape[0] == 0 and len(msgs) == 1


def test_an_unknown_keyword_is_still_a_type_error():
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'perod'"):
        simulate(BODY, LAW, X0, 0.1, perod=0.01)


def test_a_bad_old_keyword_value_gets_the_option_s_error():
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match=r"save to be one of \('all', 'summary'\)"):
        simulate(BODY, LAW, X0, 0.1, period=0.01, save="some")
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match=r"Execution.threads >= 1"):
        simulate(BODY, LAW, X0, 0.1, period=0.01, threads=0)


# --- bit-identical on every backend ---------------------------------------------------------------


def test_numpy_old_keywords_and_options_are_bit_identical():
    kw = dict(period=0.01, measurement=EtaGaussian(0.2), seed=7, backend="numpy")
    old, msgs = deprecated(simulate, BODY, LAW, BATCH, 1.5, angle_tol=0.02, translation_tol=0.03, **kw)
    assert len(msgs) == 2
    same(old, simulate(BODY, LAW, BATCH, 1.5, convergence=Convergence(0.02, 0.03), **kw))


def test_compiled_old_keywords_and_options_are_bit_identical():
    kw = dict(period=0.01, measurement=EtaGaussian(0.2), seed=7, backend="compiled")
    old, msgs = deprecated(
        simulate, BODY, LAW, BATCH, 1.5, threads=1, block=2, chunk_steps=16, angle_tol=0.02, save="all", **kw
    )
    assert len(msgs) == 5
    new = simulate(
        BODY,
        LAW,
        BATCH,
        1.5,
        execution=Execution(threads=1, block=2, chunk_steps=16),
        convergence=Convergence(angle_tol=0.02),
        **kw,
    )
    assert new.backend == "compiled"
    same(old, new)
    # the execution settings are performance only
    same(new, simulate(BODY, LAW, BATCH, 1.5, convergence=Convergence(angle_tol=0.02), **kw))


def test_continuous_old_keywords_and_options_are_bit_identical():
    law = HybridHysteresis(5.0, 5.0, 0.95, h0=1)
    old, msgs = deprecated(simulate, BODY, law, X0, 1.0, rtol=1e-8, atol=1e-11, max_step=0.05, max_jumps=50)
    assert msgs == [
        f"simulate({k}=...) is deprecated: pass solver=SolverOptions({k}=...)"
        for k in ("rtol", "atol", "max_step", "max_jumps")
    ]
    new = simulate(BODY, law, X0, 1.0, solver=SolverOptions(rtol=1e-8, atol=1e-11, max_step=0.05, max_jumps=50))
    assert new.backend == "continuous" and new.arc is not None
    same(old, new)
    coarse = simulate(BODY, law, X0, 1.0, solver=SolverOptions(rtol=1e-3, max_step=0.5))
    assert coarse.t.shape != new.t.shape  # the options reach the solver


def test_max_bytes_caps_a_run_before_it_starts():
    with pytest.raises(RunTooLargeError, match=r"above max_save_bytes = 1 KiB: keep summaries only"):
        simulate(BODY, LAW, X0, 10.0, period=0.01, saveat=SaveAt(max_bytes=1024))
    with pytest.warns(DeprecationWarning, match="saveat=SaveAt\\(max_bytes=...\\)"), pytest.raises(RunTooLargeError):
        simulate(BODY, LAW, X0, 10.0, period=0.01, max_save_bytes=1024)
    sol = simulate(BODY, LAW, X0, 10.0, period=0.01, backend="numpy", saveat=SaveAt("summary", max_bytes=1024))
    assert sol.summary is not None and sol.x.shape[0] == 0


def test_the_continuous_backend_refuses_a_summary_only_run():
    with pytest.raises(ValueError, match=r"saves the whole arc: SaveAt\(save='all'\)"):
        simulate(BODY, LAW, X0, 1.0, saveat=SaveAt(save="summary"))


# --- the Backend protocol -------------------------------------------------------------------------


def _problem(**kw):
    """The Problem simulate builds, caught at the adapter it picks."""
    seen = {}
    numpy = ADAPTERS["numpy"]
    real = type(numpy).ready

    def spy(self, problem):
        seen["p"] = problem
        return real(self, problem)

    try:
        type(numpy).ready = spy  # type: ignore[method-assign]
        simulate(BODY, LAW, X0, 0.05, period=0.01, backend="numpy", **kw)
    finally:
        type(numpy).ready = real  # type: ignore[method-assign]
    return seen["p"]


def test_every_adapter_follows_the_backend_protocol():
    assert set(ADAPTERS) == {"numpy", "compiled", "hosted", "continuous"}
    for name, adapter in ADAPTERS.items():
        assert isinstance(adapter, Backend) and adapter.name == name


def test_ready_says_why_a_backend_cannot_run_a_problem():
    p = _problem(saveat=SaveAt(save="summary"), convergence=Convergence(0.3))
    assert p.n == 5 and p.period == 0.01 and p.saveat.save == "summary" and p.convergence.angle_tol == 0.3
    assert isinstance(ADAPTERS["compiled"].ready(p), Job)
    assert "leave period unset" in ADAPTERS["continuous"].ready(p)
    assert "backend='hosted' needs a plant with hosted()" in ADAPTERS["hosted"].ready(p)
    arm = dataclasses.replace(p, plant=ManipulatorKinematics(joint_limits="none"), x0=np.zeros(6) + 0.3)
    assert "the plant ManipulatorKinematics has no compiled kernels" in ADAPTERS["compiled"].ready(arm)
    continuous = dataclasses.replace(p, period=None, n=0, saveat=SaveAt())
    assert "needs a sample period" in ADAPTERS["numpy"].ready(continuous)


def test_a_job_runs_on_its_backend_as_simulate_runs_it():
    p = _problem(saveat=SaveAt(save="summary"))
    job = ADAPTERS["numpy"].ready(p)
    assert isinstance(job, Job)
    same(
        ADAPTERS["numpy"].run(job),
        simulate(BODY, LAW, X0, 0.05, period=0.01, backend="numpy", saveat=SaveAt(save="summary")),
    )


# --- the library's own calls use the options ------------------------------------------------------


def test_the_library_s_own_runs_give_no_deprecation_warning():
    from dqhybrid.experiments.core import runs as _runs
    from dqhybrid.montecarlo.kernel import run_batch

    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        s = run_batch(LAW, NoNoise(), X0, 0.1, 0.01, seed=0, trial_ids=range(3), threads=1, block=2, chunk_steps=4)
        b = _runs.batch(BODY, LAW, NoNoise(), X0, 0.1, 0.01, seed=0, n=2, save="summary", angle_tol=0.5)
        c = _runs.wrench_cell(
            RigidBodyDynamics(),
            HybridPoseWrench(c=1.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=0.1, h0=1),
            NoNoise(),
            np.concatenate([X0, np.zeros(6)]),
            0.05,
            0.01,
            seed=0,
            n=2,
        )
    assert s.n_switches.shape == (3,) and b.x.shape[0] == 0 and c["n_switches"].shape == (2,)
