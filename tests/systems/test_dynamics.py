"""The torque-driven rigid body: Newton-Euler against the dual-inertia form, the CF4 step's order,
conservation laws, the Dzhanibekov period against its closed form, compiled against numpy, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from dqhybrid.algebra import normalize
from dqhybrid.algebra._validation import unit_violation
from dqhybrid.control import ConstantWrench, FilipeTsiotras, HybridPoseWrench, MayhewSanfeliceTeel
from dqhybrid.control.noise import NoNoise
from dqhybrid.mechanics import check_inertia
from dqhybrid.systems import RigidBodyDynamics, dual_inertia_acceleration, simulate
from dqhybrid.systems.reference import ReferenceSample

J_FT = np.array([[22.0, 0.2, 0.5], [0.2, 20.0, 0.4], [0.5, 0.4, 23.0]])  # Filipe-Tsiotras's chaser


def random_inertia(rng):
    """A random rigid body's inertia (principal moments from point masses: the triangle inequality holds)."""
    pts = rng.normal(size=(6, 3))
    m = rng.uniform(0.5, 2.0, size=6)
    pts -= np.average(pts, axis=0, weights=m)
    return sum(mi * (p @ p * np.eye(3) - np.outer(p, p)) for mi, p in zip(m, pts))


def random_state(body, rng, n=None):
    shape = () if n is None else (n,)
    return body.initial_state(normalize(rng.normal(size=shape + (8,))), rng.normal(size=shape + (6,)))


def test_newton_euler_agrees_with_the_dual_inertia_form():
    rng = np.random.default_rng(0)
    for _ in range(5):
        J = random_inertia(rng)
        body = RigidBodyDynamics(mass=float(rng.uniform(0.5, 5)), inertia=J)
        x = random_state(body, rng, 50)
        u = rng.normal(size=(50, 6))
        ne = body.acceleration(x, u)
        dual = dual_inertia_acceleration(body.twist(x), u, body.mass, J)
        np.testing.assert_allclose(ne, dual, rtol=0, atol=1e-12 * (1 + np.abs(ne).max()))


def test_the_flow_is_the_body_kinematics_and_newton_euler():
    rng = np.random.default_rng(1)
    body = RigidBodyDynamics(mass=3.0, inertia=random_inertia(rng))
    x = random_state(body, rng)
    u = rng.normal(size=6)
    dx = body.flow(0.0, x, u)
    # x' = 1/2 x xi by finite differences of the exact kinematic step with the twist frozen
    from dqhybrid.systems import rigid_body_step

    h = 1e-6
    fd = (rigid_body_step(x[:8], x[8:], h) - rigid_body_step(x[:8], x[8:], -h)) / (2 * h)
    np.testing.assert_allclose(dx[:8], fd, atol=1e-8)
    np.testing.assert_allclose(dx[8:], body.acceleration(x, u), atol=0)


def test_the_sampled_step_converges_with_order_four():
    """CF4 against scipy's DOP853 on the flow (tolerance 1e-13): the error falls 16x per halving."""
    rng = np.random.default_rng(2)
    body = RigidBodyDynamics(mass=2.0, inertia=random_inertia(rng))
    x0 = random_state(body, rng)
    u = rng.normal(size=6)
    ref = solve_ivp(lambda t, s: body.flow(t, s, u), (0.0, 1.0), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    errors = []
    ns = (8, 16, 32, 64)
    for n in ns:
        x = x0
        for _ in range(n):
            x = body.step(x, u, 1.0 / n)
        errors.append(np.abs(x - ref).max())
    slopes = -np.diff(np.log2(errors))
    assert np.all((slopes > 3.7) & (slopes < 4.4)), (errors, slopes)
    # substeps: one sample of 8 substeps is 8 steps
    fine = RigidBodyDynamics(mass=2.0, inertia=body.inertia, substeps=8).step(x0, u, 1.0)
    x = x0
    for _ in range(8):
        x = body.step(x, u, 1.0 / 8)
    np.testing.assert_allclose(fine, x, rtol=0, atol=1e-15)


def test_the_pose_stays_unit_over_many_steps():
    rng = np.random.default_rng(3)
    body = RigidBodyDynamics(mass=1.5, inertia=random_inertia(rng))
    x = random_state(body, rng, 200)
    u = rng.normal(size=(200, 6))
    for _ in range(2000):
        x = body.step(x, u, 1e-2)
    assert unit_violation(x[:, :8]).max() <= 1e-12
    # and in the compiled backend, one trajectory over 1e5 samples
    sol = simulate(
        body,
        ConstantWrench(wrench=(0.1, 0.0, 0.0, 0.0, 0.2, 0.1)),
        x[0],
        1e3,
        period=1e-2,
        backend="compiled",
        save="summary",
    )
    assert unit_violation(sol.summary.final_x[..., :8]) <= 1e-12


def test_torque_free_motion_conserves_energy_and_momentum_in_continuous_time():
    """Over 100 s in the hybrid solver (rtol = atol = 1e-12): both conserved to <= 1e-10 relative."""
    rng = np.random.default_rng(4)
    body = RigidBodyDynamics(mass=2.0, inertia=random_inertia(rng))
    x0 = body.initial_state(normalize(rng.normal(size=8)), [0.3, 1.0, -0.5, 0.2, 0.1, -0.3])
    sol = simulate(body, ConstantWrench(), x0, 100.0, rtol=1e-12, atol=1e-12)
    assert sol.backend == "continuous" and sol.t[-1] == pytest.approx(100.0)
    energy = body.kinetic_energy(sol.x)
    momentum = np.linalg.norm(body.angular_momentum(sol.x), axis=-1)
    assert np.abs(energy / energy[0] - 1).max() <= 1e-10
    assert np.abs(momentum / momentum[0] - 1).max() <= 1e-10
    # the world-frame angular momentum is conserved too (its body-frame vector rotates)
    from dqhybrid.algebra import conj, mul

    r = sol.x[:, :4]
    hb = np.concatenate([np.zeros((len(r), 1)), body.angular_momentum(sol.x)], axis=-1)
    hw = np.stack(
        [
            mul(
                np.concatenate([a, np.zeros(4)]),
                mul(np.concatenate([b, np.zeros(4)]), conj(np.concatenate([a, np.zeros(4)]))),
            )[1:4]
            for a, b in zip(r, hb)
        ]
    )
    assert np.abs(hw - hw[0]).max() <= 1e-9 * np.linalg.norm(hw[0])


def dzhanibekov_period(I, w0):
    """Landau-Lifshitz Sec. 37: the period 4 K(k) / lambda of the body rates of a torque-free top."""
    I1, I2, I3 = I
    E2 = float(np.sum(I * w0 * w0))  # 2E
    L2 = float(np.sum((I * w0) ** 2))
    if L2 > E2 * I2:
        lam = np.sqrt((I3 - I2) * (L2 - E2 * I1) / (I1 * I2 * I3))
        k2 = (I2 - I1) * (E2 * I3 - L2) / ((I3 - I2) * (L2 - E2 * I1))
    else:
        lam = np.sqrt((I2 - I1) * (E2 * I3 - L2) / (I1 * I2 * I3))
        k2 = (I3 - I2) * (L2 - E2 * I1) / ((I2 - I1) * (E2 * I3 - L2))
    return 4.0 * ellipk(k2) / lam


@pytest.mark.parametrize("w0", [(0.05, 2.0, 0.04), (0.02, 1.0, -0.03), (0.6, 0.4, 0.9)])
def test_the_intermediate_axis_flip_has_the_closed_form_period(w0):
    """Zero crossings of w_2 (cubic Hermite between samples, slopes from Euler's equations)."""
    I = np.array([1.0, 2.0, 2.5])
    body = RigidBodyDynamics(mass=1.0, inertia=np.diag(I))
    expected = dzhanibekov_period(I, np.array(w0))
    T = 1e-3
    x0 = body.initial_state(np.eye(8)[0], [*w0, 0.0, 0.0, 0.0])
    sol = simulate(body, ConstantWrench(), x0, T * np.ceil(2.2 * expected / T), period=T, backend="compiled")
    w2 = sol.x[:, 9]
    dw2 = body.acceleration(sol.x, np.zeros(6))[:, 1]
    roots = []
    for k in np.nonzero(np.sign(w2[1:]) != np.sign(w2[:-1]))[0]:
        # cubic Hermite on [t_k, t_k+1] in s in [0, 1]; Newton from the linear guess
        p0, p1, m0, m1 = w2[k], w2[k + 1], T * dw2[k], T * dw2[k + 1]
        s = p0 / (p0 - p1)
        for _ in range(30):
            h = (
                (2 * s**3 - 3 * s**2 + 1) * p0
                + (s**3 - 2 * s**2 + s) * m0
                + (-2 * s**3 + 3 * s**2) * p1
                + (s**3 - s**2) * m1
            )
            dh = (
                (6 * s**2 - 6 * s) * p0
                + (3 * s**2 - 4 * s + 1) * m0
                + (-6 * s**2 + 6 * s) * p1
                + (3 * s**2 - 2 * s) * m1
            )
            s -= h / dh
        roots.append(sol.t[k] + s * T)
    assert len(roots) >= 4
    period = roots[2] - roots[0]  # crossings alternate in sign: every second one is a full period
    assert abs(period / expected - 1) <= 1e-6, (period, expected)
    assert abs((roots[3] - roots[1]) / expected - 1) <= 1e-6


LAWS = [
    MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.4, h0=1),
    MayhewSanfeliceTeel(c=1.0, k_omega=4.0, delta=0.0, torque_limit=0.3),
    HybridPoseWrench(c=5.0, k_p=5.0, k_omega=30.0, k_v=40.0, delta=0.4),
    HybridPoseWrench(c=1.0, k_p=1.0, k_omega=2.0, k_v=2.0, delta=0.2, force_limit=0.5, torque_limit=0.4),
    FilipeTsiotras(k_r=0.05, k_q=0.25, k_v=15.0, k_omega=15.0, mass=100.0, inertia=J_FT),
    ConstantWrench(wrench=(0.1, -0.2, 0.3, 0.01, 0.02, -0.03)),
]


@pytest.mark.parametrize("law", LAWS, ids=lambda c: type(c).__name__)
def test_compiled_backend_matches_numpy_for_every_wrench_law(law):
    rng = np.random.default_rng(5)
    body = RigidBodyDynamics(mass=100.0, inertia=J_FT)
    x0 = random_state(body, rng, 6)
    x0[:, 8:] *= 0.1
    a = simulate(body, law, x0, 5.0, period=0.01, backend="numpy")
    b = simulate(body, law, x0, 5.0, period=0.01, backend="compiled")
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-11)
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(b.memory, a.memory)
    np.testing.assert_array_equal(b.summary.n_switches, a.summary.n_switches)


def test_saturation_clips_each_axis_and_keeps_the_hysteresis():
    law = HybridPoseWrench(c=10.0, k_p=10.0, k_omega=1.0, k_v=1.0, delta=0.4, force_limit=0.5, torque_limit=0.2)
    free = HybridPoseWrench(c=10.0, k_p=10.0, k_omega=1.0, k_v=1.0, delta=0.4)
    rng = np.random.default_rng(6)
    body = RigidBodyDynamics()
    y = body.output(random_state(body, rng, 100), ReferenceSample(np.eye(8)[0], np.zeros(6), np.zeros(6)))
    m = rng.choice([-1.0, 1.0], size=(100, 1))
    u, v = law.output(0.0, y, m), free.output(0.0, y, m)
    np.testing.assert_allclose(u[:, :3], np.clip(v[:, :3], -0.5, 0.5))
    np.testing.assert_allclose(u[:, 3:], np.clip(v[:, 3:], -0.2, 0.2))
    np.testing.assert_array_equal(law.update(0.0, y, m), free.update(0.0, y, m))


def test_the_output_is_the_pose_error_and_the_relative_twist():
    rng = np.random.default_rng(7)
    body = RigidBodyDynamics()
    x = random_state(body, rng)
    xi_d = rng.normal(size=6)
    # at x = x_d moving with the reference's twist, both errors vanish
    ref = ReferenceSample(x[:8].copy(), x[8:].copy(), np.zeros(6))
    e = body.output(x, ref)
    np.testing.assert_allclose(e, np.r_[1.0, np.zeros(13)], atol=1e-12)
    # compiled kernel = numpy, for a moving reference elsewhere
    from dqhybrid.systems import _kernels as SK

    ref = ReferenceSample(normalize(rng.normal(size=8)), xi_d, np.zeros(6))
    out = np.zeros(14)
    SK.rigid_body_dynamics_output_kernel(x, ref.as_vector(), np.zeros(11), out)
    np.testing.assert_allclose(out, body.output(x, ref), atol=1e-14)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mass": 0.0}, r"Expected mass > 0 and finite, got 0\.0"),
        ({"mass": -1.0}, r"Expected mass > 0"),
        (
            {"inertia": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
            r"Expected inertia to be a symmetric matrix",
        ),
        (
            {"inertia": np.diag([1.0, -1.0, 1.0])},
            r"Expected inertia to be a positive definite matrix, got principal moments",
        ),
        ({"inertia": np.diag([1.0, 1.0, 3.0])}, r"I1 \+ I2 >= I3"),
        ({"inertia": np.eye(2)}, r"Expected inertia to be a 3x3 matrix"),
        ({"substeps": 0}, r"Expected substeps to be an integer >= 1"),
    ],
)
def test_bad_plant_parameters_get_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RigidBodyDynamics(**kwargs)


def test_bad_states_and_wrenches_get_clear_errors():
    body = RigidBodyDynamics()
    x = body.initial_state(np.eye(8)[0])
    with pytest.raises(ValueError, match=r"Expected a finite wrench"):
        body.step(x, [np.nan, 0, 0, 0, 0, 0], 0.1)
    with pytest.raises(ValueError, match=r"Expected a finite wrench"):
        body.flow(0.0, x, [0, 0, 0, np.inf, 0, 0])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 6\)"):
        body.step(x, [0.0, 0.0], 0.1)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 14\)"):
        simulate(body, ConstantWrench(), np.eye(8)[0], 1.0, period=0.1)
    with pytest.raises(ValueError, match=r"its pose"):
        body.check_state(np.r_[2.0, np.zeros(13)])
    with pytest.raises(ValueError, match=r"Expected wrench to be 6 finite numbers"):
        ConstantWrench(wrench=(np.nan,) * 6)
    with pytest.raises(ValueError, match=r"needs the measured pose error and body twist"):
        HybridPoseWrench(1.0, 1.0, 1.0, 1.0, 0.4).output(0.0, np.eye(8)[0], [1.0])
    with pytest.raises(ValueError, match=r"takes wrench inputs, not body_twist"):
        from dqhybrid.control import HybridHysteresis

        simulate(body, HybridHysteresis(1.0, 1.0, 0.3), x, 1.0, period=0.1)
    with pytest.raises(ValueError, match=r"symmetric"):
        FilipeTsiotras(k_r=1, k_q=1, k_v=1, k_omega=1, mass=1.0, inertia=[[1, 1, 0], [0, 1, 0], [0, 0, 1]])


def test_check_inertia_accepts_a_flat_plate_and_rejects_the_impossible():
    check_inertia(np.diag([1.0, 2.0, 3.0]))  # a flat plate: I1 + I2 = I3
    with pytest.raises(ValueError, match=r"principal moments \(1, 2, 3\.1\)"):
        check_inertia(np.diag([1.0, 2.0, 3.1]))


def test_mst_limits_delta_zero_is_sign_and_large_delta_never_jumps():
    body = RigidBodyDynamics(mass=1.0, inertia=np.diag([1.0, 2.0, 2.5]))
    rng = np.random.default_rng(8)
    y = body.output(random_state(body, rng, 500), ReferenceSample(np.eye(8)[0], np.zeros(6), np.zeros(6)))
    m = rng.choice([-1.0, 1.0], size=(500, 1))
    sign = MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=0.0).update(0.0, y, m)
    np.testing.assert_array_equal(sign[:, 0], np.where(y[:, 0] >= 0, 1.0, -1.0))
    frozen = MayhewSanfeliceTeel(c=1.0, k_omega=1.0, delta=2.0).update(0.0, y, m)
    np.testing.assert_array_equal(frozen, m)
    assert NoNoise().measure(0.0, y)[0].shape == (500, 14)
