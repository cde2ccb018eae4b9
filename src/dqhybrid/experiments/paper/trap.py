r"""The adversarial trap (Mayhew-Sanfelice-Teel): a bounded noise ``e = -alpha sgn(eta)`` near ``eta = 0``.

The discontinuous law stays trapped at ``|eta| <= alpha``; the hybrid law
with ``delta > alpha`` escapes. One run per scenario file at the settings'
sample period; ``alpha``, ``delta`` and the gains are the files'.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import FINAL_ETA
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import agreed, gain_of, series_of

__all__ = ["Trap", "LAWS"]

#: The laws and their scenario files.
LAWS = {"discontinuous": "trap_discontinuous", "hybrid": "trap_hybrid"}


@register_experiment
class Trap(Experiment[PaperSettings]):
    """The adversarial trap: the discontinuous law trapped, the hybrid law (delta > alpha) escapes."""

    name = "trap"
    title = "Adversarial trap (Mayhew-Sanfelice-Teel)"
    label = "trap"
    scenarios = tuple(LAWS.values())

    def n_ticks(self, settings: PaperSettings) -> int:
        return 1

    def _alpha(self) -> float:
        return agreed([dict(self.load(n).noise.params)["alpha"] for n in LAWS.values()], "noise.alpha")

    def _delta(self) -> float:
        return dict(self.load(LAWS["hybrid"]).controller.params)["delta"]

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        series: dict[str, Any] = {}
        measured: dict[str, Any] = {}
        for label, name in LAWS.items():
            r = _runs.run_scenario(self.load(name, **{"sampling.period": settings.period}))
            series[label] = series_of(r)
            t = r.arrays["t"]
            eta = r.arrays["x_e"][:, 0]
            late = t >= t[-1] / 2
            measured[label] = {
                "max_abs_eta_second_half": float(np.max(np.abs(eta[late]))),
                "final_abs_eta": float(abs(eta[-1])),
                "n_switches": r.metrics["n_switches"],
            }
        tick()
        hybrid = self.load(LAWS["hybrid"])
        return self.result(
            "ok",
            {
                "alpha": self._alpha(),
                "delta": self._delta(),
                "k": agreed([gain_of(self.load(n)) for n in LAWS.values()], "the gain k"),
                "initial_eta": float(cast("tuple[float, ...]", hybrid.plant.initial_pose)[0]),
                "horizon_s": hybrid.horizon,
                "period_s": settings.period,
            },
            measured,
            series,
        )

    def statements(self) -> dict[str, str]:
        return {
            "CT": f"Adversarial trap e = -alpha sgn(eta), alpha = {self._alpha():g}: the discontinuous law stays "
            f"trapped (|eta| <= alpha over the second half), the hybrid law (delta = {self._delta():g}) "
            f"escapes (final |eta| >= {FINAL_ETA:g})"
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        m = {
            "discontinuous.max_abs_eta_second_half": result.measured["discontinuous"]["max_abs_eta_second_half"],
            "hybrid.final_abs_eta": result.measured["hybrid"]["final_abs_eta"],
            "alpha": result.settings["alpha"],
        }
        return [
            claim(
                "CT",
                self.name,
                self.statements()["CT"],
                m,
                [
                    {"left": "discontinuous.max_abs_eta_second_half", "op": "<=", "right": "alpha"},
                    {"left": "hybrid.final_abs_eta", "op": ">=", "right": FINAL_ETA},
                ],
            )
        ]
