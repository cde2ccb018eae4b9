"""The dynamic level: throughput of the closed loop of a rigid body under a wrench (the ``dynamics`` block).

Filipe and Tsiotras's spacecraft, :class:`~dqhybrid.systems.RigidBodyDynamics` with one
CF4 step per sample, under :class:`~dqhybrid.control.HybridPoseWrench`:

* ``dynamics``: :func:`dqhybrid.systems.simulate` on the compiled backend
  (its packed fast loop, all CPUs, ``noise_source="counter"``) with Gaussian
  noise on the measured ``eta`` and on the measured body twist, the headline
  ``dynamics_traj_steps_per_s``;
* ``dynamics_physics``: the same without noise (the plant and the law only);
* ``dynamics_pcg64``: the same noise drawn per trial by numpy's PCG64;
* ``dynamics_numpy``: the noisy case on the numpy backend.

Also ``benchmarks/bench_dynamics.py``. See ``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from dqhybrid.montecarlo.bench.common import _DYN_STD, _PERIOD, _REPEATS, SIZES, _dynamics_case, _x0

__all__ = ["DYNAMICS", "run_dynamics_bench", "format_dynamics_table"]


#: The dynamic-level measurements (the result's ``dynamics`` block).
DYNAMICS = ("dynamics", "dynamics_physics", "dynamics_pcg64", "dynamics_numpy")


def _bench_dynamics(n: int, steps: int, name: str, runs: list[float] | None = None) -> float:
    from dqhybrid.control.noise import NoNoise
    from dqhybrid.systems import SaveAt, simulate

    plant, law, meas = _dynamics_case()
    if name == "dynamics_physics":
        meas = NoNoise()
    g = np.random.default_rng(2)
    x0 = np.concatenate([_x0(n), 0.1 * g.standard_normal((n, 6))], axis=-1)
    kw: dict[str, Any] = dict(period=_PERIOD, measurement=meas, seed=0, saveat=SaveAt(save="summary"))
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
