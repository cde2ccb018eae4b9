"""Running a sweep: :func:`run_sweep` over its chunks on the local, processes or dask backend.

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from dqhybrid.montecarlo import _distribute
from dqhybrid.montecarlo.sweep.chunks import run_chunk
from dqhybrid.montecarlo.sweep.output import _check_out_dir, _chunk_name, _replace_atomic, _write_atomic
from dqhybrid.montecarlo.sweep.plan import _chunking, _hosted_kind, cell_parameters, chunk_plan
from dqhybrid.montecarlo.sweep.spec import BACKENDS, OutDirError, SweepSpec
from dqhybrid.montecarlo.sweep.stats import _SUMMARY_COLUMNS, summarize
from dqhybrid.streams import check_seed

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SCHEDULER_TIMEOUT_S", "run_sweep"]
#: Seconds to wait for an existing Dask scheduler (``scheduler=``, ``--scheduler``) to answer
#: (read when a sweep starts; :data:`dqhybrid.montecarlo._distribute.SCHEDULER_TIMEOUT_S` by default).
SCHEDULER_TIMEOUT_S = _distribute.SCHEDULER_TIMEOUT_S


def _run_chunk_job(
    spec: SweepSpec, cell: int, start: int, stop: int, threads: int | None
) -> tuple[int, int, int, pa.Table]:
    return cell, start, stop, run_chunk(spec, spec.seed, cell, np.arange(start, stop), threads=threads)


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    chunk_trials: int | None = None,
    quiet: bool = True,
    on_chunk_done: Callable[[int, int, int], object] | None = None,
    write_summary: bool = True,
) -> pd.DataFrame | None:
    """Run every chunk not yet on disk and write the summary.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        Results go to ``out_dir/chunks/*.parquet``, ``out_dir/summary.parquet``
        and ``out_dir/summary.csv``; ``out_dir/sweep.json`` records the spec's
        digest and chunking so that ``resume`` cannot mix two sweeps.
    backend : {"local", "processes", "dask"}
    workers : int, optional
        Processes (``processes``) or loopback Dask workers (default 2).
    scheduler : str, optional
        Address of an existing Dask scheduler (``dask`` backend only); it must answer within
        :data:`SCHEDULER_TIMEOUT_S` (else :class:`SchedulerError`, before anything is written).
    resume : bool
        Skip chunks already written; without it an existing result directory is an error.
    chunk_trials : int, optional
        Override the file's ``chunk_trials`` (default: the file's, else sized by work; :func:`chunk_size`).
    on_chunk_done : callable, optional
        Called as ``on_chunk_done(cell, start, stop)`` after each chunk is written.

    Returns
    -------
    pandas.DataFrame or None
        The per-cell summary (None when ``write_summary`` is False).
    """
    if backend not in BACKENDS:
        raise ValueError(f"Expected backend in {BACKENDS}, got {backend!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError("scheduler is only meaningful with backend='dask'")
    check_seed(spec.seed, "spec.seed")
    out_dir = Path(out_dir)
    chunks_dir = out_dir / "chunks"
    plan = chunk_plan(spec, chunk_trials)
    chunking = _chunking(spec, chunk_trials)
    manifest = {"digest": spec.digest, **chunking, "source": spec.source}
    old = _check_out_dir(out_dir, resume)  # (writes nothing)
    if old is not None and (old.get("digest") != spec.digest or {k: old.get(k) for k in chunking} != chunking):
        raise ValueError(
            f"{out_dir} holds results of a different sweep or chunking (digest {old.get('digest')}, "
            f"chunk_trials {old.get('chunk_trials')}); cannot resume with digest {spec.digest}, "
            f"chunk_trials {chunking['chunk_trials']}"
        )
    try:
        on_disk = {e.name for e in os.scandir(chunks_dir)} if chunks_dir.is_dir() else set()
    except OSError as exc:
        raise OutDirError(f"cannot read {chunks_dir}: {exc.strerror}") from None
    todo = [c for c in plan if _chunk_name(*c) not in on_disk]
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(_dask_client(scheduler, workers)) if backend == "dask" and todo else None
        fresh = _run_todo(spec, out_dir, todo, manifest, backend, workers, client, quiet, on_chunk_done)
    if not write_summary:
        return None
    # the chunks of this run as they were written, the others (of a resumed run) read back
    parts = []
    for c in plan:
        name = _chunk_name(*c)
        parts.append(fresh[name] if name in fresh else pq.read_table(chunks_dir / name, columns=list(_SUMMARY_COLUMNS)))
    summary = summarize(pa.concat_tables(parts), spec)
    _replace_atomic(out_dir / "summary.parquet", lambda tmp: summary.to_parquet(tmp))
    # NaN (an undefined fraction_nearer, an interval of one trial) is written "null", as JSON has it
    _replace_atomic(out_dir / "summary.csv", lambda tmp: summary.to_csv(tmp, index=False, na_rep="null"))
    return summary


def _run_todo(
    spec: SweepSpec,
    out_dir: Path,
    todo: list[tuple[int, int, int]],
    manifest: dict[str, Any],
    backend: str,
    workers: int | None,
    client: Any,
    quiet: bool,
    on_chunk_done: Callable[[int, int, int], object] | None,
) -> dict[str, pa.Table]:
    """Write the manifest, then simulate and write the chunks of ``todo`` (see :func:`run_sweep`).

    Returns the :data:`_SUMMARY_COLUMNS` of each chunk written, by file name.
    """
    fresh: dict[str, pa.Table] = {}
    chunks_dir = out_dir / "chunks"
    mpath = out_dir / "sweep.json"
    try:  # the manifest first: a directory with chunks and no sweep.json is never left behind
        out_dir.mkdir(parents=True, exist_ok=True)
        _replace_atomic(mpath, lambda tmp: tmp.write_text(json.dumps(manifest, indent=2), encoding="utf-8"))
        chunks_dir.mkdir(exist_ok=True)
    except OSError as exc:
        raise OutDirError(f"cannot write the results to {out_dir}: {exc.strerror or exc}") from None
    total = spec.trials * spec.n_cells
    done0 = total - sum(stop - start for _, start, stop in todo)

    from tqdm import tqdm

    bar = tqdm(
        total=total, initial=done0, unit="trial", disable=quiet, file=sys.stderr, dynamic_ncols=True, desc="sweep"
    )
    t0 = time.perf_counter()
    steps_done = 0

    def finished(cell: int, start: int, stop: int, table: pa.Table) -> None:
        nonlocal steps_done
        name = _chunk_name(cell, start, stop)
        _write_atomic(table, chunks_dir / name)
        fresh[name] = table.select(list(_SUMMARY_COLUMNS))
        p = cell_parameters(spec, cell)
        steps_done += (stop - start) * int(round(p["horizon"] / p["period"]))
        bar.update(stop - start)
        bar.set_postfix_str(f"{steps_done / max(time.perf_counter() - t0, 1e-9):.3g} traj-steps/s")
        if on_chunk_done is not None:
            on_chunk_done(cell, start, stop)

    try:
        if backend == "local":
            _run_local(spec, todo, finished)
        elif backend == "processes":
            import concurrent.futures as cf

            context = None
            if _hosted_kind(spec):
                import multiprocessing as mp

                from dqhybrid.montecarlo.trials import _start_method

                context = mp.get_context(_start_method())  # an engine's state is not forked (see map_trials)
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
                futs = [pool.submit(_run_chunk_job, spec, c, s, e, 1) for c, s, e in todo]
                try:
                    for f in cf.as_completed(futs):
                        finished(*f.result())
                except BaseException:
                    for f in futs:
                        f.cancel()
                    raise
        else:
            from dask.distributed import as_completed

            assert client is not None
            dask_futs = [client.submit(_run_chunk_job, spec, c, s, e, 1, pure=False) for c, s, e in todo]
            for fut in as_completed(dask_futs):
                finished(*fut.result())
    finally:
        bar.close()
    return fresh


def _run_local(
    spec: SweepSpec, todo: list[tuple[int, int, int]], finished: Callable[[int, int, int, pa.Table], None]
) -> None:
    """The chunks of ``todo`` in order, each simulated while the previous one is written (in this thread).

    One chunk runs ahead in a helper thread (the kernel releases the GIL), so
    writing a chunk's Parquet file overlaps the next chunk's simulation; the
    results are those of running them one after the other. On an exception
    (Ctrl-C included) the chunk running ahead is abandoned unwritten.
    """
    import concurrent.futures as cf

    pool = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="dqhybrid-sweep")
    try:
        ahead = None
        for k, (cell, start, stop) in enumerate(todo):
            job = ahead if ahead is not None else pool.submit(_run_chunk_job, spec, cell, start, stop, None)
            result = job.result()
            ahead = pool.submit(_run_chunk_job, spec, *todo[k + 1], None) if k + 1 < len(todo) else None
            finished(*result)
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _dask_client(scheduler: str | None, workers: int | None) -> contextlib.AbstractContextManager[Any]:
    """A Dask client of ``scheduler`` (which must answer within :data:`SCHEDULER_TIMEOUT_S`) or of a loopback
    cluster whose workers ignore SIGINT: :func:`dqhybrid.montecarlo._distribute.dask_client`."""
    return _distribute.dask_client(scheduler, workers, timeout=SCHEDULER_TIMEOUT_S)
