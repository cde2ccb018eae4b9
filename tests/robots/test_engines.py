"""The shipped Panda URDF against engines we did not write: Pinocchio and MuJoCo, over 1000 configurations.

Tolerances are those of the torque-level issue: fkm against Pinocchio <= 1e-12 and against
MuJoCo <= 1e-9, the pose Jacobian (as the DQ body twist) against Pinocchio's LOCAL frame
Jacobian <= 1e-10, Pinocchio's rnea against MuJoCo's mj_inverse <= 1e-8 (N m).
"""

from __future__ import annotations

import numpy as np
import pytest

from dqhybrid import algebra as A
from dqhybrid.robots import franka_panda, mujoco_model, pinocchio_model, urdf_path
from dqhybrid.robots.engines import FLANGE_FRAME

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

N = 1000


@pytest.fixture(scope="module")
def engines():
    model = pinocchio_model()
    m = mujoco_model()
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # no contacts, no limit forces
    return model, model.createData(), m, mujoco.MjData(m)


@pytest.fixture(scope="module")
def configs():
    arm = franka_panda()
    rng = np.random.default_rng(2019)
    lo, hi = pinocchio_model().lowerPositionLimit, pinocchio_model().upperPositionLimit
    return arm, rng.uniform(lo, hi, (N, 7)), rng.normal(size=(N, 7)), rng.normal(size=(N, 7))


def test_fkm_matches_pinocchio_and_mujoco(engines, configs):
    model, data, m, d = engines
    arm, q, _, _ = configs
    T = A.as_matrix(arm.fkm(q))  # batched: (N, 4, 4)
    fid = model.getFrameId(FLANGE_FRAME)
    bid = m.body(FLANGE_FRAME).id
    err_pin = err_mj = 0.0
    for k in range(N):
        pin.framesForwardKinematics(model, data, q[k])
        err_pin = max(err_pin, float(np.max(np.abs(T[k] - data.oMf[fid].homogeneous))))
        d.qpos[:] = q[k]
        mujoco.mj_kinematics(m, d)
        Tm = np.eye(4)
        Tm[:3, :3] = d.xmat[bid].reshape(3, 3)
        Tm[:3, 3] = d.xpos[bid]
        err_mj = max(err_mj, float(np.max(np.abs(T[k] - Tm))))
        # the same rotation as MuJoCo's (w, x, y, z) quaternion, up to the double cover
        if k < 50:
            qa = A.rotation(arm.fkm(q[k]))
            assert min(np.max(np.abs(qa - d.xquat[bid])), np.max(np.abs(qa + d.xquat[bid]))) < 1e-9
    assert err_pin <= 1e-12, err_pin
    assert err_mj <= 1e-9, err_mj


def test_pose_jacobian_is_pinocchios_local_jacobian(engines, configs):
    model, data, _, _ = engines
    arm, q, _, _ = configs
    x, J = arm.fkm_and_pose_jacobian(q)  # (N, 8), (N, 8, 7)
    fid = model.getFrameId(FLANGE_FRAME)
    err = 0.0
    for k in range(N):
        # body twist of each joint's unit rate: 2 x^* (J e_i) = [0, w, 0, v] -> [w, v]
        W = 2.0 * A.mul(A.conj(x[k])[None, :], J[k].T)  # (7, 8)
        J_dq = np.concatenate([W[:, 1:4], W[:, 5:8]], axis=1).T  # (6, 7), angular first
        Jp = pin.computeFrameJacobian(model, data, q[k], fid, pin.LOCAL)  # (linear, angular)
        err = max(err, float(np.max(np.abs(J_dq - np.vstack([Jp[3:], Jp[:3]])))))
    assert err <= 1e-10, err


def test_rnea_matches_mujoco_inverse_dynamics(engines, configs):
    model, data, m, d = engines
    _, q, v, a = configs
    err = 0.0
    for k in range(N):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        d.qpos[:], d.qvel[:], d.qacc[:] = q[k], v[k], a[k]
        mujoco.mj_inverse(m, d)
        err = max(err, float(np.max(np.abs(tau - d.qfrc_inverse))))
    assert err <= 1e-8, err
    # and not trivially: gravity and inertia are there
    assert np.max(np.abs(pin.rnea(model, data, q[0], 0 * v[0], 0 * a[0]))) > 1.0


def test_the_model_carries_gaz_et_al_and_franka_limits(engines):
    model, _, m, _ = engines
    masses = [model.inertias[i].mass for i in range(1, model.njoints)]
    np.testing.assert_allclose(masses, [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522])
    np.testing.assert_allclose(model.effortLimit, [87.0] * 4 + [12.0] * 3)
    np.testing.assert_allclose(model.velocityLimit, [2.175] * 4 + [2.61] * 3)
    np.testing.assert_allclose(model.lowerPositionLimit[[3, 5]], [-3.0718, -0.0175])
    np.testing.assert_allclose(m.jnt_range[:, 1], model.upperPositionLimit)
    assert np.all(m.dof_damping == 0.0) and np.all(m.dof_armature == 0.0)
    # inertia about the centre of mass, link-frame axes (Gaz et al.'s barycentric tensors)
    np.testing.assert_allclose(model.inertias[2].inertia[0, 1], -3.9250e-3)
    np.testing.assert_allclose(model.inertias[1].lever, [3.875e-3, 2.081e-3, -0.04762])


@pytest.mark.parametrize("make", [pinocchio_model, mujoco_model])
def test_bad_urdf_paths_are_one_line_errors(tmp_path, make):
    with pytest.raises(ValueError, match=r"Expected a URDF file, got '.*nope\.urdf': no such file"):
        make(tmp_path / "nope.urdf")
    with pytest.raises(ValueError, match=r"not a file"):
        make(tmp_path)
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ValueError, match=r"bad\.urdf: not a URDF model") as info:
        make(bad)
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match=r"one of \['franka_panda'\], got 'comau_smart_six'"):
        urdf_path("comau_smart_six")
