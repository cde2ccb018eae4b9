r"""Run one :class:`~dqhybrid.experiments.scenario.Scenario` and write its results.

:func:`run_scenario` simulates the scenario with :func:`dqhybrid.systems.simulate`
(the sampled-data loop, or the event-located continuous-time solver, on the
scenario's plant: the rigid body or any registered manipulator) and returns a
:class:`RunResult`; :func:`write_run` writes

* ``trajectory.npz``: the run's :class:`~dqhybrid.systems.Solution` (:meth:`Solution.save
  <dqhybrid.systems.Solution.save>`, schema ``dqhybrid-solution/1``; ``Solution.load(directory)``
  reads it back) -- ``t``, ``j`` (the sample count), ``x`` (the plant's state), ``error``,
  ``memory``, ``u``, ``y`` and for a sampled run ``summary.*`` -- with the run's derived arrays
  below as extra keys (``Solution.load(...).extras``), all with units and component names in
  its metadata. ``N`` instants ``t`` and ``K = N - 1`` intervals ``[t_k, t_{k+1})``; the
  arrays fit the public functions that read them (``metrics(t, x_e, h, twist)``):

  ==================  ==================  ==============================================================
  key                 shape               what
  ==================  ==================  ==============================================================
  ``switches``        ``(N,)``            the controller's memory changes (switches) so far
  ``x_e``             ``(N, 8)``          the true pose error ``x_d^* x`` ``[w,x,y,z,w',x',y',z']``
  ``h``               ``(N,)``            the controller memory in force after the update at ``t``
  ``twist``           ``(K, 6)``          the body twist ``[w, v]`` (rad/s, m/s) over ``[t_k, t_{k+1})``
  ``eta_measured``    ``(K,)`` / ``(N,)``  the measured ``eta`` at ``t_k`` (sampled: nothing is measured
                                          at the final instant; continuous: at every ``t``)
  ``wrench``          ``(K, 6)``          a torque-driven body's wrench ``[f, tau]`` (N, N m) held over
                                          ``[t_k, t_{k+1})`` (its state ``[x (8), w, v]`` is ``x``)
  ``theta``           ``(N, n)``          a manipulator's joints (rad)
  ``tau``             ``(K, n)``          a torque-level arm's applied joint torques (N m, after the
                                          limits); its state ``[q, q_dot]`` is ``x``, its controller's
                                          output (a body twist, a wrench or torques) ``u``
  ``tau_commanded``   ``(K, n)``          the torques its loop asked for (above the limits: saturated)
  ``x_m``             ``(N, 8)``          its end-effector pose
  ``x_d``             ``(8,)``/``(N, 8)``  its desired pose (one per instant for a moving reference)
  ==================  ==================  ==============================================================

  The rows from ``wrench`` on are the shipped plants' own series, which each declares
  (:attr:`Plant.series <dqhybrid.systems.Plant.series>`, :meth:`Plant.run_series
  <dqhybrid.systems.Plant.run_series>`): another plant saves its own, under its own names; ``twist``
  is :meth:`Plant.applied_twist <dqhybrid.systems.Plant.applied_twist>`.
  :attr:`RunResult.arrays` holds these and also ``state``, ``measured`` and (torque-level arm)
  ``u``, which the file stores once, as the Solution's ``x``, ``y`` and ``u``
  (:data:`SOLUTION_ALIASES`). A summary-only run writes the Solution with its summary only.
* ``trajectory.parquet``: the same as a tidy table, one row per instant, columns
  ``t, j, x.<state name>, error.<name>, memory.m0, u.<name>, y.<name>`` and the extras
  (``switches``, ``h``, ``twist.w_x``, ..., ``tau.tau1``, ...); per-interval columns are NaN on the
  final row. ``pandas.read_parquet`` reads it; ``Solution.load`` too.
* ``metrics.json``: :func:`dqhybrid.analysis.metrics` of the run (``units`` maps each metric to
  its unit, :data:`METRIC_UNITS`; ``lyapunov_flow_increases`` only for a plant that declares a
  monitor, :attr:`Plant.lyapunov_monitor <dqhybrid.systems.Plant.lyapunov_monitor>`), the plant's
  own metrics (:meth:`Plant.run_metrics <dqhybrid.systems.Plant.run_metrics>`: those below for the
  shipped plants), its ``termination``
  and, for a sampled run, ``max_step_rotation`` (rad; above :data:`MAX_TURN_PER_SAMPLE` the
  run warns :class:`AliasedRunWarning`); for a manipulator ``joint_limit_violations``, the
  samples with a joint outside the robot's limits (:class:`JointLimitWarning` when any); for a
  torque-level arm ``torque_saturated_samples`` (samples with a torque at its limit),
  ``torque_saturation_events`` (joint-samples), ``torque_effort`` (``sqrt(int |tau|^2 dt)``),
  ``torque_total_variation`` (``sum_k |tau_{k+1} - tau_k|``) and ``max_abs_torque`` per joint;
* ``manifest.json``: ``producer`` (``"dqhybrid"``: what ``--force`` recognises), the
  package ``version``, resolved configuration, seed, package versions (numpy, scipy, numba,
  pyarrow, pandas, ``mujoco``, ``pin``, ...), the git
  revision and whether the tree was dirty (only when running from this project's
  checkout) and platform.

Figures are drawn by the plots layer (a callback passed to :func:`write_run`),
since nothing below ``plots`` imports matplotlib. See ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib.metadata
import platform
import re
import subprocess
import sys
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from dqhybrid.experiments.output import write_json
from dqhybrid.experiments.scenario import Scenario, ScenarioError
from dqhybrid.robots.plant import JointLimitWarning  # re-exported: a plant's warning, given with the run's name
from dqhybrid.systems import PLANTS
from dqhybrid.systems.plant import RunWarning  # re-exported: the plants may warn one

if TYPE_CHECKING:
    from dqhybrid.control import Controller, MeasurementModel
    from dqhybrid.systems import Plant, Reference, Solution

__all__ = [
    "RunResult",
    "MissingComponentError",
    "RunWarning",
    "AliasedRunWarning",
    "JointLimitWarning",
    "MAX_TURN_PER_SAMPLE",
    "METRIC_UNITS",
    "metrics_document",
    "run_scenario",
    "write_run",
    "manifest",
    "build_controller",
    "build_measurement",
    "initial_state",
    "reference_of",
]


class MissingComponentError(RuntimeError):
    """A part of the library a scenario needs is not available in this build."""


class AliasedRunWarning(RunWarning):
    """A sampled run turned the plant by more than :data:`MAX_TURN_PER_SAMPLE` within one sample."""


#: A sampled run whose plant turns by more than this (rad, about 29 degrees) between two samples is
#: aliased: the zero-order hold no longer approximates the law, and the run says little about it
#: (experiment 5's pseudoinverse law at T = 0.01 s turns ~3 rad per sample). Shorten the period.
MAX_TURN_PER_SAMPLE = 0.5


def _max_turn(poses: NDArray[np.float64]) -> float:
    """The largest rotation (rad) between consecutive poses ``(N, 8)``."""
    from dqhybrid.algebra import conj, mul
    from dqhybrid.analysis.metrics import rotation_angle_error

    if len(poses) < 2:
        return 0.0
    return float(np.max(rotation_angle_error(mul(conj(poses[:-1]), poses[1:]))))


@dataclass(frozen=True)
class RunResult:
    """One simulated scenario.

    Attributes
    ----------
    scenario : Scenario
    arrays : dict of str -> ndarray
        The run's derived arrays (see the module docstring: ``x_e``, ``h``, ``switches``,
        ``twist``, ...), which the figures read; empty for a summary-only run.
    metrics : dict
        JSON-ready metrics of the run.
    info : dict
        Extra facts (initial joints used, inverse-kinematics residual, ...).
    solution : Solution or None
        The simulated :class:`~dqhybrid.systems.Solution` (``trajectory.npz`` stores it, with
        ``arrays`` as its extras); None only for a hand-made result.
    """

    scenario: Scenario
    arrays: dict[str, NDArray[Any]]
    metrics: dict[str, Any]
    info: dict[str, Any] = field(default_factory=dict)
    solution: Solution | None = None


def build_controller(scenario: Scenario) -> Controller:
    """The controller object of a scenario."""
    return scenario.controller.build()


def build_measurement(scenario: Scenario) -> MeasurementModel:
    """The measurement model of a scenario."""
    return scenario.noise.build()


def _metrics(
    t: NDArray[np.float64], x: NDArray[np.float64], memory: NDArray[np.float64], twist: NDArray[np.float64]
) -> dict[str, Any]:
    from dqhybrid.analysis import metrics

    return metrics(t, x, memory, twist)


def initial_state(
    scn: Scenario, plant: Plant, seed: int | Sequence[int] | None
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """The plant's initial state of a scenario, and facts about how it was found.

    The plant builds it from the start keys of its scenario schema
    (:meth:`Plant.start_state <dqhybrid.systems.Plant.start_state>`: a body from its pose, an
    arm from its joints, joints drawn at random or reached by inverse kinematics), drawing,
    where it draws, from ``SeedSequence(seed, spawn_key=(2**31,))``, a stream apart from the noise.
    A start the plant refuses is a :class:`ScenarioError`.
    """
    setup_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**31,)))
    try:
        return plant.start_state(scn.plant.start_values, setup_rng)
    except ValueError as exc:  # a start a scenario file cannot show (random joints, inverse kinematics)
        raise ScenarioError(f"{scn.name}: {exc}") from None


def reference_of(scn: Scenario, plant: Plant, x0: NDArray[np.float64]) -> Reference:
    """The scenario's reference: ``plant.desired_pose`` (or ``"negated_initial"``), else ``[reference]``."""
    from dqhybrid.algebra import mul
    from dqhybrid.systems import ConstantPose

    p = scn.plant
    if p.desired_pose is None:
        return scn.reference.build()
    if p.desired_pose != "negated_initial":
        return ConstantPose(tuple(cast("tuple[float, ...]", p.desired_pose)))  # not the one str allowed
    # x_d = -x_m(0): the same pose, the other sign (the paper's experiment 5). Exactly there the
    # error is -1 (mu = 0): the rigid-body laws' twists vanish (for the hybrid law with h frozen
    # at 1 an unstable equilibrium), while DQ Robotics' pseudoinverse law
    # J^+ K vec8(x_d - x) = -2 J^+ K vec8(x) moves. A positive offset angle turns x_d by that
    # angle about the end effector's x axis (the unstable equilibrium's variant).
    x_m0 = plant.pose(x0)
    if p.desired_offset_angle == 0.0:
        return ConstantPose(tuple(-x_m0))
    a = 0.5 * p.desired_offset_angle
    return ConstantPose(tuple(-mul(x_m0, np.array([np.cos(a), np.sin(a), 0, 0, 0, 0, 0, 0]))))


def _simulate_sampled(
    scn: Scenario,
    controller: Controller,
    measurement: MeasurementModel,
    seed: int,
    save: str,
    progress: Callable[[int, int], object] | None,
) -> tuple[Plant, NDArray[np.float64], dict[str, Any], Reference, Any]:
    """The scenario's plant, initial state (and facts about it), reference and sampled ``Solution``."""
    from dqhybrid.systems import Execution, SaveAt, simulate

    plant = scn.plant.build(controller.output_kind)
    x0, info = initial_state(scn, plant, seed)
    reference = reference_of(scn, plant, x0)
    sol = simulate(
        plant,
        controller,
        x0,
        scn.horizon,
        period=scn.sampling.period,
        measurement=measurement,
        reference=reference,
        seed=seed,
        backend=scn.sampling.backend,
        saveat=SaveAt(save=save),
        execution=Execution(progress=progress),
    )
    return plant, x0, info, reference, sol


def _run_summary(
    scn: Scenario,
    controller: Controller,
    measurement: MeasurementModel,
    seed: int,
    progress: Callable[[int, int], object] | None,
) -> tuple[dict[str, NDArray[Any]], dict[str, Any], dict[str, Any], Solution]:
    """A sampled run that keeps its streaming summary only (``O(1)`` memory in the horizon)."""
    plant, _, info, reference, sol = _simulate_sampled(scn, controller, measurement, seed, "summary", progress)
    sm = sol.summary
    assert sm is not None  # every sampled run has one
    info.update(backend=sol.backend, termination=sol.termination.name)
    conv = float(sm.convergence_time)
    m = {
        "summary_only": True,
        "n_switches": int(sm.n_switches),
        "first_switch_time": float(sm.first_switch_time),
        "last_switch_time": float(sm.last_switch_time),
        "converged": bool(np.isfinite(conv)),
        "convergence_time": conv,
        "effort": float(sm.effort),
        "rotation_travelled": float(sm.rotation_travelled),
        "lyapunov_flow_increases": None if sm.v_increases is None or int(sm.v_increases) < 0 else int(sm.v_increases),
        "final_state": np.asarray(sm.final_x).tolist(),
        "final_memory": float(sm.final_memory),
        "termination": sol.termination.name,
    }
    final = np.asarray(sm.final_x)
    m["final_eta"] = (
        float(plant.output(final, reference.sample(scn.horizon))[0]) if np.all(np.isfinite(final)) else None
    )
    return {}, _applicable(plant, m), info, sol


def _applicable(plant: Plant, m: dict[str, Any]) -> dict[str, Any]:
    """``m`` with the Lyapunov count only where the plant declares a monitor, and its ``null_metrics`` null."""
    if plant.lyapunov_monitor is None and "lyapunov_flow_increases" not in plant.null_metrics:
        m.pop("lyapunov_flow_increases", None)
    for k in plant.null_metrics:  # in place where the metric is computed anyway (metrics.json keeps its order)
        m[k] = None
    return m


def _plant_metrics(scn: Scenario, plant: Plant, sol: Solution, series: dict[str, NDArray[Any]]) -> dict[str, Any]:
    """The plant's own metrics (:meth:`Plant.run_metrics <dqhybrid.systems.Plant.run_metrics>`); its
    warnings are given again with the scenario's name (the plant does not know it)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = plant.run_metrics(sol, series)
    for w in caught:
        warnings.warn(f"{scn.name}: {w.message}", w.category, stacklevel=4)
    return m


def _run_sampled(
    scn: Scenario,
    controller: Controller,
    measurement: MeasurementModel,
    seed: int,
    progress: Callable[[int, int], object] | None = None,
) -> tuple[dict[str, NDArray[Any]], dict[str, Any], dict[str, Any], Solution]:
    from dqhybrid.algebra import conj, mul

    plant, x0, info, reference, sol = _simulate_sampled(scn, controller, measurement, seed, "all", progress)
    info["initial_error"] = mul(conj(reference.x_d(0.0)), plant.pose(x0)).tolist()
    info["backend"] = sol.backend
    info["termination"] = sol.termination.name
    info["trial"] = 0
    y = np.asarray(sol.y)
    twist = plant.applied_twist(np.asarray(sol.x)[:-1], np.asarray(sol.u))
    arrays: dict[str, NDArray[Any]] = {
        "t": np.asarray(sol.t),
        "switches": np.asarray(sol.switches),
        "x_e": np.asarray(sol.error)[..., :8],
        "h": np.asarray(sol.memory)[..., 0],
        "eta_measured": y[:, 0],
        "twist": twist,
        "measured": y,
    }
    m = _metrics(sol.t, arrays["x_e"], arrays["h"], twist)
    m["termination"] = sol.termination.name
    m["max_step_rotation"] = _max_turn(np.asarray(sol.pose))
    if m["max_step_rotation"] > MAX_TURN_PER_SAMPLE:
        warnings.warn(
            f"{scn.name}: the plant turns by up to {m['max_step_rotation']:.3g} rad in one sample of "
            f"{scn.sampling.period:g} s (more than {MAX_TURN_PER_SAMPLE:g} rad): the run is aliased; "
            f"shorten sampling.period",
            AliasedRunWarning,
            stacklevel=3,
        )
    series = plant.run_series(sol, reference)
    arrays.update(series)
    m.update(_plant_metrics(scn, plant, sol, series))
    return arrays, _applicable(plant, m), info, sol


def _run_continuous(
    scn: Scenario, controller: Controller, measurement: MeasurementModel
) -> tuple[dict[str, NDArray[Any]], dict[str, Any], dict[str, Any], Solution]:
    from dqhybrid.systems import SolverOptions, simulate

    plant = scn.plant.build(controller.output_kind)
    x0, info = initial_state(scn, plant, scn.seed)
    reference = reference_of(scn, plant, x0)
    sol = simulate(
        plant,
        controller,
        x0,
        scn.horizon,
        measurement=measurement,
        reference=reference,
        solver=SolverOptions(max_step=scn.sampling.period),
    )
    t, x, h, y = sol.t, sol.error[:, :8], sol.memory[:, 0], sol.y
    # the twist of [t_k, t_k+1), as in a sampled run: the last instant's is dropped
    w = plant.applied_twist(np.asarray(sol.x)[:-1], np.asarray(sol.u)[:-1])
    arrays = {
        "t": t,
        "switches": np.asarray(sol.switches),
        "x_e": x,
        "h": h,
        "eta_measured": y[:, 0],
        "twist": w,
        "measured": y,
    }
    m = _metrics(t, x, h, w)
    series = plant.run_series(sol, reference)
    arrays.update(series)
    m.update(_plant_metrics(scn, plant, sol, series))
    m = _applicable(plant, m)
    m["termination"] = str(sol.termination.name)
    return (
        arrays,
        m,
        {
            **info,
            "termination": sol.termination.name,
            "message": getattr(sol.arc, "message", ""),
            "backend": sol.backend,
        },
        sol,
    )


def run_scenario(
    scenario: Scenario,
    *,
    seed: int | None = None,
    save: str = "all",
    progress: Callable[[int, int], object] | None = None,
) -> RunResult:
    """Simulate ``scenario`` (``seed`` overrides ``scenario.seed``) with :func:`dqhybrid.systems.simulate`.

    ``save="summary"`` (sampled runs only) keeps no samples: ``arrays`` is empty and ``metrics``
    holds the streaming summary (switches, convergence, effort, rotation travelled, final state),
    for runs too long to keep (:class:`~dqhybrid.systems.simulate.RunTooLargeError`). ``progress``
    is handed to :func:`~dqhybrid.systems.simulate` (sampled runs).
    """
    if save not in ("all", "summary"):
        raise ValueError(f"Expected save in ('all', 'summary'), got {save!r}")
    seed = scenario.seed if seed is None else int(seed)
    controller = build_controller(scenario)
    measurement = build_measurement(scenario)
    # a run that diverges (huge but finite values) is reported by its metrics (inf) and termination,
    # not by numpy's overflow warnings
    with np.errstate(over="ignore", invalid="ignore"):
        if scenario.sampling.mode == "continuous":
            if save != "all":
                raise ValueError("save='summary' needs sampling.mode = 'sampled' (a continuous run keeps its arc)")
            arrays, m, info, sol = _run_continuous(scenario, controller, measurement)
        elif save == "summary":
            arrays, m, info, sol = _run_summary(scenario, controller, measurement, seed, progress)
        else:
            arrays, m, info, sol = _run_sampled(scenario, controller, measurement, seed, progress)
    info["seed"] = seed
    return RunResult(scenario, arrays, m, info, sol)


def _git_revision() -> dict[str, Any]:
    """``git_revision`` (and ``git_dirty``) of this project's checkout, only when the package runs from one.

    The package runs from a checkout when the folder two levels above ``dqhybrid/``
    (``src/dqhybrid`` -> the root) is a git work tree's top level holding dqhybrid's
    ``pyproject.toml``. An installed copy (in ``site-packages``, perhaps inside some
    other repository) records no revision: its ``version`` says what it is.
    """
    root = Path(__file__).resolve().parents[3]
    none: dict[str, Any] = {"git_revision": None, "git_dirty": None}
    try:
        text = (root / "pyproject.toml").read_text(encoding="utf-8")
    except OSError:
        return none
    if not re.search(r'^name\s*=\s*"dqhybrid"', text, flags=re.MULTILINE):
        return none

    def git(*cmd: str) -> str | None:
        out = subprocess.run(["git", *cmd], cwd=root, capture_output=True, text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else None

    try:
        top = git("rev-parse", "--show-toplevel")
        if top is None or Path(top).resolve() != root:
            return none
        head = git("rev-parse", "HEAD")
        status = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return none
    return {"git_revision": head or None, "git_dirty": None if status is None else bool(status)}


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": sys.version.split()[0]}
    # mujoco and pin (Pinocchio): the engines of the torque-level arm, as benchmarks/golden/machine.json
    for name in ("dqhybrid", "numpy", "scipy", "numba", "matplotlib", "tqdm", "pyarrow", "pandas", "mujoco", "pin"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def manifest(
    config: dict[str, Any], seed: int | Sequence[int] | None = None, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Provenance record: configuration, seed, versions, git revision, platform."""
    from dqhybrid.experiments.output import PRODUCER

    versions = _versions()
    return {
        "producer": PRODUCER,
        "version": versions["dqhybrid"],
        "config": config,
        "seed": seed,
        "versions": versions,
        **_git_revision(),
        "platform": {
            "system": platform.system(),
            "release": platform.release(),
            "machine": platform.machine(),
            "python": platform.python_implementation(),
        },
        "command": sys.argv,
        **(extra or {}),
    }


#: Keys of :attr:`RunResult.arrays` that are one of the Solution's own arrays under another name:
#: ``trajectory.npz`` stores them once, under the Solution's name.
SOLUTION_ALIASES = {"t": "t", "state": "x", "measured": "y", "u": "u"}

_TWIST_NAMES = ["w_x", "w_y", "w_z", "v_x", "v_y", "v_z"]
_POSE_NAMES = ["eta", "mu_x", "mu_y", "mu_z", "eta'", "mu'_x", "mu'_y", "mu'_z"]
_POSE_UNITS = ["1"] * 4 + ["m"] * 4


#: Units, component names and meaning of the run's extra arrays in ``trajectory.npz`` / ``.parquet``.
EXTRAS_META: dict[str, dict[str, Any]] = {
    "switches": {"unit": "1", "doc": "the controller's memory changes so far (N,)"},
    "x_e": {"names": _POSE_NAMES, "units": _POSE_UNITS, "doc": "the true pose error x_d* x (N, 8)"},
    "h": {"unit": "1", "doc": "the controller memory in force after the update at t (N,)"},
    "eta_measured": {"unit": "1", "doc": "the measured eta: (K,) sampled, (N,) continuous"},
    "twist": {
        "names": _TWIST_NAMES,
        "units": ["rad/s"] * 3 + ["m/s"] * 3,
        "doc": "the body twist [w, v] over [t_k, t_{k+1}) (K, 6)",
    },
    # the plant's own series (a wrench, joints, torques, ...) are declared by the plant: Plant.series
}


#: The unit of each entry of ``metrics.json`` (its ``units`` mapping); None: not a quantity (a flag,
#: a name). ``1``: a count or a dimensionless number; ``u·s``: the controller output's unit times s
#: (``int |u| dt``); ``N·s^0.5`` and ``N·m·s^0.5``: the root-integral efforts ``sqrt(int |f|^2 dt)``.
METRIC_UNITS: dict[str, str | None] = {
    "n_switches": "1",
    "first_switch_time": "s",
    "last_switch_time": "s",
    "longest_chattering_window": "s",
    "convergence_time": "s",
    "converged": None,
    "equilibrium": "1",
    "nearer_equilibrium": "1",
    "reached_nearer": None,
    "rotation_travelled": "rad",
    "initial_geodesic_angle": "rad",
    "unwinding_ratio": "1",
    "effort": "u·s",
    "lyapunov_flow_increases": "1",
    "final_rotation_error": "rad",
    "final_translation_error": "m",
    "termination": None,
    "max_step_rotation": "rad",
    "joint_limit_violations": "1",
    "joint_travel": "rad",
    "max_joint_excursion": "rad",
    "ee_rotation_travelled": "rad",
    "ee_max_step_rotation": "rad",
    "ee_translation_travelled": "m",
    "torque_saturated_samples": "1",
    "torque_saturation_events": "1",
    "torque_effort": "N·m·s^0.5",
    "force_effort": "N·s^0.5",
    "torque_total_variation": "N·m",
    "max_abs_torque": "N·m",
    "summary_only": None,
    "final_state": "x",
    "final_memory": "1",
    "final_eta": "1",
}


def metrics_document(metrics: dict[str, Any], units: Mapping[str, str | None] | None = None) -> dict[str, Any]:
    """What ``metrics.json`` holds: the metrics and ``units``, the unit of each (:data:`METRIC_UNITS`, and
    ``units``: those of the plant's own metrics, :attr:`Plant.metric_units <dqhybrid.systems.Plant.metric_units>`).

    ``final_state`` has the units of the plant's state (``"x"``: see ``trajectory.npz``'s metadata).
    Read it as a table with ``m = json.load(f); units = m.pop("units");
    pd.DataFrame({"value": pd.Series(m), "unit": pd.Series(units)})``.
    """
    if "units" in metrics:
        raise ValueError("Expected no metric named 'units' (metrics.json keeps that key for the units)")
    known = {**METRIC_UNITS, **(units or {})}
    return {**metrics, "units": {k: known.get(k) for k in metrics}}


def _extras_meta(
    extras: dict[str, NDArray[Any]], declared: Mapping[str, Mapping[str, Any]] | None = None
) -> dict[str, dict[str, Any]]:
    """:data:`EXTRAS_META` and the plant's ``declared`` series (:attr:`Plant.series
    <dqhybrid.systems.Plant.series>`) of the keys in ``extras``, a prefix's names (``tau1, tau2, ...``)
    for the run's number of components."""
    known = {**EXTRAS_META, **(declared or {})}
    out = {}
    for key in extras:
        meta = dict(known.get(key, {"unit": None, "doc": "undocumented"}))
        prefix = meta.pop("prefix", None)
        if prefix is not None:
            meta["names"] = [f"{prefix}{i + 1}" for i in range(np.shape(extras[key])[-1])]
        out[key] = meta
    return out


def write_run(
    result: RunResult, directory: str | Path, *, figures: Callable[[RunResult, Path], Iterable[Path]] | None = None
) -> list[Path]:
    """Write a run's files into ``directory`` (which must exist); returns the paths written.

    ``figures(result, figure_dir) -> list of paths`` draws the figures
    (supplied by the plots layer).
    """
    d = Path(directory)
    paths = []
    sol = result.solution
    kind = result.scenario.plant.kind
    plant_cls = PLANTS[kind] if kind in PLANTS else None  # (a hand-made result may name none)
    if sol is not None:
        extras = {k: v for k, v in result.arrays.items() if k not in SOLUTION_ALIASES}
        meta = _extras_meta(extras, plant_cls.series if plant_cls is not None else None)
        paths.append(sol.save(d / "trajectory.npz", extras=extras, extras_meta=meta))
        if result.arrays:  # a summary-only run has no samples to tabulate
            paths.append(sol.save(d / "trajectory.parquet", extras=extras, extras_meta=meta))
    write_json(
        d / "metrics.json", metrics_document(result.metrics, plant_cls.metric_units if plant_cls is not None else None)
    )
    write_json(d / "manifest.json", manifest(result.scenario.to_dict(), result.info.get("seed"), {"info": result.info}))
    paths += [d / "metrics.json", d / "manifest.json"]
    if figures is not None and result.arrays:
        fig_dir = d / "figures"
        fig_dir.mkdir(exist_ok=True)
        paths += list(figures(result, fig_dir))
    return paths
