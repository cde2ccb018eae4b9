r"""What the compiled backend's loops share: the job, the compiled kernels, the special cases, the summaries.

:func:`~dqhybrid.systems.compiled.run.run_compiled` makes one :class:`Job` of a
call (the batch flattened to lanes, the compiled :class:`Kernels` of the
combination, the run's settings) and runs it on the generic loop or on the
first registered special case (:data:`SPECIAL_CASES`) whose ``plan`` applies.
A special case (``special.py``, ``special_dynamics.py``) imports what it needs
from here, never from ``run.py``: the imports run one way, ``run.py`` ->
``special*.py`` -> ``job.py`` (a new special case is one module with
``@SPECIAL_CASES.register`` and one import in ``run.py``). :func:`summary` and
:func:`no_samples` make every loop's results the same shape; :func:`kernel`
compiles one kernel of a component (the hosted backend uses it too).
See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

import concurrent.futures
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.params import Registry, kernel_parameters
from dqhybrid.systems.compiled import generic as G
from dqhybrid.systems.solution import Summary

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference

__all__ = ["SPECIAL_CASES", "Kernels", "Job", "kernel", "component_kernels", "summary", "no_samples"]

#: Faster loops for particular combinations, tried in registration order: objects with ``kind``,
#: ``plan(plant, controller, measurement, reference, period, save_all, block)`` (None if it does not
#: apply) and ``run(plan, job)``.
SPECIAL_CASES = Registry("compiled special case")


@dataclass(frozen=True)
class Kernels:
    """The compiled kernels and parameter vectors of one combination of components."""

    ref: Any  # numba dispatchers
    out: Any
    step: Any
    meas: Any
    init: Any
    update: Any
    output: Any
    lyap: Any
    has_lyap: bool
    rprm: NDArray[np.float64]
    pprm: NDArray[np.float64]
    mprm: NDArray[np.float64]
    cprm: NDArray[np.float64]


def kernel(obj: Any, component: str, role: str, required: bool = True) -> Any:
    """The compiled ``role`` kernel of ``obj`` (a ``component`` of the ABI), or None if not ``required``.

    A chain of measurement models (:class:`dqhybrid.control.Sensors`, ``kernels = {"stages": ...}``)
    gets one chained kernel; ``ValueError`` naming the component and the role if it has none.
    """
    table = getattr(obj, "kernels", None) or {}
    if component == "measurement" and "stages" in table:  # a chain of models (dqhybrid.control.Sensors)
        return G.chain_kernel(tuple(table["stages"]), tuple(obj.stage_sizes()))
    fn = table.get(role)
    if fn is None:
        if required:
            raise ValueError(f"the {component} {type(obj).__name__} has no compiled {role!r} kernel")
        return None
    return G.compile_kernel(fn, component, role)


def component_kernels(
    plant: Plant, controller: Controller, measurement: MeasurementModel, reference: Reference
) -> Kernels:
    """Compile (or fetch) every kernel of a combination; ``ValueError`` naming the first one missing."""
    lyap = kernel(controller, "controller", "lyapunov", required=False)
    compiled = (
        kernel(reference, "reference", "sample"),
        kernel(plant, "plant", "output"),
        kernel(plant, "plant", "step"),
        kernel(measurement, "measurement", "measure"),
        kernel(controller, "controller", "init"),
        kernel(controller, "controller", "update"),
        kernel(controller, "controller", "output"),
        lyap if lyap is not None else G.compile_kernel(G.nan_lyapunov_kernel, "controller", "lyapunov"),
    )
    ref, out, step, meas, init, update, output, lyap_arg = G.as_arguments(compiled)
    return Kernels(
        ref=ref,
        out=out,
        step=step,
        meas=meas,
        init=init,
        update=update,
        output=output,
        lyap=lyap_arg,
        has_lyap=lyap is not None,
        rprm=kernel_parameters(reference),
        pprm=kernel_parameters(plant),
        mprm=kernel_parameters(measurement),
        cprm=kernel_parameters(controller),
    )


@dataclass
class Job:
    """One call of :func:`run_compiled`, flattened to ``N`` lanes (what a special case's ``run`` gets)."""

    plant: Plant
    controller: Controller
    measurement: MeasurementModel
    reference: Reference
    kernels: Kernels
    x0: NDArray[np.float64]  # (N, n_x)
    m0: NDArray[np.float64]  # (N, n_m), NaN: the controller's initial memory
    n: int
    period: float
    seed: int | Sequence[int] | None
    trial_ids: NDArray[np.int64]  # (N,)
    counter: bool
    save_all: bool
    angle_tol: float
    translation_tol: float
    threads: int
    block: int
    chunk_steps: int
    #: ``progress(done, total)`` in samples (lane-samples over the batch divided by the lanes), or None.
    progress: Callable[[int, int], object] | None = None

    def __post_init__(self) -> None:
        self._done = 0
        self._lock = threading.Lock()

    def advance(self, lane_samples: int) -> None:
        """Count ``lane_samples`` more (thread-safe) and report ``progress(done, n)`` in samples of the run."""
        if self.progress is None:
            return
        with self._lock:  # reported under the lock: in order, whatever the threads
            self._done += lane_samples
            self.progress(min(self._done // max(self.x0.shape[0], 1), self.n), self.n)

    @property
    def nz(self) -> int:
        return int(self.measurement.n_normals)

    def blocks(self) -> list[int]:
        return list(range(0, self.x0.shape[0], self.block))

    def map(self, work: Callable[[int], object]) -> None:
        starts = self.blocks()
        if self.threads == 1 or len(starts) == 1:
            for s in starts:
                work(s)
        else:
            with concurrent.futures.ThreadPoolExecutor(max_workers=self.threads) as pool:
                list(pool.map(work, starts))


def no_samples(N: int, nx: int, ne: int, nm: int, nu: int) -> dict[str, NDArray[np.float64]]:
    """The (empty) sample arrays of a ``save="summary"`` run."""
    return {
        "x": np.empty((0, N, nx)),
        "error": np.empty((0, N, ne)),
        "memory": np.empty((0, N, nm)),
        "u": np.empty((0, N, nu)),
        "y": np.empty((0, N, ne)),
    }


def summary(job: Job, out: dict[str, NDArray[Any]], x_all: NDArray[np.float64], body_twist: bool) -> Summary:
    """The run's :class:`~dqhybrid.systems.solution.Summary` from a loop's per-lane metrics ``out``
    (``n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc`` and the memories ``m (N, n_m)``) and final states."""
    n = job.n
    last_bad = out["last_bad"]
    conv = np.where(last_bad >= n, np.nan, job.period * np.minimum(last_bad + 1, n).astype(np.float64))
    return Summary(
        n_switches=out["n_sw"],
        first_switch_time=out["first_sw"],
        last_switch_time=out["last_sw"],
        final_x=x_all,
        final_memory=out["m"][:, 0],
        convergence_time=conv,
        effort=out["effort"],
        rotation_travelled=out["rot"] if body_twist else np.full(x_all.shape[0], np.nan),
        trial_ids=job.trial_ids,
        v_increases=out["v_inc"] if job.kernels.has_lyap else np.full(x_all.shape[0], -1),
    )
