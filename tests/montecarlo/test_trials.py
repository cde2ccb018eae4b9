"""map_trials: any trial function on the local, processes and Dask backends, bit-identical across them.

(1) a cheap pure function gives the same dict on every backend, number of workers and chunk size;
(2) torque_trials of the torque-level Panda is bit-identical across local, processes and Dask;
(3) bad inputs are one-line ValueErrors; (4) Ctrl-C propagates after the workers are stopped.
The trial functions are top-level so that spawned workers can import them.
"""

from __future__ import annotations

import functools
import os
import signal
import time

import numpy as np
import pytest

from dqhybrid.montecarlo import map_trials
from dqhybrid.montecarlo import trials as T


def _cheap(ids, *, seed):
    """Per trial: its id, a 2-D block of its own stream, and a reduction of it (float and int outputs)."""
    z = np.stack([np.random.default_rng([seed, int(i)]).standard_normal((2, 3)) for i in ids])
    return {"trial": ids.copy(), "z": z, "s": z.sum(axis=(1, 2)), "n": (z > 0).sum(axis=(1, 2))}


def _interrupt_then_sleep(ids, *, pid):
    """Send the parent (the test process) a SIGINT, as a terminal's Ctrl-C would, then hang."""
    os.kill(pid, signal.SIGINT)
    time.sleep(60)
    return {"trial": ids}


IDS = np.array([5, 0, 3, 11, 2, 7, 1], dtype=np.int64)  # any order: the results come back in it
CHEAP = functools.partial(_cheap, seed=2017)


def _same(a, b):
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=True), k


@pytest.fixture(scope="module")
def reference():
    out = map_trials(CHEAP, IDS)
    assert out["trial"].tolist() == IDS.tolist() and out["z"].shape == (7, 2, 3)
    return out


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("backend", ["local", "processes"])
def test_a_pure_function_is_the_same_on_every_backend_workers_and_chunking(reference, backend, workers):
    for chunk in (None, 1, 3, 7, 50) if backend == "local" else (None, 3):  # (a pool per call: seconds)
        _same(map_trials(CHEAP, IDS, backend=backend, workers=workers, chunk_trials=chunk), reference)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_pure_function_is_the_same_on_dask(reference, workers):
    pytest.importorskip("distributed")
    _same(map_trials(CHEAP, IDS, backend="dask", workers=workers, chunk_trials=2), reference)


def test_a_pure_function_is_the_same_on_an_existing_scheduler(reference):
    pytest.importorskip("distributed")
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, processes=False, threads_per_worker=2, dashboard_address=None) as cluster:
        for chunk in (None, 1, 3):
            out = map_trials(CHEAP, IDS, backend="dask", scheduler=cluster.scheduler_address, chunk_trials=chunk)
            _same(out, reference)


def test_torque_trials_are_bit_identical_on_every_backend():
    pytest.importorskip("distributed")
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.robots import NEUTRAL_POSTURES, ManipulatorDynamics, franka_panda
    from dqhybrid.systems import ConstantPose

    plant = ManipulatorDynamics()
    q0 = np.array(NEUTRAL_POSTURES["franka_panda"])
    fn = functools.partial(
        T.torque_trials,
        plant=plant,
        controller=HybridHysteresis(k1=2, k2=2, delta=0.4),
        measurement=EtaGaussian(0.1),
        x0=plant.from_joints(q0),
        reference=ConstantPose(tuple(franka_panda().fkm(q0 + 0.3))),
        horizon=0.03,
        period=0.001,
        seed=11,
    )
    ids = np.arange(4)
    times = {}
    runs = {}
    for backend, chunk in (("local", None), ("processes", 1), ("dask", 3)):
        t0 = time.perf_counter()
        runs[backend] = map_trials(fn, ids, backend=backend, workers=2, chunk_trials=chunk)
        times[backend] = time.perf_counter() - t0
    print("torque_trials, 4 trials of 30 ms at 1 ms:", {k: f"{v:.2f} s" for k, v in times.items()})
    ref = runs["local"]
    assert sorted(ref) == sorted(
        [
            "trial",
            "n_switches",
            "convergence_time",
            "final_eta",
            "torque_tv",
            "torque_l2",
            "saturations",
            "torque_reversals",
            "rotation_rms",
            "translation_rms",
            "ee_rotation_travelled",
        ]
    )
    assert all(v.shape == (4,) for v in ref.values())
    assert ref["trial"].tolist() == [0, 1, 2, 3]
    assert np.all(ref["torque_l2"] > 0) and np.all(ref["torque_tv"] > 0)
    assert np.all(np.abs(ref["final_eta"]) <= 1)
    assert len(set(ref["final_eta"].tolist())) > 1  # each trial its own noise stream
    for backend in ("processes", "dask"):
        _same(runs[backend], ref)
    _same(fn(np.array([2])), {k: v[2:3] for k, v in ref.items()})  # a trial alone is the same trial


def _bad(ids, *, how):
    if how == "short":
        return {"a": np.zeros(ids.size - 1)}
    if how == "scalar":
        return {"a": 1.0}
    if how == "keys":
        return {"a": ids} if ids[0] == 0 else {"b": ids}
    if how == "dtype":
        return {"a": ids if ids[0] == 0 else ids.astype(float)}
    return [ids]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"backend": "threads"}, r"expected backend in \('local', 'processes', 'dask'\), got 'threads'"),
        ({"backend": "local", "scheduler": "tcp://127.0.0.1:1"}, "scheduler is only meaningful with backend='dask'"),
        ({"trial_ids": [0, 1.5]}, "expected integer trial ids, got dtype float64"),
        ({"trial_ids": [True, False]}, "expected integer trial ids, got dtype bool"),
        ({"trial_ids": ["a"]}, "expected integer trial ids"),
        ({"trial_ids": [0, -1]}, r"expected trial ids >= 0, got -1"),
        ({"trial_ids": [0, 3, 1, 3]}, "expected distinct trial ids, got 3 more than once"),
        ({"trial_ids": []}, "expected at least one trial id"),
        ({"trial_ids": [[0, 1]]}, r"expected trial_ids a 1-D sequence of integers, got shape \(1, 2\)"),
        ({"trial_ids": [2**70]}, "expected integer trial ids"),
        ({"workers": 0}, "expected workers an integer >= 1 or None, got 0"),
        ({"workers": 1.5}, "expected workers an integer >= 1 or None, got 1.5"),
        ({"chunk_trials": 0}, "expected chunk_trials an integer >= 1 or None, got 0"),
        ({"chunk_trials": True}, "expected chunk_trials an integer >= 1 or None, got True"),
        ({"fn": functools.partial(_bad, how="short")}, r"fn's 'a' has shape \(1,\) for the 2 trials 0\.\.1: "),
        ({"fn": functools.partial(_bad, how="scalar")}, r"fn's 'a' has shape \(\) for the 2 trials 0\.\.1"),
        ({"fn": functools.partial(_bad, how="keys")}, r"returned the keys \['b'\] for trials 2\.\.3 but \['a'\]"),
        ({"fn": functools.partial(_bad, how="dtype")}, r"fn's 'a' is float64 \(\) per trial for trials 2\.\.3"),
        ({"fn": functools.partial(_bad, how="list")}, "fn returned a list for trials 0..1, expected a dict"),
    ],
)
def test_bad_inputs_are_one_line_value_errors(kwargs, match):
    args = {"fn": CHEAP, "trial_ids": [0, 1, 2, 3], "chunk_trials": 2, **kwargs}
    with pytest.raises(ValueError, match=match) as info:
        map_trials(args.pop("fn"), args.pop("trial_ids"), **args)
    assert "\n" not in str(info.value) and str(info.value).startswith("map_trials: ")


def test_a_bad_result_on_a_worker_is_the_same_error():
    with pytest.raises(ValueError, match=r"returned the keys \['b'\] for trials 2\.\.3 but \['a'\]|keys \['a'\] for"):
        map_trials(functools.partial(_bad, how="keys"), [0, 1, 2, 3], backend="processes", workers=2, chunk_trials=2)


def test_an_unreachable_scheduler_is_a_scheduler_error(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(T, "SCHEDULER_TIMEOUT_S", 0.5)
    with pytest.raises(
        T.SchedulerError, match=r"^cannot reach the Dask scheduler at tcp://127\.0\.0\.1:1 within 0\.5 s"
    ):
        map_trials(CHEAP, [0, 1], backend="dask", scheduler="tcp://127.0.0.1:1")


@pytest.mark.parametrize("backend", ["processes", "dask"])
def test_ctrl_c_propagates_after_the_workers_are_stopped(backend):
    if backend == "dask":
        pytest.importorskip("distributed")
    fn = functools.partial(_interrupt_then_sleep, pid=os.getpid())
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        map_trials(fn, [0, 1], backend=backend, workers=1, chunk_trials=1)
    assert time.perf_counter() - t0 < 30  # not after the chunk's 60 s: nothing waited for it
