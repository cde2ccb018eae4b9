r"""One entry point for every closed loop: :func:`simulate`.

``simulate(plant, controller, x0, horizon, period=T, ...)`` runs the
sampled-data loop a digital controller runs (it samples at ``t_k = k T``,
updates its memory, holds its output; the plant moves exactly between
samples where it allows); without ``period`` it solves the continuous-time
closed loop as a hybrid system with event location. ``x0`` may carry batch
axes: trajectory ``i`` of the batch is trial ``trial_ids[i]`` and draws its
noise from its own stream of the root ``seed`` (:mod:`dqhybrid.streams`),
so its result does not depend on the batch it runs in, on the backend or on
how the work is split.

Backends (``backend=``):

* ``"numpy"``: the components' numpy methods (:mod:`dqhybrid.systems._numpy`);
  every component runs here.
* ``"compiled"``: one compiled loop calling the components' per-element
  kernels (:mod:`dqhybrid.systems.compiled`); a component without kernels
  cannot run there (an error names it).
* ``"hosted"``: a Python loop calling a plant's per-element Python functions
  (``plant.hosted()``: a plant an engine such as MuJoCo simulates) and the other
  components' compiled kernels (:mod:`dqhybrid.systems._hosted`).
* ``"continuous"``: the hybrid solver (:mod:`dqhybrid.systems._continuous`);
  deterministic measurements only, one trajectory.
* ``"auto"`` (default): ``"continuous"`` without a period; otherwise
  ``"compiled"`` when every component has kernels, ``"hosted"`` when the plant
  is hosted and the others have kernels, else ``"numpy"``, saying
  so once per combination (a :class:`CompiledBackendUnavailable` warning)
  and in :attr:`Solution.note`.

The options come grouped (:mod:`dqhybrid.systems.options`): ``saveat=SaveAt(...)`` (what is
kept), ``solver=SolverOptions(...)`` (continuous time), ``convergence=Convergence(...)`` and
``execution=Execution(...)``; the keywords they replace (``save=``, ``rtol=``, ``threads=``, ...)
still work for this release, with a ``DeprecationWarning``. :func:`simulate` validates its
arguments into one :class:`~dqhybrid.systems.backend.Problem`, picks a backend and runs it
(:mod:`dqhybrid.systems.backend`).

See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.streams import NOISE_SOURCES, check_seed
from dqhybrid.systems.backend import ADAPTERS, CompiledBackend, Job, Problem, check_span
from dqhybrid.systems.options import (
    MAX_SAVE_BYTES,
    SAVE,
    Convergence,
    Execution,
    RunTooLargeError,
    SaveAt,
    SolverOptions,
    human_bytes,
    saved_bytes,
)
from dqhybrid.systems.reference import ConstantPose
from dqhybrid.systems.solution import Solution

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel, NoNoise
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference

__all__ = [
    "simulate",
    "check_period_horizon",
    "CompiledBackendUnavailable",
    "MissingFeedforwardWarning",
    "RunTooLargeError",
    "BACKENDS",
    "SAVE",
    "NOISE_SOURCES",
    "PERIOD_TOLERANCE",
    "MAX_SAMPLES",
    "MAX_SAVE_BYTES",
    "saved_bytes",
    "SaveAt",
    "SolverOptions",
    "Convergence",
    "Execution",
    "DEPRECATED_KEYWORDS",
]

BACKENDS = ("auto", "numpy", "compiled", "hosted", "continuous")


class CompiledBackendUnavailable(UserWarning):
    """``backend="auto"`` ran a combination on numpy because a component has no compiled kernel."""


class MissingFeedforwardWarning(UserWarning):
    """A law that tracks a moving reference only with its model (``mass``, ``inertia``: the feed-forward
    of the reference's twist) was given a moving reference without it, and runs as a set-point law.

    (:class:`dqhybrid.control.HybridPoseWrench` without its model ends a screw motion with about five
    times the translation error.) A warning, not an error: a set-point law under a moving reference
    is a legitimate comparison; give the parameters it names to track.
    """


def _check_feedforward(controller: Any, reference: Any) -> None:
    """Warn :class:`MissingFeedforwardWarning` (one line) when ``reference`` moves and ``controller`` lacks
    any of its ``feedforward_parameters``. Python's default filter shows it once per calling line."""
    if getattr(reference, "constant", False):
        return
    missing = [p for p in getattr(controller, "feedforward_parameters", ()) if getattr(controller, p, None) is None]
    if missing:
        warnings.warn(
            f"simulate: {type(controller).__name__} has no {' and no '.join(missing)}, so it follows the moving "
            f"reference {type(reference).__name__} as a set-point law (no feed-forward of its twist; a larger "
            f"tracking error); give {' and '.join(missing)} (the plant's model; at the torque level's wrench "
            "input a unit body: mass = 1, inertia = identity) to track it",
            MissingFeedforwardWarning,
            stacklevel=3,
        )


#: The most samples one sampled run takes (``horizon / period``): a billion samples is ~100 s of the
#: compiled loop per trajectory; ``period = 1e-300`` would otherwise loop for ever.
MAX_SAMPLES = 10**9


_WARNED: set[tuple[type, ...]] = set()


#: How far (relative) horizon / period may be from a whole number (round-off of decimal periods).
PERIOD_TOLERANCE = 1e-9


def check_period_horizon(period: float, horizon: float) -> tuple[float, float, int]:
    """Validate a sample period and a horizon; returns ``(period, horizon, n_samples)``."""
    for name, v in (("period", period), ("horizon", horizon)):
        if isinstance(v, (str, bytes, bool, np.bool_)):  # float("1") and float(True) would pass
            raise TypeError(f"Expected {name} to be a real number, got {type(v).__name__} {v!r}")
    try:
        period = float(period)
        horizon = float(horizon)
    except (TypeError, ValueError):
        raise TypeError("Expected period and horizon to be real numbers") from None
    if not np.isfinite(period) or period <= 0.0:
        raise ValueError(f"Expected period > 0 and finite, got {period!r}")
    if not np.isfinite(horizon) or horizon <= 0.0:
        raise ValueError(f"Expected horizon > 0 and finite, got {horizon!r}")
    ratio = horizon / period
    n = int(round(ratio))
    if n < 1:
        raise ValueError(f"Expected horizon >= period, got horizon={horizon!r}, period={period!r}")
    if ratio > MAX_SAMPLES:
        raise ValueError(
            f"Expected at most {MAX_SAMPLES:.0e} samples per run, got horizon / period = {ratio:.3g} "
            f"(horizon={horizon!r}, period={period!r}): lengthen the period or shorten the horizon"
        )
    if abs(ratio - n) > PERIOD_TOLERANCE * ratio:
        # a run takes whole periods: rounding would end it at n T, not at the horizon
        raise ValueError(
            f"Expected the horizon to be a whole number of periods, got horizon / period = {ratio:.9g} "
            f"(horizon={horizon!r}, period={period!r}); choose a period that divides the horizon"
        )
    return period, horizon, n


def _default_measurement() -> NoNoise:
    from dqhybrid.control.noise import NoNoise

    return NoNoise()


def _check_components(
    plant: Plant, controller: Controller, measurement: MeasurementModel, reference: Reference
) -> Plant:
    for name, obj, attrs in (
        ("plant", plant, ("n_state", "input_kind", "output", "step", "check_state")),
        ("controller", controller, ("output_kind", "n_memory", "n_output", "initial_memory", "update", "output")),
        ("measurement", measurement, ("n_normals", "measure", "initial_state")),
        ("reference", reference, ("sample",)),
    ):
        missing = [a for a in attrs if not hasattr(obj, a)]
        if missing:
            raise TypeError(
                f"Expected {name} to follow the {name} protocol (docs/architecture.md), got "
                f"{type(obj).__name__} without {', '.join(missing)}"
            )
    need = int(getattr(measurement, "min_output", 8))
    if need > int(getattr(plant, "n_output", 8)):
        raise ValueError(
            f"measurement {type(measurement).__name__} needs a plant output of >= {need} components "
            f"(pose and twist errors), but the {type(plant).__name__} plant gives {plant.n_output}"
        )
    if controller.output_kind != plant.input_kind:
        try:
            plant = plant.with_input(controller.output_kind)
        except ValueError as exc:
            raise ValueError(
                f"controller {type(controller).__name__} outputs {controller.output_kind}: {exc}"
            ) from None
    return plant


def _trial_ids(trial_ids: ArrayLike | None, batch: tuple[int, ...]) -> NDArray[np.int64]:
    size = int(np.prod(batch)) if batch else 1
    if trial_ids is None:
        return np.arange(size, dtype=np.int64).reshape(batch)
    ids = np.asarray(trial_ids)
    if ids.dtype.kind not in "iu" or ids.size != size:
        raise ValueError(
            f"Expected trial_ids: {size} integers (one per trajectory of batch shape {batch}), "
            f"got {np.shape(trial_ids)} {ids.dtype}"
        )
    if np.any(ids < 0):
        raise ValueError(f"Expected trial_ids >= 0 (they key the noise streams), got {int(ids.min())}")
    return ids.astype(np.int64).reshape(batch)


def _memory0(memory0: RealArrayLike | None, batch: tuple[int, ...], n_memory: int) -> NDArray[np.float64] | None:
    if memory0 is None:
        return None
    m = np.asarray(memory0, dtype=np.float64)
    if m.ndim == 0 or (n_memory == 1 and m.shape == batch):  # one number per trajectory
        m = m[..., None]
    try:
        return np.array(np.broadcast_to(m, batch + (n_memory,)))
    except ValueError:
        raise ValueError(f"Expected memory0 to broadcast to {batch + (n_memory,)}, got {np.shape(memory0)}") from None


_SAVEAT = SaveAt()
_SOLVER = SolverOptions()
_CONVERGENCE = Convergence()
_EXECUTION = Execution()

#: The keywords of ``simulate`` before the option objects (deprecated; removed in the next release):
#: old keyword -> (the ``simulate`` keyword of its option object, the object's field).
DEPRECATED_KEYWORDS: dict[str, tuple[str, str]] = {
    "save": ("saveat", "save"),
    "max_save_bytes": ("saveat", "max_bytes"),
    "rtol": ("solver", "rtol"),
    "atol": ("solver", "atol"),
    "max_step": ("solver", "max_step"),
    "max_jumps": ("solver", "max_jumps"),
    "angle_tol": ("convergence", "angle_tol"),
    "translation_tol": ("convergence", "translation_tol"),
    "threads": ("execution", "threads"),
    "block": ("execution", "block"),
    "chunk_steps": ("execution", "chunk_steps"),
    "progress": ("execution", "progress"),
}
_OPTION_TYPES: dict[str, type] = {
    "saveat": SaveAt,
    "solver": SolverOptions,
    "convergence": Convergence,
    "execution": Execution,
}


def _options(given: dict[str, Any], legacy: dict[str, Any]) -> dict[str, Any]:
    """The four option objects from ``given`` (the keywords' values) and the deprecated ``legacy`` keywords."""
    for key, value in given.items():
        option = _OPTION_TYPES[key]
        if not isinstance(value, option):
            raise TypeError(f"Expected {key} to be a {option.__name__}, got {type(value).__name__} {value!r}")
    if not legacy:
        return given
    unknown = sorted(set(legacy) - set(DEPRECATED_KEYWORDS))
    if unknown:
        raise TypeError(f"simulate() got an unexpected keyword argument {unknown[0]!r}")
    defaults = {"saveat": _SAVEAT, "solver": _SOLVER, "convergence": _CONVERGENCE, "execution": _EXECUTION}
    fields: dict[str, dict[str, Any]] = {}
    for old, value in legacy.items():
        key, field = DEPRECATED_KEYWORDS[old]
        kind = _OPTION_TYPES[key].__name__
        if given[key] is not defaults[key]:
            raise TypeError(f"simulate() got both {old}= (deprecated) and {key}=: give {key}={kind}({field}=...) only")
        warnings.warn(
            f"simulate({old}=...) is deprecated: pass {key}={kind}({field}=...)",
            DeprecationWarning,
            stacklevel=3,
        )
        fields.setdefault(key, {})[field] = value
    return {key: replace(given[key], **fields[key]) if key in fields else given[key] for key in given}


def _check_save_bytes(p: Problem, backend: str) -> None:
    if p.saveat.save != "all":
        return
    n_traj = p.n_trajectories
    need = saved_bytes(p.plant, p.controller, p.n, n_traj, "compiled" if backend == "compiled" else "numpy")
    if need > p.saveat.max_bytes:
        raise RunTooLargeError(
            f"save='all' would keep {p.n + 1} samples of {n_traj} trajectory(ies), about {human_bytes(need)}, above "
            f"max_save_bytes = {human_bytes(p.saveat.max_bytes)}: keep summaries only "
            "(save='summary'), "
            "lengthen the period or shorten the horizon"
        )


def _pick(p: Problem, backend: str) -> tuple[str, Job]:
    """The backend that runs ``p`` (``backend="auto"``: the first that is ready) and its job."""
    if backend != "auto":
        job = ADAPTERS[backend].ready(p)
        if isinstance(job, str):
            raise ValueError(job)
        return backend, job
    if p.period is None:
        job = ADAPTERS["continuous"].ready(p)
        assert not isinstance(job, str)  # (it refuses only a period)
        return "continuous", job
    for name in ("compiled", "hosted"):
        job = ADAPTERS[name].ready(p)
        if not isinstance(job, str):
            return name, job
    note = f"ran on numpy: the {CompiledBackend.missing(p)} has no compiled kernels"
    key = (type(p.plant), type(p.controller), type(p.measurement), type(p.reference))
    if key not in _WARNED:
        _WARNED.add(key)
        warnings.warn(f"simulate: {note}", CompiledBackendUnavailable, stacklevel=3)
    job = ADAPTERS["numpy"].ready(p)
    assert not isinstance(job, str)
    return "numpy", replace(job, note=note)


def simulate(
    plant: Plant,
    controller: Controller,
    x0: RealArrayLike,
    horizon: float,
    *,
    period: float | None = None,
    measurement: MeasurementModel | None = None,
    reference: Reference | None = None,
    seed: int | Sequence[int] | None = None,
    trial_ids: ArrayLike | None = None,
    noise_source: str = "pcg64",
    memory0: RealArrayLike | None = None,
    backend: str = "auto",
    saveat: SaveAt = _SAVEAT,
    solver: SolverOptions = _SOLVER,
    convergence: Convergence = _CONVERGENCE,
    execution: Execution = _EXECUTION,
    **deprecated: Any,
) -> Solution:
    r"""Simulate a closed loop: plant, controller, measurement model, reference.

    Parameters
    ----------
    plant : Plant
        E.g. :class:`~dqhybrid.systems.RigidBodyKinematics` or a
        :class:`~dqhybrid.robots.ManipulatorKinematics`.
    controller : Controller
        A :class:`dqhybrid.control.Controller` whose ``output_kind`` the plant takes.
    x0 : array_like, shape (*B, n_state)
        Initial plant state(s); ``B`` is the batch shape (``()`` for one trajectory).
    horizon : float
        Simulated time (s); a sampled run takes ``K = round(horizon / period)`` samples.
    period : float, optional
        The controller's sample period ``T`` (s). None: continuous time.
    measurement : MeasurementModel, optional
        What the controller sees of the plant's output; default: the true output.
    reference : Reference, optional
        Default: :class:`~dqhybrid.systems.ConstantPose` at the identity.
    seed : int or sequence of int, optional
        Root seed of the per-trial noise streams. None: fresh entropy, recorded in
        :attr:`Solution.seed` (so the run can be repeated).
    trial_ids : array_like of int, shape B, optional
        The trial id (noise stream) of each trajectory; default ``arange``.
    noise_source : {"pcg64", "counter"}
        Per-trial PCG64 generators, or the counter-based stream (:mod:`dqhybrid.streams`).
    memory0 : array_like, optional
        Initial memory ``(*B, n_memory)`` (broadcast), overriding the controller's choice.
    backend : {"auto", "numpy", "compiled", "hosted", "continuous"}
        See the module docstring.
    saveat : SaveAt
        What is kept (every sample or the summary only) and the memory cap
        (:class:`~dqhybrid.systems.SaveAt`).
    solver : SolverOptions
        The continuous-time solver's tolerances and limits (:class:`~dqhybrid.systems.SolverOptions`).
    convergence : Convergence
        The thresholds of the summary's convergence time (:class:`~dqhybrid.systems.Convergence`).
    execution : Execution
        Threads, block, noise chunk and progress callback (:class:`~dqhybrid.systems.Execution`):
        performance only, the results do not depend on them.
    **deprecated
        The keywords before the option objects (``save``, ``max_save_bytes``, ``rtol``, ``atol``,
        ``max_step``, ``max_jumps``, ``angle_tol``, ``translation_tol``, ``threads``, ``block``,
        ``chunk_steps``, ``progress``; :data:`DEPRECATED_KEYWORDS`) still work for this release, with a
        ``DeprecationWarning`` naming the option that replaces each; giving one together with its
        option object is a ``TypeError``.

    Returns
    -------
    Solution

    Examples
    --------
    >>> import numpy as np
    >>> from dqhybrid.control import HybridHysteresis, EtaGaussian
    >>> from dqhybrid.systems import RigidBodyKinematics, SaveAt, simulate
    >>> x0 = np.array([0.1, 0.0, 0.0, 0.99498744, 0.0, 0.0, 0.0, 0.0])
    >>> sol = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 5.0, period=0.01,
    ...                measurement=EtaGaussian(0.1), seed=1, backend="numpy")
    >>> sol.x.shape, sol.u.shape, sol.memory.shape
    ((501, 8), (500, 6), (501, 1))
    >>> bool(abs(sol.x[-1, 0]) > 0.99)
    True
    >>> ends = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 5.0, period=0.01,
    ...                 measurement=EtaGaussian(0.1), seed=1, backend="numpy", saveat=SaveAt(save="summary"))
    >>> ends.x.shape, bool(np.all(ends.summary.final_x == sol.x[-1]))
    ((0, 8), True)
    """
    opts = _options(
        {"saveat": saveat, "solver": solver, "convergence": convergence, "execution": execution}, deprecated
    )
    measurement = _default_measurement() if measurement is None else measurement
    reference = ConstantPose() if reference is None else reference
    plant = _check_components(plant, controller, measurement, reference)
    _check_feedforward(controller, reference)  # here: simulate alone knows both the law and the reference
    if backend not in BACKENDS:
        raise ValueError(f"Expected backend to be one of {BACKENDS}, got {backend!r}")
    if noise_source not in NOISE_SOURCES:
        raise ValueError(f"Expected noise_source to be one of {NOISE_SOURCES}, got {noise_source!r}")
    seed = check_seed(seed)  # also without noise: the same refusal as the command line's --seed
    x0 = plant.check_state(x0, "x0").astype(np.float64, copy=True)
    batch = x0.shape[:-1]
    ids = _trial_ids(trial_ids, batch)
    m0 = _memory0(memory0, batch, controller.n_memory)
    if int(measurement.n_normals) and seed is None:
        seed = int(cast(int, np.random.SeedSequence().entropy))  # fresh entropy is an int
    n = 0
    if period is not None and backend != "continuous":
        period, horizon, n = check_period_horizon(period, horizon)
        plant.check_period(period)
        check_span(reference, n * period)
    p = Problem(plant, controller, measurement, reference, x0, horizon, period, n, seed, ids, noise_source, m0, **opts)
    if period is not None and backend != "continuous":
        _check_save_bytes(p, backend)
    name, job = _pick(p, backend)
    return ADAPTERS[name].run(job)
