"""Per-component kernels shared by the numpy API and the compiled (numba) paths.

Every function here takes and returns *components* (scalars or arrays that
broadcast), never packed ``(..., 8)`` arrays, and uses only arithmetic and the
numpy ufuncs that numba also compiles (``np.where``, ``np.sqrt``, ``np.sin``,
...). The public functions in :mod:`dqhybrid.algebra.dualquat` unpack their
arrays and call these; :mod:`dqhybrid.montecarlo.kernel` compiles the very same
functions with ``numba.njit``. One definition, two execution paths, so the two
cannot drift apart.

Written by hand because no maintained library exposes dual-quaternion kernels
that are both numpy-broadcastable and numba-compilable.

Conventions: see ``docs/conventions.md``. Quaternions are ``(w, x, y, z)``,
dual quaternions ``(w, x, y, z, w', x', y', z')``.
"""

from __future__ import annotations

import numpy as np

#: Below this squared angle the Taylor branches are used. At 1e-6 the
#: truncated series below are exact to ~1e-19 relative, well past float64.
_SMALL_ANGLE_SQ = 1e-6


def qmul(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product of two quaternions given by components."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def dqmul(a0, a1, a2, a3, a4, a5, a6, a7, b0, b1, b2, b3, b4, b5, b6, b7):
    """Product of two dual quaternions: ``(ra + e da)(rb + e db) = ra rb + e(ra db + da rb)``."""
    r0, r1, r2, r3 = qmul(a0, a1, a2, a3, b0, b1, b2, b3)
    s0, s1, s2, s3 = qmul(a0, a1, a2, a3, b4, b5, b6, b7)
    t0, t1, t2, t3 = qmul(a4, a5, a6, a7, b0, b1, b2, b3)
    return r0, r1, r2, r3, s0 + t0, s1 + t1, s2 + t2, s3 + t3


def sinc_and_c2(phi_sq):
    """Return ``sin(phi)/phi`` and ``(cos(phi) - sin(phi)/phi)/phi**2`` from ``phi**2``.

    Both are smooth even functions; below :data:`_SMALL_ANGLE_SQ` their Taylor
    series are used and the division branch is evaluated at a safe dummy
    angle so that it never produces NaN ("safe where").
    """
    small = phi_sq < _SMALL_ANGLE_SQ
    safe_sq = np.where(small, 1.0, phi_sq)
    phi = np.sqrt(safe_sq)
    s = np.sin(phi)
    c = np.cos(phi)
    sinc_big = s / phi
    c2_big = (c - sinc_big) / safe_sq
    sinc_small = 1.0 - phi_sq / 6.0 + phi_sq * phi_sq / 120.0
    c2_small = -1.0 / 3.0 + phi_sq / 30.0 - phi_sq * phi_sq / 840.0
    return np.where(small, sinc_small, sinc_big), np.where(small, c2_small, c2_big)


def cos_of_sqrt(phi_sq):
    """``cos(sqrt(phi_sq))``, defined for ``phi_sq >= 0``."""
    return np.cos(np.sqrt(phi_sq))


def dq_exp_pure(a1, a2, a3, b1, b2, b3):
    """Group exponential of the pure dual quaternion ``a + e b`` (``a, b`` pure).

    With ``phi = |a|``::

        exp(a + e b) = cos(phi) + a sinc(phi)
                       + e[-(a.b) sinc(phi) + b sinc(phi) + (a.b) a c2(phi)]

    where ``c2(phi) = (cos(phi) - sinc(phi)) / phi**2``. Exact for every
    ``phi``; NaN-free at ``phi = 0``.
    """
    phi_sq = a1 * a1 + a2 * a2 + a3 * a3
    ab = a1 * b1 + a2 * b2 + a3 * b3
    sinc, c2 = sinc_and_c2(phi_sq)
    cphi = cos_of_sqrt(phi_sq)
    k = ab * c2
    return (
        cphi,
        a1 * sinc,
        a2 * sinc,
        a3 * sinc,
        -ab * sinc,
        b1 * sinc + k * a1,
        b2 * sinc + k * a2,
        b3 * sinc + k * a3,
    )


def dq_log_unit(x0, x1, x2, x3, x4, x5, x6, x7):
    """Sign-preserving logarithm of a unit dual quaternion, returned as ``(a, b)``.

    The primary part ``a = phi n`` has ``phi = atan2(|r_v|, r_w) in [0, pi]``
    (``phi = theta / 2``). The dual part inverts :func:`dq_exp_pure`::

        a.b = -x4 / sinc(phi),   b = (x_v' - (a.b) c2(phi) a) / sinc(phi).

    Singular only at ``r = -1`` (``phi = pi``), which callers must reject.
    """
    vn = np.sqrt(x1 * x1 + x2 * x2 + x3 * x3)
    phi = np.arctan2(vn, x0)
    phi_sq = phi * phi
    sinc, c2 = sinc_and_c2(phi_sq)
    # a = phi * v / |v| = v / sinc(phi); sinc > 0 on [0, pi).
    a1 = x1 / sinc
    a2 = x2 / sinc
    a3 = x3 / sinc
    ab = -x4 / sinc
    k = ab * c2
    return (
        a1,
        a2,
        a3,
        (x5 - k * a1) / sinc,
        (x6 - k * a2) / sinc,
        (x7 - k * a3) / sinc,
    )
