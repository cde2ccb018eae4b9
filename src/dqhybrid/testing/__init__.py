"""Public test helpers: equality up to the double cover, seeded samplers, and the conformance checks.

* :mod:`dqhybrid.testing.dualquat`: :func:`assert_dq_close`, :func:`random_unit_quaternions`,
  :func:`random_unit_dual_quaternions` (see ``docs/conventions.md``).
* :mod:`dqhybrid.testing.conformance`: one check per protocol, :func:`check_plant`,
  :func:`check_controller`, :func:`check_measurement`, :func:`check_reference` (with
  :func:`random_states`, :func:`example_component` and :data:`SUMMARY_FIELDS`), which a plugin
  author runs on a component as the test suites run them on every registered one.

See ``docs/conventions.md``.

Examples
--------
>>> import numpy as np
>>> from dqhybrid.systems import ScrewMotion
>>> check_reference(ScrewMotion(twist=(0.0, 0.0, 1.0, 0.5, 0.0, 0.0)))  # nothing skipped
[]
>>> x = random_unit_dual_quaternions(np.random.default_rng(1), (2,))
>>> assert_dq_close(-x, x, up_to_sign=True)
"""

from dqhybrid.testing.conformance import (
    SUMMARY_FIELDS,
    check_controller,
    check_measurement,
    check_plant,
    check_reference,
    example_component,
    random_states,
)
from dqhybrid.testing.dualquat import assert_dq_close, random_unit_dual_quaternions, random_unit_quaternions

__all__ = [
    "assert_dq_close",
    "random_unit_quaternions",
    "random_unit_dual_quaternions",
    "random_states",
    "example_component",
    "check_plant",
    "check_controller",
    "check_measurement",
    "check_reference",
    "SUMMARY_FIELDS",
]
