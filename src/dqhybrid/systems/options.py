r"""The grouped options of :func:`dqhybrid.systems.simulate`, in the style of diffrax's ``SaveAt``.

Four small frozen objects, each validated when built (an error names the field, the value and
what is allowed), each with a readable ``repr``:

* :class:`SaveAt`: what a run keeps (every sample, or the streaming summary only) and the memory
  cap of keeping every sample;
* :class:`SolverOptions`: the continuous-time solver's tolerances and limits
  (:func:`dqhybrid.hybrid.simulate`);
* :class:`Convergence`: the thresholds of a run's convergence time (:class:`~dqhybrid.systems.Summary`);
* :class:`Execution`: how the batch is split and reported (threads, lanes per block, samples per
  noise chunk, a progress callback): performance only, the results do not depend on it.

``simulate(plant, controller, x0, horizon, period=T, saveat=SaveAt(save="summary"),
convergence=Convergence(angle_tol=1e-3))``. A user's own summary callable is not an option here
(yet): compute it from the returned :class:`~dqhybrid.systems.Solution`.
See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral, Real
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.systems.plant import Plant

__all__ = [
    "SaveAt",
    "SolverOptions",
    "Convergence",
    "Execution",
    "SAVE",
    "MAX_SAVE_BYTES",
    "RunTooLargeError",
    "saved_bytes",
    "human_bytes",
]

#: The choices of :attr:`SaveAt.save`.
SAVE = ("all", "summary")
#: The default of :attr:`SaveAt.max_bytes`: the memory ``save="all"`` may keep (4 GiB).
MAX_SAVE_BYTES = 4 * 2**30
#: Bytes of Python objects per kept sample of the numpy loop (five arrays' headers), beyond the data.
_NUMPY_SAMPLE_OVERHEAD = 5 * 112


class RunTooLargeError(ValueError):
    """A run would keep more samples than :attr:`SaveAt.max_bytes` allows (raised before anything runs)."""


def saved_bytes(
    plant: Plant, controller: Controller, n_samples: int, n_trajectories: int = 1, backend: str = "numpy"
) -> int:
    """The memory (bytes) ``simulate(..., saveat=SaveAt(save="all"))`` keeps for ``n_samples`` samples.

    Every sample keeps the state, the output (twice: error and measurement), the memory and the input
    of each trajectory as float64, plus (numpy backend) the arrays' Python headers.
    """
    per = plant.n_state + 2 * plant.n_output + controller.n_memory + controller.n_output
    extra = _NUMPY_SAMPLE_OVERHEAD if backend != "compiled" else 0
    return int((n_samples + 1) * (8 * per * max(n_trajectories, 1) + extra))


def human_bytes(nbytes: float) -> str:
    """``nbytes`` in binary units, three digits: ``human_bytes(2**20) == "1 MiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if nbytes < 1024 or unit == "EiB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024
    return f"{nbytes:.3g} EiB"


def _real(owner: str, name: str, value: Any, *, low: float, strict: bool, allowed: str) -> float:
    """``value`` as a float ``>= low`` (``> low`` if ``strict``), not NaN; ``inf`` passes."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(
            f"Expected {owner}.{name} to be a real number ({allowed}), got {type(value).__name__} {value!r}"
        )
    v = float(value)
    if math.isnan(v) or v < low or (strict and v == low):
        raise ValueError(f"Expected {owner}.{name} {allowed}, got {value!r}")
    return v


def _int(owner: str, name: str, value: Any, *, low: int, optional: bool = False) -> int | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, Integral):
        what = "an integer or None" if optional else "an integer"
        raise TypeError(f"Expected {owner}.{name} to be {what} >= {low}, got {type(value).__name__} {value!r}")
    if int(value) < low:
        raise ValueError(f"Expected {owner}.{name} >= {low}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class SaveAt:
    """What a run keeps.

    Parameters
    ----------
    save : {"all", "summary"}
        Every sample (``Solution.t``, ``x``, ``u``, ...), or none (the arrays are empty): the
        streaming :class:`~dqhybrid.systems.Summary`, which every sampled run has, is then all that
        is kept, ``O(N)`` memory whatever the horizon. The continuous-time backend keeps the whole
        arc (``"all"`` only).
    max_bytes : float
        The memory ``save="all"`` may keep (:func:`~dqhybrid.systems.options.saved_bytes`; default
        :data:`MAX_SAVE_BYTES`, 4 GiB); a larger run raises :class:`RunTooLargeError` before it
        starts. ``> 0``; ``inf``: no cap.

    Examples
    --------
    >>> SaveAt(save="summary")
    SaveAt(save='summary', max_bytes=4294967296)
    """

    save: str = "all"
    max_bytes: float = MAX_SAVE_BYTES

    def __post_init__(self) -> None:
        if not isinstance(self.save, str) or self.save not in SAVE:
            raise ValueError(f"Expected SaveAt.save to be one of {SAVE}, got {self.save!r}")
        _real("SaveAt", "max_bytes", self.max_bytes, low=0.0, strict=True, allowed="> 0 (bytes; inf: no cap)")


@dataclass(frozen=True)
class SolverOptions:
    """The continuous-time solver's options (:func:`dqhybrid.hybrid.simulate`; ``period=None`` only).

    Parameters
    ----------
    rtol, atol : float
        Relative (``> 0``) and absolute (``>= 0``) tolerances of the flow's integration.
    max_step : float
        The longest flow step (s), ``> 0``; ``inf`` (default): the integrator's choice.
    max_jumps : int
        The most jumps the arc may take, ``>= 0``.

    Examples
    --------
    >>> SolverOptions(rtol=1e-12, max_step=0.01)
    SolverOptions(rtol=1e-12, atol=1e-12, max_step=0.01, max_jumps=100000)
    """

    rtol: float = 1e-9
    atol: float = 1e-12
    max_step: float = math.inf
    max_jumps: int = 100_000

    def __post_init__(self) -> None:
        _real("SolverOptions", "rtol", self.rtol, low=0.0, strict=True, allowed="> 0")
        _real("SolverOptions", "atol", self.atol, low=0.0, strict=False, allowed=">= 0")
        _real("SolverOptions", "max_step", self.max_step, low=0.0, strict=True, allowed="> 0 (s; inf: no limit)")
        _int("SolverOptions", "max_jumps", self.max_jumps, low=0)


@dataclass(frozen=True)
class Convergence:
    """The thresholds of a run's convergence time (:attr:`Summary.convergence_time`).

    A sample is converged when its rotation error angle is at most ``angle_tol`` (rad) and its
    translation error at most ``translation_tol`` (length units). Both ``>= 0``; ``angle_tol >= pi``
    (or ``inf``) ignores the rotation.

    Examples
    --------
    >>> Convergence(angle_tol=1e-3)
    Convergence(angle_tol=0.001, translation_tol=0.01)
    """

    angle_tol: float = 1e-2
    translation_tol: float = 1e-2

    def __post_init__(self) -> None:
        _real("Convergence", "angle_tol", self.angle_tol, low=0.0, strict=False, allowed=">= 0 (rad)")
        _real("Convergence", "translation_tol", self.translation_tol, low=0.0, strict=False, allowed=">= 0")


@dataclass(frozen=True)
class Execution:
    """How a batch runs: performance only, the results do not depend on it.

    Parameters
    ----------
    threads : int, optional
        The compiled backend's worker threads, ``>= 1`` (default: the CPUs available).
    block : int
        Lanes (trajectories) per block of the compiled backend, ``>= 1``.
    chunk_steps : int, optional
        Samples per noise chunk of the compiled backend, ``>= 1`` (default 1024 for ``"pcg64"``,
        512 for ``"counter"``).
    progress : callable, optional
        Called as ``progress(done, total)`` (samples of the run; for a batch, averaged over its
        trajectories) every 1024 samples of the numpy loop and after every noise chunk of the
        compiled loops (not from the counter-stream loop of the torque-driven body, which runs whole
        in one compiled call): for a progress bar of a long run.

    Examples
    --------
    >>> Execution(threads=2, block=64)
    Execution(threads=2, block=64, chunk_steps=None, progress=None)
    """

    threads: int | None = None
    block: int = 128
    chunk_steps: int | None = None
    progress: Callable[[int, int], object] | None = None

    def __post_init__(self) -> None:
        _int("Execution", "threads", self.threads, low=1, optional=True)
        _int("Execution", "block", self.block, low=1)
        _int("Execution", "chunk_steps", self.chunk_steps, low=1, optional=True)
        if self.progress is not None and not callable(self.progress):
            raise TypeError(
                f"Expected Execution.progress to be None or a callable progress(done, total), "
                f"got {type(self.progress).__name__} {self.progress!r}"
            )
