r"""The hosted backend of :func:`dqhybrid.systems.simulate`: a Python loop for plants an engine simulates.

A plant whose step is another program's (MuJoCo's ``mj_step``, Pinocchio's
dynamics: :class:`dqhybrid.robots.ManipulatorDynamics`) cannot run inside a
compiled loop, and the numpy backend's vectorised methods cost more per sample
than such a step itself. The plant names per-element Python functions instead
(``plant.hosted() -> {"output": fn(x, r, e_out), "step": fn(x, u, T, x_out)}``),
and this loop calls them with the other components' compiled kernels (the
kernel ABI of :mod:`dqhybrid.systems.compiled`), one trajectory after another,
sample by sample, in the order of :mod:`dqhybrid.systems._numpy`: reference,
output, measurement, memory update, output, step.

Every sample of a trajectory is kept while it runs; its summary is computed from
them with the numpy backend's own definitions
(:func:`dqhybrid.systems._numpy.summary_of_samples`), and with
``save="summary"`` the samples are then dropped. The loop stops at a non-finite
value as the numpy loop does; a batch stops at the first sample where any of its
trajectories did. See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import NDArray

from dqhybrid.systems._numpy import summary_of_samples
from dqhybrid.systems.solution import Summary

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference

__all__ = ["run_hosted", "hosted_ready"]


def hosted_ready(plant: Plant, controller: Controller, measurement: MeasurementModel, reference: Reference) -> bool:
    """Whether the combination runs here: a plant with ``hosted()``, the others with compiled kernels."""
    if not callable(getattr(plant, "hosted", None)):
        return False
    return all(getattr(c, "kernels", None) for c in (controller, measurement, reference))


@numba.njit(cache=True)
def _finite(a: Any) -> bool:  # pragma: no cover - compiled
    """Every value of ``a`` finite (numpy's isfinite().all() costs more than a sample's arithmetic here)."""
    for v in a:
        if not math.isfinite(v):
            return False
    return True


def _lane(
    fns: dict[str, Callable[..., None]],
    k: Any,
    x0: NDArray[np.float64],
    n: int,
    period: float,
    z: NDArray[np.float64] | None,
    ms: NDArray[np.float64],
    m0: NDArray[np.float64] | None,
    n_out: int,
    n_mem: int,
    n_u: int,
    r_all: NDArray[np.float64],
    progress: Callable[[int], object] | None,
) -> tuple[dict[str, NDArray[np.float64]], int]:
    """One trajectory's samples ``0 .. stop`` and ``stop`` (``n``, or where a value stopped being finite)."""
    ns = x0.shape[0]
    X = np.empty((n + 1, ns))
    E = np.empty((n + 1, n_out))
    Y = np.empty((n + 1, n_out))
    M = np.empty((n + 1, n_mem))
    U = np.empty((n, n_u))
    X[0] = x0
    output, step = fns["output"], fns["step"]
    meas, init, update, law = k.meas, k.init, k.update, k.output
    mprm, cprm = k.mprm, k.cprm
    zk = np.zeros(0)
    stop = n
    for i in range(n):
        if progress is not None and i and i % 1024 == 0:
            progress(i)
        t = i * period
        r = r_all[i] if r_all.shape[0] > 1 else r_all[0]
        output(X[i], r, E[i])
        meas(t, E[i], z[i] if z is not None else zk, ms, mprm, period, Y[i])
        if not _finite(Y[i]):
            stop = i
            break
        if i == 0:
            if m0 is None:
                init(t, Y[0], r, cprm, M[0])
            else:
                M[0] = m0
        update(t, Y[i], M[i], r, cprm, M[i + 1])
        law(t, Y[i], M[i + 1], r, cprm, U[i])
        if not _finite(U[i]):
            stop = i
            break
        step(X[i], U[i], period, X[i + 1])
        if not _finite(X[i + 1]):
            stop = i
            break
    if stop == 0 and not (n and np.isfinite(Y[0]).all()):  # no memory was made: as the numpy loop
        M[0] = np.nan if m0 is None else m0
    r = r_all[stop] if r_all.shape[0] > 1 else r_all[0]
    output(X[stop], r, E[stop])
    return {
        "x": X[: stop + 1],
        "error": E[: stop + 1],
        "y": Y[:stop],
        "memory": M[: stop + 1],
        "u": U[:stop],
    }, stop


def run_hosted(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel,
    reference: Reference,
    x0: NDArray[np.float64],
    n: int,
    period: float,
    normals: Callable[[int, int], NDArray[np.float64]] | None,
    *,
    save_all: bool,
    memory0: NDArray[np.float64] | None,
    angle_tol: float,
    translation_tol: float,
    lyapunov: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> tuple[dict[str, NDArray[np.float64]], Summary, int]:
    """Run ``n`` samples of the loop, as :func:`dqhybrid.systems._numpy.run_numpy` (same arguments, same
    results up to the round-off of the kernels against the numpy methods)."""
    from dqhybrid.params import kernel_parameters
    from dqhybrid.systems.compiled.job import kernel

    fns = plant.hosted()  # type: ignore[attr-defined]  # hosted_ready checked it
    k = SimpleNamespace(
        meas=kernel(measurement, "measurement", "measure"),
        init=kernel(controller, "controller", "init"),
        update=kernel(controller, "controller", "update"),
        output=kernel(controller, "controller", "output"),
        mprm=kernel_parameters(measurement),
        cprm=kernel_parameters(controller),
    )
    batch = x0.shape[:-1]
    lanes = x0.reshape(-1, x0.shape[-1])
    L = lanes.shape[0]
    n_out, n_mem, n_u = int(plant.n_output), int(controller.n_memory), int(controller.n_output)
    t = period * np.arange(n + 1, dtype=np.float64)
    if getattr(reference, "constant", False):
        r_all = np.asarray(reference.sample(0.0).as_vector(), dtype=np.float64)[None]
    else:
        r_all = np.stack([np.asarray(reference.sample(float(tk)).as_vector(), dtype=np.float64) for tk in t])
    z_all = normals(0, n).reshape(n, L, -1) if normals is not None and n else None
    ms_all = np.ascontiguousarray(measurement.initial_state((L,)), dtype=np.float64)
    m0 = None if memory0 is None else memory0.reshape(L, -1)
    runs = []
    for i in range(L):
        tick = None if progress is None else (lambda done, i=i: progress((i * n + done) // L, n))
        z = None if z_all is None else np.ascontiguousarray(z_all[:, i])
        runs.append(
            _lane(
                fns, k, lanes[i], n, period, z, ms_all[i], None if m0 is None else m0[i], n_out, n_mem, n_u, r_all, tick
            )
        )
    stop = min(s for _, s in runs)
    per = [
        {key: v[: stop + 1] if key in ("x", "error", "memory") else v[:stop] for key, v in a.items()} for a, _ in runs
    ]
    arrays = {
        key: np.stack([a[key] for a in per], axis=1).reshape((-1,) + batch + per[0][key].shape[1:]) for key in per[0]
    }
    if progress is not None:
        progress(stop, n)
    if arrays["u"].shape[0] == 0 and n_u:
        arrays["u"] = np.empty((0,) + batch + (n_u,))
    summary = summary_of_samples(
        t[: stop + 1], arrays, period, controller.output_kind == "body_twist", angle_tol, translation_tol, lyapunov
    )
    if not save_all:
        arrays = {key: np.empty((0,) + v.shape[1:]) for key, v in arrays.items()}
    return arrays, summary, stop
