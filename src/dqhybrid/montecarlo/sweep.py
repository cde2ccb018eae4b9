r"""Parameter sweeps: sweep files, grid expansion, chunks, backends, Parquet results.

A sweep file (TOML) names a base scenario, a grid and a number of trials per
cell::

    seed = 2017            # root seed (int >= 0)
    trials = 200           # trials per cell
    chunk_trials = 100     # trials per chunk (one Parquet file each); default: sized by work, see below
    chattering_threshold = 10
    noise_source = "counter"   # or "pcg64" (the default); see below

    [base]
    controller = { kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }
    noise = { kind = "eta_gaussian", std = 0.1 }
    period = 0.01
    horizon = 10.0
    initial = { kind = "uniform_random", translation_scale = 1.0 }
    # or initial = { kind = "fixed", pose = [w, x, y, z, w', x', y', z'] }
    h0 = 1                 # optional initial memory of the hysteresis laws

    [grid]                 # any of these, each a non-empty list
    "controller.delta" = [0.1, 0.3, 0.5]
    "noise.std" = [0.0, 0.1, 0.2]
    period = [0.01, 0.05]

Without a ``plant`` table the plant is the kinematic rigid body and the laws and
models are those with compiled kernels (``controller.kind`` a body-twist law);
it runs on :func:`~dqhybrid.montecarlo.kernel.run_batch`.

**Any plant and law.** A ``plant`` table in ``[base]`` takes every plant and
law that ``dqhybrid run`` accepts; each cell is a scenario, validated by
:func:`dqhybrid.experiments.scenario.parse_scenario` (the validator of
``dqhybrid run``, whose one-line message names the sweep file's key:
``FILE: base.plant.mass = -2.0: expected ...``, ``FILE: grid.plant.mass =
0.0: ...``)::

    [base]
    plant = { kind = "rigid_body_dynamics", mass = 1.0, inertia = [[1, 0, 0], [0, 1.5, 0], [0, 0, 2]] }
    controller = { kind = "hybrid_wrench", c = 1.0, k_p = 1.0, k_omega = 2.0, k_v = 2.0, delta = 0.3, h0 = 1 }
    noise = [{ kind = "eta_gaussian", std = 0.1 }, { kind = "twist_gaussian", std_omega = 0.01, std_v = 0.01 }]
    period = 0.01
    horizon = 20.0
    initial = { kind = "uniform_random", translation_scale = 1.0 }

    [grid]
    "controller.delta" = [0.1, 0.3]
    "noise[0].std" = [0.0, 0.1]   # a model of a noise chain by its index
    "plant.mass" = [1.0, 2.0]     # any declared parameter of the plant

* ``plant``: the keys of a scenario's ``[plant]`` (``kind`` and the plant's declared
  parameters; see :mod:`dqhybrid.experiments.scenario`). The rigid bodies (``rigid_body``,
  ``rigid_body_dynamics``) start from ``initial`` (fixed or ``uniform_random``, as above; no
  ``plant.initial_pose``), the torque-driven body at rest or at ``plant.initial_twist`` (6
  numbers ``[w, v]``, body axes) in every trial. The arms (``manipulator``,
  ``manipulator_dynamics``) take no ``initial``: their start is the plant table's
  ``initial_joints`` (a list; or ``"random"``: trial ``i`` draws its joints from
  ``SeedSequence((seed, i), spawn_key=(2**31,))``, as ``dqhybrid run --seed`` draws from the
  scenario's) or ``initial_pose`` (the joints inverse kinematics finds from the root seed, the
  same in every trial), and their goal ``desired_pose`` (8 numbers or ``"negated_initial"``,
  ``desired_offset_angle``) or ``[base] reference``.
* ``controller``: any registered law the plant takes (``hybrid_wrench``, ``mst_attitude``, ...
  on the torque-driven body; a wrench law on the kinematic body is refused before anything runs);
  ``h0`` is the law's own key (no ``base.h0``).
* ``noise``: one model, a list of models applied in turn (a scenario's ``[[noise]]``:
  :class:`~dqhybrid.control.Sensors`, e.g. a twist model after a pose model), or none (default).
* ``reference``: optional, a scenario's ``[reference]`` table (default the identity).
* ``grid`` keys: ``period``, ``horizon``, ``plant.<p>``, ``controller.<p>``, ``noise.<p>``
  (``noise[i].<p>`` for a list), ``<p>`` a declared real, integer, boolean or choice parameter.

How it runs: the kinematic rigid body with a law and a model that have compiled kernels and no
``reference`` on :func:`~dqhybrid.montecarlo.kernel.run_batch` (the numbers of the same sweep
without a plant table); the torque-driven body and the kinematic arm through
:func:`dqhybrid.systems.simulate` with ``save="summary"`` on the chunk's batch (compiled where
every component has kernels, numpy otherwise: ``simulate`` decides); the torque-level arm
(MuJoCo and Pinocchio, the hosted backend) trial by trial through
:func:`dqhybrid.montecarlo.trials.map_trials`, one trial per chunk by default (a ``processes``
pool of the ``forkserver`` start method). :func:`sweep_trials` is the trial function of all of
them; :func:`cell_scenario` a cell's scenario.

Cells are the Cartesian product of the grid lists, in file order (the last key
varies fastest). **Common random numbers**: trial ``i`` of every cell uses the
noise stream of ``(seed, i)`` (see ``noise_source`` below) and the initial
state of ``(seed, i)`` (for ``uniform_random``: numbers ``8i .. 8i+6`` of
the counter-based stream under the key of ``SeedSequence(seed,
spawn_key=(0x696E6974, 0))``, drawn in compiled code; see
:mod:`dqhybrid.montecarlo.initial`),
so cells differ only by their parameters, which sharpens comparisons between
neighbouring cells, and no result depends on how the trials are chunked.
``noise_source`` picks the stream (both keyed by ``(seed, i)``): ``"pcg64"``
(default), the per-trial PCG64 generators of ``trial_rng``, or
``"counter"``, the counter-based stream generated inside the compiled
kernel (:mod:`dqhybrid.streams.counter`), about 4.5x faster for the
hybrid and continuous laws with eta-Gaussian noise (the kernel's fast loop;
for the other laws the simulation, not the noise, dominates).

A chunk is a run of consecutive trials of one cell. By default it is sized
by work (:func:`chunk_size`): ``ceil(CHUNK_TRAJ_STEPS / samples)`` trials,
:data:`CHUNK_TRAJ_STEPS` = 2^24 trajectory-steps, at least
:data:`MIN_CHUNK_TRIALS` = 256 trials and at most the cell's, so that cheap
cells are not cut into many small calls of the kernel (the torque-level arm: one
trial, as its trials take seconds each); ``chunk_trials`` (or
``--chunk-trials``) fixes it. :func:`run_chunk` is the one pure function that
simulates a chunk; the backends (``local``, ``processes``, ``dask``) only distribute chunks. Each chunk
is written atomically (temporary file + :func:`os.replace`) to
``OUT/chunks/``; ``resume=True`` skips chunks whose file exists.

**Limits** (checked by :func:`parse_sweep` before anything runs, with
the key, its value, the limit and the estimated work in the message):
at most :data:`MAX_STEPS_PER_TRIAL` = 1e9 samples ``horizon / period`` per
trial in any cell, :data:`MAX_TRIALS` = 1e9 trials per cell,
:data:`MAX_TRAJ_STEPS` = 1e13 trajectory-steps (trials x samples summed over
the cells; about a day at 1e8 per second) and :data:`MAX_CHUNKS` = 1e6
chunks (so at most 1e6 cells).

Per trial (:func:`run_chunk`): ``eta0`` and ``final_x0`` .. ``final_x7`` are the initial
``eta`` and the final *pose error* ``x_d^* x`` (the plant's output; for the kinematic body
without a reference, its pose), ``converged`` and ``reached_nearer`` of that error; where a
column does not apply to a plant it is NaN: ``rotation_travelled`` (the angle a body-twist
output turns) for a wrench (or other) output; ``v_increases`` is -1 where the law has no
Lyapunov function and for a plant that declares no Lyapunov monitor (``Plant.lyapunov_monitor``:
the torque-driven body, where the kinematic one is not one at the wrench level). ``effort`` is ``int |u| dt`` of the law's output (a wrench's norm mixes N and N m).

Summary per cell (:func:`summarize`): mean switches with a 95% Student-t
interval; probability of *chattering*, defined as ``n_switches >=
chattering_threshold`` over the horizon (default 10), with a Wilson 95%
interval; convergence-time quantiles (over converged trials) and the fraction
converged (and their count ``n_converged``); and the fraction reaching the *nearer equilibrium*
``sgn(eta_0)`` (converged with ``sgn(eta_final) = sgn(eta_0)``, ``sgn(0) = +1``), undefined
(NaN; ``null`` in ``summary.csv``) where no trial converged within the horizon. Interval bounds
stay within the support: the switches' lower bound is clipped at 0, the chattering
probability's to ``[0, 1]``.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import math
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import ArrayLike, NDArray

from dqhybrid.control.controllers import CONTROLLERS
from dqhybrid.control.noise import MEASUREMENTS
from dqhybrid.montecarlo import _distribute
from dqhybrid.montecarlo._distribute import SchedulerError
from dqhybrid.montecarlo.kernel import run_batch
from dqhybrid.params import Param, Registry
from dqhybrid.streams import NOISE_SOURCES, check_seed
from dqhybrid.systems.simulate import PERIOD_TOLERANCE

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "SweepError",
    "OutDirError",
    "SchedulerError",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
    "cell_parameters",
    "chunk_plan",
    "chunk_size",
    "run_chunk",
    "sweep_trials",
    "cell_scenario",
    "run_sweep",
    "read_results",
    "summarize",
    "BACKENDS",
]

BACKENDS = ("local", "processes", "dask")

#: Most samples per trial, ``round(horizon / period)``, in any cell.
MAX_STEPS_PER_TRIAL = 10**9
#: Most trials per cell.
MAX_TRIALS = 10**9
#: Most trajectory-steps of a sweep (trials x samples, summed over the cells): about a day at 1e8 per second.
MAX_TRAJ_STEPS = 10**13
#: Most chunks of a sweep (one Parquet file each; a cell is at least one chunk).
MAX_CHUNKS = 10**6
#: Default chunk size: enough trials for this many trajectory-steps (trials x samples)...
CHUNK_TRAJ_STEPS = 2**24
#: ... and at least this many trials (or all of the cell's); a file's ``chunk_trials`` overrides both.
MIN_CHUNK_TRIALS = 256
#: Seconds to wait for an existing Dask scheduler (``scheduler=``, ``--scheduler``) to answer
#: (read when a sweep starts; :data:`dqhybrid.montecarlo._distribute.SCHEDULER_TIMEOUT_S` by default).
SCHEDULER_TIMEOUT_S = _distribute.SCHEDULER_TIMEOUT_S

_TOP_KEYS = {
    "seed",
    "trials",
    "chunk_trials",
    "chattering_threshold",
    "angle_tol",
    "translation_tol",
    "noise_source",
    "base",
    "grid",
}
_BASE_KEYS = {"controller", "noise", "period", "horizon", "initial", "h0"}
#: The keys of a ``[base]`` with a ``plant`` table (:func:`_parse_any_plant`).
_PLANT_BASE_KEYS = {"plant", "controller", "noise", "reference", "period", "horizon", "initial"}


class SweepError(ValueError):
    """A bad sweep file; the message is one line naming file, key, value and what is allowed."""


class OutDirError(ValueError):
    """A result directory that cannot take a sweep's results; one line naming the path and why."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (see the module docstring). Picklable; hashable content via :attr:`digest`."""

    source: str
    seed: int
    trials: int
    chunk_trials: int | None  # None: sized by work (see chunk_plan)
    chattering_threshold: int
    angle_tol: float
    translation_tol: float
    base: dict[str, Any]
    grid: tuple[tuple[str, tuple[Any, ...]], ...]  # ((key, (values...)), ...)
    noise_source: str = "pcg64"

    @property
    def n_cells(self) -> int:
        return math.prod(len(v) for _, v in self.grid)  # (a Python int: no overflow however large the grid)

    @property
    def digest(self) -> str:
        """Hash of everything that determines the results (not the chunking)."""
        payload = {
            "seed": self.seed,
            "trials": self.trials,
            "base": self.base,
            "grid": [[k, list(v)] for k, v in self.grid],
            "tol": [self.angle_tol, self.translation_tol],
        }
        if self.noise_source != "pcg64":  # (digests of pcg64 sweeps are those of files without the key)
            payload["noise_source"] = self.noise_source
        initial = self.base["initial"] or {}  # (None: an arm, which starts from its plant table)
        if initial.get("kind") == "uniform_random":  # the random poses' stream (not the PCG64 one of old)
            payload["initial_stream"] = "counter"
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------
# Parsing and validation
# ---------------------------------------------------------------------------


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file.

    Raises
    ------
    SweepError
        ``FILE:LINE: message`` for malformed TOML; ``FILE: key = value: ...`` for
        unknown keys, wrong types and out-of-range values.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepError(f"{path}: cannot read sweep file: {exc.strerror}") from None
    return parse_sweep(text, source=str(path))


def parse_sweep(text: str, source: str = "<sweep>") -> SweepSpec:
    """Validate the TOML text of a sweep file (see :func:`load_sweep`).

    Examples
    --------
    >>> spec = parse_sweep('''
    ... trials = 10
    ... [base]
    ... controller = { kind = "hybrid", k = 1.0, delta = 0.3 }
    ... noise = { kind = "eta_gaussian", std = 0.1 }
    ... period = 0.01
    ... horizon = 1.0
    ... initial = { kind = "uniform_random" }
    ... [grid]
    ... "controller.delta" = [0.1, 0.3, 0.5]
    ... ''')
    >>> spec.n_cells, cell_parameters(spec, 2)["controller.delta"]
    (3, 0.5)"""
    from dqhybrid.experiments.tomlfile import read_toml

    doc = read_toml(text, source, SweepError)  # the reader of scenario files too

    def fail(key: str, value: object, allowed: str) -> NoReturn:
        raise SweepError(f"{source}: {key} = {value!r}: {allowed}")

    def unknown(prefix: str, d: dict[str, Any], allowed: Iterable[str]) -> None:
        for k in d:
            if k not in allowed:
                fail(f"{prefix}{k}", d[k], f"unknown key; allowed: {', '.join(sorted(allowed))}")

    def num(key: str, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(key, value, "expected a number")
        v = float(value)
        if not math.isfinite(v):
            fail(key, value, "expected a finite number")
        return v

    def integer(key: str, value: object, lo: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(key, value, f"expected an integer >= {lo}")
        if value < lo:
            fail(key, value, f"expected an integer >= {lo}")
        return int(value)

    unknown("", doc, _TOP_KEYS)
    for req in ("base", "trials"):
        if req not in doc:
            fail(req, None, "missing required key")
    seed = integer("seed", doc.get("seed", 0), 0)
    trials = integer("trials", doc["trials"], 1)
    chunk_trials = integer("chunk_trials", doc["chunk_trials"], 1) if "chunk_trials" in doc else None
    thr = integer("chattering_threshold", doc.get("chattering_threshold", 10), 1)
    angle_tol = num("angle_tol", doc.get("angle_tol", 1e-2))
    translation_tol = num("translation_tol", doc.get("translation_tol", 1e-2))
    if angle_tol <= 0:
        fail("angle_tol", doc.get("angle_tol"), "expected > 0")
    if translation_tol <= 0:
        fail("translation_tol", doc.get("translation_tol"), "expected > 0")
    noise_source = doc.get("noise_source", "pcg64")
    if noise_source not in NOISE_SOURCES:
        fail("noise_source", noise_source, f"allowed: {', '.join(NOISE_SOURCES)}")

    def parse_initial(init: object) -> dict[str, Any]:
        """A rigid body's ``base.initial``: a fixed pose or uniformly random poses."""
        if not isinstance(init, dict) or init.get("kind") not in ("fixed", "uniform_random"):
            fail(
                "base.initial.kind",
                init.get("kind") if isinstance(init, dict) else init,
                "allowed: fixed, uniform_random",
            )
        if init["kind"] == "fixed":
            unknown("base.initial.", {k: v for k, v in init.items() if k != "kind"}, {"pose"})
            pose = init.get("pose")
            if not isinstance(pose, list) or len(pose) != 8:
                fail("base.initial.pose", pose, "expected a list of 8 numbers [w, x, y, z, w', x', y', z']")
            pose = [num("base.initial.pose", p) for p in pose]
            from dqhybrid.algebra import is_unit

            if not bool(is_unit(np.array(pose), atol=1e-9)):
                fail("base.initial.pose", pose, "expected a unit dual quaternion (|r| = 1, r.d = 0 to 1e-9)")
            return {"kind": "fixed", "pose": pose}
        unknown("base.initial.", {k: v for k, v in init.items() if k != "kind"}, {"translation_scale"})
        ts = num("base.initial.translation_scale", init.get("translation_scale", 1.0))
        if ts < 0:
            fail("base.initial.translation_scale", ts, "expected translation_scale >= 0")
        return {"kind": "uniform_random", "translation_scale": ts}

    base_in = doc["base"]
    if not isinstance(base_in, dict):
        fail("base", base_in, "expected a table")
    top = {
        "source": source,
        "seed": seed,
        "trials": trials,
        "chunk_trials": chunk_trials,
        "chattering_threshold": thr,
        "angle_tol": angle_tol,
        "translation_tol": translation_tol,
        "noise_source": noise_source,
    }
    if "plant" in base_in:  # any plant and law: validated cell by cell as scenarios (parse_scenario)
        return _parse_any_plant(doc, base_in, top, fail, num, unknown, parse_initial)
    if "reference" in base_in:
        fail("base.reference", base_in["reference"], "expected a base.plant table too (a reference needs a plant)")
    unknown("base.", base_in, _BASE_KEYS | {"plant", "reference"})
    for req in ("controller", "noise", "period", "horizon", "initial"):
        if req not in base_in:
            fail(f"base.{req}", None, "missing required key")

    def expected(key: str, value: object, what: str) -> NoReturn:
        fail(key, value, f"expected {what}")

    def table(key: str, value: object, registry: Registry, kinds: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(value, dict):
            fail(f"base.{key}", value, "expected an inline table with a kind")
        kind = value.get("kind")
        if kind not in kinds:
            fail(
                f"base.{key}.kind",
                kind,
                f"allowed: {', '.join(kinds)} (the kinematic body's compiled ones; any other with a base.plant table)",
            )
        given = registry.check_table(kind, value, f"base.{key}", expected)
        built = registry.build(kind, given)  # the declared defaults filled in, shorthands expanded
        return {"kind": kind, **built.parameters()}

    declared: dict[str, Param] = {}  # "controller.<p>" / "noise.<p>" -> Param, for the grid

    def check_param(key: str, name: str, value: object, table_kind: object) -> Any:
        return declared[name].check_file_value(key, value, expected)

    controller = table(
        "controller",
        base_in["controller"],
        CONTROLLERS,
        tuple(k for k, c in CONTROLLERS.items() if c.kernels and c.output_kind == "body_twist"),
    )
    # a sweep runs on the compiled backend: the models with a compiled kernel
    noise = table("noise", base_in["noise"], MEASUREMENTS, tuple(k for k, m in MEASUREMENTS.items() if m.kernels))
    for prefix, registry, kind in (
        ("controller", CONTROLLERS, controller["kind"]),
        ("noise", MEASUREMENTS, noise["kind"]),
    ):
        for p in registry.schema(kind):
            if p.kind in ("real", "int", "bool") or (p.kind == "choice" and p.name != "kind"):
                declared[f"{prefix}.{p.name}"] = p
    period = num("base.period", base_in["period"])
    if period <= 0:
        fail("base.period", base_in["period"], "expected period > 0")
    horizon = num("base.horizon", base_in["horizon"])
    if horizon <= 0:
        fail("base.horizon", base_in["horizon"], "expected horizon > 0")
    initial = parse_initial(base_in["initial"])
    h0 = base_in.get("h0")
    if h0 is not None:
        if isinstance(h0, bool) or h0 not in (1, -1):
            fail("base.h0", h0, "allowed: 1, -1")
        h0 = float(h0)
    base = {
        "controller": controller,
        "noise": noise,
        "period": period,
        "horizon": horizon,
        "initial": initial,
        "h0": h0,
    }

    grid = _parse_grid(
        doc, ["period", "horizon", *declared], fail, num, lambda key, v: check_param(f"grid.{key}", key, v, None)
    )
    spec = SweepSpec(
        source=source,
        seed=seed,
        trials=trials,
        chunk_trials=chunk_trials,
        chattering_threshold=thr,
        angle_tol=angle_tol,
        translation_tol=translation_tol,
        base=base,
        grid=tuple(grid),
        noise_source=noise_source,
    )
    _check_size(spec, fail)
    return spec


#: Plant keys of a scenario's ``[plant]`` that a rigid body's sweep takes from ``base.initial`` instead.
_POSE_STATE_KEYS = ("initial_pose", "project_initial_pose", "unit_tolerance")


def _parse_any_plant(
    doc: dict[str, Any],
    base_in: dict[str, Any],
    top: dict[str, Any],
    fail: Callable[[str, object, str], NoReturn],
    num: Callable[[str, object], float],
    unknown: Callable[[str, dict[str, Any], Iterable[str]], None],
    parse_initial: Callable[[object], dict[str, Any]],
) -> SweepSpec:
    """A sweep whose ``[base]`` has a ``plant`` table: every cell is a scenario (see the module docstring).

    The base and every grid value (substituted into the base alone) are validated by
    :func:`dqhybrid.experiments.scenario.parse_scenario`, the validator of ``dqhybrid run``;
    its one-line message is given with the sweep file's key (``base.plant.mass``, ``grid.plant.mass``).
    """
    from dqhybrid.control import CONTROLLERS as controllers
    from dqhybrid.control import MEASUREMENTS as measurements
    from dqhybrid.experiments.scenario import ScenarioError
    from dqhybrid.systems import PLANTS

    unknown("base.", base_in, _PLANT_BASE_KEYS)
    for req in ("controller", "period", "horizon"):
        if req not in base_in:
            fail(f"base.{req}", None, "missing required key")
    plant_in = base_in["plant"]
    if not isinstance(plant_in, dict) or not isinstance(plant_in.get("kind"), str):
        fail("base.plant", plant_in, 'expected an inline table with a kind, e.g. { kind = "rigid_body_dynamics" }')
    kind = plant_in["kind"]
    if kind not in PLANTS:
        fail("base.plant.kind", kind, f"allowed: {', '.join(PLANTS)}")
    arm = not PLANTS[kind].pose_start  # its start is its plant table's (an arm's joints), not a drawn pose
    if arm:
        if "initial" in base_in:
            fail(
                "base.initial",
                base_in["initial"],
                'an arm starts from its plant table: plant.initial_joints (a list, or "random": drawn per trial) '
                "or plant.initial_pose (inverse kinematics)",
            )
        initial = None
    else:
        for k in _POSE_STATE_KEYS:
            if k in plant_in:
                fail(
                    f"base.plant.{k}",
                    plant_in[k],
                    'a rigid body starts from base.initial ({ kind = "fixed", pose = [...] } or uniform_random)',
                )
        if "initial" not in base_in:
            fail("base.initial", None, "missing required key")
        initial = parse_initial(base_in["initial"])
    period = num("base.period", base_in["period"])
    horizon = num("base.horizon", base_in["horizon"])
    for key, v in (("period", period), ("horizon", horizon)):
        if v <= 0:
            fail(f"base.{key}", base_in[key], f"expected {key} > 0")
    noise_in = base_in.get("noise", {"kind": "none"})
    base: dict[str, Any] = {
        "plant": plant_in,
        "controller": base_in["controller"],
        "noise": noise_in,
        "reference": base_in.get("reference"),
        "period": period,
        "horizon": horizon,
        "initial": initial,
        "h0": None,
    }
    source = top["source"]

    def validate(b: dict[str, Any], grid_key: str | None = None, value: object = None) -> Any:
        try:
            return _cell_scenario_of(b, top["seed"], source)
        except ScenarioError as exc:
            raise SweepError(_sweep_message(str(exc), source, grid_key, value)) from None

    scn = validate(base)
    varies = scn.plant.build().start_varies(scn.plant.start_values)
    if arm and not varies:  # the one start of every trial, found now (not mid-sweep)
        from dqhybrid.experiments.run import initial_state

        try:
            initial_state(scn, scn.plant.build(controllers[scn.controller.kind].output_kind), top["seed"])
        except ScenarioError as exc:  # "NAME: plant.initial_joints: Expected ..." or "NAME: inverse kinematics of ..."
            how, _, detail = str(exc).removeprefix(f"{scn.name}: ").partition(": ")
            key = "initial_pose" if "initial_pose" in how else "initial_joints"
            by = "by inverse kinematics: " if key == "initial_pose" else ""
            fail(f"base.plant.{key}", plant_in.get(key), by + detail)
    # the grid's keys: period, horizon and the declared parameters of the base's plant, law and noise
    allowed = ["period", "horizon"]
    for prefix, registry, k in [
        ("plant", PLANTS, kind),
        ("controller", controllers, scn.controller.kind),
        *(
            [(f"noise[{i}]", measurements, n.kind) for i, n in enumerate(scn.noise.chain)]
            if scn.noise.chain
            else [("noise", measurements, scn.noise.kind)]
        ),
    ]:
        allowed += [
            f"{prefix}.{q.name}"
            for q in registry.schema(k)
            if q.kind in ("real", "int", "bool") or (q.kind == "choice" and q.name != "kind")
        ]

    def checked_value(key: str, v: object) -> object:
        validate(_substituted(base, ((key, v),)), key, v)  # the cell with this value alone, as a scenario
        return v

    grid = _parse_grid(doc, allowed, fail, num, checked_value)
    spec = SweepSpec(base=base, grid=tuple(grid), **top)
    _check_size(spec, fail)  # (the work first: a too large sweep is refused in those words)
    grid_keys = {k for k, _ in spec.grid}
    for period, horizon, _ in _step_classes(spec):  # every (period, horizon) of the grid, as scenarios
        if (period, horizon) != (base["period"], base["horizon"]):
            key = "period" if "period" in grid_keys else "horizon"
            validate(
                _substituted(base, (("period", period), ("horizon", horizon))),
                key,
                period if key == "period" else horizon,
            )
    return spec


def _parse_grid(
    doc: dict[str, Any],
    allowed: list[str],
    fail: Callable[[str, object, str], NoReturn],
    num: Callable[[str, object], float],
    check: Callable[[str, object], object],
) -> list[tuple[str, tuple[Any, ...]]]:
    """The ``[grid]`` table as ``[(key, values)]``: keys among ``allowed``, non-empty lists, periods and
    horizons positive numbers, every other value as ``check(key, value)`` returns it (or refuses it)."""
    grid_in = doc.get("grid", {})
    if not isinstance(grid_in, dict):
        fail("grid", grid_in, "expected a table")
    grid: list[tuple[str, tuple[Any, ...]]] = []
    for key, values in grid_in.items():
        if key not in allowed:
            fail(f"grid.{key}", values, f"unknown key; allowed: {', '.join(allowed)}")
        if not isinstance(values, list) or not values:
            fail(f"grid.{key}", values, "expected a non-empty list")
        checked: list[Any] = []
        for v in values:
            if key in ("period", "horizon"):
                f = num(f"grid.{key}", v)
                if f <= 0:
                    fail(f"grid.{key}", v, f"expected {key} > 0")
                checked.append(f)
            else:
                checked.append(check(key, v))
        grid.append((key, tuple(checked)))
    return grid


def _substituted(base: dict[str, Any], values: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A copy of a plant sweep's ``base`` with grid values (``"plant.mass"``, ``"noise[1].std"``, ...) set."""
    import copy

    b = copy.deepcopy(base)
    for key, v in values:
        if key in ("period", "horizon"):
            b[key] = v
            continue
        section, name = key.split(".", 1)
        if section.startswith("noise["):
            b["noise"][int(section[6:-1])][name] = v
        else:
            b[section][name] = v
    return b


def _scenario_data(base: dict[str, Any], seed: int) -> dict[str, Any]:
    """The scenario document (as :func:`~dqhybrid.experiments.scenario.parse_scenario` takes) of a cell's base."""
    plant = dict(base["plant"])
    init = base["initial"]
    if init is not None:  # a rigid body: its pose from base.initial (a placeholder for the random ones)
        plant["initial_pose"] = list(init["pose"]) if init["kind"] == "fixed" else [1.0] + [0.0] * 7
    data: dict[str, Any] = {
        "scenario": {"name": "sweep_cell", "horizon": base["horizon"], "seed": seed},
        "plant": plant,
        "controller": base["controller"],
        "sampling": {"mode": "sampled", "period": base["period"]},
        "noise": base["noise"],
    }
    if base["reference"] is not None:
        data["reference"] = base["reference"]
    return data


def _cell_scenario_of(base: dict[str, Any], seed: int, source: str) -> Any:
    from dqhybrid.experiments.scenario import parse_scenario

    return parse_scenario(_scenario_data(base, seed), source)


#: A scenario key and the sweep file's key that sets it (the others are ``base.<key>``).
_SCENARIO_KEYS = {"scenario.horizon": "base.horizon", "sampling.period": "base.period"}


def _sweep_message(msg: str, source: str, grid_key: str | None, value: object) -> str:
    """A :class:`~dqhybrid.experiments.scenario.ScenarioError` of a cell, worded with the sweep file's keys."""
    body = msg.removeprefix(f"{source}: ")
    m = re.match(r"([A-Za-z_][\w.\[\]]*) = (.*)$", body, re.S)
    if m is None:
        return f"{source}: base: {body}"
    key = m.group(1)
    if key == "plant.initial_pose":
        key = "base.initial.pose"
    else:
        key = _SCENARIO_KEYS.get(key, f"base.{key}")
    if grid_key is not None:
        if key == f"base.{grid_key}":
            return f"{source}: grid.{grid_key} = {m.group(2)}"
        return f"{source}: {key} = {m.group(2)} (in the cells of grid.{grid_key} = {value!r})"
    return f"{source}: {key} = {m.group(2)}"


def cell_scenario(spec: SweepSpec, cell_index: int) -> Any:
    """The :class:`~dqhybrid.experiments.scenario.Scenario` of a cell of a sweep with a ``plant`` table.

    Its initial pose is the fixed one, or the identity for ``uniform_random`` (each trial's is drawn:
    :func:`sweep_trials`). Raises ``ValueError`` for a sweep without a ``plant`` table.
    """
    if spec.base.get("plant") is None:
        raise ValueError("cell_scenario: the sweep has no base.plant table (the kinematic body's format)")
    p = cell_parameters(spec, cell_index)
    grid = [(k, p[k]) for k, _ in spec.grid]
    return _cell_scenario_of(_substituted(spec.base, grid), spec.seed, spec.source)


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


# ---------------------------------------------------------------------------
# Cells and chunks
# ---------------------------------------------------------------------------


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


def _initial_states(spec: SweepSpec, root_seed: int, trial_ids: NDArray[np.int64]) -> NDArray[np.float64]:
    """Initial poses of trials ``trial_ids``: each a function of ``(root_seed, trial)`` alone.

    ``uniform_random``: :func:`dqhybrid.montecarlo.initial.random_poses` (drawn
    in compiled code from the counter-based stream); ``fixed``: the pose.
    """
    init = spec.base["initial"]
    ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    if init["kind"] == "fixed":
        return np.broadcast_to(np.array(init["pose"]), (ids.size, 8)).copy()
    from dqhybrid.montecarlo.initial import random_poses

    return random_poses(root_seed, ids, init["translation_scale"])


def run_chunk(
    spec: SweepSpec, root_seed: int, cell_index: int, trial_ids: ArrayLike, *, threads: int | None = None
) -> pa.Table:
    """Simulate trials ``trial_ids`` of cell ``cell_index``; one row per trial.

    Pure: the table depends only on the arguments (not on ``threads``). A sweep with a
    ``plant`` table runs :func:`sweep_trials` (trial by trial through
    :func:`~dqhybrid.montecarlo.trials.map_trials` for an engine's arm). Columns:
    ``cell``, ``trial``, the cell's flat parameters (:func:`cell_parameters`),
    ``eta0``, ``n_switches``, ``first_switch_time``, ``last_switch_time``,
    ``convergence_time``, ``effort``, ``rotation_travelled``, ``v_increases``,
    ``final_memory``, ``final_x0`` .. ``final_x7``, ``converged``, ``reached_nearer``.
    """
    trial_ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    p = cell_parameters(spec, cell_index)
    if spec.base.get("plant") is not None:
        fn = functools.partial(sweep_trials, spec=spec, cell=cell_index, threads=threads)
        if _hosted_kind(spec):  # an engine's arm: trial by trial (map_trials)
            from dqhybrid.montecarlo.trials import map_trials

            res = map_trials(fn, trial_ids, backend="local", chunk_trials=1)
        else:
            res = fn(trial_ids)
        return _chunk_table(cell_index, trial_ids, p, res)
    ctrl_kw = {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith("controller.") and k != "controller.kind"}
    noise_kw = {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith("noise.") and k != "noise.kind"}
    controller = CONTROLLERS[p["controller.kind"]](**ctrl_kw)
    measurement = MEASUREMENTS[p["noise.kind"]](**noise_kw)
    x0 = _initial_states(spec, root_seed, trial_ids)
    s = run_batch(
        controller,
        measurement,
        x0,
        p["horizon"],
        p["period"],
        seed=root_seed,
        trial_ids=trial_ids,
        h0=spec.base["h0"] if spec.base["h0"] is not None else getattr(controller, "h0", None),
        threads=threads,
        angle_tol=spec.angle_tol,
        translation_tol=spec.translation_tol,
        noise_source=spec.noise_source,
    )
    nearer = np.where(x0[:, 0] >= 0.0, 1.0, -1.0)
    converged = ~np.isnan(s.convergence_time)
    cols: dict[str, Any] = {}
    cols.update(
        {
            "eta0": x0[:, 0],
            "n_switches": s.n_switches,
            "first_switch_time": s.first_switch_time,
            "last_switch_time": s.last_switch_time,
            "convergence_time": s.convergence_time,
            "effort": s.effort,
            "rotation_travelled": s.rotation_travelled,
            "v_increases": s.v_increases,
            "final_memory": s.final_memory,
        }
    )
    for c in range(8):
        cols[f"final_x{c}"] = s.final_x[:, c]
    cols["converged"] = converged
    cols["reached_nearer"] = converged & (np.where(s.final_x[:, 0] >= 0.0, 1.0, -1.0) == nearer)
    return _chunk_table(cell_index, trial_ids, p, cols)


def _chunk_table(
    cell_index: int, trial_ids: NDArray[np.int64], params: dict[str, Any], results: dict[str, Any]
) -> pa.Table:
    """A chunk's table: ``cell``, ``trial``, the cell's parameters, then the per-trial ``results``."""
    n = trial_ids.size
    cols: dict[str, Any] = {"cell": pa.array(np.full(n, cell_index, np.int64)), "trial": pa.array(trial_ids)}
    for k, v in params.items():
        cols[k] = pa.array([v] * n)
    cols.update({k: v for k, v in results.items() if k != "trial"})
    return pa.table({k: (v if isinstance(v, pa.Array) else pa.array(v)) for k, v in cols.items()})


def _hosted_kind(spec: SweepSpec) -> bool:
    """Whether a sweep's plant kind is simulated by an engine (its class has ``hosted()``: the torque-level arm)."""
    plant = spec.base.get("plant")
    if plant is None:
        return False
    from dqhybrid import robots  # noqa: F401 - registers the arms in PLANTS (in a fresh worker too)
    from dqhybrid.systems import PLANTS

    return callable(getattr(PLANTS[plant["kind"]], "hosted", None))


def sweep_trials(
    trial_ids: ArrayLike, *, spec: SweepSpec, cell: int, threads: int | None = None
) -> dict[str, NDArray[Any]]:
    """The per-trial results of trials ``trial_ids`` of cell ``cell`` of a sweep with a ``plant`` table.

    The trial function of :func:`run_chunk` (and of :func:`dqhybrid.montecarlo.trials.map_trials`:
    use it with :func:`functools.partial`). Trial ``i`` starts from the initial state of
    ``(spec.seed, i)`` and draws its noise from the stream of ``(spec.seed, i)`` (``trial_ids``
    of :func:`dqhybrid.systems.simulate`), so its row does not depend on the chunk it runs in.

    * the kinematic rigid body with a law and a model that have compiled kernels and no
      ``reference``: :func:`~dqhybrid.montecarlo.kernel.run_batch`, as the sweeps without a plant table;
    * otherwise :func:`dqhybrid.systems.simulate` with ``save="summary"`` on the whole batch
      (``backend = "auto"``: compiled where every component has kernels, hosted for an engine's
      plant, numpy otherwise); an arm whose every trial has its own reference
      (``initial_joints = "random"`` with ``desired_pose = "negated_initial"``) one trial at a time.

    Returns
    -------
    dict of str to ndarray
        ``trial`` and the result columns of :func:`run_chunk`, each of shape ``(N,)``. ``eta0``,
        ``final_x0..7``, ``converged`` and ``reached_nearer`` are of the pose *error*
        ``x_d^* x`` (the plant's output); ``rotation_travelled`` is NaN for a law whose output is
        not a body twist, ``v_increases`` is -1 for a plant that declares no Lyapunov
        monitor (the torque-driven body: the kinematic Lyapunov function is not one at the wrench
        level) and for laws without one.
    """
    from dqhybrid.experiments.run import initial_state, reference_of
    from dqhybrid.systems import Convergence, Execution, RigidBodyKinematics, SaveAt, simulate

    ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    scn = cell_scenario(spec, cell)
    controller = scn.controller.build()
    measurement = scn.noise.build()
    plant = scn.plant.build(controller.output_kind)
    horizon, period = scn.horizon, scn.sampling.period
    start = scn.plant.start_values
    if plant.pose_start:  # the poses of base.initial, the plant's other start keys as the file gives them
        poses = _initial_states(spec, spec.seed, ids)
        x0 = plant.start_state({**start, "initial_pose": poses}, np.random.default_rng(spec.seed))[0]
        references = [(np.arange(ids.size), reference_of(scn, plant, x0[0]))]
    elif plant.start_varies(start):  # a start drawn from the stream of (seed, i): joints at random
        x0 = np.stack([initial_state(scn, plant, (spec.seed, int(i)))[0] for i in ids])
        if scn.plant.desired_pose == "negated_initial":  # each trial its own reference: one at a time
            references = [(np.array([k]), reference_of(scn, plant, x0[k])) for k in range(ids.size)]
        else:
            references = [(np.arange(ids.size), reference_of(scn, plant, x0[0]))]
    else:  # fixed joints, or those inverse kinematics finds for the pose (from the root seed): as `dqhybrid run`
        one = initial_state(scn, plant, spec.seed)[0]
        x0 = np.broadcast_to(one, (ids.size, one.size)).copy()
        references = [(np.arange(ids.size), reference_of(scn, plant, one))]
    fast = (  # the packed kernel of run_batch: the paper's body only (a speed-up, results equal)
        type(plant) is RigidBodyKinematics
        and spec.base["reference"] is None
        and controller.output_kind == "body_twist"
        and bool(getattr(controller, "kernels", None))
        and bool(getattr(measurement, "kernels", None))
    )
    n = ids.size
    out: dict[str, NDArray[Any]] = {
        "eta0": np.empty(n),
        "n_switches": np.empty(n, np.int64),
        "first_switch_time": np.empty(n),
        "last_switch_time": np.empty(n),
        "convergence_time": np.empty(n),
        "effort": np.empty(n),
        "rotation_travelled": np.empty(n),
        "v_increases": np.empty(n, np.int64),
        "final_memory": np.empty(n),
        "final_error": np.empty((n, 8)),
    }
    for rows, reference in references:
        if fast:
            sm = run_batch(
                controller,
                measurement,
                x0[rows],
                horizon,
                period,
                seed=spec.seed,
                trial_ids=ids[rows],
                h0=getattr(controller, "h0", None),
                threads=threads,
                angle_tol=spec.angle_tol,
                translation_tol=spec.translation_tol,
                noise_source=spec.noise_source,
            )
        else:
            sol = simulate(
                plant,
                controller,
                x0[rows],
                horizon,
                period=period,
                measurement=measurement,
                reference=reference,
                seed=spec.seed,
                trial_ids=ids[rows],
                noise_source=spec.noise_source,
                saveat=SaveAt(save="summary"),
                backend=scn.sampling.backend,
                convergence=Convergence(spec.angle_tol, spec.translation_tol),
                execution=Execution(threads=threads),
            )
            assert sol.summary is not None  # (a sampled run)
            sm = sol.summary
        with np.errstate(invalid="ignore", over="ignore"):
            out["eta0"][rows] = np.asarray(plant.output(x0[rows], reference.sample(0.0)))[..., 0]
            out["final_error"][rows] = np.asarray(plant.output(sm.final_x, reference.sample(horizon)))[..., :8]
        for k in ("n_switches", "first_switch_time", "last_switch_time", "convergence_time", "effort"):
            out[k][rows] = getattr(sm, k)
        out["rotation_travelled"][rows] = sm.rotation_travelled
        out["final_memory"][rows] = sm.final_memory
        # the Lyapunov count where the plant declares a monitor (the torque-driven body: none)
        vinc = sm.v_increases if sm.v_increases is not None and plant.lyapunov_monitor is not None else -1
        out["v_increases"][rows] = vinc
    err = out.pop("final_error")
    for c in range(8):
        out[f"final_x{c}"] = err[:, c].copy()
    converged = ~np.isnan(out["convergence_time"])
    out["converged"] = converged
    nearer = np.where(out["eta0"] >= 0.0, 1.0, -1.0)
    out["reached_nearer"] = converged & (np.where(err[:, 0] >= 0.0, 1.0, -1.0) == nearer)
    return {"trial": ids.copy(), **out}


# ---------------------------------------------------------------------------
# Running a sweep
# ---------------------------------------------------------------------------


def _chunk_name(cell: int, start: int, stop: int) -> str:
    return f"cell{cell:05d}_trials{start:08d}-{stop:08d}.parquet"


def _replace_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` to a temporary file next to ``path``, then :func:`os.replace` it onto ``path``.

    A reader (or a killed run) sees the old file or the new one, never a torn one; the
    temporary file is removed if ``write`` fails.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_atomic(table: pa.Table, path: Path) -> None:
    _replace_atomic(path, lambda tmp: pq.write_table(table, tmp))


#: Kernel pseudo-filesystems: never a result directory (as root, some of their folders accept new entries).
_PSEUDO_FS = (Path("/proc"), Path("/sys"))


def _check_out_dir(out_dir: Path, resume: bool) -> dict[str, Any] | None:
    """Check, writing nothing, that ``out_dir`` can take the results; its manifest when it holds a sweep.

    ``out_dir`` must be a new directory (its nearest existing ancestor a writable
    directory), an empty one, or one holding a sweep (``sweep.json``), the latter only
    with ``resume``. Writability is probed by creating and removing a temporary file
    (``os.access`` says yes to root everywhere).

    Raises
    ------
    OutDirError
        ``out_dir`` is a file, sits under a file or under ``/proc`` or ``/sys``, is not
        writable, or is a non-empty directory that holds no sweep.
    FileExistsError
        ``out_dir`` holds a sweep and ``resume`` is False.
    """
    where = f"cannot write the results to {out_dir}"
    real = Path(os.path.realpath(out_dir))
    for pseudo in _PSEUDO_FS:
        if real == pseudo or pseudo in real.parents:
            raise OutDirError(f"{where}: it is under {pseudo}, a kernel pseudo-filesystem")
    manifest = None
    if out_dir.exists():
        if not out_dir.is_dir():
            raise OutDirError(f"{where}: it is a file, not a directory")
        mpath = out_dir / "sweep.json"
        if mpath.is_file():
            if not resume:
                raise FileExistsError(
                    f"{out_dir} already holds sweep results; pass resume=True (--resume) or another directory"
                )
            try:
                manifest = json.loads(mpath.read_text(encoding="utf-8"))
                if not isinstance(manifest, dict):
                    raise ValueError("not a JSON object")
            except (OSError, ValueError) as exc:
                raise OutDirError(f"cannot resume in {out_dir}: {mpath} is not a sweep manifest ({exc})") from None
        else:
            try:
                entries = next(os.scandir(out_dir), None) is not None
            except OSError as exc:
                raise OutDirError(f"{where}: cannot list it ({exc.strerror})") from None
            if entries:
                raise OutDirError(
                    f"{where}: it is a non-empty directory without a sweep.json (not a sweep's results); "
                    f"expected a new or empty directory, or a sweep's result directory"
                )
        probe = out_dir
    else:
        probe = next(a for a in out_dir.absolute().parents if a.exists())
        if not probe.is_dir():
            raise OutDirError(f"{where}: {probe} is a file, not a directory")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".dqhybrid-probe-", dir=probe)
    except OSError as exc:
        raise OutDirError(f"{where}: cannot create files in {probe} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(tmp)
    return manifest


def _run_chunk_job(
    spec: SweepSpec, cell: int, start: int, stop: int, threads: int | None
) -> tuple[int, int, int, pa.Table]:
    return cell, start, stop, run_chunk(spec, spec.seed, cell, np.arange(start, stop), threads=threads)


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    chunk_trials: int | None = None,
    quiet: bool = True,
    on_chunk_done: Callable[[int, int, int], object] | None = None,
    write_summary: bool = True,
) -> pd.DataFrame | None:
    """Run every chunk not yet on disk and write the summary.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        Results go to ``out_dir/chunks/*.parquet``, ``out_dir/summary.parquet``
        and ``out_dir/summary.csv``; ``out_dir/sweep.json`` records the spec's
        digest and chunking so that ``resume`` cannot mix two sweeps.
    backend : {"local", "processes", "dask"}
    workers : int, optional
        Processes (``processes``) or loopback Dask workers (default 2).
    scheduler : str, optional
        Address of an existing Dask scheduler (``dask`` backend only); it must answer within
        :data:`SCHEDULER_TIMEOUT_S` (else :class:`SchedulerError`, before anything is written).
    resume : bool
        Skip chunks already written; without it an existing result directory is an error.
    chunk_trials : int, optional
        Override the file's ``chunk_trials`` (default: the file's, else sized by work; :func:`chunk_size`).
    on_chunk_done : callable, optional
        Called as ``on_chunk_done(cell, start, stop)`` after each chunk is written.

    Returns
    -------
    pandas.DataFrame or None
        The per-cell summary (None when ``write_summary`` is False).
    """
    if backend not in BACKENDS:
        raise ValueError(f"Expected backend in {BACKENDS}, got {backend!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError("scheduler is only meaningful with backend='dask'")
    check_seed(spec.seed, "spec.seed")
    out_dir = Path(out_dir)
    chunks_dir = out_dir / "chunks"
    plan = chunk_plan(spec, chunk_trials)
    chunking = _chunking(spec, chunk_trials)
    manifest = {"digest": spec.digest, **chunking, "source": spec.source}
    old = _check_out_dir(out_dir, resume)  # (writes nothing)
    if old is not None and (old.get("digest") != spec.digest or {k: old.get(k) for k in chunking} != chunking):
        raise ValueError(
            f"{out_dir} holds results of a different sweep or chunking (digest {old.get('digest')}, "
            f"chunk_trials {old.get('chunk_trials')}); cannot resume with digest {spec.digest}, "
            f"chunk_trials {chunking['chunk_trials']}"
        )
    try:
        on_disk = {e.name for e in os.scandir(chunks_dir)} if chunks_dir.is_dir() else set()
    except OSError as exc:
        raise OutDirError(f"cannot read {chunks_dir}: {exc.strerror}") from None
    todo = [c for c in plan if _chunk_name(*c) not in on_disk]
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(_dask_client(scheduler, workers)) if backend == "dask" and todo else None
        fresh = _run_todo(spec, out_dir, todo, manifest, backend, workers, client, quiet, on_chunk_done)
    if not write_summary:
        return None
    # the chunks of this run as they were written, the others (of a resumed run) read back
    parts = []
    for c in plan:
        name = _chunk_name(*c)
        parts.append(fresh[name] if name in fresh else pq.read_table(chunks_dir / name, columns=list(_SUMMARY_COLUMNS)))
    summary = summarize(pa.concat_tables(parts), spec)
    _replace_atomic(out_dir / "summary.parquet", lambda tmp: summary.to_parquet(tmp))
    # NaN (an undefined fraction_nearer, an interval of one trial) is written "null", as JSON has it
    _replace_atomic(out_dir / "summary.csv", lambda tmp: summary.to_csv(tmp, index=False, na_rep="null"))
    return summary


def _run_todo(
    spec: SweepSpec,
    out_dir: Path,
    todo: list[tuple[int, int, int]],
    manifest: dict[str, Any],
    backend: str,
    workers: int | None,
    client: Any,
    quiet: bool,
    on_chunk_done: Callable[[int, int, int], object] | None,
) -> dict[str, pa.Table]:
    """Write the manifest, then simulate and write the chunks of ``todo`` (see :func:`run_sweep`).

    Returns the :data:`_SUMMARY_COLUMNS` of each chunk written, by file name.
    """
    fresh: dict[str, pa.Table] = {}
    chunks_dir = out_dir / "chunks"
    mpath = out_dir / "sweep.json"
    try:  # the manifest first: a directory with chunks and no sweep.json is never left behind
        out_dir.mkdir(parents=True, exist_ok=True)
        _replace_atomic(mpath, lambda tmp: tmp.write_text(json.dumps(manifest, indent=2), encoding="utf-8"))
        chunks_dir.mkdir(exist_ok=True)
    except OSError as exc:
        raise OutDirError(f"cannot write the results to {out_dir}: {exc.strerror or exc}") from None
    total = spec.trials * spec.n_cells
    done0 = total - sum(stop - start for _, start, stop in todo)

    from tqdm import tqdm

    bar = tqdm(
        total=total, initial=done0, unit="trial", disable=quiet, file=sys.stderr, dynamic_ncols=True, desc="sweep"
    )
    t0 = time.perf_counter()
    steps_done = 0

    def finished(cell: int, start: int, stop: int, table: pa.Table) -> None:
        nonlocal steps_done
        name = _chunk_name(cell, start, stop)
        _write_atomic(table, chunks_dir / name)
        fresh[name] = table.select(list(_SUMMARY_COLUMNS))
        p = cell_parameters(spec, cell)
        steps_done += (stop - start) * int(round(p["horizon"] / p["period"]))
        bar.update(stop - start)
        bar.set_postfix_str(f"{steps_done / max(time.perf_counter() - t0, 1e-9):.3g} traj-steps/s")
        if on_chunk_done is not None:
            on_chunk_done(cell, start, stop)

    try:
        if backend == "local":
            _run_local(spec, todo, finished)
        elif backend == "processes":
            import concurrent.futures as cf

            context = None
            if _hosted_kind(spec):
                import multiprocessing as mp

                from dqhybrid.montecarlo.trials import _start_method

                context = mp.get_context(_start_method())  # an engine's state is not forked (see map_trials)
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
                futs = [pool.submit(_run_chunk_job, spec, c, s, e, 1) for c, s, e in todo]
                try:
                    for f in cf.as_completed(futs):
                        finished(*f.result())
                except BaseException:
                    for f in futs:
                        f.cancel()
                    raise
        else:
            from dask.distributed import as_completed

            assert client is not None
            dask_futs = [client.submit(_run_chunk_job, spec, c, s, e, 1, pure=False) for c, s, e in todo]
            for fut in as_completed(dask_futs):
                finished(*fut.result())
    finally:
        bar.close()
    return fresh


def _run_local(
    spec: SweepSpec, todo: list[tuple[int, int, int]], finished: Callable[[int, int, int, pa.Table], None]
) -> None:
    """The chunks of ``todo`` in order, each simulated while the previous one is written (in this thread).

    One chunk runs ahead in a helper thread (the kernel releases the GIL), so
    writing a chunk's Parquet file overlaps the next chunk's simulation; the
    results are those of running them one after the other. On an exception
    (Ctrl-C included) the chunk running ahead is abandoned unwritten.
    """
    import concurrent.futures as cf

    pool = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="dqhybrid-sweep")
    try:
        ahead = None
        for k, (cell, start, stop) in enumerate(todo):
            job = ahead if ahead is not None else pool.submit(_run_chunk_job, spec, cell, start, stop, None)
            result = job.result()
            ahead = pool.submit(_run_chunk_job, spec, *todo[k + 1], None) if k + 1 < len(todo) else None
            finished(*result)
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _dask_client(scheduler: str | None, workers: int | None) -> contextlib.AbstractContextManager[Any]:
    """A Dask client of ``scheduler`` (which must answer within :data:`SCHEDULER_TIMEOUT_S`) or of a loopback
    cluster whose workers ignore SIGINT: :func:`dqhybrid.montecarlo._distribute.dask_client`."""
    return _distribute.dask_client(scheduler, workers, timeout=SCHEDULER_TIMEOUT_S)


def read_results(out_dir: str | Path, columns: Iterable[str] | None = None) -> pa.Table:
    """All chunk tables of a result directory, sorted by ``(cell, trial)``.

    ``columns``: read only these (``cell`` and ``trial`` are always read).
    """
    files = sorted((Path(out_dir) / "chunks").glob("*.parquet"))
    if not files:
        raise FileNotFoundError(f"no chunk files under {Path(out_dir) / 'chunks'}")
    cols = None if columns is None else list(dict.fromkeys(["cell", "trial", *columns]))
    table = pa.concat_tables([pq.read_table(f, columns=cols) for f in files])
    return table.sort_by([("cell", "ascending"), ("trial", "ascending")])


#: Columns of the chunk tables that :func:`summarize` reads.
_SUMMARY_COLUMNS = ("cell", "n_switches", "convergence_time", "reached_nearer", "v_increases")


@functools.cache
def _normal_quantile(p: float) -> float:
    """``scipy.stats.norm.ppf(p)`` (the same number: it is ``scipy.special.ndtri``), without importing scipy.stats."""
    from scipy.special import ndtri

    return float(ndtri(p))


def _t_quantiles(p: float, df: NDArray[np.int64]) -> NDArray[np.float64]:
    """``scipy.stats.t.ppf(p, df)`` (the same numbers: it is ``scipy.special.stdtrit``), for every ``df >= 1``."""
    from scipy.special import stdtrit

    return np.asarray(stdtrit(df.astype(np.float64), p), dtype=np.float64)


def summarize(table: pa.Table, spec: SweepSpec) -> pd.DataFrame:
    """Per-cell summary as a pandas DataFrame (one row per cell; see the module docstring).

    Only the columns ``cell``, ``n_switches``, ``convergence_time``,
    ``reached_nearer`` and ``v_increases`` of ``table`` are read. The
    intervals are the Student-t (switches) and Wilson (chattering) 95 %
    intervals, their quantiles from ``scipy.special`` (the functions behind
    ``scipy.stats.t.ppf`` and ``scipy.stats.norm.ppf``, whose import alone
    costs most of a second).
    """
    cols = {k: table.column(k).to_numpy() for k in _SUMMARY_COLUMNS}
    order = np.argsort(cols["cell"], kind="stable")
    if np.any(order != np.arange(order.size)):
        cols = {k: v[order] for k, v in cols.items()}
    cells, starts, counts = np.unique(cols["cell"], return_index=True, return_counts=True)
    sw_all = cols["n_switches"].astype(np.float64)
    ct_all = cols["convergence_time"].astype(np.float64)
    nearer_all = cols["reached_nearer"]
    vinc_all = cols["v_increases"]
    z = _normal_quantile(0.975)
    tq = _t_quantiles(0.975, np.maximum(counts - 1, 1))
    out: dict[str, list[Any]] = {}
    for j, (cell, start, n) in enumerate(zip(cells.tolist(), starts.tolist(), counts.tolist())):
        sl = slice(start, start + n)
        sw = sw_all[sl]
        mean = sw.mean()
        half = tq[j] * sw.std(ddof=1) / math.sqrt(n) if n > 1 else math.nan
        pc = float(np.mean(sw >= spec.chattering_threshold))
        den = 1 + z * z / n
        centre = (pc + z * z / (2 * n)) / den
        w = z * math.sqrt(pc * (1 - pc) / n + z * z / (4 * n * n)) / den
        ct = ct_all[sl]
        ct = ct[~np.isnan(ct)]
        q = np.quantile(ct, [0.5, 0.9]) if ct.size else [math.nan, math.nan]
        row = {"cell": int(cell), **cell_parameters(spec, int(cell))}
        n_conv = int(ct.size)
        row.update(
            {
                "trials": n,
                "switches_mean": mean,
                # a count is >= 0: the t interval's lower bound clipped to the support (NaN stays NaN)
                "switches_ci_low": mean - half if not mean - half < 0.0 else 0.0,
                "switches_ci_high": mean + half,
                "p_chattering": pc,
                "p_chattering_ci_low": max(0.0, centre - w),
                "p_chattering_ci_high": min(1.0, centre + w),
                "fraction_converged": n_conv / n,
                "n_converged": n_conv,
                "convergence_time_q50": q[0],
                "convergence_time_q90": q[1],
                # undefined (NaN) when no trial converged: 0 would read as "always the wrong way"
                "fraction_nearer": float(nearer_all[sl].mean()) if n_conv else math.nan,
                "v_increases_mean": float(vinc_all[sl].mean()),
            }
        )
        for k, v in row.items():
            out.setdefault(k, []).append(v)
    import pandas as pd

    return pd.DataFrame(out)
