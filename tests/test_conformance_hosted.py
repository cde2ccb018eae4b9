"""Conformance on the hosted backend: a plant an engine steps (MuJoCo) with every kind of compiled law it takes.

``dqhybrid.testing.check_controller`` on an engine-stepped plant compares the numpy closed loop
with the hosted one (the plant's per-element Python functions, the law's compiled kernels), under
the identity, a screw motion and waypoints, with and without noise. One registered law with
kernels per input kind the plant takes, one with a feed-forward model first (every law is checked
on the rigid bodies, compiled, in ``tests/systems/test_conformance.py``); a new engine-stepped
plant joins by being registered.
"""

from __future__ import annotations

import dataclasses

import pytest

import dqhybrid.robots  # noqa: F401 - registers the engine-stepped plants
from dqhybrid.control import CONTROLLERS, OUTPUT_KINDS
from dqhybrid.systems import PLANTS
from dqhybrid.testing import SUMMARY_FIELDS, check_controller, example_component

#: v_increases: numpy has no Lyapunov monitor for the rigid-body laws (tests/systems/test_conformance.py xfails it).
FIELDS = tuple(f for f in SUMMARY_FIELDS if f != "v_increases")


def _cases():
    for kind, cls in PLANTS.items():
        if cls.kernels or not callable(getattr(cls, "hosted", None)):
            continue
        plant = example_component(cls)
        for output_kind in OUTPUT_KINDS:
            try:
                plant.with_input(output_kind)
            except ValueError:
                continue
            laws = [k for k, c in CONTROLLERS.items() if c.kernels and c.output_kind == output_kind]
            laws.sort(key=lambda k: not CONTROLLERS[k].feedforward_parameters)  # one with a model first
            if laws:
                yield pytest.param(kind, laws[0], id=f"{kind}-{laws[0]}")


@pytest.mark.parametrize("plant_kind, law", list(_cases()))
def test_numpy_and_hosted_closed_loops_are_one_run(plant_kind, law):
    plant = example_component(PLANTS[plant_kind])
    c = example_component(CONTROLLERS[law])
    model = {p: getattr(plant, p, None) for p in c.feedforward_parameters}
    model = {k: v for k, v in model.items() if v is not None}
    c = dataclasses.replace(c, **model) if model else c
    assert check_controller(c, plant, summary_fields=FIELDS) == []
