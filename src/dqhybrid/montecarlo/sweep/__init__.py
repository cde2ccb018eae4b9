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

The package has one job per module (each imports only those before it): :mod:`.spec` (types,
errors, limits), :mod:`.plan` (cells, size checks, chunks), :mod:`.parse` (the sweep file),
:mod:`.chunks` (one chunk's trials), :mod:`.output` (the out-dir, atomic writes,
:func:`read_results`), :mod:`.stats` (:func:`summarize`) and :mod:`.run` (:func:`run_sweep` and
its backends). Every name is re-exported here.

See ``docs/conventions.md``.
"""

# ruff: noqa: F401  (re-exports: every name of the former module sweep.py stays importable here)
from __future__ import annotations

import sys
import tempfile  # (``sweep.tempfile`` was importable; tests patch ``tempfile.mkstemp`` through it)
import types
from typing import Any

from dqhybrid.montecarlo._distribute import SchedulerError
from dqhybrid.montecarlo.sweep import run as _run_module
from dqhybrid.montecarlo.sweep.chunks import (
    _chunk_table,
    _initial_states,
    run_chunk,
    sweep_trials,
)
from dqhybrid.montecarlo.sweep.output import (
    _PSEUDO_FS,
    _check_out_dir,
    _chunk_name,
    _replace_atomic,
    _write_atomic,
    read_results,
)
from dqhybrid.montecarlo.sweep.parse import (
    _BASE_KEYS,
    _PLANT_BASE_KEYS,
    _POSE_STATE_KEYS,
    _SCENARIO_KEYS,
    _TOP_KEYS,
    _cell_scenario_of,
    _parse_any_plant,
    _parse_grid,
    _scenario_data,
    _substituted,
    _sweep_message,
    cell_scenario,
    load_sweep,
    parse_sweep,
)
from dqhybrid.montecarlo.sweep.plan import (
    _check_size,
    _chunking,
    _count_chunks,
    _hosted_kind,
    _step_classes,
    _steps,
    cell_parameters,
    chunk_plan,
    chunk_size,
)
from dqhybrid.montecarlo.sweep.run import (
    SCHEDULER_TIMEOUT_S,
    _dask_client,
    _run_chunk_job,
    _run_local,
    _run_todo,
    run_sweep,
)
from dqhybrid.montecarlo.sweep.spec import (
    BACKENDS,
    CHUNK_TRAJ_STEPS,
    MAX_CHUNKS,
    MAX_STEPS_PER_TRIAL,
    MAX_TRAJ_STEPS,
    MAX_TRIALS,
    MIN_CHUNK_TRIALS,
    OutDirError,
    SweepError,
    SweepSpec,
)
from dqhybrid.montecarlo.sweep.stats import (
    _SUMMARY_COLUMNS,
    _normal_quantile,
    _t_quantiles,
    summarize,
)

# No ``__all__``: the public names are documented with :mod:`dqhybrid.montecarlo`, which re-exports
# them (as ``montecarlo.bench``, this package is not one of the API pages' modules); each module has its own.

#: The examples of :func:`parse_sweep` run under this module's name too (``doctest`` skips re-exports).
__test__ = {"parse_sweep": parse_sweep}


class _SweepModule(types.ModuleType):
    """Setting :data:`SCHEDULER_TIMEOUT_S` here sets it where :func:`run_sweep` reads it (:mod:`.run`).

    It is a setting "read when a sweep starts": ``sweep.SCHEDULER_TIMEOUT_S = 30`` works as it did
    before the module became a package.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "SCHEDULER_TIMEOUT_S":
            setattr(_run_module, name, value)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _SweepModule
