r"""Statistics the paper's experiments share: Monte Carlo cells, the sensitivity study, a run's series and settings.

:func:`cell_statistics` summarises one Monte Carlo cell (one law, one noise
level, one sample period, ``N`` seeds); :func:`sensitivity` runs the cells of
every noise reading and sample period, and :func:`sensitivity_table` is how
the report shows them (an experiment with such a study returns it from its
:meth:`~dqhybrid.experiments.core.Experiment.report_tables`). The thresholds
are in :mod:`dqhybrid.experiments.core.criteria`, every simulation in
:mod:`dqhybrid.experiments.core.runs`.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.experiments.core import runs as _runs
from dqhybrid.experiments.core.criteria import (
    CALM_MAX_SWITCHES,
    CHATTER_MIN_SWITCHES,
    CONFIDENCE,
    READINGS,
    Z_CONFIDENCE,
    PrintedNoise,
)
from dqhybrid.experiments.core.formatting import fmt

if TYPE_CHECKING:
    from dqhybrid.experiments.core.result import ExperimentResult
    from dqhybrid.experiments.paper._settings import PaperSettings
    from dqhybrid.experiments.run import RunResult
    from dqhybrid.experiments.scenario import Scenario
    from dqhybrid.systems import Summary

_T = TypeVar("_T")

__all__ = [
    "cell_statistics",
    "sensitivity",
    "sensitivity_periods",
    "sensitivity_ticks",
    "sensitivity_table",
    "series_of",
    "initial_state_info",
    "period_key",
    "gain_of",
    "agreed",
    "cross_law",
]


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
        Per-trial summaries (:func:`dqhybrid.experiments.core.runs.monte_carlo_cell`).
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


def sensitivity_table(res: ExperimentResult) -> list[str]:
    """The report's table of a result's ``measured["sensitivity"]`` (Markdown lines; none without one)."""
    sens = res.measured.get("sensitivity")
    if not sens:
        return []
    lines = [
        "",
        f"Sensitivity ({res.name}): switches (mean, 95% CI of the mean, 2.5–97.5% range) and convergence "
        "(median, not converged counted as the horizon; fraction converged).",
        "",
        "| reading | T (s) | law | switches mean | 95% CI | 2.5–97.5% | chattering | calm | conv. median (s) "
        "| conv. mean [95% CI] (s) | converged |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for reading, by_period in sens.items():
        for period, cells in by_period.items():
            for law, st in cells.items():
                ci = st["switches_ci95"]
                cc = st["convergence_ci95"]
                lines.append(
                    f"| {reading} | {period} | {law} | {fmt(st['switches_mean'])} | [{fmt(ci[0])}, {fmt(ci[1])}] "
                    f"| [{fmt(st['switches_range95'][0])}, {fmt(st['switches_range95'][1])}] "
                    f"| {fmt(st['frac_chattering'])} | {fmt(st['frac_calm'])} "
                    f"| {fmt(st['convergence_median_or_horizon'])} | {fmt(st['convergence_mean'])} "
                    f"[{fmt(cc[0])}, {fmt(cc[1])}] | {fmt(st['frac_converged'])} |"
                )
    return lines
