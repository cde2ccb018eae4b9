r"""Claims of the paper with verdicts computed from the measurements; ``report.md`` and ``report.json``.

Every claim entry carries its ``measured`` numbers and a ``rule``: a list of
conditions ``{"left": NAME, "op": OP, "right": NAME_OR_NUMBER}`` over those
numbers; ``holds`` is the conjunction of the conditions (:func:`evaluate_rule`),
never written by hand. Claims that depend on the noise reading get one entry
per reading (and per sample period of the sensitivity study); the verdict of a
claim, at the default sample period, is

* "holds" if it holds under every reading evaluated,
* "holds only under the X reading" if under one reading only,
* "does not hold" if under none,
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


def evaluate_rule(rule, measured) -> bool:
    """``True`` iff every condition of ``rule`` holds on ``measured`` (missing/None numbers fail)."""
    for c in rule:
        left = measured.get(c["left"])
        right = measured.get(c["right"]) if isinstance(c["right"], str) else c["right"]
        if left is None or right is None:
            return False
        if isinstance(left, float) and math.isnan(left) or isinstance(right, float) and math.isnan(right):
            return False
        if not OPS[c["op"]](left, right):
            return False
    return True


def _rule_text(rule):
    return " and ".join(f"{c['left']} {c['op']} {c['right']}" for c in rule)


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
    for cid, statement, keys, rule in specs:
        for reading, by_period in sens.items():
            for period, cells in by_period.items():
                out.append(_claim(cid, res.name, statement, _flat(cells, keys), rule, reading, float(period),
                                  main=(period == default)))
    return out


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
        ("C1b", "The discontinuous law chatters for up to ~20 s: median last switch time in [10, 30] s",
         ["last_switch_median"], [{"left": "discontinuous.last_switch_median", "op": ">=", "right": 10.0},
                                  {"left": "discontinuous.last_switch_median", "op": "<=", "right": 30.0}]),
        ("C1c", "Chattering delays convergence: the discontinuous law's median time to |eta| >= 0.9 "
                "(not converged = horizon) exceeds the hybrid law's",
         ["convergence_median_or_horizon"],
         [{"left": "discontinuous.convergence_median_or_horizon", "op": ">",
           "right": "hybrid.convergence_median_or_horizon"}]),
        ("C1d", f"Hybrid law under the same noise: no chattering ({CALM} in >= 95% of seeds) and "
                "convergence (|eta| >= 0.9) in >= 95% of seeds",
         ["frac_calm", "frac_converged"], [{"left": "hybrid.frac_calm", "op": ">=", "right": 0.95},
                                           {"left": "hybrid.frac_converged", "op": ">=", "right": 0.95}]),
    ]
    if r is not None:
        if r.status != "ok":
            claims += [_not_run(s[0], "exp1", s[1], r.status) for s in specs1]
        else:
            claims += _mc_claims(r, specs1)
            for reading in ("variance", "std"):
                m = {"discontinuous.translation_path": r.measured[f"translation_path_discontinuous_{reading}"],
                     "hybrid.translation_path": r.measured[f"translation_path_hybrid_{reading}"]}
                claims.append(_claim(
                    "C1e", "exp1", "The chattering also disturbs the translation: the path length of |p(t)| "
                    "of the discontinuous law exceeds the hybrid law's (representative seed)", m,
                    [{"left": "discontinuous.translation_path", "op": ">", "right": "hybrid.translation_path"}],
                    reading, float(r.measured["default_period"])))

    r = results.get("exp2")
    specs2 = [
        ("C2a", f"Fig. 3: the discontinuous law chatters near eta = 0 ({CH} in >= 95% of seeds)",
         ["frac_chattering"], [{"left": "discontinuous.frac_chattering", "op": ">=", "right": 0.95}]),
        ("C2b", f"Fig. 3: the hybrid law does not chatter ({CALM} in >= 95% of seeds) and converges to +-1 "
                "(0.01 rad, 0.01) in >= 95% of seeds",
         ["frac_calm", "frac_converged"], [{"left": "hybrid.frac_calm", "op": ">=", "right": 0.95},
                                           {"left": "hybrid.frac_converged", "op": ">=", "right": 0.95}]),
    ]
    if r is not None:
        claims += _mc_claims(r, specs2) if r.status == "ok" else [_not_run(s[0], "exp2", s[1], r.status)
                                                                    for s in specs2]

    r = results.get("exp3")
    st3a = "Larger delta => fewer switches: Spearman rho(delta, mean switches) <= -0.8 and fewer at the largest delta"
    st3b = "Switches die out as eta converges: some switches occur, and <= 5% of them in the second half of the horizon"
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
    st4a = "delta = 0.95 from eta0 near -1 with h = 1: converges to eta = +1 (final eta >= 0.99) with unwinding " \
           "(rotation travelled >= 2x the initial geodesic angle)"
    st4b = "delta = 0.15: converges to eta = -1 (final eta <= -0.99) without unwinding (ratio <= 1.1)"
    if r is not None:
        if r.status != "ok":
            claims += [_not_run("C4a", "exp4", st4a, r.status), _not_run("C4b", "exp4", st4b, r.status)]
        else:
            m = r.measured["delta_0.95"]
            claims.append(_claim("C4a", "exp4", st4a, m, [{"left": "final_eta", "op": ">=", "right": 0.99},
                                                          {"left": "unwinding_ratio", "op": ">=", "right": 2.0}]))
            m = r.measured["delta_0.15"]
            claims.append(_claim("C4b", "exp4", st4b, m, [{"left": "final_eta", "op": "<=", "right": -0.99},
                                                          {"left": "unwinding_ratio", "op": "<=", "right": 1.1}]))

    r = results.get("exp5")
    st5a = "x_d = -x_m: the continuous laws (DQ Robotics' pseudoinverse law; the hybrid law with h = 1) turn " \
           "the end effector needlessly (rotation travelled >= pi rad)"
    st5b = "x_d = -x_m: the discontinuous and hybrid laws hold still (rotation travelled and joint excursion <= 0.05 rad)"
    if r is not None:
        if r.status != "ok":
            claims += [_not_run("C5a", "exp5", st5a, r.status), _not_run("C5b", "exp5", st5b, r.status)]
        else:
            me = r.measured
            m = {f"{c}.rotation_travelled": me[c]["rotation_travelled"] for c in ("pseudoinverse", "continuous")}
            claims.append(_claim("C5a", "exp5", st5a, m, [{"left": k, "op": ">=", "right": math.pi} for k in m]))
            m = {f"{c}.{k}": me[c][k] for c in ("discontinuous", "hybrid")
                 for k in ("rotation_travelled", "max_joint_excursion")}
            claims.append(_claim("C5b", "exp5", st5b, m, [{"left": k, "op": "<=", "right": 0.05} for k in m]))

    r = results.get("exp6")
    specs6 = [
        ("C6a", f"Manipulator under noise: chattering only with the discontinuous law (discontinuous {CH} in "
                f">= 95% of seeds, hybrid {CALM} in >= 95%)",
         ["frac_chattering", "frac_calm"], [{"left": "discontinuous.frac_chattering", "op": ">=", "right": 0.95},
                                            {"left": "hybrid.frac_calm", "op": ">=", "right": 0.95}]),
        ("C6b", "Manipulator under noise: delay only with the discontinuous law (its median time to |eta| >= 0.9 "
                "exceeds the hybrid law's)",
         ["convergence_median_or_horizon"],
         [{"left": "discontinuous.convergence_median_or_horizon", "op": ">",
           "right": "hybrid.convergence_median_or_horizon"}]),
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


def aggregate_verdicts(claims) -> list:
    """One verdict per claim id from its main entries (see the module docstring)."""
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
        if any(c["holds"] is None for c in main):
            verdict = "not run (missing component)"
        else:
            by_reading = {c["reading"]: c["holds"] for c in main}
            held = [rd for rd, h in by_reading.items() if h]
            if len(held) == len(by_reading):
                verdict = "holds"
            elif held:
                verdict = "holds only under the " + " / ".join(f"{h} reading" for h in held)
            else:
                verdict = "does not hold"
        periods = {}
        for c in entries:
            if c["reading"] is not None and c["period"] is not None and c["holds"] is not None:
                periods.setdefault(c["reading"], {})[f"{c['period']:g}"] = c["holds"]
        out.append({"id": cid, "experiment": entries[0]["experiment"], "statement": entries[0]["statement"],
                    "verdict": verdict, "holds_by_reading": {c["reading"]: c["holds"] for c in main},
                    "holds_by_reading_and_period": periods})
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
     "With x_d = -x_m exactly the error is -1, where mu = 0 and every law's twist vanishes: an (unstable, for "
     "the continuous law) equilibrium, so nothing would move. The desired pose is offset by a small rotation "
     "({offset} rad) so that the continuous law's instability shows; the other laws then move by that offset only."),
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
         "## Verdicts", "", "| claim | experiment | statement | verdict | holds at periods (s) |", "|---|---|---|---|---|"]
    for v in verdicts:
        per = "; ".join(f"{rd}: " + ", ".join(f"{p}{'✓' if h else '✗'}" for p, h in ps.items())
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
            if c["experiment"] != name or not c["main"]:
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
        text = text.format(period=settings.period, periods=list(settings.periods), offset=offset)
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
