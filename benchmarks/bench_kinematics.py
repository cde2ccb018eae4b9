"""Benchmark: batched Comau SMART SiX ``fkm`` + ``pose_jacobian`` against DQ Robotics.

Times, in one run on the same machine:

- dqhybrid, ``fkm(theta)`` then ``pose_jacobian(theta)`` on a batch of
  ``--batch`` configurations (default 1e5), and the single-pass
  ``fkm_and_pose_jacobian``; both with numba's full thread pool and with one
  thread;
- dqrobotics (if installed), ``fkm(q)`` then ``pose_jacobian(q)`` for one
  configuration at a time on ``--oracle-configs`` configurations (default 2000),
  scaled per configuration;

and prints per-configuration times and the ratios (goal: >= 20x). Each timing
is the best of ``--repeats`` runs after a warm-up call (numba compiles, or loads
its cache, on the first call). ``--json FILE`` writes the numbers.

Run:  python benchmarks/bench_kinematics.py [--json results/bench_kinematics.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numba
import numpy as np

from dqhybrid.robots import comau_smart_six


def _best_of(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=100_000, help="configurations per batched call")
    parser.add_argument("--oracle-configs", type=int, default=2000, help="configurations timed in dqrobotics")
    parser.add_argument("--repeats", type=int, default=5, help="timings per measurement (best is kept)")
    parser.add_argument("--seed", type=int, default=2017)
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    args = parser.parse_args(argv)

    robot = comau_smart_six()
    rng = np.random.default_rng(args.seed)
    theta = rng.uniform(-np.pi, np.pi, (args.batch, robot.n_joints))

    robot.fkm(theta[:8])
    robot.fkm_and_pose_jacobian(theta[:8])
    robot.fkm(theta)  # warm-up (compilation / cache load, parallel path)
    robot.fkm_and_pose_jacobian(theta)

    results = {
        "robot": robot.name,
        "batch": args.batch,
        "oracle_configs": args.oracle_configs,
        "numba_threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "numba": numba.__version__,
    }

    def separate():
        robot.fkm(theta)
        robot.pose_jacobian(theta)

    def combined():
        robot.fkm_and_pose_jacobian(theta)

    n_threads = numba.get_num_threads()
    for label, threads in (("all_threads", n_threads), ("one_thread", 1)):
        numba.set_num_threads(threads)
        try:
            results[f"dqhybrid_separate_{label}_us"] = _best_of(separate, args.repeats) / args.batch * 1e6
            results[f"dqhybrid_combined_{label}_us"] = _best_of(combined, args.repeats) / args.batch * 1e6
        finally:
            numba.set_num_threads(n_threads)

    try:
        from dqrobotics import DQ
        from dqrobotics.robot_modeling import DQ_SerialManipulatorMDH
    except ImportError:
        results["dqrobotics_us"] = None
        print("dqrobotics is not installed: timing dqhybrid only")
    else:
        oracle = DQ_SerialManipulatorMDH(robot.dh_table)
        oracle.set_effector(DQ(robot.effector.tolist()))
        qs = [np.array(q) for q in theta[: args.oracle_configs]]

        def one_at_a_time():
            for q in qs:
                oracle.fkm(q)
                oracle.pose_jacobian(q)

        one_at_a_time()
        results["dqrobotics_us"] = _best_of(one_at_a_time, args.repeats) / len(qs) * 1e6
        results["dqrobotics_version"] = _dqrobotics_version()

    print(f"{robot.name}: {args.batch} configurations per batched call, numba threads = {n_threads}")
    ref = results["dqrobotics_us"]
    if ref is not None:
        print(f"  dqrobotics fkm + pose_jacobian, one configuration per call : {ref:8.3f} us / configuration")
    for key in (
        "dqhybrid_separate_all_threads_us",
        "dqhybrid_combined_all_threads_us",
        "dqhybrid_separate_one_thread_us",
        "dqhybrid_combined_one_thread_us",
    ):
        value = results[key]
        ratio = ref / value if ref is not None else None
        if ratio is not None:
            results[key.replace("_us", "_ratio")] = ratio
        label = key.removeprefix("dqhybrid_").removesuffix("_us").replace("_", " ")
        tail = f"   ratio {ratio:6.1f}x" if ratio is not None else ""
        print(f"  dqhybrid {label:<26}: {value:8.3f} us / configuration{tail}")
    if ref is not None:
        # The headline: one batched call giving both (what a controller uses).
        goal = results["dqhybrid_combined_all_threads_ratio"] >= 20.0
        results["goal_20x_met"] = bool(goal)
        print(f"  goal >= 20x (batched fkm_and_pose_jacobian, all threads): {'met' if goal else 'NOT met'}")

    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)
        print(f"wrote {args.json}")
    return results


def _dqrobotics_version():
    try:
        from importlib.metadata import version

        return version("dqrobotics")
    except Exception:  # pragma: no cover - metadata missing in odd installs
        return None


if __name__ == "__main__":
    main()
