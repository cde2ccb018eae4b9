r"""Tracking at the torque level: a pose path that turns the hand through more than half a turn.

The target ``x_d(t)`` starts a rotation of 3.04 rad from the hand (``eta_e(0) =
+0.05``) and turns about its own z axis at 1.75 rad/s, 3.5 rad (200 degrees) in
2 s, under the noise ``eta + N(0, 0.1^2)``; every law adds the path's feed-forward.
Near ``eta_e = 0`` the memoryless laws (the shortest-path law of a ``mju_subQuat``
user; the wrench law with ``delta = 0``) flip the direction they turn the hand with
the noise, and the hybrid laws keep theirs. Per seed: switches, joint-torque sign
reversals, tracking RMS (the error's rotation angle and translation over the run)
and saturations. See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import CALM, CHATTERING, FRACTION, percent
from dqhybrid.experiments.torque._common import calm_against_chattering, run_monte_carlo

__all__ = ["TorqueFlip", "CELLS", "N_SEEDS"]

#: The cells: structure.law -> scenario file.
CELLS = {
    "ct.hybrid": "torque_flip_hybrid",
    "ct.shortest_path": "torque_flip_shortest_path",
    "tsid.hybrid": "torque_flip_wrench_hybrid",
    "tsid.discontinuous": "torque_flip_wrench_discontinuous",
}
#: Seeds per cell (full run, quick run): fewer than the settings' n_seeds (each seed is 2 s of the arm).
N_SEEDS = (24, 12)

_PAIRS = (("ct", "shortest_path"), ("tsid", "discontinuous"))


@register_experiment
class TorqueFlip(Experiment[Settings]):
    """Tracking a path through more than half a turn: the memoryless laws flip direction under noise."""

    name = "torque_flip"
    title = "Tracking at the torque level: a pose path through more than half a turn"
    label = "T7"
    order = 3
    scenarios = tuple(CELLS.values())

    def n_ticks(self, settings: Settings) -> int:
        return 2

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        ref = self.load(CELLS["ct.hybrid"]).reference
        return cast(
            ExperimentResult,
            run_monte_carlo(
                self,
                CELLS,
                settings,
                tick,
                n_seeds=N_SEEDS[1] if settings.quick else N_SEEDS[0],
                figure_runs=list(CELLS),
                animate_runs=["ct.shortest_path"],
                reference={
                    "kind": ref.kind,
                    "twist": list(dict(ref.params)["twist"]),
                    "start": list(dict(ref.params)["start"]),
                },
            ),
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| structure.law | switches (median, max) | torque reversals (median) | rotation RMS (rad) | "
            "translation RMS (m) | saturated samples (all seeds) | final eta (median) |",
            "|---|---|---|---|---|---|---|",
        ]
        for key, m in result.measured.items():
            rows.append(
                f"| {key} | {m['switches_median']:g}, {m['switches_max']:g} | {m['torque_reversals_median']:g} | "
                f"{m['rotation_rms_median']:.3f} | {m['translation_rms_median']:.2g} | "
                f"{m['saturations_total']} | {m['final_eta_median']:.3f} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TQ7a": f"On a path through more than half a turn, from eta_e = 0.05 under noise, the memoryless law "
            f"flips the direction it turns the hand ({CHATTERING} in >= {percent(FRACTION)} of seeds) and the "
            f"hybrid law does not ({CALM} in >= {percent(FRACTION)}), in both structures",
            "TQ7b": "The flips reach the joints: the memoryless law's median count of joint-torque sign reversals "
            "exceeds the hybrid law's, in both structures",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        me = result.measured
        st = self.statements()
        period = result.settings["period_s"]
        out = []
        for s, law in _PAIRS:
            h, m = me[f"{s}.hybrid"], me[f"{s}.{law}"]
            out.append(calm_against_chattering("TQ7a", self, st["TQ7a"], me, s, (law,), period))
            out.append(
                claim(
                    "TQ7b",
                    self.name,
                    st["TQ7b"],
                    {
                        "hybrid.reversals": h["torque_reversals_median"],
                        f"{law}.reversals": m["torque_reversals_median"],
                    },
                    [{"left": f"{law}.reversals", "op": ">", "right": "hybrid.reversals"}],
                    reading=s,
                    period=period,
                )
            )
        return out
