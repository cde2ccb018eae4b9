r"""What several experiments share: the rules' thresholds, noise readings, Monte Carlo statistics.

Thresholds are named constants, and every statement or report text that
shows one is formatted from the constant its rule uses (:data:`CHATTERING`,
:data:`CALM`, :func:`percent`), so the two cannot disagree.

Noise readings: the paper prints one number ``s`` per noise experiment
(``N(0, 0.16)``, ``std 0.1``, ``N(0, 0.09)``). The *variance* reading uses a
standard deviation ``sqrt(s)``, the *std* reading ``s`` itself. The printed
number is a fact of the paper (:class:`PrintedNoise`); the scenario files
write the std of one reading, and :meth:`PrintedNoise.check` fails if they
disagree.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.experiments.paper import _runs

if TYPE_CHECKING:
    from dqhybrid.experiments.paper._base import Experiment, PaperSettings
    from dqhybrid.experiments.run import RunResult
    from dqhybrid.experiments.scenario import Scenario
    from dqhybrid.systems import Summary

_T = TypeVar("_T")

__all__ = [
    "CHATTER_MIN_SWITCHES",
    "CALM_MAX_SWITCHES",
    "FRACTION",
    "ETA_CONVERGED",
    "ETA_CONVERGED_ANGLE",
    "ANGLE_TOL",
    "TRANSLATION_TOL",
    "FINAL_ETA",
    "CONFIDENCE",
    "Z_CONFIDENCE",
    "READINGS",
    "CHATTERING",
    "CALM",
    "percent",
    "number",
    "PrintedNoise",
    "reading_std",
    "cell_statistics",
    "sensitivity",
    "sensitivity_periods",
    "sensitivity_ticks",
    "series_of",
    "initial_state_info",
    "period_key",
    "gain_of",
    "agreed",
    "DELAY_KEYS",
    "DELAYED_DISCONTINUOUS",
    "DELAY_ONLY_DISCONTINUOUS",
    "cross_law",
]

#: Chattering: at least this many switches within the horizon.
CHATTER_MIN_SWITCHES = 10
#: "No chattering": at most this many switches within the horizon.
CALM_MAX_SWITCHES = 2
#: A Monte Carlo claim needs at least this fraction of the seeds.
FRACTION = 0.95
#: Convergence of the slow experiments (#1, #6): ``|eta| >= ETA_CONVERGED`` for the rest of the horizon.
ETA_CONVERGED = 0.9
#: The rotation error (rad) at ``|eta| = ETA_CONVERGED``: the kernel's angle threshold for that criterion.
ETA_CONVERGED_ANGLE = 2.0 * math.acos(ETA_CONVERGED)
#: Convergence of the fast experiments (#2, #3): rotation error (rad) and ``|p|`` at most these.
ANGLE_TOL = 1e-2
TRANSLATION_TOL = 1e-2
#: "Ends at eta = +-1": ``|final eta| >= FINAL_ETA``.
FINAL_ETA = 0.99
#: Confidence level of the intervals (of the mean: normal approximation, ``Z_CONFIDENCE``; of the median:
#: order statistics).
CONFIDENCE = 0.95
Z_CONFIDENCE = 1.96
#: The two readings of a printed noise number, in report order.
READINGS = ("variance", "std")


def percent(fraction: float) -> str:
    """``0.95 -> "95%"``: a fraction as the report prints it."""
    return f"{fraction:.0%}"


def number(value: float) -> str:
    """A threshold as the report prints it: ``format(value, "g")`` with a short exponent (``1e-9``, not ``1e-09``)."""
    return re.sub(r"e([+-])0+(\d)", r"e\1\2", f"{value:g}").replace("e+", "e")


#: How statements name the chattering and no-chattering thresholds.
CHATTERING = f">= {CHATTER_MIN_SWITCHES} switches within the horizon"
CALM = f"<= {CALM_MAX_SWITCHES} switches within the horizon"


def reading_std(printed: float, reading: str) -> float:
    """The standard deviation of a printed noise number under a reading (``"variance"`` or ``"std"``)."""
    return math.sqrt(printed) if reading == "variance" else float(printed)


@dataclass(frozen=True)
class PrintedNoise:
    """The noise number the paper prints for an experiment, and the scenario files that hold it.

    Attributes
    ----------
    printed : float
        The printed number.
    wording : str
        How the text prints it, with ``{printed}`` for the number (``"N(0, {printed:g}), called a variance"``).
    called : str or None
        What the text calls it (``"a variance"``, ``"a standard deviation"``; ``None``: no word).
    files : tuple of (str, str)
        ``(scenario, reading)``: shipped scenario files whose ``noise.std`` is the printed number under
        that reading.
    """

    printed: float
    wording: str
    called: str | None
    files: tuple[tuple[str, str], ...] = ()

    @property
    def text(self) -> str:
        """The wording with the number filled in."""
        return self.wording.format(printed=self.printed)

    def std(self, reading: str) -> float:
        """The standard deviation under ``reading``."""
        return reading_std(self.printed, reading)

    def std_by_reading(self) -> dict[str, float]:
        """``{reading: std}`` for both readings."""
        return {r: self.std(r) for r in READINGS}

    def check(self, experiment: Experiment) -> None:
        """Raise ``ValueError`` if one of :attr:`files` (loaded by ``experiment``) disagrees with the number."""
        for name, reading in self.files:
            std = dict(experiment.load(name).noise.params).get("std")
            if std is None or not math.isclose(std, self.std(reading), rel_tol=1e-12):
                raise ValueError(
                    f"{name}: noise.std = {std!r}: expected {self.std(reading)!r}, the printed "
                    f"{self.printed:g} under the {reading} reading"
                )


def gain_of(scn: Scenario) -> float:
    """The one gain ``k`` (``k``, or ``k1 = k2``) of a scenario's controller; ``ValueError`` if they differ."""
    p = dict(scn.controller.params)
    gains = sorted({p[k] for k in ("k", "k1", "k2") if k in p})
    if len(gains) != 1:
        raise ValueError(f"{scn.name}: expected one gain k (or k1 = k2), got {gains}")
    return gains[0]


def agreed(values: Iterable[_T], what: str) -> _T:
    """The one value of ``values`` (every scenario gives the same), else ``ValueError`` naming ``what``."""
    distinct = list(dict.fromkeys(values))
    if len(distinct) != 1:
        raise ValueError(f"expected the scenario files to agree on {what}, got {distinct}")
    return distinct[0]


# ------------------------------------------------------------------ statistics
def _ci95(v: NDArray[np.float64]) -> tuple[float | None, list[float | None]]:
    v = np.asarray(v, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None, [None, None]
    m = float(v.mean())
    half = Z_CONFIDENCE * float(v.std(ddof=1)) / math.sqrt(v.size) if v.size > 1 else 0.0
    return m, [m - half, m + half]


def _median_ci95(v: NDArray[np.float64]) -> list[float | None]:
    """Distribution-free interval of the median (order statistics, scipy's quantile_test)."""
    from scipy.stats import quantile_test

    v = np.asarray(v, dtype=np.float64)
    if v.size < 2:
        return [float(v[0]), float(v[0])] if v.size else [None, None]
    ci = quantile_test(v, q=float(np.median(v)), p=0.5).confidence_interval(CONFIDENCE)
    lo, hi = float(ci.low), float(ci.high)
    return [lo if math.isfinite(lo) else float(v.min()), hi if math.isfinite(hi) else float(v.max())]


def cell_statistics(summary: Summary, horizon: float) -> dict[str, Any]:
    """Switch counts and convergence times of one Monte Carlo cell.

    Returns mean, the 95% confidence interval of the mean (normal
    approximation, ``mean ± 1.96 s / sqrt(N)``), the 2.5-97.5 percentile range,
    the median, the fractions chattering (``>= CHATTER_MIN_SWITCHES``) and calm
    (``<= CALM_MAX_SWITCHES``); convergence statistics over the converged
    seeds, the converged fraction, and the median with "not converged" counted
    as the horizon, with its distribution-free 95% interval.

    Parameters
    ----------
    summary : SampledSummary
        Per-trial summaries (:func:`._runs.monte_carlo_cell`).
    horizon : float
        The horizon (s): the convergence time of a trial that did not converge.

    Returns
    -------
    dict
        Plain numbers and two-element lists.
    """
    n = np.asarray(summary.n_switches, dtype=np.float64)
    conv = np.asarray(summary.convergence_time, dtype=np.float64)
    last = np.asarray(summary.last_switch_time, dtype=np.float64)
    first = np.asarray(summary.first_switch_time, dtype=np.float64)
    eta = np.asarray(summary.final_x)[:, 0]
    sm, sci = _ci95(n)
    cm, cci = _ci95(conv)
    conv_h = np.where(np.isfinite(conv), conv, horizon)
    dur = np.where(np.isfinite(last), last - np.nan_to_num(first), 0.0)
    return {
        "n_seeds": int(n.size),
        "switches_mean": sm,
        "switches_ci95": sci,
        "switches_range95": [float(np.percentile(n, 2.5)), float(np.percentile(n, 97.5))],
        "switches_median": float(np.median(n)),
        "frac_chattering": float(np.mean(n >= CHATTER_MIN_SWITCHES)),
        "frac_calm": float(np.mean(n <= CALM_MAX_SWITCHES)),
        "last_switch_median": float(np.median(np.where(np.isfinite(last), last, 0.0))),
        "chattering_duration_median": float(np.median(dur)),
        "convergence_mean": cm,
        "convergence_ci95": cci,
        "frac_converged": float(np.mean(np.isfinite(conv))),
        "convergence_median_or_horizon": float(np.median(conv_h)),
        "convergence_median_ci95": _median_ci95(conv_h),
        "frac_final_eta_positive": float(np.mean(eta > 0)),
        "final_abs_eta_median": float(np.median(np.abs(eta))),
        "rotation_travelled_median": float(np.median(summary.rotation_travelled)),
    }


def period_key(period: float) -> str:
    """The key of a sample period in tables (``0.01 -> "0.01"``)."""
    return f"{period:g}"


def sensitivity_periods(settings: PaperSettings) -> list[float]:
    """The sample periods of the sensitivity study, longest first (the default period included)."""
    return sorted(set(settings.periods) | {settings.period}, reverse=True)


def sensitivity_ticks(settings: PaperSettings, n_laws: int) -> int:
    """Progress ticks of :func:`sensitivity` over ``n_laws`` laws: one per (reading, period, law)."""
    return len(READINGS) * len(sensitivity_periods(settings)) * n_laws


def _cell(
    scn: Scenario,
    settings: PaperSettings,
    period: float,
    std: float,
    angle_tol: float,
    translation_tol: float,
    horizon: float,
    noise_free_time: float,
) -> dict[str, Any]:
    """Statistics of one Monte Carlo cell and its delay against the law's noise-free time.

    Delay: median under noise (not converged = horizon) minus noise-free, with the 95% interval of
    the median shifted by the same amount.
    """
    measurement = replace(scn.noise.build(), std=std)
    summary = _runs.monte_carlo_cell(
        scn.controller.build(),
        measurement,
        np.array(scn.plant.initial_pose),
        horizon,
        period,
        seed=settings.seed,
        n=settings.n_seeds,
        h0=scn.controller.h0,
        angle_tol=angle_tol,
        translation_tol=translation_tol,
    )
    st = cell_statistics(summary, horizon)
    lo, hi = st["convergence_median_ci95"]
    st["noise_free_convergence"] = noise_free_time
    st["delay"] = st["convergence_median_or_horizon"] - noise_free_time
    st["delay_ci95"] = [lo - noise_free_time, hi - noise_free_time]
    st["delay_ci95_half"] = 0.5 * (hi - lo)
    return st


def sensitivity(
    scenarios: Mapping[str, Scenario],
    printed_noise: PrintedNoise,
    settings: PaperSettings,
    tick: Callable[[], object],
    angle_tol: float,
    translation_tol: float,
    x0: NDArray[np.float64] | Sequence[float] | None = None,
    horizon: float | None = None,
) -> dict[str, dict[str, dict[str, dict[str, Any]]]]:
    """``{reading: {period: {law: stats}}}`` over both readings and every sensitivity period.

    Parameters
    ----------
    scenarios : dict of str -> Scenario
        The laws by label; each cell runs the scenario's controller, initial pose, ``h0`` and noise
        model with the reading's ``std``.
    printed_noise : PrintedNoise
    settings : PaperSettings
    tick : callable
        Called after each cell.
    angle_tol, translation_tol : float
        The convergence criterion.
    x0 : array_like, shape (8,), optional
        An initial pose instead of the scenarios' own.
    horizon : float, optional
        A horizon instead of the scenarios' own.

    Returns
    -------
    dict
        Each cell (:func:`cell_statistics`) also holds the law's noise-free convergence time at that
        period and its delay (``delay``, ``delay_ci95``, ``delay_ci95_half``).
    """
    if x0 is not None:
        scenarios = {k: replace(v, plant=replace(v.plant, initial_pose=tuple(x0))) for k, v in scenarios.items()}
    periods = sensitivity_periods(settings)
    free: dict[tuple[str, float], float] = {}
    for label, scn in scenarios.items():
        for p in periods:
            free[(label, p)] = _runs.noise_free(
                scn.controller.build(),
                np.array(scn.plant.initial_pose),
                scn.horizon if horizon is None else horizon,
                p,
                seed=settings.seed,
                h0=scn.controller.h0,
                angle_tol=angle_tol,
                translation_tol=translation_tol,
            )
    out: dict[str, dict[str, dict[str, dict[str, Any]]]] = {}
    for reading in READINGS:
        std = printed_noise.std(reading)
        out[reading] = {}
        for period in periods:
            row: dict[str, dict[str, Any]] = {}
            for label, scn in scenarios.items():
                row[label] = _cell(
                    scn,
                    settings,
                    period,
                    std,
                    angle_tol,
                    translation_tol,
                    scn.horizon if horizon is None else horizon,
                    free[(label, period)],
                )
                tick()
            out[reading][period_key(period)] = row
    return out


# ------------------------------------------------------------------ delay rules (#1, #6)
#: The statistics of a delay claim.
DELAY_KEYS = ("convergence_median_or_horizon", "noise_free_convergence", "delay", "delay_ci95_half")
#: "Chattering delays the discontinuous law": its delay exceeds the half-width of its median's interval.
DELAYED_DISCONTINUOUS = {"left": "discontinuous.delay", "op": ">", "right": "discontinuous.delay_ci95_half"}
#: ... and not the hybrid law: smaller delay, or not significantly positive.
DELAY_ONLY_DISCONTINUOUS = {
    "any": [
        {"left": "hybrid.delay", "op": "<", "right": "discontinuous.delay"},
        {"left": "hybrid.delay", "op": "<=", "right": "hybrid.delay_ci95_half"},
    ]
}


def cross_law(cells: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The cross-law comparison, kept as a measured number (not judged: it measures the gains)."""
    d, h = cells["discontinuous"], cells["hybrid"]
    return {
        "cross_law.discontinuous_minus_hybrid_median": d["convergence_median_or_horizon"]
        - h["convergence_median_or_horizon"]
    }


# ------------------------------------------------------------------ runs for figures and settings
def series_of(result: RunResult, extra: Iterable[str] = ()) -> dict[str, Any]:
    """Arrays of a run for plotting: ``t, x`` (the pose error: the run's ``x_e``), ``h, eta_measured,
    switches, twist``, ``translation_body`` and ``extra``."""
    from dqhybrid.algebra import translation

    a = result.arrays
    out: dict[str, Any] = {k: np.asarray(a[k]) for k in ("t", "h", "eta_measured", "switches", "twist") if k in a}
    out["x"] = np.asarray(a["x_e"])
    out["translation_body"] = translation(out["x"], frame="body")
    for k in extra:
        if k in a:
            out[k] = np.asarray(a[k])
    return out


def initial_state_info(scn: Scenario) -> dict[str, Any] | None:
    """The printed and projected initial pose of a scenario, the projection distance and the unit defects."""
    p = scn.plant
    return {
        "printed": list(p.printed_initial_pose) if p.printed_initial_pose else None,
        "projected": list(p.initial_pose) if p.initial_pose else None,
        "projection_distance": p.projection_distance,
        "printed_unit_violation": p.unit_violation,
        "printed_norm_sq": float(np.sum(np.square(p.printed_initial_pose[:4]))) if p.printed_initial_pose else None,
        "printed_r_dot_d": float(np.dot(p.printed_initial_pose[:4], p.printed_initial_pose[4:]))
        if p.printed_initial_pose
        else None,
    }
