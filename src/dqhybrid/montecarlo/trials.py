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

The torque-level experiments' trial function, ``torque_trials``, lives with
them (:func:`dqhybrid.experiments.torque.torque_trials`); the old names
``dqhybrid.montecarlo.trials.torque_trials``, ``torque_reversals`` and
``REVERSAL_BAND`` still resolve to it (looked up when asked for, so this
module imports nothing of the experiments). See ``docs/conventions.md``.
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


#: Names that moved to :mod:`dqhybrid.experiments.torque` (the torque-level experiments' trial function).
_MOVED = {"torque_trials", "torque_reversals", "REVERSAL_BAND"}


def __getattr__(name: str) -> Any:
    """``torque_trials``, ``torque_reversals`` and ``REVERSAL_BAND`` from where they live now."""
    if name in _MOVED:
        from dqhybrid.experiments.torque import _trials

        return getattr(_trials, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
