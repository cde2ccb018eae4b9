r"""Experiment 1 (Figs. 1-2): the discontinuous law chatters under noise near ``eta = 0``, the hybrid law does not.

Both laws from the printed ``x0`` (projected), the gains and ``delta`` of
the scenario files, the printed noise ``N(0, 0.16)`` under both readings:
representative runs (one seed per law and reading, and each law's
noise-free run) for the figures and the translation claim, and the
sensitivity study (every sample period, ``n_seeds`` seeds) for the rest.
Convergence here is ``|eta| >= 0.9`` for the rest of the horizon: the
gains are too slow for tighter tolerances within the horizon.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import MonteCarloClaim, claim, monte_carlo_claims
from dqhybrid.experiments.core.criteria import (
    CALM,
    CHATTERING,
    CONFIDENCE,
    DELAY_KEYS,
    DELAYED_DISCONTINUOUS,
    ETA_CONVERGED,
    ETA_CONVERGED_ANGLE,
    FRACTION,
    READINGS,
    PrintedNoise,
    percent,
)
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import (
    cross_law,
    gain_of,
    initial_state_info,
    period_key,
    sensitivity,
    sensitivity_table,
    sensitivity_ticks,
    series_of,
)

__all__ = ["Exp1", "PRINTED_NOISE", "LAWS", "LAST_SWITCH_WINDOW_S", "TRANSLATION_EXCESS_MIN"]

#: The paper's noise number of experiment 1, and the scenario files that write it under each reading.
PRINTED_NOISE = PrintedNoise(
    0.16,
    "N(0, {printed:g}), called a variance",
    "a variance",
    files=(
        ("exp1_discontinuous", "variance"),
        ("exp1_hybrid", "variance"),
        ("exp1_discontinuous_std_reading", "std"),
        ("exp1_hybrid_std_reading", "std"),
    ),
)
#: The laws and their scenario files (run with the std of each reading).
LAWS = {"discontinuous": "exp1_discontinuous", "hybrid": "exp1_hybrid"}
#: "Chattering for up to 20 seconds": the median time of the last switch lies in this window (s).
LAST_SWITCH_WINDOW_S = (10.0, 30.0)
#: The translation claim: the discontinuous law's path of p(t) is longer than its noise-free one by more.
TRANSLATION_EXCESS_MIN = 0.05


def _specs() -> list[MonteCarloClaim]:
    lo, hi = LAST_SWITCH_WINDOW_S
    of_seeds = f">= {percent(FRACTION)} of seeds"
    return [
        MonteCarloClaim(
            "C1a",
            f"Discontinuous law, noise near eta = 0: chattering ({CHATTERING}) in {of_seeds}",
            ("frac_chattering",),
            [{"left": "discontinuous.frac_chattering", "op": ">=", "right": FRACTION}],
        ),
        MonteCarloClaim(
            "C1b",
            '"The excess of switches causing chattering for up to 20 seconds": the discontinuous law\'s '
            f"median time of its last switch is in [{lo:g}, {hi:g}] s",
            ("last_switch_median",),
            [
                {"left": "discontinuous.last_switch_median", "op": ">=", "right": lo},
                {"left": "discontinuous.last_switch_median", "op": "<=", "right": hi},
            ],
        ),
        MonteCarloClaim(
            "C1c",
            '"... and the consequent convergence lag": the noise delays the discontinuous law\'s '
            f"convergence (|eta| >= {ETA_CONVERGED:g}) relative to its own noise-free run: median time under "
            f"noise minus noise-free time > the {percent(CONFIDENCE)} half-width of the median",
            DELAY_KEYS,
            [DELAYED_DISCONTINUOUS],
            cross_law,
        ),
        MonteCarloClaim(
            "C1d",
            '"The proposed hybrid feedback controller ensures a robust performance without chattering": '
            f"under the same noise the hybrid law does not chatter ({CALM} in {of_seeds}) and converges "
            f"(|eta| >= {ETA_CONVERGED:g}) in {of_seeds}",
            ("frac_calm", "frac_converged"),
            [
                {"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION},
                {"left": "hybrid.frac_converged", "op": ">=", "right": FRACTION},
            ],
        ),
    ]


_C1E = (
    '"The chattering influence ... may also impact on the resulting trajectory of the translation": the '
    "discontinuous law's path length of p(t) (body frame, in R^3) under noise exceeds its noise-free one by "
    f"> {percent(TRANSLATION_EXCESS_MIN)} (representative seed; the hybrid law's excess is shown, not judged)"
)


@register_experiment
class Exp1(Experiment[PaperSettings]):
    """Experiment 1: chattering of the discontinuous law vs none for the hybrid law (Figs. 1-2)."""

    name = "exp1"
    title = "Experiment 1: chattering vs none (Figs. 1-2)"
    label = "#1"
    scenarios = tuple(LAWS.values()) + ("exp1_discontinuous_std_reading", "exp1_hybrid_std_reading")
    printed_noise = PRINTED_NOISE
    horizon_note = "stated"

    def n_ticks(self, settings: PaperSettings) -> int:
        return len(READINGS) + sensitivity_ticks(settings, len(LAWS))

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        PRINTED_NOISE.check(self)
        scen = {label: self.load(name) for label, name in LAWS.items()}
        series = {}
        for reading in READINGS:
            std = PRINTED_NOISE.std(reading)
            for label, scn in scen.items():
                r = _runs.run_scenario(self.load(scn.name, **{"noise.std": std, "sampling.period": settings.period}))
                series[f"{label}/{reading}"] = series_of(r)
            tick()
        sens = sensitivity(scen, PRINTED_NOISE, settings, tick, ETA_CONVERGED_ANGLE, math.inf)
        measured: dict[str, Any] = {"sensitivity": sens, "default_period": period_key(settings.period)}
        # translation disturbance: from the representative runs (one seed per law and reading),
        # against the same law's noise-free run
        for label, scn in scen.items():
            r = _runs.run_scenario(self.load(scn.name, noise={"kind": "none"}, **{"sampling.period": settings.period}))
            series[f"{label}/noise_free"] = series_of(r)
        for reading in (*READINGS, "noise_free"):
            for label in scen:
                p = series[f"{label}/{reading}"]["translation_body"]  # path length in R^3: the wiggles count
                measured[f"translation_path_{label}_{reading}"] = float(
                    np.sum(np.linalg.norm(np.diff(p, axis=0), axis=-1))
                )
                measured[f"translation_final_{label}_{reading}"] = float(np.linalg.norm(p[-1]))
        hybrid = scen["hybrid"]
        return self.result(
            "ok",
            {
                "controllers": {k: dict(v.controller.params) for k, v in scen.items()},
                "horizon_s": hybrid.horizon,
                "delta": dict(hybrid.controller.params)["delta"],
                "initial_state": initial_state_info(hybrid),
                "noise_printed": PRINTED_NOISE.printed,
                "noise_std_by_reading": PRINTED_NOISE.std_by_reading(),
                "convergence_criterion": f"|eta| >= {ETA_CONVERGED:g} for the rest of the horizon (rotation error "
                f"<= {ETA_CONVERGED_ANGLE:.2f} rad); translation not required "
                f"(k = {gain_of(hybrid):g})",
                "representative_seed": hybrid.seed,
                "period_s": settings.period,
            },
            measured,
            series,
        )

    def report_tables(self, result: ExperimentResult) -> list[str]:
        """The sensitivity table (whatever the status), then :meth:`tables`."""
        return sensitivity_table(result) + super().report_tables(result)

    def statements(self) -> dict[str, str]:
        return {**{s.id: s.statement for s in _specs()}, "C1e": _C1E}

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        out = monte_carlo_claims(result, _specs())
        for reading in READINGS:
            m = {
                f"{law}.{k}": result.measured[f"translation_path_{law}_{rd}"]
                for law in LAWS
                for k, rd in (("translation_path", reading), ("translation_path_noise_free", "noise_free"))
            }
            for law in LAWS:
                m[f"{law}.translation_path_excess"] = (
                    m[f"{law}.translation_path"] / m[f"{law}.translation_path_noise_free"] - 1.0
                )
            out.append(
                claim(
                    "C1e",
                    self.name,
                    _C1E,
                    m,
                    [{"left": "discontinuous.translation_path_excess", "op": ">", "right": TRANSLATION_EXCESS_MIN}],
                    reading,
                    float(result.measured["default_period"]),
                )
            )
        return out
