r"""A chaser tracking a tumbling target at the dynamic level, from ``eta_e < 0`` under noise.

Filipe and Tsiotras's chaser (``m = 100`` kg, their inertia) tracks a target in
constant screw motion (``w_d = (0.03, -0.02, 0.05)`` rad/s, ``v_d = (0.02, 0, 0)``
m/s) for 300 s, from their attitude negated (``eta_e0 = -0.332``) at
``p_e = (2, 2, 2)`` m, with Gaussian noise on the measured ``eta`` (0.05) and body
twist (0.002) at every sample. Two laws, each with the model-based tracking
feed-forward: the hybrid pose law (:class:`~dqhybrid.control.HybridPoseWrench`) and
Filipe and Tsiotras's continuous law. ``n_seeds`` seeds each, run
:data:`CHUNK` at a time with every sample kept. Reported (medians): the unwinding
ratio (the rotation the error travels, ``sum 2 acos |q_e,k . q_e,k+1|``, over the
initial error's angle ``2 acos |eta_e0|``), ``sqrt(int |tau|^2 dt)``,
``sqrt(int |f|^2 dt)``, switches and the final ``eta_e``.

See ``docs/reproduction.md``, ``docs/dynamics.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from dqhybrid.experiments.core import Experiment, ExperimentResult, Settings, register_experiment
from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.claims import claim
from dqhybrid.experiments.core.criteria import CALM, CALM_MAX_SWITCHES, FINAL_ETA, FRACTION, percent
from dqhybrid.experiments.run import initial_state
from dqhybrid.experiments.tracking.kinematic import _error_rotation

__all__ = ["Chaser", "LAWS", "CHUNK"]

#: The laws compared (scenario ``chaser_LAW``).
LAWS = ("hybrid", "continuous")
#: Trials per simulate call (whole trajectories are kept for the torque's integral).
CHUNK = 10


@register_experiment
class Chaser(Experiment[Settings]):
    """A chaser tracking a tumbling target from eta_e0 < 0 under noise: hybrid pose law vs Filipe-Tsiotras."""

    name = "chaser"
    title = "A chaser tracking a tumbling target from eta_e0 < 0 under noise (dynamic level)"
    label = "TC"
    order = 2
    scenarios = tuple(f"chaser_{law}" for law in LAWS)

    def n_ticks(self, settings: Settings) -> int:
        return len(LAWS)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        for law, name in zip(LAWS, self.scenarios):
            scn = self.load(name)
            plant, ctl, ref = scn.plant.build(), scn.controller.build(), scn.reference.build()
            x0, _ = initial_state(scn, plant, scn.seed)
            period = scn.sampling.period
            parts: dict[str, list[Any]] = {k: [] for k in ("n_sw", "rot", "tau", "f", "eta")}
            eta0 = None
            for s0 in range(0, settings.n_seeds, CHUNK):
                n = min(CHUNK, settings.n_seeds - s0)
                sol = _runs.batch(
                    plant,
                    ctl,
                    scn.noise.build(),
                    x0,
                    scn.horizon,
                    period,
                    seed=settings.seed,
                    n=n,
                    first=s0,
                    save="all",
                    reference=ref,
                )
                e, u = np.asarray(sol.error), np.asarray(sol.u)
                eta0 = float(e[0, 0, 0])
                parts["n_sw"].append(np.asarray(_runs.summary_of(sol).n_switches, dtype=np.float64))
                parts["rot"].append(_error_rotation(e))
                parts["tau"].append(np.sqrt(period * np.sum(u[..., 3:] ** 2, axis=(0, 2))))
                parts["f"].append(np.sqrt(period * np.sum(u[..., :3] ** 2, axis=(0, 2))))
                parts["eta"].append(e[-1, :, 0])
                if s0 == 0:
                    step = max(1, e.shape[0] // 3000)
                    series[law] = {
                        "t": np.asarray(sol.t)[::step],
                        "eta": e[::step, 0, 0],
                        "h": np.asarray(sol.memory)[::step, 0, 0],
                    }
            v = {k: np.concatenate(p) for k, p in parts.items()}
            angle0 = 2.0 * np.arccos(min(abs(eta0 if eta0 is not None else 1.0), 1.0))
            measured[law] = {
                "initial_eta_e": eta0,
                "unwinding_ratio_median": float(np.median(v["rot"]) / angle0),
                "torque_effort_median": float(np.median(v["tau"])),
                "force_effort_median": float(np.median(v["f"])),
                "switches_median": float(np.median(v["n_sw"])),
                "switches_max": float(np.max(v["n_sw"])),
                "frac_calm": float(np.mean(v["n_sw"] <= CALM_MAX_SWITCHES)),
                "final_eta_median": float(np.median(v["eta"])),
                "frac_final_eta_positive": float(np.mean(v["eta"] > 0)),
            }
            tick()
        first = self.load(self.scenarios[0])
        return self.result(
            "ok",
            {
                "horizon_s": first.horizon,
                "period_s": first.sampling.period,
                "n_seeds": settings.n_seeds,
                "target_twist": list(first.reference.build().sample(0.0).xi_d),
                "noise": first.noise.build().parameters(),
                "gains": {law: dict(self.load(n).controller.params) for law, n in zip(LAWS, self.scenarios)},
            },
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| law | unwinding ratio | sqrt(int |tau|^2 dt) | sqrt(int |f|^2 dt) | switches (median, max) | "
            "final eta_e (median) | ends at eta_e > 0 |",
            "|---|---|---|---|---|---|---|",
        ]
        for law in LAWS:
            m = result.measured[law]
            rows.append(
                f"| {law} | {m['unwinding_ratio_median']:.3f} | {m['torque_effort_median']:.3f} | "
                f"{m['force_effort_median']:.3f} | {m['switches_median']:g}, {m['switches_max']:g} | "
                f"{m['final_eta_median']:.4f} | {percent(m['frac_final_eta_positive'])} |"
            )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TC1": f"From eta_e0 < 0 the continuous law unwinds while tracking: it ends at eta_e = +1 (median >= "
            f"{FINAL_ETA:g}) and its unwinding ratio exceeds the hybrid law's (medians)",
            "TC2": f"Under pose and twist noise the hybrid pose law does not chatter ({CALM} in >= "
            f"{percent(FRACTION)} of seeds) and ends at the nearer of +-1 (median eta_e <= -{FINAL_ETA:g})",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        m = result.measured
        st = self.statements()
        m1 = {
            "continuous.final_eta": m["continuous"]["final_eta_median"],
            "continuous.unwinding_ratio": m["continuous"]["unwinding_ratio_median"],
            "hybrid.unwinding_ratio": m["hybrid"]["unwinding_ratio_median"],
            "continuous.torque": m["continuous"]["torque_effort_median"],
            "hybrid.torque": m["hybrid"]["torque_effort_median"],
        }
        m2 = {
            "hybrid.frac_calm": m["hybrid"]["frac_calm"],
            "hybrid.switches_max": m["hybrid"]["switches_max"],
            "hybrid.minus_final_eta": -m["hybrid"]["final_eta_median"],
        }
        return [
            claim(
                "TC1",
                self.name,
                st["TC1"],
                m1,
                [
                    {"left": "continuous.final_eta", "op": ">=", "right": FINAL_ETA},
                    {"left": "continuous.unwinding_ratio", "op": ">", "right": "hybrid.unwinding_ratio"},
                ],
            ),
            claim(
                "TC2",
                self.name,
                st["TC2"],
                m2,
                [
                    {"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION},
                    {"left": "hybrid.minus_final_eta", "op": ">=", "right": FINAL_ETA},
                ],
            ),
        ]
