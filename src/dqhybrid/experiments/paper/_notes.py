r"""The paper's section's notes in the report: the ambiguities of the text and how they are resolved.

:func:`ambiguities` is the main section's ``notes`` hook
(:class:`dqhybrid.experiments.core.Section`): the report shows its items,
numbered, after the sections, with the numbers filled in from the thresholds
the rules use and from the scenario files; :data:`NOT_REPRODUCED` is the
section's closing. The report itself knows no experiment by name.

See ``docs/reproduction.md``.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from dqhybrid.experiments.core import EXPERIMENTS
from dqhybrid.experiments.core.criteria import (
    ANGLE_TOL,
    CALM_MAX_SWITCHES,
    CHATTER_MIN_SWITCHES,
    CONFIDENCE,
    ETA_CONVERGED,
    TRANSLATION_TOL,
    number,
    percent,
)
from dqhybrid.experiments.paper import exp5
from dqhybrid.experiments.paper._settings import PaperSettings
from dqhybrid.experiments.paper._stats import gain_of

if TYPE_CHECKING:
    from dqhybrid.experiments.core import Settings

__all__ = ["AMBIGUITIES", "ambiguities", "NOTES_TITLE", "NOT_REPRODUCED"]

#: The heading of the notes.
NOTES_TITLE = "Ambiguities of the text and how they are resolved"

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
        "hold_tol": number(exp5.HOLD_TOL),
        "offset": exp5.OFFSET_ANGLE,
        "exp5_period": settings.exp5_period,
        "confidence": percent(CONFIDENCE),
        "horizons": _grouped(horizons),
        "exp1_k": f"{gain_of(EXPERIMENTS['exp1'].load('exp1_hybrid')):g}",
        "exp6_k": f"{gain_of(EXPERIMENTS['exp6'].load('exp6_hybrid')):g}",
        "eta_converged": f"{ETA_CONVERGED:g}",
        "angle_tol": f"{ANGLE_TOL:g}",
        "translation_tol": f"{TRANSLATION_TOL:g}",
        "chatter": CHATTER_MIN_SWITCHES,
        "calm": CALM_MAX_SWITCHES,
    }


def ambiguities(settings: Settings) -> list[tuple[str, str]]:
    """:data:`AMBIGUITIES` with their numbers filled in: ``[(title, text)]``.

    Parameters
    ----------
    settings : PaperSettings
        The run's settings (sample periods).
    """
    if not isinstance(settings, PaperSettings):
        raise TypeError(f"Expected the paper's settings (PaperSettings), got {type(settings).__name__}")
    values = _ambiguity_values(settings)
    return [(title, text.format(**values)) for title, text in AMBIGUITIES]


#: The report's closing section.
NOT_REPRODUCED = (
    "The theorems (no continuous global stabilizer on the unit dual quaternions; asymptotic stability "
    "of {±1} for the hybrid loop; no Zeno behaviour; robustness to small perturbations) are proofs, not "
    "simulations; the runs above only illustrate them."
)
