r"""Claims of the paper with verdicts computed from the measurements; ``report.md`` and ``report.json``.

Every claim entry carries its ``measured`` numbers and a ``rule``: a list of
conditions ``{"left": NAME, "op": OP, "right": NAME_OR_NUMBER}`` (or
``{"any": [conditions]}``, true if one of them is) over those numbers;
``holds`` is the conjunction of the conditions (:func:`evaluate_rule`), never
written by hand (see :mod:`dqhybrid.experiments.claims`). Each registered
experiment builds its own entries (:data:`dqhybrid.experiments.core.EXPERIMENTS`). ``measured`` may hold more numbers than the rule uses (shown,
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

``report.md`` (:mod:`.markdown`) and ``report.html`` (:mod:`.html`) are rendered from
the files of the results folder (:func:`load_report`: ``report.json``, which records the
figures and their captions, and ``experiments/NAME.json``), never from the run in memory:
:func:`write_report` writes those files and then renders, and ``dqhybrid report DIR``
(:func:`render_report`) re-renders the same way, so both give the same ``report.md``.

See ``docs/reproduction.md``.

Conventions: ``docs/conventions.md``.

The package: :mod:`.model` (claims, verdicts, reading a results folder),
:mod:`.format` (numbers and cells both renderers write), :mod:`.markdown`,
:mod:`.html`; this module writes and re-renders. No module here knows an
experiment by name: what the report shows of a section (its title, intro,
notes and closing) and of an experiment (its tables) are hooks they declare
(:class:`dqhybrid.experiments.core.Section`,
:meth:`dqhybrid.experiments.core.Experiment.report_tables`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dqhybrid.experiments.core.claims import OPS, evaluate_rule
from dqhybrid.experiments.core.criteria import CALM_MAX_SWITCHES, CHATTER_MIN_SWITCHES, FRACTION, percent
from dqhybrid.experiments.output import write_json, write_text_atomic
from dqhybrid.experiments.report.format import VERDICT_LEGEND, holds_under
from dqhybrid.experiments.report.html import render_html
from dqhybrid.experiments.report.markdown import render_markdown
from dqhybrid.experiments.report.model import (
    ReportData,
    ReportError,
    aggregate_verdicts,
    build_claims,
    load_report,
)

if TYPE_CHECKING:
    from dqhybrid.experiments.core import ExperimentResult, Settings

__all__ = [
    "OPS",
    "evaluate_rule",
    "build_claims",
    "aggregate_verdicts",
    "write_report",
    "ReportError",
    "ReportData",
    "load_report",
    "render_markdown",
    "render_html",
    "render_report",
    "holds_under",
    "VERDICT_LEGEND",
]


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
    out_dir = Path(out_dir)
    data = load_report(out_dir)
    md, page = render_markdown(data), render_html(data)
    write_text_atomic(out_dir / "report.md", md)
    write_text_atomic(out_dir / "report.html", page)
    return [out_dir / "report.md", out_dir / "report.html"]


def write_report(
    out_dir: str | Path,
    results: Mapping[str, ExperimentResult],
    settings: Settings,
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
    settings : Settings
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
            "chattering": f"n_switches >= {CHATTER_MIN_SWITCHES} within the horizon",
            "no_chattering": f"n_switches <= {CALM_MAX_SWITCHES} within the horizon",
            "fraction": f">= {percent(FRACTION)} of seeds",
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
