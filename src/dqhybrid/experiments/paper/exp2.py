r"""Experiment 2 (Fig. 3): eta over time for both laws under the printed noise "standard deviation 0.1".

Representative runs of both laws under both noise readings for the figure,
and the sensitivity study for the claims (convergence: rotation error
``<= ANGLE_TOL`` rad and ``|p| <= TRANSLATION_TOL`` for the rest of the horizon).

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import MonteCarloClaim, monte_carlo_claims
from dqhybrid.experiments.core.criteria import (
    ANGLE_TOL,
    CALM,
    CHATTERING,
    FRACTION,
    READINGS,
    TRANSLATION_TOL,
    PrintedNoise,
    percent,
)
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import (
    initial_state_info,
    period_key,
    sensitivity,
    sensitivity_table,
    sensitivity_ticks,
    series_of,
)

__all__ = ["Exp2", "PRINTED_NOISE", "LAWS"]

#: The paper's noise number of experiment 2; the files write it under the std reading.
PRINTED_NOISE = PrintedNoise(
    0.1,
    "standard deviation {printed:g}",
    "a standard deviation",
    files=(("exp2_discontinuous", "std"), ("exp2_hybrid", "std")),
)
#: The laws and their scenario files.
LAWS = {"discontinuous": "exp2_discontinuous", "hybrid": "exp2_hybrid"}


def _specs() -> list[MonteCarloClaim]:
    of_seeds = f">= {percent(FRACTION)} of seeds"
    return [
        MonteCarloClaim(
            "C2a",
            'Fig. 3, "the discontinuous sign-based approach is particularly sensitive to measurement '
            f'noises": the discontinuous law chatters ({CHATTERING} in {of_seeds})',
            ("frac_chattering",),
            [{"left": "discontinuous.frac_chattering", "op": ">=", "right": FRACTION}],
        ),
        MonteCarloClaim(
            "C2b",
            'Fig. 3, "absence of chattering ... from the hybrid feedback solution": the hybrid law does '
            f"not chatter ({CALM} in {of_seeds}) and converges to +-1 ({ANGLE_TOL:g} rad, "
            f"{TRANSLATION_TOL:g}) in {of_seeds}",
            ("frac_calm", "frac_converged"),
            [
                {"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION},
                {"left": "hybrid.frac_converged", "op": ">=", "right": FRACTION},
            ],
        ),
    ]


@register_experiment
class Exp2(Experiment[PaperSettings]):
    """Experiment 2: eta over time for both laws (Fig. 3)."""

    name = "exp2"
    title = "Experiment 2: eta over time (Fig. 3)"
    label = "#2"
    scenarios = tuple(LAWS.values())
    printed_noise = PRINTED_NOISE

    def n_ticks(self, settings: PaperSettings) -> int:
        return 1 + sensitivity_ticks(settings, len(LAWS))

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        PRINTED_NOISE.check(self)
        scen = {label: self.load(name) for label, name in LAWS.items()}
        series = {}
        for reading in READINGS:
            for label, scn in scen.items():
                r = _runs.run_scenario(
                    self.load(scn.name, **{"noise.std": PRINTED_NOISE.std(reading), "sampling.period": settings.period})
                )
                series[f"{label}/{reading}"] = series_of(r)
        tick()
        sens = sensitivity(scen, PRINTED_NOISE, settings, tick, ANGLE_TOL, TRANSLATION_TOL)
        hybrid = scen["hybrid"]
        return self.result(
            "ok",
            {
                "controllers": {k: dict(v.controller.params) for k, v in scen.items()},
                "horizon_s": hybrid.horizon,
                "initial_state": initial_state_info(hybrid),
                "noise_printed": PRINTED_NOISE.printed,
                "noise_std_by_reading": PRINTED_NOISE.std_by_reading(),
                "convergence_criterion": f"rotation error <= {ANGLE_TOL:g} rad and |p| <= {TRANSLATION_TOL:g} for the "
                "rest of the horizon",
                "period_s": settings.period,
            },
            {"sensitivity": sens, "default_period": period_key(settings.period)},
            series,
        )

    def report_tables(self, result: ExperimentResult) -> list[str]:
        """The sensitivity table (whatever the status), then :meth:`tables`."""
        return sensitivity_table(result) + super().report_tables(result)

    def statements(self) -> dict[str, str]:
        return {s.id: s.statement for s in _specs()}

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        return monte_carlo_claims(result, _specs())
