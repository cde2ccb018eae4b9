"""Closed loops of a plant, a controller, a measurement model and a reference (layer 2.5).

The protocols every component follows, the plants of the kinematic level,
the references, one :func:`simulate` and its :class:`Solution`, and the
backends that run it (numpy, compiled, continuous time). See
``docs/conventions.md`` and ``docs/architecture.md``.
"""
