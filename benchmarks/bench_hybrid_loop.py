"""Benchmark of issue 3: the 60 s noise-free hybrid rigid-body loop, and batched throughput.

Reports, in one process:

- dqhybrid's event-located hybrid solver (DOP853 + projection) on the paper's
  closed loop with constant ``h``: error of ``eta`` against the closed form
  ``tanh(k1 h t / 2 + atanh(eta0))``, constraint drift, wall time;
- ``scipy.integrate.solve_ivp`` run directly on the same 8-dimensional ODE at
  ``rtol=1e-10`` (the baseline), same measurements;
- the exact-step sampled loop (``q exp(w T / 2)``) for the same horizon;
- batched sampled-data throughput (trajectory-steps per second) for
  ``N = 1e4`` noisy trajectories with the numpy path.

Run: ``python benchmarks/bench_hybrid_loop.py [--json FILE] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from dqhybrid import algebra as A
from dqhybrid.control import EtaGaussian, HybridHysteresis
from dqhybrid.hybrid import simulate as hybrid_simulate
from dqhybrid.systems import RigidBodyKinematics, closed_loop_system, simulate

K1 = K2 = 1.0
DELTA = 0.3
ETA0 = 0.2
HORIZON = 60.0


def _x0():
    r = A.quat_from_axis_angle([1.0, -2.0, 0.5], 2 * np.arccos(ETA0))
    return A.from_rotation_translation(r, [1.0, -0.5, 2.0], frame="body")


def _errors(t, x):
    exact = np.tanh(0.5 * K1 * t + np.arctanh(ETA0))
    r, d = x[:, :4], x[:, 4:8]
    drift = max(np.max(np.abs(np.sum(r * r, 1) - 1)), np.max(np.abs(np.sum(r * d, 1))))
    return float(np.max(np.abs(x[:, 0] - exact))), float(drift)


def _best_time(fn, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the results to this JSON file")
    parser.add_argument("--quick", action="store_true", help="smaller batch for the throughput part")
    args = parser.parse_args(argv)
    c = HybridHysteresis(K1, K2, DELTA)
    x0 = _x0()
    body = RigidBodyKinematics()
    system = closed_loop_system(body, c)
    s0 = np.concatenate([x0, [1.0]])  # h0 = 1

    t_ours, arc = _best_time(lambda: hybrid_simulate(system, s0, (0.0, HORIZON), (0, 10), rtol=1e-10, atol=1e-12), 3)
    e_ours, d_ours = _errors(arc.t, arc.x)

    H = A.hamiplus8

    def rhs(t, x):
        w = c.twist(x, 1.0)
        return 0.5 * (H(x) @ w)

    t_ivp, sol = _best_time(lambda: solve_ivp(rhs, (0.0, HORIZON), x0, method="DOP853", rtol=1e-10, atol=1e-12), 3)
    e_ivp, d_ivp = _errors(sol.t, sol.y.T)

    t_samp, tr = _best_time(lambda: simulate(body, c, x0, HORIZON, period=1e-3, memory0=1.0, backend="numpy"), 1)
    e_samp, d_samp = _errors(tr.t, tr.x)

    n = 1000 if args.quick else 10_000
    steps = 100 if args.quick else 600
    t_batch, _ = _best_time(
        lambda: simulate(
            body,
            c,
            np.broadcast_to(x0, (n, 8)),
            steps * 0.01,
            period=0.01,
            measurement=EtaGaussian(0.1),
            seed=0,
            save="summary",
            backend="numpy",
        ),
        1,
    )
    out = {
        "hybrid_solver": {"eta_error": e_ours, "drift": d_ours, "wall_s": t_ours, "points": int(arc.t.size)},
        "solve_ivp_rtol_1e-10": {"eta_error": e_ivp, "drift": d_ivp, "wall_s": t_ivp, "points": int(sol.t.size)},
        "sampled_exact_step_T_1e-3": {"eta_error_vs_continuous": e_samp, "drift": d_samp, "wall_s": t_samp},
        "cost_ratio_solver_over_solve_ivp": t_ours / t_ivp,
        "batched_numpy_traj_steps_per_s": n * steps / t_batch,
        "batch": {"N": n, "steps": steps},
    }
    print(f"{'method':34s} {'eta error':>10s} {'drift':>10s} {'wall s':>8s}")
    for key in ("hybrid_solver", "solve_ivp_rtol_1e-10"):
        r = out[key]
        print(f"{key:34s} {r['eta_error']:10.2e} {r['drift']:10.2e} {r['wall_s']:8.3f}")
    r = out["sampled_exact_step_T_1e-3"]
    print(
        f"{'sampled exact step, T = 1e-3':34s} {r['eta_error_vs_continuous']:10.2e} {r['drift']:10.2e} {r['wall_s']:8.3f}"
    )
    print(f"cost ratio (hybrid solver / solve_ivp): {out['cost_ratio_solver_over_solve_ivp']:.2f}")
    print(f"batched sampled-data throughput (numpy, N={n}): {out['batched_numpy_traj_steps_per_s']:.3g} traj-steps/s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
