r"""Claims of the paper with verdicts computed from the measurements; ``report.md`` and ``report.json``.

Every claim entry carries its ``measured`` numbers and a ``rule``: a list of
conditions ``{"left": NAME, "op": OP, "right": NAME_OR_NUMBER}`` (or
``{"any": [conditions]}``, true if one of them is) over those numbers;
``holds`` is the conjunction of the conditions (:func:`evaluate_rule`), never
written by hand. ``measured`` may hold more numbers than the rule uses (shown,
not judged). Claims that depend on a reading (of the noise, or of which law is
"the continuous controller") get one entry per reading, and noise claims one
per sample period of the sensitivity study; the entries at the main (default)
sample period are the claim's *main* entries. The verdict of a claim is

* "holds" if every main entry holds (every reading at the main period),
* "holds only under the X reading" if some main entries hold,
* "holds only at T = ... (X reading)" if no main entry holds but entries at
  other sample periods do,
* "does not hold" if no entry holds,
* "not run (missing component)" if its experiment could not run.

See ``docs/reproduction.md``.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import operator
from pathlib import Path

import numpy as np

from dqhybrid.experiments.output import to_jsonable, write_json

__all__ = ["OPS", "evaluate_rule", "build_claims", "aggregate_verdicts", "write_report", "AMBIGUITIES"]

#: Comparison operators allowed in a rule.
OPS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt, "==": operator.eq}


def _condition(c, measured) -> bool:
    if "any" in c:
        return any(_condition(d, measured) for d in c["any"])
    left = measured.get(c["left"])
    right = measured.get(c["right"]) if isinstance(c["right"], str) else c["right"]
    if left is None or right is None:
        return False
    if isinstance(left, float) and math.isnan(left) or isinstance(right, float) and math.isnan(right):
        return False
    return bool(OPS[c["op"]](left, right))


def evaluate_rule(rule, measured) -> bool:
    """``True`` iff every condition of ``rule`` holds on ``measured`` (missing/None numbers fail)."""
    return all(_condition(c, measured) for c in rule)


def _cond_text(c):
    if "any" in c:
        return "(" + " or ".join(_cond_text(d) for d in c["any"]) + ")"
    return f"{c['left']} {c['op']} {c['right']}"


def _rule_text(rule):
    return " and ".join(_cond_text(c) for c in rule)


def _claim(cid, exp, statement, measured, rule, reading=None, period=None, main=True):
    measured = to_jsonable(measured)
    return {"id": cid, "experiment": exp, "statement": statement, "reading": reading, "period": period,
            "main": main, "measured": measured, "rule": rule, "rule_text": _rule_text(rule),
            "holds": evaluate_rule(rule, measured)}


def _not_run(cid, exp, statement, status):
    return {"id": cid, "experiment": exp, "statement": statement, "reading": None, "period": None, "main": True,
            "measured": {}, "rule": [], "rule_text": "", "holds": None, "status": status}


def _flat(cells, keys):
    out = {}
    for ctrl, st in cells.items():
        for k in keys:
            out[f"{ctrl}.{k}"] = st[k]
    return out


def _mc_claims(res, specs):
    """One entry per (claim, reading, period) from a ``sensitivity`` table."""
    sens = res.measured["sensitivity"]
    default = res.measured["default_period"]
    out = []
    for spec in specs:
        cid, statement, keys, rule = spec[:4]
        extra = spec[4] if len(spec) > 4 else (lambda cells: {})
        for reading, by_period in sens.items():
            for period, cells in by_period.items():
                m = {**_flat(cells, keys), **extra(cells)}
                out.append(_claim(cid, res.name, statement, m, rule, reading, float(period),
                                  main=(period == default)))
    return out


_DELAY_KEYS = ["convergence_median_or_horizon", "noise_free_convergence", "delay", "delay_ci95_half"]


def _cross_law(cells):
    """The old cross-law comparison, kept as a measured number (not judged: it measures the gains)."""
    d, h = cells["discontinuous"], cells["hybrid"]
    return {"cross_law.discontinuous_minus_hybrid_median":
            d["convergence_median_or_horizon"] - h["convergence_median_or_horizon"]}


#: "Chattering delays the discontinuous law": its delay exceeds the 95% half-width of its median.
_DELAYED_DISC = {"left": "discontinuous.delay", "op": ">", "right": "discontinuous.delay_ci95_half"}
#: ... and not the hybrid law: smaller delay, or not significantly positive.
_DELAY_ONLY_DISC = {"any": [{"left": "hybrid.delay", "op": "<", "right": "discontinuous.delay"},
                            {"left": "hybrid.delay", "op": "<=", "right": "hybrid.delay_ci95_half"}]}


CH = ">= 10 switches within the horizon"
CALM = "<= 2 switches within the horizon"


def build_claims(results) -> list:
    """The claim entries of every experiment in ``results`` (``{name: ExperimentResult}``)."""
    from scipy.stats import spearmanr

    claims = []
    r = results.get("exp1")
    specs1 = [
        ("C1a", f"Discontinuous law, noise near eta = 0: chattering ({CH}) in >= 95% of seeds",
         ["frac_chattering"], [{"left": "discontinuous.frac_chattering", "op": ">=", "right": 0.95}]),
        ("C1b", "\"The excess of switches causing chattering for up to 20 seconds\": the discontinuous law's "
                "median time of its last switch is in [10, 30] s",
         ["last_switch_median"], [{"left": "discontinuous.last_switch_median", "op": ">=", "right": 10.0},
                                  {"left": "discontinuous.last_switch_median", "op": "<=", "right": 30.0}]),
        ("C1c", "\"... and the consequent convergence lag\": the noise delays the discontinuous law's "
                "convergence (|eta| >= 0.9) relative to its own noise-free run: median time under noise minus "
                "noise-free time > the 95% half-width of the median",
         _DELAY_KEYS, [_DELAYED_DISC], _cross_law),
        ("C1d", f"\"The proposed hybrid feedback controller ensures a robust performance without chattering\": "
                f"under the same noise the hybrid law does not chatter ({CALM} in >= 95% of seeds) and converges "
                "(|eta| >= 0.9) in >= 95% of seeds",
         ["frac_calm", "frac_converged"], [{"left": "hybrid.frac_calm", "op": ">=", "right": 0.95},
                                           {"left": "hybrid.frac_converged", "op": ">=", "right": 0.95}]),
    ]
    if r is not None:
        if r.status != "ok":
            claims += [_not_run(s[0], "exp1", s[1], r.status) for s in specs1]
        else:
            claims += _mc_claims(r, specs1)
            for reading in ("variance", "std"):
                m = {f"{law}.{k}": r.measured[f"translation_path_{law}_{rd}"]
                     for law in ("discontinuous", "hybrid")
                     for k, rd in (("translation_path", reading), ("translation_path_noise_free", "noise_free"))}
                for law in ("discontinuous", "hybrid"):
                    m[f"{law}.translation_path_excess"] = (m[f"{law}.translation_path"]
                                                           / m[f"{law}.translation_path_noise_free"] - 1.0)
                claims.append(_claim(
                    "C1e", "exp1", "\"The chattering influence ... may also impact on the resulting trajectory of "
                    "the translation\": the discontinuous law's path length of p(t) (body frame, in R^3) under "
                    "noise exceeds its noise-free one by > 5% (representative seed; the hybrid law's excess is shown, not judged)", m,
                    [{"left": "discontinuous.translation_path_excess", "op": ">", "right": 0.05}],
                    reading, float(r.measured["default_period"])))

    r = results.get("exp2")
    specs2 = [
        ("C2a", f"Fig. 3, \"the discontinuous sign-based approach is particularly sensitive to measurement "
                f"noises\": the discontinuous law chatters ({CH} in >= 95% of seeds)",
         ["frac_chattering"], [{"left": "discontinuous.frac_chattering", "op": ">=", "right": 0.95}]),
        ("C2b", f"Fig. 3, \"absence of chattering ... from the hybrid feedback solution\": the hybrid law does "
                f"not chatter ({CALM} in >= 95% of seeds) and converges to +-1 (0.01 rad, 0.01) in >= 95% of seeds",
         ["frac_calm", "frac_converged"], [{"left": "hybrid.frac_calm", "op": ">=", "right": 0.95},
                                           {"left": "hybrid.frac_converged", "op": ">=", "right": 0.95}]),
    ]
    if r is not None:
        claims += _mc_claims(r, specs2) if r.status == "ok" else [_not_run(s[0], "exp2", s[1], r.status)
                                                                    for s in specs2]

    r = results.get("exp3")
    st3a = ("\"Larger hysteresis parameters yield a smaller number of switches\": Spearman rho(delta, mean "
            "switches) <= -0.8 and fewer switches at the largest delta than at the smallest")
    st3b = ("\"The number of switches tends to decrease along time as eta converges\": some switches occur, and "
            "<= 5% of them in the second half of the horizon (every delta of Fig. 4b)")
    if r is not None:
        if r.status != "ok":
            claims += [_not_run("C3a", "exp3", st3a, r.status), _not_run("C3b", "exp3", st3b, r.status)]
        else:
            for reading, rows in r.measured["vs_delta"].items():
                d = [row["delta"] for row in rows]
                s = [row["switches_mean"] for row in rows]
                rho = float(spearmanr(d, s).statistic) if np.ptp(s) > 0 else float("nan")
                m = {"spearman_rho": rho, "switches_mean_smallest_delta": s[0], "switches_mean_largest_delta": s[-1]}
                claims.append(_claim("C3a", "exp3", st3a, m,
                                     [{"left": "spearman_rho", "op": "<=", "right": -0.8},
                                      {"left": "switches_mean_largest_delta", "op": "<",
                                       "right": "switches_mean_smallest_delta"}],
                                     reading, float(r.measured["default_period"])))
                frac = r.measured["second_half_fraction"][reading]
                tot = r.measured["total_switches_time_seeds"][reading]
                m = {"max_second_half_fraction": max(frac.values()), "max_total_switches": max(tot.values())}
                claims.append(_claim("C3b", "exp3", st3b, m,
                                     [{"left": "max_total_switches", "op": ">", "right": 0.0},
                                      {"left": "max_second_half_fraction", "op": "<=", "right": 0.05}],
                                     reading, float(r.measured["default_period"])))

    r = results.get("exp4")
    st4a = ("\"Very large values of delta may induce the stabilization to eta = 1, which leads to needless motions "
            "and control efforts compared to the case of delta = 0.15\": from eta0 = -0.9, h = 1, delta = 0.95 ends "
            "at eta >= 0.99 with rotation travelled >= 2x the initial geodesic angle, and both rotation travelled "
            "and control effort exceed delta = 0.15's")
    st4b = "delta = 0.15: converges to eta = -1 (final eta <= -0.99) without unwinding (ratio <= 1.1)"
    if r is not None:
        if r.status != "ok":
            claims += [_not_run("C4a", "exp4", st4a, r.status), _not_run("C4b", "exp4", st4b, r.status)]
        else:
            m = dict(r.measured["delta_0.95"])
            m["rotation_travelled_delta_0.15"] = r.measured["delta_0.15"]["rotation_travelled"]
            m["effort_delta_0.15"] = r.measured["delta_0.15"].get("effort")
            claims.append(_claim("C4a", "exp4", st4a, m, [{"left": "final_eta", "op": ">=", "right": 0.99},
                                                          {"left": "unwinding_ratio", "op": ">=", "right": 2.0},
                                                          {"left": "rotation_travelled", "op": ">",
                                                           "right": "rotation_travelled_delta_0.15"},
                                                          {"left": "effort", "op": ">", "right": "effort_delta_0.15"}]))
            m = r.measured["delta_0.15"]
            claims.append(_claim("C4b", "exp4", st4b, m, [{"left": "final_eta", "op": "<=", "right": -0.99},
                                                          {"left": "unwinding_ratio", "op": "<=", "right": 1.1}]))

    r = results.get("exp5")
    st5a = ("\"The continuous feedback controller failed to maintain the same end-effector configuration, exhibiting "
            "the unwinding phenomenon which yields needless motions\": at x_d = -x_m exactly the continuous law "
            "turns the end effector through about a full turn (rotation travelled >= 2 pi - 0.3 rad, ending at "
            "eta >= 0.99, with <= 0.25 rad per sample so the motion is resolved)")
    st5b = ("\"The discontinuous and hybrid feedback controllers successfully hold the same end-effector pose\": at "
            "x_d = -x_m exactly their end-effector rotation and translation travelled and joint excursion are "
            "<= 1e-9")
    if r is not None:
        if r.status != "ok":
            claims += [_not_run("C5a", "exp5", st5a, r.status), _not_run("C5b", "exp5", st5b, r.status)]
        else:
            me = r.measured
            turn = 2.0 * math.pi - 0.3
            readings = (("pseudoinverse", "continuous law = DQ Robotics' pseudoinverse law", True),
                        ("continuous", "continuous law = hybrid law with h frozen at 1", True),
                        ("continuous_offset", f"continuous law = hybrid law with h frozen at 1, x_d offset by "
                                              f"{r.settings.get('desired_offset_angle_rad', 0.01):g} rad (variant)",
                         False))
            for label, reading, main in readings:
                if label not in me:
                    continue
                m = {k: me[label][k] for k in ("ee_rotation_travelled", "final_eta", "ee_max_step_rotation",
                                               "max_joint_excursion", "initial_eta")}
                claims.append(_claim("C5a", "exp5", st5a, m,
                                     [{"left": "ee_rotation_travelled", "op": ">=", "right": turn},
                                      {"left": "final_eta", "op": ">=", "right": 0.99},
                                      {"left": "ee_max_step_rotation", "op": "<=", "right": 0.25}],
                                     reading, None, main=main))
            m = {f"{c}.{k}": me[c][k] for c in ("discontinuous", "hybrid")
                 for k in ("ee_rotation_travelled", "ee_translation_travelled", "max_joint_excursion")}
            claims.append(_claim("C5b", "exp5", st5b, m, [{"left": k, "op": "<=", "right": 1e-9} for k in m]))

    r = results.get("exp6")
    specs6 = [
        ("C6a", f"\"The problematic noise influence is restricted to the discontinuous controller, resulting in "
                f"undesired chattering\" and \"a trajectory without chattering\" for the hybrid law: discontinuous "
                f"{CH} in >= 95% of seeds, hybrid {CALM} in >= 95%",
         ["frac_chattering", "frac_calm"], [{"left": "discontinuous.frac_chattering", "op": ">=", "right": 0.95},
                                            {"left": "hybrid.frac_calm", "op": ">=", "right": 0.95}]),
        ("C6b", "\"... and delaying the closed-loop convergence\", restricted to the discontinuous law: its median "
                "time to |eta| >= 0.9 under noise exceeds its noise-free time by > the 95% half-width of the median, "
                "and the hybrid law's delay is smaller or not significantly > 0",
         _DELAY_KEYS, [_DELAYED_DISC, _DELAY_ONLY_DISC], _cross_law),
    ]
    if r is not None:
        claims += _mc_claims(r, specs6) if "sensitivity" in r.measured else [
            _not_run(s[0], "exp6", s[1], r.status) for s in specs6]

    r = results.get("trap")
    stt = "Adversarial trap e = -alpha sgn(eta), alpha = 0.2: the discontinuous law stays trapped " \
          "(|eta| <= alpha over the second half), the hybrid law (delta = 0.3) escapes (final |eta| >= 0.99)"
    if r is not None:
        if r.status != "ok":
            claims.append(_not_run("CT", "trap", stt, r.status))
        else:
            m = {"discontinuous.max_abs_eta_second_half": r.measured["discontinuous"]["max_abs_eta_second_half"],
                 "hybrid.final_abs_eta": r.measured["hybrid"]["final_abs_eta"], "alpha": r.settings["alpha"]}
            claims.append(_claim("CT", "trap", stt, m,
                                 [{"left": "discontinuous.max_abs_eta_second_half", "op": "<=", "right": "alpha"},
                                  {"left": "hybrid.final_abs_eta", "op": ">=", "right": 0.99}]))
    return claims


def _condition_label(c):
    """Where an entry was evaluated: its reading and, for noise claims, its sample period."""
    rd = c["reading"] or "as run"
    return f"{rd} reading at T = {c['period']:g} s" if c["period"] is not None and c["reading"] else rd


def aggregate_verdicts(claims) -> list:
    """One verdict per claim id from its entries (see the module docstring).

    Each verdict also lists ``held_under`` (the conditions, reading and sample
    period, under which an entry holds) and ``holds_by_reading_and_period``
    (``{reading: {period or "-": holds}}``, with ``"main"`` naming the main
    period's key).
    """
    order, by_id = [], {}
    for c in claims:
        if c["id"] not in by_id:
            order.append(c["id"])
            by_id[c["id"]] = []
        by_id[c["id"]].append(c)
    out = []
    for cid in order:
        entries = by_id[cid]
        main = [c for c in entries if c["main"]]
        held_main = [c for c in main if c["holds"]]
        held_other = [c for c in entries if not c["main"] and c["holds"]]
        if any(c["holds"] is None for c in main):
            verdict = "not run (missing component)"
        elif main and len(held_main) == len(main):
            verdict = "holds"
        elif held_main:
            readings = list(dict.fromkeys(c["reading"] for c in held_main))
            verdict = "holds only under the " + " / ".join(f"{rd} reading" for rd in readings)
            if held_main[0]["period"] is not None:
                verdict += f" (at the main period T = {held_main[0]['period']:g} s)"
        elif held_other:
            by_rd = {}
            for c in held_other:
                by_rd.setdefault(c["reading"], []).append(c["period"])
            by_set = {}  # readings grouped by the sample periods at which they hold
            for rd, ps in by_rd.items():
                pp = ", ".join(f"{p:g}" for p in ps if p is not None)
                by_set.setdefault(pp, []).append(rd)
            parts = []
            for pp, rds in by_set.items():
                names = " / ".join(rds) + (" readings" if len(rds) > 1 else " reading")
                parts.append(f"at T = {pp} s ({names})" if pp else f"under the {names}")
            verdict = "holds only " + "; ".join(parts)
        else:
            verdict = "does not hold"
        periods = {}
        for c in entries:
            if c["holds"] is None:
                continue
            key = f"{c['period']:g}" if c["period"] is not None else "-"
            periods.setdefault(c["reading"] or "as run", {})[key] = c["holds"]
        main_period = next((f"{c['period']:g}" for c in main if c["period"] is not None), None)
        out.append({"id": cid, "experiment": entries[0]["experiment"], "statement": entries[0]["statement"],
                    "verdict": verdict, "holds_by_reading": {c["reading"]: c["holds"] for c in main},
                    "held_under": [_condition_label(c) for c in entries if c["holds"]],
                    "holds_by_reading_and_period": periods, "main_period": main_period,
                    "main_readings": [c["reading"] or "as run" for c in main]})
    return out


AMBIGUITIES = [
    ("Noise level",
     "The printed numbers (0.16 in #1 'a variance', 0.1 in #2/#3 'a standard deviation', 0.09 in #6 with no word) "
     "are run under both readings: the *variance* reading uses std = sqrt(printed), the *std* reading std = "
     "printed. Every noise claim is evaluated under both, and its verdict says which reading it needs."),
    ("Time step / sampling",
     "The controller is a sampled-data controller with zero-order hold; the plant between samples is exact "
     "(q <- q exp(1/2 w T)), so the sample period T is the only time step. Default T = {period} s; the "
     "sensitivity study repeats every noise claim at T in {periods} s, with fresh white noise at every sample."),
    ("Rounded initial states",
     "The printed dual quaternions are projected onto the unit dual quaternions with normalize (x / |x|, "
     "dual-number division); the Euclidean distance of each projection is tabulated below."),
    ("Axis of #6",
     "The printed x0 of #6 is used as printed (projected); it is self-consistent (angle pi + 0.63, body-frame "
     "translation (-0.39, -0.29, -1.09)), while the axis stated in the text is not. The initial joints come "
     "from inverse kinematics of that pose."),
    ("Figure 4 counts",
     "Absolute switch counts depend on the sampling rate and are not claimed; only the trends are (C3a: "
     "fewer switches for larger delta; C3b: switches die out as eta converges). delta = 0 is outside the "
     "law's domain (0, 1); the smallest delta of the grid stands for it."),
    ("The discontinuous law's singular terms",
     "acos(eta)/|mu| is evaluated as atan2(|mu|, eta)/|mu| with a Taylor branch near mu = 0, and a measured "
     "eta outside [-1, 1] is handled by the same atan2 form (dqhybrid.control._laws); the branch b = sgn(eta) "
     "of the measurement is the memory whose changes are counted as switches."),
    ("x_d = -x_m exactly (#5, not listed in the notes)",
     "The main runs use x_d = -x_m(0) exactly, as the paper does. There the error is -1 (mu = 0): the hybrid and "
     "discontinuous laws' twists vanish and they do not move at all (C5b, <= 1e-9). 'The continuous feedback "
     "controller' is not named; two readings are run. DQ Robotics' pseudoinverse law theta_dot = J^+ K "
     "vec8(x_d - x) is not at rest there: with x_d = -x it is J^+ K (-2 vec8(x)), and the dual part of vec8(x) has "
     "a non-zero component in the tangent space, so it moves and turns the end effector through about a full turn "
     "(C5a, main reading). The hybrid law with h frozen at 1 (the rigid-body continuous law) has -1 as an "
     "equilibrium, an unstable one: exactly there it stays (C5a, second reading, does not hold); in a secondary "
     "variant with x_d turned by {offset} rad ('*_offset') it unwinds through about a full turn, while the hybrid "
     "and discontinuous laws move by the offset only. Experiment 5 runs at T = {exp5_period} s: the pseudoinverse "
     "law's first samples have large joint rates, and a coarser period under-resolves them (the rule checks the "
     "largest per-sample rotation)."),
    ("Convergence lag / delay (#1, #6)",
     "'Convergence lag' and 'delaying the closed-loop convergence' are read as the noise (through chattering) "
     "delaying the discontinuous law relative to its own noise-free run, from the same initial state with the same "
     "criterion: delay = median convergence time under noise (not converged = horizon) - noise-free convergence "
     "time, judged against the distribution-free 95% interval of the median (scipy.stats.quantile_test). "
     "Comparing the two laws' times instead would measure their gains near eta = 0 (about pi k for the "
     "discontinuous law against k for the hybrid law), not the chattering; that difference is reported as "
     "cross_law.discontinuous_minus_hybrid_median, not judged."),
    ("Horizons, gains and convergence (not stated)",
     "Horizons: #1 60 s (stated), #2/#3 10 s, #4 5 s, #5 10 s, #6 300 s, trap 20 s. k = 0.08 (#1) and k = 0.02 "
     "(#6) are slow (eta(t) = tanh(k t / 2 + atanh eta0) for the hybrid law), so convergence in #1 and #6 "
     "means |eta| >= 0.9 for the rest of the horizon; in #2/#3 it means rotation error <= 0.01 rad and "
     "|p| <= 0.01. For gains stated as one k, k1 = k2 = k. Chattering means >= 10 switches within the "
     "horizon; no chattering means <= 2."),
]


def _fmt(v, nd=3):
    if v is None:
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.{nd}g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def _sensitivity_table(res):
    sens = res.measured.get("sensitivity")
    if not sens:
        return []
    lines = ["", f"Sensitivity ({res.name}): switches (mean, 95% CI of the mean, 2.5–97.5% range) and convergence "
                 "(median, not converged counted as the horizon; fraction converged).", "",
             "| reading | T (s) | law | switches mean | 95% CI | 2.5–97.5% | chattering | calm | conv. median (s) "
             "| conv. mean [95% CI] (s) | converged |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for reading, by_period in sens.items():
        for period, cells in by_period.items():
            for law, st in cells.items():
                ci = st["switches_ci95"]
                cc = st["convergence_ci95"]
                lines.append(
                    f"| {reading} | {period} | {law} | {_fmt(st['switches_mean'])} | [{_fmt(ci[0])}, {_fmt(ci[1])}] "
                    f"| [{_fmt(st['switches_range95'][0])}, {_fmt(st['switches_range95'][1])}] "
                    f"| {_fmt(st['frac_chattering'])} | {_fmt(st['frac_calm'])} "
                    f"| {_fmt(st['convergence_median_or_horizon'])} | {_fmt(st['convergence_mean'])} "
                    f"[{_fmt(cc[0])}, {_fmt(cc[1])}] | {_fmt(st['frac_converged'])} |")
    return lines


def _projection_rows(results):
    rows = []
    for name, res in results.items():
        init = res.settings.get("initial_state") if res.settings else None
        if init and init.get("printed"):
            rows.append((name, init))
    return rows


def write_report(out_dir, results, settings, figures, *, timing=None, backend=None) -> dict:
    """Write ``report.md`` and ``report.json`` into ``out_dir``; returns the JSON document.

    Parameters
    ----------
    results : dict of str -> ExperimentResult
    settings : PaperSettings
    figures : dict of str -> list of str
        Figure files (relative to ``out_dir``) by experiment name.
    """
    out_dir = Path(out_dir)
    claims = build_claims(results)
    verdicts = aggregate_verdicts(claims)
    sdict = {"paper": settings.to_dict(), "experiments": {n: r.settings for n, r in results.items()},
             "status": {n: r.status for n, r in results.items()},
             "elapsed_s": {n: r.elapsed_s for n, r in results.items()}, "timing": timing or {},
             "monte_carlo": backend or {},
             "rules": {"chattering": "n_switches >= 10 within the horizon",
                       "no_chattering": "n_switches <= 2 within the horizon",
                       "fraction": ">= 95% of seeds",
                       "verdict": "holds under every reading / holds only under a stated reading / does not hold, "
                                  "at the default sample period"}}
    doc = {"claims": claims, "verdicts": verdicts, "settings": sdict}
    write_json(out_dir / "report.json", doc)

    L = ["# Reproduction of Kussaba et al. (2017), section \"Numerical simulations\"", "",
         "H. T. M. Kussaba, L. F. C. Figueredo, J. Y. Ishihara, B. V. Adorno, *Hybrid Kinematic Control for Rigid "
         "Body Pose Stabilization using Dual Quaternions*, J. Franklin Inst., 2017 (doi:10.1016/j.jfranklin.2017.01.028).",
         "", f"Run: {'quick' if settings.quick else 'full'}; {settings.n_seeds} seeds per Monte Carlo cell; default "
         f"sample period {settings.period} s; sensitivity periods {list(settings.periods)} s; Monte Carlo backend "
         f"{(backend or {}).get('monte_carlo_backend', '?')}. "
         + (f"Total time {timing.get('total_s', float('nan')):.1f} s." if timing else ""), "",
         "Every verdict below is computed from the measured numbers by the stated rule (see report.json: each "
         "claim entry has its `measured` numbers, its `rule` and `holds`).", "",
         "## Verdicts", "",
         "Verdict: *holds* = every main entry holds (both noise readings at the main sample period); *holds only "
         "under / at ...* names the readings and sample periods under which it holds; *does not hold* = no entry "
         "holds. The last column lists every entry: reading, then sample period T (s) and ✓/✗; the main period is "
         "in bold.", "",
         "| claim | experiment | statement | verdict | holds under (reading: T in s) |", "|---|---|---|---|---|"]
    for v in verdicts:
        def cell(p, h, mp=v["main_period"]):
            txt = f"{p}{'✓' if h else '✗'}" if p != "-" else ('✓' if h else '✗')
            return f"**{txt}**" if p == mp else txt
        per = "; ".join(f"{rd}: " + ", ".join(cell(p, h) for p, h in ps.items())
                        for rd, ps in v["holds_by_reading_and_period"].items())
        stmt = v["statement"].replace("|", "\\|")  # a bare | would end the table cell
        L.append(f"| {v['id']} | {v['experiment']} | {stmt} | **{v['verdict']}** | {per or '–'} |")
    L += ["", "## Experiments", ""]
    for name, res in results.items():
        L += [f"### {res.title}", "", f"Status: {res.status}. Time: {res.elapsed_s:.1f} s.", ""]
        if res.settings:
            L.append("Settings: " + "; ".join(f"{k} = {_fmt(v) if not isinstance(v, (dict, list)) else to_jsonable(v)}"
                                              for k, v in res.settings.items() if k != "initial_state"))
            L.append("")
        for c in claims:
            if c["experiment"] != name or not (c["main"] or c["period"] is None):
                continue
            rd = f" [{c['reading']} reading]" if c["reading"] else ""
            meas = ", ".join(f"{k} = {_fmt(v)}" for k, v in c["measured"].items())
            L.append(f"- **{c['id']}**{rd}: {c['statement']}. Measured: {meas}. Rule: `{c['rule_text']}` → "
                     f"**{'holds' if c['holds'] else ('not run' if c['holds'] is None else 'does not hold')}**.")
        L += _sensitivity_table(res)
        for f in figures.get(name, []):
            if f.endswith(".png"):
                L += ["", f"![{name}: {Path(f).stem}]({f})"]
        L.append("")
    L += ["## Ambiguities of the text and how they are resolved", ""]
    offset = results["exp5"].settings.get("desired_offset_angle_rad", 0.01) if "exp5" in results and \
        results["exp5"].settings else 0.01
    for i, (title, text) in enumerate(AMBIGUITIES, 1):
        text = text.format(period=settings.period, periods=list(settings.periods), offset=offset,
                           exp5_period=getattr(settings, "exp5_period", settings.manipulator_period))
        L.append(f"{i}. **{title}.** {text}")
    L += ["", "### Projection of the rounded initial states", "",
          "| experiment | printed | projected | distance | printed |r|² | printed r·d |", "|---|---|---|---|---|---|"]
    for name, init in _projection_rows(results):
        pr = ", ".join(f"{v:g}" for v in init["printed"])
        pj = ", ".join(f"{v:.4f}" for v in init["projected"])
        L.append(f"| {name} | [{pr}] | [{pj}] | {init['projection_distance']:.3g} | "
                 f"{init['printed_norm_sq']:.4f} | {init['printed_r_dot_d']:.4f} |")
    L += ["", "## Not reproduced numerically", "",
          "The theorems (no continuous global stabilizer on the unit dual quaternions; asymptotic stability of "
          "{±1} for the hybrid loop; no Zeno behaviour; robustness to small perturbations) are proofs, not "
          "simulations; the runs above only illustrate them.", ""]
    (out_dir / "report.md").write_text("\n".join(L), encoding="utf-8")
    return doc
