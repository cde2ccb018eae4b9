r"""Claim entries and their rules: the vocabulary every experiment's ``claims`` speaks.

A claim entry is a plain dict (JSON-ready) with its ``measured`` numbers and a
``rule``: a list of conditions ``{"left": NAME, "op": OP, "right":
NAME_OR_NUMBER}`` (or ``{"any": [conditions]}``, true if one of them is) over
those numbers; ``holds`` is the conjunction of the conditions
(:func:`evaluate_rule`), never written by hand. :func:`claim` builds one
entry, :func:`not_run` the entry of a claim whose experiment could not run,
and :func:`monte_carlo_claims` one entry per (claim, noise reading, sample
period) of a sensitivity table. Verdicts over entries and the report are in
:mod:`dqhybrid.experiments.report`.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from dqhybrid.experiments.output import to_jsonable

if TYPE_CHECKING:
    from dqhybrid.experiments.core.result import ExperimentResult

#: A rule: conditions ``{"left": NAME, "op": OP, "right": NAME_OR_NUMBER}`` or ``{"any": [conditions]}``.
_Rule = Sequence[Mapping[str, Any]]

__all__ = ["OPS", "evaluate_rule", "rule_text", "claim", "not_run", "MonteCarloClaim", "monte_carlo_claims"]

#: Comparison operators allowed in a rule.
OPS = {">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt, "==": operator.eq}


def _condition(c: Mapping[str, Any], measured: Mapping[str, Any]) -> bool:
    if "any" in c:
        return any(_condition(d, measured) for d in c["any"])
    left = measured.get(c["left"])
    right = measured.get(c["right"]) if isinstance(c["right"], str) else c["right"]
    if left is None or right is None:
        return False
    if isinstance(left, float) and math.isnan(left) or isinstance(right, float) and math.isnan(right):
        return False
    return bool(OPS[c["op"]](left, right))


def evaluate_rule(rule: _Rule, measured: Mapping[str, Any]) -> bool:
    """``True`` iff every condition of ``rule`` holds on ``measured`` (missing/None numbers fail).

    Parameters
    ----------
    rule : list of dict
        Conditions ``{"left": NAME, "op": OP, "right": NAME_OR_NUMBER}`` or ``{"any": [conditions]}``.
    measured : dict of str -> number
        The numbers the names refer to.

    Examples
    --------
    >>> evaluate_rule([{"left": "a", "op": ">", "right": 0.5}], {"a": 1.0})
    True
    """
    return all(_condition(c, measured) for c in rule)


def _cond_text(c: Mapping[str, Any]) -> str:
    if "any" in c:
        return "(" + " or ".join(_cond_text(d) for d in c["any"]) + ")"
    return f"{c['left']} {c['op']} {c['right']}"


def rule_text(rule: _Rule) -> str:
    """A rule as one line: ``"a >= 0.95 and (b < a or b <= 0.5)"``."""
    return " and ".join(_cond_text(c) for c in rule)


def claim(
    cid: str,
    experiment: str,
    statement: str,
    measured: Mapping[str, Any],
    rule: _Rule,
    reading: str | None = None,
    period: float | None = None,
    main: bool = True,
) -> dict[str, Any]:
    """One claim entry, its ``holds`` computed from ``rule`` and ``measured``.

    Parameters
    ----------
    cid : str
        The claim's id (``"C1a"``); entries of one claim share it.
    experiment : str
        The registered experiment's name.
    statement : str
        What the paper says and how it is judged, in words.
    measured : dict
        Plain numbers (numpy scalars are converted), possibly more than the rule uses.
    rule : list of dict
        See :func:`evaluate_rule`.
    reading : str or None
        The reading (of the noise, or of a word of the text) this entry is under.
    period : float or None
        The controller sample period (s) of a noise entry.
    main : bool
        Whether the entry counts for the claim's main verdict.

    Returns
    -------
    dict
        ``id, experiment, statement, reading, period, main, measured, rule, rule_text, holds``.
    """
    measured = to_jsonable(measured)
    return {
        "id": cid,
        "experiment": experiment,
        "statement": statement,
        "reading": reading,
        "period": period,
        "main": main,
        "measured": measured,
        "rule": rule,
        "rule_text": rule_text(rule),
        "holds": evaluate_rule(rule, measured),
    }


def not_run(cid: str, experiment: str, statement: str, status: str) -> dict[str, Any]:
    """The entry of a claim whose experiment did not run (``holds`` is ``None``, ``status`` says why)."""
    return {
        "id": cid,
        "experiment": experiment,
        "statement": statement,
        "reading": None,
        "period": None,
        "main": True,
        "measured": {},
        "rule": [],
        "rule_text": "",
        "holds": None,
        "status": status,
    }


@dataclass(frozen=True)
class MonteCarloClaim:
    """A claim judged on every cell of a sensitivity table (see :func:`monte_carlo_claims`).

    Attributes
    ----------
    id, statement : str
        As in :func:`claim`.
    keys : tuple of str
        The statistics of each law's cell that become ``measured`` numbers, as ``"law.key"``.
    rule : list of dict
        Over those numbers (and ``extra``'s).
    extra : callable or None
        ``extra(cells) -> dict`` of further measured numbers from the laws' cells.
    """

    id: str
    statement: str
    keys: tuple[str, ...]
    rule: list[dict[str, Any]]
    extra: Callable[[dict[str, Any]], dict[str, Any]] | None = None


def _flat(cells: Mapping[str, Mapping[str, Any]], keys: Iterable[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for ctrl, st in cells.items():
        for k in keys:
            out[f"{ctrl}.{k}"] = st[k]
    return out


def monte_carlo_claims(result: ExperimentResult, specs: Iterable[MonteCarloClaim]) -> list[dict[str, Any]]:
    """One entry per (claim, reading, period) of ``result.measured["sensitivity"]``.

    Parameters
    ----------
    result : ExperimentResult
        With ``measured["sensitivity"]`` (``{reading: {period: {law: stats}}}``) and
        ``measured["default_period"]`` (the key of the main period).
    specs : sequence of MonteCarloClaim

    Returns
    -------
    list of dict
        Entries at the default period are the claim's main entries.
    """
    sens = result.measured["sensitivity"]
    default = result.measured["default_period"]
    out: list[dict[str, Any]] = []
    for spec in specs:
        for reading, by_period in sens.items():
            for period, cells in by_period.items():
                m = {**_flat(cells, spec.keys), **(spec.extra(cells) if spec.extra else {})}
                out.append(
                    claim(
                        spec.id,
                        result.name,
                        spec.statement,
                        m,
                        spec.rule,
                        reading,
                        float(period),
                        main=(period == default),
                    )
                )
    return out
