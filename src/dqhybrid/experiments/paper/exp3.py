r"""Experiment 3 (Fig. 4): the hybrid law's switches against the hysteresis width, and over time.

The law, gains, initial pose and noise model of ``exp3_hybrid`` with
``delta`` swept over the settings' ``delta_grid`` (Monte Carlo, both noise
readings), mean switches over time for the deltas of :data:`TIME_CURVE_DELTAS`
(``n_time_seeds`` seeds, full trajectories), and the sensitivity study of the
file's own ``delta``. ``delta = 0`` is outside the law's domain ``(0, 1)``;
the grid's smallest value stands for it.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import ANGLE_TOL, READINGS, TRANSLATION_TOL, PrintedNoise, percent
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import (
    cell_statistics,
    initial_state_info,
    period_key,
    sensitivity,
    sensitivity_table,
    sensitivity_ticks,
)

__all__ = ["Exp3", "PRINTED_NOISE", "SCENARIO", "TIME_CURVE_DELTAS", "SPEARMAN_MAX", "SECOND_HALF_MAX_FRACTION"]

#: The paper's noise number of experiment 3 (as in experiment 2); the file writes it under the std reading.
PRINTED_NOISE = PrintedNoise(
    0.1, "standard deviation {printed:g}", "a standard deviation", files=(("exp3_hybrid", "std"),)
)
#: The scenario file: law, gains, initial pose, noise model.
SCENARIO = "exp3_hybrid"
#: Hysteresis widths of the "switches over time" curves (Fig. 4b).
TIME_CURVE_DELTAS = (0.05, 0.1, 0.2, 0.3)
#: C3a: Spearman's rho(delta, mean switches) at most this.
SPEARMAN_MAX = -0.8
#: C3b: at most this fraction of the switches in the second half of the horizon.
SECOND_HALF_MAX_FRACTION = 0.05

_C3A = (
    '"Larger hysteresis parameters yield a smaller number of switches": Spearman rho(delta, mean '
    f"switches) <= {SPEARMAN_MAX:g} and fewer switches at the largest delta than at the smallest"
)
_C3B = (
    '"The number of switches tends to decrease along time as eta converges": some switches occur, and '
    f"<= {percent(SECOND_HALF_MAX_FRACTION)} of them in the second half of the horizon (every delta of Fig. 4b)"
)


@register_experiment
class Exp3(Experiment[PaperSettings]):
    """Experiment 3: switches vs delta and over time (Fig. 4)."""

    name = "exp3"
    title = "Experiment 3: switches vs delta and over time (Fig. 4)"
    label = "#3"
    scenarios = (SCENARIO,)
    printed_noise = PRINTED_NOISE

    def n_ticks(self, settings: PaperSettings) -> int:
        return 2 * len(READINGS) + sensitivity_ticks(settings, 1)

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        PRINTED_NOISE.check(self)
        base = self.load(SCENARIO)
        law = base.controller.build()
        noise = base.noise.build()
        x0 = np.array(base.plant.initial_pose)
        H = base.horizon
        vs_delta: dict[str, list[dict[str, Any]]] = {}
        time_curves: dict[str, dict[str, dict[str, Any]]] = {}
        for reading in READINGS:
            measurement = replace(noise, std=PRINTED_NOISE.std(reading))
            rows: list[dict[str, Any]] = []
            for d in settings.delta_grid:
                summary = _runs.monte_carlo_cell(
                    replace(law, delta=d),
                    measurement,
                    x0,
                    H,
                    settings.period,
                    seed=settings.seed,
                    n=settings.n_seeds,
                    h0=base.controller.h0,
                    angle_tol=ANGLE_TOL,
                    translation_tol=TRANSLATION_TOL,
                )
                rows.append({"delta": d, **cell_statistics(summary, H)})
            vs_delta[reading] = rows
            tick()
            curves: dict[str, dict[str, Any]] = {}
            for d in TIME_CURVE_DELTAS:
                traj = _runs.trajectories(
                    replace(law, delta=d),
                    measurement,
                    x0,
                    H,
                    settings.period,
                    seed=settings.seed,
                    n=settings.n_time_seeds,
                )
                j = np.asarray(traj.switches, dtype=np.float64).mean(axis=1)
                curves[f"{d:g}"] = {
                    "t": np.asarray(traj.t),
                    "mean_switches": j,
                    "mean_eta": np.asarray(traj.x)[..., 0].mean(axis=1),
                }
            time_curves[reading] = curves
            tick()
        sens = sensitivity({"hybrid": base}, PRINTED_NOISE, settings, tick, ANGLE_TOL, TRANSLATION_TOL)
        measured: dict[str, Any] = {
            "sensitivity": sens,
            "default_period": period_key(settings.period),
            "vs_delta": {
                r: [{k: row[k] for k in ("delta", "switches_mean", "switches_ci95", "switches_median")} for row in rows]
                for r, rows in vs_delta.items()
            },
        }
        for reading, curves in time_curves.items():
            for key, c in curves.items():
                total = float(c["mean_switches"][-1])
                half = float(np.interp(H / 2, c["t"], c["mean_switches"]))
                measured.setdefault("second_half_fraction", {}).setdefault(reading, {})[key] = (
                    (total - half) / total if total > 0 else 0.0
                )
                measured.setdefault("total_switches_time_seeds", {}).setdefault(reading, {})[key] = total
        gains = {k: v for k, v in base.controller.params if k != "delta"}
        return self.result(
            "ok",
            {
                "controller": {"kind": base.controller.kind, **gains},
                "delta_grid": list(settings.delta_grid),
                "horizon_s": H,
                "initial_state": initial_state_info(base),
                "noise_printed": PRINTED_NOISE.printed,
                "noise_std_by_reading": PRINTED_NOISE.std_by_reading(),
                "period_s": settings.period,
                "n_time_seeds": settings.n_time_seeds,
                "note": "delta = 0 is excluded (the law needs delta in (0, 1)); the smallest delta approximates it",
            },
            measured,
            {"vs_delta": vs_delta, "time_curves": time_curves},
        )

    def report_tables(self, result: ExperimentResult) -> list[str]:
        """The sensitivity table (whatever the status), then :meth:`tables`."""
        return sensitivity_table(result) + super().report_tables(result)

    def statements(self) -> dict[str, str]:
        return {"C3a": _C3A, "C3b": _C3B}

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        from scipy.stats import spearmanr

        out = []
        period = float(result.measured["default_period"])
        for reading, rows in result.measured["vs_delta"].items():
            d = [row["delta"] for row in rows]
            s = [row["switches_mean"] for row in rows]
            rho = float(spearmanr(d, s).statistic) if np.ptp(s) > 0 else float("nan")
            m = {"spearman_rho": rho, "switches_mean_smallest_delta": s[0], "switches_mean_largest_delta": s[-1]}
            out.append(
                claim(
                    "C3a",
                    self.name,
                    _C3A,
                    m,
                    [
                        {"left": "spearman_rho", "op": "<=", "right": SPEARMAN_MAX},
                        {"left": "switches_mean_largest_delta", "op": "<", "right": "switches_mean_smallest_delta"},
                    ],
                    reading,
                    period,
                )
            )
            frac = result.measured["second_half_fraction"][reading]
            tot = result.measured["total_switches_time_seeds"][reading]
            m = {"max_second_half_fraction": max(frac.values()), "max_total_switches": max(tot.values())}
            out.append(
                claim(
                    "C3b",
                    self.name,
                    _C3B,
                    m,
                    [
                        {"left": "max_total_switches", "op": ">", "right": 0.0},
                        {"left": "max_second_half_fraction", "op": "<=", "right": SECOND_HALF_MAX_FRACTION},
                    ],
                    reading,
                    period,
                )
            )
        return out
