r"""What a report is made of: the claims, their verdicts and the files of a results folder.

Every claim entry carries its ``measured`` numbers and a ``rule`` (see
:mod:`dqhybrid.experiments.core.claims`); :func:`build_claims` asks each
registered experiment for its entries, :func:`aggregate_verdicts` turns the
entries of one claim into its verdict (see :mod:`dqhybrid.experiments.report`),
and :func:`load_report` reads back what ``report.md`` and ``report.html`` are
rendered from (:class:`ReportData`). Sections come from the catalog
(:data:`dqhybrid.experiments.core.CATALOG`, :func:`section_groups`); no
experiment is known here by name.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

from dqhybrid.experiments.core import CATALOG, EXPERIMENTS, ExperimentResult, Section

if TYPE_CHECKING:
    from dqhybrid.experiments.core import Settings

__all__ = [
    "build_claims",
    "aggregate_verdicts",
    "ReportError",
    "ReportData",
    "load_report",
    "section_groups",
]


def build_claims(results: Mapping[str, ExperimentResult]) -> list[dict[str, Any]]:
    """The claim entries of every experiment in ``results`` (``{name: ExperimentResult}``), in report order.

    Each registered experiment judges its own result (``Experiment.claims``).
    """
    CATALOG.load()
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
    settings : Settings
        The run's settings (``report.json``'s ``settings.paper``, read as the main section's settings).
    figures : dict of str -> list of dict
        ``{experiment: [{"file": path relative to the folder, "caption": str}]}``.
    """

    doc: dict[str, Any]
    results: dict[str, ExperimentResult]
    settings: Settings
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


def _settings_of(d: Any) -> Settings:
    """The run's settings from ``report.json``'s ``settings.paper``, as the main section's settings type."""
    kind = CATALOG.load().main.settings_type
    if kind is None:
        raise ReportError(f"the main section {CATALOG.main.key!r} declares no settings type to read report.json with")
    if not isinstance(d, dict):
        raise ReportError("report.json has no settings.paper: not written by dqhybrid reproduce")
    fields = getattr(kind, "__dataclass_fields__", {})
    try:
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in fields}
        return cast("Settings", kind(**kw))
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
    settings = _settings_of(doc["settings"].get("paper"))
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


def section_groups(names: Iterable[str]) -> list[tuple[Section, list[str]]]:
    """``[(section, experiment names)]`` of a run's experiments, sections in rank order, empty ones left out.

    An experiment the catalog does not know joins the main section.
    """
    sections = CATALOG.load().sections
    return [(sections[k], ns) for k, ns in CATALOG.groups(names).items() if k in sections]
