# mypy: allow-untyped-defs
"""Per-component kernels shared by the numpy API and the compiled (numba) paths.

Every function here takes and returns *components* (scalars or arrays that
broadcast), never packed ``(..., 8)`` arrays, and uses only arithmetic and the
numpy ufuncs that numba also compiles (``np.where``, ``np.sqrt``, ``np.sin``,
...). The public functions in :mod:`dqhybrid.algebra.dualquat` unpack their
arrays and call these; the compiled loops (:mod:`dqhybrid.systems.compiled`,
:mod:`dqhybrid.robots.serial`) compile the very same functions with
:func:`dqhybrid.jit.compile_functions`. One definition, two execution paths, so the two
cannot drift apart.

Written by hand because no maintained library exposes dual-quaternion kernels
that are both numpy-broadcastable and numba-compilable.

Conventions: see ``docs/conventions.md``. Quaternions are ``(w, x, y, z)``,
dual quaternions ``(w, x, y, z, w', x', y', z')``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba.extending import register_jitable as _jitable  # callable from any numba.njit code too

from dqhybrid.jit import kernel_module

if TYPE_CHECKING:
    from numpy.typing import NDArray

    #: What the public kernels take and give: one number (compiled, per element) or an array (numpy).
    Real = float | NDArray[np.float64]

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)

#: Below this squared angle the Taylor branches are used. At 1e-6 the
#: truncated series below are exact to ~1e-19 relative, well past float64.
_SMALL_ANGLE_SQ = 1e-6


@_jitable
def qmul(aw: Real, ax: Real, ay: Real, az: Real, bw: Real, bx: Real, by: Real, bz: Real) -> tuple[Real, ...]:
    """Hamilton product of two quaternions given by components."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@_jitable
def dqmul(
    a0: Real,
    a1: Real,
    a2: Real,
    a3: Real,
    a4: Real,
    a5: Real,
    a6: Real,
    a7: Real,
    b0: Real,
    b1: Real,
    b2: Real,
    b3: Real,
    b4: Real,
    b5: Real,
    b6: Real,
    b7: Real,
) -> tuple[Real, ...]:
    """Product of two dual quaternions: ``(ra + e da)(rb + e db) = ra rb + e(ra db + da rb)``."""
    r0, r1, r2, r3 = qmul(a0, a1, a2, a3, b0, b1, b2, b3)
    s0, s1, s2, s3 = qmul(a0, a1, a2, a3, b4, b5, b6, b7)
    t0, t1, t2, t3 = qmul(a4, a5, a6, a7, b0, b1, b2, b3)
    return r0, r1, r2, r3, s0 + t0, s1 + t1, s2 + t2, s3 + t3


@_jitable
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


@_jitable
def cos_of_sqrt(phi_sq):
    """``cos(sqrt(phi_sq))``, defined for ``phi_sq >= 0``."""
    return np.cos(np.sqrt(phi_sq))


@_jitable
def angle_and_inv_sinc(vn, w):
    """Return ``phi = atan2(vn, w)`` and ``phi / vn`` (``= 1/sinc(phi)`` when ``|q| = 1``).

    ``vn = |q_v|`` and ``w = q_w`` of a quaternion. The ratio is formed as
    ``phi / vn`` rather than ``1 / sinc(phi)``: near ``phi = pi`` the rounding
    of ``phi`` makes ``sin(phi)`` lose all relative accuracy (``sin`` of the
    float nearest ``pi - 1e-9`` is off by ~1e-7 relative), while ``vn`` is
    exact input. At ``vn = 0`` the limit ``1 / w`` is used ("safe where");
    ``vn = 0, w < 0`` (``q = -1``) is the singular point callers reject.
    """
    phi = np.arctan2(vn, w)
    pos = vn > 0.0
    safe_vn = np.where(pos, vn, 1.0)
    safe_w = np.where(pos | (w == 0.0), 1.0, w)
    return phi, np.where(pos, phi / safe_vn, 1.0 / safe_w)


#: Squared angle up to which :func:`dq_exp_pure` uses :func:`exp_series`.
#: At ``phi^2 <= 1e-2`` the first omitted terms are below 1e-24 relative, so
#: the series is exact to the rounding of its Horner evaluation (~1 ulp).
EXP_SERIES_BOUND = 1e-2

# Taylor coefficients in phi^2 (exact rationals rounded once to float64):
# sinc = sum (-1)^n s^n / (2n+1)!, cos = sum (-1)^n s^n / (2n)!,
# c2 = (cos - sinc) / s = sum_{n>=1} (-1)^n 2n / (2n+1)! s^(n-1).
_SINC_1 = -1.0 / 6.0
_SINC_2 = 1.0 / 120.0
_SINC_3 = -1.0 / 5040.0
_SINC_4 = 1.0 / 362880.0
_SINC_5 = -1.0 / 39916800.0
_SINC_6 = 1.0 / 6227020800.0
_C2_0 = -1.0 / 3.0
_C2_1 = 1.0 / 30.0
_C2_2 = -1.0 / 840.0
_C2_3 = 1.0 / 45360.0
_C2_4 = -1.0 / 3991680.0
_C2_5 = 1.0 / 518918400.0
_C2_6 = -1.0 / 93405312000.0
_COS_1 = -1.0 / 2.0
_COS_2 = 1.0 / 24.0
_COS_3 = -1.0 / 720.0
_COS_4 = 1.0 / 40320.0
_COS_5 = -1.0 / 3628800.0
_COS_6 = 1.0 / 479001600.0


@_jitable
def exp_series(s):
    """``sinc(phi)``, ``c2(phi) = (cos(phi) - sinc(phi))/phi^2`` and ``cos(phi)`` from ``s = phi^2``.

    Horner evaluation of the Taylor series up to ``s^6``, valid (relative
    truncation error below 1e-24) for ``0 <= s <=`` :data:`EXP_SERIES_BOUND`.
    Pure arithmetic: no branch, no call, so a compiled lane loop vectorises.
    """
    sinc = 1.0 + s * (_SINC_1 + s * (_SINC_2 + s * (_SINC_3 + s * (_SINC_4 + s * (_SINC_5 + s * _SINC_6)))))
    c2 = _C2_0 + s * (_C2_1 + s * (_C2_2 + s * (_C2_3 + s * (_C2_4 + s * (_C2_5 + s * _C2_6)))))
    cos = 1.0 + s * (_COS_1 + s * (_COS_2 + s * (_COS_3 + s * (_COS_4 + s * (_COS_5 + s * _COS_6)))))
    return sinc, c2, cos


#: Squared angle up to which :func:`exp_series_short` (degree 3 in ``phi^2``)
#: is used. The series are alternating with decreasing terms, so the
#: truncation error is below the first omitted term; at ``phi^2 <= 5e-4``
#: that is ``s^4/8! <= 1.6e-18`` for ``cos``, ``s^4/9! <= 1.8e-19`` for
#: ``sinc`` and ``(10/11!) s^4 <= 1.6e-20`` for ``c2`` (``|c2| >= 1/3 - s/30``),
#: all below 1e-17 relative: the short series rounds like the long one.
EXP_SHORT_BOUND = 5e-4


@_jitable
def exp_series_short(s):
    """:func:`exp_series` truncated after ``s^3``: valid for ``0 <= s <=`` :data:`EXP_SHORT_BOUND`.

    Relative truncation error below 1e-17 there (first omitted terms, see
    :data:`EXP_SHORT_BOUND`); same coefficients as :func:`exp_series`.
    """
    sinc = 1.0 + s * (_SINC_1 + s * (_SINC_2 + s * _SINC_3))
    c2 = _C2_0 + s * (_C2_1 + s * (_C2_2 + s * _C2_3))
    cos = 1.0 + s * (_COS_1 + s * (_COS_2 + s * _COS_3))
    return sinc, c2, cos


@_jitable
def sinc_c2_cos_tiered(phi_sq):
    """:func:`sinc_c2_cos` with :func:`exp_series_short` up to :data:`EXP_SHORT_BOUND`.

    The angle functions of :func:`dq_exp_pure`: :func:`exp_series_short` for
    ``phi_sq <=`` :data:`EXP_SHORT_BOUND`, :func:`exp_series` up to
    :data:`EXP_SERIES_BOUND`, ``sin``/``cos`` beyond.
    """
    short = phi_sq <= EXP_SHORT_BOUND
    sinc_l, c2_l, cos_l = sinc_c2_cos(phi_sq)
    sinc_s, c2_s, cos_s = exp_series_short(np.where(short, phi_sq, 0.0))
    return np.where(short, sinc_s, sinc_l), np.where(short, c2_s, c2_l), np.where(short, cos_s, cos_l)


@_jitable
def sinc_c2_cos(phi_sq: Real) -> tuple[Real, ...]:
    """``sinc``, ``c2`` and ``cos`` of ``phi = sqrt(phi_sq)``: :func:`exp_series` up to
    :data:`EXP_SERIES_BOUND`, ``sin``/``cos`` beyond (each branch evaluated at a
    safe argument, so neither makes NaN or overflows)."""
    small = phi_sq <= EXP_SERIES_BOUND
    safe_sq = np.where(small, 1.0, phi_sq)
    phi = np.sqrt(safe_sq)
    c = np.cos(phi)
    sinc_big = np.sin(phi) / phi
    c2_big = (c - sinc_big) / safe_sq
    sinc_s, c2_s, cos_s = exp_series(np.where(small, phi_sq, 0.0))
    return np.where(small, sinc_s, sinc_big), np.where(small, c2_s, c2_big), np.where(small, cos_s, c)


@_jitable
def dq_exp_pure_assemble(a1, a2, a3, b1, b2, b3, ab, sinc, c2, cphi):
    """The formula of :func:`dq_exp_pure` from ``ab = a.b`` and the three angle functions."""
    k = ab * c2
    return (
        cphi,
        a1 * sinc,
        a2 * sinc,
        a3 * sinc,
        0.0 - ab * sinc,  # not -(ab sinc): no -0.0 for a pure translation
        b1 * sinc + k * a1,
        b2 * sinc + k * a2,
        b3 * sinc + k * a3,
    )


@_jitable
def dq_exp_pure(a1: Real, a2: Real, a3: Real, b1: Real, b2: Real, b3: Real) -> tuple[Real, ...]:
    """Group exponential of the pure dual quaternion ``a + e b`` (``a, b`` pure).

    With ``phi = |a|``::

        exp(a + e b) = cos(phi) + a sinc(phi)
                       + e[-(a.b) sinc(phi) + b sinc(phi) + (a.b) a c2(phi)]

    where ``c2(phi) = (cos(phi) - sinc(phi)) / phi**2``. Exact for every
    ``phi``; NaN-free at ``phi = 0``. The three angle functions come from
    :func:`sinc_c2_cos_tiered`: for ``phi^2 <=`` :data:`EXP_SHORT_BOUND` from
    :func:`exp_series_short` (identical, bit for bit, to
    :func:`dq_exp_pure_short`), for ``EXP_SHORT_BOUND < phi^2 <=``
    :data:`EXP_SERIES_BOUND` from :func:`exp_series` (identical to
    :func:`dq_exp_pure_small`).
    """
    phi_sq = a1 * a1 + a2 * a2 + a3 * a3
    ab = a1 * b1 + a2 * b2 + a3 * b3
    sinc, c2, cphi = sinc_c2_cos_tiered(phi_sq)
    return dq_exp_pure_assemble(a1, a2, a3, b1, b2, b3, ab, sinc, c2, cphi)


@_jitable
def dq_exp_pure_small(a1, a2, a3, b1, b2, b3):
    """:func:`exp_series` version of :func:`dq_exp_pure` for ``|a|^2 <=`` :data:`EXP_SERIES_BOUND`:
    branch- and call-free (equal to :func:`dq_exp_pure` bit for bit above :data:`EXP_SHORT_BOUND`)."""
    phi_sq = a1 * a1 + a2 * a2 + a3 * a3
    ab = a1 * b1 + a2 * b2 + a3 * b3
    sinc, c2, cphi = exp_series(phi_sq)
    return dq_exp_pure_assemble(a1, a2, a3, b1, b2, b3, ab, sinc, c2, cphi)


@_jitable
def dq_exp_pure_short(a1, a2, a3, b1, b2, b3):
    """:func:`dq_exp_pure` for ``|a|^2 <=`` :data:`EXP_SHORT_BOUND` only: branch- and call-free."""
    phi_sq = a1 * a1 + a2 * a2 + a3 * a3
    ab = a1 * b1 + a2 * b2 + a3 * b3
    sinc, c2, cphi = exp_series_short(phi_sq)
    return dq_exp_pure_assemble(a1, a2, a3, b1, b2, b3, ab, sinc, c2, cphi)


@_jitable
def norm3_scaled(a, b, c):
    """``sqrt(a^2 + b^2 + c^2)`` without underflow: scaled by the largest magnitude.

    Components below ~1e-154 have subnormal squares (few significant digits);
    scaling keeps the full relative accuracy. ``(0, 0, 0)`` gives 0.
    """
    aa = np.abs(a)
    bb = np.abs(b)
    cc = np.abs(c)
    m = np.where(aa > bb, aa, bb)
    m = np.where(m > cc, m, cc)
    safe = np.where(m > 0.0, m, 1.0)
    ra = a / safe
    rb = b / safe
    rc = c / safe
    return m * np.sqrt(ra * ra + rb * rb + rc * rc)


@_jitable
def dq_log_unit(x0: Real, x1: Real, x2: Real, x3: Real, x4: Real, x5: Real, x6: Real, x7: Real) -> tuple[Real, ...]:
    """Sign-preserving logarithm of a unit dual quaternion, returned as ``(a, b)``.

    The primary part ``a = phi n`` has ``phi = atan2(|r_v|, r_w) in [0, pi]``
    (``phi = theta / 2``). The dual part inverts :func:`dq_exp_pure`, split
    along and across the axis ``n`` (``s = sin(phi)``, ``c = cos(phi)``)::

        n.b = c (x_v'.n) - s x4,   b = (x_v' - (x_v'.n) n) / sinc(phi) + (n.b) n

    This split keeps ``n.b`` (and so ``exp(log(x))``) accurate up to
    ``phi -> pi``, where ``-x4 / sinc`` would amplify rounding by ``1/sin``;
    only the component of ``b`` across ``n`` is genuinely ill-conditioned
    there (``exp`` multiplies it by ``sinc(phi)``). At ``r_v = 0`` the axis is
    taken as 0 and ``b = x_v'``.

    Singular only at ``r = -1`` (``phi = pi``), which callers must reject.
    Near the identity (``r_w > 0``) and below ``|r_v| = 1e-150`` the axis is
    not formed (squares of such components are subnormal and carry few
    digits) and ``b = x_v' / r_w``, exact there to ~1e-150 relative. Near
    ``-1`` the axis is always formed: there it is what the result is made of.
    """
    vn = norm3_scaled(x1, x2, x3)
    phi, isinc = angle_and_inv_sinc(vn, x0)
    pos = (vn > 1e-150) | ((vn > 0.0) & (x0 < 0.0))
    safe_vn = np.where(pos, vn, 1.0)
    n1 = np.where(pos, x1 / safe_vn, 0.0)
    n2 = np.where(pos, x2 / safe_vn, 0.0)
    n3 = np.where(pos, x3 / safe_vn, 0.0)
    # a = phi * v / |v| = v / sinc(phi); sinc > 0 on [0, pi).
    a1 = x1 * isinc
    a2 = x2 * isinc
    a3 = x3 * isinc
    dn = x5 * n1 + x6 * n2 + x7 * n3
    nb = np.cos(phi) * dn - np.sin(phi) * x4
    # Across-axis part, projected a second time after the division so that
    # the rounding left along n by the first projection is not amplified.
    u1 = (x5 - dn * n1) * isinc
    u2 = (x6 - dn * n2) * isinc
    u3 = (x7 - dn * n3) * isinc
    un = u1 * n1 + u2 * n2 + u3 * n3
    return (
        a1,
        a2,
        a3,
        u1 + (nb - un) * n1,
        u2 + (nb - un) * n2,
        u3 + (nb - un) * n3,
    )


@_jitable
def dq_renormalize(x0: Real, x1: Real, x2: Real, x3: Real, x4: Real, x5: Real, x6: Real, x7: Real) -> tuple[Real, ...]:
    """Project a dual quaternion within round-off of the unit ones back onto them.

    One Newton step of ``normalize`` (no square root, no division):
    ``s = (3 - |r|^2)/2``, ``r <- s r``, ``d <- s d - (r.d) r``. For a deviation
    ``e`` from the constraints it leaves ``O(e^2)``: applied after every exact
    step it keeps ``|r| = 1`` and ``r.d = 0`` at round-off level over any
    number of steps instead of letting rounding errors accumulate.
    """
    s = 1.5 - 0.5 * (x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3)
    r0 = s * x0
    r1 = s * x1
    r2 = s * x2
    r3 = s * x3
    c = r0 * x4 + r1 * x5 + r2 * x6 + r3 * x7
    return r0, r1, r2, r3, s * x4 - c * r0, s * x5 - c * r1, s * x6 - c * r2, s * x7 - c * r3


@_jitable
def dq_normalize(x0: Real, x1: Real, x2: Real, x3: Real, x4: Real, x5: Real, x6: Real, x7: Real) -> tuple[Real, ...]:
    """Project onto the unit dual quaternions: ``x / |x|``, the formula of :func:`dqhybrid.algebra.normalize`.

    With ``n0 = |r|`` and ``n1 = r.d / n0``: ``r / n0`` and
    ``d / n0 - r c`` with ``c = n1 / n0^2``. (``normalize`` forms the last
    term as ``r n1 / n0^2``: the two can differ in the last bit.) The primary
    part must not be zero.
    """
    n0 = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3)
    n1 = (x0 * x4 + x1 * x5 + x2 * x6 + x3 * x7) / n0
    c = n1 / (n0 * n0)
    return (x0 / n0, x1 / n0, x2 / n0, x3 / n0, x4 / n0 - x0 * c, x5 / n0 - x1 * c, x6 / n0 - x2 * c, x7 / n0 - x3 * c)


@_jitable
def dq_step_along_parts(x0, x1, x2, x3, x4, x5, x6, x7, q, al, ga, sinc, c2, cphi):
    """``dq_renormalize(x exp(al mu + e ga mu'))`` for ``mu``, ``mu'`` the vector parts of ``x``.

    The exact step of a twist built from the state's own vector parts (the
    hybrid and continuous laws under noise on ``eta`` only), written out:
    ``q = |mu|^2`` (``x1^2 + x2^2 + x3^2``, which the caller has computed
    for the angle), ``sinc``, ``c2`` and ``cphi`` are the angle functions of
    ``phi^2 = al^2 q`` (:func:`exp_series`, :func:`exp_series_short`).
    With ``v = mu``, ``w = mu'``, ``q = |v|^2``, ``p = v.w``, ``u = v x w`` and
    ``S = sinc``, ``K = al ga p c2``, the product ``x exp(...)`` is, exactly::

        r' = (x0 C - S al q,  (x0 S al + C) v)
        d' = (x4 C - S p (al + ga) - S al ga p x0 - K al q,
              (x0 K al - S al ga p + x4 S al) v + (x0 S ga + C) w + S (ga - al) u)

    since ``v x v = 0``; the Newton projection of :func:`dq_renormalize` is then
    applied to these coefficients (``|r'|^2 = r'0^2 + beta^2 q`` with
    ``beta = x0 S al + C``, ``v.d'v = A q + B p`` with ``A``, ``B`` the
    coefficients of ``v`` and ``w`` in ``d'v``, ``v.u = 0``). About 30 % fewer operations than
    ``dq_renormalize(dqmul(x, dq_exp_pure(...)))``, to which it is equal up to
    round-off (a test checks it).
    """
    p = x1 * x5 + x2 * x6 + x3 * x7
    u1 = x2 * x7 - x3 * x6
    u2 = x3 * x5 - x1 * x7
    u3 = x1 * x6 - x2 * x5
    sa = sinc * al
    sg = sinc * ga
    sab = sg * al * p  # S al ga p
    ka = al * ga * p * c2 * al  # K al
    r0 = x0 * cphi - sa * q
    beta = x0 * sa + cphi
    d0 = x4 * cphi - p * (sa + sg) - sab * x0 - ka * q
    ca = x0 * ka - sab + x4 * sa
    cb = x0 * sg + cphi
    cu = sg - sa
    s = 1.5 - 0.5 * (r0 * r0 + beta * beta * q)
    rr0 = s * r0
    sb = s * beta
    c = rr0 * d0 + sb * (ca * q + cb * p)
    fa = s * ca - c * sb
    fb = s * cb
    fu = s * cu
    return (
        rr0,
        sb * x1,
        sb * x2,
        sb * x3,
        s * d0 - c * rr0,
        fa * x1 + fb * x5 + fu * u1,
        fa * x2 + fb * x6 + fu * u2,
        fa * x3 + fb * x7 + fu * u3,
    )
