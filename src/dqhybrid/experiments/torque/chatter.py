r"""Experiment 6 at the torque level: the Panda under noise on ``eta``, from an error near ``eta_e = 0``.

The arm starts at the ready pose with the target a rotation of 3.04 rad away
(``eta_e(0) = +0.05``), under the pose-error noise ``eta + N(0, 0.1^2)`` at every
sample of the 1 kHz loop, for ``n_seeds`` seeds. The memoryless laws (the
discontinuous law, the shortest-path law of a ``mju_subQuat`` user, the wrench law
with ``delta = 0``) switch with the noise while ``eta_e`` is within it, and the
switches reach the joint torques; the hybrid laws do not switch. Per seed: the
switches, the joint torques' total variation ``sum_k |tau_{k+1} - tau_k|``, their sign
reversals (:func:`dqhybrid.experiments.torque._common.torque_reversals`) and the
saturations. See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import CALM, CHATTERING, FRACTION, percent
from dqhybrid.experiments.torque._common import calm_against_chattering, run_monte_carlo

__all__ = ["TorqueChatter", "CELLS", "TV_RATIO"]

#: The cells: structure.law -> scenario file.
CELLS = {
    "ct.hybrid": "torque_noise_hybrid",
    "ct.discontinuous": "torque_noise_discontinuous",
    "ct.shortest_path": "torque_noise_shortest_path",
    "tsid.hybrid": "torque_noise_wrench_hybrid",
    "tsid.discontinuous": "torque_noise_wrench_discontinuous",
}
#: TQ6b: a memoryless law's median torque total variation is at least this multiple of the hybrid law's.
TV_RATIO = 2.0

_PAIRS = (("ct", ("discontinuous", "shortest_path")), ("tsid", ("discontinuous",)))


@register_experiment
class TorqueChatter(Experiment[Settings]):
    """Experiment 6 at the torque level: switches and torque chattering under noise near eta = 0."""

    name = "torque_chatter"
    title = "Experiment 6 at the torque level: the Panda under noise near eta = 0"
    label = "T6"
    order = 2
    scenarios = tuple(CELLS.values())

    def n_ticks(self, settings: Settings) -> int:
        return 2

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        figure_runs = ["ct.hybrid", "ct.discontinuous", "tsid.hybrid", "tsid.discontinuous"]
        return cast(
            ExperimentResult,
            run_monte_carlo(
                self,
                CELLS,
                settings,
                tick,
                n_seeds=settings.n_seeds,
                figure_runs=figure_runs,
                animate_runs=["ct.discontinuous"],
                initial_eta_e=0.05,
            ),
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| structure.law | switches (median, max) | torque variation (median, N m) | torque reversals (median) | "
            "saturated samples (all seeds) | final eta (median) |",
            "|---|---|---|---|---|---|",
        ]
        for key, m in result.measured.items():
            rows.append(
                f"| {key} | {m['switches_median']:g}, {m['switches_max']:g} | {m['torque_tv_median']:.4g} | "
                f"{m['torque_reversals_median']:g} | {m['saturations_total']} | {m['final_eta_median']:.3f} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TQ6a": f"From eta_e = 0.05 under noise the memoryless laws chatter ({CHATTERING} in >= "
            f"{percent(FRACTION)} of seeds) and the hybrid law does not ({CALM} in >= {percent(FRACTION)}), "
            "in both structures",
            "TQ6b": f"The chattering shows in the joint torques: a memoryless law's median total variation "
            f"sum_k |tau_(k+1) - tau_k| is >= {TV_RATIO:g} times the hybrid law's, in both structures",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        me = result.measured
        st = self.statements()
        period = result.settings["period_s"]
        out = []
        for s, laws in _PAIRS:
            m2: dict[str, Any] = {"hybrid.tv": me[f"{s}.hybrid"]["torque_tv_median"]}
            rules2: list[dict[str, Any]] = []
            for law in laws:
                m2[f"{law}.tv_ratio"] = me[f"{s}.{law}"]["torque_tv_median"] / max(m2["hybrid.tv"], 1e-300)
                rules2.append({"left": f"{law}.tv_ratio", "op": ">=", "right": TV_RATIO})
            out.append(calm_against_chattering("TQ6a", self, st["TQ6a"], me, s, laws, period))
            out.append(claim("TQ6b", self.name, st["TQ6b"], m2, rules2, reading=s, period=period))
        return out
