"""Compile the manipulator kernels in a second process while the first compiles the Monte Carlo kernel.

Both are numba functions cached on disk; on a fresh install the first
``dqhybrid reproduce`` would compile them one after the other on one core.
Compiling the robot kernels in a spawned child process uses the second core,
and the main process then loads them from the on-disk cache. Purely a speed
measure: if the child fails or is slow, the main process compiles as usual.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from multiprocessing.process import BaseProcess

import numpy as np

__all__ = ["start_robot_warmup"]


def _warm_robots(names: tuple[str, ...]) -> None:  # pragma: no cover - runs in a child process
    # Import the Monte Carlo kernel first, as the main process has: numba keys
    # its disk cache by the code generator's state, which that import touches.
    import dqhybrid.montecarlo.kernel  # noqa: F401
    from dqhybrid import robots

    for name in names:
        robot = getattr(robots, name)()
        theta = np.zeros(robot.n_joints)
        # The call signatures used by simulate_manipulator and the figures.
        robot.fkm_and_pose_jacobian(theta)
        robot.fkm(theta)
        robot.fkm(np.zeros((3, robot.n_joints)))
        robot.pose_jacobian(theta)
        robot.chain_poses(theta)
        robot.chain_poses(np.zeros((3, robot.n_joints)))


def start_robot_warmup(names: Sequence[str] = ("comau_smart_six",)) -> BaseProcess | None:
    """Start compiling the kernels of the robots ``names`` in a daemon child process; returns it (or None).

    Parameters
    ----------
    names : sequence of str
        Robot models by their name in :mod:`dqhybrid.robots` (a scenario's ``plant.robot``).
    """
    try:
        proc = multiprocessing.get_context("spawn").Process(target=_warm_robots, args=(tuple(names),), daemon=True)
        proc.start()
    except OSError:  # no processes available: the main process compiles on first use
        return None
    return proc
