r"""The compiled backend of :func:`dqhybrid.systems.simulate`: blocks of lanes, threads, noise chunks.

:func:`run_compiled` runs a batch of trajectories on the generic loop
(:mod:`~dqhybrid.systems.compiled.generic`) with the components' compiled
kernels, or on a registered special case (:data:`SPECIAL_CASES`) where one
applies: a faster loop for a particular combination, which must give the
generic loop's results up to round-off. Two are shipped: the packed,
vectorised loops of the paper's common case (``special.py`` on
:mod:`~dqhybrid.systems.compiled.fast`) and of the dynamic level's
(``special_dynamics.py`` on :mod:`~dqhybrid.systems.compiled.fast_dynamics`).
What the loops share (:class:`~dqhybrid.systems.compiled.job.Job`, the
kernels, :data:`SPECIAL_CASES`, the summaries) is in
:mod:`~dqhybrid.systems.compiled.job`; this module imports the special cases,
never the reverse (a new one: one module and one import here).

* **Noise per trial.** Trajectory ``b`` draws its normals from its own stream
  of ``(seed, trial_ids[b])`` (:mod:`dqhybrid.streams`): PCG64 generators
  drawn by numpy chunk by chunk (numpy's fills release the GIL), or the
  counter stream filled by :data:`dqhybrid.streams.fill_counter`. Results do
  not depend on the batch, the threads, the block size or the chunk length.
* **Lanes.** Trajectories run in blocks of ``block`` lanes; the blocks run on
  ``threads`` Python threads calling the ``nogil`` entry points chunk by chunk.
* **Streaming metrics**: memory is ``O(N + threads x block x chunk_steps)``
  unless every sample is saved.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.streams import fill_counter, trial_keys, trial_rng
from dqhybrid.systems.compiled import generic as G
from dqhybrid.systems.compiled import special as _special  # noqa: F401 - registers the fast loop
from dqhybrid.systems.compiled import special_dynamics as _special_dynamics  # noqa: F401 - the dynamics loop
from dqhybrid.systems.compiled.job import SPECIAL_CASES, Job, Kernels, component_kernels, kernel, no_samples, summary
from dqhybrid.systems.solution import Summary

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference

# re-exported: the special cases and the kernels live in job.py, shared by the loops
__all__ = ["run_compiled", "component_kernels", "SPECIAL_CASES", "Kernels", "Job", "kernel", "default_threads"]


def default_threads() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


class _Normals:
    """A block's normals, chunk by chunk, lane-major ``(L, steps n_z)`` (the generic loop's layout)."""

    def __init__(self, job: Job, s: int, e: int, rows: int) -> None:
        self.nz = job.nz
        self.counter = job.counter
        nl = e - s
        self.z = np.zeros((nl, rows))
        if not self.nz:
            return
        if self.counter:
            keys = trial_keys(job.seed, job.trial_ids[s:e])
            self.k0s = np.ascontiguousarray(keys[:, 0])
            self.k1s = np.ascontiguousarray(keys[:, 1])
            self.zc = np.zeros((rows + 2, nl))  # the fill may start one row late
        else:
            self.rngs = [trial_rng(job.seed, int(t)) for t in job.trial_ids[s:e]]

    def chunk(self, k0: int, steps: int) -> NDArray[np.float64]:
        if self.nz:
            width = steps * self.nz
            if self.counter:
                zoff = fill_counter(self.k0s, self.k1s, k0 * self.nz, width, self.zc)
                self.z[:, :width] = self.zc[zoff : zoff + width].T
            else:
                for i, g in enumerate(self.rngs):
                    g.standard_normal(out=self.z[i, :width])
        return self.z


def _run_generic(job: Job) -> tuple[dict[str, NDArray[np.float64]], Summary]:
    k = job.kernels
    N, nx = job.x0.shape
    nm = job.controller.n_memory
    nu = job.controller.n_output
    ne = job.plant.n_output
    n = job.n
    body_twist = job.controller.output_kind == "body_twist"
    x_all = job.x0.copy()
    out = {
        "m": np.zeros((N, nm)),
        "n_sw": np.zeros(N, np.int64),
        "first_sw": np.full(N, np.nan),
        "last_sw": np.full(N, np.nan),
        "effort": np.zeros(N),
        "rot": np.zeros(N),
        "last_bad": np.full(N, -1, np.int64),
        "v_inc": np.zeros(N, np.int64),
    }
    if job.save_all:
        saved = {
            "x": np.empty((n + 1, N, nx)),
            "error": np.empty((n + 1, N, ne)),
            "memory": np.empty((n + 1, N, nm)),
            "u": np.empty((n, N, nu)),
            "y": np.empty((n, N, ne)),
        }
    rows = min(job.chunk_steps, n) * max(job.nz, 1)

    def work(s: int) -> None:
        e_ = min(s + job.block, N)
        nl = e_ - s
        x = np.ascontiguousarray(x_all[s:e_])
        m = np.zeros((nl, nm))
        ms = np.ascontiguousarray(job.measurement.initial_state((nl,)), dtype=np.float64)
        m0 = np.ascontiguousarray(job.m0[s:e_])
        sl = {name: np.array(v[s:e_]) for name, v in out.items() if name != "m"}
        v_before = np.zeros(nl)
        sw_prev = np.zeros(nl, np.int64)
        if job.save_all:
            sx, se, sm = np.empty((n + 1, nl, nx)), np.empty((n + 1, nl, ne)), np.empty((n + 1, nl, nm))
            su, sy = np.empty((n, nl, nu)), np.empty((n, nl, ne))
        else:  # unused (the ends of the run are kept apart)
            sx, se, sm = np.empty((0, nl, nx)), np.empty((0, nl, ne)), np.empty((0, nl, nm))
            su, sy = np.empty((0, nl, nu)), np.empty((0, nl, ne))
        r, e, y = np.empty(20), np.empty(ne), np.empty(ne)
        zi, mn, u, xn = np.empty(max(job.nz, 1)), np.empty(nm), np.empty(nu), np.empty(nx)
        normals = _Normals(job, s, e_, rows)
        minit = np.empty((nl, nm))
        for k0 in range(0, n, job.chunk_steps):
            steps = min(job.chunk_steps, n - k0)
            z = normals.chunk(k0, steps)
            G.generic_entry(
                k.ref,
                k.out,
                k.step,
                k.meas,
                k.init,
                k.update,
                k.output,
                k.lyap,
                k.rprm,
                k.pprm,
                k.mprm,
                k.cprm,
                k.has_lyap,
                body_twist,
                job.save_all,
                job.period,
                k0,
                steps,
                z,
                job.nz,
                x,
                m,
                ms,
                m0,
                minit,
                sl["n_sw"],
                sl["first_sw"],
                sl["last_sw"],
                sl["effort"],
                sl["rot"],
                sl["last_bad"],
                sl["v_inc"],
                v_before,
                sw_prev,
                sx,
                se,
                sm,
                su,
                sy,
                r,
                e,
                y,
                zi,
                mn,
                u,
                xn,
                job.angle_tol,
                job.translation_tol,
            )
            job.advance(steps * nl)
        G.finish_entry(
            k.ref,
            k.out,
            k.lyap,
            k.rprm,
            k.pprm,
            k.cprm,
            k.has_lyap,
            job.save_all,
            job.period,
            n,
            x,
            m,
            sl["last_bad"],
            sl["v_inc"],
            v_before,
            sw_prev,
            sx,
            se,
            r,
            e,
            job.angle_tol,
            job.translation_tol,
        )
        x_all[s:e_] = x
        out["m"][s:e_] = m
        for name, v in sl.items():
            out[name][s:e_] = v
        if job.save_all:
            for name, a in (("x", sx), ("error", se), ("memory", sm), ("u", su), ("y", sy)):
                saved[name][:, s:e_] = a

    job.map(work)
    result = summary(job, out, x_all, body_twist)
    return (saved if job.save_all else no_samples(N, nx, ne, nm, nu)), result


def run_compiled(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel,
    reference: Reference,
    x0: NDArray[np.float64],
    n: int,
    period: float,
    *,
    seed: int | Sequence[int] | None,
    trial_ids: ArrayLike,
    noise_source: str,
    save_all: bool,
    memory0: NDArray[np.float64] | None,
    angle_tol: float,
    translation_tol: float,
    threads: int | None = None,
    block: int = 128,
    chunk_steps: int | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> tuple[dict[str, NDArray[np.float64]], Summary]:
    """Run ``n`` samples of the loop for the batch ``x0 (*B, n_x)``; returns ``(arrays, summary)`` as the
    numpy backend does (:func:`dqhybrid.systems._numpy.run_numpy`)."""
    batch = x0.shape[:-1]
    N = int(np.prod(batch)) if batch else 1
    kernels = component_kernels(plant, controller, measurement, reference)
    threads = default_threads() if threads is None else int(threads)
    if threads < 1:
        raise ValueError(f"Expected threads >= 1, got {threads}")
    counter = noise_source == "counter"
    chunk_steps = (512 if counter else 1024) if chunk_steps is None else int(chunk_steps)
    block = int(block)
    if block < 1 or chunk_steps < 1:
        raise ValueError(f"Expected block >= 1 and chunk_steps >= 1, got {block}, {chunk_steps}")
    if save_all:  # a small batch kept whole still uses every thread (results do not depend on the block)
        block = min(block, max(1, -(-N // threads)))
    nm = controller.n_memory
    m0 = np.full((N, nm), np.nan) if memory0 is None else np.ascontiguousarray(np.reshape(memory0, (N, nm)))
    job = Job(
        plant,
        controller,
        measurement,
        reference,
        kernels,
        np.ascontiguousarray(x0.reshape(N, -1)),
        m0,
        n,
        float(period),
        seed,
        np.asarray(trial_ids).reshape(-1),
        counter,
        bool(save_all),
        float(angle_tol),
        float(translation_tol),
        threads,
        block,
        chunk_steps,
        progress,
    )
    result: tuple[dict[str, NDArray[np.float64]], Summary] | None = None
    for special in SPECIAL_CASES.values():
        plan = special.plan(plant, controller, measurement, reference, period, save_all, block)
        if plan is not None:
            result = special.run(plan, job)
            break
    arrays, flat = result if result is not None else _run_generic(job)
    shaped = {name: a.reshape(a.shape[:1] + batch + a.shape[2:]) for name, a in arrays.items()}
    fields = {f: getattr(flat, f) for f in vars(flat)}
    for f, v in fields.items():
        if isinstance(v, np.ndarray) and v.shape[:1] == (N,) and f != "trial_ids":
            fields[f] = v.reshape(batch + v.shape[1:])
    return shaped, Summary(**fields)
