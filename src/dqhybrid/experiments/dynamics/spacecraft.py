r"""Filipe and Tsiotras's (2015) spacecraft at a set point: their continuous law against the hybrid pose law.

Their chaser (``m = 100`` kg, their inertia), from their initial state
(position ``(2, 2, 2)`` m in body axes, their attitude, ``v0 = w0 = 0.1``) and
from the same state with the quaternion negated (the same attitude with
``eta0 < 0``: the unwinding case), for 300 s without orbit or disturbance:
their continuous, model-based law (eq. 35, their gains) and the hybrid pose law
(:class:`dqhybrid.control.HybridPoseWrench`) with gains matching the continuous
law's linearisation at the target. Reported per run: rotation travelled
(``int |w| dt``), ``sqrt(int |tau|^2 dt)``, ``sqrt(int |f|^2 dt)`` and the
settling time (rotation error <= :data:`ANGLE_TOL` rad and position error <=
:data:`TRANSLATION_TOL` m from then on). Noise-free: one run each.

See ``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import ANGLE_TOL, FINAL_ETA, TRANSLATION_TOL

__all__ = ["Spacecraft", "RUNS", "SAME_MOTION_RTOL"]

#: The runs: (law, start) -> scenario file.
RUNS = {
    ("continuous", "q0"): "spacecraft_continuous",
    ("continuous", "-q0"): "spacecraft_continuous_negated",
    ("hybrid", "q0"): "spacecraft_hybrid",
    ("hybrid", "-q0"): "spacecraft_hybrid_negated",
}
#: The hybrid law moves the body the same way from q0 and -q0 (the same pose) to this relative tolerance.
SAME_MOTION_RTOL = 1e-9


@register_experiment
class Spacecraft(Experiment[Settings]):
    """Filipe-Tsiotras's spacecraft, set point: continuous law vs hybrid pose law, from q0 and -q0."""

    name = "spacecraft"
    title = "Filipe-Tsiotras (2015) spacecraft at a set point: continuous vs hybrid pose law (dynamic level)"
    label = "FT"
    order = 2
    scenarios = tuple(RUNS.values())

    def n_ticks(self, settings: Settings) -> int:
        return len(RUNS)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        for (law, start), name in RUNS.items():
            scn = self.load(name)
            r = _runs.run_scenario(scn)
            a = r.arrays
            t = a["t"]
            measured[f"{law}.{start}"] = {
                "initial_eta": float(a["x_e"][0, 0]),
                "final_eta": float(a["x_e"][-1, 0]),
                "rotation_travelled": float(r.metrics["rotation_travelled"]),
                "torque_effort": float(r.metrics["torque_effort"]),
                "force_effort": float(r.metrics["force_effort"]),
                "settling_time": r.metrics["convergence_time"],
                "n_switches": int(r.metrics["n_switches"]),
                "final_position_error": float(r.metrics["final_translation_error"]),
            }
            step = max(1, len(t) // 3000)
            series[f"{law}.{start}"] = {
                "t": t[::step],
                "eta": a["x_e"][::step, 0],
                "position": 2.0 * np.linalg.norm(a["state"][::step, 4:8], axis=-1),
            }  # |p| = 2 |x'|
            tick()
        scn = self.load(RUNS[("hybrid", "q0")])
        return self.result(
            "ok",
            {
                "horizon_s": scn.horizon,
                "period_s": scn.sampling.period,
                "mass": dict(scn.plant.params)["mass"],
                "continuous_gains": {
                    k: v for k, v in self.load(RUNS[("continuous", "q0")]).controller.params if k.startswith("k_")
                },
                "hybrid_gains": dict(scn.controller.params),
                "settling": f"rotation <= {ANGLE_TOL:g} rad and position <= {TRANSLATION_TOL:g} m",
            },
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| law | from | eta0 | final eta | rotation travelled (rad) | sqrt(int |tau|^2 dt) | "
            "sqrt(int |f|^2 dt) | settling time (s) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        rows[1] = rows[1].replace("|tau|", "\\|tau\\|").replace("|f|", "\\|f\\|")
        for law, start in RUNS:
            m = result.measured[f"{law}.{start}"]
            settle = "not settled" if m["settling_time"] is None else f"{m['settling_time']:.2f}"
            rows.append(
                f"| {law} | {start} | {m['initial_eta']:.4f} | {m['final_eta']:.4f} | "
                f"{m['rotation_travelled']:.3f} | {m['torque_effort']:.3f} | {m['force_effort']:.3f} | {settle} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "FT1": f"From the negated quaternion (eta0 < 0) the continuous law of Filipe-Tsiotras unwinds: it ends at "
            f"+1 (eta >= {FINAL_ETA:g}) and travels more rotation than from q0 and than the hybrid law",
            "FT2": "The hybrid pose law moves the body the same way from q0 and -q0 (the same pose): rotation, torque "
            f"and force equal to {SAME_MOTION_RTOL:g} relative, ending at the nearer of +-1 (final eta "
            f"times the initial sign >= {FINAL_ETA:g})",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        m = result.measured
        st = self.statements()
        m1 = {
            "continuous.-q0.final_eta": m["continuous.-q0"]["final_eta"],
            "continuous.-q0.rotation": m["continuous.-q0"]["rotation_travelled"],
            "continuous.q0.rotation": m["continuous.q0"]["rotation_travelled"],
            "hybrid.-q0.rotation": m["hybrid.-q0"]["rotation_travelled"],
        }
        hq, hn = m["hybrid.q0"], m["hybrid.-q0"]
        rel = max(
            abs(hq[k] - hn[k]) / max(abs(hq[k]), 1e-300)
            for k in ("rotation_travelled", "torque_effort", "force_effort")
        )
        m2 = {
            "relative_difference": rel,
            "-q0.final_eta_times_initial_sign": hn["final_eta"] * np.sign(hn["initial_eta"]),
            "q0.final_eta_times_initial_sign": hq["final_eta"] * np.sign(hq["initial_eta"]),
        }
        return [
            claim(
                "FT1",
                self.name,
                st["FT1"],
                m1,
                [
                    {"left": "continuous.-q0.final_eta", "op": ">=", "right": FINAL_ETA},
                    {"left": "continuous.-q0.rotation", "op": ">", "right": "continuous.q0.rotation"},
                    {"left": "continuous.-q0.rotation", "op": ">", "right": "hybrid.-q0.rotation"},
                ],
            ),
            claim(
                "FT2",
                self.name,
                st["FT2"],
                m2,
                [
                    {"left": "relative_difference", "op": "<=", "right": SAME_MOTION_RTOL},
                    {"left": "-q0.final_eta_times_initial_sign", "op": ">=", "right": FINAL_ETA},
                    {"left": "q0.final_eta_times_initial_sign", "op": ">=", "right": FINAL_ETA},
                ],
            ),
        ]
