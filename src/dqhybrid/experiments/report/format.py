r"""How the report writes what it shows, in Markdown and HTML alike: numbers, verdict cells, the run line.

See ``docs/reproduction.md``.

See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

from dqhybrid.experiments.core import EXPERIMENTS, ExperimentResult
from dqhybrid.experiments.core.formatting import fmt, fmt_seconds

if TYPE_CHECKING:
    from dqhybrid.experiments.core import Settings

__all__ = [
    "fmt",
    "fmt_seconds",
    "holds_under",
    "holds_word",
    "listed_claims",
    "experiment_tables",
    "run_line",
    "projection_cells",
    "VERDICT_LEGEND",
]


#: The verdict table's legend (report.md and report.html).
VERDICT_LEGEND = (
    "Verdict: *holds* = every main entry holds (both noise readings at the main sample period); *holds "
    "only under / at ...* names the readings and sample periods under which it holds; *does not hold* = "
    "no entry holds. The last column lists every entry: reading, then sample period T (s) and ✓/✗; the "
    "main period is in bold."
)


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


def holds_word(holds: bool | None) -> str:
    """``True -> "holds"``, ``None -> "not run"``, ``False -> "does not hold"``."""
    return "holds" if holds else ("not run" if holds is None else "does not hold")


def listed_claims(claims: Iterable[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    """The entries an experiment's section lists: its main entries and those without a sample period."""
    return [c for c in claims if c["experiment"] == name and (c["main"] or c["period"] is None)]


def experiment_tables(res: ExperimentResult) -> list[str]:
    """What the report shows under an experiment's claims (Markdown lines): its registered experiment's
    :meth:`~dqhybrid.experiments.core.Experiment.report_tables` hook (none for an unknown name)."""
    return EXPERIMENTS[res.name].report_tables(res) if res.name in EXPERIMENTS else []


def run_line(settings: Settings, timing: Mapping[str, Any], backend: Mapping[str, Any]) -> str:
    """The report's line on what was run: quick or full, seeds, the settings' own words, backend, time."""
    total = timing.get("total_s") if timing else None
    return (
        f"Run: {'quick' if settings.quick else 'full'}; {settings.n_seeds} seeds per Monte Carlo cell; "
        f"{settings.describe()}; Monte Carlo backend "
        f"{backend.get('monte_carlo_backend', '?')}. " + (f"Total time {fmt_seconds(total)} s." if timing else "")
    )


def _projection_rows(results: Mapping[str, ExperimentResult]) -> list[tuple[str, dict[str, Any]]]:
    rows = []
    for name, res in results.items():
        init = res.settings.get("initial_state") if res.settings else None
        if init and init.get("printed"):
            rows.append((name, init))
    return rows


def projection_cells(results: Mapping[str, ExperimentResult]) -> list[tuple[str, list[str]]]:
    """The projection table's rows: ``(experiment, [printed, projected, distance, |r|^2, r.d])``."""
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
