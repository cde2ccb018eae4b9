"""A law on a robot: the per-call latency of :class:`dqhybrid.control.Stepper` (the ``stepper`` block).

``u = stepper(t, y)`` (the compiled path) against the *bare kernel call*, the cheapest
Python-level call of the same compiled kernels: the reference's ``sample`` (when there is a
reference) and the law's ``update`` and ``output`` dispatchers called directly with
preallocated arrays, in the same loop over the same measurements; and the by-hand numpy methods
(``update`` and ``output``) for scale. See ``docs/realtime.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.montecarlo.bench.common import _PERIOD, _REPEATS, _controller, _dynamics_case, _x0, machine

__all__ = ["STEPPER_CASES", "run_stepper_bench", "format_stepper_table"]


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
