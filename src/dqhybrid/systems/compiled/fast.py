# mypy: allow-untyped-defs, check-untyped-defs=False
r"""The fast compiled loop: hybrid or continuous twist under eta-Gaussian noise, 128 lanes vectorised (numba).

The common case, after step 0: the hybrid (or continuous) law, whose twist
lies along the state's own vector parts, under eta-Gaussian noise.
:data:`~dqhybrid.systems.compiled.common.LANES` lanes are packed in one array
``S`` of :data:`N_FIELDS` fields (field ``F`` of lane ``i`` at
``S[F * LANES + i]``, the ``F_*`` offsets below) and advanced by one
branch-free vectorised pass per step. The offsets are module-level integers,
which numba freezes as compile-time constants: the generated code is the same
as with literal offsets (the assembly was compared).

It is compiled with ``fastmath={"contract"}`` (fused multiply-adds only,
IEEE semantics otherwise; the shared laws are compiled a second time with
that flag for it, :data:`~dqhybrid.systems.compiled.common.JF`) and with
LLVM's ``"prefer-vector-width"="512"`` (:func:`dqhybrid.jit.prefer_wide_vectors`),
so it differs from the numpy path by round-off only, while every trial of a
run still takes the same compiled code whatever the threads, blocks or
chunks: results stay bit-identical across them. Measured on a 2-core AVX-512
Xeon (headline of ``dqhybrid bench``): FMA contraction ~-25 % time of the
physics, removing redundant work (V kept from the previous step, translation
test from ``|d|^2`` with an exact scalar re-test near the threshold, the T/2
factor folded into the gains, flush every 16 steps) ~-12 %, 512-bit vectors
~-35 %, the step written out for a twist along the state's own vector parts
(:func:`~dqhybrid.algebra._kernels.dq_step_along_parts`) ~-27 %, and reading
a full block's normals in place rather than copying them every chunk ~-10 %
of the whole loop.

There is one entry point per exp series (:data:`fast_short_entry`,
:data:`fast_long_entry`, :func:`_fast_variant`), so a cold run compiles only
the one it uses. See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as _K
from dqhybrid.jit import cached_entry, prefer_wide_vectors, source_tag
from dqhybrid.systems.compiled import common
from dqhybrid.systems.compiled.common import (
    FASTMATH,
    FLUSH_EVERY,
    JF,
    LANES,
    SHARED_MODULES,
    V_INCREASE_TOL,
    _flush,
    _is_bad,
    _lyapunov,
    _lyapunov_dd,
    _sq3,
)

__all__ = ["fast_short_entry", "fast_long_entry", "block_buffers", "N_FIELDS"]

# Fields of the packed state S: field F of lane i is S[F * LANES + i].
F_X0 = 0  # the pose error x0..x7 (contiguous: F_X0 + c is component c)
F_X1 = 1
F_X2 = 2
F_X3 = 3
F_X4 = 4
F_X5 = 5
F_X6 = 6
F_X7 = 7
F_M = 8  # memory m
F_N_SW = 9  # number of switches (an exact float64 integer)
F_FIRST_SW = 10  # time of the first switch (NaN: none yet)
F_LAST_SW = 11  # time of the last switch
F_EFFORT = 12  # int |w| dt
F_ROT = 13  # int |w_r| dt
F_LAST_BAD = 14  # last sample not within tolerance
F_V_INC = 15  # number of V increases
F_UNSURE = 16  # 1: the convergence test of this step is left to the exact scalar test
F_V = 17  # V(x_k, m_k), kept from the previous step
F_MU2 = 18  # |mu|^2 of x_k, kept from the previous step
F_MUD2 = 19  # |mu'|^2 of x_k, kept from the previous step
#: Fields of the packed state.
N_FIELDS = 20

_hysteresis_update_f = JF["hysteresis_update"]
_hybrid_twist_gains_f = JF["hybrid_twist_gains"]
_dq_step_along_parts_f = JF["dq_step_along_parts"]


def _advance_fast_py(
    prm,
    std,
    period,
    k0,
    nsteps,
    z,
    zoff,
    nz,
    x,
    m,
    n_sw,
    first_sw,
    last_sw,
    effort,
    rot,
    last_bad,
    v_inc,
    S,
    angle_tol,
    translation_tol,
):
    """The general path specialised to the hybrid twist, eta-Gaussian noise and ``k0 >= 1``.

    Same laws as :func:`~dqhybrid.systems.compiled.generic._advance_py` (laws
    0 and 2; law 2 is law 0 with ``delta = inf``), written as one branch- and
    call-free loop over
    :data:`LANES` lanes per step, which LLVM vectorises (FMA contraction,
    512-bit vectors: see the module docstring). The exponent ``T/2 w`` is
    :func:`~dqhybrid.control._laws.hybrid_twist_gains` with the gains scaled by ``T/2`` (and
    ``T |w| = 2 |T/2 w|``): ``al mu + e ga mu'`` with ``mu``, ``mu'`` the
    vector parts of the true state (the noise is on ``eta`` only), so the
    step ``dq_renormalize(x exp(T/2 w))`` is
    :func:`~dqhybrid.algebra._kernels.dq_step_along_parts` (equal up to
    round-off, ~30 % fewer operations) with the angle functions
    ``_series_fast``: :func:`~dqhybrid.algebra._kernels.exp_series` (entry point :data:`fast_long_entry`) or
    :func:`~dqhybrid.algebra._kernels.exp_series_short` (:data:`fast_short_entry`) (valid because the
    caller checked ``(T/2 k1)^2 |mu|^2 <= _EXP_FAST_BOUND``,
    ``EXP_SERIES_BOUND`` or ``EXP_SHORT_BOUND``; verified here, the count of
    violations is returned). Selects replace
    the ``if``s, counters are exact float64 integers, reductions are integer
    (a float reduction would need reassociation). ``V(x_k)`` (the *after*
    value of the previous step, same memory when it is used), ``|mu|^2`` and
    ``|mu'|^2`` are kept from the previous step in the packed state ``S``
    (fields ``F_*``), which the caller keeps for the whole run and which is
    set up at ``k0 = 1`` only: no chunk boundary recomputes them, so results stay
    bit-identical across chunkings. The convergence test is done on the
    *new* state ``x_{k+1}`` (the caller checks ``x_1``) with squared
    comparisons against thresholds computed once, the translation as
    ``4 |d|^2`` (``= |2 d r*|^2`` for a unit ``x``); decisions within a
    relative 1e-9 of a threshold are deferred to the exact scalar
    :func:`_is_bad`. Subnormals are flushed after steps ``k`` with
    ``(k + 1) % FLUSH_EVERY == 0``.
    """
    prefer_wide_vectors()
    nl = x.shape[1]
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    start = k0 == 1  # the run's first fast step (step 0 is the general path's)
    if start:
        S[:] = 0.0
        S[F_M * LANES : (F_M + 1) * LANES] = 1.0
        for i in range(LANES):
            S[F_X0 * LANES + i] = 1.0  # padding lanes: identity pose
    for i in range(nl):
        for c in range(8):
            S[(F_X0 + c) * LANES + i] = x[c, i]
        S[F_M * LANES + i] = m[i]
        S[F_N_SW * LANES + i] = n_sw[i]
        S[F_FIRST_SW * LANES + i] = first_sw[i]
        S[F_LAST_SW * LANES + i] = last_sw[i]
        S[F_EFFORT * LANES + i] = effort[i]
        S[F_ROT * LANES + i] = rot[i]
        S[F_LAST_BAD * LANES + i] = last_bad[i]
        S[F_V_INC * LANES + i] = v_inc[i]
    if start:  # later chunks find them in S, left there by the previous chunk
        for i in range(LANES):  # V of x_1 under m_1: the "before" of the first step; |mu|^2, |mu'|^2
            S[F_V * LANES + i] = _lyapunov(
                S[F_X0 * LANES + i],
                S[F_X4 * LANES + i],
                S[F_X5 * LANES + i],
                S[F_X6 * LANES + i],
                S[F_X7 * LANES + i],
                S[F_M * LANES + i],
            )
            S[F_MU2 * LANES + i] = _sq3(S[F_X1 * LANES + i], S[F_X2 * LANES + i], S[F_X3 * LANES + i])
            S[F_MUD2 * LANES + i] = _sq3(S[F_X5 * LANES + i], S[F_X6 * LANES + i], S[F_X7 * LANES + i])
    if nl == LANES:  # z (rows, LANES) C-contiguous is already the packed layout
        zf = z.reshape(z.size)
    else:
        zf = np.empty(nsteps * nz * LANES)
        for kk in range(nsteps):
            for i in range(nl):
                zf[kk * nz * LANES + i] = z[zoff + kk * nz, i]
            for i in range(nl, LANES):  # padding lanes: no noise
                zf[kk * nz * LANES + i] = 0.0
        zoff = 0
    hp = 0.5 * period
    # hybrid_twist with the gains scaled by T/2 gives the exponent T/2 w directly.
    hk1 = hp * prm[0]
    hk2 = hp * prm[1]
    delta = prm[2]
    hk1sq = hk1 * hk1  # = al^2 exactly (al = -hk1 m, m = +-1)
    # rotation: bad when |mu| > |eta| tan(tol/2) (never for tol >= pi: rot_hi = rot_lo = inf, and
    # 0 * inf = NaN compares false); translation: 4 |d|^2 > tol^2 (dd > tol^2/4, exactly)
    rot_hi = (half_tan * (1.0 + 1e-9)) ** 2
    rot_lo = (half_tan * (1.0 - 1e-9)) ** 2
    tt2 = translation_tol * translation_tol
    tr_hi = (tt2 * (1.0 + 1e-9) + 1e-300) * 0.25
    tr_lo = tt2 * (1.0 - 1e-9) * 0.25
    oob = 0
    for kk in range(nsteps):
        k = k0 + kk
        tk = period * k
        zb = (zoff + kk * nz) * LANES
        zk = zf[zb : zb + LANES]  # a view: its index i >= 0 needs no wraparound (no gather)
        namb = 0
        for i in range(LANES):
            x0 = S[F_X0 * LANES + i]
            x1 = S[F_X1 * LANES + i]
            x2 = S[F_X2 * LANES + i]
            x3 = S[F_X3 * LANES + i]
            x4 = S[F_X4 * LANES + i]
            x5 = S[F_X5 * LANES + i]
            x6 = S[F_X6 * LANES + i]
            x7 = S[F_X7 * LANES + i]
            q = S[F_MU2 * LANES + i]
            ww = S[F_MUD2 * LANES + i]  # |mu|^2, |mu'|^2, kept from the previous step
            y0 = x0 + std * zk[i]
            mo = S[F_M * LANES + i]
            mn = _hysteresis_update_f(y0, mo, delta)
            al, ga = _hybrid_twist_gains_f(y0, mn, hk1, hk2)
            sw = mn != mo
            S[F_N_SW * LANES + i] += 1.0 if sw else 0.0
            f = S[F_FIRST_SW * LANES + i]
            S[F_FIRST_SW * LANES + i] = tk if (sw & (f != f)) else f
            S[F_LAST_SW * LANES + i] = tk if sw else S[F_LAST_SW * LANES + i]
            S[F_M * LANES + i] = mn
            # T/2 w = al mu + e ga mu' (mu, mu' those of x: the noise is on eta only);
            # T |w| = 2 |T/2 w|
            ar = hk1sq * q
            S[F_EFFORT * LANES + i] += 2.0 * math.sqrt(ar + ga * ga * ww)
            S[F_ROT * LANES + i] += 2.0 * math.sqrt(ar)
            oob += 1 if ar > _EXP_FAST_BOUND else 0
            sinc, c2, cphi = _series_fast(ar)
            x0, x1, x2, x3, x4, x5, x6, x7 = _dq_step_along_parts_f(
                x0, x1, x2, x3, x4, x5, x6, x7, q, al, ga, sinc, c2, cphi
            )
            S[F_X0 * LANES + i] = x0
            S[F_X1 * LANES + i] = x1
            S[F_X2 * LANES + i] = x2
            S[F_X3 * LANES + i] = x3
            S[F_X4 * LANES + i] = x4
            S[F_X5 * LANES + i] = x5
            S[F_X6 * LANES + i] = x6
            S[F_X7 * LANES + i] = x7
            q = _sq3(x1, x2, x3)
            ww = _sq3(x5, x6, x7)
            S[F_MU2 * LANES + i] = q
            S[F_MUD2 * LANES + i] = ww
            dd = x4 * x4 + ww
            # V before the step is V(x_k, m_k), kept from the previous step;
            # it is only used when m_{k+1} = m_k.
            v_before = S[F_V * LANES + i]
            v_after = _lyapunov_dd(x0, dd, mn)
            S[F_V * LANES + i] = v_after
            S[F_V_INC * LANES + i] += 1.0 if ((mn == mo) & (v_after - v_before > V_INCREASE_TOL)) else 0.0
            # Squared comparisons (no square roots), translation from |d|^2 =
            # |d r*|^2 (exact for a unit x; x is unit to round-off): a decision
            # that rounding could flip lies inside the relative band of width
            # 1e-9 and is settled exactly by the scalar pass below.
            e2 = x0 * x0
            sure = (q > e2 * rot_hi) | (dd > tr_hi)
            unsure = (~sure) & ((q >= e2 * rot_lo) | (dd >= tr_lo))
            S[F_LAST_BAD * LANES + i] = k + 1.0 if sure else S[F_LAST_BAD * LANES + i]
            S[F_UNSURE * LANES + i] = 1.0 if unsure else 0.0
            namb += 1 if unsure else 0
        if namb:
            for i in range(nl):
                if S[F_UNSURE * LANES + i] != 0.0 and _is_bad(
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
        if (k + 1) % FLUSH_EVERY == 0:
            for j in range(F_X0 * LANES, (F_X7 + 1) * LANES):  # the pose fields, contiguous
                S[j] = _flush(S[j])
    for i in range(nl):
        for c in range(8):
            x[c, i] = S[(F_X0 + c) * LANES + i]
        m[i] = S[F_M * LANES + i]
        n_sw[i] = np.int64(S[F_N_SW * LANES + i])
        first_sw[i] = S[F_FIRST_SW * LANES + i]
        last_sw[i] = S[F_LAST_SW * LANES + i]
        effort[i] = S[F_EFFORT * LANES + i]
        rot[i] = S[F_ROT * LANES + i]
        last_bad[i] = np.int64(S[F_LAST_BAD * LANES + i])
        v_inc[i] = np.int64(S[F_V_INC * LANES + i])
    return oob


def block_buffers(
    nl: int, zrows: int
) -> tuple[NDArray[np.uint64], NDArray[np.uint64], NDArray[np.float64], NDArray[np.float64]]:
    """A block's arrays ``(k0s, k1s, z, S)`` with this loop's packed state ``S`` (``N_FIELDS * LANES``):
    :func:`dqhybrid.systems.compiled.common.block_buffers`."""
    return common.block_buffers(nl, zrows, N_FIELDS)


#: Every file whose code the fast entry points compile (with ``jit.py``): their cache-name tag.
_SOURCES = (*SHARED_MODULES, common, __file__)
_TAG = source_tag(*_SOURCES)


def _fast_variant(series_fn: Callable[..., Any], bound: float, name: str) -> Any:
    """The cached entry point of the fast loop with ``series_fn`` as its angle functions and ``bound`` as their bound."""
    g = dict(_advance_fast_py.__globals__, _series_fast=series_fn, _EXP_FAST_BOUND=bound)
    return cached_entry(_advance_fast_py, _TAG, g, FASTMATH, name)


#: Entry points of the fast loop with :func:`~dqhybrid.algebra._kernels.exp_series_short`
#: (``(T/2 k1)^2 <= EXP_SHORT_BOUND``) and with :func:`~dqhybrid.algebra._kernels.exp_series`.
fast_short_entry = _fast_variant(JF["exp_series_short"], _K.EXP_SHORT_BOUND, "_advance_fast_short")
fast_long_entry = _fast_variant(JF["exp_series"], _K.EXP_SERIES_BOUND, "_advance_fast_long")
