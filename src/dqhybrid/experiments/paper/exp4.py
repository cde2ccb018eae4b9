r"""Experiment 4 (Fig. 5): unwinding for a large hysteresis width, none for a small one.

Two noise-free runs from ``eta0 = -0.9`` with ``h0 = 1``, one per scenario
file (``delta = 0.15`` and ``delta = 0.95``), at the settings' sample
period, and a cross-check of the large ``delta`` with the event-located
continuous-time solver.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

from dqhybrid.experiments.core import Experiment, ExperimentResult, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import FINAL_ETA
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import agreed, initial_state_info, series_of
from dqhybrid.experiments.run import MissingComponentError

if TYPE_CHECKING:
    from dqhybrid.experiments.scenario import Scenario

__all__ = [
    "Exp4",
    "SMALL_DELTA",
    "LARGE_DELTA",
    "LARGE_DELTA_CONTINUOUS",
    "UNWINDING_MIN_RATIO",
    "NO_UNWINDING_MAX_RATIO",
]

#: The scenario files: small delta (no unwinding), large delta (unwinds), large delta in continuous time.
SMALL_DELTA = "exp4_delta_015"
LARGE_DELTA = "exp4_delta_095"
LARGE_DELTA_CONTINUOUS = "exp4_delta_095_continuous"
#: C4a: the large delta's rotation travelled is at least this multiple of the initial geodesic angle.
UNWINDING_MIN_RATIO = 2.0
#: C4b: the small delta's rotation travelled is at most this multiple of it.
NO_UNWINDING_MAX_RATIO = 1.1
_METRICS = (
    "rotation_travelled",
    "initial_geodesic_angle",
    "unwinding_ratio",
    "n_switches",
    "convergence_time",
    "effort",
)


def _delta(scn: Scenario) -> float:
    return dict(scn.controller.params)["delta"]


def _initial_eta(scn: Scenario) -> float:
    return float(cast("tuple[float, ...]", scn.plant.initial_pose)[0])  # a rigid-body scenario has its pose


def _label(scn: Scenario) -> str:
    return f"delta_{_delta(scn):g}"


@register_experiment
class Exp4(Experiment[PaperSettings]):
    """Experiment 4: unwinding vs delta (Fig. 5)."""

    name = "exp4"
    title = "Experiment 4: unwinding vs delta (Fig. 5)"
    label = "#4"
    scenarios = (SMALL_DELTA, LARGE_DELTA, LARGE_DELTA_CONTINUOUS)

    def n_ticks(self, settings: PaperSettings) -> int:
        return 1

    def run(self, settings: PaperSettings, tick: Callable[[], object]) -> ExperimentResult:
        series: dict[str, Any] = {}
        measured: dict[str, Any] = {}
        for name in (SMALL_DELTA, LARGE_DELTA):
            scn = self.load(name, **{"sampling.period": settings.period})
            r = _runs.run_scenario(scn)
            series[_label(scn)] = series_of(r)
            m = r.metrics
            measured[_label(scn)] = {"final_eta": float(r.arrays["x_e"][-1, 0]), **{k: m[k] for k in _METRICS}}
        scn = self.load(LARGE_DELTA_CONTINUOUS)
        label = f"{_label(scn)}_continuous_time"
        try:  # cross-check with the event-located continuous-time solver
            r = _runs.run_scenario(scn)
            measured[label] = {"final_eta": float(r.arrays["x_e"][-1, 0]), "n_switches": r.metrics["n_switches"]}
            series[label] = series_of(r)
        except (ImportError, MissingComponentError, ValueError) as exc:
            measured[label] = {"error": f"{type(exc).__name__}: {exc}"}
        tick()
        small, large = self.load(SMALL_DELTA), self.load(LARGE_DELTA)
        memory = agreed([small.controller.h0, large.controller.h0], "controller.h0")
        gains = agreed(
            [tuple((k, v) for k, v in s.controller.params if k not in ("delta", "h0")) for s in (small, large)],
            "the gains",
        )
        return self.result(
            "ok",
            {
                "controller": {"kind": small.controller.kind, **dict(gains), "h0": memory},
                "deltas": [_delta(small), _delta(large)],
                "initial_eta": _initial_eta(small),
                "initial_state": initial_state_info(small),
                "noise": small.noise.kind,
                "horizon_s": small.horizon,
                "period_s": settings.period,
            },
            measured,
            series,
        )

    def statements(self) -> dict[str, str]:
        small, large = self.load(SMALL_DELTA), self.load(LARGE_DELTA)
        ds, dl = _delta(small), _delta(large)
        return {
            "C4a": (
                f'"Very large values of delta may induce the stabilization to eta = 1, which leads to needless '
                f'motions and control efforts compared to the case of delta = {ds:g}": from eta0 = '
                f"{_initial_eta(small):g}, h = {large.controller.h0}, delta = {dl:g} ends at eta >= "
                f"{FINAL_ETA:g} with rotation travelled >= {UNWINDING_MIN_RATIO:g}x the initial geodesic angle, "
                f"and both rotation travelled and control effort exceed delta = {ds:g}'s"
            ),
            "C4b": (
                f"delta = {ds:g}: converges to eta = -1 (final eta <= {-FINAL_ETA:g}) without unwinding "
                f"(ratio <= {NO_UNWINDING_MAX_RATIO:g})"
            ),
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        small, large = (f"delta_{d:g}" for d in result.settings["deltas"])
        st = self.statements()
        m = dict(result.measured[large])
        m[f"rotation_travelled_{small}"] = result.measured[small]["rotation_travelled"]
        m[f"effort_{small}"] = result.measured[small].get("effort")
        c4a = claim(
            "C4a",
            self.name,
            st["C4a"],
            m,
            [
                {"left": "final_eta", "op": ">=", "right": FINAL_ETA},
                {"left": "unwinding_ratio", "op": ">=", "right": UNWINDING_MIN_RATIO},
                {"left": "rotation_travelled", "op": ">", "right": f"rotation_travelled_{small}"},
                {"left": "effort", "op": ">", "right": f"effort_{small}"},
            ],
        )
        c4b = claim(
            "C4b",
            self.name,
            st["C4b"],
            result.measured[small],
            [
                {"left": "final_eta", "op": "<=", "right": -FINAL_ETA},
                {"left": "unwinding_ratio", "op": "<=", "right": NO_UNWINDING_MAX_RATIO},
            ],
        )
        return [c4a, c4b]
