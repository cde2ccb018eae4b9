"""Helpers shared by several test modules (on the test path: ``pythonpath = ["tests"]`` in pyproject.toml)."""

from __future__ import annotations

import numpy as np


def numpy_batch(
    controller,
    x0,
    horizon,
    period,
    *,
    measurement=None,
    seed=0,
    trial_ids=None,
    h0=None,
    summaries_only=False,
    noise_source="pcg64",
    angle_tol=1e-2,
    translation_tol=1e-2,
    chunk_steps=None,
):
    """The numpy reference path, ``simulate(..., backend="numpy")``, for a batch of trials from ``x0``.

    Returns the summary (``summaries_only``) or ``(trajectory, summary)`` with the trajectory's ``t``,
    ``x``, ``j`` (switches so far), ``memory`` (its one component), ``y`` and ``twist``. ``chunk_steps``
    is accepted and ignored (the numpy path's results do not depend on chunks).
    """
    from types import SimpleNamespace

    from dqhybrid.systems import RigidBodyKinematics, simulate

    x0 = np.asarray(x0, dtype=np.float64)
    ids = np.arange(x0.shape[0] if x0.ndim == 2 else 1) if trial_ids is None else np.asarray(trial_ids)
    sol = simulate(
        RigidBodyKinematics(),
        controller,
        np.broadcast_to(x0, (ids.size, 8)),
        horizon,
        period=period,
        measurement=measurement,
        seed=seed,
        trial_ids=ids,
        memory0=h0,
        noise_source=noise_source,
        angle_tol=angle_tol,
        translation_tol=translation_tol,
        backend="numpy",
        save="summary" if summaries_only else "all",
    )
    if summaries_only:
        return sol.summary
    traj = SimpleNamespace(t=sol.t, x=sol.x, j=sol.switches, memory=sol.memory[..., 0], y=sol.y, twist=sol.u)
    return traj, sol.summary


def simulate_sampled(controller, x0, horizon, period, *, measurement=None, h0=None, seed=None, trial=0):
    """One rigid-body trajectory on the numpy backend, with the memory's one component as ``memory`` and the
    output as ``twist`` (the layout the control tests read)."""
    from types import SimpleNamespace

    from dqhybrid.systems import RigidBodyKinematics, simulate

    sol = simulate(
        RigidBodyKinematics(),
        controller,
        x0,
        horizon,
        period=period,
        measurement=measurement,
        seed=seed,
        trial_ids=trial,
        memory0=h0,
        backend="numpy",
    )
    return SimpleNamespace(
        t=sol.t,
        x=sol.x,
        memory=sol.memory[:, 0],
        twist=sol.u,
        y=sol.y,
        period=sol.period,
        n_switches=int(sol.n_switches),
        solution=sol,
    )


def small_scenario(horizon: float = 2.0) -> str:
    """A small scenario file's text: the hybrid law on the kinematic body under eta noise (period 0.05 s)."""
    return f"""[scenario]
name = "small"
horizon = {horizon!r}
seed = 3

[plant]
kind = "rigid_body"
initial_pose = [0.001, 0.78, 0.57, 0.28, -1.28, 1.50, -2.44, 0.77]
project_initial_pose = true

[controller]
kind = "hybrid"
k1 = 2.0
k2 = 2.0
delta = 0.3

[sampling]
period = 0.05

[noise]
kind = "eta_gaussian"
std = 0.1
"""


#: A small sweep file of the kinematic body (hybrid law, 2 x 2 cells of delta x eta noise, 6 trials each).
SMALL_SWEEP = """\
seed = 7
trials = 6
chunk_trials = 4
chattering_threshold = 2

[base]
controller = { kind = "hybrid", k1 = 1.0, k2 = 1.0, delta = 0.3 }
noise = { kind = "eta_gaussian", std = 0.1 }
period = 0.02
horizon = 0.4
initial = { kind = "uniform_random", translation_scale = 0.5 }

[grid]
"controller.delta" = [0.1, 0.4]
"noise.std" = [0.0, 0.3]
"""
