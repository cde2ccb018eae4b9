r"""Experiment 5 at the torque level: the Panda asked to hold its pose with ``x_d = -x_m(0)``.

The pose is the one it holds, with the other sign. In each structure (the kinematic
laws through the computed-torque loop; the wrench laws through task-space inverse
dynamics) the hybrid and the discontinuous laws hold still, and the continuous laws
unwind: DQ Robotics' pseudoinverse law at ``x_d = -x_m`` exactly, and the continuous
laws (``h`` frozen at 1; Filipe and Tsiotras's at the wrench level) from ``x_d``
turned by :data:`OFFSET_ANGLE` rad, where ``-1`` is their unstable equilibrium (the
files hold that offset). The hybrid law at the same offset is run as the contrast.
Every run: end-effector rotation travelled, joint travel, ``sqrt(int |tau|^2 dt)``
and the torque saturations. See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.torque._common import arm_run, base_settings

__all__ = ["TorqueHold", "RUNS", "OFFSET_ANGLE", "HOLD_TOL", "FULL_TURN_SLACK", "SHORT_WAY"]

#: The runs: (structure, law) -> scenario file; the "_offset" runs override the offset.
RUNS = {
    "ct.pseudoinverse": "torque_hold_pseudoinverse",
    "ct.continuous": "torque_hold_continuous",
    "ct.discontinuous": "torque_hold_discontinuous",
    "ct.hybrid": "torque_hold_hybrid",
    "ct.hybrid_offset": "torque_hold_hybrid",
    "tsid.continuous": "torque_hold_wrench_continuous",
    "tsid.discontinuous": "torque_hold_wrench_discontinuous",
    "tsid.hybrid": "torque_hold_wrench_hybrid",
    "tsid.hybrid_offset": "torque_hold_wrench_hybrid",
}
#: The offset (rad) of x_d of the continuous laws' files and of the hybrid contrast runs.
OFFSET_ANGLE = 0.01
#: TQ5a: "holds still" is an end-effector rotation and a joint travel below this (rad).
HOLD_TOL = 1e-6
#: TQ5b: "unwinds" is an end-effector rotation of at least ``2 pi - FULL_TURN_SLACK`` rad.
FULL_TURN_SLACK = 0.3
#: TQ5b: the hybrid law from the offset turns the short way: at most this (rad).
SHORT_WAY = 0.05

_HOLDERS = ("ct.discontinuous", "ct.hybrid", "tsid.discontinuous", "tsid.hybrid")
_UNWINDERS = ("ct.pseudoinverse", "ct.continuous", "tsid.continuous")


@register_experiment
class TorqueHold(Experiment[Settings]):
    """Experiment 5 at the torque level (x_d = -x_m), both control structures."""

    name = "torque_hold"
    title = "Experiment 5 at the torque level: the Panda asked to hold x_d = -x_m"
    label = "T5"
    order = 1
    scenarios = tuple(dict.fromkeys(RUNS.values()))

    def n_ticks(self, settings: Settings) -> int:
        return len(RUNS)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        for key, name in RUNS.items():
            scn = self.load(name, **({"plant.desired_offset_angle": OFFSET_ANGLE} if key.endswith("_offset") else {}))
            numbers, ser = arm_run(scn)
            numbers["desired_offset_angle"] = scn.plant.desired_offset_angle
            numbers["controller"] = scn.controller.kind
            measured[key] = numbers
            series[key] = ser
            tick()
        first = self.load(RUNS["ct.hybrid"])
        return self.result(
            "ok",
            base_settings(
                first,
                initial_joints=list(first.plant.initial_joints),  # type: ignore[arg-type]
                offset_angle_rad=OFFSET_ANGLE,
                controllers={k: dict(self.load(v).controller.params) for k, v in RUNS.items()},
                torque_figure_runs=["ct.pseudoinverse", "ct.continuous", "tsid.continuous", "ct.hybrid_offset"],
                animate_runs=["ct.continuous", "ct.hybrid_offset"],
            ),
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| structure.law | offset (rad) | ee rotation (rad) | joint travel (rad) | sqrt(int tau^2) (N m s^0.5) | "
            "saturated samples | final eta |",
            "|---|---|---|---|---|---|---|",
        ]
        for key, m in result.measured.items():
            rows.append(
                f"| {key} | {m['desired_offset_angle']:g} | {m['ee_rotation_travelled']:.4g} | "
                f"{m['joint_travel']:.4g} | {m['torque_effort']:.4g} | {m['torque_saturated_samples']} | "
                f"{m['final_eta']:.4f} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TQ5a": f"x_d = -x_m exactly: the hybrid and the discontinuous laws hold the arm still in both "
            f"structures (end-effector rotation and joint travel < {HOLD_TOL:g} rad)",
            "TQ5b": f"The continuous laws unwind: DQ Robotics' pseudoinverse law at x_d = -x_m, and the continuous "
            f"laws of both structures from x_d turned by {OFFSET_ANGLE:g} rad, turn the hand by >= 2 pi - "
            f"{FULL_TURN_SLACK:g} rad, while the hybrid law from the same offset turns it by <= {SHORT_WAY:g} rad",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        me = result.measured
        st = self.statements()
        m1: dict[str, Any] = {}
        rules1 = []
        for k in _HOLDERS:
            m1[f"{k}.ee_rotation"] = me[k]["ee_rotation_travelled"]
            m1[f"{k}.joint_travel"] = me[k]["joint_travel"]
            rules1 += [
                {"left": f"{k}.ee_rotation", "op": "<", "right": HOLD_TOL},
                {"left": f"{k}.joint_travel", "op": "<", "right": HOLD_TOL},
            ]
        m2: dict[str, Any] = {}
        rules2 = []
        for k in _UNWINDERS:
            m2[f"{k}.ee_rotation"] = me[k]["ee_rotation_travelled"]
            rules2.append({"left": f"{k}.ee_rotation", "op": ">=", "right": 2 * math.pi - FULL_TURN_SLACK})
        for k in ("ct.hybrid_offset", "tsid.hybrid_offset"):
            m2[f"{k}.ee_rotation"] = me[k]["ee_rotation_travelled"]
            rules2.append({"left": f"{k}.ee_rotation", "op": "<=", "right": SHORT_WAY})
        period = result.settings["period_s"]
        return [
            claim("TQ5a", self.name, st["TQ5a"], m1, rules1, period=period),
            claim("TQ5b", self.name, st["TQ5b"], m2, rules2, period=period),
        ]
