r"""MuJoCo as an independent oracle for the torque-driven rigid body (:class:`RigidBodyDynamics`).

A MuJoCo free body with the same mass and full (non-diagonal) inertia, zero
gravity, no damping or armature, ``integrator="RK4"`` and ``timestep=1e-4``,
is driven by the same piecewise-constant body wrench (held 1 ms, i.e. 10
MuJoCo steps per hold) as our plant (``body.step(x, u, 1e-3)``, CF4). At every
hold we compare the rotation quaternion (up to sign), the world position of
the body origin, the body angular velocity and the body-axes velocity of the
origin. The issue asks for agreement within 1e-6 over 10 s.

Conventions converted at the boundary (each checked against MuJoCo itself in
:func:`test_mujoco_free_joint_and_site_actuator_conventions`):

* free-joint ``qpos = [p_w (3), r (w, x, y, z)]``: scalar-first Hamilton
  quaternion, the same ``r`` as our primary part; our pose is
  ``x = r + e 1/2 p_w r`` (``from_rotation_translation(r, p_w)``, reference
  frame), equal to the paper's ``r + e 1/2 r p_b``;
* free-joint ``qvel = [dp_w/dt in WORLD axes (3), w in BODY axes (3)]``: our
  ``v = R^T dp_w/dt``, our ``w`` as is;
* the wrench: ``data.xfrc_applied`` is in world axes and would be held
  constant in WORLD axes over all RK4 stages, which is not our zero-order hold
  in BODY axes (the body turns during the step: we measured a ~1e-5
  mismatch within 1 s). Instead six ``<general>`` actuators on a site at the body origin with
  unit gears ``[f (3), tau (3)]`` in the site's (= body's) axes turn
  ``data.ctrl = [f, tau]`` into a body wrench re-evaluated at every RK4 stage;
* ``fullinertia="Ixx Iyy Izz Ixy Ixz Iyz"``: MuJoCo diagonalises it internally
  (``body_iquat`` is not the identity), but the joint and body frame stay the
  body frame: the angular block of the joint-space mass matrix is our ``J``.

Measured with mujoco 4.0.1 (max over every sample of 10 s): random wrench,
pose 2.1e-12 / 4.8e-12 and twist 2.7e-13 / 6.6e-13 (Filipe-Tsiotras body /
small body); torque-free, pose 8.6e-9 and twist 2.1e-9 (our CF4 at h = 2 ms).
The differences are our CF4 error: they shrink as h^4 with ``substeps``
(4e-13 / 7e-14 for the small body at ``substeps=2``; 3e-11 / 9e-12 torque-free
at h = 0.5 ms), so MuJoCo's RK4 at 1e-4 s is the better-converged side. The
tolerance 1e-6 is the issue's.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from dqhybrid.algebra import from_rotation_translation, normalize, translation  # noqa: E402
from dqhybrid.algebra._kernels import qmul  # noqa: E402
from dqhybrid.systems import RigidBodyDynamics  # noqa: E402

TIMESTEP = 1e-4  # MuJoCo's RK4 step
HOLD = 1e-3  # the wrench's zero-order hold
DURATION = 10.0
TOL = 1e-6

J_FT = np.array([[22.0, 0.2, 0.5], [0.2, 20.0, 0.4], [0.5, 0.4, 23.0]])  # Filipe-Tsiotras's chaser, m = 100


def _asymmetric_inertia(rng: np.random.Generator) -> np.ndarray:
    """A full inertia ``Q diag(I1, I2, I3) Q^T``: distinct principal moments (``I1 + I2 > I3``), random axes."""
    q = rng.normal(size=4)
    Q = _rotation_matrices(q / np.linalg.norm(q))
    return Q @ np.diag([0.04, 0.07, 0.09]) @ Q.T


def _free_bodies_xml(mass: float, inertia: np.ndarray, n_bodies: int = 1, actuated: bool = True) -> str:
    """``n_bodies`` free bodies (no geoms: no contacts), each (if ``actuated``) with six body-wrench actuators."""
    J = np.asarray(inertia, dtype=float)
    full = " ".join(repr(float(J[i, j])) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
    bodies, actuators = [], []
    for b in range(n_bodies):
        # body pos 0 and quat identity, the free joint and the centre of mass at the body origin
        bodies.append(
            f'<body name="b{b}" pos="0 0 0" quat="1 0 0 0"><freejoint/>'
            f'<inertial pos="0 0 0" mass="{float(mass)!r}" fullinertia="{full}"/>'
            f'<site name="s{b}" pos="0 0 0" quat="1 0 0 0"/></body>'
        )
        for k in range(6 if actuated else 0):
            gear = " ".join("1" if i == k else "0" for i in range(6))
            actuators.append(f'<general site="s{b}" gear="{gear}" ctrllimited="false"/>')
    return (
        f'<mujoco><option integrator="RK4" timestep="{TIMESTEP!r}" gravity="0 0 0"/>'
        f"<worldbody>{''.join(bodies)}</worldbody><actuator>{''.join(actuators)}</actuator></mujoco>"
    )


def _free_bodies(mass: float, inertia: np.ndarray, n_bodies: int = 1, actuated: bool = True):
    model = mujoco.MjModel.from_xml_string(_free_bodies_xml(mass, inertia, n_bodies, actuated))
    assert not np.any(model.dof_damping) and not np.any(model.dof_armature)
    return model, mujoco.MjData(model)


def _rotation_matrices(quats: np.ndarray) -> np.ndarray:
    """``R`` ``(..., 3, 3)`` of unit quaternions ``(w, x, y, z)`` (MuJoCo's ``mju_quat2Mat``)."""
    q = np.asarray(quats, dtype=float)
    out = np.empty(q.shape[:-1] + (9,))
    for qi, oi in zip(q.reshape(-1, 4), out.reshape(-1, 9)):
        mujoco.mju_quat2Mat(oi, qi)
    return out.reshape(q.shape[:-1] + (3, 3))


def _set_mujoco_state(data, state: np.ndarray) -> None:
    """Our states ``(n_bodies, 14)`` into MuJoCo's ``qpos`` and ``qvel``."""
    state = np.atleast_2d(state)
    r = state[:, :4]
    p = translation(state[:, :8])  # world position: x = r + e 1/2 p_w r
    R = _rotation_matrices(r)
    data.qpos[:] = np.concatenate([p, r], axis=-1).ravel()
    dp = np.einsum("nij,nj->ni", R, state[:, 11:14])  # dp_w/dt = R v
    data.qvel[:] = np.concatenate([dp, state[:, 8:11]], axis=-1).ravel()


def _differences(qpos: np.ndarray, qvel: np.ndarray, ours: np.ndarray) -> tuple[float, float]:
    """Max pose difference (quaternion up to sign, world position) and max twist difference.

    ``qpos`` ``(..., 7)``, ``qvel`` ``(..., 6)`` from MuJoCo; ``ours`` ``(..., 14)``.
    """
    r_mj = qpos[..., 3:7]
    sign = np.where(np.sum(r_mj * ours[..., :4], axis=-1, keepdims=True) < 0, -1.0, 1.0)
    d_rot = np.abs(sign * r_mj - ours[..., :4]).max()
    d_pos = np.abs(qpos[..., :3] - translation(ours[..., :8])).max()
    v_body = np.einsum("...ji,...j->...i", _rotation_matrices(r_mj), qvel[..., :3])  # R^T dp_w/dt
    d_w = np.abs(qvel[..., 3:6] - ours[..., 8:11]).max()
    d_v = np.abs(v_body - ours[..., 11:14]).max()
    return float(max(d_rot, d_pos)), float(max(d_w, d_v))


def _random_pose(rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    shape = () if n is None else (n,)
    r = normalize(np.concatenate([rng.normal(size=shape + (4,)), np.zeros(shape + (4,))], axis=-1))[..., :4]
    return from_rotation_translation(r, rng.normal(size=shape + (3,)))


def test_mujoco_free_joint_and_site_actuator_conventions():
    """MuJoCo's own conventions, which the comparisons below convert."""
    rng = np.random.default_rng(7)
    mass, J = 2.5, _asymmetric_inertia(rng)
    model, data = _free_bodies(mass, J)
    r = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])  # a quarter turn about z: body x = world y
    R = _rotation_matrices(r)

    # the free joint and the body frame coincide: xquat / xpos are qpos; the mass matrix is diag(m I, J)
    data.qpos[:] = [0.1, 0.2, 0.3, *r]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xquat[1], r, atol=1e-15)
    np.testing.assert_allclose(data.xpos[1], [0.1, 0.2, 0.3], atol=1e-15)
    M = np.zeros((6, 6))
    try:
        mujoco.mj_fullM(model, data, M)  # mujoco >= 4
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)  # mujoco 3
    np.testing.assert_allclose(M[:3, :3], mass * np.eye(3), atol=1e-12)
    np.testing.assert_allclose(M[3:, 3:], J, atol=1e-12)  # in BODY axes, despite the diagonalisation
    np.testing.assert_allclose(M[:3, 3:], 0.0, atol=1e-12)

    # qvel[:3] is dp_w/dt in WORLD axes
    data.qvel[:] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos[:3], [0.1 + TIMESTEP, 0.2, 0.3], atol=1e-15)

    # qvel[3:] is w in BODY axes: r' = 1/2 r w, so body x turns about world y
    data.qpos[:] = [0.0, 0.0, 0.0, *r]
    data.qvel[:] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.cvel[1][:3], R @ [1.0, 0.0, 0.0], atol=1e-15)  # world angular velocity
    mujoco.mj_step(model, data)
    half = [np.cos(TIMESTEP / 2), np.sin(TIMESTEP / 2), 0.0, 0.0]
    body_side = np.array(qmul(*r, *half))  # r exp(h w / 2): w in body axes
    world_side = np.array(qmul(*half, *r))  # exp(h w / 2) r: what world axes would give
    np.testing.assert_allclose(data.qpos[3:], body_side, atol=1e-8)  # w' != 0 (not a principal axis): O(h^2)
    assert np.abs(data.qpos[3:] - world_side).max() > 1e-5

    # the site actuators apply [f, tau] in BODY axes; xfrc_applied is in world axes
    mujoco.mj_resetData(model, data)
    data.qpos[:] = [0.0, 0.0, 0.0, *r]
    data.ctrl[:] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc[:3], R @ [1.0, 0.0, 0.0] / mass, atol=1e-15)  # world y
    data.ctrl[:] = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_actuator, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0], atol=1e-15)  # body torque
    data.ctrl[:] = 0.0
    data.xfrc_applied[1] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc[:3], [1.0 / mass, 0.0, 0.0], atol=1e-15)  # world x


@pytest.mark.parametrize("body_kind", ["filipe_tsiotras", "small_asymmetric"])
def test_random_piecewise_constant_wrench_agrees_with_mujoco_for_10_s(body_kind):
    """The issue's oracle: 10 s of a random body wrench held 1 ms, MuJoCo RK4 at 1e-4 s, within 1e-6.

    Measured: max pose difference 2.1e-12 / 4.8e-12 and max twist difference
    2.7e-13 / 6.6e-13 (Filipe-Tsiotras body / small body), turning 16 / 19 rad
    and travelling 10 / 8 m.
    """
    rng = np.random.default_rng(20240 + (body_kind == "small_asymmetric"))
    mass, J = (100.0, J_FT) if body_kind == "filipe_tsiotras" else (2.5, _asymmetric_inertia(rng))
    body = RigidBodyDynamics(mass=mass, inertia=J, substeps=1)
    model, data = _free_bodies(mass, J)

    # random initial pose and twist (~1 rad/s, ~0.5 m/s); wrench ~3 m/s^2 and ~3 rad/s^2 per component
    x = body.initial_state(_random_pose(rng), np.concatenate([rng.normal(size=3), 0.5 * rng.normal(size=3)]))
    _set_mujoco_state(data, x)
    n_holds = round(DURATION / HOLD)
    n_sub = round(HOLD / TIMESTEP)
    scale = np.concatenate([np.full(3, 3.0 * mass), np.full(3, 3.0 * np.trace(J) / 3)])
    wrenches = scale * rng.normal(size=(n_holds, 6))

    ours = np.empty((n_holds, 14))
    qpos = np.empty((n_holds, 7))
    qvel = np.empty((n_holds, 6))
    for k in range(n_holds):
        data.ctrl[:] = wrenches[k]
        mujoco.mj_step(model, data, nstep=n_sub)
        x = body.step(x, wrenches[k], HOLD)
        ours[k], qpos[k], qvel[k] = x, data.qpos, data.qvel
    d_pose, d_twist = _differences(qpos, qvel, ours)

    # the motion is non-trivial: radians turned, metres travelled
    turned = HOLD * np.linalg.norm(ours[:, 8:11], axis=-1).sum()
    travelled = np.linalg.norm(qpos[:, :3] - qpos[0, :3], axis=-1).max()
    assert turned > 5.0 and travelled > 1.0, (turned, travelled)
    assert d_pose <= TOL and d_twist <= TOL, (
        f"{body_kind}: max pose difference {d_pose:.2e}, max twist difference {d_twist:.2e} "
        f"(turned {turned:.1f} rad, travelled {travelled:.1f} m)"
    )


def test_torque_free_spins_agree_with_mujoco_for_10_s():
    """No wrench, 10 s: a spin near the minor axis and a generic tumble, within 1e-6, compared every 10 ms.

    Our side steps 10 ms with ``substeps=5`` (CF4 at h = 2 ms; its own error
    dominates the difference and scales as h^4). Measured: max pose difference
    8.6e-9, max twist difference 2.1e-9.
    """
    rng = np.random.default_rng(11)
    mass, J = 2.5, _asymmetric_inertia(rng)
    period, n_bodies = 1e-2, 2
    body = RigidBodyDynamics(mass=mass, inertia=J, substeps=5)
    _, axes = np.linalg.eigh(J)
    w0 = np.array(
        [
            2.0 * axes[:, 0] + 0.05 * rng.normal(size=3),  # near the minor axis
            2.0 * rng.normal(size=3),
        ]
    )  # a generic tumble
    model, data = _free_bodies(mass, J, n_bodies, actuated=False)
    x = body.initial_state(_random_pose(rng, n_bodies), np.concatenate([w0, rng.normal(size=(n_bodies, 3))], -1))
    _set_mujoco_state(data, x)

    n_samples = round(DURATION / period)
    n_sub = round(period / TIMESTEP)
    zero = np.zeros((n_bodies, 6))
    ours = np.empty((n_samples, n_bodies, 14))
    qpos = np.empty((n_samples, n_bodies, 7))
    qvel = np.empty((n_samples, n_bodies, 6))
    for k in range(n_samples):
        mujoco.mj_step(model, data, nstep=n_sub)
        x = body.step(x, zero, period)
        ours[k], qpos[k], qvel[k] = x, data.qpos.reshape(n_bodies, 7), data.qvel.reshape(n_bodies, 6)
    d_pose, d_twist = _differences(qpos, qvel, ours)
    assert d_pose <= TOL and d_twist <= TOL, (
        f"torque-free: max pose difference {d_pose:.2e}, max twist difference {d_twist:.2e}"
    )
