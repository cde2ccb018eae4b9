"""What the benchmarks share: their sizes, the kinematic and dynamic cases, the repeats, the machine.

:data:`SIZES` gives each measurement's ``(trajectories, steps)``, full and quick (the meaning
of each block's entry is written under it); every compiled measurement is timed
``_REPEATS`` times and the best kept (other processes and the host can only slow a run
down), every run kept in the JSON; :func:`machine` says what ran them (with the load
average). No plotting here. See ``docs/conventions.md``.
"""

from __future__ import annotations

import os
import platform
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from dqhybrid.control import HybridHysteresis

__all__ = ["SIZES", "machine"]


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
#: ``sizes["stepper"] = (1, calls)``: calls of each timed loop of
#: :func:`~dqhybrid.montecarlo.bench.stepper.run_stepper_bench`.

_PERIOD = 1e-3
_STD = 0.1
_DYN_STD = (0.05, 0.01, 0.01)  # eta, body angular velocity (rad/s), body velocity (m/s)


def _controller() -> HybridHysteresis:
    from dqhybrid.control import HybridHysteresis

    return HybridHysteresis(k1=1.0, k2=1.0, delta=0.3)


def _x0(n: int, seed: int = 1) -> NDArray[np.float64]:
    from dqhybrid.algebra import from_rotation_translation

    g = np.random.default_rng(seed)
    q = g.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return from_rotation_translation(q, g.uniform(-1, 1, (n, 3)))


def _dynamics_case() -> tuple[Any, Any, Any]:
    """The plant, the law and the noisy measurement (Filipe-Tsiotras's spacecraft, the reproduction's gains)."""
    from dqhybrid.control import EtaGaussian, HybridPoseWrench
    from dqhybrid.control.noise import Sensors, TwistGaussian
    from dqhybrid.systems import RigidBodyDynamics

    plant = RigidBodyDynamics(mass=100.0, inertia=((22.0, 0.2, 0.5), (0.2, 20.0, 0.4), (0.5, 0.4, 23.0)))
    law = HybridPoseWrench(c=4.75, k_p=1.75, k_omega=15.0, k_v=17.5, delta=0.4)
    return plant, law, Sensors(EtaGaussian(_DYN_STD[0]), TwistGaussian(_DYN_STD[1], _DYN_STD[2]))


#: Timed runs of each compiled measurement; the best is reported (other
#: processes and the host can only slow a run down), all are kept in the JSON.
_REPEATS = 3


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
