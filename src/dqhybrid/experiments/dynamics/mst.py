r"""Mayhew, Sanfelice and Teel (2011), examples 1 and 2, in both published readings of their settings.

MST's hybrid attitude law ``tau = -c h eps - K_w w`` with hysteresis
``delta = 0.4`` against its two limits, the discontinuous law (``delta = 0``:
``h = sgn(eta)``) and the unwinding law (``delta = 2``: never jumps), on a
torque-driven body for 70 s, under MST's noise ``q_m = (q + m e)/|q + m e|``
(``m ~ U[0, 0.2]``, ``e`` uniform on S^3, fresh at each sample). Two codes
reproduce the paper and disagree on inertia and damping; both are run as
*readings* (:data:`READINGS`): Crassidis's (``J = 10 diag(v)``, ``K_w = I``)
and the HybridSystemsLab's (``J = diag(10, 20, 30)``, ``K_w = 4 I``). Every
parameter is in the scenario files ``mst_<reading>_<example>_<law>.toml``.

Example 1 starts on the discontinuity ``q0 = (0, v)`` at rest; example 2 at
``eta0 = -0.2`` spinning at ``0.5 v``. Monte Carlo cells of ``n_seeds`` seeds
at the files' sample period (quick runs: :data:`QUICK_PERIOD`); the
rotation travelled and the torque spent (``sqrt(int |tau|^2 dt)``) come from
the full trajectories (:func:`dqhybrid.experiments.core.runs.wrench_cell`).

See ``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.control import NoNoise
from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import (
    CALM,
    CALM_MAX_SWITCHES,
    CHATTER_MIN_SWITCHES,
    CHATTERING,
    FRACTION,
    percent,
)
from dqhybrid.experiments.run import initial_state

__all__ = ["MST", "READINGS", "EXAMPLES", "LAWS", "QUICK_PERIOD", "scenario_name"]

#: The two readings of MST's settings, and where each comes from.
READINGS = {
    "crassidis": "Crassidis's MATLAB (Markley & Crassidis, Ex. 7.7): J = 10 diag(v), c = 1, K_w = I",
    "hsl": "HybridSystemsLab Setpoint/: J = diag(10, 20, 30), c = 1, K_w = 4 I",
}
#: MST's two examples.
EXAMPLES = ("ex1", "ex2")
#: The law and its two limits (``delta`` in the files: 0.4, 0, 2).
LAWS = ("hybrid", "discontinuous", "unwinding")
#: The sample period of the quick run (s): half the files' rate.
QUICK_PERIOD = 0.002


def scenario_name(reading: str, example: str, law: str) -> str:
    """The shipped scenario file of one (reading, example, law)."""
    return f"mst_{reading}_{example}_{law}"


def _stats(m: dict[str, Any]) -> dict[str, float]:
    n = np.asarray(m["n_switches"], dtype=np.float64)
    out = {
        "n_seeds": int(n.size),
        "switches_median": float(np.median(n)),
        "switches_max": float(np.max(n)),
        "frac_chattering": float(np.mean(n >= CHATTER_MIN_SWITCHES)),
        "frac_calm": float(np.mean(n <= CALM_MAX_SWITCHES)),
        "frac_final_eta_positive": float(np.mean(np.asarray(m["final_eta"]) > 0)),
    }
    for k in ("rotation_travelled", "torque_effort"):
        if k in m:
            out[f"{k}_median"] = float(np.median(m[k]))
            out[f"{k}_mean"] = float(np.mean(m[k]))
    return out


@register_experiment
class MST(Experiment[Settings]):
    """MST 2011 examples 1 and 2 at the wrench level, both readings of their settings."""

    name = "mst"
    title = "Mayhew-Sanfelice-Teel (2011), examples 1 and 2 (dynamic level)"
    label = "MST"
    order = 1
    scenarios = tuple(scenario_name(r, e, law) for r in READINGS for e in EXAMPLES for law in LAWS)

    def n_ticks(self, settings: Settings) -> int:
        return len(self.scenarios)

    def _period(self, settings: Settings) -> float:
        return QUICK_PERIOD if settings.quick else self.load(self.scenarios[0]).sampling.period

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        period = self._period(settings)
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        for r in READINGS:
            for e in EXAMPLES:
                cell: dict[str, Any] = {}
                for law in LAWS:
                    scn = self.load(scenario_name(r, e, law))
                    plant, ctl = scn.plant.build(), scn.controller.build()
                    x0, _ = initial_state(scn, plant, scn.seed)
                    free = _runs.batch(plant, ctl, NoNoise(), x0, scn.horizon, period, seed=scn.seed, n=1, save="all")
                    if e == "ex2":  # rotation and torque from the full trajectories
                        m = _runs.wrench_cell(
                            plant,
                            ctl,
                            scn.noise.build(),
                            x0,
                            scn.horizon,
                            period,
                            seed=settings.seed,
                            n=settings.n_seeds,
                        )
                    else:
                        s = _runs.summary_of(
                            _runs.batch(
                                plant,
                                ctl,
                                scn.noise.build(),
                                x0,
                                scn.horizon,
                                period,
                                seed=settings.seed,
                                n=settings.n_seeds,
                            )
                        )
                        m = {
                            "n_switches": np.asarray(s.n_switches, dtype=np.float64),
                            "final_eta": np.asarray(s.final_x)[:, 0],
                        }
                    u = np.asarray(free.u)[:, 0]
                    w = np.asarray(free.x)[:, 0, 8:11]
                    cell[law] = {
                        **_stats(m),
                        "noise_free": {
                            "rotation_travelled": float(period * np.sum(np.linalg.norm(w[:-1], axis=-1))),
                            "torque_effort": float(np.sqrt(period * np.sum(u[:, 3:] ** 2))),
                            "n_switches": int(np.asarray(_runs.summary_of(free).n_switches)[0]),
                            "final_eta": float(np.asarray(free.x)[-1, 0, 0]),
                        },
                    }
                    keep = np.asarray(free.t) <= 15.0
                    series[f"{r}.{e}.{law}"] = {
                        "t": np.asarray(free.t)[keep][::10],
                        "eta": np.asarray(free.x)[keep, 0, 0][::10],
                        "h": np.asarray(free.memory)[keep, 0, 0][::10],
                    }
                    tick()
                measured[f"{r}.{e}"] = cell
        first = self.load(self.scenarios[0])
        return self.result(
            "ok",
            {
                "readings": READINGS,
                "horizon_s": first.horizon,
                "period_s": period,
                "n_seeds": settings.n_seeds,
                "noise": "mst_quaternion m_max = 0.2",
                "deltas": {
                    law: dict(self.load(scenario_name("hsl", "ex1", law)).controller.params)["delta"] for law in LAWS
                },
            },
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| reading | example | law | switches (median, max) | rotation median (rad) | torque median | "
            "noise-free: rotation, torque, final eta |",
            "|---|---|---|---|---|---|---|",
        ]
        for key, cell in result.measured.items():
            r, e = key.split(".")
            for law in LAWS:
                c = cell[law]
                nf = c["noise_free"]
                rot = f"{c['rotation_travelled_median']:.3f}" if "rotation_travelled_median" in c else "–"
                tq = f"{c['torque_effort_median']:.3f}" if "torque_effort_median" in c else "–"
                rows.append(
                    f"| {r} | {e} | {law} | {c['switches_median']:g}, {c['switches_max']:g} | {rot} | {tq} | "
                    f"{nf['rotation_travelled']:.3f}, {nf['torque_effort']:.3f}, {nf['final_eta']:.3f} |"
                )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "MST1": f"Example 1 under MST's noise: the discontinuous law chatters ({CHATTERING} in >= "
            f"{percent(FRACTION)} of seeds), the hybrid law does not ({CALM} in >= {percent(FRACTION)})",
            "MST2": "Example 2: the unwinding law travels the longest rotation and spends the most torque "
            "(sqrt(int |tau|^2 dt)), median over the seeds under noise",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        st = self.statements()
        out = []
        period = result.settings["period_s"]
        for r in READINGS:
            c1 = result.measured[f"{r}.ex1"]
            m1 = {
                "discontinuous.frac_chattering": c1["discontinuous"]["frac_chattering"],
                "discontinuous.switches_median": c1["discontinuous"]["switches_median"],
                "hybrid.frac_calm": c1["hybrid"]["frac_calm"],
                "hybrid.switches_max": c1["hybrid"]["switches_max"],
            }
            out.append(
                claim(
                    "MST1",
                    self.name,
                    st["MST1"],
                    m1,
                    [
                        {"left": "discontinuous.frac_chattering", "op": ">=", "right": FRACTION},
                        {"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION},
                    ],
                    reading=r,
                    period=period,
                )
            )
            c2 = result.measured[f"{r}.ex2"]
            m2: dict[str, Any] = {}
            for law in LAWS:
                m2[f"{law}.rotation"] = c2[law]["rotation_travelled_median"]
                m2[f"{law}.torque"] = c2[law]["torque_effort_median"]
            out.append(
                claim(
                    "MST2",
                    self.name,
                    st["MST2"],
                    m2,
                    [
                        {"left": "unwinding.rotation", "op": ">", "right": "hybrid.rotation"},
                        {"left": "unwinding.rotation", "op": ">", "right": "discontinuous.rotation"},
                        {"left": "unwinding.torque", "op": ">", "right": "hybrid.torque"},
                        {"left": "unwinding.torque", "op": ">", "right": "discontinuous.torque"},
                    ],
                    reading=r,
                    period=period,
                )
            )
        return out
