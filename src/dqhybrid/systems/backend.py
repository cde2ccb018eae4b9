r"""The backends of :func:`dqhybrid.systems.simulate` behind one :class:`Backend` protocol.

:func:`~dqhybrid.systems.simulate` validates its arguments into one :class:`Problem` (the
components, the initial state and memory, the trial ids, the sampling and the option objects of
:mod:`dqhybrid.systems.options`), picks a backend and calls it:

* ``ready(problem)`` returns a :class:`Job` when the backend can run the problem, or a sentence
  saying why it cannot (the error ``backend=...`` raises, or why ``"auto"`` passed it by); an
  error that no other backend would avoid (a batch given to the continuous-time solver, a run
  too large to keep) is raised here;
* ``run(job)`` runs it and returns the :class:`~dqhybrid.systems.Solution`.

The adapters (:data:`ADAPTERS`) call the backend modules' entry functions:
:func:`~dqhybrid.systems._numpy.run_numpy`, :func:`~dqhybrid.systems._hosted.run_hosted`,
:func:`~dqhybrid.systems.compiled.run.run_compiled` and
:func:`~dqhybrid.systems._continuous.run_continuous`.
See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, cast, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from dqhybrid.hybrid import TerminationCause
from dqhybrid.streams import TrialNormals
from dqhybrid.systems.options import (
    Convergence,
    Execution,
    RunTooLargeError,
    SaveAt,
    SolverOptions,
    human_bytes,
    saved_bytes,
)
from dqhybrid.systems.solution import Solution, Summary

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference

__all__ = [
    "Backend",
    "Problem",
    "Job",
    "NumpyBackend",
    "CompiledBackend",
    "HostedBackend",
    "ContinuousBackend",
    "ADAPTERS",
    "check_span",
]


@dataclass(frozen=True)
class Problem:
    """One validated run, as :func:`~dqhybrid.systems.simulate` hands it to a backend.

    ``period`` is None for continuous time (then ``n = 0`` and ``horizon`` is checked by the
    continuous backend); otherwise ``n`` is the number of samples and ``horizon = n * period``.
    """

    plant: Plant
    controller: Controller
    measurement: MeasurementModel
    reference: Reference
    x0: NDArray[np.float64]
    horizon: float
    period: float | None
    n: int
    seed: int | Sequence[int] | None
    trial_ids: NDArray[np.int64]
    noise_source: str
    memory0: NDArray[np.float64] | None
    saveat: SaveAt
    solver: SolverOptions
    convergence: Convergence
    execution: Execution

    @property
    def batch(self) -> tuple[int, ...]:
        """The batch shape of ``x0``."""
        return tuple(self.x0.shape[:-1])

    @property
    def n_trajectories(self) -> int:
        return int(np.prod(self.batch)) if self.batch else 1


@dataclass(frozen=True)
class Job:
    """A problem a backend accepted; ``note`` is recorded in :attr:`Solution.note`."""

    problem: Problem
    note: str = ""


@runtime_checkable
class Backend(Protocol):
    """A way to run a closed loop (see the module docstring)."""

    name: str

    def ready(self, problem: Problem) -> Job | str:
        """A job, or why this backend cannot run ``problem``."""
        ...

    def run(self, job: Job) -> Solution:
        """Run ``job``."""
        ...


def _check_horizon(horizon: float) -> float:
    if isinstance(horizon, (str, bytes, bool, np.bool_)):
        raise TypeError(f"Expected horizon to be a real number, got {type(horizon).__name__} {horizon!r}")
    try:
        h = float(horizon)
    except (TypeError, ValueError):
        raise TypeError(f"Expected horizon to be a real number, got {type(horizon).__name__}") from None
    if not math.isfinite(h) or h <= 0.0:
        raise ValueError(f"Expected horizon > 0 and finite, got {horizon!r}")
    return h


def check_span(reference: Reference, horizon: float) -> None:
    """A reference defined on ``[t0, t1]`` must cover ``[0, horizon]``."""
    t0, t1 = reference.span
    if t0 > 0.0 or t1 < horizon * (1 - 1e-12):
        raise ValueError(
            f"the reference {type(reference).__name__} is defined on [{t0:g}, {t1:g}] s, which does not "
            f"cover the run's [0, {horizon:g}] s: extend it or shorten the horizon"
        )


def _kernel_ready(
    plant: Plant | None, controller: Controller, measurement: MeasurementModel, reference: Reference
) -> str | None:
    """The component without compiled kernels, or None if every one has them (``plant=None``: not asked)."""
    for name, obj in (
        ("plant", plant),
        ("controller", controller),
        ("measurement", measurement),
        ("reference", reference),
    ):
        if obj is not None and not getattr(obj, "kernels", None):
            return f"{name} {type(obj).__name__}"
    return None


def _needs_period(name: str, p: Problem) -> str | None:
    if p.period is None:
        return f"backend={name!r} needs a sample period (period=); continuous time is backend='continuous'"
    return None


def _normals(p: Problem) -> Callable[[int, int], NDArray[np.float64]] | None:
    """``normals(k0, steps) -> (steps, *B, nz)`` of the per-trial streams (None without noise)."""
    nz = int(p.measurement.n_normals)
    if not nz:
        return None
    return TrialNormals(p.seed, p.trial_ids, nz, p.noise_source).chunk


def _sampled_solution(
    job: Job,
    name: str,
    arrays: dict[str, NDArray[np.float64]],
    summary: Summary,
    stop: int,
) -> Solution:
    p = job.problem
    assert p.period is not None
    ids = p.trial_ids
    save_all = p.saveat.save == "all"
    summary = type(summary)(**{**vars(summary), "trial_ids": ids})
    t: NDArray[np.float64] = cast("NDArray[np.float64]", p.period * np.arange(stop + 1)) if save_all else np.empty(0)
    j = np.arange(stop + 1) if save_all else np.empty(0, dtype=np.int64)
    finite = stop == p.n and bool(np.all(np.isfinite(summary.final_x)))
    return Solution(
        t=t,
        j=j,
        x=arrays["x"],
        error=arrays["error"],
        memory=arrays["memory"],
        u=arrays["u"],
        y=arrays["y"],
        termination=TerminationCause.T_END if finite else TerminationCause.NONFINITE,
        period=p.period,
        backend=name,
        seed=p.seed,
        trial_ids=ids,
        noise_source=p.noise_source,
        summary=summary,
        note=job.note,
        plant=p.plant,
        controller=p.controller,
        measurement=p.measurement,
        reference=p.reference,
    )


class _Loop:
    """The numpy and hosted loops: one entry function with the same arguments."""

    name = ""

    def _entry(self) -> Callable[..., tuple[dict[str, NDArray[np.float64]], Summary, int]]:
        raise NotImplementedError

    def run(self, job: Job) -> Solution:
        p = job.problem
        assert p.period is not None
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported as NONFINITE, not warned
            arrays, summary, stop = self._entry()(
                p.plant,
                p.controller,
                p.measurement,
                p.reference,
                p.x0,
                p.n,
                p.period,
                _normals(p),
                save_all=(p.saveat.save == "all"),
                memory0=p.memory0,
                angle_tol=p.convergence.angle_tol,
                translation_tol=p.convergence.translation_tol,
                lyapunov=getattr(p.controller, "lyapunov", None),
                progress=p.execution.progress,
            )
        return _sampled_solution(job, self.name, arrays, summary, stop)


class NumpyBackend(_Loop):
    """The components' numpy methods (:func:`dqhybrid.systems._numpy.run_numpy`): every component runs here."""

    name = "numpy"

    def ready(self, problem: Problem) -> Job | str:
        return _needs_period(self.name, problem) or Job(problem)

    def _entry(self) -> Callable[..., tuple[dict[str, NDArray[np.float64]], Summary, int]]:
        from dqhybrid.systems._numpy import run_numpy

        return run_numpy


class HostedBackend(_Loop):
    """A plant's per-element Python functions (``plant.hosted()``) with the others' compiled kernels
    (:func:`dqhybrid.systems._hosted.run_hosted`)."""

    name = "hosted"

    def ready(self, problem: Problem) -> Job | str:
        from dqhybrid.systems._hosted import hosted_ready

        p = problem
        if reason := _needs_period(self.name, p):
            return reason
        if not hosted_ready(p.plant, p.controller, p.measurement, p.reference):
            return (
                f"backend='hosted' needs a plant with hosted() and the other components with compiled kernels; "
                f"{type(p.plant).__name__} with {type(p.controller).__name__}, {type(p.measurement).__name__} and "
                f"{type(p.reference).__name__} is not such a combination (use backend='numpy')"
            )
        if p.saveat.save != "all":  # it keeps a trajectory's samples while that trajectory runs
            need = saved_bytes(p.plant, p.controller, p.n, 1, "compiled")
            if need > p.saveat.max_bytes:
                raise RunTooLargeError(
                    f"the hosted backend keeps every sample of a trajectory while it runs (its summary comes from "
                    f"them): {p.n + 1} samples, about {human_bytes(need)}, above max_save_bytes = "
                    f"{human_bytes(p.saveat.max_bytes)}: lengthen the period or shorten the horizon"
                )
        return Job(p)

    def _entry(self) -> Callable[..., tuple[dict[str, NDArray[np.float64]], Summary, int]]:
        from dqhybrid.systems._hosted import run_hosted

        return run_hosted


def _cut_at_nonfinite(
    arrays: dict[str, NDArray[np.float64]], summary: Summary, p: Problem
) -> tuple[dict[str, NDArray[np.float64]], Summary, int]:
    """The compiled loop runs a NaN on to the end: cut the samples where the numpy loop stops.

    Sample ``k`` is the last kept when ``y_k``, ``u_k`` or ``x_{k+1}`` is not finite (in any
    trajectory); the summary is then recomputed from the kept samples, as the numpy loop does.
    """

    def bad(a: NDArray[np.float64]) -> NDArray[np.bool_]:
        return ~np.all(np.isfinite(a.reshape(a.shape[0], -1)), axis=-1)

    flags = bad(arrays["y"]) | bad(arrays["u"]) | bad(arrays["x"][1:])
    if not np.any(flags):
        return arrays, summary, p.n
    from dqhybrid.systems._numpy import summary_of_samples

    assert p.period is not None
    k = int(np.argmax(flags))
    cut = {
        "x": arrays["x"][: k + 1],
        "error": arrays["error"][: k + 1],
        "memory": arrays["memory"][: k + 1],
        "u": arrays["u"][:k],
        "y": arrays["y"][:k],
    }
    t = p.period * np.arange(k + 1, dtype=np.float64)
    body_twist = getattr(p.controller, "output_kind", None) == "body_twist"
    tol = p.convergence
    lyap = getattr(p.controller, "lyapunov", None)
    return cut, summary_of_samples(t, cut, p.period, body_twist, tol.angle_tol, tol.translation_tol, lyap), k


class CompiledBackend:
    """One compiled loop over the components' kernels (:func:`dqhybrid.systems.compiled.run.run_compiled`)."""

    name = "compiled"

    @staticmethod
    def missing(problem: Problem) -> str | None:
        """The component without compiled kernels (``"plant Foo"``), or None.

        For a hosted plant (an engine's), the other component missing is named first.
        """
        p = problem
        missing = _kernel_ready(p.plant, p.controller, p.measurement, p.reference)
        if missing and callable(getattr(p.plant, "hosted", None)):
            missing = _kernel_ready(None, p.controller, p.measurement, p.reference) or missing
        return missing

    def ready(self, problem: Problem) -> Job | str:
        if reason := _needs_period(self.name, problem):
            return reason
        if missing := self.missing(problem):
            return (
                f"backend='compiled': the {missing} has no compiled kernels (give it `kernels`, "
                "see docs/architecture.md, or use backend='numpy')"
            )
        return Job(problem)

    def run(self, job: Job) -> Solution:
        from dqhybrid.systems.compiled.run import run_compiled

        p = job.problem
        assert p.period is not None
        ex = p.execution
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported as NONFINITE, not warned
            arrays, summary = run_compiled(
                p.plant,
                p.controller,
                p.measurement,
                p.reference,
                p.x0,
                p.n,
                p.period,
                seed=p.seed,
                trial_ids=p.trial_ids,
                noise_source=p.noise_source,
                save_all=(p.saveat.save == "all"),
                memory0=p.memory0,
                angle_tol=p.convergence.angle_tol,
                translation_tol=p.convergence.translation_tol,
                threads=ex.threads,
                block=ex.block,
                chunk_steps=ex.chunk_steps,
                progress=ex.progress,
            )
            stop = p.n
            if p.saveat.save == "all":
                arrays, summary, stop = _cut_at_nonfinite(arrays, summary, p)
        return _sampled_solution(job, self.name, arrays, summary, stop)


class ContinuousBackend:
    """The hybrid solver (:func:`dqhybrid.systems._continuous.run_continuous`): deterministic
    measurements only, one trajectory, the whole arc."""

    name = "continuous"

    def ready(self, problem: Problem) -> Job | str:
        p = problem
        if p.period is not None:
            return (
                "backend='continuous' solves continuous time: leave period unset "
                "(use solver=SolverOptions(max_step=...))"
            )
        if p.batch:
            raise ValueError(
                f"the continuous-time backend runs one trajectory: expected x0 of shape "
                f"({p.plant.n_state},), got {p.x0.shape}"
            )
        if p.saveat.save != "all":
            raise ValueError("the continuous-time backend saves the whole arc: SaveAt(save='all')")
        check_span(p.reference, _check_horizon(p.horizon))
        return Job(p)

    def run(self, job: Job) -> Solution:
        from dqhybrid.systems._continuous import run_continuous

        p = job.problem
        s = p.solver
        arrays, arc, system = run_continuous(
            p.plant,
            p.controller,
            p.measurement,
            p.reference,
            p.x0,
            _check_horizon(p.horizon),
            memory0=p.memory0,
            rtol=s.rtol,
            atol=s.atol,
            max_step=s.max_step,
            max_jumps=s.max_jumps,
        )
        return Solution(
            t=arrays["t"],
            j=arrays["j"],
            x=arrays["x"],
            error=arrays["error"],
            memory=arrays["memory"],
            u=arrays["u"],
            y=arrays["y"],
            termination=arc.termination,
            period=None,
            backend=self.name,
            seed=p.seed,
            trial_ids=p.trial_ids,
            noise_source=p.noise_source,
            plant=p.plant,
            controller=p.controller,
            measurement=p.measurement,
            reference=p.reference,
            arc=arc,
            system=system,
        )


#: The backends by name, in the order ``backend="auto"`` tries the sampled ones (compiled, hosted, numpy).
ADAPTERS: dict[str, Backend] = {
    "compiled": CompiledBackend(),
    "hosted": HostedBackend(),
    "numpy": NumpyBackend(),
    "continuous": ContinuousBackend(),
}
