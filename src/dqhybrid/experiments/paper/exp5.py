r"""Experiment 5 (Figs. 6-8): a manipulator asked to hold its pose with ``x_d = -x_m(0)`` exactly.

Main runs, one per scenario file, all at ``x_d = -x_m(0)`` exactly, no
noise, at the settings' ``exp5_period``: DQ Robotics' pseudoinverse law
(the continuous law of a manipulator), the hybrid law with ``h`` frozen at 1
("continuous"), the discontinuous and the hybrid laws. Secondary variant
(``*_offset``): the rigid-body laws with ``x_d`` turned by
:data:`OFFSET_ANGLE` rad, which shows that ``-1`` is an unstable equilibrium
of the ``h = 1`` law.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import FINAL_ETA, number
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import agreed, gain_of, series_of

__all__ = ["Exp5", "LAWS", "OFFSET_ANGLE", "FULL_TURN_SLACK", "MAX_STEP_ROTATION", "HOLD_TOL"]

#: The laws and their scenario files.
LAWS = {
    "pseudoinverse": "exp5_pseudoinverse",
    "continuous": "exp5_continuous",
    "discontinuous": "exp5_discontinuous",
    "hybrid": "exp5_hybrid",
}
#: Offset of the desired pose (rad) in the secondary variant; no scenario file holds it (the files
#: set ``plant.desired_offset_angle = 0``, the paper's setting), so the variant overrides that key.
OFFSET_ANGLE = 0.01
#: C5a: "about a full turn" is at least ``2 pi - FULL_TURN_SLACK`` rad of end-effector rotation.
FULL_TURN_SLACK = 0.3
#: C5a: the motion is resolved if no sample turns the end effector by more than this (rad).
MAX_STEP_ROTATION = 0.25
#: C5b: "holds its pose": rotation and translation travelled and joint excursion at most this.
HOLD_TOL = 1e-9
_KEYS = (
    "rotation_travelled",
    "ee_rotation_travelled",
    "ee_translation_travelled",
    "ee_max_step_rotation",
    "joint_travel",
    "max_joint_excursion",
    "n_switches",
)

_C5A = (
    '"The continuous feedback controller failed to maintain the same end-effector configuration, exhibiting '
    'the unwinding phenomenon which yields needless motions": at x_d = -x_m exactly the continuous law '
    f"turns the end effector through about a full turn (rotation travelled >= 2 pi - {FULL_TURN_SLACK:g} rad, "
    f"ending at eta >= {FINAL_ETA:g}, with <= {MAX_STEP_ROTATION:g} rad per sample so the motion is resolved)"
)
_C5B = (
    '"The discontinuous and hybrid feedback controllers successfully hold the same end-effector pose": at '
    "x_d = -x_m exactly their end-effector rotation and translation travelled and joint excursion are "
    f"<= {number(HOLD_TOL)}"
)


@register_experiment
class Exp5(Experiment[PaperSettings]):
    """Experiment 5: manipulator holding its pose with x_d = -x_m (Figs. 6-8)."""

    name = "exp5"
    title = "Experiment 5: manipulator holding its pose with x_d = -x_m (Figs. 6-8)"
    label = "#5"
    scenarios = tuple(LAWS.values())

    def n_ticks(self, settings: PaperSettings) -> int:
        return 1

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        period = {"sampling.period": settings.exp5_period}
        runs = {label: _runs.run_scenario(self.load(name, **period)) for label, name in LAWS.items()}
        for label, name in LAWS.items():
            if label != "pseudoinverse":
                runs[f"{label}_offset"] = _runs.run_scenario(
                    self.load(name, **period, **{"plant.desired_offset_angle": OFFSET_ANGLE})
                )
        tick()
        measured, series = {}, {}
        for label, r in runs.items():
            m = r.metrics
            measured[label] = {
                **{k: m[k] for k in _KEYS},
                "final_eta": float(r.arrays["x_e"][-1, 0]),
                "initial_eta": float(r.arrays["x_e"][0, 0]),
            }
            series[label] = series_of(r, extra=("theta", "x_m", "x_d"))
        scen = [self.load(name) for name in LAWS.values()]
        hybrid = self.load(LAWS["hybrid"])
        return self.result(
            "ok",
            {
                "robot": agreed([s.plant.robot for s in scen], "plant.robot"),
                "gains": agreed([gain_of(s) for s in scen], "the gain k"),
                "delta": dict(hybrid.controller.params)["delta"],
                "initial_joints": runs["hybrid"].info.get("initial_joints"),
                "desired_pose": "x_d = -x_m(0) exactly (main runs)",
                "variant": f"*_offset: the rigid-body laws with x_d = -x_m(0) exp(1/2 {OFFSET_ANGLE} i) "
                f"(turned by {OFFSET_ANGLE} rad about the end effector's x axis)",
                "desired_offset_angle_rad": OFFSET_ANGLE,
                "horizon_s": hybrid.horizon,
                "period_s": settings.exp5_period,
                "noise": agreed([s.noise.kind for s in scen], "noise.kind"),
                "damping": agreed([s.plant.damping for s in scen], "plant.damping"),
            },
            measured,
            series,
        )

    def statements(self) -> dict[str, str]:
        return {"C5a": _C5A, "C5b": _C5B}

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        me = result.measured
        out = []
        offset = result.settings["desired_offset_angle_rad"]
        readings = (
            ("pseudoinverse", "continuous law = DQ Robotics' pseudoinverse law", True),
            ("continuous", "continuous law = hybrid law with h frozen at 1", True),
            (
                "continuous_offset",
                f"continuous law = hybrid law with h frozen at 1, x_d offset by {offset:g} rad (variant)",
                False,
            ),
        )
        for label, reading, main in readings:
            if label not in me:
                continue
            m = {
                k: me[label][k]
                for k in (
                    "ee_rotation_travelled",
                    "final_eta",
                    "ee_max_step_rotation",
                    "max_joint_excursion",
                    "initial_eta",
                )
            }
            out.append(
                claim(
                    "C5a",
                    self.name,
                    _C5A,
                    m,
                    [
                        {"left": "ee_rotation_travelled", "op": ">=", "right": 2.0 * math.pi - FULL_TURN_SLACK},
                        {"left": "final_eta", "op": ">=", "right": FINAL_ETA},
                        {"left": "ee_max_step_rotation", "op": "<=", "right": MAX_STEP_ROTATION},
                    ],
                    reading,
                    None,
                    main=main,
                )
            )
        m = {
            f"{c}.{k}": me[c][k]
            for c in ("discontinuous", "hybrid")
            for k in ("ee_rotation_travelled", "ee_translation_travelled", "max_joint_excursion")
        }
        out.append(claim("C5b", self.name, _C5B, m, [{"left": k, "op": "<=", "right": HOLD_TOL} for k in m]))
        return out
