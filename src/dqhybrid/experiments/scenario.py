r"""Scenario files: TOML, validated into a frozen :class:`Scenario`.

A scenario names one closed-loop run: the plant and its initial state, the
controller, how it is sampled, and what it measures. Schema (keys may gain
siblings; see ``docs/reproduction.md``)::

    [scenario]   name (str), horizon (s, > 0), seed (int >= 0), description (str)
    [plant]      kind, and that plant's declared parameters (:data:`dqhybrid.systems.PLANTS`:
                 "rigid_body" has none; "manipulator": robot (any of dqhybrid.robots.ROBOTS),
                 damping (>= 0, default 1e-3; 0 is the undamped pseudoinverse)), and its initial state:
                 initial_pose (8 numbers, [w,x,y,z,w',x',y',z'], body-frame translation),
                 project_initial_pose (bool; only within MAX_PROJECTION_DISTANCE of unit), unit_tolerance (> 0);
                 rigid_body_dynamics: mass, inertia (3x3 rows), substeps, and initial_twist
                 (6 numbers [w, v], body axes, default at rest);
                 manipulator only: initial_joints (n_joints angles, rad, or "random") or
                 initial_pose (reached by inverse kinematics), desired_pose (8 numbers) or
                 "negated_initial", desired_offset_angle (rad, in [0, 2 pi]: x_d = -x_m(0) exp(1/2 angle i); only
                 with "negated_initial")
    [reference]  optional: kind (default "constant") and its declared parameters
                 (:data:`dqhybrid.systems.REFERENCES`; constant: pose = 8 numbers)
    [controller] kind, and that controller's declared parameters
                 (:data:`dqhybrid.control.CONTROLLERS`; e.g. hybrid: k | k1, k2, delta, h0)
    [sampling]   mode = "sampled" | "continuous", period (s, > 0),
                 backend = "auto" | "numpy" | "compiled" (of :func:`dqhybrid.systems.simulate`)
    [noise]      kind, and that model's declared parameters (:data:`dqhybrid.control.MEASUREMENTS`);
                 or several ``[[noise]]`` tables, applied in turn (:class:`dqhybrid.control.Sensors`:
                 e.g. a pose model and a twist model)

The start keys of ``[plant]`` are those its plant declares (``Plant.scenario_keys``: the pose keys
are parsed here, the plant's ``check_start`` checks the rest), so a user's plant brings its own.
The keys and ranges of ``[plant]``, ``[reference]``, ``[controller]`` and
``[noise]`` are those the components declare (:mod:`dqhybrid.params`); a component registered by the
user is accepted like a shipped one.

Every user mistake raises :class:`ScenarioError` (a ``ValueError``) with one
line: ``FILE:LINE: message`` for malformed TOML, and otherwise
``FILE: key = value: expected ...``. See ``docs/conventions.md`` for the
array conventions.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from dqhybrid import robots as _robots  # noqa: F401 - registers the manipulator laws in CONTROLLERS
from dqhybrid.algebra import normalize
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import unit_violation
from dqhybrid.control import CONTROLLERS, MEASUREMENTS, Sensors
from dqhybrid.experiments.tomlfile import read_toml
from dqhybrid.systems import PLANTS, REFERENCES
from dqhybrid.systems.simulate import MAX_SAMPLES, PERIOD_TOLERANCE

__all__ = [
    "ScenarioError",
    "Scenario",
    "PlantSpec",
    "ReferenceSpec",
    "ControllerSpec",
    "SamplingSpec",
    "NoiseSpec",
    "load_scenario",
    "parse_scenario",
    "project_initial_pose",
    "builtin_scenarios",
    "builtin_scenario_path",
]


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message is one line naming file, key and value."""


_SECTIONS = ("scenario", "plant", "reference", "controller", "sampling", "noise")
DEFAULT_UNIT_TOLERANCE = 1e-6
#: Damping lambda of the manipulator's damped pseudoinverse when the file sets none.
DEFAULT_DAMPING = 1e-3


#: The start keys :class:`PlantSpec` keeps as fields of their own (manifests show them).
_START_FIELDS = ("initial_pose", "initial_twist", "initial_joints", "desired_pose", "desired_offset_angle")


@dataclass(frozen=True)
class PlantSpec:
    """The plant: ``kind`` and its initial state.

    Attributes
    ----------
    initial_pose : tuple of 8 float or None
        The pose (error) actually used, after projection if requested.
    printed_initial_pose : tuple of 8 float or None
        The values as written in the file.
    projection_distance : float
        Euclidean distance ``|x_file - normalize(x_file)|`` in R^8 (0 if not projected).
    unit_violation : float
        ``max(| |r|^2 - 1 |, 2 |r.d|)`` of the printed pose.
    """

    kind: str
    initial_pose: tuple[float, ...] | None = None
    printed_initial_pose: tuple[float, ...] | None = None
    project_initial_pose: bool = False
    projection_distance: float = 0.0
    unit_violation: float = 0.0
    robot: str | None = None
    initial_joints: tuple[float, ...] | str | None = None  # n_joints angles (rad) or "random" (drawn from the seed)
    desired_pose: tuple[float, ...] | str | None = None
    damping: float = DEFAULT_DAMPING
    desired_offset_angle: float = 0.0  # rad; x_d = -x_m(0) exp(1/2 angle i) for "negated_initial"
    #: The plant's declared parameters as given in the file, sorted (key, value) pairs.
    params: tuple[tuple[str, Any], ...] = ()
    #: A torque-driven body's initial body twist [w, v] (None for other plants).
    initial_twist: tuple[float, ...] | None = None
    #: The start keys of the plant's scenario schema that have no field above (a user's plant's own), as
    #: its ``check_start`` returned them: sorted (key, value) pairs. See :attr:`start_values`.
    start: tuple[tuple[str, Any], ...] = ()

    @property
    def start_values(self) -> dict[str, Any]:
        """What ``Plant.start_state`` builds the initial state from: the start fields that are set (a
        ``dataclasses.replace`` of ``initial_pose`` moves the start) and :attr:`start`."""
        fields = {k: getattr(self, k) for k in _START_FIELDS}
        return {**{k: v for k, v in fields.items() if v is not None}, **dict(self.start)}

    def build(self, input_kind: str | None = None) -> Any:
        """The plant object (from :data:`dqhybrid.systems.PLANTS`), driven by ``input_kind`` if given."""
        plant = PLANTS.build(self.kind, dict(self.params))
        return plant if input_kind is None else plant.with_input(input_kind)


@dataclass(frozen=True)
class ControllerSpec:
    kind: str
    params: tuple[tuple[str, Any], ...]  # sorted (key, value) pairs as given in the file
    h0: int | None = None

    def build(self) -> Any:
        """The controller object (from :data:`dqhybrid.control.CONTROLLERS`)."""
        return CONTROLLERS.build(self.kind, dict(self.params))


@dataclass(frozen=True)
class ReferenceSpec:
    kind: str = "constant"
    params: tuple[tuple[str, Any], ...] = ()  # sorted (key, value) pairs as given in the file

    def build(self) -> Any:
        """The reference object (from :data:`dqhybrid.systems.REFERENCES`)."""
        return REFERENCES.build(self.kind, dict(self.params))


@dataclass(frozen=True)
class SamplingSpec:
    mode: str = "sampled"
    period: float = 0.01
    backend: str = "auto"  # of dqhybrid.systems.simulate: "auto" | "numpy" | "compiled"


@dataclass(frozen=True)
class NoiseSpec:
    kind: str = "none"
    params: tuple[tuple[str, Any], ...] = ()
    #: The models of a ``[[noise]]`` chain, in order (``kind`` is then ``"sensors"``).
    chain: tuple[NoiseSpec, ...] = ()

    def build(self) -> Any:
        """The measurement model (from :data:`dqhybrid.control.MEASUREMENTS`, or a :class:`~dqhybrid.control.Sensors`)."""
        if self.chain:
            return Sensors(*(n.build() for n in self.chain))
        return MEASUREMENTS.build(self.kind, dict(self.params))

    def to_dict(self) -> dict[str, Any]:
        if self.chain:
            return {"kind": "sensors", "models": [n.to_dict() for n in self.chain]}
        return {"kind": self.kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in self.params}}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (all fields immutable)."""

    name: str
    horizon: float
    seed: int
    plant: PlantSpec
    controller: ControllerSpec
    sampling: SamplingSpec
    noise: NoiseSpec
    description: str = ""
    source: str = "<string>"
    raw: dict[str, Any] | None = field(default=None, repr=False, compare=False, hash=False)
    reference: ReferenceSpec = None  # type: ignore[assignment]  # None only if built by hand: parse_scenario sets it

    def with_horizon(self, horizon: float) -> Scenario:
        """The same scenario over another ``horizon`` (s), validated again as a file would be.

        Raises :class:`ScenarioError` where the new horizon does not fit (a period that does
        not divide it, a reference that does not span it, too many samples).
        """
        data = copy.deepcopy(self.raw) if self.raw is not None else None
        if data is None:
            raise ScenarioError(f"{self.name}: built by hand, not parsed: it has no file data to re-validate")
        data.setdefault("scenario", {})["horizon"] = horizon
        return parse_scenario(data, self.source)

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration, JSON-ready (for manifests)."""
        p = self.plant
        return {
            "scenario": {
                "name": self.name,
                "horizon": self.horizon,
                "seed": self.seed,
                "description": self.description,
                "source": self.source,
            },
            "plant": {
                "kind": p.kind,
                "initial_pose": list(p.initial_pose) if p.initial_pose else None,
                "printed_initial_pose": list(p.printed_initial_pose) if p.printed_initial_pose else None,
                "project_initial_pose": p.project_initial_pose,
                "projection_distance": p.projection_distance,
                "unit_violation": p.unit_violation,
                "robot": p.robot,
                "initial_joints": list(p.initial_joints) if isinstance(p.initial_joints, tuple) else p.initial_joints,
                "desired_pose": (list(p.desired_pose) if isinstance(p.desired_pose, tuple) else p.desired_pose),
                "damping": p.damping,
                "desired_offset_angle": p.desired_offset_angle,
                "initial_twist": list(p.initial_twist) if p.initial_twist is not None else None,
                **{
                    k: [list(r) for r in v]
                    if isinstance(v, tuple) and v and isinstance(v[0], tuple)
                    else (list(v) if isinstance(v, tuple) else v)
                    for k, v in p.params
                    if k not in ("robot", "damping")
                },
            },
            "reference": {
                "kind": self.reference.kind,
                **{k: list(v) if isinstance(v, tuple) else v for k, v in self.reference.params},
            },
            "controller": {"kind": self.controller.kind, **dict(self.controller.params)},
            "sampling": {"mode": self.sampling.mode, "period": self.sampling.period, "backend": self.sampling.backend},
            "noise": self.noise.to_dict(),
        }


#: ``project_initial_pose`` projects only poses this close (Euclidean, in R^8) to their projection:
#: the paper's printed, rounded poses are within 0.1 (experiment 1's, whose dual part is 66 long);
#: a pose farther away is a mistake, not a rounding.
MAX_PROJECTION_DISTANCE = 0.25


def project_initial_pose(x: RealArrayLike) -> tuple[NDArray[np.float64], float]:
    """Project a (rounded) pose onto the unit dual quaternions.

    Parameters
    ----------
    x : array_like, shape (8,)
        ``[w, x, y, z, w', x', y', z']``.

    Returns
    -------
    projected : ndarray, shape (8,)
        :func:`dqhybrid.algebra.normalize` of ``x``.
    distance : float
        ``|x - projected|`` (Euclidean, in R^8).
    """
    x = np.asarray(x, dtype=np.float64)
    q = normalize(x)
    return q, float(np.linalg.norm(x - q))


# --------------------------------------------------------------------- parsing
class _Ctx:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, value: object, expected: str) -> NoReturn:
        raise ScenarioError(f"{self.source}: {key} = {_show(value)}: expected {expected}")


def _show(value: object) -> str:
    s = repr(value)
    return s if len(s) <= 80 else s[:77] + "..."


def _number(ctx: _Ctx, key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        ctx.fail(key, value, "a number")
    v = float(value)
    if not math.isfinite(v):
        ctx.fail(key, value, "a finite number")
    return v


def _checked(ctx: _Ctx, key: str, value: Any, role: str) -> Any:
    if role == "bool":
        if not isinstance(value, bool):
            ctx.fail(key, value, "true or false")
        return value
    if role == "h0":
        if isinstance(value, bool) or value not in (-1, 1) or not isinstance(value, (int, float)):
            ctx.fail(key, value, "-1 or 1")
        return int(value)
    v = _number(ctx, key, value)
    if role == "gain" and not v > 0:
        ctx.fail(key, value, "a gain > 0")
    if role == "delta" and not 0 < v < 1:
        ctx.fail(key, value, "a number in (0, 1)")
    if role == "nonneg" and v < 0:
        ctx.fail(key, value, "a number >= 0")
    if role == "pos" and not v > 0:
        ctx.fail(key, value, "a number > 0")
    # [0, 2 pi], not [0, pi]: on the double cover a turn beyond pi gives the other sign of the error
    # (the shipped torque_noise_* scenarios turn by 3.2416 rad to start at eta_e = +0.05); 30 is a
    # mistake of unit (degrees), refused
    if role == "angle" and not 0 <= v <= 2 * math.pi:
        ctx.fail(key, value, "an angle in [0, 2 pi] in radians (not degrees)")
    return v


def _vector(ctx: _Ctx, key: str, value: object, size: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != size:
        ctx.fail(key, value, f"a list of {size} numbers")
    return tuple(_number(ctx, f"{key}[{i}]", v) for i, v in enumerate(value))


def _unknown(ctx: _Ctx, section: str, table: dict[str, Any], allowed: set[str]) -> None:
    for key in table:
        if key not in allowed:
            ctx.fail(f"{section}.{key}", table[key], f"one of the keys {sorted(allowed)} (unknown key)")


def _table(ctx: _Ctx, data: dict[str, Any], name: str, required: bool = True) -> dict[str, Any]:
    if name not in data:
        if required:
            raise ScenarioError(f"{ctx.source}: [{name}]: missing section; expected one of {list(_SECTIONS)}")
        return {}
    t = data[name]
    if not isinstance(t, dict):
        ctx.fail(name, t, "a table")
    return t


def _choice(ctx: _Ctx, key: str, value: object, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        ctx.fail(key, value, f"one of {list(allowed)}")
    return value


def _parse_pose(
    ctx: _Ctx, plant: dict[str, Any], key: str, project: bool, tol: float
) -> tuple[tuple[float, ...], tuple[float, ...], float, float]:
    printed = _vector(ctx, f"plant.{key}", plant[key], 8)
    arr = np.array(printed)
    if np.linalg.norm(arr[:4]) == 0.0:
        ctx.fail(f"plant.{key}", plant[key], "a dual quaternion with a nonzero primary part")
    viol = float(unit_violation(arr))
    if project:
        q, dist = project_initial_pose(arr)
        if dist > MAX_PROJECTION_DISTANCE:
            ctx.fail(
                f"plant.{key}",
                plant[key],
                f"a unit dual quaternion up to rounding: project_initial_pose projects only within "
                f"{MAX_PROJECTION_DISTANCE:g} of the unit dual quaternions, this is {dist:.3g} away",
            )
        return tuple(float(v) for v in q), printed, dist, viol
    if viol > tol:
        ctx.fail(
            f"plant.{key}",
            plant[key],
            f"a unit dual quaternion within {tol:g} (deviation {viol:.3g}); "
            "set plant.project_initial_pose = true to project it",
        )
    return printed, printed, 0.0, viol


def parse_scenario(data: dict[str, Any], source: str = "<string>") -> Scenario:
    """Validate a parsed TOML document (a dict) into a :class:`Scenario`.

    Raises
    ------
    ScenarioError
        Naming ``source``, the key, its value and what is allowed.
    """
    ctx = _Ctx(source)
    _unknown(ctx, "", {k: v for k, v in data.items()}, set(_SECTIONS))
    sc = _table(ctx, data, "scenario")
    _unknown(ctx, "scenario", sc, {"name", "horizon", "seed", "description"})
    if "name" not in sc:
        ctx.fail("scenario.name", None, "a name (missing)")
    name = sc["name"]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        ctx.fail("scenario.name", name, "a string of letters, digits, '_', '-', '.'")
    if "horizon" not in sc:
        ctx.fail("scenario.horizon", None, "a horizon in seconds > 0 (missing)")
    horizon = _checked(ctx, "scenario.horizon", sc["horizon"], "pos")
    seed = sc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        ctx.fail("scenario.seed", seed, "an integer >= 0")
    description = sc.get("description", "")
    if not isinstance(description, str):
        ctx.fail("scenario.description", description, "a string")

    # plant: its declared parameters (dqhybrid.systems.PLANTS) and its start (Plant.scenario_keys)
    pl = _table(ctx, data, "plant")
    kind = PLANTS.check_kind("plant.kind", pl.get("kind"), ctx.fail)
    # the keys beyond the declared parameters are those the plant declares (its scenario schema)
    start_keys = set(PLANTS[kind].scenario_keys)
    pparams = PLANTS.check_table(kind, pl, "plant", ctx.fail, skip=start_keys)
    try:
        plant_obj = PLANTS.build(kind, pparams)
    except (TypeError, ValueError) as exc:  # a check across parameters of the plant
        _component_failure(ctx, "plant", {k: v for k, v in pl.items() if k not in start_keys}, exc)
    project = _checked(ctx, "plant.project_initial_pose", pl.get("project_initial_pose", False), "bool")
    tol = _checked(ctx, "plant.unit_tolerance", pl.get("unit_tolerance", DEFAULT_UNIT_TOLERANCE), "pos")
    # the poses a file gives are parsed here (rounded ones projected); the plant checks the rest
    start: dict[str, Any] = {k: pl[k] for k in start_keys - {"project_initial_pose", "unit_tolerance"} if k in pl}
    pose = printed = None
    dist = viol = 0.0
    if "initial_pose" in start:
        pose, printed, dist, viol = _parse_pose(ctx, pl, "initial_pose", project, tol)
        start["initial_pose"] = pose
    if "desired_pose" in start:  # a constant reference given with the plant (an arm's, say)
        if "reference" in data:
            ctx.fail("plant.desired_pose", pl["desired_pose"], "either plant.desired_pose or a [reference], not both")
        if start["desired_pose"] != "negated_initial":
            start["desired_pose"] = _parse_pose(ctx, pl, "desired_pose", project, tol)[0]
    start = plant_obj.check_start(start, ctx.fail, reference="reference" in data)
    declared = tuple(sorted(pparams.items()))
    given = plant_obj.parameters()
    plant = PlantSpec(
        kind,
        pose,
        printed,
        project,
        dist,
        viol,
        given.get("robot"),
        start.get("initial_joints"),
        start.get("desired_pose"),
        given.get("damping", DEFAULT_DAMPING),
        start.get("desired_offset_angle", 0.0),
        params=declared,
        initial_twist=start.get("initial_twist"),
        start=tuple(sorted((k, v) for k, v in start.items() if k not in _START_FIELDS)),
    )

    # reference (optional): the desired pose over time
    rf = _table(ctx, data, "reference", required=False)
    rkind = REFERENCES.check_kind("reference.kind", rf.get("kind", "constant"), ctx.fail)
    rparams = REFERENCES.check_table(rkind, rf, "reference", ctx.fail)
    try:
        ref_obj = REFERENCES.build(rkind, rparams)
    except (TypeError, ValueError) as exc:
        _component_failure(ctx, "reference", rf, exc)
    t0, t1 = ref_obj.span
    if t0 > 0.0 or t1 < horizon * (1 - 1e-12):
        ctx.fail(
            "reference.times",
            [t0, t1],
            f"times covering the run's [0, {horizon:g}] s (the reference spans [{t0:g}, {t1:g}] s)",
        )
    reference = ReferenceSpec(rkind, tuple(sorted(rparams.items())))

    # controller
    ct = _table(ctx, data, "controller")
    ckind = CONTROLLERS.check_kind("controller.kind", ct.get("kind"), ctx.fail)
    out_kind = CONTROLLERS[ckind].output_kind  # None for a block (dqhybrid.systems.blocks): known once built
    if out_kind is not None:
        _check_takes(ctx, plant_obj, ckind, out_kind)
    params = CONTROLLERS.check_table(ckind, ct, "controller", ctx.fail)
    try:
        built = CONTROLLERS.build(ckind, params)
    except (TypeError, ValueError) as exc:  # a check across parameters of the controller
        _component_failure(ctx, "controller", ct, exc)
    if out_kind is None:
        _check_takes(ctx, plant_obj, ckind, built.output_kind)
    controller = ControllerSpec(ckind, tuple(sorted(params.items())), params.get("h0"))

    # sampling
    sa = _table(ctx, data, "sampling", required=False)
    _unknown(ctx, "sampling", sa, {"mode", "period", "backend"})
    mode = _choice(ctx, "sampling.mode", sa.get("mode", "sampled"), ("sampled", "continuous"))
    backend = _choice(ctx, "sampling.backend", sa.get("backend", "auto"), ("auto", "numpy", "compiled", "hosted"))
    period = _checked(ctx, "sampling.period", sa.get("period", 0.01), "pos")
    if period > horizon:
        ctx.fail("sampling.period", period, f"a period <= scenario.horizon = {horizon:g}")
    ratio = horizon / period
    if ratio > MAX_SAMPLES:
        ctx.fail(
            "sampling.period",
            period,
            f"at most {MAX_SAMPLES:.0e} periods in scenario.horizon = {horizon:g} "
            f"(horizon / period = {ratio:.3g}: lengthen the period or shorten the horizon)",
        )
    if mode == "sampled" and abs(ratio - round(ratio)) > PERIOD_TOLERANCE * ratio:
        ctx.fail(
            "sampling.period",
            period,
            f"a period that divides scenario.horizon = {horizon:g} (horizon / period = {ratio:.6g})",
        )
    if mode == "sampled":
        try:
            plant_obj.check_period(period)
        except ValueError as exc:  # the plant cannot be sampled so (a computed-torque loop too stiff for it)
            ctx.fail("sampling.period", period, str(exc))

    # noise: one [noise] table, or a chain of [[noise]] tables
    tables = data.get("noise", {})
    chained = isinstance(tables, list)
    if chained and not tables:
        ctx.fail("noise", tables, "a [noise] table or one or more [[noise]] tables")
    specs = []
    for i, no in enumerate(tables if chained else [_table(ctx, data, "noise", required=False)]):
        key = f"noise[{i}]" if chained else "noise"
        if not isinstance(no, dict):
            ctx.fail(key, no, "a table")
        nkind = MEASUREMENTS.check_kind(f"{key}.kind", no.get("kind", "none"), ctx.fail)
        nparams = MEASUREMENTS.check_table(nkind, no, key, ctx.fail)
        model = MEASUREMENTS[nkind]
        if mode == "continuous" and model.n_normals:
            ctx.fail(
                f"{key}.kind",
                nkind,
                "a deterministic model with sampling.mode = 'continuous' "
                f"({', '.join(k for k, m in MEASUREMENTS.items() if not m.n_normals)})",
            )
        if model.acts_on == "twist" and plant_obj.n_output < 14:
            ctx.fail(
                f"{key}.kind",
                nkind,
                f"a pose model: the plant {plant.kind!r} has no twist output "
                f"({', '.join(k for k, m in MEASUREMENTS.items() if m.acts_on == 'pose')})",
            )
        specs.append(NoiseSpec(nkind, tuple(sorted(nparams.items()))))
    noise = NoiseSpec("sensors", (), tuple(specs)) if chained else specs[0]

    return Scenario(
        name,
        horizon,
        int(seed),
        plant,
        controller,
        SamplingSpec(mode, period, backend),
        noise,
        description,
        source,
        data,
        reference,
    )


def _component_failure(ctx: _Ctx, section: str, table: dict[str, Any], exc: Exception) -> NoReturn:
    """A component's own check failed (one across its parameters): one line naming the parameter.

    The components' messages read ``Expected NAME ...`` (:meth:`dqhybrid.params.Param.coerce`,
    :func:`dqhybrid.mechanics.check_inertia`): the key becomes ``section.NAME`` with its value.
    """
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    m = re.match(r"Expected (\w+) (.*)$", msg)
    if m and m.group(1) in table:
        rest = re.sub(r"^(to be|with) ", "", m.group(2))
        rest = re.sub(r", got \[\[.*$", "", rest)  # the matrix itself is shown as the value
        ctx.fail(f"{section}.{m.group(1)}", table[m.group(1)], rest)
    ctx.fail(section, table, msg)


def _check_takes(ctx: _Ctx, plant: Any, ckind: str, out_kind: str) -> None:
    """``controller.kind`` fails unless the plant takes what the controller outputs."""
    if not _takes(plant, out_kind):
        fits = [k for k, c in CONTROLLERS.items() if c.output_kind is not None and _takes(plant, c.output_kind)]
        ctx.fail("controller.kind", ckind, f"a controller whose output the plant {plant.kind!r} takes (one of {fits})")


def _takes(plant: Any, kind: str) -> bool:
    try:
        plant.with_input(kind)
    except ValueError:
        return False
    return True


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Raises
    ------
    ScenarioError
        ``FILE:LINE: malformed TOML: message`` for malformed TOML (:func:`~dqhybrid.experiments.tomlfile.read_toml`,
        as a sweep file's); one line naming the key,
        its value and what is allowed otherwise; or the file cannot be read.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read scenario file ({exc.__class__.__name__}: {exc})") from None
    return loads_scenario(text, str(path))


def loads_scenario(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text (see :func:`load_scenario`).

    Examples
    --------
    >>> s = loads_scenario('''
    ... [scenario]
    ... name = "tiny"
    ... horizon = 1.0
    ... [plant]
    ... kind = "rigid_body"
    ... initial_pose = [0.6, 0.8, 0, 0, 0, 0, 0, 0]
    ... [controller]
    ... kind = "hybrid"
    ... k = 2.0
    ... delta = 0.3
    ... ''', "tiny.toml")
    >>> s.controller.build()
    HybridHysteresis(k1=2.0, k2=2.0, delta=0.3, h0=None)
    >>> loads_scenario('''[scenario]
    ... name = "bad"
    ... horizon = -1.0''', "bad.toml")
    Traceback (most recent call last):
    ...
    dqhybrid.experiments.scenario.ScenarioError: bad.toml: scenario.horizon = -1.0: expected a number > 0"""
    data = read_toml(text, source, ScenarioError)
    return parse_scenario(data, source)


def builtin_scenarios() -> dict[str, Path]:
    """Shipped scenario files: ``{name: path}`` (file stem), sorted."""
    root = resources.files("dqhybrid.experiments") / "scenarios"
    out = {}
    for entry in root.iterdir():
        if entry.name.endswith(".toml"):
            out[entry.name[:-5]] = Path(str(entry))
    return dict(sorted(out.items()))


def builtin_scenario_path(name: str) -> Path:
    """Path of a shipped scenario by file stem; ``ScenarioError`` listing the names otherwise."""
    table = builtin_scenarios()
    if name not in table:
        raise ScenarioError(f"no shipped scenario named {name!r}; expected one of {list(table)}")
    return table[name]
