"""Reading a sweep file: :func:`load_sweep`, :func:`parse_sweep` and each cell's scenario (:func:`cell_scenario`).

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from dqhybrid.control.controllers import CONTROLLERS
from dqhybrid.control.noise import MEASUREMENTS
from dqhybrid.montecarlo.sweep.plan import _check_size, _step_classes, cell_parameters
from dqhybrid.montecarlo.sweep.spec import SweepError, SweepSpec
from dqhybrid.params import Param, Registry
from dqhybrid.streams import NOISE_SOURCES

__all__ = ["load_sweep", "parse_sweep", "cell_scenario"]

_TOP_KEYS = {
    "seed",
    "trials",
    "chunk_trials",
    "chattering_threshold",
    "angle_tol",
    "translation_tol",
    "noise_source",
    "base",
    "grid",
}
_BASE_KEYS = {"controller", "noise", "period", "horizon", "initial", "h0"}
#: The keys of a ``[base]`` with a ``plant`` table (:func:`_parse_any_plant`).
_PLANT_BASE_KEYS = {"plant", "controller", "noise", "reference", "period", "horizon", "initial"}


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file.

    Raises
    ------
    SweepError
        ``FILE:LINE: message`` for malformed TOML; ``FILE: key = value: ...`` for
        unknown keys, wrong types and out-of-range values.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepError(f"{path}: cannot read sweep file: {exc.strerror}") from None
    return parse_sweep(text, source=str(path))


def parse_sweep(text: str, source: str = "<sweep>") -> SweepSpec:
    """Validate the TOML text of a sweep file (see :func:`load_sweep`).

    Examples
    --------
    >>> spec = parse_sweep('''
    ... trials = 10
    ... [base]
    ... controller = { kind = "hybrid", k = 1.0, delta = 0.3 }
    ... noise = { kind = "eta_gaussian", std = 0.1 }
    ... period = 0.01
    ... horizon = 1.0
    ... initial = { kind = "uniform_random" }
    ... [grid]
    ... "controller.delta" = [0.1, 0.3, 0.5]
    ... ''')
    >>> spec.n_cells, cell_parameters(spec, 2)["controller.delta"]
    (3, 0.5)"""
    from dqhybrid.experiments.tomlfile import read_toml

    doc = read_toml(text, source, SweepError)  # the reader of scenario files too

    def fail(key: str, value: object, allowed: str) -> NoReturn:
        raise SweepError(f"{source}: {key} = {value!r}: {allowed}")

    def unknown(prefix: str, d: dict[str, Any], allowed: Iterable[str]) -> None:
        for k in d:
            if k not in allowed:
                fail(f"{prefix}{k}", d[k], f"unknown key; allowed: {', '.join(sorted(allowed))}")

    def num(key: str, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(key, value, "expected a number")
        v = float(value)
        if not math.isfinite(v):
            fail(key, value, "expected a finite number")
        return v

    def integer(key: str, value: object, lo: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(key, value, f"expected an integer >= {lo}")
        if value < lo:
            fail(key, value, f"expected an integer >= {lo}")
        return int(value)

    unknown("", doc, _TOP_KEYS)
    for req in ("base", "trials"):
        if req not in doc:
            fail(req, None, "missing required key")
    seed = integer("seed", doc.get("seed", 0), 0)
    trials = integer("trials", doc["trials"], 1)
    chunk_trials = integer("chunk_trials", doc["chunk_trials"], 1) if "chunk_trials" in doc else None
    thr = integer("chattering_threshold", doc.get("chattering_threshold", 10), 1)
    angle_tol = num("angle_tol", doc.get("angle_tol", 1e-2))
    translation_tol = num("translation_tol", doc.get("translation_tol", 1e-2))
    if angle_tol <= 0:
        fail("angle_tol", doc.get("angle_tol"), "expected > 0")
    if translation_tol <= 0:
        fail("translation_tol", doc.get("translation_tol"), "expected > 0")
    noise_source = doc.get("noise_source", "pcg64")
    if noise_source not in NOISE_SOURCES:
        fail("noise_source", noise_source, f"allowed: {', '.join(NOISE_SOURCES)}")

    def parse_initial(init: object) -> dict[str, Any]:
        """A rigid body's ``base.initial``: a fixed pose or uniformly random poses."""
        if not isinstance(init, dict) or init.get("kind") not in ("fixed", "uniform_random"):
            fail(
                "base.initial.kind",
                init.get("kind") if isinstance(init, dict) else init,
                "allowed: fixed, uniform_random",
            )
        if init["kind"] == "fixed":
            unknown("base.initial.", {k: v for k, v in init.items() if k != "kind"}, {"pose"})
            pose = init.get("pose")
            if not isinstance(pose, list) or len(pose) != 8:
                fail("base.initial.pose", pose, "expected a list of 8 numbers [w, x, y, z, w', x', y', z']")
            pose = [num("base.initial.pose", p) for p in pose]
            from dqhybrid.algebra import is_unit

            if not bool(is_unit(np.array(pose), atol=1e-9)):
                fail("base.initial.pose", pose, "expected a unit dual quaternion (|r| = 1, r.d = 0 to 1e-9)")
            return {"kind": "fixed", "pose": pose}
        unknown("base.initial.", {k: v for k, v in init.items() if k != "kind"}, {"translation_scale"})
        ts = num("base.initial.translation_scale", init.get("translation_scale", 1.0))
        if ts < 0:
            fail("base.initial.translation_scale", ts, "expected translation_scale >= 0")
        return {"kind": "uniform_random", "translation_scale": ts}

    base_in = doc["base"]
    if not isinstance(base_in, dict):
        fail("base", base_in, "expected a table")
    top = {
        "source": source,
        "seed": seed,
        "trials": trials,
        "chunk_trials": chunk_trials,
        "chattering_threshold": thr,
        "angle_tol": angle_tol,
        "translation_tol": translation_tol,
        "noise_source": noise_source,
    }
    if "plant" in base_in:  # any plant and law: validated cell by cell as scenarios (parse_scenario)
        return _parse_any_plant(doc, base_in, top, fail, num, unknown, parse_initial)
    if "reference" in base_in:
        fail("base.reference", base_in["reference"], "expected a base.plant table too (a reference needs a plant)")
    unknown("base.", base_in, _BASE_KEYS | {"plant", "reference"})
    for req in ("controller", "noise", "period", "horizon", "initial"):
        if req not in base_in:
            fail(f"base.{req}", None, "missing required key")

    def expected(key: str, value: object, what: str) -> NoReturn:
        fail(key, value, f"expected {what}")

    def table(key: str, value: object, registry: Registry, kinds: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(value, dict):
            fail(f"base.{key}", value, "expected an inline table with a kind")
        kind = value.get("kind")
        if kind not in kinds:
            fail(
                f"base.{key}.kind",
                kind,
                f"allowed: {', '.join(kinds)} (the kinematic body's compiled ones; any other with a base.plant table)",
            )
        given = registry.check_table(kind, value, f"base.{key}", expected)
        built = registry.build(kind, given)  # the declared defaults filled in, shorthands expanded
        return {"kind": kind, **built.parameters()}

    declared: dict[str, Param] = {}  # "controller.<p>" / "noise.<p>" -> Param, for the grid

    def check_param(key: str, name: str, value: object, table_kind: object) -> Any:
        return declared[name].check_file_value(key, value, expected)

    controller = table(
        "controller",
        base_in["controller"],
        CONTROLLERS,
        tuple(k for k, c in CONTROLLERS.items() if c.kernels and c.output_kind == "body_twist"),
    )
    # a sweep runs on the compiled backend: the models with a compiled kernel
    noise = table("noise", base_in["noise"], MEASUREMENTS, tuple(k for k, m in MEASUREMENTS.items() if m.kernels))
    for prefix, registry, kind in (
        ("controller", CONTROLLERS, controller["kind"]),
        ("noise", MEASUREMENTS, noise["kind"]),
    ):
        for p in registry.schema(kind):
            if p.kind in ("real", "int", "bool") or (p.kind == "choice" and p.name != "kind"):
                declared[f"{prefix}.{p.name}"] = p
    period = num("base.period", base_in["period"])
    if period <= 0:
        fail("base.period", base_in["period"], "expected period > 0")
    horizon = num("base.horizon", base_in["horizon"])
    if horizon <= 0:
        fail("base.horizon", base_in["horizon"], "expected horizon > 0")
    initial = parse_initial(base_in["initial"])
    h0 = base_in.get("h0")
    if h0 is not None:
        if isinstance(h0, bool) or h0 not in (1, -1):
            fail("base.h0", h0, "allowed: 1, -1")
        h0 = float(h0)
    base = {
        "controller": controller,
        "noise": noise,
        "period": period,
        "horizon": horizon,
        "initial": initial,
        "h0": h0,
    }

    grid = _parse_grid(
        doc, ["period", "horizon", *declared], fail, num, lambda key, v: check_param(f"grid.{key}", key, v, None)
    )
    spec = SweepSpec(
        source=source,
        seed=seed,
        trials=trials,
        chunk_trials=chunk_trials,
        chattering_threshold=thr,
        angle_tol=angle_tol,
        translation_tol=translation_tol,
        base=base,
        grid=tuple(grid),
        noise_source=noise_source,
    )
    _check_size(spec, fail)
    return spec


#: Plant keys of a scenario's ``[plant]`` that a rigid body's sweep takes from ``base.initial`` instead.
_POSE_STATE_KEYS = ("initial_pose", "project_initial_pose", "unit_tolerance")


def _parse_any_plant(
    doc: dict[str, Any],
    base_in: dict[str, Any],
    top: dict[str, Any],
    fail: Callable[[str, object, str], NoReturn],
    num: Callable[[str, object], float],
    unknown: Callable[[str, dict[str, Any], Iterable[str]], None],
    parse_initial: Callable[[object], dict[str, Any]],
) -> SweepSpec:
    """A sweep whose ``[base]`` has a ``plant`` table: every cell is a scenario (see the module docstring).

    The base and every grid value (substituted into the base alone) are validated by
    :func:`dqhybrid.experiments.scenario.parse_scenario`, the validator of ``dqhybrid run``;
    its one-line message is given with the sweep file's key (``base.plant.mass``, ``grid.plant.mass``).
    """
    from dqhybrid.control import CONTROLLERS as controllers
    from dqhybrid.control import MEASUREMENTS as measurements
    from dqhybrid.experiments.scenario import ScenarioError
    from dqhybrid.systems import PLANTS

    unknown("base.", base_in, _PLANT_BASE_KEYS)
    for req in ("controller", "period", "horizon"):
        if req not in base_in:
            fail(f"base.{req}", None, "missing required key")
    plant_in = base_in["plant"]
    if not isinstance(plant_in, dict) or not isinstance(plant_in.get("kind"), str):
        fail("base.plant", plant_in, 'expected an inline table with a kind, e.g. { kind = "rigid_body_dynamics" }')
    kind = plant_in["kind"]
    if kind not in PLANTS:
        fail("base.plant.kind", kind, f"allowed: {', '.join(PLANTS)}")
    arm = not PLANTS[kind].pose_start  # its start is its plant table's (an arm's joints), not a drawn pose
    if arm:
        if "initial" in base_in:
            fail(
                "base.initial",
                base_in["initial"],
                'an arm starts from its plant table: plant.initial_joints (a list, or "random": drawn per trial) '
                "or plant.initial_pose (inverse kinematics)",
            )
        initial = None
    else:
        for k in _POSE_STATE_KEYS:
            if k in plant_in:
                fail(
                    f"base.plant.{k}",
                    plant_in[k],
                    'a rigid body starts from base.initial ({ kind = "fixed", pose = [...] } or uniform_random)',
                )
        if "initial" not in base_in:
            fail("base.initial", None, "missing required key")
        initial = parse_initial(base_in["initial"])
    period = num("base.period", base_in["period"])
    horizon = num("base.horizon", base_in["horizon"])
    for key, v in (("period", period), ("horizon", horizon)):
        if v <= 0:
            fail(f"base.{key}", base_in[key], f"expected {key} > 0")
    noise_in = base_in.get("noise", {"kind": "none"})
    base: dict[str, Any] = {
        "plant": plant_in,
        "controller": base_in["controller"],
        "noise": noise_in,
        "reference": base_in.get("reference"),
        "period": period,
        "horizon": horizon,
        "initial": initial,
        "h0": None,
    }
    source = top["source"]

    def validate(b: dict[str, Any], grid_key: str | None = None, value: object = None) -> Any:
        try:
            return _cell_scenario_of(b, top["seed"], source)
        except ScenarioError as exc:
            raise SweepError(_sweep_message(str(exc), source, grid_key, value)) from None

    scn = validate(base)
    varies = scn.plant.build().start_varies(scn.plant.start_values)
    if arm and not varies:  # the one start of every trial, found now (not mid-sweep)
        from dqhybrid.experiments.run import initial_state

        try:
            initial_state(scn, scn.plant.build(controllers[scn.controller.kind].output_kind), top["seed"])
        except ScenarioError as exc:  # "NAME: plant.initial_joints: Expected ..." or "NAME: inverse kinematics of ..."
            how, _, detail = str(exc).removeprefix(f"{scn.name}: ").partition(": ")
            key = "initial_pose" if "initial_pose" in how else "initial_joints"
            by = "by inverse kinematics: " if key == "initial_pose" else ""
            fail(f"base.plant.{key}", plant_in.get(key), by + detail)
    # the grid's keys: period, horizon and the declared parameters of the base's plant, law and noise
    allowed = ["period", "horizon"]
    for prefix, registry, k in [
        ("plant", PLANTS, kind),
        ("controller", controllers, scn.controller.kind),
        *(
            [(f"noise[{i}]", measurements, n.kind) for i, n in enumerate(scn.noise.chain)]
            if scn.noise.chain
            else [("noise", measurements, scn.noise.kind)]
        ),
    ]:
        allowed += [
            f"{prefix}.{q.name}"
            for q in registry.schema(k)
            if q.kind in ("real", "int", "bool") or (q.kind == "choice" and q.name != "kind")
        ]

    def checked_value(key: str, v: object) -> object:
        validate(_substituted(base, ((key, v),)), key, v)  # the cell with this value alone, as a scenario
        return v

    grid = _parse_grid(doc, allowed, fail, num, checked_value)
    spec = SweepSpec(base=base, grid=tuple(grid), **top)
    _check_size(spec, fail)  # (the work first: a too large sweep is refused in those words)
    grid_keys = {k for k, _ in spec.grid}
    for period, horizon, _ in _step_classes(spec):  # every (period, horizon) of the grid, as scenarios
        if (period, horizon) != (base["period"], base["horizon"]):
            key = "period" if "period" in grid_keys else "horizon"
            validate(
                _substituted(base, (("period", period), ("horizon", horizon))),
                key,
                period if key == "period" else horizon,
            )
    return spec


def _parse_grid(
    doc: dict[str, Any],
    allowed: list[str],
    fail: Callable[[str, object, str], NoReturn],
    num: Callable[[str, object], float],
    check: Callable[[str, object], object],
) -> list[tuple[str, tuple[Any, ...]]]:
    """The ``[grid]`` table as ``[(key, values)]``: keys among ``allowed``, non-empty lists, periods and
    horizons positive numbers, every other value as ``check(key, value)`` returns it (or refuses it)."""
    grid_in = doc.get("grid", {})
    if not isinstance(grid_in, dict):
        fail("grid", grid_in, "expected a table")
    grid: list[tuple[str, tuple[Any, ...]]] = []
    for key, values in grid_in.items():
        if key not in allowed:
            fail(f"grid.{key}", values, f"unknown key; allowed: {', '.join(allowed)}")
        if not isinstance(values, list) or not values:
            fail(f"grid.{key}", values, "expected a non-empty list")
        checked: list[Any] = []
        for v in values:
            if key in ("period", "horizon"):
                f = num(f"grid.{key}", v)
                if f <= 0:
                    fail(f"grid.{key}", v, f"expected {key} > 0")
                checked.append(f)
            else:
                checked.append(check(key, v))
        grid.append((key, tuple(checked)))
    return grid


def _substituted(base: dict[str, Any], values: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A copy of a plant sweep's ``base`` with grid values (``"plant.mass"``, ``"noise[1].std"``, ...) set."""
    import copy

    b = copy.deepcopy(base)
    for key, v in values:
        if key in ("period", "horizon"):
            b[key] = v
            continue
        section, name = key.split(".", 1)
        if section.startswith("noise["):
            b["noise"][int(section[6:-1])][name] = v
        else:
            b[section][name] = v
    return b


def _scenario_data(base: dict[str, Any], seed: int) -> dict[str, Any]:
    """The scenario document (as :func:`~dqhybrid.experiments.scenario.parse_scenario` takes) of a cell's base."""
    plant = dict(base["plant"])
    init = base["initial"]
    if init is not None:  # a rigid body: its pose from base.initial (a placeholder for the random ones)
        plant["initial_pose"] = list(init["pose"]) if init["kind"] == "fixed" else [1.0] + [0.0] * 7
    data: dict[str, Any] = {
        "scenario": {"name": "sweep_cell", "horizon": base["horizon"], "seed": seed},
        "plant": plant,
        "controller": base["controller"],
        "sampling": {"mode": "sampled", "period": base["period"]},
        "noise": base["noise"],
    }
    if base["reference"] is not None:
        data["reference"] = base["reference"]
    return data


def _cell_scenario_of(base: dict[str, Any], seed: int, source: str) -> Any:
    from dqhybrid.experiments.scenario import parse_scenario

    return parse_scenario(_scenario_data(base, seed), source)


#: A scenario key and the sweep file's key that sets it (the others are ``base.<key>``).
_SCENARIO_KEYS = {"scenario.horizon": "base.horizon", "sampling.period": "base.period"}


def _sweep_message(msg: str, source: str, grid_key: str | None, value: object) -> str:
    """A :class:`~dqhybrid.experiments.scenario.ScenarioError` of a cell, worded with the sweep file's keys."""
    body = msg.removeprefix(f"{source}: ")
    m = re.match(r"([A-Za-z_][\w.\[\]]*) = (.*)$", body, re.S)
    if m is None:
        return f"{source}: base: {body}"
    key = m.group(1)
    if key == "plant.initial_pose":
        key = "base.initial.pose"
    else:
        key = _SCENARIO_KEYS.get(key, f"base.{key}")
    if grid_key is not None:
        if key == f"base.{grid_key}":
            return f"{source}: grid.{grid_key} = {m.group(2)}"
        return f"{source}: {key} = {m.group(2)} (in the cells of grid.{grid_key} = {value!r})"
    return f"{source}: {key} = {m.group(2)}"


def cell_scenario(spec: SweepSpec, cell_index: int) -> Any:
    """The :class:`~dqhybrid.experiments.scenario.Scenario` of a cell of a sweep with a ``plant`` table.

    Its initial pose is the fixed one, or the identity for ``uniform_random`` (each trial's is drawn:
    :func:`sweep_trials`). Raises ``ValueError`` for a sweep without a ``plant`` table.
    """
    if spec.base.get("plant") is None:
        raise ValueError("cell_scenario: the sweep has no base.plant table (the kinematic body's format)")
    p = cell_parameters(spec, cell_index)
    grid = [(k, p[k]) for k, _ in spec.grid]
    return _cell_scenario_of(_substituted(spec.base, grid), spec.seed, spec.source)
