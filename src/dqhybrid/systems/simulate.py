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

See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.hybrid import TerminationCause
from dqhybrid.streams import NOISE_SOURCES, TrialNormals, check_seed
from dqhybrid.systems.reference import ConstantPose
from dqhybrid.systems.solution import Solution, Summary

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
]

BACKENDS = ("auto", "numpy", "compiled", "hosted", "continuous")
SAVE = ("all", "summary")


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


class RunTooLargeError(ValueError):
    """A run would keep more samples than ``max_save_bytes`` allows (raised before anything runs)."""


#: The most samples one sampled run takes (``horizon / period``): a billion samples is ~100 s of the
#: compiled loop per trajectory; ``period = 1e-300`` would otherwise loop for ever.
MAX_SAMPLES = 10**9
#: The default of ``simulate(max_save_bytes=)``: the memory ``save="all"`` may keep (4 GiB).
MAX_SAVE_BYTES = 4 * 2**30
#: Bytes of Python objects per kept sample of the numpy loop (five arrays' headers), beyond the data.
_NUMPY_SAMPLE_OVERHEAD = 5 * 112


def saved_bytes(
    plant: Plant, controller: Controller, n_samples: int, n_trajectories: int = 1, backend: str = "numpy"
) -> int:
    """The memory (bytes) ``simulate(..., save="all")`` keeps for ``n_samples`` samples.

    Every sample keeps the state, the output (twice: error and measurement), the memory and the input
    of each trajectory as float64, plus (numpy backend) the arrays' Python headers.
    """
    per = plant.n_state + 2 * plant.n_output + controller.n_memory + controller.n_output
    extra = _NUMPY_SAMPLE_OVERHEAD if backend != "compiled" else 0
    return int((n_samples + 1) * (8 * per * max(n_trajectories, 1) + extra))


def _size(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if nbytes < 1024 or unit == "EiB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024
    return f"{nbytes:.3g} EiB"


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


def _normals_source(
    seed: int | Sequence[int] | None, ids: NDArray[np.int64], nz: int, noise_source: str
) -> Callable[[int, int], NDArray[np.float64]] | None:
    """``normals(k0, steps) -> (steps, *B, nz)`` of the per-trial streams (None without noise)."""
    if not nz:
        return None
    return TrialNormals(seed, ids, nz, noise_source).chunk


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


def _check_span(reference: Reference, horizon: float) -> None:
    """A reference defined on ``[t0, t1]`` must cover ``[0, horizon]``."""
    t0, t1 = reference.span
    if t0 > 0.0 or t1 < horizon * (1 - 1e-12):
        raise ValueError(
            f"the reference {type(reference).__name__} is defined on [{t0:g}, {t1:g}] s, which does not "
            f"cover the run's [0, {horizon:g}] s: extend it or shorten the horizon"
        )


def _cut_at_nonfinite(
    arrays: dict[str, NDArray[np.float64]],
    summary: Summary,
    n: int,
    period: float,
    controller: Controller,
    angle_tol: float,
    translation_tol: float,
    lyapunov: Any,
) -> tuple[dict[str, NDArray[np.float64]], Summary, int]:
    """The compiled loop runs a NaN on to the end: cut the samples where the numpy loop stops.

    Sample ``k`` is the last kept when ``y_k``, ``u_k`` or ``x_{k+1}`` is not finite (in any
    trajectory); the summary is then recomputed from the kept samples, as the numpy loop does.
    """

    def bad(a: NDArray[np.float64]) -> NDArray[np.bool_]:
        return ~np.all(np.isfinite(a.reshape(a.shape[0], -1)), axis=-1)

    flags = bad(arrays["y"]) | bad(arrays["u"]) | bad(arrays["x"][1:])
    if not np.any(flags):
        return arrays, summary, n
    from dqhybrid.systems._numpy import summary_of_samples

    k = int(np.argmax(flags))
    cut = {
        "x": arrays["x"][: k + 1],
        "error": arrays["error"][: k + 1],
        "memory": arrays["memory"][: k + 1],
        "u": arrays["u"][:k],
        "y": arrays["y"][:k],
    }
    t = period * np.arange(k + 1, dtype=np.float64)
    body_twist = getattr(controller, "output_kind", None) == "body_twist"
    return cut, summary_of_samples(t, cut, period, body_twist, angle_tol, translation_tol, lyapunov), k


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
    save: str = "all",
    backend: str = "auto",
    memory0: RealArrayLike | None = None,
    angle_tol: float = 1e-2,
    translation_tol: float = 1e-2,
    threads: int | None = None,
    block: int = 128,
    chunk_steps: int | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float = math.inf,
    max_jumps: int = 100_000,
    max_save_bytes: float = MAX_SAVE_BYTES,
    progress: Callable[[int, int], object] | None = None,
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
    save : {"all", "summary"}
        Every sample, or none (the arrays are empty): the streaming :class:`~dqhybrid.systems.Summary`
        (which every sampled run has) is then all that is kept, ``O(N)`` memory.
    backend : {"auto", "numpy", "compiled", "hosted", "continuous"}
        See the module docstring.
    memory0 : array_like, optional
        Initial memory ``(*B, n_memory)`` (broadcast), overriding the controller's choice.
    angle_tol, translation_tol : float
        Convergence thresholds of the summary (rad, length units).
    threads, block, chunk_steps : int, optional
        The compiled backend's worker threads (default: the CPUs available), lanes per block and
        samples per noise chunk: performance only, the results do not depend on them.
    rtol, atol, max_step, max_jumps
        Options of the continuous-time solver (:func:`dqhybrid.hybrid.simulate`).
    max_save_bytes : float
        The memory ``save="all"`` may keep (:func:`saved_bytes`; default :data:`MAX_SAVE_BYTES`, 4 GiB).
        A larger run raises :class:`RunTooLargeError` before it starts; ``save="summary"`` keeps
        ``O(N)`` whatever the horizon.
    progress : callable, optional
        Called as ``progress(done, total)`` (samples of the run; for a batch, averaged over its
        trajectories) every 1024 samples of the numpy loop and after every noise chunk of the
        compiled loops (not from the counter-stream loop of the torque-driven body, which runs whole
        in one compiled call): for a progress bar of a long run.

    Returns
    -------
    Solution

    Examples
    --------
    >>> import numpy as np
    >>> from dqhybrid.control import HybridHysteresis, EtaGaussian
    >>> from dqhybrid.systems import RigidBodyKinematics, simulate
    >>> x0 = np.array([0.1, 0.0, 0.0, 0.99498744, 0.0, 0.0, 0.0, 0.0])
    >>> sol = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3), x0, 5.0, period=0.01,
    ...                measurement=EtaGaussian(0.1), seed=1, backend="numpy")
    >>> sol.x.shape, sol.u.shape, sol.memory.shape
    ((501, 8), (500, 6), (501, 1))
    >>> bool(abs(sol.x[-1, 0]) > 0.99)
    True
    """
    measurement = _default_measurement() if measurement is None else measurement
    reference = ConstantPose() if reference is None else reference
    plant = _check_components(plant, controller, measurement, reference)
    _check_feedforward(controller, reference)  # here: simulate alone knows both the law and the reference
    if backend not in BACKENDS:
        raise ValueError(f"Expected backend to be one of {BACKENDS}, got {backend!r}")
    if save not in SAVE:
        raise ValueError(f"Expected save to be one of {SAVE}, got {save!r}")
    if noise_source not in NOISE_SOURCES:
        raise ValueError(f"Expected noise_source to be one of {NOISE_SOURCES}, got {noise_source!r}")
    seed = check_seed(seed)  # also without noise: the same refusal as the command line's --seed
    x0 = plant.check_state(x0, "x0").astype(np.float64, copy=True)
    batch = x0.shape[:-1]
    ids = _trial_ids(trial_ids, batch)
    m0 = _memory0(memory0, batch, controller.n_memory)
    nz = int(measurement.n_normals)
    if nz and seed is None:
        seed = int(cast(int, np.random.SeedSequence().entropy))  # fresh entropy is an int

    if period is None or backend == "continuous":
        if backend not in ("auto", "continuous"):
            raise ValueError(
                f"backend={backend!r} needs a sample period (period=); continuous time is backend='continuous'"
            )
        if period is not None:
            raise ValueError("backend='continuous' solves continuous time: leave period unset (use max_step=)")
        if batch:
            raise ValueError(
                f"the continuous-time backend runs one trajectory: expected x0 of shape "
                f"({plant.n_state},), got {x0.shape}"
            )
        if save != "all":
            raise ValueError("the continuous-time backend saves the whole arc: save='all'")
        horizon = _check_horizon(horizon)
        _check_span(reference, horizon)
        from dqhybrid.systems._continuous import run_continuous

        arrays, arc, system = run_continuous(
            plant,
            controller,
            measurement,
            reference,
            x0,
            horizon,
            memory0=m0,
            rtol=rtol,
            atol=atol,
            max_step=max_step,
            max_jumps=max_jumps,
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
            backend="continuous",
            seed=seed,
            trial_ids=ids,
            noise_source=noise_source,
            plant=plant,
            controller=controller,
            measurement=measurement,
            reference=reference,
            arc=arc,
            system=system,
        )

    period, horizon, n = check_period_horizon(period, horizon)
    plant.check_period(period)
    _check_span(reference, n * period)
    if save == "all":
        need = saved_bytes(
            plant, controller, n, int(np.prod(batch)) if batch else 1, "compiled" if backend == "compiled" else "numpy"
        )
        if need > max_save_bytes:
            raise RunTooLargeError(
                f"save='all' would keep {n + 1} samples of {int(np.prod(batch)) if batch else 1} trajectory(ies), "
                f"about {_size(need)}, above max_save_bytes = {_size(max_save_bytes)}: keep summaries only "
                f"(save='summary'), lengthen the period or shorten the horizon"
            )
    note = ""
    missing = _kernel_ready(plant, controller, measurement, reference)
    if missing and callable(getattr(plant, "hosted", None)):  # an engine's plant: name the other one missing
        missing = _kernel_ready(None, controller, measurement, reference) or missing
    if backend == "compiled" and missing:
        raise ValueError(
            f"backend='compiled': the {missing} has no compiled kernels (give it `kernels`, "
            "see docs/architecture.md, or use backend='numpy')"
        )
    from dqhybrid.systems._hosted import hosted_ready

    hosted = hosted_ready(plant, controller, measurement, reference)
    if backend == "hosted" and not hosted:
        raise ValueError(
            f"backend='hosted' needs a plant with hosted() and the other components with compiled kernels; "
            f"{type(plant).__name__} with {type(controller).__name__}, {type(measurement).__name__} and "
            f"{type(reference).__name__} is not such a combination (use backend='numpy')"
        )
    use = backend
    if backend == "auto":
        use = "numpy" if missing else "compiled"
        if missing and hosted:
            use = "hosted"
        elif missing:
            note = f"ran on numpy: the {missing} has no compiled kernels"
            key = (type(plant), type(controller), type(measurement), type(reference))
            if key not in _WARNED:
                _WARNED.add(key)
                warnings.warn(f"simulate: {note}", CompiledBackendUnavailable, stacklevel=2)
    if use == "hosted" and save != "all":  # it keeps a trajectory's samples while that trajectory runs
        need = saved_bytes(plant, controller, n, 1, "compiled")
        if need > max_save_bytes:
            raise RunTooLargeError(
                f"the hosted backend keeps every sample of a trajectory while it runs (its summary comes from "
                f"them): {n + 1} samples, about {_size(need)}, above max_save_bytes = {_size(max_save_bytes)}: "
                "lengthen the period or shorten the horizon"
            )
    lyap = getattr(controller, "lyapunov", None)
    stop = n
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported as NONFINITE, not warned
        if use == "compiled":
            from dqhybrid.systems.compiled.run import run_compiled

            arrays, summary = run_compiled(
                plant,
                controller,
                measurement,
                reference,
                x0,
                n,
                period,
                seed=seed,
                trial_ids=ids,
                noise_source=noise_source,
                save_all=(save == "all"),
                memory0=m0,
                angle_tol=angle_tol,
                translation_tol=translation_tol,
                threads=threads,
                block=block,
                chunk_steps=chunk_steps,
                progress=progress,
            )
            if save == "all":
                arrays, summary, stop = _cut_at_nonfinite(
                    arrays, summary, n, period, controller, angle_tol, translation_tol, lyap
                )
        else:
            if use == "hosted":
                from dqhybrid.systems._hosted import run_hosted as run_loop
            else:
                from dqhybrid.systems._numpy import run_numpy as run_loop

            arrays, summary, stop = run_loop(
                plant,
                controller,
                measurement,
                reference,
                x0,
                n,
                period,
                _normals_source(seed, ids, nz, noise_source),
                save_all=(save == "all"),
                memory0=m0,
                angle_tol=angle_tol,
                translation_tol=translation_tol,
                lyapunov=lyap,
                progress=progress,
            )
    summary = type(summary)(**{**vars(summary), "trial_ids": ids})
    t: NDArray[np.float64] = cast("NDArray[np.float64]", period * np.arange(stop + 1)) if save == "all" else np.empty(0)
    j = np.arange(stop + 1) if save == "all" else np.empty(0, dtype=np.int64)
    finite = stop == n and bool(np.all(np.isfinite(summary.final_x)))
    return Solution(
        t=t,
        j=j,
        x=arrays["x"],
        error=arrays["error"],
        memory=arrays["memory"],
        u=arrays["u"],
        y=arrays["y"],
        termination=TerminationCause.T_END if finite else TerminationCause.NONFINITE,
        period=period,
        backend=use,
        seed=seed,
        trial_ids=ids,
        noise_source=noise_source,
        summary=summary,
        note=note,
        plant=plant,
        controller=controller,
        measurement=measurement,
        reference=reference,
    )
