r"""The Comau SMART SiX following waypoints joined by ScLERP (kinematic level, noise-free).

Four end-effector poses 3 s apart (the forward kinematics of
``theta0 + k (0.2, 0.1, 0.1, 0.2, 0.15, 0.3)`` rad, ``k = 0 .. 3``) joined by
:class:`~dqhybrid.systems.Waypoints` (ScLERP, quintic rest-to-rest timing); the
arm starts 0.05 rad off in every joint (signs +, -, +, +, -, +). Four laws, each with its tracking
feed-forward: hybrid, discontinuous, continuous and DQ Robotics' pseudoinverse
law. Reported per law: the largest and RMS rotation and translation errors after
:data:`SETTLE_S` (five time constants of the slowest law), the joint travel ``sum |d theta|`` and the largest joint
excursion.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.algebra import translation
from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import ANGLE_TOL, TRANSLATION_TOL

__all__ = ["ComauWaypoints", "LAWS", "SETTLE_S"]

#: The laws compared (scenario ``track_comau_LAW``).
LAWS = ("hybrid", "discontinuous", "continuous", "pseudoinverse")
#: Errors are judged after this time (s): the arm starts off the reference, and the slowest law's
#: rotation error decays at k1/2 = 1 per second (k1 = 2): five time constants.
SETTLE_S = 5.0


@register_experiment
class ComauWaypoints(Experiment[Settings]):
    """The Comau following ScLERP waypoints: tracking error and joint travel per law."""

    name = "comau_waypoints"
    title = "The Comau SMART SiX following ScLERP waypoints (kinematic, noise-free)"
    label = "TW"
    order = 3
    scenarios = tuple(f"track_comau_{law}" for law in LAWS)

    def n_ticks(self, settings: Settings) -> int:
        return len(LAWS)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        for law, name in zip(LAWS, self.scenarios):
            r = _runs.run_scenario(self.load(name))
            a = r.arrays
            t, e = a["t"], a["x_e"]
            late = t >= SETTLE_S
            q = e[:, :4]
            angle = 2.0 * np.arccos(np.minimum(np.abs(q[:, 0]) / np.linalg.norm(q, axis=-1), 1.0))
            dist = np.linalg.norm(translation(e, frame="body"), axis=-1)
            measured[law] = {
                "max_rotation_error": float(np.max(angle[late])),
                "rms_rotation_error": float(np.sqrt(np.mean(angle[late] ** 2))),
                "max_translation_error": float(np.max(dist[late])),
                "rms_translation_error": float(np.sqrt(np.mean(dist[late] ** 2))),
                "joint_travel": float(r.metrics["joint_travel"]),
                "max_joint_excursion": float(r.metrics["max_joint_excursion"]),
                "n_switches": int(r.metrics["n_switches"]),
            }
            step = max(1, len(t) // 900)
            series[law] = {
                "t": t[::step],
                "angle": angle[::step],
                "dist": dist[::step],
                "p_d": translation(a["x_d"][::step], frame="reference"),
                "p_m": translation(a["x_m"][::step], frame="reference"),
                "theta": a["theta"][::step],
                "r_d": a["x_d"][::step, :4],
                "r_m": a["x_m"][::step, :4],
                "x_d": a["x_d"][::step],
            }
            tick()
        first = self.load(self.scenarios[0])
        return self.result(
            "ok",
            {
                "robot": dict(first.plant.params).get("robot", "comau_smart_six"),
                "horizon_s": first.horizon,
                "period_s": first.sampling.period,
                "waypoint_times_s": list(dict(first.reference.params)["times"]),
                "settle_s": SETTLE_S,
                "gains": {law: dict(self.load(n).controller.params) for law, n in zip(LAWS, self.scenarios)},
            },
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            f"Errors after t = {SETTLE_S:g} s:",
            "",
            "| law | max rotation error (rad) | RMS rotation error (rad) | max translation error (m) | "
            "RMS translation error (m) | joint travel (rad) | largest joint excursion (rad) |",
            "|---|---|---|---|---|---|---|",
        ]
        for law in LAWS:
            m = result.measured[law]
            rows.append(
                f"| {law} | {m['max_rotation_error']:.2e} | {m['rms_rotation_error']:.2e} | "
                f"{m['max_translation_error']:.2e} | {m['rms_translation_error']:.2e} | "
                f"{m['joint_travel']:.3f} | {m['max_joint_excursion']:.3f} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TW1": f"With the feed-forward every law follows the waypoints: after {SETTLE_S:g} s the rotation error "
            f"stays <= {ANGLE_TOL:g} rad and the translation error <= {TRANSLATION_TOL:g} m"
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        m = result.measured
        measured = {f"{law}.{k}": m[law][k] for law in LAWS for k in ("max_rotation_error", "max_translation_error")}
        rule = [
            c
            for law in LAWS
            for c in (
                {"left": f"{law}.max_rotation_error", "op": "<=", "right": ANGLE_TOL},
                {"left": f"{law}.max_translation_error", "op": "<=", "right": TRANSLATION_TOL},
            )
        ]
        return [claim("TW1", self.name, self.statements()["TW1"], measured, rule)]
