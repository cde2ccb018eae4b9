r"""A disturbance at the torque level: a torque pulse on the hand that pushes it past ``eta_e = 0``.

The arm holds its ready pose (``x_d = x_m(0)``, ``eta_e = 1``) when a constant torque
about the world's z axis (the hand's ``-z``) acts on the hand for
:data:`PULSE_DURATION` s (MuJoCo's ``xfrc_applied``, the files' ``external_wrench``;
sized per structure so that the hand is pushed just past half a turn, ``eta_e < 0``),
and the law brings it back, without noise. The hybrid law keeps its memory (``h eta_e``
stays above ``-delta``) and returns the way it was pushed: the long way, by design;
the memoryless law (the shortest-path law, the wrench law with ``delta = 0``) switches
and goes on to the other cover, the short way, as far as joint 7's limit lets it.
Per run: ``eta_e`` at the end of the pulse and its least value, the switches, the
recovery time (the error's rotation below :data:`RECOVERED` rad for good), the cover
it ends on, the rotation travelled after the pulse and the samples at a joint limit.
See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.torque._common import (
    base_settings,
    cell_of,
    lyapunov_values,
    rotation_error,
    step_rotations,
)
from dqhybrid.experiments.torque._trials import torque_reversals

__all__ = ["TorqueDisturbance", "RUNS", "PULSE_DURATION", "RECOVERED"]

#: The runs: structure.law -> scenario file (its plant.external_wrench is the pulse).
RUNS = {
    "ct.hybrid": "torque_pulse_hybrid",
    "ct.shortest_path": "torque_pulse_shortest_path",
    "tsid.hybrid": "torque_pulse_wrench_hybrid",
    "tsid.discontinuous": "torque_pulse_wrench_discontinuous",
}
#: How long the pulse acts (s), from t = 0.
PULSE_DURATION = 0.5
#: Recovered: the error's rotation angle below this (rad) for the rest of the run.
RECOVERED = 0.05

_PAIRS = (("ct", "shortest_path"), ("tsid", "discontinuous"))


def pulse_run(scn: Any, seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """The run of one file: the pulse, then the law alone from where the pulse left it (same memory)."""
    from dqhybrid.systems import simulate

    c = cell_of(scn, seed)
    plant = c["plant"]
    free = type(plant)(**{**plant.parameters(), "external_wrench": (0.0,) * 6})
    kw = {"period": c["period"], "measurement": c["measurement"], "reference": c["reference"]}
    a = simulate(plant, c["controller"], c["x0"], PULSE_DURATION, **kw)
    b = simulate(free, c["controller"], a.x[-1], c["horizon"] - PULSE_DURATION, memory0=a.memory[-1], **kw)
    k = len(a.t) - 1
    t = np.concatenate([a.t, PULSE_DURATION + b.t[1:]])
    x = np.concatenate([a.x, b.x[1:]])
    e = np.concatenate([a.error, b.error[1:]])[:, :8]
    h = np.concatenate([a.memory, b.memory[1:]])[:, 0]
    _, tau_a = plant.joint_torques(a.x[:-1], a.u)
    cmd_b, tau_b = free.joint_torques(b.x[:-1], b.u)
    cmd_a, _ = plant.joint_torques(a.x[:-1], a.u)
    tau = np.concatenate([tau_a, tau_b])
    cmd = np.concatenate([cmd_a, cmd_b])
    x_m = np.asarray(plant.pose(x))
    step = step_rotations(x_m)
    err = rotation_error(e)
    bad = np.nonzero(err >= RECOVERED)[0]
    last_bad = int(bad[-1]) if bad.size else -1
    recovered = last_bad < len(t) - 1
    n = plant.n_joints
    numbers = {
        "eta_end_of_pulse": float(e[k, 0]),
        "min_eta": float(np.min(e[:, 0])),
        "n_switches": int(np.sum(h[1:] != h[:-1])),
        "recovered": bool(recovered),
        "recovery_time_after_pulse": float(t[last_bad + 1] - PULSE_DURATION) if recovered else float("nan"),
        "final_eta": float(e[-1, 0]),
        "final_rotation_error": float(err[-1]),
        "returned_to_start_cover": bool(e[-1, 0] > 0.0),
        "ee_rotation_in_pulse": float(np.sum(step[:k])),
        "ee_rotation_after_pulse": float(np.sum(step[k:])),
        "joint_limit_samples": int(np.sum(plant.limit_violations(x))),
        "torque_effort": float(np.sqrt(c["period"] * np.sum(tau * tau))),
        "torque_reversals": torque_reversals(tau - plant.gravity_torques(x[:-1, :n]), plant.torque_limits),
        "torque_saturated_samples": int(np.sum(np.any(np.abs(cmd) > plant.torque_limits, axis=-1))),
        "pulse_torque": list(plant.external_wrench[3:]),
    }
    keep = slice(None, None, max(1, len(t) // 1000))
    series = {
        "t": t[keep],
        "eta": e[keep, 0],
        "h": h[keep],
        "ee_rotation": np.concatenate([[0.0], np.cumsum(step)])[keep],
        "tau": tau[keep],
        "t_tau": t[:-1][keep],
        "lyapunov": lyapunov_values(e, h)[keep],
        "state": x,
        "x_d": np.asarray(c["reference"].x_d(0.0)),
        "theta": x[:, :n],
    }
    return numbers, series


@register_experiment
class TorqueDisturbance(Experiment[Settings]):
    """A torque pulse that pushes the hand past eta = 0: recovery, and which way round."""

    name = "torque_disturbance"
    title = "A disturbance at the torque level: a pulse on the hand past eta = 0"
    label = "T8"
    order = 4
    scenarios = tuple(RUNS.values())

    def n_ticks(self, settings: Settings) -> int:
        return len(RUNS)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        for key, name in RUNS.items():
            measured[key], series[key] = pulse_run(self.load(name), settings.seed)
            tick()
        first = self.load(RUNS["ct.hybrid"])
        return self.result(
            "ok",
            base_settings(
                first,
                pulse_duration_s=PULSE_DURATION,
                pulse="a constant torque about the world z axis (the hand's -z) on the hand, MuJoCo's xfrc_applied",
                recovered_below_rad=RECOVERED,
                controllers={k: dict(self.load(v).controller.params) for k, v in RUNS.items()},
                torque_figure_runs=list(RUNS),
                animate_runs=["ct.hybrid", "ct.shortest_path"],
            ),
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| structure.law | pulse (N m) | eta_e at pulse end | least eta_e | switches | recovery after pulse (s) | "
            "final eta_e | rotation after pulse (rad) | samples at a joint limit |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for key, m in result.measured.items():
            rec = f"{m['recovery_time_after_pulse']:.3f}" if m["recovered"] else "not recovered"
            rows.append(
                f"| {key} | {m['pulse_torque'][2]:g} | {m['eta_end_of_pulse']:.3f} | {m['min_eta']:.3f} | "
                f"{m['n_switches']} | {rec} | {m['final_eta']:.4f} | {m['ee_rotation_after_pulse']:.3f} | "
                f"{m['joint_limit_samples']} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TQ8a": "After a pulse that pushes the hand past eta_e = 0, the hybrid law does not switch and brings it "
            f"back the way it was pushed (the long way, by design): it ends on the cover it started on (eta_e > 0) "
            f"with a rotation error < {RECOVERED:g} rad, in both structures",
            "TQ8b": "The memoryless law switches (>= 1 switch) after the same pulse and heads for the other cover "
            "(final eta_e < 0): the short way round, in both structures",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        me = result.measured
        st = self.statements()
        period = result.settings["period_s"]
        out = []
        for s, law in _PAIRS:
            h, m = me[f"{s}.hybrid"], me[f"{s}.{law}"]
            out.append(
                claim(
                    "TQ8a",
                    self.name,
                    st["TQ8a"],
                    {
                        "hybrid.min_eta": h["min_eta"],
                        "hybrid.n_switches": h["n_switches"],
                        "hybrid.recovered": h["recovered"],
                        "hybrid.final_eta": h["final_eta"],
                        "hybrid.final_rotation_error": h["final_rotation_error"],
                        "hybrid.recovery_time_after_pulse": h["recovery_time_after_pulse"],
                    },
                    [
                        {"left": "hybrid.min_eta", "op": "<", "right": 0.0},
                        {"left": "hybrid.n_switches", "op": "==", "right": 0},
                        {"left": "hybrid.final_rotation_error", "op": "<", "right": RECOVERED},
                        {"left": "hybrid.final_eta", "op": ">", "right": 0.0},
                    ],
                    reading=s,
                    period=period,
                )
            )
            out.append(
                claim(
                    "TQ8b",
                    self.name,
                    st["TQ8b"],
                    {
                        f"{law}.n_switches": m["n_switches"],
                        f"{law}.final_eta": m["final_eta"],
                        f"{law}.final_rotation_error": m["final_rotation_error"],
                        f"{law}.joint_limit_samples": m["joint_limit_samples"],
                    },
                    [
                        {"left": f"{law}.n_switches", "op": ">=", "right": 1},
                        {"left": f"{law}.final_eta", "op": "<", "right": 0.0},
                    ],
                    reading=s,
                    period=period,
                )
            )
        return out
