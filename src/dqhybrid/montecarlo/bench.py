"""Throughput benchmark of the sampled-data loop (used by ``dqhybrid bench``).

Measures trajectory-steps per second (trajectories x samples / wall time,
compilation excluded) of the hybrid law with per-step Gaussian noise on
``eta`` for:

* ``kernel``: :func:`dqhybrid.montecarlo.run_batch` (compiled, all CPUs)
  with ``noise_source="counter"`` (normals generated inside the kernel), the
  headline ``kernel_traj_steps_per_s``;
* ``kernel_pcg64``: the same kernel fed per-trial PCG64 normals drawn by numpy;
* ``numpy``: :func:`dqhybrid.systems.simulate` on its numpy backend (summaries only);
* ``dqrobotics_loop``: a per-trajectory Python loop on ``dqrobotics.DQ``
  objects (when dqrobotics is importable). It steps with DQ Robotics' own
  ``exp``, which is not the group exponential, so it measures cost, not the
  same trajectory;
* ``solve_ivp_restart``: :func:`scipy.integrate.solve_ivp` restarted at every
  sample (the HyEQ-style way of simulating a sampled-data loop).

and, at the dynamic level (the result's ``dynamics`` block; Filipe and
Tsiotras's spacecraft, :class:`~dqhybrid.systems.RigidBodyDynamics` with one
CF4 step per sample, under :class:`~dqhybrid.control.HybridPoseWrench`):

* ``dynamics``: :func:`dqhybrid.systems.simulate` on the compiled backend
  (its packed fast loop, all CPUs, ``noise_source="counter"``) with Gaussian
  noise on the measured ``eta`` and on the measured body twist, the headline
  ``dynamics_traj_steps_per_s``;
* ``dynamics_physics``: the same without noise (the plant and the law only);
* ``dynamics_pcg64``: the same noise drawn per trial by numpy's PCG64;
* ``dynamics_numpy``: the noisy case on the numpy backend.

and, for parameter sweeps (the result's ``sweep`` block, when ``sizes`` has a
``sweep`` entry; :func:`run_sweep_bench`, also ``benchmarks/bench_sweep.py``):

* ``end_to_end``: :func:`dqhybrid.montecarlo.sweep.run_sweep` of the shipped
  sweep files (local backend, default chunking: cells, initial poses,
  kernel, Parquet chunks, summary), in this process after a warm-up run;
* ``kernel``: :func:`~dqhybrid.montecarlo.run_batch` alone on the same cells,
  trials and initial poses (one call per cell), and their ratio.

and, at the torque level (the result's ``torque`` block, when ``sizes`` has a
``torque`` entry and MuJoCo and Pinocchio are importable; :func:`run_torque_bench`,
also ``benchmarks/bench_torque.py``): one Franka Panda closed loop at 1 kHz
(:class:`~dqhybrid.robots.ManipulatorDynamics`, ``hosted`` backend) for each of its
two structures (``body_twist``: computed torque under
:class:`~dqhybrid.control.HybridHysteresis`; ``wrench``: task-space inverse dynamics
under :class:`~dqhybrid.control.HybridPoseWrench`): its real-time factor (simulated
over wall time) and the split of a sample into MuJoCo physics, Pinocchio dynamics
and kinematics, the law's kernels and the rest (the loop's overhead).

and, for a law on a robot (the result's ``stepper`` block, when ``sizes`` has a ``stepper``
entry; :func:`run_stepper_bench`): the per-call latency of :class:`dqhybrid.control.Stepper`
(``u = stepper(t, y)``, the compiled path) against the *bare kernel call*, the cheapest
Python-level call of the same compiled kernels: the reference's ``sample`` (when there is a
reference) and the law's ``update`` and ``output`` dispatchers called directly with
preallocated arrays, in the same loop over the same measurements; and the by-hand numpy methods
(``update`` and ``output``) for scale.

The baselines run on fewer trajectories and steps (their throughput does not
depend on the horizon). Other processes may load the machine: each compiled
measurement is repeated (best kept, every run in the JSON) and the load average is reported. No plotting here. See ``docs/conventions.md``.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from dqhybrid.control import HybridHysteresis

__all__ = [
    "machine",
    "run_bench",
    "run_dynamics_bench",
    "run_sweep_bench",
    "format_table",
    "format_dynamics_table",
    "format_sweep_table",
    "run_torque_bench",
    "format_torque_table",
    "run_stepper_bench",
    "format_stepper_table",
    "STEPPER_CASES",
    "TORQUE_PARTS",
    "SIZES",
    "DYNAMICS",
    "SWEEP_FILES",
]

#: (trajectories, steps) per measurement, full and quick.
SIZES: dict[str, dict[str, tuple[int, int]]] = {
    "full": {
        "kernel": (10_000, 60_000),
        "kernel_pcg64": (10_000, 6000),
        "numpy": (1000, 1000),
        "dqrobotics_loop": (4, 500),
        "solve_ivp_restart": (2, 200),
        "dynamics": (10_000, 20_000),
        "dynamics_physics": (10_000, 20_000),
        "dynamics_pcg64": (4096, 4000),
        "dynamics_numpy": (1000, 1000),
        "sweep": (0, 0),
        "torque": (1, 5000),
        "stepper": (1, 200_000),
    },
    "quick": {
        "kernel": (2048, 2000),
        "kernel_pcg64": (2048, 2000),
        "numpy": (256, 200),
        "dqrobotics_loop": (2, 200),
        "solve_ivp_restart": (1, 50),
        "dynamics": (2048, 2000),
        "dynamics_physics": (2048, 2000),
        "dynamics_pcg64": (2048, 1000),
        "dynamics_numpy": (256, 200),
        "sweep": (50, 0),
        "torque": (1, 1000),
        "stepper": (1, 20_000),
    },
}
#: ``sizes["sweep"] = (trials, 0)``: trials per cell of the shipped sweep files (0: as shipped).
#: ``sizes["torque"] = (1, samples)``: the torque-level loop's horizon in 1 kHz samples.
#: ``sizes["stepper"] = (1, calls)``: calls of each timed loop of :func:`run_stepper_bench`.

#: The shipped sweep files that :func:`run_sweep_bench` runs (``dqhybrid/montecarlo/sweeps/``).
SWEEP_FILES = ("hysteresis_map.toml", "discontinuous_map.toml")

#: The dynamic-level measurements (the result's ``dynamics`` block).
DYNAMICS = ("dynamics", "dynamics_physics", "dynamics_pcg64", "dynamics_numpy")

_PERIOD = 1e-3
_STD = 0.1


def _controller() -> HybridHysteresis:
    from dqhybrid.control import HybridHysteresis

    return HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)


def _x0(n: int, seed: int = 1) -> NDArray[np.float64]:
    from dqhybrid.algebra import from_rotation_translation

    g = np.random.default_rng(seed)
    q = g.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return from_rotation_translation(q, g.uniform(-1, 1, (n, 3)))


#: Timed runs of each compiled measurement; the best is reported (other
#: processes and the host can only slow a run down), all are kept in the JSON.
_REPEATS = 3


def _bench_kernel(
    n: int, steps: int, threads: int | None = None, noise_source: str = "counter", runs: list[float] | None = None
) -> float:
    from dqhybrid.control import EtaGaussian
    from dqhybrid.montecarlo.kernel import run_batch, warmup

    warmup(noise_source)  # compile or load from the on-disk cache; not timed
    x0 = _x0(n)
    rates = []
    for _ in range(_REPEATS):
        t = time.perf_counter()
        run_batch(
            _controller(),
            EtaGaussian(_STD),
            x0,
            steps * _PERIOD,
            _PERIOD,
            seed=0,
            threads=threads,
            noise_source=noise_source,
        )
        rates.append(n * steps / (time.perf_counter() - t))
    if runs is not None:
        runs.extend(rates)
    return max(rates)


def _bench_numpy(n: int, steps: int) -> float:
    from dqhybrid.control import EtaGaussian
    from dqhybrid.systems import RigidBodyKinematics, simulate

    x0 = _x0(n)
    t = time.perf_counter()
    simulate(
        RigidBodyKinematics(),
        _controller(),
        x0,
        steps * _PERIOD,
        period=_PERIOD,
        measurement=EtaGaussian(_STD),
        seed=0,
        save="summary",
        backend="numpy",
    )
    return n * steps / (time.perf_counter() - t)


def _bench_dqrobotics(n: int, steps: int) -> float:
    from dqrobotics import DQ, exp

    from dqhybrid.streams import trial_rng

    x0 = _x0(n)
    c = _controller()
    t = time.perf_counter()
    for i in range(n):
        g = trial_rng(0, i)
        x = DQ(x0[i])
        h = 1.0 if x0[i, 0] >= 0 else -1.0
        for _ in range(steps):
            v = x.vec8()
            eta = v[0] + _STD * g.standard_normal()
            if h * eta <= -c.delta:
                h = 1.0 if eta >= 0 else -1.0
            a, b = -c.k1 * h, -c.k2 * eta
            w = DQ([0.0, a * v[1], a * v[2], a * v[3], 0.0, b * v[5], b * v[6], b * v[7]])
            x = x * exp(0.5 * _PERIOD * w)
    return n * steps / (time.perf_counter() - t)


def _bench_solve_ivp(n: int, steps: int) -> float:
    from scipy.integrate import solve_ivp

    from dqhybrid.algebra import mul
    from dqhybrid.control import EtaGaussian
    from dqhybrid.streams import trial_rng

    x0 = _x0(n)
    c = _controller()
    meas = EtaGaussian(_STD)
    t0 = time.perf_counter()
    for i in range(n):
        g = trial_rng(0, i)
        x = x0[i]
        m = None
        for k in range(steps):
            y, _ = meas.measure(k * _PERIOD, x, g.standard_normal(1))
            m = c.initial_memory(0.0, y)[..., 0] if m is None else m
            m = c.update(0.0, y, m[..., None])[..., 0]
            w = c.twist(y, m)
            sol = solve_ivp(lambda t, q: 0.5 * mul(q, w), (k * _PERIOD, (k + 1) * _PERIOD), x, rtol=1e-10, atol=1e-12)
            x = sol.y[:, -1]
    return n * steps / (time.perf_counter() - t0)


_DYN_STD = (0.05, 0.01, 0.01)  # eta, body angular velocity (rad/s), body velocity (m/s)


def _dynamics_case() -> tuple[Any, Any, Any]:
    """The plant, the law and the noisy measurement (Filipe-Tsiotras's spacecraft, the reproduction's gains)."""
    from dqhybrid.control import EtaGaussian, HybridPoseWrench
    from dqhybrid.control.noise import Sensors, TwistGaussian
    from dqhybrid.systems import RigidBodyDynamics

    plant = RigidBodyDynamics(mass=100.0, inertia=((22.0, 0.2, 0.5), (0.2, 20.0, 0.4), (0.5, 0.4, 23.0)))
    law = HybridPoseWrench(c=4.75, k_p=1.75, k_omega=15.0, k_v=17.5, delta=0.4)
    return plant, law, Sensors(EtaGaussian(_DYN_STD[0]), TwistGaussian(_DYN_STD[1], _DYN_STD[2]))


def _bench_dynamics(n: int, steps: int, name: str, runs: list[float] | None = None) -> float:
    from dqhybrid.control.noise import NoNoise
    from dqhybrid.systems import simulate

    plant, law, meas = _dynamics_case()
    if name == "dynamics_physics":
        meas = NoNoise()
    g = np.random.default_rng(2)
    x0 = np.concatenate([_x0(n), 0.1 * g.standard_normal((n, 6))], axis=-1)
    kw: dict[str, Any] = dict(period=_PERIOD, measurement=meas, seed=0, save="summary")
    if name == "dynamics_numpy":
        t = time.perf_counter()
        simulate(plant, law, x0, steps * _PERIOD, backend="numpy", **kw)
        return n * steps / (time.perf_counter() - t)
    kw.update(backend="compiled", noise_source="pcg64" if name == "dynamics_pcg64" else "counter")
    simulate(plant, law, x0[:4], 2 * _PERIOD, **kw)  # compile or load from the on-disk cache; not timed
    rates = []
    for _ in range(_REPEATS):
        t = time.perf_counter()
        simulate(plant, law, x0, steps * _PERIOD, **kw)
        rates.append(n * steps / (time.perf_counter() - t))
    if runs is not None:
        runs.extend(rates)
    return max(rates)


def machine() -> dict[str, Any]:
    """The CPU, the CPUs available, the platform, the versions and the load average (for a result's JSON)."""
    import numba

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    ncpu: int | None
    try:
        ncpu = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        ncpu = os.cpu_count()
    return {
        "cpu": cpu,
        "cpus_available": ncpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def run_bench(
    quick: bool = False,
    sizes: Mapping[str, tuple[int, int]] | None = None,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """Run every measurement and return the JSON-ready result dict.

    Keys: ``kernel_traj_steps_per_s``, ``numpy_traj_steps_per_s``, ``baselines``
    (name -> traj-steps/s, including kernel and numpy), ``ratios`` (kernel over
    each other entry), ``sizes`` (name -> [trajectories, steps]), ``repeats``
    (name -> traj-steps/s of every timed run of the compiled paths; the best
    is the one reported), ``machine``, ``case``; with any of :data:`DYNAMICS`
    in ``sizes`` also ``dynamics_traj_steps_per_s`` and ``dynamics`` (the
    same keys for the dynamic level: ``baselines``, ``ratios`` of
    ``dynamics`` over each other entry, ``sizes``, ``repeats``, ``case``).
    """
    sizes = dict(SIZES["quick" if quick else "full"] if sizes is None else sizes)
    say = progress or (lambda msg: None)
    results: dict[str, float] = {}
    runs: dict[str, list[float]] = {"kernel": [], "kernel_pcg64": []}
    say("kernel")
    results["kernel"] = _bench_kernel(*sizes["kernel"], runs=runs["kernel"])
    if "kernel_pcg64" in sizes:
        say("kernel_pcg64")
        results["kernel_pcg64"] = _bench_kernel(*sizes["kernel_pcg64"], noise_source="pcg64", runs=runs["kernel_pcg64"])
    say("numpy")
    results["numpy"] = _bench_numpy(*sizes["numpy"])
    try:
        import dqrobotics  # noqa: F401
    except ImportError:
        sizes.pop("dqrobotics_loop", None)
    else:
        say("dqrobotics_loop")
        results["dqrobotics_loop"] = _bench_dqrobotics(*sizes["dqrobotics_loop"])
    say("solve_ivp_restart")
    results["solve_ivp_restart"] = _bench_solve_ivp(*sizes["solve_ivp_restart"])
    k = results["kernel"]
    dyn = run_dynamics_bench(sizes=sizes, progress=progress) if "dynamics" in sizes else None
    out: dict[str, Any] = {
        "kernel_traj_steps_per_s": k,
        "numpy_traj_steps_per_s": results["numpy"],
        "baselines": results,
        "ratios": {f"kernel/{name}": k / v for name, v in results.items() if name != "kernel"},
        "sizes": {name: list(sizes[name]) for name in results},
        "repeats": {name: v for name, v in runs.items() if v},
        "machine": machine(),
        "case": {
            "law": "hybrid (k1 = k2 = 1, delta = 0.3)",
            "noise": f"eta_gaussian std={_STD}",
            "kernel_noise_source": "counter",
            "kernel_pcg64_noise_source": "pcg64",
            "period": _PERIOD,
            "quick": bool(quick),
        },
    }
    if dyn is not None:
        out["dynamics_traj_steps_per_s"] = dyn["baselines"]["dynamics"]
        out["dynamics"] = dyn
    if "sweep" in sizes:
        say("sweep")
        out["sweep"] = run_sweep_bench(trials=sizes["sweep"][0] or None)
    if "stepper" in sizes:
        say("stepper")
        out["stepper"] = run_stepper_bench(calls=sizes["stepper"][1])
    if "torque" in sizes and _torque_engines():
        out["torque"] = run_torque_bench(horizon=sizes["torque"][1] * _PERIOD, progress=progress)
    return out


def _sweep_kernel_pass(spec: Any) -> tuple[int, float]:
    """``run_batch`` alone on every cell of ``spec`` (all its trials, the sweep's initial poses): (traj-steps, s)."""
    from dqhybrid.control.controllers import CONTROLLERS
    from dqhybrid.control.noise import MEASUREMENTS
    from dqhybrid.montecarlo import sweep as S
    from dqhybrid.montecarlo.kernel import run_batch

    ids = np.arange(spec.trials)
    x0 = S._initial_states(spec, spec.seed, ids)  # not timed: the sweep's poses, the kernel's input
    cells = []
    for c in range(spec.n_cells):
        p = S.cell_parameters(spec, c)
        kw = {
            pre: {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith(pre + ".") and k != pre + ".kind"}
            for pre in ("controller", "noise")
        }
        ctrl = CONTROLLERS[p["controller.kind"]](**kw["controller"])
        cells.append((ctrl, MEASUREMENTS[p["noise.kind"]](**kw["noise"]), p))
    steps = 0
    t = time.perf_counter()
    for ctrl, meas, p in cells:
        h0 = spec.base["h0"] if spec.base["h0"] is not None else getattr(ctrl, "h0", None)
        run_batch(
            ctrl,
            meas,
            x0,
            p["horizon"],
            p["period"],
            seed=spec.seed,
            trial_ids=ids,
            h0=h0,
            angle_tol=spec.angle_tol,
            translation_tol=spec.translation_tol,
            noise_source=spec.noise_source,
        )
        steps += spec.trials * S._steps(p["period"], p["horizon"])
    return steps, time.perf_counter() - t


def run_sweep_bench(
    files: Sequence[str] = SWEEP_FILES,
    trials: int | None = None,
    repeats: int = _REPEATS,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """End-to-end sweep throughput against the kernel's on the same trials, measured in one run.

    Parameters
    ----------
    files : sequence of str
        Shipped sweep files (names in ``dqhybrid/montecarlo/sweeps/``) or paths.
    trials : int, optional
        Trials per cell (default: the file's).
    repeats : int
        Timed runs of each path, alternated; the best of each is reported.

    Returns
    -------
    dict
        ``{name: {"traj_steps", "end_to_end_traj_steps_per_s", "kernel_traj_steps_per_s", "ratio", "repeats":
        {"end_to_end": [...], "kernel": [...]}, "cells", "trials"}}`` plus ``machine``. ``ratio`` is
        end-to-end over kernel (best against best).
    """
    import dataclasses
    import shutil
    import tempfile
    from importlib import resources
    from pathlib import Path

    from dqhybrid.montecarlo import sweep as S

    say = progress or (lambda msg: None)
    out: dict[str, Any] = {}
    for f in files:
        path = Path(f)
        if not path.exists():
            path = Path(str(resources.files("dqhybrid.montecarlo").joinpath("sweeps", f)))
        spec = S.load_sweep(path)
        if trials is not None:
            spec = dataclasses.replace(spec, trials=int(trials))
        say(f"sweep {path.name}")
        tmp = Path(tempfile.mkdtemp(prefix="dqhybrid-bench-sweep-"))
        try:
            S.run_sweep(spec, tmp / "warmup")  # compile or load the kernels, import what the summary needs; not timed
            e2e: list[float] = []
            kern: list[float] = []
            steps = 0
            for r in range(repeats):
                steps, dt = _sweep_kernel_pass(spec)
                kern.append(steps / dt)
                t = time.perf_counter()
                S.run_sweep(spec, tmp / f"run{r}")
                e2e.append(steps / (time.perf_counter() - t))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        out[path.name] = {
            "traj_steps": steps,
            "cells": spec.n_cells,
            "trials": spec.trials,
            "end_to_end_traj_steps_per_s": max(e2e),
            "kernel_traj_steps_per_s": max(kern),
            "ratio": max(e2e) / max(kern),
            "repeats": {"end_to_end": e2e, "kernel": kern},
        }
    return {"files": out, "machine": machine()}


def format_sweep_table(result: Mapping[str, Any]) -> str:
    """The table of :func:`run_sweep_bench`'s result: end-to-end and kernel traj-steps/s and their ratio."""
    lines = [f"{'sweep (local)':<26} {'cells x trials':>15} {'end-to-end/s':>13} {'kernel/s':>11} {'ratio':>6}"]
    for name, r in result["files"].items():
        size = f"{r['cells']} x {r['trials']}"
        lines.append(
            f"{name:<26} {size:>15} {r['end_to_end_traj_steps_per_s']:>13.3e} "
            f"{r['kernel_traj_steps_per_s']:>11.3e} {r['ratio']:>6.2f}"
        )
    return "\n".join(lines)


def run_dynamics_bench(
    quick: bool = False,
    sizes: Mapping[str, tuple[int, int]] | None = None,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """The dynamic-level measurements (those of :data:`DYNAMICS` in ``sizes``; ``dynamics`` required).

    Returns ``baselines`` (name -> traj-steps/s), ``ratios`` (``dynamics``
    over each other entry), ``sizes``, ``repeats`` (every timed run of the
    compiled paths) and ``case``.
    """
    sizes = dict(SIZES["quick" if quick else "full"] if sizes is None else sizes)
    if "dynamics" not in sizes:
        raise ValueError(f"Expected sizes for 'dynamics' (and any of {list(DYNAMICS[1:])}), got {sorted(sizes)}")
    say = progress or (lambda msg: None)
    dyn: dict[str, float] = {}
    dyn_runs: dict[str, list[float]] = {}
    for name in DYNAMICS:
        if name in sizes:
            say(name)
            dyn_runs[name] = []
            dyn[name] = _bench_dynamics(*sizes[name], name, runs=dyn_runs[name])
    d = dyn["dynamics"]
    return {
        "baselines": dyn,
        "ratios": {f"dynamics/{name}": d / v for name, v in dyn.items() if name != "dynamics"},
        "sizes": {name: list(sizes[name]) for name in dyn},
        "repeats": {name: v for name, v in dyn_runs.items() if v},
        "case": {
            "plant": "rigid_body_dynamics (Filipe-Tsiotras spacecraft: m = 100 kg, their J), 1 CF4 step",
            "law": "hybrid_wrench (c = 4.75, k_p = 1.75, k_omega = 15, k_v = 17.5, delta = 0.4)",
            "noise": f"eta_gaussian std={_DYN_STD[0]} + twist_gaussian std_omega={_DYN_STD[1]} std_v={_DYN_STD[2]}",
            "period": _PERIOD,
            "noise_source": "counter (dynamics_pcg64: pcg64)",
        },
    }


def format_dynamics_table(dyn: Mapping[str, Any]) -> str:
    """The table of :func:`run_dynamics_bench`'s result: traj-steps/s and the speed-up of ``dynamics``."""
    d = dyn["baselines"]["dynamics"]
    lines = [f"{'dynamic level':<20} {'trajectories x steps':>22} {'traj-steps/s':>14} {'dynamics / path':>14}"]
    for name, v in dyn["baselines"].items():
        n, s = dyn["sizes"][name]
        lines.append(f"{name:<20} {f'{n} x {s}':>22} {v:>14.3e} {d / v:>14.1f}")
    return "\n".join(lines)


def format_table(result: Mapping[str, Any]) -> str:
    """A plain-text table of traj-steps/s and the kernel's speed-up over each path."""
    lines = [f"{'path':<20} {'trajectories x steps':>22} {'traj-steps/s':>14} {'kernel / path':>14}"]
    k = result["kernel_traj_steps_per_s"]
    for name, v in result["baselines"].items():
        n, s = result["sizes"][name]
        lines.append(f"{name:<20} {f'{n} x {s}':>22} {v:>14.3e} {k / v:>14.1f}")
    if result.get("dynamics"):
        lines.append(format_dynamics_table(result["dynamics"]))
    if result.get("sweep"):
        lines.append(format_sweep_table(result["sweep"]))
    if result.get("stepper"):
        lines.append(format_stepper_table(result["stepper"]))
    if result.get("torque"):
        lines.append(format_torque_table(result["torque"]))
    m = result["machine"]
    lines.append(
        f"machine: {m['cpu']}, {m['cpus_available']} CPUs, numba {m['numba']}, numpy {m['numpy']}, "
        f"load average {m.get('loadavg')}"
    )
    return "\n".join(lines)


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


#: The cases :func:`run_stepper_bench` times (:func:`_stepper_case`: the law, the reference, a description).
STEPPER_CASES = ("hybrid", "hybrid_screw", "hybrid_wrench")


def _stepper_case(name: str) -> tuple[Any, Any, str]:
    import dataclasses

    from dqhybrid.systems import ScrewMotion

    if name == "hybrid":
        return _controller(), None, "hybrid (k1 = k2 = 1, delta = 0.3), identity reference"
    if name == "hybrid_screw":
        ref = ScrewMotion(twist=(0.0, 0.0, 0.5, 0.1, 0.0, 0.0))
        return _controller(), ref, "hybrid (k1 = k2 = 1, delta = 0.3), screw motion reference (feed-forward)"
    if name == "hybrid_wrench":
        plant, law, _ = _dynamics_case()
        law = dataclasses.replace(law, mass=plant.mass, inertia=plant.inertia)  # the model: the feed-forward terms
        return law, None, "hybrid_wrench (the dynamics block's gains, with the model), identity reference"
    raise ValueError(f"Expected a case of {list(STEPPER_CASES)}, got {name!r}")


def _measurements(n_y: int, calls: int) -> list[NDArray[np.float64]]:
    """``calls`` noisy measurements ``(n_y,)`` near the pose ambiguity (the hysteresis jumps now and then)."""
    g = np.random.default_rng(5)
    y = np.zeros((min(calls, 1024), n_y))
    y[:, :8] = _x0(y.shape[0], seed=5)
    y[:, 0] = 0.3 * g.standard_normal(y.shape[0])
    if n_y > 8:
        y[:, 8:] = 0.05 * g.standard_normal((y.shape[0], n_y - 8))
    rows = list(y)  # the views made here, not in the timed loops
    return [rows[k % len(rows)] for k in range(calls)]


def run_stepper_bench(
    calls: int = 200_000, repeats: int = _REPEATS, cases: Sequence[str] = STEPPER_CASES
) -> dict[str, Any]:
    """Per-call latency of :class:`dqhybrid.control.Stepper` against a bare call of its compiled kernels.

    For each case (:data:`STEPPER_CASES`), after an untimed warm-up (the kernels compile or load
    from numba's cache), ``repeats`` alternated timed loops of ``calls`` calls each, on the same
    measurements at ``t_k = k T`` (``T`` = 1 ms), the best of each kept:

    * ``stepper``: ``stepper(t, y)`` (compiled path: checks, reference sample, update, output);
    * ``bare_kernel``: the cheapest Python-level call of the same compiled kernels: the
      reference's ``sample`` kernel (when the case has a reference) and the law's ``update`` and
      ``output`` dispatchers called directly with preallocated arrays (the memory buffers swapped,
      not copied; no checks, no first-call ``init``);
    * ``numpy``: the law's numpy methods ``update`` and ``output`` by hand (``calls // 50`` calls).

    Returns
    -------
    dict
        ``{"cases": {name: {"stepper_us", "bare_kernel_us", "ratio", "numpy_us", "repeats_us":
        {"stepper": [...], "bare_kernel": [...], "numpy": [...]}, "case"}}, "calls", "period",
        "bare_kernel", "goal", "machine"}``; ``ratio`` is ``stepper_us / bare_kernel_us``.
    """
    from dqhybrid.control import Stepper
    from dqhybrid.control.stepper import _compile_kernel
    from dqhybrid.params import kernel_parameters

    if calls < 1 or repeats < 1:
        raise ValueError(f"Expected calls >= 1 and repeats >= 1, got {calls!r} and {repeats!r}")
    clock = time.perf_counter
    ts = [k * _PERIOD for k in range(calls)]
    out: dict[str, Any] = {}
    for name in cases:
        law, ref, what = _stepper_case(name)
        stepper = Stepper(law, period=_PERIOD, reference=ref)
        ys = _measurements(stepper.n_y, calls)
        # the bare kernels: the very dispatchers the stepper's entry calls
        upd = _compile_kernel(law.kernels["update"], "controller", "update")
        outk = _compile_kernel(law.kernels["output"], "controller", "output")
        sample = None if ref is None else _compile_kernel(ref.kernels["sample"], "reference", "sample")
        cprm = kernel_parameters(law)
        rprm = kernel_parameters(ref) if ref is not None else np.zeros(0)
        r = np.zeros(20)
        r[0] = 1.0
        u = np.zeros(law.n_output)
        m, mn = np.ones(law.n_memory), np.ones(law.n_memory)
        n_np = max(1, calls // 50)

        def run_stepper() -> float:
            stepper.reset()
            t0 = clock()
            for t, y in zip(ts, ys):
                stepper(t, y)
            return clock() - t0

        def run_bare() -> float:
            a, b = m, mn
            t0 = clock()
            if sample is None:
                for t, y in zip(ts, ys):
                    upd(t, y, a, r, cprm, b)
                    outk(t, y, b, r, cprm, u)
                    a, b = b, a
            else:
                for t, y in zip(ts, ys):
                    sample(t, rprm, r)
                    upd(t, y, a, r, cprm, b)
                    outk(t, y, b, r, cprm, u)
                    a, b = b, a
            return clock() - t0

        def run_numpy() -> float:
            mm = law.initial_memory(0.0, ys[0], None)
            t0 = clock()
            for t, y in zip(ts[:n_np], ys[:n_np]):
                sref = None if ref is None else ref.sample(t)
                mm = law.update(t, y, mm, sref)
                law.output(t, y, mm, sref)
            return clock() - t0

        run_stepper()  # warm-up: caches, branch predictors; not timed
        run_bare()
        times: dict[str, list[float]] = {"stepper": [], "bare_kernel": [], "numpy": []}
        for _ in range(repeats):  # alternated, so that a slow spell of the host hits both
            times["stepper"].append(1e6 * run_stepper() / calls)
            times["bare_kernel"].append(1e6 * run_bare() / calls)
            times["numpy"].append(1e6 * run_numpy() / n_np)
        best = {k: min(v) for k, v in times.items()}
        out[name] = {
            "stepper_us": best["stepper"],
            "bare_kernel_us": best["bare_kernel"],
            "ratio": best["stepper"] / best["bare_kernel"],
            "numpy_us": best["numpy"],
            "compiled": stepper.compiled,
            "repeats_us": times,
            "case": what,
        }
    return {
        "cases": out,
        "calls": calls,
        "period": _PERIOD,
        "bare_kernel": "the reference's sample kernel (if any) and the law's update and output kernels, "
        "their numba dispatchers called from Python with preallocated arrays",
        "goal": {"stepper_us": 5.0, "ratio": 2.0},
        "machine": machine(),
    }


def format_stepper_table(result: Mapping[str, Any]) -> str:
    """The table of :func:`run_stepper_bench`'s result: us per call of the stepper, the bare kernels, numpy."""
    lines = [f"{'stepper (one call)':<22} {'stepper us':>11} {'bare kernel us':>15} {'ratio':>6} {'numpy us':>9}"]
    for name, r in result["cases"].items():
        lines.append(
            f"{name:<22} {r['stepper_us']:>11.2f} {r['bare_kernel_us']:>15.2f} {r['ratio']:>6.2f} {r['numpy_us']:>9.1f}"
        )
    return "\n".join(lines)
