# mypy: allow-untyped-defs
"""Per-component control laws shared by the numpy classes and the compiled kernel.

Each function takes the *measured* error components ``y0..y7`` (scalars or
broadcastable arrays; ``y0 = eta``, ``y1..y3 = mu``, ``y4 = eta'``,
``y5..y7 = mu'``), the controller's memory and its gains, and returns either
the new memory or the body twist as six components ``(w_r, w_d)``, the pure
dual quaternion ``w_r + e w_d``. They use only arithmetic and numba-supported
ufuncs so that the compiled loops (:mod:`dqhybrid.systems.compiled`, through
:func:`dqhybrid.jit.compile_functions`) compile these very functions: one
definition of each law for every execution path.

Written by hand: these are the paper's equations, which no library provides.
See ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable as _jitable  # callable from any numba.njit code too

from dqhybrid.algebra._kernels import dq_log_unit, dq_normalize, dqmul
from dqhybrid.jit import kernel_module

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)


@_jitable
def sgn_bar(s):
    """A selection of the paper's set-valued ``sgn``: ``1`` for ``s >= 0``, ``-1`` otherwise.

    At ``s = 0`` the paper allows either sign; we pick ``+1``. For ``delta > 0`` a
    jump never happens at ``eta = 0``, so the choice matters only for ``delta = 0``.
    """
    return np.where(s >= 0.0, 1.0, -1.0)


@_jitable
def hysteresis_jump_margin(eta, h, delta):
    """Jump-set margin of eq. ``hysteresis_parameter_def``: ``-delta - h eta`` (``>= 0`` in D)."""
    return -delta - h * eta


@_jitable
def hysteresis_flow_margin(eta, h, delta):
    """Flow-set margin: ``h eta + delta`` (``>= 0`` in C)."""
    return h * eta + delta


@_jitable
def hysteresis_update(eta, h, delta):
    """Memory after a sample: ``h+ = sgn(eta)`` if ``h eta <= -delta``, else ``h``."""
    return np.where(h * eta <= -delta, sgn_bar(eta), h)


@_jitable
def hybrid_twist_gains(y0, h, k1, k2):
    """The two scalars of :func:`hybrid_twist`: ``w = a mu + e b mu'`` with ``a = -k1 h``, ``b = -k2 eta``."""
    return -k1 * h, -k2 * y0


@_jitable
def hybrid_twist(y0, y1, y2, y3, y4, y5, y6, y7, h, k1, k2):
    """Eq. ``hybrid control law - twist``: ``w = -k1 h mu - e k2 eta mu'``."""
    a, b = hybrid_twist_gains(y0, h, k1, k2)
    return a * y1, a * y2, a * y3, b * y5, b * y6, b * y7


@_jitable
def attitude_twist(y0, y1, y2, y3, y4, y5, y6, y7, h, k):
    """Mayhew-Sanfelice-Teel (2011) hybrid attitude law ``w = -k h mu``; no translation control."""
    a = -k * h
    z = 0.0 * y5
    return a * y1, a * y2, a * y3, z, z, z


@_jitable
def atan2_over_m(m, a):
    """``atan2(m, a) / m`` for ``m >= 0``, ``a >= 0``, NaN-free as ``m -> 0``.

    For ``m <= 1e-4 a`` the series ``(1 - z^2/3 + z^4/5) / a`` with ``z = m / a``
    is used (error below 1e-20 relative). ``m = a = 0`` returns 0.
    """
    small = m <= 1e-4 * a
    a_safe = np.where(a > 0.0, a, 1.0)
    z = m / a_safe
    series = (1.0 - z * z / 3.0 + z * z * z * z / 5.0) / a_safe
    m_safe = np.where(m > 0.0, m, 1.0)
    direct = np.where(m > 0.0, np.arctan2(m, a) / m_safe, 0.0)
    return np.where(small & (a > 0.0), series, direct)


@_jitable
def branch_update(eta):
    """Branch of the discontinuous law: ``+1`` where ``eta >= 0``, ``-1`` where ``eta < 0``."""
    return sgn_bar(eta)


@_jitable
def discontinuous_twist(y0, y1, y2, y3, y4, y5, y6, y7, b, k):
    r"""Eq. ``Han_controller`` (Han, Wang and Li), as printed.

    ``w = -2k[(acos(eta) - pi [eta < 0]) mu / |mu| + e v]``,
    ``v = eta mu' - eta' mu - mu x mu'``. ``b`` is the branch (``sgn(eta)``).

    The rotational coefficient ``(acos(eta) - pi [eta<0]) / |mu|`` equals
    ``b atan2(|mu|, |eta|) / |mu|``: identical to the printed formula on unit
    quaternions, defined for a measured ``eta`` outside ``[-1, 1]`` (where it
    is the angle of the renormalised measurement), and evaluated without
    cancellation as ``mu -> 0`` by :func:`atan2_over_m`. At ``mu = 0`` exactly
    the rotational part is 0 (the direction ``mu / |mu|`` is undefined).
    """
    m = np.sqrt(y1 * y1 + y2 * y2 + y3 * y3)
    c = -2.0 * k * b * atan2_over_m(m, np.abs(y0))
    # v = eta mu' - eta' mu - mu x mu'
    v1 = y0 * y5 - y4 * y1 - (y2 * y7 - y3 * y6)
    v2 = y0 * y6 - y4 * y2 - (y3 * y5 - y1 * y7)
    v3 = y0 * y7 - y4 * y3 - (y1 * y6 - y2 * y5)
    g = -2.0 * k
    return c * y1, c * y2, c * y3, g * v1, g * v2, g * v3


@_jitable
def log_twist(y0, y1, y2, y3, y4, y5, y6, y7, k):
    """``w = -2k log(y)`` with the sign-preserving group log; ``y`` must be unit.

    Since ``log(q)`` commutes with ``q``, the closed loop is
    ``q(t) = exp(e^{-kt} log q0)``: a geodesic to ``+1`` from every
    ``eta > -1`` (the long way round from ``eta < 0``: unwinding).
    """
    a1, a2, a3, b1, b2, b3 = dq_log_unit(y0, y1, y2, y3, y4, y5, y6, y7)
    g = -2.0 * k
    return g * a1, g * a2, g * a3, g * b1, g * b2, g * b3


# ---------------------------------------------------------------------------
# Per-element kernels of the controllers for the compiled backend
# (dqhybrid.systems.compiled): the same laws, on one trajectory's arrays.
# ABI: init(t, y, r, prm, m_out), update(t, y, m, r, prm, m_out),
# output(t, y, m, r, prm, u_out), lyapunov(e, m, prm) -> float; prm is the
# controller's dqhybrid.params.kernel_parameters (declaration order), r the
# reference sample [x_d, xi_d, dxi_d]. Compiled through dqhybrid.jit, so the
# calls below run the compiled laws above.
# ---------------------------------------------------------------------------


def paper_lyapunov_kernel(e, m, prm):
    """The paper's ``V = 2 (1 - h eta) + eta'^2 + |mu'|^2`` of the true error ``e`` under memory ``h = m[0]``."""
    return 2.0 * (1.0 - m[0] * e[0]) + (e[4] * e[4] + e[5] * e[5] + e[6] * e[6] + e[7] * e[7])


def hybrid_init_kernel(t, y, r, prm, m):
    """h0 (prm[3]) if given, else sgn(eta) of the measurement."""
    m[0] = prm[3] if prm[3] == prm[3] else sgn_bar(y[0])


def hybrid_update_kernel(t, y, m, r, prm, mn):
    mn[0] = hysteresis_update(y[0], m[0], prm[2])


@_jitable
def twist_feedforward(y0, y1, y2, y3, y4, y5, y6, y7, w1, w2, w3, v1, v2, v3):
    """The reference's body twist in the body's axes, ``x_e^-1 xi_d x_e`` (vec6), for the measured error
    ``x_e = y`` (normalised first): with ``xi = x_e^-1 xi_d x_e + u`` the error moves as ``x_e' = 1/2 x_e u``,
    the regulation dynamics (tracking feed-forward)."""
    n = dq_normalize(y0, y1, y2, y3, y4, y5, y6, y7)
    a = dqmul(0.0, w1, w2, w3, 0.0, v1, v2, v3, n[0], n[1], n[2], n[3], n[4], n[5], n[6], n[7])
    b = dqmul(n[0], -n[1], -n[2], -n[3], n[4], -n[5], -n[6], -n[7], a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7])
    return b[1], b[2], b[3], b[5], b[6], b[7]


@_jitable
def add_feedforward(y, r, u):
    """``u += x_e^-1 xi_d x_e`` where the reference moves (``r[8:14]``, its twist, not all zero)."""
    if r[8] != 0.0 or r[9] != 0.0 or r[10] != 0.0 or r[11] != 0.0 or r[12] != 0.0 or r[13] != 0.0:
        f = twist_feedforward(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], r[8], r[9], r[10], r[11], r[12], r[13])
        for c in range(6):
            u[c] += f[c]


def hybrid_output_kernel(t, y, m, r, prm, u):
    w = hybrid_twist(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], m[0], prm[0], prm[1])
    for c in range(6):
        u[c] = w[c]
    add_feedforward(y, r, u)


def attitude_init_kernel(t, y, r, prm, m):
    """h0 (prm[2]) if given, else sgn(eta) of the measurement."""
    m[0] = prm[2] if prm[2] == prm[2] else sgn_bar(y[0])


def attitude_update_kernel(t, y, m, r, prm, mn):
    mn[0] = hysteresis_update(y[0], m[0], prm[1])


def attitude_output_kernel(t, y, m, r, prm, u):
    w = attitude_twist(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], m[0], prm[0])
    for c in range(6):
        u[c] = w[c]
    add_feedforward(y, r, u)


def branch_init_kernel(t, y, r, prm, m):
    m[0] = branch_update(y[0])


def branch_update_kernel(t, y, m, r, prm, mn):
    mn[0] = branch_update(y[0])


def discontinuous_output_kernel(t, y, m, r, prm, u):
    w = discontinuous_twist(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], m[0], prm[0])
    for c in range(6):
        u[c] = w[c]
    add_feedforward(y, r, u)


def constant_init_kernel(t, y, r, prm, m):
    """Memory 1 (laws without a memory of their own)."""
    m[0] = 1.0


def constant_update_kernel(t, y, m, r, prm, mn):
    mn[0] = m[0]


def continuous_output_kernel(t, y, m, r, prm, u):
    w = hybrid_twist(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], 1.0, prm[0], prm[1])
    for c in range(6):
        u[c] = w[c]
    add_feedforward(y, r, u)


def log_output_kernel(t, y, m, r, prm, u):
    n = dq_normalize(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
    w = log_twist(n[0], n[1], n[2], n[3], n[4], n[5], n[6], n[7], prm[0])
    for c in range(6):
        u[c] = w[c]
    add_feedforward(y, r, u)
