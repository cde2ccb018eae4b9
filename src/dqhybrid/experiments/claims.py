"""Claim entries and their rules: moved to :mod:`dqhybrid.experiments.core.claims` (this name is kept). See ``docs/conventions.md``."""

from __future__ import annotations

from dqhybrid.experiments.core.claims import (
    OPS,
    MonteCarloClaim,
    claim,
    evaluate_rule,
    monte_carlo_claims,
    not_run,
    rule_text,
)

__all__ = ["OPS", "evaluate_rule", "rule_text", "claim", "not_run", "MonteCarloClaim", "monte_carlo_claims"]
