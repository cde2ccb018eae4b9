r"""Run one :class:`~dqhybrid.experiments.scenario.Scenario` and write its results.

:func:`run_scenario` simulates the scenario (the sampled-data loop with the
exact Lie-group step, or the event-located continuous-time solver, or the
manipulator loop) and returns a :class:`RunResult`; :func:`write_run` writes

* ``trajectory.npz``: ``t (N,)``, ``j (N,)`` (switches so far), ``x (N, 8)``
  (true pose error, ``[w,x,y,z,w',x',y',z']``), ``h (N,)`` (controller memory
  in force after the update at ``t``), ``eta_measured (N,)`` (NaN at the final
  instant of a sampled run, where nothing is measured), ``twist (N, 6)``
  (``[w_r, w_d]`` applied from ``t`` on; NaN at the final instant); for a
  manipulator also ``theta (N, n)`` joint angles (rad), ``x_m (N, 8)`` the
  end-effector pose and ``x_d (8,)``;
* ``metrics.json``: :func:`dqhybrid.analysis.metrics` of the run;
* ``manifest.json``: resolved configuration, seed, package versions, git
  revision (when available) and platform.

Figures are drawn by the plots layer (a callback passed to :func:`write_run`),
since nothing below ``plots`` imports matplotlib. See ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dqhybrid.experiments.output import write_json
from dqhybrid.experiments.scenario import Scenario

__all__ = ["RunResult", "MissingComponentError", "run_scenario", "write_run", "manifest",
           "build_controller", "build_measurement"]


class MissingComponentError(RuntimeError):
    """A part of the library a scenario needs is not available in this build."""


@dataclass(frozen=True)
class RunResult:
    """One simulated scenario.

    Attributes
    ----------
    scenario : Scenario
    arrays : dict of str -> ndarray
        What ``trajectory.npz`` holds (see the module docstring).
    metrics : dict
        JSON-ready metrics of the run.
    info : dict
        Extra facts (initial joints used, inverse-kinematics residual, ...).
    """

    scenario: Scenario
    arrays: dict
    metrics: dict
    info: dict = field(default_factory=dict)


def build_controller(scenario: Scenario):
    """The controller object of a scenario."""
    return scenario.controller.build()


def build_measurement(scenario: Scenario):
    """The measurement model of a scenario."""
    return scenario.noise.build()


def _metrics(t, x, memory, twist):
    try:
        from dqhybrid.analysis import metrics
    except ImportError as exc:  # pragma: no cover - analysis ships with the package
        raise MissingComponentError(f"dqhybrid.analysis.metrics is not available ({exc})") from None
    return metrics(t, x, memory, twist)


def _pad(a, fill=np.nan):
    """Append one row of ``fill`` so a per-sample array ``(K, ...)`` lines up with ``t (K+1,)``."""
    return np.concatenate([a, np.full((1,) + a.shape[1:], fill)], axis=0)


def _run_rigid_sampled(scn, controller, measurement, seed):
    from dqhybrid.hybrid.sampled import simulate_sampled
    from dqhybrid.streams import trial_rng

    x0 = np.array(scn.plant.initial_pose)
    rng = trial_rng(seed, 0)
    tr = simulate_sampled(controller, x0, scn.horizon, scn.sampling.period, measurement=measurement,
                          rng=rng, h0=scn.controller.h0)
    arrays = {
        "t": np.asarray(tr.t), "j": np.asarray(tr.j), "x": np.asarray(tr.x),
        "h": np.asarray(tr.memory), "eta_measured": _pad(np.asarray(tr.y)[:, 0]),
        "twist": _pad(np.asarray(tr.twist)), "measured": _pad(np.asarray(tr.y)),
    }
    m = _metrics(tr.t, tr.x, tr.memory, tr.twist)
    return arrays, m, {"trial": 0}


def _run_rigid_continuous(scn, controller, measurement):
    from dqhybrid.control.closed_loop import closed_loop_system, initial_state
    from dqhybrid.hybrid import simulate

    system = closed_loop_system(controller, measurement)
    s0 = initial_state(controller, np.array(scn.plant.initial_pose), scn.controller.h0, measurement)
    arc = simulate(system, s0, (0.0, scn.horizon), (0, 100_000), max_step=scn.sampling.period)
    t = np.asarray(arc.t)
    x = np.asarray(arc.x)[:, :8]
    h = np.asarray(arc.x)[:, 8]
    y = np.stack([measurement.measure(ti, xi)[0] for ti, xi in zip(t, x)])
    w = np.stack([controller.twist(yi, hi)[[1, 2, 3, 5, 6, 7]] for yi, hi in zip(y, h)])
    arrays = {"t": t, "j": np.asarray(arc.j), "x": x, "h": h, "eta_measured": y[:, 0], "twist": w, "measured": y}
    # metrics integrate the twist over [t_k, t_k+1): drop the last sample's twist.
    m = _metrics(t, x, h, w[:-1])
    m["termination"] = str(arc.termination.name)
    return arrays, m, {"termination": arc.termination.name, "message": getattr(arc, "message", "")}


def _robot(name):
    try:
        from dqhybrid import robots
    except ImportError as exc:  # pragma: no cover
        raise MissingComponentError(f"dqhybrid.robots is not available ({exc})") from None
    return getattr(robots, name)()


def inverse_kinematics(robot, pose, rng, *, starts=20, iters=200, tol=1e-10):
    """Joint angles ``(n,)`` whose ``fkm`` is ``pose`` (or ``-pose``: the same pose).

    Damped least squares on ``vec8(fkm(theta) - target)`` with the pose
    Jacobian, from several random starts (hand-written: a dozen lines, and
    scipy's generic least squares would need the same Jacobian plumbing).
    Returns ``(theta, residual)``.
    """
    pose = np.asarray(pose, dtype=np.float64)
    best = (None, np.inf)
    n = robot.n_joints
    for _ in range(starts):
        theta = rng.uniform(-np.pi, np.pi, n)
        x = robot.fkm(theta)
        target = pose if np.dot(x, pose) >= 0 else -pose
        for _ in range(iters):
            x, J = robot.fkm_and_pose_jacobian(theta)
            e = target - x
            if np.linalg.norm(e) < tol:
                break
            lam = 1e-6 + 1e-3 * min(1.0, float(np.linalg.norm(e)))
            theta = theta + J.T @ np.linalg.solve(J @ J.T + lam * np.eye(8), e)
        res = min(np.linalg.norm(robot.fkm(theta) - pose), np.linalg.norm(robot.fkm(theta) + pose))
        if res < best[1]:
            best = (np.array(theta), float(res))
        if res < 1e-8:
            break
    return best


def _run_manipulator(scn, controller, measurement, seed):
    from dqhybrid.algebra import conj, mul
    from dqhybrid.streams import trial_rng

    try:
        from dqhybrid.robots.control import simulate_manipulator
    except ImportError as exc:
        raise MissingComponentError(
            f"dqhybrid.robots.control.simulate_manipulator is not available ({exc})"
        ) from None
    robot = _robot(scn.plant.robot)
    setup_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**31,)))
    info = {}
    p = scn.plant
    if isinstance(p.initial_joints, tuple):
        theta0 = np.array(p.initial_joints)
    elif p.initial_joints == "random":
        theta0 = setup_rng.uniform(-np.pi, np.pi, robot.n_joints)
    else:
        theta0, res = inverse_kinematics(robot, np.array(p.initial_pose), setup_rng)
        info["inverse_kinematics_residual"] = res
    x_m0 = robot.fkm(theta0)
    if p.desired_pose == "negated_initial":
        # x_d = -x_m(0): the same pose, the other sign (the paper's experiment 5). Exactly there
        # the error is -1 (mu = 0): the rigid-body laws' twists vanish (for the hybrid law with
        # h frozen at 1 an unstable equilibrium), while DQ Robotics' pseudoinverse law
        # J^+ K vec8(x_d - x) = -2 J^+ K vec8(x) moves. A positive offset angle turns x_d by
        # that angle about the end effector's x axis (the unstable equilibrium's variant).
        if p.desired_offset_angle == 0.0:
            x_d = -x_m0
        else:
            a = 0.5 * p.desired_offset_angle
            x_d = -mul(x_m0, np.array([np.cos(a), np.sin(a), 0, 0, 0, 0, 0, 0]))
    else:
        x_d = np.array(p.desired_pose)
    info["initial_joints"] = theta0.tolist()
    info["initial_error"] = mul(conj(x_d), x_m0).tolist()
    rng = trial_rng(seed, 0) if getattr(measurement, "n_normals", 0) else None
    out = simulate_manipulator(robot, controller, theta0, x_d, scn.horizon, scn.sampling.period,
                               measurement=measurement, rng=rng, h0=scn.controller.h0, damping=p.damping)
    t = np.asarray(out.t)
    x_e = np.asarray(out.x_e)
    memory = np.asarray(out.memory)
    twist = np.asarray(out.twist)
    if memory.shape[0] == t.shape[0]:
        sw = np.concatenate([[0], np.cumsum(memory[1:] != memory[:-1])])
    else:  # pragma: no cover - defensive against a (K,) memory
        memory = np.concatenate([memory[:1], memory])
        sw = np.concatenate([[0], np.cumsum(memory[1:] != memory[:-1])])
    y = getattr(out, "y", None)
    eta_meas = _pad(np.asarray(y)[:, 0]) if y is not None else np.full(t.shape, np.nan)
    theta = np.asarray(out.theta)
    arrays = {
        "t": t, "j": sw, "x": x_e, "h": memory, "eta_measured": eta_meas,
        "twist": _pad(twist) if twist.shape[0] == t.shape[0] - 1 else twist,
        "theta": theta, "x_m": np.asarray(out.x_m), "x_d": x_d,
    }
    m = _metrics(t, x_e, memory, twist[: t.shape[0] - 1])
    m["joint_travel"] = float(np.sum(np.abs(np.diff(theta, axis=0))))
    m["max_joint_excursion"] = float(np.max(np.abs(theta - theta[0])))
    # the end effector's own motion, from consecutive poses (not from the commanded twist)
    from dqhybrid.analysis.metrics import rotation_angle_error, translation_error

    x_m = np.asarray(out.x_m)
    rel = mul(conj(x_m[:-1]), x_m[1:])
    step = rotation_angle_error(rel)
    m["ee_rotation_travelled"] = float(np.sum(step))
    m["ee_max_step_rotation"] = float(np.max(step)) if step.size else 0.0
    m["ee_translation_travelled"] = float(np.sum(translation_error(rel)))
    return arrays, m, info


def run_scenario(scenario: Scenario, *, seed=None) -> RunResult:
    """Simulate ``scenario`` (``seed`` overrides ``scenario.seed``).

    Raises
    ------
    MissingComponentError
        If the scenario needs a part of the library this build lacks.
    """
    seed = scenario.seed if seed is None else int(seed)
    controller = build_controller(scenario)
    measurement = build_measurement(scenario)
    if scenario.plant.kind == "manipulator":
        arrays, m, info = _run_manipulator(scenario, controller, measurement, seed)
    elif scenario.sampling.mode == "continuous":
        arrays, m, info = _run_rigid_continuous(scenario, controller, measurement)
    else:
        arrays, m, info = _run_rigid_sampled(scenario, controller, measurement, seed)
    info["seed"] = seed
    return RunResult(scenario, arrays, m, info)


def _git_revision():
    try:
        root = Path(__file__).resolve().parents[3]
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else None
    except (OSError, subprocess.SubprocessError):
        return None


def _versions():
    out = {"python": sys.version.split()[0]}
    for name in ("dqhybrid", "numpy", "scipy", "numba", "matplotlib", "tqdm"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def manifest(config: dict, seed=None, extra=None) -> dict:
    """Provenance record: configuration, seed, versions, git revision, platform."""
    return {
        "config": config,
        "seed": seed,
        "versions": _versions(),
        "git_revision": _git_revision(),
        "platform": {"system": platform.system(), "release": platform.release(),
                     "machine": platform.machine(), "python": platform.python_implementation()},
        "command": sys.argv,
        **(extra or {}),
    }


def write_run(result: RunResult, directory, *, figures=None) -> list:
    """Write a run's files into ``directory`` (which must exist); returns the paths written.

    ``figures(result, figure_dir) -> list of paths`` draws the figures
    (supplied by the plots layer).
    """
    d = Path(directory)
    np.savez_compressed(d / "trajectory.npz", **result.arrays)
    write_json(d / "metrics.json", result.metrics)
    write_json(d / "manifest.json", manifest(result.scenario.to_dict(), result.info.get("seed"),
                                             {"info": result.info}))
    paths = [d / "trajectory.npz", d / "metrics.json", d / "manifest.json"]
    if figures is not None:
        fig_dir = d / "figures"
        fig_dir.mkdir(exist_ok=True)
        paths += list(figures(result, fig_dir))
    return paths
