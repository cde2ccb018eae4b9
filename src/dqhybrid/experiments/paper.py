r"""The paper's section "Numerical simulations": experiments 1-6, the trap, the sensitivity study.

Each experiment function returns an :class:`ExperimentResult` holding

* ``measured``: plain numbers (JSON-ready) from which :mod:`.report` computes
  the verdicts of the paper's claims;
* ``series``: arrays for the figures (drawn by :mod:`dqhybrid.plots.paper`);
* ``settings``: what was run (gains, initial state and its projection distance,
  noise readings, sample periods, seeds, horizons).

Monte Carlo cells (one controller, one noise level, one sample period, ``N``
seeds) are run by the compiled kernel :func:`dqhybrid.montecarlo.kernel.run_batch`
when it is available and works, else by
:func:`dqhybrid.hybrid.sampled.simulate_sampled_batch`; both give the same
trial-by-trial results (trial ``i`` draws from ``trial_rng(seed, i)``).

Noise readings: the paper prints one number ``s`` per experiment
(``N(0, 0.16)``, ``std 0.1``, ``N(0, 0.09)``). The *variance* reading uses a
standard deviation ``sqrt(s)``, the *std* reading ``s`` itself.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from dqhybrid.experiments.run import MissingComponentError, run_scenario
from dqhybrid.experiments.scenario import builtin_scenario_path, load_scenario, parse_scenario

__all__ = [
    "PaperSettings",
    "ExperimentResult",
    "EXPERIMENTS",
    "paper_settings",
    "run_experiment",
    "run_all",
    "cell_statistics",
    "NOISE_READINGS",
]

#: The printed noise number of each experiment with Monte Carlo, and what it is said to be.
NOISE_READINGS = {
    "exp1": {"printed": 0.16, "text": "N(0, 0.16), called a variance"},
    "exp2": {"printed": 0.1, "text": "standard deviation 0.1"},
    "exp3": {"printed": 0.1, "text": "standard deviation 0.1"},
    "exp6": {"printed": 0.09, "text": "N(0, 0.09), no word"},
}
#: Chattering: at least this many switches within the horizon.
CHATTER_MIN_SWITCHES = 10
#: "No chattering": at most this many switches within the horizon.
CALM_MAX_SWITCHES = 2


def reading_std(printed: float, reading: str) -> float:
    """The standard deviation of a printed noise number under a reading ("variance" or "std")."""
    return math.sqrt(printed) if reading == "variance" else float(printed)


@dataclass(frozen=True)
class PaperSettings:
    """How much of the reproduction to run.

    Attributes
    ----------
    quick : bool
        Fewer seeds and coarser sampling (the test suite's end-to-end run).
    n_seeds : int
        Seeds per Monte Carlo cell (``>= 100`` in the full run).
    periods : tuple of float
        Controller sample periods of the sensitivity study (s).
    period : float
        Default sample period (s) of the representative runs and main claims.
    delta_grid : tuple of float
        Hysteresis widths of experiment 3.
    manipulator_period : float
        Sample period of the manipulator runs under noise (experiment 6, s).
    exp5_period : float
        Sample period of experiment 5 (s): DQ Robotics' pseudoinverse law
        leaves ``x_d = -x_m`` with a large joint rate, so the period must
        resolve it (the report checks the largest per-sample rotation).
    n_time_seeds : int
        Seeds whose switching signal is kept for "switches over time" (Fig. 4).
    animations : bool
        Whether the plots layer renders a GIF of each manipulator run.
    """

    quick: bool = False
    n_seeds: int = 100
    periods: tuple = (0.1, 0.01, 0.001)
    period: float = 0.01
    delta_grid: tuple = (0.01, 0.03, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    manipulator_period: float = 0.01
    exp5_period: float = 0.001
    n_time_seeds: int = 50
    animations: bool = True
    seed: int = 20170128

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def paper_settings(quick: bool = False) -> PaperSettings:
    """The full run's settings, or the quick run's (``quick=True``)."""
    if quick:
        return PaperSettings(quick=True, n_seeds=24, periods=(0.1, 0.02), period=0.02,
                             delta_grid=(0.02, 0.1, 0.2, 0.3), manipulator_period=0.05, exp5_period=0.002,
                             n_time_seeds=12, animations=False)
    return PaperSettings()


@dataclass(frozen=True)
class ExperimentResult:
    """What one experiment produced (see the module docstring)."""

    name: str
    title: str
    status: str  # "ok" or "not run (missing component: ...)"
    settings: dict = field(default_factory=dict)
    measured: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    elapsed_s: float = 0.0


# ------------------------------------------------------------------ Monte Carlo
class _Backend:
    """Chooses the compiled kernel, falling back to the numpy batch loop once if it fails."""

    def __init__(self):
        self.name = None
        self.note = ""

    def __call__(self, controller, measurement, x0, horizon, period, *, seed, n, h0=None,
                 angle_tol=1e-2, translation_tol=1e-2):
        ids = np.arange(n)
        if self.name in (None, "kernel"):
            try:
                from dqhybrid.montecarlo.kernel import run_batch

                out = run_batch(controller, measurement, x0, horizon, period, seed=seed, trial_ids=ids,
                                h0=h0, angle_tol=angle_tol, translation_tol=translation_tol)
                self.name = "kernel"
                return out
            except Exception as exc:  # noqa: BLE001 - any kernel failure: fall back, and say so
                if self.name == "kernel":
                    raise
                self.name = "numpy"
                self.note = f"compiled kernel unavailable ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})"
        from dqhybrid.hybrid.sampled import simulate_sampled_batch

        return simulate_sampled_batch(controller, x0, horizon, period, measurement=measurement, seed=seed,
                                      trial_ids=ids, h0=h0, summaries_only=True, angle_tol=angle_tol,
                                      translation_tol=translation_tol)


def _ci95(v):
    v = np.asarray(v, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None, [None, None]
    m = float(v.mean())
    half = 1.96 * float(v.std(ddof=1)) / math.sqrt(v.size) if v.size > 1 else 0.0
    return m, [m - half, m + half]


def _median_ci95(v):
    """Distribution-free 95% interval of the median (order statistics, scipy's quantile_test)."""
    from scipy.stats import quantile_test

    v = np.asarray(v, dtype=np.float64)
    if v.size < 2:
        return [float(v[0]), float(v[0])] if v.size else [None, None]
    ci = quantile_test(v, q=float(np.median(v)), p=0.5).confidence_interval(0.95)
    lo, hi = float(ci.low), float(ci.high)
    return [lo if math.isfinite(lo) else float(v.min()), hi if math.isfinite(hi) else float(v.max())]


def cell_statistics(summary, horizon) -> dict:
    """Switch counts and convergence times of one Monte Carlo cell.

    Returns mean, the 95% confidence interval of the mean (normal
    approximation, ``mean ± 1.96 s / sqrt(N)``), the 2.5-97.5 percentile range,
    the median, the fractions chattering (``>= CHATTER_MIN_SWITCHES``) and calm
    (``<= CALM_MAX_SWITCHES``); convergence statistics over the converged
    seeds, the converged fraction, and the median with "not converged" counted
    as the horizon, with its distribution-free 95% interval.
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


# ---------------------------------------------------------------- scenarios
def _scenario(name, **overrides):
    """A shipped scenario with ``{"section.key": value}`` overrides, re-validated."""
    base = load_scenario(builtin_scenario_path(name))
    data = {k: dict(v) for k, v in base.raw.items()}
    for dotted, value in overrides.items():
        if "." not in dotted:  # a whole section, e.g. {"noise": {"kind": "none"}}
            data[dotted] = dict(value)
            continue
        sec, key = dotted.split(".", 1)
        data.setdefault(sec, {})[key] = value
    return parse_scenario(data, source=f"{base.source} (+ overrides {sorted(overrides)})")


def _series_of(result, extra=()):
    """Arrays of a run for plotting: t, x, h, eta_measured, j, translation (body frame)."""
    from dqhybrid.algebra import translation

    a = result.arrays
    out = {k: np.asarray(a[k]) for k in ("t", "x", "h", "eta_measured", "j", "twist") if k in a}
    out["translation_body"] = translation(out["x"], frame="body")
    for k in extra:
        if k in a:
            out[k] = np.asarray(a[k])
    return out


def _cell(backend, scn, settings, period, std, n, angle_tol, translation_tol, horizon=None, noise_free=None):
    """Statistics of one Monte Carlo cell; with ``noise_free`` (the same law's noise-free convergence
    time, s, not converged = horizon) also its delay: median under noise minus noise-free, with the
    95% interval of the median shifted by the same amount."""
    from dqhybrid.control import EtaGaussian

    horizon = scn.horizon if horizon is None else horizon
    summary = backend(scn.controller.build(), EtaGaussian(std), np.array(scn.plant.initial_pose), horizon,
                      period, seed=settings.seed, n=n, h0=scn.controller.h0,
                      angle_tol=angle_tol, translation_tol=translation_tol)
    st = cell_statistics(summary, horizon)
    if noise_free is not None:
        lo, hi = st["convergence_median_ci95"]
        st["noise_free_convergence"] = noise_free
        st["delay"] = st["convergence_median_or_horizon"] - noise_free
        st["delay_ci95"] = [lo - noise_free, hi - noise_free]
        st["delay_ci95_half"] = 0.5 * (hi - lo)
    return st


def _noise_free_convergence(backend, scn, settings, period, angle_tol, translation_tol, horizon=None):
    """Convergence time (s; not converged = horizon) of a scenario's law without noise, same criterion."""
    from dqhybrid.control import NoNoise

    horizon = scn.horizon if horizon is None else horizon
    summary = backend(scn.controller.build(), NoNoise(), np.array(scn.plant.initial_pose), horizon, period,
                      seed=settings.seed, n=1, h0=scn.controller.h0, angle_tol=angle_tol,
                      translation_tol=translation_tol)
    c = float(np.asarray(summary.convergence_time, dtype=np.float64)[0])
    return c if math.isfinite(c) else float(horizon)


def _sensitivity(backend, scenarios, exp, settings, tick, angle_tol, translation_tol, x0=None, horizon=None):
    """``{reading: {period: {controller: stats}}}`` over both readings and all periods.

    Each cell also holds the law's noise-free convergence time at that period
    and its delay (see :func:`_cell`).
    """
    printed = NOISE_READINGS[exp]["printed"]
    if x0 is not None:
        scenarios = {k: replace(v, plant=replace(v.plant, initial_pose=tuple(x0))) for k, v in scenarios.items()}
    periods = sorted(set(settings.periods) | {settings.period}, reverse=True)
    free = {(label, p): _noise_free_convergence(backend, scn, settings, p, angle_tol, translation_tol, horizon)
            for label, scn in scenarios.items() for p in periods}
    out = {}
    for reading in ("variance", "std"):
        std = reading_std(printed, reading)
        out[reading] = {}
        for period in periods:
            row = {}
            for label, scn in scenarios.items():
                row[label] = _cell(backend, scn, settings, period, std, settings.n_seeds, angle_tol,
                                   translation_tol, horizon, noise_free=free[(label, period)])
                tick()
            out[reading][_pkey(period)] = row
    return out


def _pkey(period):
    return f"{period:g}"


def _init_info(scn):
    p = scn.plant
    return {"printed": list(p.printed_initial_pose) if p.printed_initial_pose else None,
            "projected": list(p.initial_pose) if p.initial_pose else None,
            "projection_distance": p.projection_distance,
            "printed_unit_violation": p.unit_violation,
            "printed_norm_sq": float(np.sum(np.square(p.printed_initial_pose[:4]))) if p.printed_initial_pose else None,
            "printed_r_dot_d": float(np.dot(p.printed_initial_pose[:4], p.printed_initial_pose[4:]))
            if p.printed_initial_pose else None}


# ---------------------------------------------------------------- experiments
ETA_09_ANGLE = 2.0 * math.acos(0.9)  # rotation error (rad) at |eta| = 0.9


def exp1(settings, backend, tick):
    """Chattering of the discontinuous law vs none for the hybrid law (Figs. 1-2), k = 0.08."""
    printed = NOISE_READINGS["exp1"]["printed"]
    scen = {"discontinuous": _scenario("exp1_discontinuous"), "hybrid": _scenario("exp1_hybrid")}
    series = {}
    for reading in ("variance", "std"):
        std = reading_std(printed, reading)
        for label, scn in scen.items():
            r = run_scenario(_scenario(scn.name, **{"noise.std": std, "sampling.period": settings.period}))
            series[f"{label}/{reading}"] = _series_of(r)
        tick()
    # convergence here: |eta| >= 0.9 (k = 0.08 is too slow for tighter tolerances within 60 s)
    sens = _sensitivity(backend, scen, "exp1", settings, tick, ETA_09_ANGLE, math.inf)
    measured = {"sensitivity": sens, "default_period": _pkey(settings.period)}
    # translation disturbance: from the representative runs (one seed per law and reading),
    # against the same law's noise-free run
    for label, scn in scen.items():
        r = run_scenario(_scenario(scn.name, noise={"kind": "none"}, **{"sampling.period": settings.period}))
        series[f"{label}/noise_free"] = _series_of(r)
    for reading in ("variance", "std", "noise_free"):
        for label in scen:
            ser = series[f"{label}/{reading}"]
            p = ser["translation_body"]  # path length of p(t) in R^3: the wiggles count, not only |p|
            measured[f"translation_path_{label}_{reading}"] = float(np.sum(np.linalg.norm(np.diff(p, axis=0),
                                                                                          axis=-1)))
            measured[f"translation_final_{label}_{reading}"] = float(np.linalg.norm(p[-1]))
    return ExperimentResult(
        "exp1", "Experiment 1: chattering vs none (Figs. 1-2)", "ok",
        {"controllers": {k: dict(v.controller.params) for k, v in scen.items()},
         "horizon_s": scen["hybrid"].horizon, "delta": 0.3, "initial_state": _init_info(scen["hybrid"]),
         "noise_printed": printed, "noise_std_by_reading": {r: reading_std(printed, r) for r in ("variance", "std")},
         "convergence_criterion": "|eta| >= 0.9 for the rest of the horizon (rotation error <= 0.90 rad); "
                                  "translation not required (k = 0.08)",
         "representative_seed": scen["hybrid"].seed, "period_s": settings.period},
        measured, series)


def exp2(settings, backend, tick):
    """eta over time for both laws (Fig. 3), k = 2, std 0.1."""
    printed = NOISE_READINGS["exp2"]["printed"]
    scen = {"discontinuous": _scenario("exp2_discontinuous"), "hybrid": _scenario("exp2_hybrid")}
    series = {}
    for reading in ("variance", "std"):
        for label, scn in scen.items():
            r = run_scenario(_scenario(scn.name, **{"noise.std": reading_std(printed, reading),
                                                     "sampling.period": settings.period}))
            series[f"{label}/{reading}"] = _series_of(r)
    tick()
    sens = _sensitivity(backend, scen, "exp2", settings, tick, 1e-2, 1e-2)
    return ExperimentResult(
        "exp2", "Experiment 2: eta over time (Fig. 3)", "ok",
        {"controllers": {k: dict(v.controller.params) for k, v in scen.items()},
         "horizon_s": scen["hybrid"].horizon, "initial_state": _init_info(scen["hybrid"]),
         "noise_printed": printed, "noise_std_by_reading": {r: reading_std(printed, r) for r in ("variance", "std")},
         "convergence_criterion": "rotation error <= 0.01 rad and |p| <= 0.01 for the rest of the horizon",
         "period_s": settings.period},
        {"sensitivity": sens, "default_period": _pkey(settings.period)}, series)


def exp3(settings, backend, tick):
    """Switches vs delta and switches over time (Fig. 4), hybrid law, k = 2, std 0.1."""
    from dqhybrid.control import EtaGaussian, HybridHysteresis
    from dqhybrid.hybrid.sampled import simulate_sampled_batch

    printed = NOISE_READINGS["exp3"]["printed"]
    base = _scenario("exp3_hybrid")
    x0 = np.array(base.plant.initial_pose)
    H = base.horizon
    vs_delta = {}
    time_curves = {}
    for reading in ("variance", "std"):
        std = reading_std(printed, reading)
        rows = []
        for d in settings.delta_grid:
            c = HybridHysteresis(2.0, 2.0, d)
            st = cell_statistics(backend(c, EtaGaussian(std), x0, H, settings.period, seed=settings.seed,
                                         n=settings.n_seeds), H)
            rows.append({"delta": d, **st})
        vs_delta[reading] = rows
        tick()
        curves = {}
        for d in (0.05, 0.1, 0.2, 0.3):
            traj, _ = simulate_sampled_batch(HybridHysteresis(2.0, 2.0, d), x0, H, settings.period,
                                             measurement=EtaGaussian(std), seed=settings.seed,
                                             trial_ids=np.arange(settings.n_time_seeds))
            j = np.asarray(traj.j, dtype=np.float64).mean(axis=1)
            curves[_pkey(d)] = {"t": np.asarray(traj.t), "mean_switches": j,
                                "mean_eta": np.asarray(traj.x)[..., 0].mean(axis=1)}
        time_curves[reading] = curves
        tick()
    sens = _sensitivity(backend, {"hybrid": base}, "exp3", settings, tick, 1e-2, 1e-2)
    measured = {"sensitivity": sens, "default_period": _pkey(settings.period),
                "vs_delta": {r: [{k: row[k] for k in ("delta", "switches_mean", "switches_ci95", "switches_median")}
                                 for row in rows] for r, rows in vs_delta.items()}}
    for reading, curves in time_curves.items():
        for d, c in curves.items():
            total = float(c["mean_switches"][-1])
            half = float(np.interp(H / 2, c["t"], c["mean_switches"]))
            measured.setdefault("second_half_fraction", {}).setdefault(reading, {})[d] = (
                (total - half) / total if total > 0 else 0.0)
            measured.setdefault("total_switches_time_seeds", {}).setdefault(reading, {})[d] = total
    return ExperimentResult(
        "exp3", "Experiment 3: switches vs delta and over time (Fig. 4)", "ok",
        {"controller": {"kind": "hybrid", "k1": 2.0, "k2": 2.0}, "delta_grid": list(settings.delta_grid),
         "horizon_s": H, "initial_state": _init_info(base), "noise_printed": printed,
         "noise_std_by_reading": {r: reading_std(printed, r) for r in ("variance", "std")},
         "period_s": settings.period, "n_time_seeds": settings.n_time_seeds,
         "note": "delta = 0 is excluded (the law needs delta in (0, 1)); the smallest delta approximates it"},
        measured, {"vs_delta": vs_delta, "time_curves": time_curves})


def exp4(settings, backend, tick):
    """Unwinding for delta = 0.95 vs none for delta = 0.15 (Fig. 5), k = 5, eta0 = -0.9, h0 = 1, no noise."""
    series, measured = {}, {}
    for name, label in (("exp4_delta_015", "delta_0.15"), ("exp4_delta_095", "delta_0.95")):
        r = run_scenario(_scenario(name, **{"sampling.period": settings.period}))
        series[label] = _series_of(r)
        m = r.metrics
        measured[label] = {"final_eta": float(r.arrays["x"][-1, 0]), "rotation_travelled": m["rotation_travelled"],
                           "initial_geodesic_angle": m["initial_geodesic_angle"],
                           "unwinding_ratio": m["unwinding_ratio"], "n_switches": m["n_switches"],
                           "convergence_time": m["convergence_time"], "effort": m["effort"]}
    try:  # cross-check with the event-located continuous-time solver
        r = run_scenario(_scenario("exp4_delta_095_continuous"))
        measured["delta_0.95_continuous_time"] = {"final_eta": float(r.arrays["x"][-1, 0]),
                                                  "n_switches": r.metrics["n_switches"]}
        series["delta_0.95_continuous_time"] = _series_of(r)
    except (ImportError, MissingComponentError, ValueError) as exc:
        measured["delta_0.95_continuous_time"] = {"error": f"{type(exc).__name__}: {exc}"}
    tick()
    s = _scenario("exp4_delta_015")
    return ExperimentResult(
        "exp4", "Experiment 4: unwinding vs delta (Fig. 5)", "ok",
        {"controller": {"kind": "hybrid", "k1": 5.0, "k2": 5.0, "h0": 1}, "deltas": [0.15, 0.95],
         "initial_eta": float(s.plant.initial_pose[0]), "initial_state": _init_info(s), "noise": "none",
         "horizon_s": s.horizon, "period_s": settings.period},
        measured, series)


def _manipulator_runs(names, period, overrides=None):
    runs = {}
    for label, name in names.items():
        runs[label] = run_scenario(_scenario(name, **{"sampling.period": period, **(overrides or {})}))
    return runs


#: Offset of the desired pose (rad) in experiment 5's secondary variant.
EXP5_OFFSET = 0.01
_EXP5_KEYS = ("rotation_travelled", "ee_rotation_travelled", "ee_translation_travelled", "ee_max_step_rotation",
              "joint_travel", "max_joint_excursion", "n_switches")


def exp5(settings, backend, tick):
    """Manipulator with x_d = -x_m exactly (Figs. 6-8), k = 5, no noise.

    Main runs, all at ``x_d = -x_m(0)`` exactly: DQ Robotics' pseudoinverse law
    (the continuous law of a manipulator), the hybrid law with ``h`` frozen at
    1 ("continuous"), the discontinuous and the hybrid laws. Secondary
    variant (``*_offset``): the rigid-body laws with ``x_d`` turned by
    ``EXP5_OFFSET`` rad, which shows that ``-1`` is an unstable equilibrium of
    the ``h = 1`` law.
    """
    names = {"pseudoinverse": "exp5_pseudoinverse", "continuous": "exp5_continuous",
             "discontinuous": "exp5_discontinuous", "hybrid": "exp5_hybrid"}
    runs = _manipulator_runs(names, settings.exp5_period)
    offset = {f"{k}_offset": v for k, v in names.items() if k != "pseudoinverse"}
    runs.update(_manipulator_runs(offset, settings.exp5_period, {"plant.desired_offset_angle": EXP5_OFFSET}))
    tick()
    measured, series = {}, {}
    for label, r in runs.items():
        m = r.metrics
        measured[label] = {**{k: m[k] for k in _EXP5_KEYS}, "final_eta": float(r.arrays["x"][-1, 0]),
                           "initial_eta": float(r.arrays["x"][0, 0])}
        series[label] = _series_of(r, extra=("theta", "x_m", "x_d"))
    s = _scenario("exp5_hybrid")
    return ExperimentResult(
        "exp5", "Experiment 5: manipulator holding its pose with x_d = -x_m (Figs. 6-8)", "ok",
        {"robot": "comau_smart_six", "gains": 5.0, "delta": 0.1,
         "initial_joints": runs["hybrid"].info.get("initial_joints"),
         "desired_pose": "x_d = -x_m(0) exactly (main runs)",
         "variant": f"*_offset: the rigid-body laws with x_d = -x_m(0) exp(1/2 {EXP5_OFFSET} i) "
                    f"(turned by {EXP5_OFFSET} rad about the end effector's x axis)",
         "desired_offset_angle_rad": EXP5_OFFSET, "horizon_s": s.horizon,
         "period_s": settings.exp5_period, "noise": "none", "damping": 1e-3},
        measured, series)


def exp6(settings, backend, tick):
    """Manipulator under noise (Fig. 9), k = 0.02, delta = 0.1, N(0, 0.09) on eta."""
    from dqhybrid.algebra import conj, mul

    printed = NOISE_READINGS["exp6"]["printed"]
    scen = {"discontinuous": _scenario("exp6_discontinuous"), "hybrid": _scenario("exp6_hybrid")}
    x0 = np.array(scen["hybrid"].plant.initial_pose)
    xd = np.array(scen["hybrid"].plant.desired_pose)
    e0 = mul(conj(xd), x0)  # the error's kinematics are those of a rigid body (exact kinematic control)
    measured, series = {}, {}
    status = "ok"
    try:
        runs = _manipulator_runs({k: v.name for k, v in scen.items()}, settings.manipulator_period,
                                 {"noise.std": reading_std(printed, "variance")})
        for label, r in runs.items():
            m = r.metrics
            measured[f"manipulator_{label}"] = {"n_switches": m["n_switches"],
                                                "final_eta": float(r.arrays["x"][-1, 0]),
                                                "joint_travel": m["joint_travel"]}
            series[label] = _series_of(r, extra=("theta", "x_m", "x_d"))
        measured["inverse_kinematics_residual"] = runs["hybrid"].info.get("inverse_kinematics_residual")
    except MissingComponentError as exc:
        status = f"partial (manipulator runs not run: missing component: {exc})"
    tick()
    sens = _sensitivity(backend, scen, "exp6", settings, tick, ETA_09_ANGLE, math.inf, x0=e0)
    measured.update({"sensitivity": sens, "default_period": _pkey(settings.period)})
    return ExperimentResult(
        "exp6", "Experiment 6: manipulator under noise (Fig. 9)", status,
        {"robot": "comau_smart_six", "controllers": {k: dict(v.controller.params) for k, v in scen.items()},
         "initial_state": _init_info(scen["hybrid"]), "desired_pose": list(xd), "initial_error": list(e0),
         "horizon_s": scen["hybrid"].horizon, "noise_printed": printed,
         "noise_std_by_reading": {r: reading_std(printed, r) for r in ("variance", "std")},
         "manipulator_period_s": settings.manipulator_period, "period_s": settings.period,
         "monte_carlo_plant": "the end effector's error kinematics q_e' = 1/2 q_e w (exact under the "
                              "kinematic controller away from singularities), from q_e(0) = x_d* x_0",
         "convergence_criterion": "|eta| >= 0.9 for the rest of the horizon (k = 0.02 is slow)"},
        measured, series)


def trap(settings, backend, tick):
    """Adversarial trap e = -alpha sgn(eta): discontinuous trapped, hybrid (delta > alpha) escapes."""
    series, measured = {}, {}
    alpha = 0.2
    for label in ("discontinuous", "hybrid"):
        r = run_scenario(_scenario(f"trap_{label}", **{"sampling.period": settings.period}))
        series[label] = _series_of(r)
        t = r.arrays["t"]
        eta = r.arrays["x"][:, 0]
        late = t >= t[-1] / 2
        measured[label] = {"max_abs_eta_second_half": float(np.max(np.abs(eta[late]))),
                           "final_abs_eta": float(abs(eta[-1])), "n_switches": r.metrics["n_switches"]}
    tick()
    s = _scenario("trap_hybrid")
    return ExperimentResult(
        "trap", "Adversarial trap (Mayhew-Sanfelice-Teel)", "ok",
        {"alpha": alpha, "delta": 0.3, "k": 1.0, "initial_eta": float(s.plant.initial_pose[0]),
         "horizon_s": s.horizon, "period_s": settings.period},
        measured, series)


#: Experiment functions by name, in report order, with their number of progress ticks.
EXPERIMENTS = {"exp1": exp1, "exp2": exp2, "exp3": exp3, "exp4": exp4, "exp5": exp5, "exp6": exp6, "trap": trap}


def n_ticks(settings, name) -> int:
    """Progress units an experiment reports (for a progress bar's total)."""
    n_per = len(set(settings.periods) | {settings.period}) * 2
    return {"exp1": 2 + 2 * n_per, "exp2": 1 + 2 * n_per, "exp3": 4 + n_per, "exp4": 1, "exp5": 1,
            "exp6": 1 + 2 * n_per, "trap": 1}[name]


def run_experiment(name, settings, backend=None, tick=None) -> ExperimentResult:
    """Run one experiment; a missing library component gives status "not run (...)"."""
    backend = _Backend() if backend is None else backend
    tick = (lambda: None) if tick is None else tick
    t0 = time.perf_counter()
    try:
        res = EXPERIMENTS[name](settings, backend, tick)
    except MissingComponentError as exc:
        res = ExperimentResult(name, name, f"not run (missing component: {exc})")
    return replace(res, elapsed_s=time.perf_counter() - t0)


def run_all(settings, only=None, tick=None, on_start=None):
    """Run the experiments (all, or those named in ``only``); returns ``(results, backend_info)``.

    ``tick()`` is called after each unit of work (progress bars), ``on_start(name)``
    before each experiment.
    """
    backend = _Backend()
    names = list(EXPERIMENTS) if not only else list(only)
    warm = None
    if any(n in ("exp5", "exp6") for n in names) and any(n not in ("exp5", "exp6") for n in names):
        from dqhybrid.experiments.warmup import start_robot_warmup

        warm = start_robot_warmup()  # the second core compiles the robot kernels meanwhile
    results = {}
    for n in names:
        if n in ("exp5", "exp6") and warm is not None:
            warm.join(timeout=60)
            warm = None
        if on_start is not None:
            on_start(n)
        results[n] = run_experiment(n, settings, backend, tick)
    return results, {"monte_carlo_backend": backend.name or "none used", "note": backend.note}
