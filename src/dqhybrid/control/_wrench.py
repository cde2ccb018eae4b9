# mypy: allow-untyped-defs
r"""Wrench-level control laws on components, shared by the numpy classes and the compiled kernels.

Each law takes the *measured* output of a torque-driven rigid body
(:class:`dqhybrid.systems.RigidBodyDynamics`): the pose error ``y0..y7``
(``eta = y0``, ``mu = y1..y3``, dual part ``y4..y7``) and the body twist
error ``y8..y13`` (``w``, then ``v``, body axes), and returns the body wrench
``(f, tau)`` as six components, force first. One definition for every path,
as in :mod:`dqhybrid.control._laws`. See ``docs/conventions.md`` and
``docs/dynamics.md``.

Written by hand: these are the equations of Mayhew, Sanfelice and Teel (2011),
of Filipe and Tsiotras (2015) and our synthesis of the two, which no library
provides.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable as _jitable  # callable from any numba.njit code too

from dqhybrid.algebra._kernels import qmul
from dqhybrid.control._laws import hysteresis_update, sgn_bar, twist_feedforward
from dqhybrid.jit import kernel_module

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)

__all__ = []


@_jitable
def body_position(y0, y1, y2, y3, y4, y5, y6, y7):
    """``p_b = 2 r^* d``: the translation in body axes of the pose ``r + e d`` (vector part)."""
    p = qmul(y0, -y1, -y2, -y3, y4, y5, y6, y7)
    return 2.0 * p[1], 2.0 * p[2], 2.0 * p[3]


@_jitable
def clip_axis(u, limit):
    """``u`` clipped to ``[-limit, limit]``; ``limit`` NaN (none) leaves it."""
    return np.where(limit == limit, np.where(u > limit, limit, np.where(u < -limit, -limit, u)), u)


@_jitable
def mst_torque(y0, y1, y2, y3, w1, w2, w3, h, c, k_omega):
    """Mayhew-Sanfelice-Teel (2011), at a set point: ``tau = -c h eps - K_w w``."""
    a = -c * h
    return a * y1 - k_omega * w1, a * y2 - k_omega * w2, a * y3 - k_omega * w3


@_jitable
def rotate_back(q0, q1, q2, q3, a1, a2, a3):
    """``q* a q / |q|^2``: the vector ``a`` in the axes turned by ``q`` (``R(q)^T a``; ``q`` need not be unit)."""
    t0, t1, t2, t3 = qmul(q0, -q1, -q2, -q3, 0.0, a1, a2, a3)
    _, r1, r2, r3 = qmul(t0, t1, t2, t3, q0, q1, q2, q3)
    s = 1.0 / (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return r1 * s, r2 * s, r3 * s


@_jitable
def mst_feedforward(y0, y1, y2, y3, wd1, wd2, wd3, dwd1, dwd2, dwd3, J):
    """MST's ``Xi = J R~^T w_d' + (R~^T w_d) x J R~^T w_d`` for a moving attitude reference.

    ``y0..y3`` the (measured) attitude error ``q~ = q_d* q``, ``w_d`` and ``w_d'`` the reference's
    angular velocity and its rate in the reference's body axes, ``J`` row-major 9-tuple. With
    ``tau = Xi - c h eps~ - K_w w~`` the error dynamics are ``J w~' = Sigma w~ - c h eps~ - K_w w~``
    with ``Sigma`` skew-symmetric, so ``V = 2c(1 - h eta~) + 1/2 w~^T J w~`` has ``V' = -w~^T K_w w~``.
    """
    a1, a2, a3 = rotate_back(y0, y1, y2, y3, wd1, wd2, wd3)
    b1, b2, b3 = rotate_back(y0, y1, y2, y3, dwd1, dwd2, dwd3)
    ja1 = J[0] * a1 + J[1] * a2 + J[2] * a3
    ja2 = J[3] * a1 + J[4] * a2 + J[5] * a3
    ja3 = J[6] * a1 + J[7] * a2 + J[8] * a3
    x1 = J[0] * b1 + J[1] * b2 + J[2] * b3 + (a2 * ja3 - a3 * ja2)
    x2 = J[3] * b1 + J[4] * b2 + J[5] * b3 + (a3 * ja1 - a1 * ja3)
    x3 = J[6] * b1 + J[7] * b2 + J[8] * b3 + (a1 * ja2 - a2 * ja1)
    return x1, x2, x3


@_jitable
def _cross(a1, a2, a3, b1, b2, b3):
    return a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1


@_jitable
def _jmul(J, a1, a2, a3):
    return (J[0] * a1 + J[1] * a2 + J[2] * a3, J[3] * a1 + J[4] * a2 + J[5] * a3, J[6] * a1 + J[7] * a2 + J[8] * a3)


@_jitable
def tracking_feedforward(y, r, m, J):
    """The wrench that makes a moving reference's error system the regulation plant (model ``m``, ``J``).

    With the measured error ``x_e = y[:8]``, ``xi_e = y[8:14] = [w_e, v_e]`` and the reference's
    ``xi_d, xi_d'`` (``r[8:20]``): ``a = x_e^-1 xi_d x_e`` (the reference's twist in body axes),
    ``a' = x_e^-1 xi_d' x_e + a x xi_e`` (dual cross product), ``w = w_e + a_w``, ``v = v_e + a_v``::

        f   = m (w x v - w_e x v_e + a_v')
        tau = w x J w - w_e x J w_e + J a_w'

    so that, added to a regulation law's wrench ``u(x_e, xi_e)``, ``m (v_e' + w_e x v_e) = f_u`` and
    ``J w_e' + w_e x J w_e = tau_u``: the error moves exactly as the regulated body does.
    """
    a = twist_feedforward(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], r[8], r[9], r[10], r[11], r[12], r[13])
    b = twist_feedforward(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], r[14], r[15], r[16], r[17], r[18], r[19])
    c1 = _cross(a[0], a[1], a[2], y[8], y[9], y[10])
    c2 = _cross(a[0], a[1], a[2], y[11], y[12], y[13])
    c3 = _cross(a[3], a[4], a[5], y[8], y[9], y[10])
    dw = (b[0] + c1[0], b[1] + c1[1], b[2] + c1[2])
    dv = (b[3] + c2[0] + c3[0], b[4] + c2[1] + c3[1], b[5] + c2[2] + c3[2])
    w = (y[8] + a[0], y[9] + a[1], y[10] + a[2])
    v = (y[11] + a[3], y[12] + a[4], y[13] + a[5])
    wv = _cross(w[0], w[1], w[2], v[0], v[1], v[2])
    ev = _cross(y[8], y[9], y[10], y[11], y[12], y[13])
    jw = _jmul(J, w[0], w[1], w[2])
    je = _jmul(J, y[8], y[9], y[10])
    wjw = _cross(w[0], w[1], w[2], jw[0], jw[1], jw[2])
    eje = _cross(y[8], y[9], y[10], je[0], je[1], je[2])
    jd = _jmul(J, dw[0], dw[1], dw[2])
    return (
        m * (wv[0] - ev[0] + dv[0]),
        m * (wv[1] - ev[1] + dv[1]),
        m * (wv[2] - ev[2] + dv[2]),
        wjw[0] - eje[0] + jd[0],
        wjw[1] - eje[1] + jd[1],
        wjw[2] - eje[2] + jd[2],
    )


@_jitable
def add_tracking_feedforward(y, r, m, J, u):
    """``u += tracking_feedforward`` where the reference moves (its twist or its rate not all zero)."""
    moving = False
    for c in range(8, 20):
        if r[c] != 0.0:
            moving = True
    if moving:
        f = tracking_feedforward(y, r, m, J)
        for c in range(6):
            u[c] += f[c]


@_jitable
def hybrid_wrench(y0, y1, y2, y3, y4, y5, y6, y7, w1, w2, w3, v1, v2, v3, h, c, k_p, k_omega, k_v):
    """The dual-quaternion hybrid pose law: ``f = -1/2 k_p p_b - K_v v``, ``tau = -c h mu - K_w w``."""
    p1, p2, p3 = body_position(y0, y1, y2, y3, y4, y5, y6, y7)
    t1, t2, t3 = mst_torque(y0, y1, y2, y3, w1, w2, w3, h, c, k_omega)
    g = -0.5 * k_p
    return g * p1 - k_v * v1, g * p2 - k_v * v2, g * p3 - k_v * v3, t1, t2, t3


@_jitable
def filipe_tsiotras_wrench(y0, y1, y2, y3, y4, y5, y6, y7, w1, w2, w3, v1, v2, v3, k_r, k_q, k_v, k_omega, m, J):
    r"""Filipe and Tsiotras (2015), eq. 35 at a set point (no orbit, no disturbance, model known).

    With ``s_w = w + K_q mu``, ``s_v = v + 1/2 K_r p_b`` (their ``s^``)::

        f   = -1/2 p_b - K_v s_v + m w x v - 1/2 m K_r (v - w x p_b)
        tau = -mu - K_w s_w + w x J w - 1/2 K_q J (eta w + mu x w)

    so that ``M d/dt s^s = -vec(x_e^*(x_e^s - 1^s)) - K_d * s^s``; ``J`` row-major 9-tuple.
    """
    p1, p2, p3 = body_position(y0, y1, y2, y3, y4, y5, y6, y7)
    sv1 = v1 + 0.5 * k_r * p1
    sv2 = v2 + 0.5 * k_r * p2
    sv3 = v3 + 0.5 * k_r * p3
    sw1 = w1 + k_q * y1
    sw2 = w2 + k_q * y2
    sw3 = w3 + k_q * y3
    # p_b' = v - w x p_b and mu' = 1/2 (eta w + mu x w)
    pd1 = v1 - (w2 * p3 - w3 * p2)
    pd2 = v2 - (w3 * p1 - w1 * p3)
    pd3 = v3 - (w1 * p2 - w2 * p1)
    md1 = 0.5 * (y0 * w1 + y2 * w3 - y3 * w2)
    md2 = 0.5 * (y0 * w2 + y3 * w1 - y1 * w3)
    md3 = 0.5 * (y0 * w3 + y1 * w2 - y2 * w1)
    a1 = J[0] * w1 + J[1] * w2 + J[2] * w3
    a2 = J[3] * w1 + J[4] * w2 + J[5] * w3
    a3 = J[6] * w1 + J[7] * w2 + J[8] * w3
    b1 = J[0] * md1 + J[1] * md2 + J[2] * md3
    b2 = J[3] * md1 + J[4] * md2 + J[5] * md3
    b3 = J[6] * md1 + J[7] * md2 + J[8] * md3
    hm = 0.5 * m * k_r
    return (
        -0.5 * p1 - k_v * sv1 + m * (w2 * v3 - w3 * v2) - hm * pd1,
        -0.5 * p2 - k_v * sv2 + m * (w3 * v1 - w1 * v3) - hm * pd2,
        -0.5 * p3 - k_v * sv3 + m * (w1 * v2 - w2 * v1) - hm * pd3,
        -y1 - k_omega * sw1 + (w2 * a3 - w3 * a2) - k_q * b1,
        -y2 - k_omega * sw2 + (w3 * a1 - w1 * a3) - k_q * b2,
        -y3 - k_omega * sw3 + (w1 * a2 - w2 * a1) - k_q * b3,
    )


# ---------------------------------------------------------------------------
# Per-element kernels (ABI of dqhybrid.systems.compiled): the same laws on one
# trajectory's arrays; prm is the controller's kernel_parameters.
# ---------------------------------------------------------------------------


def _saturate(u, f_lim, t_lim):
    for c in range(3):
        u[c] = clip_axis(u[c], f_lim)
        u[3 + c] = clip_axis(u[3 + c], t_lim)


def wrench_hysteresis_init_kernel(t, y, r, prm, m):
    """h0 (prm[5]) if given, else sgn(eta)."""
    m[0] = prm[5] if prm[5] == prm[5] else sgn_bar(y[0])


def wrench_hysteresis_update_kernel(t, y, m, r, prm, mn):
    mn[0] = hysteresis_update(y[0], m[0], prm[4])


def mst_init_kernel(t, y, r, prm, m):
    """h0 (prm[3]) if given, else sgn(eta)."""
    m[0] = prm[3] if prm[3] == prm[3] else sgn_bar(y[0])


def mst_update_kernel(t, y, m, r, prm, mn):
    mn[0] = hysteresis_update(y[0], m[0], prm[2])


def mst_output_kernel(t, y, m, r, prm, u):
    """prm = [c, k_omega, delta, h0, force_limit, torque_limit, inertia (9; NaN: none)]; r = [x_d, xi_d, xi_d']."""
    w = mst_torque(y[0], y[1], y[2], y[3], y[8], y[9], y[10], m[0], prm[0], prm[1])
    for c in range(3):
        u[c] = 0.0
        u[3 + c] = w[c]
    if prm[6] == prm[6]:  # the model's inertia given: the feed-forward of a moving attitude reference
        J = (prm[6], prm[7], prm[8], prm[9], prm[10], prm[11], prm[12], prm[13], prm[14])
        x = mst_feedforward(y[0], y[1], y[2], y[3], r[8], r[9], r[10], r[14], r[15], r[16], J)
        for c in range(3):
            u[3 + c] += x[c]
    _saturate(u, prm[4], prm[5])


def hybrid_wrench_output_kernel(t, y, m, r, prm, u):
    """prm = [c, k_p, k_omega, k_v, delta, h0, force_limit, torque_limit, mass, inertia (9)] (the model: NaN
    when not given, the set-point law)."""
    w = hybrid_wrench(
        y[0],
        y[1],
        y[2],
        y[3],
        y[4],
        y[5],
        y[6],
        y[7],
        y[8],
        y[9],
        y[10],
        y[11],
        y[12],
        y[13],
        m[0],
        prm[0],
        prm[1],
        prm[2],
        prm[3],
    )
    for c in range(6):
        u[c] = w[c]
    if prm[8] == prm[8]:
        J = (prm[9], prm[10], prm[11], prm[12], prm[13], prm[14], prm[15], prm[16], prm[17])
        add_tracking_feedforward(y, r, prm[8], J, u)
    _saturate(u, prm[6], prm[7])


def no_memory_init_kernel(t, y, r, prm, m):
    m[0] = 1.0


def no_memory_update_kernel(t, y, m, r, prm, mn):
    mn[0] = m[0]


def filipe_tsiotras_output_kernel(t, y, m, r, prm, u):
    """prm = [k_r, k_q, k_v, k_omega, mass, inertia (9), force_limit, torque_limit]."""
    J = (prm[5], prm[6], prm[7], prm[8], prm[9], prm[10], prm[11], prm[12], prm[13])
    w = filipe_tsiotras_wrench(
        y[0],
        y[1],
        y[2],
        y[3],
        y[4],
        y[5],
        y[6],
        y[7],
        y[8],
        y[9],
        y[10],
        y[11],
        y[12],
        y[13],
        prm[0],
        prm[1],
        prm[2],
        prm[3],
        prm[4],
        J,
    )
    for c in range(6):
        u[c] = w[c]
    add_tracking_feedforward(y, r, prm[4], J, u)
    _saturate(u, prm[14], prm[15])


def constant_wrench_output_kernel(t, y, m, r, prm, u):
    """prm = [wrench (6)]."""
    for c in range(6):
        u[c] = prm[c]
