"""The conformance checks can fail: a one-character bug planted in each kind of kernel is caught.

Each case copies a shipped component, gives the copy a kernel rebuilt from the shipped
kernel's source text with ONE character changed (a sign, an index, a ``#`` that drops the
reference's feed-forward), and calls the check of :mod:`dqhybrid.testing` on it: it must raise
``AssertionError``. The same copy rebuilt from the *unchanged* source passes, so what fails is
the bug, not the copying. The numpy paths of the copies are the shipped ones (they do not call
the kernels), as in a component whose two definitions drifted apart.
"""

from __future__ import annotations

import functools
import inspect
import textwrap
from typing import Any

import numpy as np
import pytest

from dqhybrid import testing as T
from dqhybrid.control import EtaGaussian, HybridHysteresis, HybridPoseWrench, OrnsteinUhlenbeckEta
from dqhybrid.systems import RigidBodyDynamics, RigidBodyKinematics, ScrewMotion
from dqhybrid.systems.compiled.generic import compile_kernel

PLANTED_MODULE = "dqhybrid_planted_bug"  # not a shipped kernel module: compiled in memory, never cached on disk


@functools.cache  # one rebuilt (and compiled) kernel per edit for the whole run
def rebuilt_kernel(fn: Any, what: str, role: str, old: str, new: str) -> Any:
    """``fn`` rebuilt from its source with ``old`` (found exactly once) replaced by ``new``.

    The source is executed in the namespace the shipped kernel was compiled in (its compiled
    algebra and laws), under a module name of its own, so it compiles as a user's kernel does.
    """
    src = textwrap.dedent(inspect.getsource(fn))
    assert src.count(old) == 1, f"{old!r} occurs {src.count(old)} times in {fn.__name__}"
    namespace = dict(compile_kernel(fn, what, role).py_func.__globals__, __name__=PLANTED_MODULE)
    exec(compile(src.replace(old, new), f"<planted {fn.__name__}>", "exec"), namespace)  # noqa: S102 - our source
    return namespace[fn.__name__]


def with_kernel(component: Any, role: str, kernel: Any) -> Any:
    """A copy of ``component`` (same parameters) whose ``role`` kernel is ``kernel``."""
    cls = type(component)
    copy_cls = type(
        f"Planted{cls.__name__}", (cls,), {"kernels": {**cls.kernels, role: kernel}, "__module__": __name__}
    )
    return copy_cls(**component.parameters())


def _body_dynamics():
    return RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 1.2, 1.5]))


def _plant_case(plant, role, old, new):
    fn = type(plant).kernels[role]
    return lambda bug: T.check_plant(
        with_kernel(plant, role, rebuilt_kernel(fn, "plant", role, old, new if bug else old))
    )


def _controller_case(controller, plant, role, old, new, **kw):
    fn = type(controller).kernels[role]

    def run(bug):
        c = with_kernel(controller, role, rebuilt_kernel(fn, "controller", role, old, new if bug else old))
        return T.check_controller(c, plant, summary_fields=(), **kw)

    return run


def _measurement_case(model, old, new):
    fn = type(model).kernels["measure"]
    return lambda bug: T.check_measurement(
        with_kernel(model, "measure", rebuilt_kernel(fn, "measurement", "measure", old, new if bug else old))
    )


def _reference_case(reference, old, new):
    fn = type(reference).kernels["sample"]
    return lambda bug: T.check_reference(
        with_kernel(reference, "sample", rebuilt_kernel(fn, "reference", "sample", old, new if bug else old))
    )


_HYBRID = HybridHysteresis(k1=1.0, k2=0.8, delta=0.3)
#: (id, the check of the planted copy: bug -> its result). Each edit is one character.
CASES = {
    # the body-twist index 5 read as 4 in the exponential of the step
    "plant_step_index": _plant_case(RigidBodyKinematics(), "step", "hp * u[5])", "hp * u[4])"),
    # x_d* loses one sign: only a non-identity reference shows it (the identity has a shortcut)
    "plant_output_sign": _plant_case(RigidBodyKinematics(), "output", "r[0], -r[1], -r[2]", "r[0], -r[1], r[2]"),
    # the twist error of the torque-driven body with its sign flipped
    "plant_output_twist_sign": _plant_case(_body_dynamics(), "output", "e[8 + c] = o[c]", "e[8 + c] = -o[c]"),
    # the toy controller of issue 23: its output kernel without the reference feed-forward
    "controller_output_no_feedforward": _controller_case(
        _HYBRID, RigidBodyKinematics(), "output", "    add_feedforward(y, r, u)", "#   add_feedforward(y, r, u)"
    ),
    # the hysteresis width read from k2's slot of the parameter vector
    "controller_update_index": _controller_case(
        _HYBRID, RigidBodyKinematics(), "update", "m[0], prm[2])", "m[0], prm[1])"
    ),
    # the initial memory with its sign flipped
    "controller_init_sign": _controller_case(
        _HYBRID, RigidBodyKinematics(), "init", "else sgn_bar(y[0])", "else -sgn_bar(y[0])"
    ),
    # a wrench law (with its model) whose output kernel drops the tracking feed-forward
    "wrench_output_no_feedforward": _controller_case(
        HybridPoseWrench(1.0, 1.0, 1.0, 1.0, 0.3, mass=2.0, inertia=np.diag([1.0, 1.2, 1.5])),
        _body_dynamics(),
        "output",
        "        add_tracking_feedforward(",
        "#       add_tracking_feedforward(",
    ),
    # coloured noise whose state forgets its past: a sign in the state's update
    "measurement_state_sign": _measurement_case(
        OrnsteinUhlenbeckEta(0.1, 0.05), "s[0] = a * s[0] +", "s[0] = a * s[0] -"
    ),
    # the noise on eta subtracted
    "measurement_sign": _measurement_case(EtaGaussian(0.1), "y[0] = e[0] + prm[0]", "y[0] = e[0] - prm[0]"),
    # the screw's last twist component read from the one before
    "reference_index": _reference_case(
        ScrewMotion(twist=(0.3, -0.2, 0.5, 0.1, 0.2, -0.4)), "prm[12], prm[13])", "prm[12], prm[12])"
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_planted_one_character_bug_fails_its_check(case):
    with pytest.raises(AssertionError, match="differ by more than"):
        CASES[case](True)


@pytest.mark.parametrize("case", list(CASES))
def test_the_same_copy_without_the_bug_passes(case):
    assert CASES[case](False) == []


def test_the_planted_kernels_are_not_the_shipped_ones():
    # the copy's kernel is compiled on its own (a user's kernel), and the shipped class is untouched
    fn = RigidBodyKinematics.kernels["step"]
    planted = rebuilt_kernel(fn, "plant", "step", "hp * u[5])", "hp * u[4])")
    assert planted is not fn and planted.__module__ == PLANTED_MODULE
    copy = with_kernel(RigidBodyKinematics(), "step", planted)
    assert type(copy).kernels["step"] is planted and RigidBodyKinematics.kernels["step"] is fn
    x = T.random_unit_dual_quaternions(np.random.default_rng(3), ())
    u = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    a, b = np.empty(8), np.empty(8)
    compile_kernel(fn, "plant", "step")(x, u, 0.1, np.zeros(0), a)
    compile_kernel(planted, "plant", "step")(x, u, 0.1, np.zeros(0), b)
    assert np.max(np.abs(a - b)) > 1e-3  # the bug changes the step by far more than round-off
