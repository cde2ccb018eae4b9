r"""The rules' thresholds and the noise readings that every section's claims share.

Thresholds are named constants, and every statement or report text that
shows one is formatted from the constant its rule uses (:data:`CHATTERING`,
:data:`CALM`, :func:`percent`, :func:`number`), so the two cannot disagree.

Noise readings: the paper prints one number ``s`` per noise experiment
(``N(0, 0.16)``, ``std 0.1``, ``N(0, 0.09)``). The *variance* reading uses a
standard deviation ``sqrt(s)``, the *std* reading ``s`` itself. The printed
number is a fact of the paper (:class:`PrintedNoise`); the scenario files
write the std of one reading, and :meth:`PrintedNoise.check` fails if they
disagree.

Statistics of Monte Carlo cells are in :mod:`.stats`. See ``docs/reproduction.md``
and ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = [
    "CHATTER_MIN_SWITCHES",
    "CALM_MAX_SWITCHES",
    "FRACTION",
    "ETA_CONVERGED",
    "ETA_CONVERGED_ANGLE",
    "ANGLE_TOL",
    "TRANSLATION_TOL",
    "FINAL_ETA",
    "CONFIDENCE",
    "Z_CONFIDENCE",
    "READINGS",
    "CHATTERING",
    "CALM",
    "percent",
    "number",
    "PrintedNoise",
    "reading_std",
    "DELAY_KEYS",
    "DELAYED_DISCONTINUOUS",
    "DELAY_ONLY_DISCONTINUOUS",
]

#: Chattering: at least this many switches within the horizon.
CHATTER_MIN_SWITCHES = 10
#: "No chattering": at most this many switches within the horizon.
CALM_MAX_SWITCHES = 2
#: A Monte Carlo claim needs at least this fraction of the seeds.
FRACTION = 0.95
#: Convergence of the slow experiments (#1, #6): ``|eta| >= ETA_CONVERGED`` for the rest of the horizon.
ETA_CONVERGED = 0.9
#: The rotation error (rad) at ``|eta| = ETA_CONVERGED``: the kernel's angle threshold for that criterion.
ETA_CONVERGED_ANGLE = 2.0 * math.acos(ETA_CONVERGED)
#: Convergence of the fast experiments (#2, #3): rotation error (rad) and ``|p|`` at most these.
ANGLE_TOL = 1e-2
TRANSLATION_TOL = 1e-2
#: "Ends at eta = +-1": ``|final eta| >= FINAL_ETA``.
FINAL_ETA = 0.99
#: Confidence level of the intervals (of the mean: normal approximation, ``Z_CONFIDENCE``; of the median:
#: order statistics).
CONFIDENCE = 0.95
Z_CONFIDENCE = 1.96
#: The two readings of a printed noise number, in report order.
READINGS = ("variance", "std")


def percent(fraction: float) -> str:
    """``0.95 -> "95%"``: a fraction as the report prints it."""
    return f"{fraction:.0%}"


def number(value: float) -> str:
    """A threshold as the report prints it: ``format(value, "g")`` with a short exponent (``1e-9``, not ``1e-09``)."""
    return re.sub(r"e([+-])0+(\d)", r"e\1\2", f"{value:g}").replace("e+", "e")


#: How statements name the chattering and no-chattering thresholds.
CHATTERING = f">= {CHATTER_MIN_SWITCHES} switches within the horizon"
CALM = f"<= {CALM_MAX_SWITCHES} switches within the horizon"


def reading_std(printed: float, reading: str) -> float:
    """The standard deviation of a printed noise number under a reading (``"variance"`` or ``"std"``)."""
    return math.sqrt(printed) if reading == "variance" else float(printed)


class _LoadsScenarios(Protocol):
    """What :meth:`PrintedNoise.check` needs of an experiment: ``load(name)`` of a scenario file."""

    def load(self, name: str, **overrides: Any) -> Any: ...


@dataclass(frozen=True)
class PrintedNoise:
    """The noise number the paper prints for an experiment, and the scenario files that hold it.

    Attributes
    ----------
    printed : float
        The printed number.
    wording : str
        How the text prints it, with ``{printed}`` for the number (``"N(0, {printed:g}), called a variance"``).
    called : str or None
        What the text calls it (``"a variance"``, ``"a standard deviation"``; ``None``: no word).
    files : tuple of (str, str)
        ``(scenario, reading)``: shipped scenario files whose ``noise.std`` is the printed number under
        that reading.
    """

    printed: float
    wording: str
    called: str | None
    files: tuple[tuple[str, str], ...] = ()

    @property
    def text(self) -> str:
        """The wording with the number filled in."""
        return self.wording.format(printed=self.printed)

    def std(self, reading: str) -> float:
        """The standard deviation under ``reading``."""
        return reading_std(self.printed, reading)

    def std_by_reading(self) -> dict[str, float]:
        """``{reading: std}`` for both readings."""
        return {r: self.std(r) for r in READINGS}

    def check(self, experiment: _LoadsScenarios) -> None:
        """Raise ``ValueError`` if one of :attr:`files` (loaded by ``experiment``) disagrees with the number."""
        for name, reading in self.files:
            std = dict(experiment.load(name).noise.params).get("std")
            if std is None or not math.isclose(std, self.std(reading), rel_tol=1e-12):
                raise ValueError(
                    f"{name}: noise.std = {std!r}: expected {self.std(reading)!r}, the printed "
                    f"{self.printed:g} under the {reading} reading"
                )


# ------------------------------------------------------------------ delay rules (#1, #6)
#: The statistics of a delay claim.
DELAY_KEYS = ("convergence_median_or_horizon", "noise_free_convergence", "delay", "delay_ci95_half")
#: "Chattering delays the discontinuous law": its delay exceeds the half-width of its median's interval.
DELAYED_DISCONTINUOUS = {"left": "discontinuous.delay", "op": ">", "right": "discontinuous.delay_ci95_half"}
#: ... and not the hybrid law: smaller delay, or not significantly positive.
DELAY_ONLY_DISCONTINUOUS = {
    "any": [
        {"left": "hybrid.delay", "op": "<", "right": "discontinuous.delay"},
        {"left": "hybrid.delay", "op": "<=", "right": "hybrid.delay_ci95_half"},
    ]
}
