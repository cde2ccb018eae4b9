"""The torque level: real-time factor and per-sample split of a Panda closed loop at 1 kHz (the ``torque`` block).

One Franka Panda closed loop at 1 kHz (:class:`~dqhybrid.robots.ManipulatorDynamics`,
``hosted`` backend) for each of its two structures (``body_twist``: computed torque under
:class:`~dqhybrid.control.HybridHysteresis`; ``wrench``: task-space inverse dynamics
under :class:`~dqhybrid.control.HybridPoseWrench`): its real-time factor (simulated
over wall time) and the split of a sample into MuJoCo physics, Pinocchio dynamics
and kinematics, the law's kernels and the rest (the loop's overhead). Runs only where
MuJoCo and Pinocchio are importable (:func:`_torque_engines`). Also
``benchmarks/bench_torque.py``. See ``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.montecarlo.bench.common import _PERIOD, _REPEATS, machine

__all__ = ["TORQUE_PARTS", "run_torque_bench", "format_torque_table"]


#: The parts of a torque-level sample (:func:`run_torque_bench`), in the table's order.
TORQUE_PARTS = ("physics", "dynamics", "law", "overhead")


def _torque_engines() -> bool:
    """Whether MuJoCo and Pinocchio are importable (the torque block runs only then)."""
    try:
        import mujoco  # noqa: F401
        import pinocchio  # noqa: F401
    except ImportError:
        return False
    return True


def _torque_case(structure: str) -> tuple[Any, Any, NDArray[np.float64], Any]:
    """The plant, the law, the initial state and the reference of one torque-level structure."""
    from dqhybrid.control import HybridHysteresis, HybridPoseWrench
    from dqhybrid.robots import NEUTRAL_POSTURES, ManipulatorDynamics, franka_panda
    from dqhybrid.systems import ConstantPose

    q0 = np.array(NEUTRAL_POSTURES["franka_panda"])
    ref = ConstantPose(tuple(franka_panda().fkm(q0 + 0.3)))
    law: Any
    if structure == "body_twist":
        plant, law = ManipulatorDynamics(), HybridHysteresis(k1=2.0, k2=2.0, delta=0.4)
    elif structure == "wrench":
        plant = ManipulatorDynamics(input="wrench")
        law = HybridPoseWrench(c=20.0, k_p=40.0, k_omega=9.0, k_v=12.0, delta=0.4)
    else:
        raise ValueError(f"Expected structure 'body_twist' or 'wrench', got {structure!r}")
    return plant, law, plant.from_joints(q0), ref


def _torque_replay(plant: Any, law: Any, meas: Any, ref: Any, sol: Any, period: float) -> dict[str, Any]:
    """Each part of the run's samples alone, replayed on its saved values in the loop's order.

    Per sample ``i``: the plant's output and commanded torques (Pinocchio and the kinematics:
    ``_output_one``, ``_command_one``), the measurement's and the controller's compiled kernels,
    MuJoCo's steps from the saved state under the applied torques; each timed on its own
    (``perf_counter``). Returns the seconds of each part and the largest deviation of the
    replayed next states and inputs from the run's (0 when the replay is the run).
    """
    import mujoco

    from dqhybrid.params import kernel_parameters
    from dqhybrid.systems.compiled.run import _kernel

    meas_k = _kernel(meas, "measurement", "measure")
    update = _kernel(law, "controller", "update")
    output = _kernel(law, "controller", "output")
    mprm, cprm = kernel_parameters(meas), kernel_parameters(law)
    ms = np.ascontiguousarray(meas.initial_state((1,)), dtype=np.float64)[0]
    zk = np.zeros(0)
    X, U, M = (np.array(a, dtype=np.float64, order="C") for a in (sol.x, sol.u, sol.memory))  # writable copies
    n = U.shape[0]
    _, applied = plant.joint_torques(X[:-1], U)  # untimed: the run's applied torques
    r = np.asarray(ref.sample(0.0).as_vector(), dtype=np.float64)
    nj = plant.n_joints
    e = plant._engines()
    model, data = e.mj_model, e.mj_data
    steps = plant._substeps(period)
    model.opt.timestep = period / steps
    ext = np.asarray(plant.external_wrench, dtype=np.float64)
    err, y, u = np.empty(plant.n_output), np.empty(plant.n_output), np.empty(U.shape[1])
    m1 = np.empty(M.shape[1])
    dev_x = dev_u = 0.0
    t_dyn = t_law = t_phys = 0.0
    clock = time.perf_counter
    for i in range(n):
        x = X[i]
        t0 = clock()
        plant._output_one(x, r, err)
        plant._command_one(x, U[i])
        t1 = clock()
        meas_k(i * period, err, zk, ms, mprm, period, y)
        update(i * period, y, M[i], r, cprm, m1)
        output(i * period, y, m1, r, cprm, u)
        t2 = clock()
        data.qpos[:] = x[:nj]
        data.qvel[:] = x[nj:]
        data.qacc_warmstart[:] = 0.0
        data.qfrc_applied[:] = applied[i]
        data.xfrc_applied[e.body] = ext
        t3 = clock()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        t4 = clock()
        t_dyn += t1 - t0
        t_law += t2 - t1
        t_phys += t4 - t3
        dev_u = max(dev_u, float(np.max(np.abs(u - U[i]))))
        dev_x = max(
            dev_x, float(np.max(np.abs(data.qpos - X[i + 1, :nj]))), float(np.max(np.abs(data.qvel - X[i + 1, nj:])))
        )
    return {"physics": t_phys, "dynamics": t_dyn, "law": t_law, "replay_max_dev": {"x": dev_x, "u": dev_u}}


def run_torque_bench(
    horizon: float = 5.0,
    repeats: int = _REPEATS,
    structures: Sequence[str] = ("body_twist", "wrench"),
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """Real-time factor and per-sample split of one torque-level closed loop (Panda, 1 kHz), per structure.

    For each structure (``body_twist``: computed torque; ``wrench``: task-space inverse dynamics;
    see :func:`_torque_case`), after an untimed warm-up run (numba compiles or loads the kernels),
    ``repeats`` timed :func:`dqhybrid.systems.simulate` runs over ``horizon`` on the ``hosted``
    backend (one trajectory, one thread: the loop is Python calling MuJoCo, Pinocchio and the
    kernels one sample at a time; numba's and the BLAS's thread pools are not entered), the
    best kept; after each, each part replayed alone on that run's saved states, inputs and
    torques (:func:`_torque_replay`; the best of each part kept): ``physics`` (``mujoco.mj_step``),
    ``dynamics`` (the plant's Pinocchio and kinematics: ``_output_one``, ``_command_one``),
    ``law`` (the measurement's and controller's kernels); ``overhead`` is the total less the three
    (the loop, the copies and checks, the clipping, setting MuJoCo's data, the summary).

    Returns
    -------
    dict
        ``{"structures": {name: {"samples", "horizon_s", "wall_s", "real_time_factor", "cpu_s",
        "cpu_real_time_factor",
        "us_per_sample": {"total", "physics", "dynamics", "law", "overhead"}, "fraction": {part: ...},
        "repeats_wall_s": [...], "repeats_cpu_s": [...], "repeats_part_s": {part: [...]}, "replay_max_dev": {"x", "u"}, "case": {...}}}, "period", "machine",
        "threads"}``. ``us_per_sample["total"]`` is the best run's wall time over its samples; the
        fractions are of it and sum to 1. ``cpu_*`` count the thread's CPU time (``time.thread_time``)
        instead of the wall's: the same where the CPUs are free, less where other processes share them.
    """
    from dqhybrid.control.noise import NoNoise
    from dqhybrid.systems import simulate

    if not horizon > 0:
        raise ValueError(f"Expected horizon > 0, got {horizon!r}")
    if repeats < 1:
        raise ValueError(f"Expected repeats >= 1, got {repeats!r}")
    say = progress or (lambda msg: None)
    out: dict[str, Any] = {}
    for name in structures:
        say(f"torque {name}")
        plant, law, x0, ref = _torque_case(name)
        meas = NoNoise()
        kw: dict[str, Any] = dict(period=_PERIOD, measurement=meas, reference=ref, backend="hosted")
        simulate(plant, law, x0, 10 * _PERIOD, **kw)  # compile or load the kernels, build the engines; not timed
        walls: list[float] = []
        cpus: list[float] = []  # this thread's CPU time: what the loop costs where other processes share the CPUs
        parts: dict[str, list[float]] = {p: [] for p in TORQUE_PARTS[:3]}
        dev = {"x": 0.0, "u": 0.0}
        n = 0
        for _ in range(repeats):  # run and replay alternated, so that a slow spell of the host hits both
            c, t = time.thread_time(), time.perf_counter()
            sol = simulate(plant, law, x0, horizon, **kw)
            walls.append(time.perf_counter() - t)
            cpus.append(time.thread_time() - c)
            n = int(sol.u.shape[0])
            rep = _torque_replay(plant, law, meas, ref, sol, _PERIOD)
            for p in parts:
                parts[p].append(rep[p])
            dev = {k: max(dev[k], rep["replay_max_dev"][k]) for k in dev}
        wall = min(walls)
        us = {"total": 1e6 * wall / n}
        for p, v in parts.items():
            us[p] = 1e6 * min(v) / n
        us["overhead"] = us["total"] - sum(us[p] for p in TORQUE_PARTS[:3])
        out[name] = {
            "samples": n,
            "horizon_s": n * _PERIOD,
            "wall_s": wall,
            "real_time_factor": n * _PERIOD / wall,
            "cpu_s": min(cpus),
            "cpu_real_time_factor": n * _PERIOD / min(cpus),
            "us_per_sample": us,
            "fraction": {p: us[p] / us["total"] for p in TORQUE_PARTS},
            "repeats_wall_s": walls,
            "repeats_cpu_s": cpus,
            "repeats_part_s": parts,
            "replay_max_dev": dev,
            "case": {
                "plant": f"manipulator_dynamics (franka_panda, input={plant.input}, k_v={plant.k_v:g}, "
                f"k_posture={plant.k_posture:g}, MuJoCo implicitfast, {plant._substeps(_PERIOD)} step/sample)",
                "law": repr(law),
                "x0": "NEUTRAL_POSTURES['franka_panda'] at rest",
                "reference": "constant: fkm(q0 + 0.3)",
            },
        }
    return {
        "structures": out,
        "period": _PERIOD,
        "threads": {
            "loop": 1,
            "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS"),
            "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        },
        "machine": machine(),
    }


def format_torque_table(result: Mapping[str, Any]) -> str:
    """The table of :func:`run_torque_bench`'s result: real-time factor and us/sample (fraction) of each part."""
    head = f"{'torque level (1 kHz)':<22} {'x real time':>11} {'(cpu)':>6} {'total us':>9}"
    lines = [head + "".join(f" {p + ' us (%)':>17}" for p in TORQUE_PARTS)]
    for name, r in result["structures"].items():
        us, fr = r["us_per_sample"], r["fraction"]
        row = f"{name:<22} {r['real_time_factor']:>11.1f} {r['cpu_real_time_factor']:>6.1f} {us['total']:>9.1f}"
        lines.append(row + "".join(f" {f'{us[p]:.1f} ({100 * fr[p]:.0f}%)':>17}" for p in TORQUE_PARTS))
    return "\n".join(lines)
