"""Kinematic tracking on a manipulator: the body-twist laws through the pseudoinverse, and DQ Robotics' law
with the reference's own rate vec8(x_d') as feed-forward."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.control import HybridHysteresis
from dqhybrid.robots import ManipulatorKinematics
from dqhybrid.robots.control import PseudoinverseControl
from dqhybrid.systems import ConstantPose, RigidBodyKinematics, ScrewMotion, simulate

THETA0 = np.array([0.1, -0.3, 0.2, -1.8, 0.3, 1.6, 0.4])


@pytest.fixture(autouse=True)
def _numpy_notice():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the manipulator runs on numpy (no compiled kernels): noticed once
        yield


def _reference(arm):
    q = np.array([0.9, 0.3, -0.2, 0.1])
    xe0 = A.from_rotation_translation(q / np.linalg.norm(q), [0.02, -0.03, 0.01], frame="body")
    xd0 = A.mul(arm.model.fkm(THETA0), A.conj(xe0))
    return ScrewMotion(twist=(0.0, 0.0, 0.3, 0.02, 0.0, 0.0), start=tuple(xd0)), xe0


def test_the_end_effector_error_moves_as_the_regulated_rigid_body():
    # Panda (7 joints), Moore-Penrose pseudoinverse away from singularities: J J^+ is the identity on the
    # tangent space, so in continuous time the error equals the rigid body's regulation run
    arm = ManipulatorKinematics("franka_panda", damping=0.0)
    ref, xe0 = _reference(arm)
    law = HybridHysteresis(2.0, 2.0, 0.3)
    for horizon in (0.5, 2.0):
        tr = simulate(arm, law, THETA0, horizon, reference=ref, rtol=1e-11, atol=1e-12)
        rg = simulate(RigidBodyKinematics(), law, xe0, horizon, rtol=1e-11, atol=1e-12)
        assert np.abs(np.asarray(tr.error)[-1] - np.asarray(rg.error)[-1]).max() <= 1e-9


def test_dq_robotics_law_tracks_with_the_reference_rate():
    arm = ManipulatorKinematics("franka_panda", input="pose_rate")
    ref, _ = _reference(arm)
    law = PseudoinverseControl(5.0)
    sol = simulate(arm, law, THETA0, 3.0, period=1e-3, reference=ref)
    e = np.asarray(sol.error)[-1]
    assert 1 - abs(e[0]) < 1e-8 and np.abs(e[4:]).max() < 1e-5
    # its command is the feedback plus vec8(x_d') = 1/2 x_d xi_d
    s = ref.sample(1.0)
    y = np.asarray(sol.error)[1000]
    fb = law.output(1.0, y, [1.0], ConstantPose(tuple(s.x_d)).sample(1.0))
    ff = 0.5 * A.mul(s.x_d, np.array([0.0, *s.xi_d[:3], 0.0, *s.xi_d[3:]]))
    np.testing.assert_allclose(law.output(1.0, y, [1.0], s), fb + ff, atol=1e-15)
    assert np.abs(ff).max() > 0.01
