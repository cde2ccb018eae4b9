r"""Claims of the paper with verdicts computed from the measurements; ``report.md`` and ``report.json``.

Every claim entry carries its ``measured`` numbers and a ``rule``: a list of
conditions ``{"left": NAME, "op": OP, "right": NAME_OR_NUMBER}`` (or
``{"any": [conditions]}``, true if one of them is) over those numbers;
``holds`` is the conjunction of the conditions (:func:`evaluate_rule`), never
written by hand (see :mod:`dqhybrid.experiments.claims`). Each registered
experiment builds its own entries (:data:`dqhybrid.experiments.paper.EXPERIMENTS`). ``measured`` may hold more numbers than the rule uses (shown,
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

``report.md`` and ``report.html`` (:mod:`dqhybrid.experiments.report_html`) are rendered from
the files of the results folder (:func:`load_report`: ``report.json``, which records the
figures and their captions, and ``experiments/NAME.json``), never from the run in memory:
:func:`write_report` writes those files and then renders, and ``dqhybrid report DIR``
(:func:`render_report`) re-renders the same way, so both give the same ``report.md``.

See ``docs/reproduction.md``.

Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dqhybrid.experiments.claims import OPS, evaluate_rule
from dqhybrid.experiments.output import to_jsonable, write_json, write_text_atomic
from dqhybrid.experiments.paper import EXPERIMENTS
from dqhybrid.experiments.paper import _shared as rules

if TYPE_CHECKING:
    from dqhybrid.experiments.paper import ExperimentResult, PaperSettings

__all__ = [
    "OPS",
    "evaluate_rule",
    "build_claims",
    "aggregate_verdicts",
    "write_report",
    "AMBIGUITIES",
    "ambiguities",
    "ReportError",
    "ReportData",
    "load_report",
    "render_markdown",
    "render_report",
    "holds_under",
    "VERDICT_LEGEND",
    "NOT_REPRODUCED",
]


def build_claims(results: Mapping[str, ExperimentResult]) -> list[dict[str, Any]]:
    """The claim entries of every experiment in ``results`` (``{name: ExperimentResult}``), in report order.

    Each registered experiment judges its own result (``Experiment.claims``).
    """
    return [c for name, exp in EXPERIMENTS.items() if name in results for c in exp.claims(results[name])]


def _condition_label(c: Mapping[str, Any]) -> str:
    """Where an entry was evaluated: its reading and, for noise claims, its sample period."""
    rd = c["reading"] or "as run"
    return f"{rd} reading at T = {c['period']:g} s" if c["period"] is not None and c["reading"] else rd


def aggregate_verdicts(claims: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One verdict per claim id from its entries (see the module docstring).

    Each verdict also lists ``held_under`` (the conditions, reading and sample
    period, under which an entry holds) and ``holds_by_reading_and_period``
    (``{reading: {period or "-": holds}}``, with ``"main"`` naming the main
    period's key).
    """
    order: list[str] = []
    by_id: dict[str, list[dict[str, Any]]] = {}
    for c in claims:
        if c["id"] not in by_id:
            order.append(c["id"])
            by_id[c["id"]] = []
        by_id[c["id"]].append(c)
    out: list[dict[str, Any]] = []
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
            by_rd: dict[str, list[float | None]] = {}
            for c in held_other:
                by_rd.setdefault(c["reading"], []).append(c["period"])
            by_set: dict[str, list[str]] = {}  # readings grouped by the sample periods at which they hold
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
        periods: dict[str, dict[str, bool]] = {}
        for c in entries:
            if c["holds"] is None:
                continue
            key = f"{c['period']:g}" if c["period"] is not None else "-"
            periods.setdefault(c["reading"] or "as run", {})[key] = c["holds"]
        main_period = next((f"{c['period']:g}" for c in main if c["period"] is not None), None)
        out.append(
            {
                "id": cid,
                "experiment": entries[0]["experiment"],
                "statement": entries[0]["statement"],
                "verdict": verdict,
                "holds_by_reading": {c["reading"]: c["holds"] for c in main},
                "held_under": [_condition_label(c) for c in entries if c["holds"]],
                "holds_by_reading_and_period": periods,
                "main_period": main_period,
                "main_readings": [c["reading"] or "as run" for c in main],
            }
        )
    return out


#: The report's notes on what the text leaves open: ``(title, template)``; :func:`ambiguities` fills in the
#: ``{placeholders}`` from the thresholds the rules use and from the scenario files.
AMBIGUITIES = [
    (
        "Noise level",
        "The printed numbers ({noise_numbers}) are run under both readings: the *variance* reading uses std = "
        "sqrt(printed), the *std* reading std = printed. Every noise claim is evaluated under both, and its verdict "
        "says which reading it needs.",
    ),
    (
        "Time step / sampling",
        "The controller is a sampled-data controller with zero-order hold; the plant between samples is exact "
        "(q <- q exp(1/2 w T)), so the sample period T is the only time step. Default T = {period} s; the "
        "sensitivity study repeats every noise claim at T in {periods} s, with fresh white noise at every sample.",
    ),
    (
        "Rounded initial states",
        "The printed dual quaternions are projected onto the unit dual quaternions with normalize (x / |x|, "
        "dual-number division); the Euclidean distance of each projection is tabulated below.",
    ),
    (
        "Axis of #6",
        "The printed x0 of #6 is used as printed (projected); it is self-consistent (angle pi + {exp6_angle_excess}, "
        "body-frame translation {exp6_translation}), while the axis stated in the text is not. The initial joints "
        "come from inverse kinematics of that pose.",
    ),
    (
        "Figure 4 counts",
        "Absolute switch counts depend on the sampling rate and are not claimed; only the trends are (C3a: "
        "fewer switches for larger delta; C3b: switches die out as eta converges). delta = 0 is outside the "
        "law's domain (0, 1); the smallest delta of the grid stands for it.",
    ),
    (
        "The discontinuous law's singular terms",
        "acos(eta)/|mu| is evaluated as atan2(|mu|, eta)/|mu| with a Taylor branch near mu = 0, and a measured "
        "eta outside [-1, 1] is handled by the same atan2 form (dqhybrid.control._laws); the branch b = sgn(eta) "
        "of the measurement is the memory whose changes are counted as switches.",
    ),
    (
        "x_d = -x_m exactly (#5, not listed in the notes)",
        "The main runs use x_d = -x_m(0) exactly, as the paper does. There the error is -1 (mu = 0): the hybrid and "
        "discontinuous laws' twists vanish and they do not move at all (C5b, <= {hold_tol}). 'The continuous feedback "
        "controller' is not named; two readings are run. DQ Robotics' pseudoinverse law theta_dot = J^+ K "
        "vec8(x_d - x) is not at rest there: with x_d = -x it is J^+ K (-2 vec8(x)), and the dual part of vec8(x) has "
        "a non-zero component in the tangent space, so it moves and turns the end effector through about a full turn "
        "(C5a, main reading). The hybrid law with h frozen at 1 (the rigid-body continuous law) has -1 as an "
        "equilibrium, an unstable one: exactly there it stays (C5a, second reading, does not hold); in a secondary "
        "variant with x_d turned by {offset} rad ('*_offset') it unwinds through about a full turn, while the hybrid "
        "and discontinuous laws move by the offset only. Experiment 5 runs at T = {exp5_period} s: the pseudoinverse "
        "law's first samples have large joint rates, and a coarser period under-resolves them (the rule checks the "
        "largest per-sample rotation).",
    ),
    (
        "Convergence lag / delay (#1, #6)",
        "'Convergence lag' and 'delaying the closed-loop convergence' are read as the noise (through chattering) "
        "delaying the discontinuous law relative to its own noise-free run, from the same initial state with the same "
        "criterion: delay = median convergence time under noise (not converged = horizon) - noise-free convergence "
        "time, judged against the distribution-free {confidence} interval of the median (scipy.stats.quantile_test). "
        "Comparing the two laws' times instead would measure their gains near eta = 0 (about pi k for the "
        "discontinuous law against k for the hybrid law), not the chattering; that difference is reported as "
        "cross_law.discontinuous_minus_hybrid_median, not judged.",
    ),
    (
        "Horizons, gains and convergence (not stated)",
        "Horizons (from the scenario files): {horizons}. k = {exp1_k} (#1) and k = {exp6_k} (#6) are slow "
        "(eta(t) = tanh(k t / 2 + atanh eta0) for the hybrid law), so convergence in #1 and #6 means "
        "|eta| >= {eta_converged} for the rest of the horizon; in #2/#3 it means rotation error <= {angle_tol} rad "
        "and |p| <= {translation_tol}. For gains stated as one k, k1 = k2 = k. Chattering means >= {chatter} "
        "switches within the horizon; no chattering means <= {calm}.",
    ),
]


def _grouped(
    items: Iterable[tuple[str, Any]], text: Callable[[str, Any], str] = lambda labels, value: f"{labels} {value}"
) -> str:
    """``[("#2", "10 s"), ("#3", "10 s"), ("#4", "5 s")] -> "#2/#3 10 s, #4 5 s"``: consecutive equal values merged.

    ``text(labels, value)`` writes one group (``labels`` joined by ``/``).
    """
    groups: list[tuple[list[str], Any]] = []
    for label, value in items:
        if groups and groups[-1][1] == value:
            groups[-1][0].append(label)
        else:
            groups.append(([label], value))
    return ", ".join(text("/".join(labels), value) for labels, value in groups)


def _ambiguity_values(settings: PaperSettings) -> dict[str, Any]:
    """The numbers :data:`AMBIGUITIES` shows: the rules' constants and the registered experiments' scenario files."""
    from dqhybrid.algebra import translation
    from dqhybrid.experiments.paper import exp5

    noise: list[tuple[float, str, str]] = []
    horizons: list[tuple[str, str]] = []
    for exp in EXPERIMENTS.values():
        pn = exp.printed_noise
        if pn is not None:  # "0.1 in #2/#3 'a standard deviation'"
            noise.append((pn.printed, exp.label, f"'{pn.called}'" if pn.called else "with no word"))
        hs = exp.horizons()
        if hs:
            note = f" ({exp.horizon_note})" if exp.horizon_note else ""
            horizons.append((exp.label or exp.name, " / ".join(f"{h:g}" for h in hs) + f" s{note}"))
    x6 = np.array(EXPERIMENTS["exp6"].load("exp6_hybrid").plant.initial_pose)
    p6 = translation(x6, frame="body")
    return {
        "noise_numbers": _grouped(
            [(label, (printed, called)) for printed, label, called in noise],
            text=lambda labels, v: f"{v[0]:g} in {labels} {v[1]}",
        ),
        "period": settings.period,
        "periods": list(settings.periods),
        "exp6_angle_excess": f"{2.0 * math.acos(x6[0]) - math.pi:.2f}",
        "exp6_translation": "(" + ", ".join(f"{v:.2f}" for v in p6) + ")",
        "hold_tol": rules.number(exp5.HOLD_TOL),
        "offset": exp5.OFFSET_ANGLE,
        "exp5_period": getattr(settings, "exp5_period", settings.manipulator_period),
        "confidence": rules.percent(rules.CONFIDENCE),
        "horizons": _grouped(horizons),
        "exp1_k": f"{rules.gain_of(EXPERIMENTS['exp1'].load('exp1_hybrid')):g}",
        "exp6_k": f"{rules.gain_of(EXPERIMENTS['exp6'].load('exp6_hybrid')):g}",
        "eta_converged": f"{rules.ETA_CONVERGED:g}",
        "angle_tol": f"{rules.ANGLE_TOL:g}",
        "translation_tol": f"{rules.TRANSLATION_TOL:g}",
        "chatter": rules.CHATTER_MIN_SWITCHES,
        "calm": rules.CALM_MAX_SWITCHES,
    }


def ambiguities(settings: PaperSettings) -> list[tuple[str, str]]:
    """:data:`AMBIGUITIES` with their numbers filled in: ``[(title, text)]``.

    Parameters
    ----------
    settings : PaperSettings
        The run's settings (sample periods).
    """
    values = _ambiguity_values(settings)
    return [(title, text.format(**values)) for title, text in AMBIGUITIES]


def _fmt(v: object, nd: int = 3) -> str:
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


def _sensitivity_table(res: ExperimentResult) -> list[str]:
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
                    f"| {reading} | {period} | {law} | {_fmt(st['switches_mean'])} | [{_fmt(ci[0])}, {_fmt(ci[1])}] "
                    f"| [{_fmt(st['switches_range95'][0])}, {_fmt(st['switches_range95'][1])}] "
                    f"| {_fmt(st['frac_chattering'])} | {_fmt(st['frac_calm'])} "
                    f"| {_fmt(st['convergence_median_or_horizon'])} | {_fmt(st['convergence_mean'])} "
                    f"[{_fmt(cc[0])}, {_fmt(cc[1])}] | {_fmt(st['frac_converged'])} |"
                )
    return lines


def _projection_rows(results: Mapping[str, ExperimentResult]) -> list[tuple[str, dict[str, Any]]]:
    rows = []
    for name, res in results.items():
        init = res.settings.get("initial_state") if res.settings else None
        if init and init.get("printed"):
            rows.append((name, init))
    return rows


_VERDICT_HEAD = [
    "| claim | experiment | statement | verdict | holds under (reading: T in s) |",
    "|---|---|---|---|---|",
]


def _verdict_rows(verdicts: Iterable[dict[str, Any]]) -> list[str]:
    """The verdict table's rows."""
    L = []
    for v in verdicts:
        stmt = v["statement"].replace("|", "\\|")  # a bare | would end the table cell
        L.append(f"| {v['id']} | {v['experiment']} | {stmt} | **{v['verdict']}** | {holds_under(v)} |")
    return L


def holds_under(verdict: Mapping[str, Any]) -> str:
    """A verdict's entries as Markdown: ``reading: T✓, T✗; ...``, the main period in bold (``–`` if none)."""

    def cell(p: str, h: bool, mp: str | None = verdict["main_period"]) -> str:
        txt = f"{p}{'✓' if h else '✗'}" if p != "-" else ("✓" if h else "✗")
        return f"**{txt}**" if p == mp else txt

    per = "; ".join(
        f"{rd}: " + ", ".join(cell(p, h) for p, h in ps.items())
        for rd, ps in verdict["holds_by_reading_and_period"].items()
    )
    return per or "–"


def _figure_lines(name: str, figures: Iterable[Mapping[str, str]]) -> list[str]:
    """The figures of one experiment in Markdown: each PNG and GIF, its caption under it (SVGs are not shown)."""
    L: list[str] = []
    for f in figures:
        path = f["file"]
        if path.endswith((".png", ".gif")):
            L += ["", f"![{name}: {Path(path).stem}]({path})"]
            if f.get("caption"):
                L += ["", f"*{f['caption']}*"]
    return L


def _settings_text(settings: Mapping[str, Any]) -> str:
    return "; ".join(
        f"{k} = {_fmt(v) if not isinstance(v, (dict, list)) else to_jsonable(v)}"
        for k, v in settings.items()
        if k != "initial_state"
    )


def _holds_word(holds: bool | None) -> str:
    return "holds" if holds else ("not run" if holds is None else "does not hold")


def _listed_claims(claims: Iterable[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    """The entries an experiment's section lists: its main entries and those without a sample period."""
    return [c for c in claims if c["experiment"] == name and (c["main"] or c["period"] is None)]


def _experiment_tables(res: ExperimentResult) -> list[str]:
    """The sensitivity table and the experiment's own tables (Markdown lines)."""
    L = _sensitivity_table(res)
    if res.name in EXPERIMENTS and res.status == "ok":
        L += EXPERIMENTS[res.name].tables(res)
    return L


def _experiment_sections(
    names: Iterable[str],
    results: Mapping[str, ExperimentResult],
    claims: list[dict[str, Any]],
    figures: Mapping[str, list[dict[str, str]]],
) -> list[str]:
    """One subsection per experiment: status, settings, its claims' main entries, tables, figures."""
    L: list[str] = []
    for name in names:
        res = results[name]
        L += [f"### {res.title}", "", f"Status: {res.status}. Time: {_fmt_seconds(res.elapsed_s)} s.", ""]
        if res.settings:
            L.append("Settings: " + _settings_text(res.settings))
            L.append("")
        for c in _listed_claims(claims, name):
            rd = f" [{c['reading']} reading]" if c["reading"] else ""
            meas = ", ".join(f"{k} = {_fmt(v)}" for k, v in c["measured"].items())
            L.append(
                f"- **{c['id']}**{rd}: {c['statement']}. Measured: {meas}. Rule: `{c['rule_text']}` → "
                f"**{_holds_word(c['holds'])}**."
            )
        L += _experiment_tables(res)
        L += _figure_lines(name, figures.get(name, []))
        L.append("")
    return L


def _fmt_seconds(v: object) -> str:
    return f"{v:.1f}" if isinstance(v, (int, float)) and not isinstance(v, bool) else "?"


class ReportError(ValueError):
    """A folder whose report cannot be rendered (not a ``dqhybrid reproduce`` results folder); one line."""


@dataclass(frozen=True)
class ReportData:
    """What ``report.md`` and ``report.html`` are rendered from: the files of a results folder.

    Attributes
    ----------
    doc : dict
        ``report.json``: ``claims``, ``verdicts``, ``settings`` and ``figures``.
    results : dict of str -> ExperimentResult
        ``experiments/NAME.json`` of every experiment of the run, in report order (no ``series``).
    settings : PaperSettings
        The run's settings (``report.json``'s ``settings.paper``).
    figures : dict of str -> list of dict
        ``{experiment: [{"file": path relative to the folder, "caption": str}]}``.
    """

    doc: dict[str, Any]
    results: dict[str, ExperimentResult]
    settings: PaperSettings
    figures: dict[str, list[dict[str, str]]]


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ReportError(f"{str(path)!r} is missing: {what}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReportError(f"cannot read {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    except ValueError as exc:
        raise ReportError(f"{str(path)!r} is not valid JSON ({str(exc).splitlines()[0]})") from None


_OLD_FIGURE = re.compile(r"^!\[([^:\]]+): [^\]]*\]\(([^)\s]+)\)$")


def _figures_of(out_dir: Path, doc: Mapping[str, Any], names: Iterable[str]) -> dict[str, list[dict[str, str]]]:
    """``report.json``'s figures; for a folder written before they were recorded, those its ``report.md`` shows."""
    figs = doc.get("figures")
    if isinstance(figs, dict):
        return {
            str(n): [dict(f) for f in fs if isinstance(f, dict) and isinstance(f.get("file"), str)]
            for n, fs in figs.items()
            if isinstance(fs, list)
        }
    out: dict[str, list[dict[str, str]]] = {n: [] for n in names}
    try:
        lines = (out_dir / "report.md").read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return out
    for line in lines:
        m = _OLD_FIGURE.match(line)
        if m and m.group(1) in out and (out_dir / m.group(2)).is_file():
            out[m.group(1)].append({"file": m.group(2), "caption": ""})
    return out


def _paper_settings(d: Any) -> PaperSettings:
    from dqhybrid.experiments.paper import PaperSettings

    if not isinstance(d, dict):
        raise ReportError("report.json has no settings.paper: not written by dqhybrid reproduce")
    fields = PaperSettings.__dataclass_fields__
    try:
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in fields}
        return PaperSettings(**kw)
    except TypeError as exc:
        raise ReportError(f"report.json's settings.paper cannot be read ({exc})") from None


def _null_as_nan(obj: Any) -> Any:
    """JSON's ``null`` back to the NaN it was written for (:func:`~dqhybrid.experiments.output.to_jsonable`), so that
    an experiment's ``tables`` formats a measured number it could not measure as ``nan``, as on the run itself."""
    if isinstance(obj, dict):
        return {k: _null_as_nan(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_null_as_nan(v) for v in obj]
    return float("nan") if obj is None else obj


def load_report(out_dir: str | Path) -> ReportData:
    """Read what a report is rendered from out of a ``dqhybrid reproduce`` results folder; nothing is run.

    Parameters
    ----------
    out_dir : str or Path
        The folder ``dqhybrid reproduce --out`` wrote.

    Returns
    -------
    ReportData

    Raises
    ------
    ReportError
        If ``out_dir`` is not such a folder (missing, not a directory, no or malformed ``report.json``
        or ``experiments/NAME.json``); the message is one line.
    """
    from dqhybrid.experiments.paper import ExperimentResult

    out_dir = Path(out_dir)
    if not out_dir.exists():
        raise ReportError(f"{str(out_dir)!r} does not exist")
    if not out_dir.is_dir():
        raise ReportError(f"{str(out_dir)!r} is not a directory")
    doc = _read_json(out_dir / "report.json", "not a dqhybrid reproduce results folder")
    if not (
        isinstance(doc, dict)
        and isinstance(doc.get("claims"), list)
        and isinstance(doc.get("verdicts"), list)
        and isinstance(doc.get("settings"), dict)
        and isinstance(doc["settings"].get("status"), dict)
    ):
        raise ReportError(
            f"{str(out_dir / 'report.json')!r} is not a dqhybrid reproduce report "
            f"(expected claims, verdicts and settings.status)"
        )
    settings = _paper_settings(doc["settings"].get("paper"))
    results: dict[str, ExperimentResult] = {}
    for name in doc["settings"]["status"]:
        e = _read_json(out_dir / "experiments" / f"{name}.json", f"report.json lists experiment {name!r}")
        if not (isinstance(e, dict) and isinstance(e.get("title"), str) and isinstance(e.get("status"), str)):
            raise ReportError(
                f"{str(out_dir / 'experiments' / f'{name}.json')!r} is not an experiment's record "
                f"(expected title and status)"
            )
        results[name] = ExperimentResult(
            name=str(name),
            title=e["title"],
            status=e["status"],
            settings=e.get("settings") or {},
            measured=_null_as_nan(e.get("measured") or {}),
            elapsed_s=e.get("elapsed_s", float("nan")),
        )
    return ReportData(doc, results, settings, _figures_of(out_dir, doc, results))


def render_markdown(data: ReportData) -> str:
    """``report.md`` of a results folder (:func:`load_report`): claims, numbers, verdicts, figures, ambiguities."""
    doc, results, settings, figures = data.doc, data.results, data.settings, data.figures
    claims, verdicts = doc["claims"], doc["verdicts"]
    timing = doc["settings"].get("timing") or {}
    backend = doc["settings"].get("monte_carlo") or {}
    L = [
        '# Reproduction of Kussaba et al. (2017), section "Numerical simulations"',
        "",
        "H. T. M. Kussaba, L. F. C. Figueredo, J. Y. Ishihara, B. V. Adorno, *Hybrid Kinematic Control for Rigid "
        "Body Pose Stabilization using Dual Quaternions*, J. Franklin Inst., 2017 (doi:10.1016/j.jfranklin.2017.01.028).",
        "",
        _run_line(settings, timing, backend),
        "",
        "Every verdict below is computed from the measured numbers by the stated rule (see report.json: each "
        "claim entry has its `measured` numbers, its `rule` and `holds`).",
        "",
        "## Verdicts",
        "",
        VERDICT_LEGEND,
        "",
        *_VERDICT_HEAD,
    ]
    section = _sections_of(results)
    L += _verdict_rows([v for v in verdicts if section.get(v["experiment"], "paper") == "paper"])
    L += ["", "## Experiments", ""]
    L += _experiment_sections([n for n in results if section[n] == "paper"], results, claims, figures)
    for key, title, intro, names in _extra_sections(section):
        L += [f"## {title}", "", intro, "", *_VERDICT_HEAD]
        L += _verdict_rows([v for v in verdicts if section.get(v["experiment"], "paper") == key])
        L += [""]
        L += _experiment_sections(names, results, claims, figures)
    L += ["## Ambiguities of the text and how they are resolved", ""]
    for i, (title, text) in enumerate(ambiguities(settings), 1):
        L.append(f"{i}. **{title}.** {text}")
    L += [
        "",
        "### Projection of the rounded initial states",
        "",
        "| experiment | printed | projected | distance | printed |r|² | printed r·d |",
        "|---|---|---|---|---|---|",
    ]
    for name, cells in _projection_cells(results):
        L.append("| " + " | ".join([name, *cells]) + " |")
    L += ["", "## Not reproduced numerically", "", NOT_REPRODUCED, ""]
    return "\n".join(L)


#: The verdict table's legend (report.md and report.html).
VERDICT_LEGEND = (
    "Verdict: *holds* = every main entry holds (both noise readings at the main sample period); *holds "
    "only under / at ...* names the readings and sample periods under which it holds; *does not hold* = "
    "no entry holds. The last column lists every entry: reading, then sample period T (s) and ✓/✗; the "
    "main period is in bold."
)

#: The report's closing section.
NOT_REPRODUCED = (
    "The theorems (no continuous global stabilizer on the unit dual quaternions; asymptotic stability "
    "of {±1} for the hybrid loop; no Zeno behaviour; robustness to small perturbations) are proofs, not "
    "simulations; the runs above only illustrate them."
)


def _run_line(settings: PaperSettings, timing: Mapping[str, Any], backend: Mapping[str, Any]) -> str:
    total = timing.get("total_s") if timing else None
    return (
        f"Run: {'quick' if settings.quick else 'full'}; {settings.n_seeds} seeds per Monte Carlo cell; default "
        f"sample period {settings.period} s; sensitivity periods {list(settings.periods)} s; Monte Carlo backend "
        f"{backend.get('monte_carlo_backend', '?')}. " + (f"Total time {_fmt_seconds(total)} s." if timing else "")
    )


def _sections_of(results: Iterable[str]) -> dict[str, str]:
    """``{experiment: section key}`` (``"paper"`` for the paper's experiments and unregistered names)."""
    return {n: getattr(EXPERIMENTS[n], "section", "paper") if n in EXPERIMENTS else "paper" for n in results}


def _extra_sections(section: Mapping[str, str]) -> list[tuple[str, str, str, list[str]]]:
    """``(key, title, intro, experiment names)`` of every section beyond the paper that has experiments."""
    from dqhybrid.experiments.paper._base import SECTIONS

    out = []
    for key, (title, intro) in SECTIONS.items():
        names = [n for n, s in section.items() if s == key]
        if names:
            out.append((key, title, intro, names))
    return out


def _projection_cells(results: Mapping[str, ExperimentResult]) -> list[tuple[str, list[str]]]:
    out = []
    for name, init in _projection_rows(results):
        pr = ", ".join(f"{v:g}" for v in init["printed"])
        pj = ", ".join(f"{v:.4f}" for v in init["projected"])
        out.append(
            (
                name,
                [
                    f"[{pr}]",
                    f"[{pj}]",
                    f"{init['projection_distance']:.3g}",
                    f"{init['printed_norm_sq']:.4f}",
                    f"{init['printed_r_dot_d']:.4f}",
                ],
            )
        )
    return out


def render_report(out_dir: str | Path) -> list[Path]:
    """(Re-)write ``report.md`` and ``report.html`` of a results folder from its files; nothing is run.

    Each file is replaced atomically (a temporary sibling, then :func:`os.replace`).

    Returns
    -------
    list of Path
        ``[report.md, report.html]``.

    Raises
    ------
    ReportError
        If ``out_dir`` is not a ``dqhybrid reproduce`` results folder (:func:`load_report`).
    """
    from dqhybrid.experiments.report_html import render_html

    out_dir = Path(out_dir)
    data = load_report(out_dir)
    md, page = render_markdown(data), render_html(data)
    write_text_atomic(out_dir / "report.md", md)
    write_text_atomic(out_dir / "report.html", page)
    return [out_dir / "report.md", out_dir / "report.html"]


def write_report(
    out_dir: str | Path,
    results: Mapping[str, ExperimentResult],
    settings: PaperSettings,
    figures: Mapping[str, list[str]],
    *,
    timing: dict[str, Any] | None = None,
    backend: dict[str, Any] | None = None,
    captions: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """Write ``experiments/NAME.json``, ``report.json``, ``report.md`` and ``report.html`` into ``out_dir``.

    ``report.md`` and ``report.html`` are rendered from the files just written
    (:func:`render_report`), exactly as ``dqhybrid report DIR`` re-renders them.

    Parameters
    ----------
    out_dir : str or Path
    results : dict of str -> ExperimentResult
    settings : PaperSettings
    figures : dict of str -> list of str
        Figure files (relative to ``out_dir``) by experiment name.
    timing, backend : dict, optional
        Run times and the Monte Carlo backend, recorded in ``settings``.
    captions : dict of str -> str, optional
        One-line caption of each figure file (same paths as ``figures``).

    Returns
    -------
    dict
        The ``report.json`` document.
    """
    out_dir = Path(out_dir)
    (out_dir / "experiments").mkdir(exist_ok=True)
    for name, res in results.items():
        write_json(
            out_dir / "experiments" / f"{name}.json",
            {
                "name": res.name,
                "title": res.title,
                "status": res.status,
                "settings": res.settings,
                "measured": res.measured,
                "elapsed_s": res.elapsed_s,
            },
        )
    claims = build_claims(results)
    verdicts = aggregate_verdicts(claims)
    sdict = {
        "paper": settings.to_dict(),
        "experiments": {n: r.settings for n, r in results.items()},
        "status": {n: r.status for n, r in results.items()},
        "elapsed_s": {n: r.elapsed_s for n, r in results.items()},
        "timing": timing or {},
        "monte_carlo": backend or {},
        "rules": {
            "chattering": f"n_switches >= {rules.CHATTER_MIN_SWITCHES} within the horizon",
            "no_chattering": f"n_switches <= {rules.CALM_MAX_SWITCHES} within the horizon",
            "fraction": f">= {rules.percent(rules.FRACTION)} of seeds",
            "verdict": "holds under every reading / holds only under a stated reading / does not hold, "
            "at the default sample period",
        },
    }
    caps = captions or {}
    figs = {n: [{"file": f, "caption": caps.get(f, "")} for f in figures.get(n, [])] for n in results}
    doc = {"claims": claims, "verdicts": verdicts, "settings": sdict, "figures": figs}
    write_json(out_dir / "report.json", doc)
    render_report(out_dir)
    return json.loads((out_dir / "report.json").read_text(encoding="utf-8"))
