"""Running one chunk of a cell: its initial states, :func:`run_chunk` and :func:`sweep_trials` (any plant and law).

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import ArrayLike, NDArray

from dqhybrid.control.controllers import CONTROLLERS
from dqhybrid.control.noise import MEASUREMENTS
from dqhybrid.montecarlo.kernel import run_batch
from dqhybrid.montecarlo.sweep.parse import cell_scenario
from dqhybrid.montecarlo.sweep.plan import _hosted_kind, cell_parameters
from dqhybrid.montecarlo.sweep.spec import SweepSpec

__all__ = ["run_chunk", "sweep_trials"]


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
