r"""Kinematic tracking under noise: a reference spinning through several turns, from an error near ``eta_e = 0``.

The reference turns about its z axis at 1 rad/s (drifting 0.1 m/s along its x
axis) for 20 s, about 3.2 turns; the initial error is a turn of 3.34 rad
(``eta_e0 = -0.1``) about x with ``p_e = (0.5, 0, 0.2)`` m, and the measured
``eta_e`` carries Gaussian noise (std 0.1) at every sample (T = 10 ms). Four
laws, each with the tracking feed-forward: the hybrid law (``k = 1``,
``delta = 0.3``), the discontinuous law, the continuous law (``h = 1``) and the
memoryless shortest-path law (:class:`dqhybrid.control.ShortestPath`).
``n_seeds`` seeds per law. Two gain *readings* (:data:`GAINS`): the files' gains
(``k = 1``, 20 s), and a quarter of them over 60 s (``k = 0.25``, the order of the
paper's slow experiments): how long the error lingers near ``eta_e = 0`` -- and so
how often noise can flip a memoryless law -- scales with ``1/k``. Reported per law (medians over the seeds): switches,
the rotation the error travels (``sum 2 acos |q_e,k . q_e,k+1|``, the motion
relative to the reference), the rotation the body travels beyond the
reference's own (``int |w| dt - int |w_d| dt``), the RMS rotation error over the
last quarter of the horizon, and the fraction of seeds ending at ``eta_e > 0``.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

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

__all__ = ["KinematicTracking", "LAWS", "TRACKED_RMS", "GAINS"]

#: The laws compared (scenario ``track_spin_LAW``).
LAWS = ("hybrid", "discontinuous", "continuous", "shortest_path")
#: The gain readings: name -> (factor on the files' gains, horizon in s; None: the file's).
GAINS: dict[str, tuple[float, float | None]] = {"k=1": (1.0, None), "k=0.25": (0.25, 60.0)}
#: After convergence a law tracks: RMS rotation error over the last quarter of the horizon below this (rad).
TRACKED_RMS = 0.05


def _error_rotation(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """``sum_k 2 acos |q_k . q_k+1|`` over the samples of the error rotations ``e[..., :4]`` ``(K+1, n, 8)``."""
    q = e[..., :4] / np.linalg.norm(e[..., :4], axis=-1, keepdims=True)
    c = np.abs(np.sum(q[1:] * q[:-1], axis=-1))
    return np.sum(2.0 * np.arccos(np.minimum(c, 1.0)), axis=0)


def _angle(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation angle of the nearer of ``+-x_e`` (rad)."""
    q = e[..., :4]
    return 2.0 * np.arccos(np.minimum(np.abs(q[..., 0]) / np.linalg.norm(q, axis=-1), 1.0))


@register_experiment
class KinematicTracking(Experiment[Settings]):
    """A spinning reference, an initial error near eta_e = 0, eta noise: four laws with the tracking feed-forward."""

    name = "tracking"
    title = "Kinematic tracking of a spinning reference from eta_e0 = -0.1 under noise"
    label = "TK"
    order = 1
    scenarios = tuple(f"track_spin_{law}" for law in LAWS)

    def n_ticks(self, settings: Settings) -> int:
        return len(LAWS) * len(GAINS)

    def _scenario(self, name: str, reading: str) -> Any:
        factor, horizon = GAINS[reading]
        if factor == 1.0 and horizon is None:
            return self.load(name)
        base = self.load(name)
        raw = cast("dict[str, Any]", base.raw)  # a parsed file keeps its document
        ov: dict[str, Any] = {
            f"controller.{k}": v * factor for k, v in raw["controller"].items() if k in ("k", "k1", "k2")
        }
        if horizon is not None:
            ov["scenario.horizon"] = horizon
        return self.load(name, **ov)

    def run(self, settings: Settings, tick: Callable[[], object]) -> ExperimentResult:
        measured: dict[str, Any] = {}
        series: dict[str, Any] = {}
        first = self.load(self.scenarios[0])
        gains: dict[str, Any] = {}
        for reading in GAINS:
            for law, name in zip(LAWS, self.scenarios):
                scn = self._scenario(name, reading)
                gains[f"{reading}.{law}"] = dict(scn.controller.params)
                plant, ctl, ref = scn.plant.build(), scn.controller.build(), scn.reference.build()
                x0, _ = initial_state(scn, plant, scn.seed)
                period = scn.sampling.period
                sol = _runs.batch(
                    plant,
                    ctl,
                    scn.noise.build(),
                    x0,
                    scn.horizon,
                    period,
                    seed=settings.seed,
                    n=settings.n_seeds,
                    save="all",
                    reference=ref,
                )
                s = _runs.summary_of(sol)
                e = np.asarray(sol.error)
                t = np.asarray(sol.t)
                w = np.linalg.norm(np.asarray(sol.u)[..., :3], axis=-1)
                w_d = np.linalg.norm(np.asarray(ref.sample(0.0).xi_d)[:3])
                late = t >= 0.75 * scn.horizon
                rms = np.sqrt(np.mean(_angle(e[late]) ** 2, axis=0))
                n_sw = np.asarray(s.n_switches, dtype=np.float64)
                measured[f"{reading}.{law}"] = {
                    "horizon_s": scn.horizon,
                    "switches_median": float(np.median(n_sw)),
                    "switches_max": float(np.max(n_sw)),
                    "frac_chattering": float(np.mean(n_sw >= CHATTER_MIN_SWITCHES)),
                    "frac_calm": float(np.mean(n_sw <= CALM_MAX_SWITCHES)),
                    "error_rotation_median": float(np.median(_error_rotation(e))),
                    "extra_rotation_median": float(np.median(period * np.sum(w, axis=0) - w_d * scn.horizon)),
                    "rms_late_median": float(np.median(rms)),
                    "rms_late_max": float(np.max(rms)),
                    "frac_final_eta_positive": float(np.mean(e[-1, :, 0] > 0)),
                }
                step = max(1, len(t) // 1000)
                series[f"{reading}.{law}"] = {
                    "t": t[::step],
                    "eta": e[::step, 0, 0],
                    "h": np.asarray(sol.memory)[::step, 0, 0],
                    "angle": _angle(e[::step, 0]),
                }
                tick()
        ref = first.reference.build()
        return self.result(
            "ok",
            {
                "readings": {r: f"gains x {f:g}, horizon {h or first.horizon:g} s" for r, (f, h) in GAINS.items()},
                "period_s": first.sampling.period,
                "n_seeds": settings.n_seeds,
                "reference_twist": list(ref.sample(0.0).xi_d),
                "initial_eta_e": float(initial_state(first, first.plant.build(), first.seed)[0][0]),
                "noise": dict(first.noise.params) | {"kind": first.noise.kind},
                "gains": gains,
            },
            measured,
            series,
        )

    def tables(self, result: ExperimentResult) -> list[str]:
        rows = [
            "",
            "| gains | law | switches (median, max) | error rotation (rad) | body rotation beyond the "
            "reference's (rad) | RMS rotation error, last quarter (rad; median, max) | ends at eta_e > 0 |",
            "|---|---|---|---|---|---|---|",
        ]
        for reading in GAINS:
            for law in LAWS:
                m = result.measured[f"{reading}.{law}"]
                rows.append(
                    f"| {reading} | {law} | {m['switches_median']:g}, {m['switches_max']:g} | "
                    f"{m['error_rotation_median']:.3f} | {m['extra_rotation_median']:.3f} | "
                    f"{m['rms_late_median']:.2e}, {m['rms_late_max']:.2e} | "
                    f"{percent(m['frac_final_eta_positive'])} |"
                )
        return rows

    def statements(self) -> dict[str, str]:
        return {
            "TK1": f"Tracking from eta_e0 = -0.1 under eta noise, the memoryless laws (discontinuous, shortest path) "
            f"chatter ({CHATTERING} in >= {percent(FRACTION)} of seeds) and the hybrid law does not ({CALM} in "
            f">= {percent(FRACTION)})",
            "TK2": "The continuous law unwinds relative to the reference: its error travels more rotation than the "
            "hybrid law's (medians)",
            "TK3": f"The hysteresis costs no accuracy: after convergence every law tracks (RMS rotation error over the "
            f"last quarter <= {TRACKED_RMS:g} rad in every seed)",
        }

    def judge(self, result: ExperimentResult) -> list[dict[str, Any]]:
        st = self.statements()
        out = []
        for reading in GAINS:
            m = {law: result.measured[f"{reading}.{law}"] for law in LAWS}
            m1 = {
                "hybrid.frac_calm": m["hybrid"]["frac_calm"],
                "discontinuous.frac_chattering": m["discontinuous"]["frac_chattering"],
                "shortest_path.frac_chattering": m["shortest_path"]["frac_chattering"],
                "hybrid.switches_median": m["hybrid"]["switches_median"],
                "discontinuous.switches_median": m["discontinuous"]["switches_median"],
                "shortest_path.switches_median": m["shortest_path"]["switches_median"],
            }
            m2 = {
                "continuous.error_rotation": m["continuous"]["error_rotation_median"],
                "hybrid.error_rotation": m["hybrid"]["error_rotation_median"],
                "continuous.frac_final_eta_positive": m["continuous"]["frac_final_eta_positive"],
                "hybrid.frac_final_eta_positive": m["hybrid"]["frac_final_eta_positive"],
            }
            m3 = {f"{law}.rms_late_max": m[law]["rms_late_max"] for law in LAWS}
            out += [
                claim(
                    "TK1",
                    self.name,
                    st["TK1"],
                    m1,
                    [
                        {"left": "discontinuous.frac_chattering", "op": ">=", "right": FRACTION},
                        {"left": "shortest_path.frac_chattering", "op": ">=", "right": FRACTION},
                        {"left": "hybrid.frac_calm", "op": ">=", "right": FRACTION},
                    ],
                    reading=reading,
                ),
                claim(
                    "TK2",
                    self.name,
                    st["TK2"],
                    m2,
                    [{"left": "continuous.error_rotation", "op": ">", "right": "hybrid.error_rotation"}],
                    reading=reading,
                ),
                claim(
                    "TK3",
                    self.name,
                    st["TK3"],
                    m3,
                    [{"left": f"{law}.rms_late_max", "op": "<=", "right": TRACKED_RMS} for law in LAWS],
                    reading=reading,
                ),
            ]
        return out
