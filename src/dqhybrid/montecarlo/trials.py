r"""Monte Carlo over trials for any plant: :func:`map_trials` on the local, processes and Dask backends.

:func:`map_trials` cuts a sequence of trial ids into chunks of consecutive
ids, runs a *trial function* ``fn(chunk) -> {name: array}`` on each chunk
(each array's first axis the chunk's trials) on one of the backends of the
sweeps (:mod:`dqhybrid.montecarlo.sweep`), and concatenates the arrays in the
order of the given ids:

* ``"local"``: in this process, the chunks in order;
* ``"processes"``: a :class:`concurrent.futures.ProcessPoolExecutor` of the
  ``forkserver`` start method (``spawn`` where there is none): never ``fork``,
  which copies a parent's numba threading layer and engines' state into the
  workers mid-use;
* ``"dask"``: a loopback ``distributed`` cluster of processes, or the
  scheduler at ``scheduler=`` (which must answer within
  :data:`SCHEDULER_TIMEOUT_S`; :class:`SchedulerError` otherwise), as
  :func:`~dqhybrid.montecarlo.sweep.run_sweep` does.

A trial function whose trial ``i`` depends on ``i`` alone (its noise, its
initial state drawn from the stream of ``(seed, i)``, as
:func:`dqhybrid.systems.simulate` does with ``trial_ids``) gives results
that do not depend on the backend, the number of workers or the chunk size,
to the bit. ``fn`` must be picklable for the parallel backends: a top-level
function, or a :func:`functools.partial` of one (its bound arguments are
pickled too; :class:`~dqhybrid.robots.ManipulatorDynamics` pickles by
rebuilding from its parameters). As with any pool of spawned processes, a
script that runs them must guard its entry point (``if __name__ ==
"__main__":``): the workers import the main module.

On Ctrl-C (or any error) the pending chunks are cancelled, the workers
stopped (they ignore SIGINT, so the terminal shows one traceback) and the
exception propagates.

:func:`torque_trials` is the trial function of a closed loop of a
torque-level arm: switches, convergence time, final ``eta``, the joint
torques' total variation, L2 norm and sign reversals, the saturated samples,
the tracking error's RMS and the hand's rotation, per trial.
See ``docs/conventions.md``.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.montecarlo import _distribute
from dqhybrid.montecarlo._distribute import SchedulerError, dask_client, sigint_ignored

__all__ = [
    "map_trials",
    "torque_trials",
    "torque_reversals",
    "REVERSAL_BAND",
    "TRIAL_BACKENDS",
    "SCHEDULER_TIMEOUT_S",
    "SchedulerError",
]

#: Seconds an existing Dask scheduler has to answer (read when :func:`map_trials` starts; the sweeps' value).
SCHEDULER_TIMEOUT_S = _distribute.SCHEDULER_TIMEOUT_S

#: The backends of :func:`map_trials` (those of the sweeps).
TRIAL_BACKENDS = ("local", "processes", "dask")

#: Default chunks per worker of the parallel backends (some slack for uneven chunks).
_CHUNKS_PER_WORKER = 4

TrialFunction = Callable[[NDArray[np.int64]], Mapping[str, ArrayLike]]


def map_trials(
    fn: TrialFunction,
    trial_ids: ArrayLike,
    *,
    backend: str = "local",
    workers: int | None = None,
    chunk_trials: int | None = None,
    scheduler: str | None = None,
) -> dict[str, NDArray[Any]]:
    """Run the trial function ``fn`` over ``trial_ids`` in chunks; the results concatenated in trial order.

    Parameters
    ----------
    fn : callable
        ``fn(chunk) -> dict[str, ndarray]``, ``chunk`` an int64 array of consecutive entries of
        ``trial_ids``; each array's first axis is the chunk's trials, and every chunk gives the same
        keys (and trailing shapes and dtypes). Picklable for ``processes`` and ``dask``: a top-level
        function or a :func:`functools.partial` of one.
    trial_ids : array_like of int, shape (N,)
        Distinct trial ids ``>= 0`` (N >= 1), in the order of the results.
    backend : {"local", "processes", "dask"}
        In this process (the chunks in order), a process pool (forkserver or spawn), or Dask.
    workers : int, optional
        Worker processes (``processes``: default the CPUs; ``dask``: loopback workers, default 2);
        ``local`` runs in this process whatever it is.
    chunk_trials : int, optional
        Trials per chunk. Default: all of them (``local``), else ``ceil(N / (4 workers))``.
    scheduler : str, optional
        Address of an existing Dask scheduler (``dask`` only); it must answer within
        :data:`SCHEDULER_TIMEOUT_S` (else :class:`SchedulerError`, before anything runs).

    Returns
    -------
    dict of str to ndarray
        Each key's arrays of the chunks, concatenated along the first axis (``N`` rows, trial order).

    Raises
    ------
    ValueError
        One line: a bad backend, trial ids, ``workers``, ``chunk_trials``, or a result of ``fn``
        whose arrays' first axis is not its chunk's length or whose keys differ between chunks.

    Examples
    --------
    >>> import functools
    >>> import numpy as np
    >>> def squares(ids, offset):
    ...     return {"trial": ids, "y": ids.astype(float) ** 2 + offset}
    >>> out = map_trials(functools.partial(squares, offset=0.5), [3, 1, 2], chunk_trials=2)
    >>> out["trial"].tolist(), out["y"].tolist()
    ([3, 1, 2], [9.5, 1.5, 4.5])
    """
    if backend not in TRIAL_BACKENDS:
        raise ValueError(f"map_trials: expected backend in {TRIAL_BACKENDS}, got {backend!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError(f"map_trials: scheduler is only meaningful with backend='dask', got backend={backend!r}")
    ids = _check_trial_ids(trial_ids)
    for name, value in (("workers", workers), ("chunk_trials", chunk_trials)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1):
            raise ValueError(f"map_trials: expected {name} an integer >= 1 or None, got {value!r}")
    if not callable(fn):
        raise ValueError(f"map_trials: expected fn a callable, got {type(fn).__name__}")
    n = ids.size
    if backend == "processes":
        n_workers = int(workers) if workers is not None else _cpus()
    else:
        n_workers = int(workers) if workers is not None else 2
    if chunk_trials is not None:
        size = int(chunk_trials)
    elif backend == "local":
        size = n
    else:
        size = math.ceil(n / (_CHUNKS_PER_WORKER * n_workers))
    chunks = [ids[s : s + size].copy() for s in range(0, n, size)]
    parts: list[dict[str, NDArray[Any]] | None] = [None] * len(chunks)
    first: list[tuple[int, dict[str, NDArray[Any]]]] = []  # the first chunk that came back (its keys rule)

    def record(i: int, result: object) -> None:
        parts[i] = _check_result(result, chunks[i], first[0] if first else None)
        if not first:
            first.append((i, parts[i]))  # type: ignore[arg-type]

    if backend == "local":
        for i, chunk in enumerate(chunks):
            record(i, fn(chunk))
    elif backend == "processes":
        _run_processes(fn, chunks, min(n_workers, len(chunks)), record)
    else:
        from dask.distributed import as_completed

        with dask_client(scheduler, n_workers, timeout=SCHEDULER_TIMEOUT_S) as client:
            futs = [client.submit(fn, chunk, pure=False) for chunk in chunks]
            index = {f.key: i for i, f in enumerate(futs)}
            for fut in as_completed(futs):
                record(index[fut.key], fut.result())
    done = [p for p in parts if p is not None]
    assert len(done) == len(chunks)
    return {k: np.concatenate([p[k] for p in done], axis=0) for k in done[0]}


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _check_trial_ids(trial_ids: ArrayLike) -> NDArray[np.int64]:
    try:
        a = np.asarray(trial_ids)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"map_trials: expected trial_ids a 1-D sequence of integers, got {exc}") from None
    if a.ndim != 1:
        raise ValueError(f"map_trials: expected trial_ids a 1-D sequence of integers, got shape {a.shape}")
    if a.size == 0:
        raise ValueError("map_trials: expected at least one trial id, got none")
    if a.dtype.kind not in "iu":
        raise ValueError(f"map_trials: expected integer trial ids, got dtype {a.dtype} ({a[:3].tolist()!r}...)")
    if a.dtype.kind == "u" and int(a.max()) > np.iinfo(np.int64).max:
        raise ValueError(f"map_trials: expected trial ids < 2**63, got {int(a.max())}")
    if int(a.min()) < 0:
        raise ValueError(f"map_trials: expected trial ids >= 0, got {int(a.min())}")
    ids = a.astype(np.int64)
    uniq, counts = np.unique(ids, return_counts=True)
    if uniq.size != ids.size:
        raise ValueError(f"map_trials: expected distinct trial ids, got {int(uniq[counts > 1][0])} more than once")
    return ids


def _span(chunk: NDArray[np.int64]) -> str:
    return f"trial {chunk[0]}" if chunk.size == 1 else f"trials {chunk[0]}..{chunk[-1]}"


def _check_result(
    result: object, chunk: NDArray[np.int64], first: tuple[int, dict[str, NDArray[Any]]] | None
) -> dict[str, NDArray[Any]]:
    """``fn``'s result for ``chunk`` as arrays, checked (alone and against the first chunk's, ``first``)."""
    if not isinstance(result, Mapping):
        raise ValueError(
            f"map_trials: fn returned a {type(result).__name__} for {_span(chunk)}, expected a dict of arrays"
        )
    out: dict[str, NDArray[Any]] = {}
    for k, v in result.items():
        if not isinstance(k, str):
            raise ValueError(f"map_trials: fn returned the key {k!r} for {_span(chunk)}, expected str keys")
        a = np.asarray(v)
        if a.ndim == 0 or a.shape[0] != chunk.size:
            raise ValueError(
                f"map_trials: fn's {k!r} has shape {a.shape} for the {chunk.size} {_span(chunk)}: "
                f"expected its first axis the chunk's trials ({chunk.size})"
            )
        out[k] = a
    if first is not None:
        ref = first[1]
        if set(out) != set(ref):
            raise ValueError(
                f"map_trials: fn returned the keys {sorted(out)} for {_span(chunk)} but {sorted(ref)} for another "
                f"chunk; expected the same keys for every chunk"
            )
        for k, a in out.items():
            if a.shape[1:] != ref[k].shape[1:] or a.dtype != ref[k].dtype:
                raise ValueError(
                    f"map_trials: fn's {k!r} is {a.dtype} {a.shape[1:]} per trial for {_span(chunk)} but "
                    f"{ref[k].dtype} {ref[k].shape[1:]} for another chunk; expected the same for every chunk"
                )
    return out


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start_method() -> str:
    import multiprocessing as mp

    return "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"


def _run_processes(
    fn: TrialFunction, chunks: list[NDArray[np.int64]], workers: int, record: Callable[[int, object], None]
) -> None:
    """The chunks on a pool of ``workers`` processes (forkserver or spawn; SIGINT ignored in them).

    On any exception here (Ctrl-C included) the pending chunks are cancelled
    and the workers terminated before it propagates: nothing waits for the
    chunks in flight.
    """
    import concurrent.futures as cf
    import multiprocessing as mp

    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=mp.get_context(_start_method()), initializer=_ignore_sigint
    )
    try:
        with sigint_ignored():  # (the workers start at the first submit; they inherit the ignored SIGINT)
            futs = {pool.submit(fn, chunk): i for i, chunk in enumerate(chunks)}
        for f in cf.as_completed(futs):
            record(futs[f], f.result())
    except BaseException:
        _stop(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _stop(pool: Any) -> None:
    """Cancel a process pool's pending work and terminate its workers (they may be mid-chunk)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in processes:
        with contextlib.suppress(Exception):
            p.join(5.0)


def torque_trials(
    trial_ids: ArrayLike,
    *,
    plant: Any,
    controller: Any,
    measurement: Any,
    x0: ArrayLike,
    reference: Any,
    horizon: float,
    period: float,
    seed: int,
) -> dict[str, NDArray[Any]]:
    r"""The trial function of a closed loop of a torque-level arm (use it with :func:`functools.partial`).

    Runs ``simulate(plant, controller, x0 (broadcast to the chunk), horizon, period=period,
    measurement=measurement, reference=reference, seed=seed, trial_ids=trial_ids, save="all")``
    and returns, per trial (first axis):

    ========================= ======= ===================================================================
    key                       dtype   value
    ========================= ======= ===================================================================
    ``trial``                 int64   the trial id
    ``n_switches``            int64   the controller's switches over the horizon
    ``convergence_time``      float64 :attr:`~dqhybrid.systems.Summary.convergence_time` (NaN: not converged)
    ``final_eta``             float64 the scalar part ``eta`` of the final pose error ``x_d^* x``
    ``torque_tv``             float64 ``sum_k sum_j |tau_{k+1,j} - tau_{k,j}|`` of the applied torques
    ``torque_l2``             float64 ``sqrt(sum_k dt_k |tau_k|^2)`` (N m s^0.5; the torques are held)
    ``saturations``           int64   samples at which some commanded ``|tau_j|`` exceeds its limit
    ``torque_reversals``      int64   sign reversals of the dynamic torques ``tau - g(q)`` (:func:`torque_reversals`)
    ``rotation_rms``          float64 RMS over the samples of the error's rotation angle ``2 acos |eta|`` (rad)
    ``translation_rms``       float64 RMS over the samples of the error's translation ``|p_e|`` (m)
    ``ee_rotation_travelled`` float64 the hand's rotation summed over the samples (rad)
    ========================= ======= ===================================================================

    The torques are :meth:`plant.joint_torques(sol.x[:-1], sol.u)
    <dqhybrid.robots.ManipulatorDynamics.joint_torques>` (commanded, applied) and the limits
    ``plant.torque_limits``.

    Examples
    --------
    >>> import functools
    >>> import numpy as np
    >>> from dqhybrid.control import EtaGaussian, HybridHysteresis
    >>> from dqhybrid.robots import NEUTRAL_POSTURES, ManipulatorDynamics, franka_panda
    >>> from dqhybrid.systems import ConstantPose
    >>> arm = ManipulatorDynamics()
    >>> q0 = np.array(NEUTRAL_POSTURES["franka_panda"])
    >>> fn = functools.partial(torque_trials, plant=arm, controller=HybridHysteresis(k1=2, k2=2, delta=0.4),
    ...     measurement=EtaGaussian(0.1), x0=arm.from_joints(q0),
    ...     reference=ConstantPose(tuple(franka_panda().fkm(q0 + 0.3))), horizon=0.01, period=0.001, seed=7)
    >>> out = map_trials(fn, [0, 1, 2], chunk_trials=2)
    >>> sorted(out)
    ['convergence_time', 'ee_rotation_travelled', 'final_eta', 'n_switches', 'rotation_rms', 'saturations', 'torque_l2', 'torque_reversals', 'torque_tv', 'translation_rms', 'trial']
    """
    from dqhybrid.algebra import conj, mul, translation
    from dqhybrid.analysis.metrics import rotation_angle_error
    from dqhybrid.systems import simulate

    ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    x0a = np.asarray(x0, dtype=np.float64)
    sol = simulate(
        plant,
        controller,
        np.broadcast_to(x0a, (ids.size, x0a.shape[-1])),
        horizon,
        period=period,
        measurement=measurement,
        reference=reference,
        seed=seed,
        trial_ids=ids,
        save="all",
    )
    commanded, applied = plant.joint_torques(sol.x[:-1], sol.u)  # (K, N, n)
    k = applied.shape[0]
    dt = np.diff(sol.t)[:k]
    n = plant.n_joints
    limits = np.asarray(plant.torque_limits, dtype=np.float64)
    summary = sol.summary
    assert summary is not None  # (a sampled run)
    out: dict[str, Any] = {
        name: np.empty(ids.size, dtype=np.int64 if name in ("saturations", "torque_reversals") else np.float64)
        for name in ("torque_tv", "torque_l2", "saturations", "torque_reversals", "rotation_rms", "translation_rms")
    }
    out["ee_rotation_travelled"] = np.empty(ids.size)
    for i in range(ids.size):  # one trial at a time, each from its own contiguous copy: sums in an
        tau = np.ascontiguousarray(applied[:, i])  # order that does not depend on the chunk's size
        x = np.ascontiguousarray(sol.x[:, i])
        e = np.ascontiguousarray(sol.error[:, i, :8])
        out["torque_tv"][i] = np.abs(np.diff(tau, axis=0)).sum(axis=1).sum()
        out["torque_l2"][i] = math.sqrt(float((dt * (tau * tau).sum(axis=1)).sum()))
        out["saturations"][i] = int(np.count_nonzero(np.any(np.abs(commanded[:, i]) > limits, axis=-1)))
        out["torque_reversals"][i] = torque_reversals(tau - plant.gravity_torques(x[:-1, :n]), limits)
        angle = 2.0 * np.arccos(np.clip(np.abs(e[:, 0]), 0.0, 1.0))
        out["rotation_rms"][i] = math.sqrt(float(np.mean(angle * angle)))
        p = translation(e, frame="body")
        out["translation_rms"][i] = math.sqrt(float(np.mean(np.sum(p * p, axis=-1))))
        x_m = np.asarray(plant.pose(x))
        out["ee_rotation_travelled"][i] = float(np.sum(rotation_angle_error(mul(conj(x_m[:-1]), x_m[1:]))))
    return {
        "trial": ids.copy(),
        "n_switches": np.asarray(sol.n_switches, dtype=np.int64).reshape(-1),
        "convergence_time": np.asarray(summary.convergence_time, dtype=np.float64).reshape(-1),
        "final_eta": np.array(sol.error[-1, ..., 0], dtype=np.float64).reshape(-1),
        **out,
    }


#: A joint torque's sign reversal counts only between values at least this fraction of the joint's
#: limit away from zero (of its dynamic part, the torque less gravity): round-off near 0 is not one.
REVERSAL_BAND = 0.01


def torque_reversals(tau_dynamic: ArrayLike, limits: ArrayLike) -> int:
    """Sign changes of each joint's dynamic torque ``(K, n)`` outside the band ``REVERSAL_BAND * limit``,
    summed over the joints (a value inside the band keeps the last sign outside it)."""
    t = np.asarray(tau_dynamic, dtype=np.float64)
    band = REVERSAL_BAND * np.asarray(limits, dtype=np.float64)
    s = np.where(t > band, 1, np.where(t < -band, -1, 0))
    total = 0
    for j in range(s.shape[1]):
        col = s[:, j][s[:, j] != 0]
        total += int(np.sum(col[1:] != col[:-1]))
    return total
