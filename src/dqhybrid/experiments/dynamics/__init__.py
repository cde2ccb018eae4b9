r"""Beyond the paper: the dynamic level (a torque-driven rigid body, hybrid laws at the wrench level).

The paper names the dynamic level as its future work; these experiments run
it with the same claim, rule and verdict machinery as the paper's
(:mod:`dqhybrid.experiments.core`, which both import; neither imports the
other), and register into the catalog's
:data:`~dqhybrid.experiments.core.EXPERIMENTS` after the paper's (rank 1), so that
``dqhybrid reproduce`` runs them (``--only mst`` ...) and its report shows
them in a section of their own ("Beyond the paper: dynamics"):

* :mod:`.mst`: Mayhew, Sanfelice and Teel (2011), examples 1 and 2, in both
  published readings of their settings;
* :mod:`.spacecraft`: Filipe and Tsiotras's (2015) spacecraft at a set point,
  their continuous law against the hybrid pose law, from their attitude and
  from its negation;
* :mod:`.robustness`: a delta x noise map of the hybrid pose law, through the
  compiled backend.

Each module of the package is found by :func:`~dqhybrid.experiments.core.discover`;
its ``order`` places it in the section.

See ``docs/dynamics.md``, ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from dqhybrid.experiments.core import discover, register_section

#: The report's section of these experiments.
SECTION = "Beyond the paper: dynamics"
register_section(
    "dynamics",
    SECTION,
    "The paper names the dynamic level (torques, inertia) as its future work. These experiments run it with "
    "the same claim, rule and verdict machinery: a torque-driven rigid body (Newton-Euler, checked against "
    "MuJoCo), Mayhew-Sanfelice-Teel's hybrid attitude law, Filipe-Tsiotras's continuous pose law and a "
    "dual-quaternion hybrid pose law that is our synthesis, not a published theorem (docs/dynamics.md). "
    "Readings are the published readings of a source's settings.",
    rank=1,
    package=__name__,
    short="dynamics",
)

discover(__name__, __path__)  # each module registers its experiments (their order: their `order`)
