"""What the distributed backends of :mod:`dqhybrid.montecarlo` share: the Dask client and its timeout.

:func:`dask_client` gives a client of an existing scheduler (probed first by
:func:`probe_scheduler`, which must answer within :data:`SCHEDULER_TIMEOUT_S`,
else :class:`SchedulerError`) or of a loopback cluster of processes whose
workers ignore SIGINT (on Ctrl-C the parent alone stops, then closes them),
with distributed's logs silenced below CRITICAL. Both
:func:`dqhybrid.montecarlo.sweep.run_sweep` and
:func:`dqhybrid.montecarlo.map_trials` use it. See ``docs/conventions.md``.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["SCHEDULER_TIMEOUT_S", "SchedulerError", "dask_client", "probe_scheduler", "sigint_ignored"]

#: Seconds to wait for an existing Dask scheduler (``scheduler=``, ``--scheduler``) to answer.
SCHEDULER_TIMEOUT_S = 10.0


class SchedulerError(ConnectionError):
    """A Dask scheduler that cannot be reached; one line naming its address and what failed."""


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """SIGINT ignored for the block (in the main thread; elsewhere nothing changes).

    Worker processes started inside it inherit the ignored signal (and Python
    then installs no KeyboardInterrupt handler in them): a terminal's Ctrl-C
    stops the parent alone, which then shuts the workers down. (A Ctrl-C
    during the block is lost: press it again.)
    """
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
    try:
        yield
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None, timeout: float | None = None) -> Iterator[Any]:
    """A Dask client: of ``scheduler`` (which must answer within ``timeout`` s) or of a loopback cluster.

    ``timeout`` defaults to :data:`SCHEDULER_TIMEOUT_S`. The loopback cluster
    has ``workers`` (default 2) single-threaded worker processes started with
    SIGINT ignored (they inherit that): on Ctrl-C the parent alone stops, then
    closes them, so the terminal shows one line, not a traceback per worker;
    distributed's logs are silenced below CRITICAL.
    """
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        t = SCHEDULER_TIMEOUT_S if timeout is None else timeout
        probe_scheduler(scheduler, t)
        with Client(scheduler, timeout=t) as client:
            yield client
        return
    with sigint_ignored():
        cluster = LocalCluster(
            n_workers=workers or 2,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        )
    with cluster, Client(cluster) as client:
        yield client


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Connect to the scheduler at ``address`` and hang up; :class:`SchedulerError` when it does not answer.

    ``timeout`` defaults to :data:`SCHEDULER_TIMEOUT_S`. (A failed
    ``Client(address)`` would leave a half-built client whose ``__del__``
    prints a traceback at exit: the probe opens a bare connection first.)
    """
    import asyncio

    from distributed.comm import connect

    t = SCHEDULER_TIMEOUT_S if timeout is None else timeout

    async def probe() -> None:
        comm = await connect(address, timeout=t)
        await comm.close()

    try:
        asyncio.run(probe())
    except ValueError as exc:
        raise SchedulerError(f"--scheduler {address}: not a scheduler address ({exc})") from None
    except (TimeoutError, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(
            f"cannot reach the Dask scheduler at {address} within {t:g} s (SCHEDULER_TIMEOUT_S): {reason}"
        ) from None
