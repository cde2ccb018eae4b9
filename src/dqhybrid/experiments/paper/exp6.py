r"""Experiment 6 (Fig. 9): the manipulator under the printed noise ``N(0, 0.09)`` on eta.

The full manipulator loop of both laws under the variance reading (Fig. 9
and the manipulator numbers), and a Monte Carlo of the end effector's error
kinematics ``q_e' = 1/2 q_e w`` from ``q_e(0) = x_d* x0`` (exact under the
kinematic controller away from singularities) for the claims. Convergence:
``|eta| >= 0.9`` for the rest of the horizon (the gain is slow).

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import MonteCarloClaim, monte_carlo_claims
from dqhybrid.experiments.core.criteria import (
    CALM,
    CHATTERING,
    CONFIDENCE,
    DELAY_KEYS,
    DELAY_ONLY_DISCONTINUOUS,
    DELAYED_DISCONTINUOUS,
    ETA_CONVERGED,
    ETA_CONVERGED_ANGLE,
    FRACTION,
    PrintedNoise,
    percent,
)
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import (
    agreed,
    cross_law,
    gain_of,
    initial_state_info,
    period_key,
    sensitivity,
    sensitivity_table,
    sensitivity_ticks,
    series_of,
)
from dqhybrid.experiments.run import MissingComponentError

__all__ = ["Exp6", "PRINTED_NOISE", "LAWS", "MANIPULATOR_READING"]

#: The paper's noise number of experiment 6; the files write it under the variance reading.
PRINTED_NOISE = PrintedNoise(
    0.09, "N(0, {printed:g}), no word", None, files=(("exp6_discontinuous", "variance"), ("exp6_hybrid", "variance"))
)
#: The laws and their scenario files.
LAWS = {"discontinuous": "exp6_discontinuous", "hybrid": "exp6_hybrid"}
#: The reading of the full manipulator runs (Fig. 9).
MANIPULATOR_READING = "variance"


def _specs() -> list[MonteCarloClaim]:
    return [
        MonteCarloClaim(
            "C6a",
            '"The problematic noise influence is restricted to the discontinuous controller, resulting in '
            'undesired chattering" and "a trajectory without chattering" for the hybrid law: discontinuous '
            f"{CHATTERING} in >= {percent(FRACTION)} of seeds, hybrid {CALM} in >= {percent(FRACTION)}",
            ("frac_chattering", "frac_calm"),
            [
                {"left": "discontinuous.frac_chattering", "op": ">=", "right": FRACTION},
                {"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION},
            ],
        ),
        MonteCarloClaim(
            "C6b",
            '"... and delaying the closed-loop convergence", restricted to the discontinuous law: its median '
            f"time to |eta| >= {ETA_CONVERGED:g} under noise exceeds its noise-free time by > the "
            f"{percent(CONFIDENCE)} half-width of the median, and the hybrid law's delay is smaller or not "
            "significantly > 0",
            DELAY_KEYS,
            [DELAYED_DISCONTINUOUS, DELAY_ONLY_DISCONTINUOUS],
            cross_law,
        ),
    ]


@register_experiment
class Exp6(Experiment[PaperSettings]):
    """Experiment 6: manipulator under noise (Fig. 9)."""

    name = "exp6"
    title = "Experiment 6: manipulator under noise (Fig. 9)"
    label = "#6"
    scenarios = tuple(LAWS.values())
    printed_noise = PRINTED_NOISE

    def n_ticks(self, settings: PaperSettings) -> int:
        return 1 + sensitivity_ticks(settings, len(LAWS))

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        from dqhybrid.algebra import conj, mul

        PRINTED_NOISE.check(self)
        scen = {label: self.load(name) for label, name in LAWS.items()}
        x0 = np.array(agreed([s.plant.initial_pose for s in scen.values()], "plant.initial_pose"))
        xd = np.array(agreed([s.plant.desired_pose for s in scen.values()], "plant.desired_pose"))
        e0 = mul(conj(xd), x0)  # the error's kinematics are those of a rigid body (exact kinematic control)
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        status = "ok"
        try:
            for label, scn in scen.items():
                r = _runs.run_scenario(
                    self.load(
                        scn.name,
                        **{
                            "sampling.period": settings.manipulator_period,
                            "noise.std": PRINTED_NOISE.std(MANIPULATOR_READING),
                        },
                    )
                )
                m = r.metrics
                measured[f"manipulator_{label}"] = {
                    "n_switches": m["n_switches"],
                    "final_eta": float(r.arrays["x_e"][-1, 0]),
                    "joint_travel": m["joint_travel"],
                }
                series[label] = series_of(r, extra=("theta", "x_m", "x_d"))
                if label == "hybrid":
                    measured["inverse_kinematics_residual"] = r.info.get("inverse_kinematics_residual")
        except MissingComponentError as exc:
            status = f"partial (manipulator runs not run: missing component: {exc})"
        tick()
        sens = sensitivity(scen, PRINTED_NOISE, settings, tick, ETA_CONVERGED_ANGLE, math.inf, x0=e0)
        measured.update({"sensitivity": sens, "default_period": period_key(settings.period)})
        hybrid = scen["hybrid"]
        return self.result(
            status,
            {
                "robot": agreed([s.plant.robot for s in scen.values()], "plant.robot"),
                "controllers": {k: dict(v.controller.params) for k, v in scen.items()},
                "initial_state": initial_state_info(hybrid),
                "desired_pose": list(xd),
                "initial_error": list(e0),
                "horizon_s": hybrid.horizon,
                "noise_printed": PRINTED_NOISE.printed,
                "noise_std_by_reading": PRINTED_NOISE.std_by_reading(),
                "manipulator_period_s": settings.manipulator_period,
                "period_s": settings.period,
                "monte_carlo_plant": "the end effector's error kinematics q_e' = 1/2 q_e w (exact under the "
                "kinematic controller away from singularities), from q_e(0) = x_d* x_0",
                "convergence_criterion": f"|eta| >= {ETA_CONVERGED:g} for the rest of the horizon "
                f"(k = {gain_of(hybrid):g} is slow)",
            },
            measured,
            series,
        )

    def judgeable(self, result: ExperimentResult) -> bool:
        """The claims need only the Monte Carlo study (the manipulator runs are for Fig. 9)."""
        return "sensitivity" in result.measured

    def report_tables(self, result: ExperimentResult) -> list[str]:
        """The sensitivity table (whatever the status), then :meth:`tables`."""
        return sensitivity_table(result) + super().report_tables(result)

    def statements(self) -> dict[str, str]:
        return {s.id: s.statement for s in _specs()}

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        return monte_carlo_claims(result, _specs())
