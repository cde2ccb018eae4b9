r"""The Monte Carlo entry :func:`run_batch`: many rigid-body trajectories on the compiled backend, summaries only.

:func:`run_batch` is :func:`dqhybrid.systems.simulate` with the kinematic
rigid body, ``save="summary"`` and ``backend="compiled"``: trial
``trial_ids[i]`` draws its normals from its own stream of ``seed``
(:mod:`dqhybrid.streams`), its result is the same in any batch, thread,
block or chunk, and memory is ``O(N)``. The compiled loops, their noise
handling and their performance notes are in :mod:`dqhybrid.systems.compiled`.
See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.control import noise as _noise
from dqhybrid.streams import check_seed
from dqhybrid.systems import Convergence, Execution, RigidBodyKinematics, SaveAt, Summary, simulate
from dqhybrid.systems.compiled.common import SUBNORMAL_FLUSH, V_INCREASE_TOL

if TYPE_CHECKING:
    from dqhybrid.control import Controller, MeasurementModel

# SUBNORMAL_FLUSH and V_INCREASE_TOL are the loops' constants, re-exported: the results are defined by them.
__all__ = ["run_batch", "SUBNORMAL_FLUSH", "V_INCREASE_TOL", "warmup"]


def run_batch(
    controller: Controller,
    measurement: MeasurementModel | None,
    x0: RealArrayLike,
    horizon: float,
    period: float,
    *,
    seed: int | Sequence[int] | None,
    trial_ids: ArrayLike | None = None,
    h0: RealArrayLike | None = None,
    threads: int | None = None,
    block: int = 128,
    chunk_steps: int | None = None,
    angle_tol: float = 1e-2,
    translation_tol: float = 1e-2,
    noise_source: str = "pcg64",
) -> Summary:
    r"""Simulate ``N`` sampled-data rigid-body trajectories on the compiled backend; their summaries.

    Parameters
    ----------
    controller : Controller
        A controller with compiled kernels (every shipped rigid-body law).
    measurement : MeasurementModel or None
        A model with a compiled kernel (every shipped one); None: the true error.
    x0 : array_like, shape (N, 8) or (8,)
        Initial unit pose errors ``[w, x, y, z, w', x', y', z']`` (one is broadcast to every trial).
    horizon, period : float
        ``K = round(horizon / period)`` samples.
    seed : int or sequence of int
        Root seed of the per-trial streams.
    trial_ids : array_like of int, shape (N,), optional
        Default ``arange(N)``.
    h0 : float or array_like, shape (N,), optional
        Initial memory (``±1``) of the hysteresis laws, overriding the controller's ``h0``.
    threads : int, optional
        Worker threads (default: the CPUs available).
    block, chunk_steps : int
        Lanes per block and samples per noise chunk (performance only; ``chunk_steps``
        defaults to 1024 for ``"pcg64"``, 512 for ``"counter"``).
    angle_tol, translation_tol : float
        Thresholds of the convergence time.
    noise_source : {"pcg64", "counter"}
        Per-trial PCG64 generators drawn by numpy (default) or the counter-based stream.

    Returns
    -------
    Summary
        Arrays of shape ``(N,)`` (``final_x`` ``(N, 8)``).

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis, EtaGaussian
    >>> s = run_batch(HybridHysteresis(1.0, 1.0, 0.3), EtaGaussian(0.1), [1, 0, 0, 0, 0, 0, 0, 0],
    ...               1.0, 0.01, seed=0, trial_ids=range(4))
    >>> s.n_switches.shape
    (4,)
    """
    x0 = as_dq(x0, "x0")
    if x0.ndim not in (1, 2):
        raise ValueError(f"Expected x0 to have shape (N, 8) or (8,), got {x0.shape}")
    check_unit_dq(x0, "x0")
    seed = check_seed(seed)
    if trial_ids is None:
        trial_ids = np.arange(x0.shape[0] if x0.ndim == 2 else 1)
    ids = np.asarray(trial_ids)
    if ids.dtype.kind not in "iu" or ids.ndim > 1:  # float ids would be truncated: 0.5 and 0.7 the same stream
        raise ValueError(f"Expected trial_ids to be integers of shape (N,), got {ids.shape} {ids.dtype}")
    trial_ids = ids.astype(np.int64).reshape(-1)
    ntr = trial_ids.size
    if x0.ndim == 2 and x0.shape[0] not in (1, ntr):
        raise ValueError(f"Expected x0 to have {ntr} rows (one per trial), got {x0.shape[0]}")
    memory0 = None
    if h0 is not None:
        memory0 = np.array(np.broadcast_to(np.asarray(h0, dtype=np.float64), (ntr,)))
        if not np.all(np.abs(memory0) == 1.0):
            raise ValueError(f"Expected h0 in {{-1, 1}}, got {h0!r}")
    if not hasattr(controller, "output_kind"):
        raise TypeError(f"Expected controller to be a dqhybrid.control.Controller, got {type(controller).__name__}")
    sol = simulate(
        RigidBodyKinematics(),
        controller,
        np.broadcast_to(x0, (ntr, 8)),
        horizon,
        period=period,
        measurement=_noise.NoNoise() if measurement is None else measurement,
        seed=seed,
        trial_ids=trial_ids,
        noise_source=noise_source,
        saveat=SaveAt(save="summary"),
        backend="compiled",
        memory0=memory0,
        convergence=Convergence(angle_tol, translation_tol),
        execution=Execution(threads=threads, block=block, chunk_steps=chunk_steps),
    )
    return cast(Summary, sol.summary)  # a sampled run has its summary


def warmup(noise_source: str = "pcg64") -> None:
    """Compile (or load from the on-disk cache) the entry points of the common case.

    That is the hybrid law with eta-Gaussian noise at a small period (the
    generic loop for step 0, the short-series fast loop after it) on the noise
    stream ``noise_source``.
    """
    from dqhybrid.control import HybridHysteresis

    run_batch(
        HybridHysteresis(1.0, 1.0, 0.3),
        _noise.EtaGaussian(0.1),
        np.eye(8)[0],
        0.02,
        0.01,
        seed=0,
        threads=1,
        noise_source=noise_source,
    )
