"""The kinematic level: throughput of the sampled-data loop and its baselines (``dqhybrid bench``'s top block).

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

The baselines run on fewer trajectories and steps (their throughput does not
depend on the horizon). See ``docs/conventions.md``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from dqhybrid.montecarlo.bench.common import _PERIOD, _REPEATS, _STD, SIZES, _controller, _x0

__all__ = ["run_kinematic_bench"]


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
    from dqhybrid.systems import RigidBodyKinematics, SaveAt, simulate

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
        saveat=SaveAt(save="summary"),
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


def run_kinematic_bench(
    quick: bool = False,
    sizes: Mapping[str, tuple[int, int]] | None = None,
    progress: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """The kinematic-level measurements: ``kernel`` (required), ``kernel_pcg64``, ``numpy``,
    ``dqrobotics_loop`` (when dqrobotics is importable) and ``solve_ivp_restart``, in that order.

    Returns ``baselines`` (name -> traj-steps/s, including kernel and numpy), ``ratios`` (kernel
    over each other entry), ``sizes`` (name -> [trajectories, steps]), ``repeats`` (name ->
    traj-steps/s of every timed run of the compiled paths; the best is the one reported) and
    ``case``; :func:`~dqhybrid.montecarlo.bench.run_bench` puts them at the top of its result.
    """
    sizes = dict(SIZES["quick" if quick else "full"] if sizes is None else sizes)
    missing = [name for name in ("kernel", "numpy", "solve_ivp_restart") if name not in sizes]
    if missing:
        raise ValueError(
            f"Expected sizes for {missing} (and any of 'kernel_pcg64', 'dqrobotics_loop'), got {sorted(sizes)}"
        )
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
    return {
        "baselines": results,
        "ratios": {f"kernel/{name}": k / v for name, v in results.items() if name != "kernel"},
        "sizes": {name: list(sizes[name]) for name in results},
        "repeats": {name: v for name, v in runs.items() if v},
        "case": {
            "law": "hybrid (k1 = k2 = 1, delta = 0.3)",
            "noise": f"eta_gaussian std={_STD}",
            "kernel_noise_source": "counter",
            "kernel_pcg64_noise_source": "pcg64",
            "period": _PERIOD,
            "quick": bool(quick),
        },
    }
