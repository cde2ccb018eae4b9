r"""A delta x noise robustness map of the hybrid pose law at the dynamic level (compiled backend).

The law, body, initial state and noise models of ``dyn_map_hybrid.toml``
(on the discontinuity ``eta0 = 0``, ``h0 = 1``; Gaussian noise on the measured
``eta`` and on the measured twist) with ``delta`` over :data:`DELTAS` and the
``eta`` noise's standard deviation over :data:`STDS`: ``n_seeds`` seeds per
cell, as the kinematic hysteresis map (``montecarlo/sweeps/hysteresis_map.toml``)
does for the paper's law. Per cell: switch statistics and the fraction whose
final ``|eta| > FINAL_ETA``.

See ``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any, cast

import numpy as np

from dqhybrid.control import EtaGaussian, Sensors
from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import CALM, CHATTERING, FINAL_ETA, FRACTION, percent
from dqhybrid.experiments.run import initial_state

__all__ = ["Robustness", "DELTAS", "STDS", "CALM_RATIO", "CHATTER_RATIO", "SCENARIO"]

SCENARIO = "dyn_map_hybrid"
#: Hysteresis widths of the map.
DELTAS = (0.05, 0.1, 0.2, 0.3, 0.5)
#: Standard deviations of the noise on the measured eta.
STDS = (0.0, 0.05, 0.1, 0.2, 0.4)
#: The law stays calm where delta >= CALM_RATIO x std ...
CALM_RATIO = 3.0
#: ... and chatters where delta < CHATTER_RATIO x std.
CHATTER_RATIO = 1.0


def _key(delta: float, std: float) -> str:
    return f"delta={delta:g},std={std:g}"


@register_experiment
class Robustness(Experiment[Settings]):
    """The hybrid pose law's switches over hysteresis width x noise level (dynamic level)."""

    name = "dyn_robustness"
    title = "Hybrid pose law at the wrench level: delta x noise map (dynamic level)"
    label = "map"
    order = 3
    scenarios = (SCENARIO,)

    def n_ticks(self, settings: Settings) -> int:
        return len(DELTAS)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        scn = self.load(SCENARIO)
        plant = scn.plant.build()
        x0, _ = initial_state(scn, plant, scn.seed)
        base = cast(Sensors, scn.noise.build())
        cells: dict[str, Any] = {}
        for delta in DELTAS:
            ctl = replace(scn.controller.build(), delta=delta)
            for std in STDS:
                meas = Sensors(*[replace(m, std=std) if isinstance(m, EtaGaussian) else m for m in base.models])
                s = _runs.summary_of(
                    _runs.batch(
                        plant, ctl, meas, x0, scn.horizon, scn.sampling.period, seed=settings.seed, n=settings.n_seeds
                    )
                )
                n = np.asarray(s.n_switches, dtype=np.float64)
                eta = np.abs(np.asarray(s.final_x)[:, 0])
                cells[_key(delta, std)] = {
                    "delta": delta,
                    "std": std,
                    "switches_mean": float(n.mean()),
                    "switches_median": float(np.median(n)),
                    "frac_calm": float(np.mean(n <= 2)),
                    "frac_chattering": float(np.mean(n >= 10)),
                    "frac_final_eta": float(np.mean(eta > FINAL_ETA)),
                }
            tick()
        return self.result(
            "ok",
            {
                "deltas": list(DELTAS),
                "stds": list(STDS),
                "n_seeds": settings.n_seeds,
                "horizon_s": scn.horizon,
                "period_s": scn.sampling.period,
                "controller": dict(scn.controller.params),
                "noise": scn.noise.to_dict(),
            },
            {"cells": cells},
            {"cells": cells},
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        cells = result.measured["cells"]
        rows = [
            "",
            "Mean switches / fraction calm / fraction with final |eta| > " + f"{FINAL_ETA:g}:",
            "",
            "| delta \\ std | " + " | ".join(f"{s:g}" for s in STDS) + " |",
            "|---" * (len(STDS) + 1) + "|",
        ]
        for d in DELTAS:
            rows.append(
                f"| {d:g} | "
                + " | ".join(
                    f"{cells[_key(d, s)]['switches_mean']:.1f} / {percent(cells[_key(d, s)]['frac_calm'])} / "
                    f"{percent(cells[_key(d, s)]['frac_final_eta'])}"
                    for s in STDS
                )
                + " |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "DM1": "The hybrid pose law switches less as the hysteresis widens: at every noise level the mean "
            "switch count does not increase with delta",
            "DM2": f"Where delta >= {CALM_RATIO:g} x the noise's std the law is calm ({CALM} in >= "
            f"{percent(FRACTION)} of seeds); where delta < {CHATTER_RATIO:g} x std it chatters ({CHATTERING} "
            f"in >= {percent(FRACTION)})",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        cells = result.measured["cells"]
        increases = 0
        for std in STDS:
            means = [cells[_key(d, std)]["switches_mean"] for d in DELTAS]
            increases += int(np.sum(np.diff(means) > 0))
        calm = [c["frac_calm"] for c in cells.values() if c["delta"] >= CALM_RATIO * c["std"]]
        chatter = [c["frac_chattering"] for c in cells.values() if c["delta"] < CHATTER_RATIO * c["std"]]
        st = self.statements()
        return [
            claim(
                "DM1",
                self.name,
                st["DM1"],
                {"increases_along_delta": increases},
                [{"left": "increases_along_delta", "op": "==", "right": 0}],
            ),
            claim(
                "DM2",
                self.name,
                st["DM2"],
                {
                    "calm_cells": len(calm),
                    "min_frac_calm": min(calm) if calm else None,
                    "chatter_cells": len(chatter),
                    "min_frac_chattering": min(chatter) if chatter else None,
                },
                [
                    {"left": "min_frac_calm", "op": ">=", "right": FRACTION},
                    {"left": "min_frac_chattering", "op": ">=", "right": FRACTION},
                ],
            ),
        ]
