# mypy: allow-untyped-defs
r"""Rigid-body dynamics on components: Newton-Euler and its geometric (CF4) sampled step.

Shared, as :mod:`dqhybrid.control._laws` is, by the numpy plant
(:class:`dqhybrid.systems.RigidBodyDynamics`, arrays that broadcast) and the
compiled kernels (:mod:`dqhybrid.systems._kernels`, scalars): one definition
for every path. Only arithmetic, tuples and the algebra's component kernels.

Conventions (``docs/conventions.md``): body twist ``xi = w + e v`` (``w`` the
angular velocity, ``v`` the velocity of the body origin, both in body axes;
the origin is the centre of mass), wrench ``f + e tau`` (force, torque about
the centre of mass, body axes), inertia ``J`` about the centre of mass in body
axes, row-major 9-tuples. Newton-Euler::

    m (v' + w x v) = f,        J w' + w x J w = tau

The twist equation does not involve the pose, so a sampled step with the
wrench held in body axes integrates the twist by classical RK4 and the pose
``x' = 1/2 x xi`` by the commutator-free Lie group method of order 4 of
Celledoni, Marthinsen and Owren (2003) on the same stages (CF4): two exact
exponentials per step, so the pose stays unit to round-off.

Written by hand: the CF4 step on dual quaternions is not in any library we
depend on (scipy integrates on R^n only).
"""

from __future__ import annotations

from numba.extending import register_jitable as _jitable  # callable from any numba.njit code too

from dqhybrid.algebra._kernels import dq_exp_pure, dq_renormalize, dqmul
from dqhybrid.jit import kernel_module

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)

__all__ = []


@_jitable
def inertia_inverse(j0, j1, j2, j3, j4, j5, j6, j7, j8):
    """The inverse of a 3x3 matrix (row-major components) by its adjugate: 9 components, row-major."""
    c0 = j4 * j8 - j5 * j7
    c1 = j5 * j6 - j3 * j8
    c2 = j3 * j7 - j4 * j6
    s = 1.0 / (j0 * c0 + j1 * c1 + j2 * c2)
    return (
        c0 * s,
        (j2 * j7 - j1 * j8) * s,
        (j1 * j5 - j2 * j4) * s,
        c1 * s,
        (j0 * j8 - j2 * j6) * s,
        (j2 * j3 - j0 * j5) * s,
        c2 * s,
        (j1 * j6 - j0 * j7) * s,
        (j0 * j4 - j1 * j3) * s,
    )


@_jitable
def body_acceleration(w1, w2, w3, v1, v2, v3, f1, f2, f3, t1, t2, t3, inv_m, J, Ji):
    """``(w', v')`` of Newton-Euler: ``w' = J^-1 (tau - w x J w)``, ``v' = f / m - w x v``.

    ``J`` and ``Ji`` are the inertia and its inverse as row-major 9-tuples.
    """
    a1 = J[0] * w1 + J[1] * w2 + J[2] * w3
    a2 = J[3] * w1 + J[4] * w2 + J[5] * w3
    a3 = J[6] * w1 + J[7] * w2 + J[8] * w3
    r1 = t1 - (w2 * a3 - w3 * a2)
    r2 = t2 - (w3 * a1 - w1 * a3)
    r3 = t3 - (w1 * a2 - w2 * a1)
    return (
        Ji[0] * r1 + Ji[1] * r2 + Ji[2] * r3,
        Ji[3] * r1 + Ji[4] * r2 + Ji[5] * r3,
        Ji[6] * r1 + Ji[7] * r2 + Ji[8] * r3,
        f1 * inv_m - (w2 * v3 - w3 * v2),
        f2 * inv_m - (w3 * v1 - w1 * v3),
        f3 * inv_m - (w1 * v2 - w2 * v1),
    )


@_jitable
def cf4_step(x0, x1, x2, x3, x4, x5, x6, x7, w1, w2, w3, v1, v2, v3, f1, f2, f3, t1, t2, t3, h, inv_m, J, Ji):
    """One CF4 step of length ``h`` with the wrench ``(f, tau)`` held in body axes.

    Twist: classical RK4 on Newton-Euler, stages ``xi_1 .. xi_4``. Pose:
    ``x+ = x exp(h/2 B1) exp(h/2 B2)`` with ``B1 = xi_1/4 + xi_2/6 + xi_3/6 - xi_4/12`` and
    ``B2 = -xi_1/12 + xi_2/6 + xi_3/6 + xi_4/4`` (Celledoni-Marthinsen-Owren CF4 for ``x' = x (xi/2)``),
    then :func:`~dqhybrid.algebra._kernels.dq_renormalize`. Returns the 8 pose and 6 twist components.
    """
    hh = 0.5 * h
    a = body_acceleration(w1, w2, w3, v1, v2, v3, f1, f2, f3, t1, t2, t3, inv_m, J, Ji)
    s2 = (w1 + hh * a[0], w2 + hh * a[1], w3 + hh * a[2], v1 + hh * a[3], v2 + hh * a[4], v3 + hh * a[5])
    b = body_acceleration(s2[0], s2[1], s2[2], s2[3], s2[4], s2[5], f1, f2, f3, t1, t2, t3, inv_m, J, Ji)
    s3 = (w1 + hh * b[0], w2 + hh * b[1], w3 + hh * b[2], v1 + hh * b[3], v2 + hh * b[4], v3 + hh * b[5])
    c = body_acceleration(s3[0], s3[1], s3[2], s3[3], s3[4], s3[5], f1, f2, f3, t1, t2, t3, inv_m, J, Ji)
    s4 = (w1 + h * c[0], w2 + h * c[1], w3 + h * c[2], v1 + h * c[3], v2 + h * c[4], v3 + h * c[5])
    d = body_acceleration(s4[0], s4[1], s4[2], s4[3], s4[4], s4[5], f1, f2, f3, t1, t2, t3, inv_m, J, Ji)
    h6 = h / 6.0
    s1 = (w1, w2, w3, v1, v2, v3)
    # the two exponents, times 1/2 (x' = x xi/2): h/2 (B1, B2)
    p = 0.5 * h
    e1 = (
        p * (s1[0] / 4.0 + s2[0] / 6.0 + s3[0] / 6.0 - s4[0] / 12.0),
        p * (s1[1] / 4.0 + s2[1] / 6.0 + s3[1] / 6.0 - s4[1] / 12.0),
        p * (s1[2] / 4.0 + s2[2] / 6.0 + s3[2] / 6.0 - s4[2] / 12.0),
        p * (s1[3] / 4.0 + s2[3] / 6.0 + s3[3] / 6.0 - s4[3] / 12.0),
        p * (s1[4] / 4.0 + s2[4] / 6.0 + s3[4] / 6.0 - s4[4] / 12.0),
        p * (s1[5] / 4.0 + s2[5] / 6.0 + s3[5] / 6.0 - s4[5] / 12.0),
    )
    e2 = (
        p * (s2[0] / 6.0 + s3[0] / 6.0 + s4[0] / 4.0 - s1[0] / 12.0),
        p * (s2[1] / 6.0 + s3[1] / 6.0 + s4[1] / 4.0 - s1[1] / 12.0),
        p * (s2[2] / 6.0 + s3[2] / 6.0 + s4[2] / 4.0 - s1[2] / 12.0),
        p * (s2[3] / 6.0 + s3[3] / 6.0 + s4[3] / 4.0 - s1[3] / 12.0),
        p * (s2[4] / 6.0 + s3[4] / 6.0 + s4[4] / 4.0 - s1[4] / 12.0),
        p * (s2[5] / 6.0 + s3[5] / 6.0 + s4[5] / 4.0 - s1[5] / 12.0),
    )
    g = dq_exp_pure(e1[0], e1[1], e1[2], e1[3], e1[4], e1[5])
    k = dq_exp_pure(e2[0], e2[1], e2[2], e2[3], e2[4], e2[5])
    q = dqmul(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7])
    y = dqmul(x0, x1, x2, x3, x4, x5, x6, x7, q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7])
    y = dq_renormalize(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
    return (
        y[0],
        y[1],
        y[2],
        y[3],
        y[4],
        y[5],
        y[6],
        y[7],
        w1 + h6 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0]),
        w2 + h6 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1]),
        w3 + h6 * (a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2]),
        v1 + h6 * (a[3] + 2.0 * b[3] + 2.0 * c[3] + d[3]),
        v2 + h6 * (a[4] + 2.0 * b[4] + 2.0 * c[4] + d[4]),
        v3 + h6 * (a[5] + 2.0 * b[5] + 2.0 * c[5] + d[5]),
    )


@_jitable
def twist_error(e0, e1, e2, e3, e4, e5, e6, e7, w1, w2, w3, v1, v2, v3, d1, d2, d3, d4, d5, d6):
    """``xi - x_e^* xi_d x_e``: the body twist relative to the reference's (Filipe-Tsiotras eq. 15)."""
    a = dqmul(e0, -e1, -e2, -e3, e4, -e5, -e6, -e7, 0.0, d1, d2, d3, 0.0, d4, d5, d6)
    b = dqmul(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], e0, e1, e2, e3, e4, e5, e6, e7)
    return w1 - b[1], w2 - b[2], w3 - b[3], v1 - b[5], v2 - b[6], v3 - b[7]
