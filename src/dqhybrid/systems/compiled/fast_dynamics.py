# mypy: allow-untyped-defs, check-untyped-defs=False
r"""The fast compiled loop of the torque-driven rigid body under the hybrid pose wrench law, 128 lanes (numba).

The dynamic level's common case, after step 0: the plant
:class:`~dqhybrid.systems.RigidBodyDynamics` at the identity reference under
:class:`~dqhybrid.control.HybridPoseWrench`, with optional Gaussian noise on
the measured ``eta`` and on the measured body twist. As in
:mod:`~dqhybrid.systems.compiled.fast`, :data:`~dqhybrid.systems.compiled.common.LANES`
lanes are packed in one array ``S`` of :data:`N_FIELDS` fields (field ``F`` of
lane ``i`` at ``S[F * LANES + i]``, the ``F_*`` offsets below, compile-time
constants) and advanced by one branch-free vectorised pass per step (per CF4
substep and a closing pass when ``substeps > 1``), compiled with
``fastmath={"contract"}`` (fused multiply-adds, IEEE otherwise) and 512-bit
vectors (:func:`dqhybrid.jit.prefer_wide_vectors`): the results are the generic
loop's up to round-off and bit-identical across threads, blocks and chunks.

What the pass does differently from the per-element kernels (same laws, the
shared code of :mod:`dqhybrid.control._wrench` and
:mod:`dqhybrid.systems._dynamics` compiled with contraction, :data:`JD`):

* the inertia inverse (the adjugate of
  :func:`~dqhybrid.systems._dynamics.inertia_inverse`, as the step kernel
  computes it) and ``1/m`` are computed once per run, not per step;
* the CF4 exponents are formed from the RK4 accelerations ``a, b, c`` with
  constant coefficients, ``h/2 B1 = h/4 xi + h^2/24 (a + b - c)`` and
  ``h/2 B2 = h/4 xi + h^2/24 (a + b) + h^2/8 c`` (the same as
  :func:`~dqhybrid.systems._dynamics.cf4_step`'s combination of the stages,
  without its 48 divisions);
* the two exponentials use the branch-free series
  :func:`~dqhybrid.algebra._kernels.exp_series` (valid for ``phi^2 <=``
  :data:`~dqhybrid.algebra._kernels.EXP_SERIES_BOUND`, i.e. ``|w| <~ 40 rad/s``
  at ``T = 10 ms``). The angular velocity has no a-priori bound, so a lane
  whose exponent lies beyond it keeps its old pose in the pass and is stepped
  again, exactly (:func:`~dqhybrid.algebra._kernels.dq_exp_pure`), by a scalar
  pass over the flagged lanes;
* a lane whose new state is not finite (a diverging run) is flushed at once
  by the scalar pass, as the generic loop flushes every state (``NaN -> 0``);
  subnormals of the other lanes every
  :data:`~dqhybrid.systems.compiled.common.FLUSH_EVERY` steps;
* the convergence test of the new pose uses squared comparisons against
  thresholds computed once, decisions within a relative 1e-9 of a threshold
  being left to the exact scalar :func:`~dqhybrid.systems.compiled.common._is_bad`
  (as in :mod:`~dqhybrid.systems.compiled.fast`);
* the normals of a full block are read in place.

Entry points (:func:`entry`): one per measurement shape (no noise, noise on
``eta``, on the twist, on both), with or without saturation limits and with
one fused pass (``substeps == 1``) or one pass per substep, each compiled on
first use and cached on disk. See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as _K
from dqhybrid.algebra._kernels import EXP_SERIES_BOUND
from dqhybrid.control import _laws as _L
from dqhybrid.control import _wrench as _W
from dqhybrid.jit import cached_entry, compile_functions, prefer_wide_vectors, source_tag
from dqhybrid.streams import counter as _counter
from dqhybrid.streams import fill as _fill_module
from dqhybrid.streams.fill import fill_counter
from dqhybrid.systems import _dynamics as _SD
from dqhybrid.systems.compiled import common
from dqhybrid.systems.compiled.common import FASTMATH, FLUSH_EVERY, LANES, _flush, _is_bad

__all__ = ["entry", "block_buffers", "loop_parameters", "N_FIELDS", "N_PARAMETERS", "JD"]

# Fields of the packed state S: field F of lane i is S[F * LANES + i].
F_X0 = 0  # the pose x0..x7 (contiguous: F_X0 + c is component c)
F_X1 = 1
F_X2 = 2
F_X3 = 3
F_X4 = 4
F_X5 = 5
F_X6 = 6
F_X7 = 7
F_W1 = 8  # the body twist w1..w3, v1..v3 (contiguous with the pose: F_X0 + c is state component c)
F_W2 = 9
F_W3 = 10
F_V1 = 11
F_V2 = 12
F_V3 = 13
F_M = 14  # memory h
F_N_SW = 15  # number of switches (an exact float64 integer)
F_FIRST_SW = 16  # time of the first switch (NaN: none yet)
F_LAST_SW = 17  # time of the last switch
F_EFFORT = 18  # sum of T |u|
F_LAST_BAD = 19  # last sample not within tolerance
F_FLAG = 20  # 0; 1: convergence test left to the exact scalar test; 2: not finite; 3: exponent beyond the series
F_E0 = 21  # the exponents of the last substep: h/2 B1 (primary, dual), then h/2 B2 (F_E0 + c, c < 12)
F_E1 = 22
F_E2 = 23
F_E3 = 24
F_E4 = 25
F_E5 = 26
F_E6 = 27
F_E7 = 28
F_E8 = 29
F_E9 = 30
F_E10 = 31
F_E11 = 32
F_U0 = 33  # the wrench f, tau held over the substeps (the per-substep passes only)
F_U1 = 34
F_U2 = 35
F_U3 = 36
F_U4 = 37
F_U5 = 38
#: Fields of the packed state.
N_FIELDS = 39

# The loop's parameter vector (loop_parameters): offsets.
P_C = 0  # the law: c, k_p, k_omega, k_v, delta, force and torque limits (NaN: none)
P_KP = 1
P_KW = 2
P_KV = 3
P_DELTA = 4
P_FLIM = 5
P_TLIM = 6
P_INV_M = 7  # 1 / m
P_J = 8  # inertia, row-major (9)
P_JI = 17  # its inverse, row-major (9)
P_NSUB = 26  # CF4 substeps per sample
P_S_ETA = 27  # std of the eta noise
P_S_W = 28  # std of the angular-velocity noise
P_S_V = 29  # std of the velocity noise
P_B_W = 30  # gyro bias (3)
P_B_V = 33  # velocity bias (3)
P_I_ETA = 36  # index of the eta normal within a sample's normals
P_I_TW = 37  # index of the first of the six twist normals
#: Length of the loop's parameter vector.
N_PARAMETERS = 38

#: The shared laws (algebra, hysteresis, wrench laws, Newton-Euler) compiled with FMA contraction, as
#: :data:`~dqhybrid.systems.compiled.common.JF` for the kinematic fast loop: one definition of each law.
JD = compile_functions(_K, _L, _W, _SD, fastmath=FASTMATH)
_hysteresis_update_f = JD["hysteresis_update"]
_hybrid_wrench_f = JD["hybrid_wrench"]
_clip_axis_f = JD["clip_axis"]
_body_acceleration_f = JD["body_acceleration"]
_exp_series_f = JD["exp_series"]
_assemble_f = JD["dq_exp_pure_assemble"]
_dqmul_f = JD["dqmul"]
_renormalize_f = JD["dq_renormalize"]
_dq_exp_pure_f = JD["dq_exp_pure"]  # every angle (sin/cos beyond the series): the scalar pass


def loop_parameters(
    c: float,
    k_p: float,
    k_omega: float,
    k_v: float,
    delta: float,
    force_limit: float,
    torque_limit: float,
    mass: float,
    J: tuple[float, ...],
    Ji: tuple[float, ...],
    substeps: int,
    std_eta: float,
    std_omega: float,
    std_v: float,
    bias_omega: tuple[float, ...],
    bias_v: tuple[float, ...],
    i_eta: int,
    i_twist: int,
) -> NDArray[np.float64]:
    """The loop's parameter vector (the ``P_*`` offsets); ``Ji`` the inverse the step kernel computes."""
    prm = np.zeros(N_PARAMETERS)
    prm[P_C : P_DELTA + 1] = (c, k_p, k_omega, k_v, delta)
    prm[P_FLIM] = force_limit
    prm[P_TLIM] = torque_limit
    prm[P_INV_M] = 1.0 / mass
    prm[P_J : P_J + 9] = J
    prm[P_JI : P_JI + 9] = Ji
    prm[P_NSUB] = substeps
    prm[P_S_ETA] = std_eta
    prm[P_S_W] = std_omega
    prm[P_S_V] = std_v
    prm[P_B_W : P_B_W + 3] = bias_omega
    prm[P_B_V : P_B_V + 3] = bias_v
    prm[P_I_ETA] = i_eta
    prm[P_I_TW] = i_twist
    return prm


@numba.njit(inline="always", fastmath=FASTMATH)
def _control(eta, twist, saturate, x0, x1, x2, x3, x4, x5, x6, x7, w1, w2, w3, v1, v2, v3, zs, mo, noise, law):
    """The measurement (eta + s z; w + b + s z, v + b + s z), the memory update and the saturated wrench.

    ``eta``, ``twist``, ``saturate``: constants of the caller's variant (the dead branches fold away);
    ``zs`` the sample's 7 normals (eta, w, v), ``noise = (s_eta, s_w, s_v, b_w (3), b_v (3))``,
    ``law = (c, k_p, k_omega, k_v, delta, force limit, torque limit)`` (tuples: CPython passes more
    than 30 arguments as a tuple, which numba's inliner does not take).
    """
    ze, zw1, zw2, zw3, zv1, zv2, zv3 = zs
    s_eta, s_w, s_v, bw1, bw2, bw3, bv1, bv2, bv3 = noise
    c, k_p, k_omega, k_v, delta, f_lim, t_lim = law
    y0 = x0 + s_eta * ze if eta else x0
    if twist:
        yw1 = (w1 + bw1) + s_w * zw1
        yw2 = (w2 + bw2) + s_w * zw2
        yw3 = (w3 + bw3) + s_w * zw3
        yv1 = (v1 + bv1) + s_v * zv1
        yv2 = (v2 + bv2) + s_v * zv2
        yv3 = (v3 + bv3) + s_v * zv3
    else:
        yw1, yw2, yw3, yv1, yv2, yv3 = w1, w2, w3, v1, v2, v3
    mn = _hysteresis_update_f(y0, mo, delta)
    f1, f2, f3, t1, t2, t3 = _hybrid_wrench_f(
        y0, x1, x2, x3, x4, x5, x6, x7, yw1, yw2, yw3, yv1, yv2, yv3, mn, c, k_p, k_omega, k_v
    )
    if saturate:
        f1 = _clip_axis_f(f1, f_lim)
        f2 = _clip_axis_f(f2, f_lim)
        f3 = _clip_axis_f(f3, f_lim)
        t1 = _clip_axis_f(t1, t_lim)
        t2 = _clip_axis_f(t2, t_lim)
        t3 = _clip_axis_f(t3, t_lim)
    return mn, f1, f2, f3, t1, t2, t3


@numba.njit(inline="always", fastmath=FASTMATH)
def _twist_step(w1, w2, w3, v1, v2, v3, f1, f2, f3, t1, t2, t3, h, inv_m, J, Ji):
    """The twist part of one CF4 step (:func:`~dqhybrid.systems._dynamics.cf4_step`, up to round-off).

    RK4 on Newton-Euler (:func:`~dqhybrid.systems._dynamics.body_acceleration` at the four stages),
    and the two exponents of the pose step from the accelerations ``a, b, c``:
    ``h/2 B1 = h/4 xi + h^2/24 (a + b - c)`` and ``h/2 B2 = h/2 B1 + h^2/6 c``. Returns the new
    twist (6), the exponents (12) and whether one of them lies beyond the series' bound.
    """
    hh = 0.5 * h
    a = _body_acceleration_f(w1, w2, w3, v1, v2, v3, f1, f2, f3, t1, t2, t3, inv_m, J, Ji)
    b = _body_acceleration_f(
        w1 + hh * a[0],
        w2 + hh * a[1],
        w3 + hh * a[2],
        v1 + hh * a[3],
        v2 + hh * a[4],
        v3 + hh * a[5],
        f1,
        f2,
        f3,
        t1,
        t2,
        t3,
        inv_m,
        J,
        Ji,
    )
    cc = _body_acceleration_f(
        w1 + hh * b[0],
        w2 + hh * b[1],
        w3 + hh * b[2],
        v1 + hh * b[3],
        v2 + hh * b[4],
        v3 + hh * b[5],
        f1,
        f2,
        f3,
        t1,
        t2,
        t3,
        inv_m,
        J,
        Ji,
    )
    d = _body_acceleration_f(
        w1 + h * cc[0],
        w2 + h * cc[1],
        w3 + h * cc[2],
        v1 + h * cc[3],
        v2 + h * cc[4],
        v3 + h * cc[5],
        f1,
        f2,
        f3,
        t1,
        t2,
        t3,
        inv_m,
        J,
        Ji,
    )
    q1 = 0.25 * h
    q2 = h * h * (1.0 / 24.0)
    q6 = h * h * (1.0 / 6.0)
    e0 = q1 * w1 + q2 * ((a[0] + b[0]) - cc[0])
    e1 = q1 * w2 + q2 * ((a[1] + b[1]) - cc[1])
    e2 = q1 * w3 + q2 * ((a[2] + b[2]) - cc[2])
    e3 = q1 * v1 + q2 * ((a[3] + b[3]) - cc[3])
    e4 = q1 * v2 + q2 * ((a[4] + b[4]) - cc[4])
    e5 = q1 * v3 + q2 * ((a[5] + b[5]) - cc[5])
    e6 = e0 + q6 * cc[0]
    e7 = e1 + q6 * cc[1]
    e8 = e2 + q6 * cc[2]
    e9 = e3 + q6 * cc[3]
    e10 = e4 + q6 * cc[4]
    e11 = e5 + q6 * cc[5]
    h6 = h * (1.0 / 6.0)
    nw1 = w1 + h6 * ((a[0] + d[0]) + 2.0 * (b[0] + cc[0]))
    nw2 = w2 + h6 * ((a[1] + d[1]) + 2.0 * (b[1] + cc[1]))
    nw3 = w3 + h6 * ((a[2] + d[2]) + 2.0 * (b[2] + cc[2]))
    nv1 = v1 + h6 * ((a[3] + d[3]) + 2.0 * (b[3] + cc[3]))
    nv2 = v2 + h6 * ((a[4] + d[4]) + 2.0 * (b[4] + cc[4]))
    nv3 = v3 + h6 * ((a[5] + d[5]) + 2.0 * (b[5] + cc[5]))
    beyond = ((e0 * e0 + e1 * e1 + e2 * e2) > EXP_SERIES_BOUND) | ((e6 * e6 + e7 * e7 + e8 * e8) > EXP_SERIES_BOUND)
    return (nw1, nw2, nw3, nv1, nv2, nv3, e0, e1, e2, e3, e4, e5, e6, e7, e8, e9, e10, e11, beyond)


@numba.njit(inline="always", fastmath=FASTMATH)
def _series(s):
    """``sinc``, ``c2`` and ``cos`` of ``phi = sqrt(s)``: the series of
    :func:`~dqhybrid.algebra._kernels.exp_series` (same coefficients) for ``sinc`` and ``c2``, and
    ``cos = sinc + s c2`` (the definition of ``c2``), six fused multiply-adds fewer."""
    sinc = 1.0 + s * (
        _K._SINC_1 + s * (_K._SINC_2 + s * (_K._SINC_3 + s * (_K._SINC_4 + s * (_K._SINC_5 + s * _K._SINC_6))))
    )
    c2 = _K._C2_0 + s * (_K._C2_1 + s * (_K._C2_2 + s * (_K._C2_3 + s * (_K._C2_4 + s * (_K._C2_5 + s * _K._C2_6)))))
    return sinc, c2, sinc + s * c2


@numba.njit(inline="always", fastmath=FASTMATH)
def _pose_step(x0, x1, x2, x3, x4, x5, x6, x7, e0, e1, e2, e3, e4, e5, e6, e7, e8, e9, e10, e11):
    """The pose part of one CF4 step: ``renormalize(x exp(h/2 B1) exp(h/2 B2))`` with the series
    exponentials (valid where the twist pass found both exponents within the bound)."""
    s = e0 * e0 + e1 * e1 + e2 * e2
    sinc, c2, cphi = _series(s)
    g = _assemble_f(e0, e1, e2, e3, e4, e5, e0 * e3 + e1 * e4 + e2 * e5, sinc, c2, cphi)
    s = e6 * e6 + e7 * e7 + e8 * e8
    sinc, c2, cphi = _series(s)
    k = _assemble_f(e6, e7, e8, e9, e10, e11, e6 * e9 + e7 * e10 + e8 * e11, sinc, c2, cphi)
    q = _dqmul_f(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7])
    y = _dqmul_f(x0, x1, x2, x3, x4, x5, x6, x7, q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7])
    return _renormalize_f(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])


@numba.njit(inline="always")
def _store_twist(S, i, r):
    """Store lane ``i``'s new twist, its two CF4 exponents and its flag from :func:`_twist_step`'s ``r``;
    1 if its exponent is beyond the series, else 0."""
    S[F_W1 * LANES + i] = r[0]
    S[F_W2 * LANES + i] = r[1]
    S[F_W3 * LANES + i] = r[2]  # (a tuple of floats
    S[F_V1 * LANES + i] = r[3]
    S[F_V2 * LANES + i] = r[4]
    S[F_V3 * LANES + i] = r[5]  # and a bool: literal
    S[F_E0 * LANES + i] = r[6]
    S[F_E1 * LANES + i] = r[7]
    S[F_E2 * LANES + i] = r[8]  # indices only)
    S[F_E3 * LANES + i] = r[9]
    S[F_E4 * LANES + i] = r[10]
    S[F_E5 * LANES + i] = r[11]
    S[F_E6 * LANES + i] = r[12]
    S[F_E7 * LANES + i] = r[13]
    S[F_E8 * LANES + i] = r[14]
    S[F_E9 * LANES + i] = r[15]
    S[F_E10 * LANES + i] = r[16]
    S[F_E11 * LANES + i] = r[17]
    S[F_FLAG * LANES + i] = 3.0 if r[18] else 0.0
    return 1 if r[18] else 0


@numba.njit(inline="always")
def _exact_pose(S, i):
    """The pose of lane ``i`` stepped exactly (:func:`~dqhybrid.algebra._kernels.dq_exp_pure`, every
    angle) from its old pose and its exponents in ``S``."""
    e = S[F_E0 * LANES + i : (F_E11 + 1) * LANES : LANES]
    g = _dq_exp_pure_f(e[0], e[1], e[2], e[3], e[4], e[5])
    k = _dq_exp_pure_f(e[6], e[7], e[8], e[9], e[10], e[11])
    q = _dqmul_f(g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7])
    x = S[F_X0 * LANES + i : (F_X7 + 1) * LANES : LANES]
    y = _dqmul_f(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7])
    y = _renormalize_f(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
    for c in range(8):
        x[c] = y[c]


@numba.njit(inline="always")
def _settle(S, nl, k, half_tan, angle_tol, translation_tol):
    """The scalar pass over the flagged lanes after a sample: the exact step (3), the flush of a
    state not finite (2, 3), the exact convergence test (1, 2, 3) of ``x_{k+1}``."""
    for i in range(nl):
        flag = S[F_FLAG * LANES + i]
        if flag == 0.0:
            continue
        if flag == 3.0:
            _exact_pose(S, i)
        if flag >= 2.0:
            for c in range(14):
                S[(F_X0 + c) * LANES + i] = _flush(S[(F_X0 + c) * LANES + i])
        if _is_bad(
            S[F_X0 * LANES + i],
            S[F_X1 * LANES + i],
            S[F_X2 * LANES + i],
            S[F_X3 * LANES + i],
            S[F_X4 * LANES + i],
            S[F_X5 * LANES + i],
            S[F_X6 * LANES + i],
            S[F_X7 * LANES + i],
            half_tan,
            angle_tol,
            translation_tol,
        ):
            S[F_LAST_BAD * LANES + i] = k + 1.0


@numba.njit(inline="always", fastmath=FASTMATH)
def _flag(x0, x1, x2, x3, x4, x5, x6, x7, w1, w2, w3, v1, v2, v3, beyond, rot_hi, rot_lo, tr_hi, tr_lo):
    """The convergence test of a new state (squared comparisons; 1: too close to a threshold) and the
    flags of the scalar pass (2: not finite, 3: exponent beyond the series): ``(bad, flag)``."""
    q = x1 * x1 + x2 * x2 + x3 * x3
    dd = x4 * x4 + (x5 * x5 + x6 * x6 + x7 * x7)
    e2 = x0 * x0
    t = (((w1 + w2) + (w3 + v1)) + (v2 + v3)) + ((q + dd) + e2)
    nonfinite = (t - t) != 0.0  # NaN: a component is NaN or infinite (or the sum overflowed: harmless)
    sure = (q > e2 * rot_hi) | (dd > tr_hi)
    unsure = (~sure) & ((q >= e2 * rot_lo) | (dd >= tr_lo))
    flag = 3.0 if beyond else (2.0 if nonfinite else (1.0 if unsure else 0.0))
    return sure & (flag < 2.0), flag


def _load(S, x, m, n_sw, first_sw, last_sw, effort, last_bad):
    nl = x.shape[1]
    for i in range(LANES):  # padding lanes: the identity pose at rest, no noise
        for c in range(14):
            S[(F_X0 + c) * LANES + i] = 0.0
        S[F_X0 * LANES + i] = 1.0
        S[F_M * LANES + i] = 1.0
        S[F_N_SW * LANES + i] = 0.0
        S[F_FIRST_SW * LANES + i] = np.nan
        S[F_LAST_SW * LANES + i] = np.nan
        S[F_EFFORT * LANES + i] = 0.0
        S[F_LAST_BAD * LANES + i] = -1.0
        S[F_FLAG * LANES + i] = 0.0
    for i in range(nl):
        for c in range(14):
            S[(F_X0 + c) * LANES + i] = x[c, i]
        S[F_M * LANES + i] = m[i]
        S[F_N_SW * LANES + i] = n_sw[i]
        S[F_FIRST_SW * LANES + i] = first_sw[i]
        S[F_LAST_SW * LANES + i] = last_sw[i]
        S[F_EFFORT * LANES + i] = effort[i]
        S[F_LAST_BAD * LANES + i] = last_bad[i]


def _store(S, x, m, n_sw, first_sw, last_sw, effort, last_bad):
    for i in range(x.shape[1]):
        for c in range(14):
            x[c, i] = S[(F_X0 + c) * LANES + i]
        m[i] = S[F_M * LANES + i]
        n_sw[i] = np.int64(S[F_N_SW * LANES + i])
        first_sw[i] = S[F_FIRST_SW * LANES + i]
        last_sw[i] = S[F_LAST_SW * LANES + i]
        effort[i] = S[F_EFFORT * LANES + i]
        last_bad[i] = np.int64(S[F_LAST_BAD * LANES + i])


_load_j = numba.njit(inline="always")(_load)
_store_j = numba.njit(inline="always")(_store)


def _packed_normals(z, zoff, nz, nsteps, nl):
    """The chunk's normals in the packed layout (row ``r`` of lane ``i`` at ``r * LANES + i``) and the
    offset of the first row: ``z`` itself for a full block, else a copy with padding lanes of zeros."""
    if nl == LANES:  # z (rows, LANES) C-contiguous is already the packed layout
        return z.reshape(z.size), zoff
    zf = np.zeros(max(nsteps * nz, 1) * LANES)
    for r in range(nsteps * nz):
        for i in range(nl):
            zf[r * LANES + i] = z[zoff + r, i]
    return zf, 0


_packed_normals_j = numba.njit(inline="always")(_packed_normals)


def _advance_py(
    prm, period, k0, nsteps, z, zoff, nz, x, m, n_sw, first_sw, last_sw, effort, last_bad, S, angle_tol, translation_tol
):
    """Advance a block of ``nl <= LANES`` lanes by ``nsteps`` samples from sample ``k0 >= 1``.

    ``x (14, nl)`` the states (component-major), ``m (nl,)`` the memories,
    the metrics per lane updated in place (those of
    :func:`~dqhybrid.systems.compiled.generic._advance_py` for this law:
    switches, ``sum T |u|``, last sample not within tolerance), ``z
    (rows, nl)`` the chunk's normals (normal ``c`` of step ``kk`` in row
    ``zoff + kk nz + c``), ``S`` the packed state (scratch, ``N_FIELDS *
    LANES``), ``prm`` :func:`loop_parameters`. Per sample: a vectorised
    pass of the measurement, the law and the twist part of the (first) CF4
    substep, then one of its pose part and the convergence test of the new
    state; with more substeps (``_FUSED`` false) the wrench is kept and
    each further substep has its two passes. A lane whose exponent is beyond
    the series keeps its old pose in the pose pass and is stepped exactly
    by a scalar pass (:func:`_exact_pose`, :func:`_settle`), which also
    flushes a state that is not finite and settles the convergence tests
    left to it; after the steps ``k`` with ``(k + 1) % FLUSH_EVERY == 0``
    the subnormals are flushed.
    """
    prefer_wide_vectors()
    nl = x.shape[1]
    _load_j(S, x, m, n_sw, first_sw, last_sw, effort, last_bad)
    zf, zo = _packed_normals_j(z, zoff, nz, nsteps, nl)
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    rot_hi = (half_tan * (1.0 + 1e-9)) ** 2
    rot_lo = (half_tan * (1.0 - 1e-9)) ** 2
    tt2 = translation_tol * translation_tol
    tr_hi = (tt2 * (1.0 + 1e-9) + 1e-300) * 0.25
    tr_lo = tt2 * (1.0 - 1e-9) * 0.25
    inv_m = prm[P_INV_M]
    J = (
        prm[P_J],
        prm[P_J + 1],
        prm[P_J + 2],
        prm[P_J + 3],
        prm[P_J + 4],
        prm[P_J + 5],
        prm[P_J + 6],
        prm[P_J + 7],
        prm[P_J + 8],
    )
    Ji = (
        prm[P_JI],
        prm[P_JI + 1],
        prm[P_JI + 2],
        prm[P_JI + 3],
        prm[P_JI + 4],
        prm[P_JI + 5],
        prm[P_JI + 6],
        prm[P_JI + 7],
        prm[P_JI + 8],
    )
    nsub = int(prm[P_NSUB])
    h = period / nsub
    noise = (
        prm[P_S_ETA],
        prm[P_S_W],
        prm[P_S_V],
        prm[P_B_W],
        prm[P_B_W + 1],
        prm[P_B_W + 2],
        prm[P_B_V],
        prm[P_B_V + 1],
        prm[P_B_V + 2],
    )
    law = (prm[P_C], prm[P_KP], prm[P_KW], prm[P_KV], prm[P_DELTA], prm[P_FLIM], prm[P_TLIM])
    i_eta = int(prm[P_I_ETA]) if _ETA else 0
    i_tw = int(prm[P_I_TW]) if _TWIST else 0
    for kk in range(nsteps):
        k = k0 + kk
        tk = period * k
        zb = (zo + kk * nz) * LANES
        # views: their index i >= 0 needs no wraparound (no gather)
        ze = zf[zb + i_eta * LANES : zb + (i_eta + 1) * LANES]
        zw1 = zf[zb + i_tw * LANES : zb + (i_tw + 1) * LANES]
        zw2 = zf[zb + (i_tw + 1) * LANES : zb + (i_tw + 2) * LANES]
        zw3 = zf[zb + (i_tw + 2) * LANES : zb + (i_tw + 3) * LANES]
        zv1 = zf[zb + (i_tw + 3) * LANES : zb + (i_tw + 4) * LANES]
        zv2 = zf[zb + (i_tw + 4) * LANES : zb + (i_tw + 5) * LANES]
        zv3 = zf[zb + (i_tw + 5) * LANES : zb + (i_tw + 6) * LANES]
        nbeyond = 0
        for i in range(LANES):  # the measurement, the law, the twist part of the (first) substep
            w1 = S[F_W1 * LANES + i]
            w2 = S[F_W2 * LANES + i]
            w3 = S[F_W3 * LANES + i]
            v1 = S[F_V1 * LANES + i]
            v2 = S[F_V2 * LANES + i]
            v3 = S[F_V3 * LANES + i]
            mo = S[F_M * LANES + i]
            n_e = ze[i] if _ETA else 0.0  # (read before the call: numba takes no conditional arguments)
            n_w1 = zw1[i] if _TWIST else 0.0
            n_w2 = zw2[i] if _TWIST else 0.0
            n_w3 = zw3[i] if _TWIST else 0.0
            n_v1 = zv1[i] if _TWIST else 0.0
            n_v2 = zv2[i] if _TWIST else 0.0
            n_v3 = zv3[i] if _TWIST else 0.0
            mn, f1, f2, f3, t1, t2, t3 = _control(
                _ETA,
                _TWIST,
                _SATURATE,
                S[F_X0 * LANES + i],
                S[F_X1 * LANES + i],
                S[F_X2 * LANES + i],
                S[F_X3 * LANES + i],
                S[F_X4 * LANES + i],
                S[F_X5 * LANES + i],
                S[F_X6 * LANES + i],
                S[F_X7 * LANES + i],
                w1,
                w2,
                w3,
                v1,
                v2,
                v3,
                (n_e, n_w1, n_w2, n_w3, n_v1, n_v2, n_v3),
                mo,
                noise,
                law,
            )
            sw = mn != mo
            S[F_N_SW * LANES + i] += 1.0 if sw else 0.0
            fs = S[F_FIRST_SW * LANES + i]
            S[F_FIRST_SW * LANES + i] = tk if (sw & (fs != fs)) else fs
            S[F_LAST_SW * LANES + i] = tk if sw else S[F_LAST_SW * LANES + i]
            S[F_M * LANES + i] = mn
            uu = f1 * f1 + f2 * f2 + f3 * f3 + t1 * t1 + t2 * t2 + t3 * t3
            S[F_EFFORT * LANES + i] += period * math.sqrt(uu)
            if not _FUSED:  # the wrench, held over the substeps
                S[F_U0 * LANES + i] = f1
                S[F_U1 * LANES + i] = f2
                S[F_U2 * LANES + i] = f3
                S[F_U3 * LANES + i] = t1
                S[F_U4 * LANES + i] = t2
                S[F_U5 * LANES + i] = t3
            r = _twist_step(w1, w2, w3, v1, v2, v3, f1, f2, f3, t1, t2, t3, h, inv_m, J, Ji)
            nbeyond += _store_twist(S, i, r)
        for sub in range(nsub):
            if sub > 0:
                nbeyond = 0
                for i in range(LANES):  # the twist part of a further substep, under the held wrench
                    r = _twist_step(
                        S[F_W1 * LANES + i],
                        S[F_W2 * LANES + i],
                        S[F_W3 * LANES + i],
                        S[F_V1 * LANES + i],
                        S[F_V2 * LANES + i],
                        S[F_V3 * LANES + i],
                        S[F_U0 * LANES + i],
                        S[F_U1 * LANES + i],
                        S[F_U2 * LANES + i],
                        S[F_U3 * LANES + i],
                        S[F_U4 * LANES + i],
                        S[F_U5 * LANES + i],
                        h,
                        inv_m,
                        J,
                        Ji,
                    )
                    nbeyond += _store_twist(S, i, r)
            last = sub == nsub - 1
            nflag = 0
            for i in range(LANES):  # the pose part; after the last substep, the test of x_{k+1}
                x0 = S[F_X0 * LANES + i]
                x1 = S[F_X1 * LANES + i]
                x2 = S[F_X2 * LANES + i]
                x3 = S[F_X3 * LANES + i]
                x4 = S[F_X4 * LANES + i]
                x5 = S[F_X5 * LANES + i]
                x6 = S[F_X6 * LANES + i]
                x7 = S[F_X7 * LANES + i]
                y = _pose_step(
                    x0,
                    x1,
                    x2,
                    x3,
                    x4,
                    x5,
                    x6,
                    x7,
                    S[F_E0 * LANES + i],
                    S[F_E1 * LANES + i],
                    S[F_E2 * LANES + i],
                    S[F_E3 * LANES + i],
                    S[F_E4 * LANES + i],
                    S[F_E5 * LANES + i],
                    S[F_E6 * LANES + i],
                    S[F_E7 * LANES + i],
                    S[F_E8 * LANES + i],
                    S[F_E9 * LANES + i],
                    S[F_E10 * LANES + i],
                    S[F_E11 * LANES + i],
                )
                beyond = S[F_FLAG * LANES + i] != 0.0
                n0 = x0 if beyond else y[0]
                n1 = x1 if beyond else y[1]
                n2 = x2 if beyond else y[2]
                n3 = x3 if beyond else y[3]
                n4 = x4 if beyond else y[4]
                n5 = x5 if beyond else y[5]
                n6 = x6 if beyond else y[6]
                n7 = x7 if beyond else y[7]
                S[F_X0 * LANES + i] = n0
                S[F_X1 * LANES + i] = n1
                S[F_X2 * LANES + i] = n2
                S[F_X3 * LANES + i] = n3
                S[F_X4 * LANES + i] = n4
                S[F_X5 * LANES + i] = n5
                S[F_X6 * LANES + i] = n6
                S[F_X7 * LANES + i] = n7
                if _FUSED or last:
                    bad, flag = _flag(
                        n0,
                        n1,
                        n2,
                        n3,
                        n4,
                        n5,
                        n6,
                        n7,
                        S[F_W1 * LANES + i],
                        S[F_W2 * LANES + i],
                        S[F_W3 * LANES + i],
                        S[F_V1 * LANES + i],
                        S[F_V2 * LANES + i],
                        S[F_V3 * LANES + i],
                        beyond,
                        rot_hi,
                        rot_lo,
                        tr_hi,
                        tr_lo,
                    )
                    S[F_LAST_BAD * LANES + i] = k + 1.0 if bad else S[F_LAST_BAD * LANES + i]
                    S[F_FLAG * LANES + i] = flag
                    nflag += 1 if flag != 0.0 else 0
            if not (_FUSED or last):
                if nbeyond:  # the exact pose step of the lanes beyond the series, before the next substep
                    for i in range(nl):
                        if S[F_FLAG * LANES + i] != 0.0:
                            _exact_pose(S, i)
                            S[F_FLAG * LANES + i] = 0.0
            elif nflag:
                _settle(S, nl, k, half_tan, angle_tol, translation_tol)
        if (k + 1) % FLUSH_EVERY == 0:
            for j in range(F_X0 * LANES, (F_V3 + 1) * LANES):  # the state fields, contiguous
                S[j] = _flush(S[j])
    _store_j(S, x, m, n_sw, first_sw, last_sw, effort, last_bad)


def block_buffers(
    nl: int, zrows: int
) -> tuple[NDArray[np.uint64], NDArray[np.uint64], NDArray[np.float64], NDArray[np.float64]]:
    """A block's arrays ``(k0s, k1s, z, S)`` with this loop's packed state ``S`` (``N_FIELDS * LANES``):
    :func:`dqhybrid.systems.compiled.common.block_buffers`."""
    return common.block_buffers(nl, zrows, N_FIELDS)


#: Every file whose code the entry points compile (with ``jit.py``): their cache-name tag.
_SOURCES = (_K, _L, _W, _SD, common, _fill_module, _counter, __file__)
_TAG = source_tag(*_SOURCES)
_ENTRIES: dict[tuple[bool, bool, bool, bool], tuple[Any, Any]] = {}


def _drive_py(
    prm,
    period,
    n,
    chunk,
    k0s,
    k1s,
    z,
    zoff,
    nz,
    x,
    m,
    n_sw,
    first_sw,
    last_sw,
    effort,
    last_bad,
    S,
    angle_tol,
    translation_tol,
):
    """Samples ``1 .. n - 1`` of a block in one call, chunk by chunk, with the counter stream's normals
    (or none, ``nz = 0``): the normals of chunk 0 (samples ``0 .. chunk - 1``) are in ``z`` from row
    ``zoff`` (its sample 0 ran on the generic loop); every later chunk's are filled here
    (:data:`~dqhybrid.streams.fill_counter`, keys ``k0s, k1s``). No return to Python between chunks:
    while a thread runs a block it needs no GIL. Arguments as :func:`_advance_py`'s."""
    first = min(chunk, n)
    if first > 1:
        _advance(
            prm,
            period,
            1,
            first - 1,
            z,
            zoff + nz,
            nz,
            x,
            m,
            n_sw,
            first_sw,
            last_sw,
            effort,
            last_bad,
            S,
            angle_tol,
            translation_tol,
        )
    for k0 in range(chunk, n, chunk):
        steps = min(chunk, n - k0)
        zo = _fill(k0s, k1s, k0 * nz, steps * nz, z) if nz else 0
        _advance(
            prm,
            period,
            k0,
            steps,
            z,
            zo,
            nz,
            x,
            m,
            n_sw,
            first_sw,
            last_sw,
            effort,
            last_bad,
            S,
            angle_tol,
            translation_tol,
        )


def entry(eta: bool, twist: bool, saturate: bool, fused: bool) -> tuple[Any, Any]:
    """The cached entry points ``(advance, drive)`` of the loop (:func:`_advance_py`, :func:`_drive_py`)
    for a measurement shape (noise on ``eta``, on the twist), with or without saturation, fused (one
    CF4 substep) or one pass per substep (memoised; numba compiles each, or loads it from its disk
    cache, on its first call)."""
    key = (bool(eta), bool(twist), bool(saturate), bool(fused))
    if key not in _ENTRIES:
        g = dict(_advance_py.__globals__, _ETA=key[0], _TWIST=key[1], _SATURATE=key[2], _FUSED=key[3])
        tag = "".join("1" if b else "0" for b in key)
        advance = cached_entry(_advance_py, _TAG, g, FASTMATH, "_advance_dyn_" + tag)
        g = dict(_drive_py.__globals__, _advance=advance, _fill=fill_counter)
        drive = cached_entry(_drive_py, _TAG, g, False, "_drive_dyn_" + tag)
        _ENTRIES[key] = (advance, drive)
    return _ENTRIES[key]
