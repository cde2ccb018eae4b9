"""One trajectory, one ``simulate`` call: steps per second of the compiled backend, and its first call.

The setup of issue 11: the paper's hybrid law (k1 = k2 = 1, delta = 0.3) on the kinematic rigid
body, eta-Gaussian noise (std 0.1) at every sample, T = 1e-3 s, 60 s (6e4 samples), every sample
saved. Reported in the same run:

* ``compiled``: steps/s of ``simulate(..., backend="auto")`` (it picks the compiled backend), best
  of ``--repeats`` calls after a warm-up;
* ``numpy``: steps/s of the numpy backend on a tenth of the horizon (its cost per step does not
  depend on the horizon); the ratio compiled / numpy;
* the first call's wall time in a fresh process, with an empty numba cache (``cold``: everything
  compiles) and again with that cache filled (``warm cache``: the compiled code is loaded).

Speeds are ratios against a baseline of the same run; no test asserts a time. Usage::

    python benchmarks/bench_single_trajectory.py [--repeats 5] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HORIZON, PERIOD = 60.0, 1e-3

FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.systems import RigidBodyKinematics, simulate
t1 = time.perf_counter()
sol = simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.array({x0}), {horizon}, period={period},
               measurement=EtaGaussian(0.1), seed=1)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, sol.backend)
"""


def _setup():
    from dqhybrid.algebra import normalize
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.systems import RigidBodyKinematics

    x0 = normalize(np.array([0.001, 0.72, 0.06, 0.69, -55.15, -2.52, 36.71, -0.59]))
    return RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), EtaGaussian(0.1), x0


def _steps_per_s(backend, horizon, repeats):
    from dqhybrid.systems import simulate

    plant, law, noise, x0 = _setup()
    simulate(plant, law, x0, 0.1, period=PERIOD, measurement=noise, seed=1, backend=backend)  # warm-up
    best, sol = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        sol = simulate(plant, law, x0, horizon, period=PERIOD, measurement=noise, seed=1, backend=backend)
        best = min(best, time.perf_counter() - t)
    return round(horizon / PERIOD) / best, sol


def _first_call(cache_dir):
    _, _, _, x0 = _setup()
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    code = FIRST_CALL.format(x0=x0.tolist(), horizon=HORIZON, period=PERIOD)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    imp, call, backend = out.stdout.split()
    return {"import_s": float(imp), "first_call_s": float(call), "backend": backend}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", help="write the results to this JSON file")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as cache:
        cold = _first_call(cache)
        warm = _first_call(cache)
    compiled, sol = _steps_per_s("auto", HORIZON, args.repeats)
    numpy_rate, _ = _steps_per_s("numpy", HORIZON / 10, max(1, args.repeats // 2))
    out = {
        "setup": {
            "law": "HybridHysteresis(1, 1, 0.3)",
            "noise": "EtaGaussian(0.1)",
            "period_s": PERIOD,
            "horizon_s": HORIZON,
            "samples": round(HORIZON / PERIOD),
        },
        "backend": sol.backend,
        "compiled_steps_per_s": compiled,
        "numpy_steps_per_s": numpy_rate,
        "compiled_over_numpy": compiled / numpy_rate,
        "first_call_cold_cache": cold,
        "first_call_warm_cache": warm,
        "load_average": list(os.getloadavg()),
    }
    print(f"one trajectory, {out['setup']['samples']} samples (T = {PERIOD:g} s), hybrid law, eta-Gaussian noise")
    print(f"  compiled ({sol.backend}) {compiled:10.3g} steps/s")
    print(f"  numpy            {numpy_rate:10.3g} steps/s   compiled / numpy = {compiled / numpy_rate:.0f}")
    print(f"  first call, empty numba cache: {cold['first_call_s']:.2f} s (+ import {cold['import_s']:.2f} s)")
    print(f"  first call, cache filled:      {warm['first_call_s']:.2f} s (+ import {warm['import_s']:.2f} s)")
    print(f"  load average {out['load_average']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return out


if __name__ == "__main__":
    main()
