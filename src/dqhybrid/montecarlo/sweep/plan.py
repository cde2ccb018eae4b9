"""The plan of a sweep: each cell's parameters, the size checks, the chunk sizes and the chunk plan.

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any, NoReturn

from dqhybrid.montecarlo.sweep.spec import (
    CHUNK_TRAJ_STEPS,
    MAX_CHUNKS,
    MAX_STEPS_PER_TRIAL,
    MAX_TRAJ_STEPS,
    MAX_TRIALS,
    MIN_CHUNK_TRIALS,
    SweepError,
    SweepSpec,
)
from dqhybrid.systems.simulate import PERIOD_TOLERANCE

__all__ = ["cell_parameters", "chunk_size", "chunk_plan"]


def _step_classes(spec: SweepSpec) -> list[tuple[float, float, int]]:
    """``(period, horizon, cells)``: every (period, horizon) pair of the grid and how many cells have it.

    ``cells`` counts the cells with that pair (the grid's other keys); nothing is enumerated cell by cell.
    """
    grid = dict(spec.grid)
    periods = grid.get("period", (spec.base["period"],))
    horizons = grid.get("horizon", (spec.base["horizon"],))
    per_pair = spec.n_cells // (len(periods) * len(horizons))
    return [(p, h, per_pair) for p in periods for h in horizons]


def _steps(period: float, horizon: float) -> int:
    """Samples of a trial, ``round(horizon / period)`` (the caller has checked it is finite and bounded)."""
    return int(round(horizon / period))


def _check_size(spec: SweepSpec, fail: Callable[[str, object, str], NoReturn]) -> None:
    """Refuse, before anything runs, a sweep beyond the limits of the module docstring (and torn periods)."""
    grid_keys = {k for k, _ in spec.grid}
    pkey = "grid.period" if "period" in grid_keys else "base.period"
    hkey = "grid.horizon" if "horizon" in grid_keys else "base.horizon"
    n_cells = spec.n_cells
    if n_cells > MAX_CHUNKS:
        sizes = " x ".join(str(len(v)) for _, v in spec.grid)
        fail(
            "grid",
            f"{sizes} values",
            f"{n_cells:.3g} cells, more than the limit of {MAX_CHUNKS:.0e} "
            f"(MAX_CHUNKS: each cell is at least one chunk)",
        )
    work = 0
    for period, horizon, cells in _step_classes(spec):
        ratio = horizon / period  # (may overflow to inf: then it is over the limit)
        if ratio > MAX_STEPS_PER_TRIAL:
            raise SweepError(
                f"{spec.source}: {hkey} = {horizon!r}, {pkey} = {period!r}: horizon / period = {ratio:.3g} samples "
                f"per trial, more than the limit of {MAX_STEPS_PER_TRIAL:.0e} (MAX_STEPS_PER_TRIAL); estimated work "
                f"{ratio * spec.trials * cells:.3g} trajectory-steps for the {cells} cell(s) with this period"
            )
        if horizon < period:
            fail("base.horizon", horizon, f"expected horizon >= period ({period}) in every cell")
        if abs(ratio - round(ratio)) > PERIOD_TOLERANCE * ratio:
            fail(
                "base.horizon",
                horizon,
                f"expected a whole number of periods in every cell, got horizon / "
                f"period = {ratio:.6g} (period {period:g})",
            )
        work += _steps(period, horizon) * cells
    if spec.trials > MAX_TRIALS:
        fail(
            "trials",
            spec.trials,
            f"more than the limit of {MAX_TRIALS:.0e} trials per cell (MAX_TRIALS); estimated "
            f"work {work * spec.trials:.3g} trajectory-steps over {n_cells} cell(s)",
        )
    work *= spec.trials
    if work > MAX_TRAJ_STEPS:
        fail(
            "trials",
            spec.trials,
            f"estimated work {work:.3g} trajectory-steps (trials x samples over {n_cells} "
            f"cell(s)), more than the limit of {MAX_TRAJ_STEPS:.0e} (MAX_TRAJ_STEPS, about a day at 1e8 "
            f"trajectory-steps/s)",
        )
    n_chunks = _count_chunks(spec, spec.chunk_trials)
    if n_chunks > MAX_CHUNKS:
        fail(
            "chunk_trials",
            "auto" if spec.chunk_trials is None else spec.chunk_trials,
            f"{n_chunks:.3g} chunks of {spec.trials} trials x {n_cells} cell(s), more than the limit of "
            f"{MAX_CHUNKS:.0e} (MAX_CHUNKS); expected a larger chunk_trials (or fewer cells)",
        )


def cell_parameters(spec: SweepSpec, cell_index: int) -> dict[str, Any]:
    """Flat parameters of a cell: ``controller.kind``, ``controller.<p>``, ``noise.*``, ``period``, ``horizon``.

    With a ``plant`` table also ``plant.kind``, ``plant.<p>`` (and ``noise[i].<p>`` for a list of
    models, ``reference.<p>``), as the file gives them; a list's value (an inertia matrix, initial
    joints) is its JSON text, so that every column holds scalars.
    """
    if not 0 <= cell_index < spec.n_cells:
        raise ValueError(f"Expected cell_index in [0, {spec.n_cells}), got {cell_index}")
    if spec.base.get("plant") is None:
        flat = {f"controller.{k}": v for k, v in spec.base["controller"].items()}
        flat.update({f"noise.{k}": v for k, v in spec.base["noise"].items()})
    else:  # the tables as given (a list's value as JSON text: a column of scalars)
        flat = {}
        sections = [("plant", spec.base["plant"]), ("controller", spec.base["controller"])]
        noise = spec.base["noise"]
        sections += [(f"noise[{i}]", n) for i, n in enumerate(noise)] if isinstance(noise, list) else [("noise", noise)]
        if spec.base["reference"] is not None:
            sections.append(("reference", spec.base["reference"]))
        for prefix, table in sections:
            for k, v in table.items():
                flat[f"{prefix}.{k}"] = json.dumps(v) if isinstance(v, (list, dict)) else v
    flat["period"] = spec.base["period"]
    flat["horizon"] = spec.base["horizon"]
    digits = []  # the grid's mixed-radix digits, the last key fastest (itertools.product's order)
    rest = cell_index
    for _, values in reversed(spec.grid):
        rest, digit = divmod(rest, len(values))
        digits.append(digit)
    for (key, values), digit in zip(spec.grid, reversed(digits)):
        flat[key] = values[digit]
    return flat


def chunk_size(spec: SweepSpec, steps: int, chunk_trials: int | None = None) -> int:
    """Trials per chunk of a cell of ``steps`` samples per trial.

    ``chunk_trials`` (else the file's ``chunk_trials``) when given; by default
    sized by work: ``ceil(CHUNK_TRAJ_STEPS / steps)`` trials, at least
    :data:`MIN_CHUNK_TRIALS`, at most the cell's ``trials``.
    """
    explicit = spec.chunk_trials if chunk_trials is None else chunk_trials
    if explicit is not None:
        return int(explicit)
    if _hosted_kind(spec):  # an engine's arm runs trial by trial: one chunk each, spread over the workers
        return 1
    return min(spec.trials, max(MIN_CHUNK_TRIALS, -(-CHUNK_TRAJ_STEPS // max(steps, 1))))


def _count_chunks(spec: SweepSpec, chunk_trials: int | None) -> int:
    """Number of chunks of :func:`chunk_plan` (computed, not enumerated)."""
    return sum(
        cells * -(-spec.trials // chunk_size(spec, _steps(p, h), chunk_trials)) for p, h, cells in _step_classes(spec)
    )


def _chunking(spec: SweepSpec, chunk_trials: int | None) -> dict[str, Any]:
    """How a sweep is cut into chunks, as recorded in ``sweep.json`` (``--resume`` must cut it the same way)."""
    explicit = spec.chunk_trials if chunk_trials is None else int(chunk_trials)
    if explicit is not None:
        return {"chunk_trials": explicit}
    if _hosted_kind(spec):
        return {"chunk_trials": "auto", "hosted_chunk_trials": 1}
    return {"chunk_trials": "auto", "chunk_traj_steps": CHUNK_TRAJ_STEPS, "min_chunk_trials": MIN_CHUNK_TRIALS}


def chunk_plan(spec: SweepSpec, chunk_trials: int | None = None) -> list[tuple[int, int, int]]:
    """All chunks as ``(cell_index, start, stop)`` (trial ids ``start..stop-1``), cells in order.

    ``chunk_trials`` overrides the file's; the chunks of a cell hold
    :func:`chunk_size` trials (the last one the rest).

    Raises
    ------
    SweepError
        When the chunks would be more than :data:`MAX_CHUNKS` (checked before the list is built).
    """
    if chunk_trials is not None and int(chunk_trials) < 1:
        raise ValueError(f"Expected chunk_trials >= 1, got {chunk_trials}")
    n_chunks = _count_chunks(spec, chunk_trials)
    if n_chunks > MAX_CHUNKS:
        given = spec.chunk_trials if chunk_trials is None else chunk_trials
        raise SweepError(
            f"{spec.source}: chunk_trials = {'auto' if given is None else given}: {n_chunks:.3g} chunks "
            f"of {spec.trials} trials x {spec.n_cells} cell(s), more than the limit of {MAX_CHUNKS:.0e} "
            f"(MAX_CHUNKS); expected a larger chunk_trials"
        )
    sizes = {(p, h): chunk_size(spec, _steps(p, h), chunk_trials) for p, h, _ in _step_classes(spec)}
    plan: list[tuple[int, int, int]] = []
    for c in range(spec.n_cells):
        cp = cell_parameters(spec, c)
        size = sizes[cp["period"], cp["horizon"]]
        plan.extend((c, s, min(s + size, spec.trials)) for s in range(0, spec.trials, size))
    return plan


def _hosted_kind(spec: SweepSpec) -> bool:
    """Whether a sweep's plant kind is simulated by an engine (its class has ``hosted()``: the torque-level arm)."""
    plant = spec.base.get("plant")
    if plant is None:
        return False
    from dqhybrid import robots  # noqa: F401 - registers the arms in PLANTS (in a fresh worker too)
    from dqhybrid.systems import PLANTS

    return callable(getattr(PLANTS[plant["kind"]], "hosted", None))
