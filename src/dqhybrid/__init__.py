"""dqhybrid: rigid-body pose control with unit dual quaternions.

Layers, each importing only the ones before it (checked by a test):
``algebra`` -> ``hybrid`` -> ``control`` (with ``analysis``) -> ``robots`` ->
``experiments`` (with ``montecarlo``) -> ``plots`` / ``cli``.
Conventions: ``docs/conventions.md``.
"""

__version__ = "0.1.0"
