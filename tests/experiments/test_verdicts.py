"""Verdict aggregation and rule evaluation on hand-made claim entries (no simulation)."""

import pytest

from dqhybrid.experiments.report import aggregate_verdicts, evaluate_rule

RULE = [{"left": "a", "op": ">", "right": 0.0}]


def _entry(reading, period, holds, main):
    return {
        "id": "X",
        "experiment": "e",
        "statement": "s",
        "reading": reading,
        "period": period,
        "main": main,
        "holds": holds,
    }


def _verdict(entries):
    (v,) = aggregate_verdicts(entries)
    return v


@pytest.mark.parametrize(
    ("held", "expected"),
    [
        ({("variance", 0.01), ("std", 0.01)}, "holds"),
        ({("std", 0.01), ("std", 0.1)}, "holds only under the std reading (at the main period T = 0.01 s)"),
        ({("std", 0.001)}, "holds only at T = 0.001 s (std reading)"),
        ({("std", 0.001), ("variance", 0.001)}, "holds only at T = 0.001 s (variance / std readings)"),
        (set(), "does not hold"),
    ],
)
def test_verdict_names_readings_and_periods(held, expected):
    entries = [_entry(rd, p, (rd, p) in held, p == 0.01) for rd in ("variance", "std") for p in (0.1, 0.01, 0.001)]
    v = _verdict(entries)
    assert v["verdict"] == expected
    assert v["main_period"] == "0.01"
    assert v["holds_by_reading_and_period"]["std"] == {f"{p:g}": ("std", p) in held for p in (0.1, 0.01, 0.001)}


def test_verdict_of_non_period_readings():
    entries = [
        _entry("law A", None, True, True),
        _entry("law B", None, False, True),
        _entry("law B, variant", None, True, False),
    ]
    assert _verdict(entries)["verdict"] == "holds only under the law A reading"
    entries[0]["holds"] = False
    assert _verdict(entries)["verdict"] == "holds only under the law B, variant reading"


def test_rule_any_and_missing_numbers():
    rule = RULE + [{"any": [{"left": "b", "op": "<", "right": "a"}, {"left": "b", "op": "<=", "right": 0.5}]}]
    assert evaluate_rule(rule, {"a": 1.0, "b": 0.7})  # b < a
    assert evaluate_rule(rule, {"a": 0.2, "b": 0.4})  # b <= 0.5
    assert not evaluate_rule(rule, {"a": 0.2, "b": 0.7})
    assert not evaluate_rule(rule, {"a": 1.0})  # a missing number fails the condition
    assert not evaluate_rule(RULE, {"a": float("nan")})
