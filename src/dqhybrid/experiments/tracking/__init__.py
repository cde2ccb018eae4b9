r"""Beyond the paper: tracking a moving reference (kinematic level).

The paper regulates to a constant pose; these experiments follow a moving one,
with the same claim, rule and verdict machinery, in a section of their own of
the report ("Beyond the paper: tracking"):

* :mod:`.kinematic`: a reference spinning through several turns, from an
  initial error near ``eta_e = 0`` under noise: the hybrid, discontinuous,
  continuous and memoryless shortest-path laws;
* :mod:`.chaser`: a chaser tracking a tumbling target at the dynamic level,
  from ``eta_e < 0`` under pose and twist noise: the hybrid pose law against
  Filipe and Tsiotras's continuous law;
* :mod:`.waypoints`: the Comau following ScLERP waypoints, four laws.

See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from dqhybrid.experiments.core import discover, register_section

#: The report's section of these experiments.
SECTION = "Beyond the paper: tracking"
register_section(
    "tracking",
    SECTION,
    "The paper regulates to a constant pose; these experiments track a moving reference x_d(t). Every law adds "
    "the feed-forward x_e^-1 xi_d x_e to its feedback on the error x_e = x_d* x, so that the error moves as in "
    "regulation (docs/conventions.md); the question is again what the hysteresis buys under noise near "
    "eta_e = 0. The memoryless shortest-path law flips the measured error to eta_e >= 0 at every sample, as a "
    "user of scipy's or MuJoCo's quaternion difference would.",
    rank=2,
    package=__name__,
    short="tracking",
)

discover(__name__, __path__)  # each module registers its experiments (their order: their `order`)
