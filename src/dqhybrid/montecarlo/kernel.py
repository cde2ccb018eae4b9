r"""Compiled (numba) batch kernel of the sampled-data rigid-body loop.

The kernel runs exactly the loop of
:func:`dqhybrid.hybrid.sampled.simulate_sampled_batch` (the numpy reference
path), compiled with ``numba.njit(cache=True)``:

* **One definition of each law.** The per-component functions of
  :mod:`dqhybrid.control._laws` and :mod:`dqhybrid.algebra._kernels` are
  compiled *as they are* (the same code objects). They are written with
  ``np.where`` / ``np.sqrt`` / ..., which numba compiles on scalars as 0-d
  array allocations; :func:`_compile_shared` therefore rebinds the name ``np``
  of those code objects to a small module of scalar numba functions
  (``where(c, a, b) = a if c else b``, ``sqrt = math.sqrt``, ...). The
  arithmetic is the code the numpy path runs, so the two paths agree to
  round-off (a test checks ``<= 1e-12``).
* **Noise per trial.** Trial ``i`` draws its standard normals from
  :func:`dqhybrid.hybrid.sampled.trial_rng` ``(seed, i)`` in time order, the very
  stream of the numpy path. The draws are made by numpy in chunks of steps
  (numpy's fills release the GIL) and handed to the kernel, so a trial's
  result depends only on ``(seed, trial id)``: bit-identical for any thread
  count, block size or worker.
* **Lanes.** Trials are processed in blocks of ``block`` lanes, component-major
  ``(8, block)`` state, with the time loop outside the lane loops; blocks run
  on ``threads`` Python threads calling the ``nogil`` kernel.
* **Streaming metrics** (the fields of
  :class:`~dqhybrid.hybrid.sampled.SampledSummary` plus ``v_increases``):
  memory is ``O(N + threads x block x chunk_steps)``, never ``O(N x steps)``.
* **Subnormals** are flushed to zero (components below
  :data:`SUBNORMAL_FLUSH` in magnitude) after every step of the general
  loop, every :data:`FLUSH_EVERY` steps of the fast loop (a schedule of the
  absolute step index, so independent of chunks) and at the end of a run:
  converged states would otherwise decay into denormals and every step would
  run ~50x slower. The flush changes a state by at most 1e-200 absolute.
* **Fast loop** (hybrid/continuous twist, eta-Gaussian noise, the common
  case; :func:`_advance_fast_py`): 128 lanes packed in one array, one
  branch-free vectorised pass per step. It is compiled with
  ``fastmath={"contract"}`` (fused multiply-adds only, IEEE semantics
  otherwise; the shared laws are compiled a second time with that flag for
  it) and with LLVM's ``"prefer-vector-width"="512"``
  (:func:`_prefer_wide_vectors`), so it differs from the numpy path by
  round-off only, while every trial of a run still takes the same compiled
  code whatever the threads, blocks or chunks: results stay bit-identical
  across them. Measured on a 2-core AVX-512 Xeon (headline of
  ``dqhybrid bench``): FMA contraction ~-25 % time of the physics,
  removing redundant work (V kept from the previous step, translation
  test from ``|d|^2`` with an exact scalar re-test near the threshold, the
  T/2 factor folded into the gains, flush every 16 steps) ~-12 %, 512-bit
  vectors ~-35 %, the step written out for a twist along the state's own
  vector parts (:func:`~dqhybrid.algebra._kernels.dq_step_along_parts`)
  ~-27 %, and reading a full block's normals in place rather than copying
  them every chunk ~-10 % of the whole loop.

Numba's on-disk cache does not notice edits of called functions in other
files, so the compiled entry points carry a hash of the sources of
``_laws.py`` and ``_kernels.py`` in their cache name. The PCG64 path calls
one entry point per loop (general, fast with each series) from Python, so a
cold run compiles only the loops it uses (~7 s for the common case instead
of ~12.5 s for all); the counter path is one entry point that holds them all
(~18 s cold, once).

See ``docs/conventions.md``.
"""

from __future__ import annotations

import builtins
import concurrent.futures
import hashlib
import inspect
import math
import os
import types
from dataclasses import dataclass

import numba
import numba.extending
import numpy as np

from dqhybrid.algebra import _kernels as _K
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.control import _laws as _L
from dqhybrid.control import noise as _noise
from dqhybrid.hybrid import counter_rng as _crng
from dqhybrid.hybrid.sampled import SampledSummary, _check_noise_source, check_period_horizon, trial_rng

__all__ = ["run_batch", "KernelSummary", "measurement_code", "KERNEL_MEASUREMENTS", "SUBNORMAL_FLUSH", "warmup"]

#: Components smaller than this in magnitude are set to 0 after each step.
SUBNORMAL_FLUSH = 1e-200

#: V increases smaller than this are round-off, not counted.
V_INCREASE_TOL = 1e-12

# Measurement-model codes of the kernel.
MEAS_NONE = 0
MEAS_ETA_GAUSSIAN = 1
MEAS_ETA_GAUSSIAN_RENORM = 2
MEAS_MANIFOLD = 3
MEAS_NORMALIZED_RANDOM = 4
MEAS_OU_ETA = 5
MEAS_ADVERSARIAL = 6


# ---------------------------------------------------------------------------
# Compiling the shared per-component functions
# ---------------------------------------------------------------------------


def _where(c, a, b):
    return a if c else b


def _make_scalar_np():
    """A stand-in for ``numpy`` inside the shared kernels: scalar numba functions."""
    mod = types.ModuleType("dqhybrid_scalar_np")
    mod.where = numba.njit(inline="always")(_where)
    mod.sqrt = math.sqrt
    mod.sin = math.sin
    mod.cos = math.cos
    mod.arctan2 = math.atan2
    mod.abs = abs
    return mod


_SHARED_MODULES = (_K, _L)


def _source_hash():
    h = hashlib.sha256()
    for mod in _SHARED_MODULES + (_crng,):
        h.update(inspect.getsource(mod).encode())
    with open(__file__, "rb") as f:
        h.update(f.read())
    return h.hexdigest()[:12]


def _compile_shared(fastmath=False):
    """``numba.njit`` of every function of ``_kernels`` and ``_laws`` (same code objects).

    ``fastmath`` is passed to ``numba.njit`` (the fast loop uses
    ``{"contract"}``: fused multiply-adds, IEEE semantics otherwise).
    """
    g = {"np": _make_scalar_np(), "__builtins__": builtins}
    jitted = {}
    for mod in _SHARED_MODULES:
        for name, value in vars(mod).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                g[name] = value
    for mod in _SHARED_MODULES:
        for name, fn in vars(mod).items():
            if isinstance(fn, types.FunctionType) and fn.__module__ == mod.__name__:
                clone = types.FunctionType(fn.__code__, g, name, fn.__defaults__, fn.__closure__)
                clone.__qualname__ = fn.__qualname__
                jitted[name] = numba.njit(clone, fastmath=fastmath)
    g.update(jitted)
    return jitted


_J = _compile_shared()
_qmul = _J["qmul"]
_dqmul = _J["dqmul"]
_dq_exp_pure = _J["dq_exp_pure"]
_dq_renormalize = _J["dq_renormalize"]
_sgn_bar = _J["sgn_bar"]
_hysteresis_update = _J["hysteresis_update"]
_branch_update = _J["branch_update"]
_hybrid_twist = _J["hybrid_twist"]
_attitude_twist = _J["attitude_twist"]
_discontinuous_twist = _J["discontinuous_twist"]
_log_twist = _J["log_twist"]
#: Fast-loop versions: the same code objects compiled with FMA contraction.
_FASTMATH = {"contract"}
_JF = _compile_shared(_FASTMATH)
_hysteresis_update_f = _JF["hysteresis_update"]
_hybrid_twist_gains_f = _JF["hybrid_twist_gains"]
_dq_step_along_parts_f = _JF["dq_step_along_parts"]


@numba.extending.intrinsic
def _prefer_wide_vectors(typingctx):
    """Let LLVM vectorise the calling function with 512-bit registers where the CPU has them.

    Adds the LLVM function attribute ``"prefer-vector-width"="512"``: on
    AVX-512 CPUs LLVM otherwise keeps to 256 bits (a tuning choice against
    the clock throttling of early AVX-512 parts), and the fast loop runs ~1.5x
    slower. Performance only: the lanes are independent and no float
    reduction is vectorised, so the results are the same bit for bit
    (llvmlite's attribute set only knows a fixed list of names, hence the
    ``set.add``).
    """
    def codegen(context, builder, signature, args):
        try:
            set.add(builder.function.attributes, '"prefer-vector-width"="512"')
        except TypeError:  # pragma: no cover - a future llvmlite without a set of attributes: 256 bits
            pass
        return context.get_dummy_value()

    return numba.types.none(), codegen


@numba.njit(inline="always")
def _normalize(x0, x1, x2, x3, x4, x5, x6, x7):
    # Same formula as dqhybrid.algebra.normalize (no per-component version exists there).
    n0 = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3)
    n1 = (x0 * x4 + x1 * x5 + x2 * x6 + x3 * x7) / n0
    c = n1 / (n0 * n0)
    return (x0 / n0, x1 / n0, x2 / n0, x3 / n0, x4 / n0 - x0 * c, x5 / n0 - x1 * c,
            x6 / n0 - x2 * c, x7 / n0 - x3 * c)


@numba.njit(inline="always")
def _sq3(a, b, c):
    return a * a + b * b + c * c


@numba.njit(inline="always")
def _flush(v):
    return v if abs(v) >= SUBNORMAL_FLUSH else 0.0


@numba.njit(inline="always")
def _lyapunov_dd(x0, dd, h):
    # V = 2 (1 - h eta) + |d|^2 from dd = |d|^2 = eta'^2 + |mu'|^2
    return 2.0 * (1.0 - h * x0) + dd


@numba.njit(inline="always")
def _lyapunov(x0, x4, x5, x6, x7, h):
    return _lyapunov_dd(x0, x4 * x4 + x5 * x5 + x6 * x6 + x7 * x7, h)


@numba.njit(inline="always")
def _is_bad(x0, x1, x2, x3, x4, x5, x6, x7, half_tan, angle_tol, translation_tol):
    # Same tests as sampled._rotation_angle_error / _translation_error; the
    # atan2 is only evaluated near the threshold (m vs |eta| tan(tol/2)).
    m = math.sqrt(x1 * x1 + x2 * x2 + x3 * x3)
    ae = abs(x0)
    thr = ae * half_tan
    if m > thr * (1.0 + 1e-9) + 1e-300:
        bad = True
    elif m < thr * (1.0 - 1e-9):
        bad = False
    else:
        bad = 2.0 * math.atan2(m, ae) > angle_tol
    # p = d r*  (translation error = 2 |vec p|)
    p0, p1, p2, p3 = _qmul(x4, x5, x6, x7, x0, -x1, -x2, -x3)
    return bad or (2.0 * math.sqrt(p1 * p1 + p2 * p2 + p3 * p3) > translation_tol)


def _advance_py(law, meas, prm, mprm, period, k0, nsteps, z, zoff, nz, x, m, ms, h0,
                n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, y,
                angle_tol, translation_tol):
    """Advance a block of lanes by ``nsteps`` samples starting at sample ``k0`` (general path).

    x (8, L) true errors, m (L,) memories, ms (L,) measurement state, h0 (L,)
    initial memory or NaN, z (rows, L) standard normals, normal ``c`` of step
    ``kk`` in row ``zoff + kk nz + c``; y (8, L) scratch. prm: law gains;
    mprm: measurement parameters. Metrics updated in place. The state of
    sample ``k`` is checked for convergence at the start of step ``k``.
    """
    nl = x.shape[1]
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    hp = 0.5 * period
    for kk in range(nsteps):
        k = k0 + kk
        tk = period * k
        # 1. measurement y_k of x_k (and convergence bookkeeping at x_k)
        for i in range(nl):
            if _is_bad(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i],
                       half_tan, angle_tol, translation_tol):
                last_bad[i] = k
        if meas == MEAS_NONE or meas == MEAS_ADVERSARIAL:
            for i in range(nl):
                for c in range(8):
                    y[c, i] = x[c, i]
                if meas == MEAS_ADVERSARIAL:
                    y[0, i] = y[0, i] - mprm[0] * (1.0 if y[0, i] >= 0.0 else -1.0)
        elif meas == MEAS_ETA_GAUSSIAN or meas == MEAS_OU_ETA:
            if meas == MEAS_OU_ETA:
                a = math.exp(-period / mprm[1])
                s = mprm[0] * math.sqrt(1.0 - a * a)
            for i in range(nl):
                for c in range(1, 8):
                    y[c, i] = x[c, i]
                if meas == MEAS_OU_ETA:
                    ms[i] = a * ms[i] + s * z[zoff + kk * nz + 0, i]
                    y[0, i] = x[0, i] + ms[i]
                else:
                    y[0, i] = x[0, i] + mprm[0] * z[zoff + kk * nz + 0, i]
        elif meas == MEAS_ETA_GAUSSIAN_RENORM:
            for i in range(nl):
                r = _normalize(x[0, i] + mprm[0] * z[zoff + kk * nz + 0, i], x[1, i], x[2, i], x[3, i],
                               x[4, i], x[5, i], x[6, i], x[7, i])
                for c in range(8):
                    y[c, i] = r[c]
        elif meas == MEAS_MANIFOLD:
            sr = 0.5 * mprm[0]
            st = 0.5 * mprm[1]
            for i in range(nl):
                e = _dq_exp_pure(z[zoff + kk * nz + 0, i] * sr, z[zoff + kk * nz + 1, i] * sr, z[zoff + kk * nz + 2, i] * sr,
                                 z[zoff + kk * nz + 3, i] * st, z[zoff + kk * nz + 4, i] * st, z[zoff + kk * nz + 5, i] * st)
                r = _dqmul(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i],
                           e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7])
                for c in range(8):
                    y[c, i] = r[c]
        else:  # MEAS_NORMALIZED_RANDOM
            mag = mprm[0]
            for i in range(nl):
                zn = 0.0
                for c in range(8):
                    zn += z[zoff + kk * nz + c, i] * z[zoff + kk * nz + c, i]
                zn = math.sqrt(zn)
                r = _normalize(x[0, i] + mag * (z[zoff + kk * nz + 0, i] / zn), x[1, i] + mag * (z[zoff + kk * nz + 1, i] / zn),
                               x[2, i] + mag * (z[zoff + kk * nz + 2, i] / zn), x[3, i] + mag * (z[zoff + kk * nz + 3, i] / zn),
                               x[4, i] + mag * (z[zoff + kk * nz + 4, i] / zn), x[5, i] + mag * (z[zoff + kk * nz + 5, i] / zn),
                               x[6, i] + mag * (z[zoff + kk * nz + 6, i] / zn), x[7, i] + mag * (z[zoff + kk * nz + 7, i] / zn))
                for c in range(8):
                    y[c, i] = r[c]
        # 2. memory update, twist, exact step, metrics
        for i in range(nl):
            y0 = y[0, i]
            mo = m[i]
            if k == 0:
                if law == 0 or law == 4:
                    mo = h0[i] if h0[i] == h0[i] else _sgn_bar(y0)
                elif law == 1:
                    mo = _branch_update(y0)
                else:
                    mo = 1.0
            if law == 0 or law == 4:
                mn = _hysteresis_update(y0, mo, prm[2])
            elif law == 1:
                mn = _branch_update(y0)
            else:
                mn = mo
            if law == 0:
                w = _hybrid_twist(y0, y[1, i], y[2, i], y[3, i], y[4, i], y[5, i], y[6, i], y[7, i],
                                  mn, prm[0], prm[1])
            elif law == 2:
                w = _hybrid_twist(y0, y[1, i], y[2, i], y[3, i], y[4, i], y[5, i], y[6, i], y[7, i],
                                  1.0, prm[0], prm[1])
            elif law == 4:
                w = _attitude_twist(y0, y[1, i], y[2, i], y[3, i], y[4, i], y[5, i], y[6, i], y[7, i],
                                    mn, prm[0])
            elif law == 1:
                w = _discontinuous_twist(y0, y[1, i], y[2, i], y[3, i], y[4, i], y[5, i], y[6, i],
                                         y[7, i], mn, prm[0])
            else:
                u = _normalize(y0, y[1, i], y[2, i], y[3, i], y[4, i], y[5, i], y[6, i], y[7, i])
                w = _log_twist(u[0], u[1], u[2], u[3], u[4], u[5], u[6], u[7], prm[0])
            if mn != mo:
                n_sw[i] += 1
                if first_sw[i] != first_sw[i]:
                    first_sw[i] = tk
                last_sw[i] = tk
            m[i] = mn
            wr = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
            effort[i] += period * math.sqrt(wr + w[3] * w[3] + w[4] * w[4] + w[5] * w[5])
            rot[i] += period * math.sqrt(wr)
            v_before = _lyapunov(x[0, i], x[4, i], x[5, i], x[6, i], x[7, i], mn)
            e = _dq_exp_pure(hp * w[0], hp * w[1], hp * w[2], hp * w[3], hp * w[4], hp * w[5])
            r = _dqmul(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i],
                       e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7])
            r = _dq_renormalize(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7])
            for c in range(8):
                x[c, i] = _flush(r[c])
            v_after = _lyapunov(x[0, i], x[4, i], x[5, i], x[6, i], x[7, i], mn)
            if mn == mo and v_after - v_before > V_INCREASE_TOL:
                v_inc[i] += 1


#: Lanes of the fast loop: a compile-time constant, so that LLVM sees the
#: fields of the packed state ``S[f * LANES + i]`` as provably disjoint and
#: vectorises without runtime alias checks (with one array per field it gives
#: up: too many checks). Blocks with fewer lanes are padded.
LANES = 128
_NF = 20  # x0..x7, m, n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, unsure, V, |mu|^2, |mu'|^2

# Loop choices of _step_span_py: general, fast with exp_series, fast with exp_series_short.
FAST_NONE = 0
FAST_LONG = 1
FAST_SHORT = 2

#: The fast loop flushes subnormals after the steps ``k`` with ``(k + 1) % FLUSH_EVERY == 0``
#: (a schedule of the absolute step, so independent of chunks).
FLUSH_EVERY = 16


def _advance_fast_py(prm, std, period, k0, nsteps, z, zoff, nz, x, m, n_sw, first_sw, last_sw, effort, rot,
                     last_bad, v_inc, S, angle_tol, translation_tol):
    """The general path specialised to the hybrid twist, eta-Gaussian noise and ``k0 >= 1``.

    Same laws as :func:`_advance_py` (laws 0 and 2; law 2 is law 0 with
    ``delta = inf``), written as one branch- and call-free loop over
    :data:`LANES` lanes per step, which LLVM vectorises (FMA contraction,
    512-bit vectors: see the module docstring). The exponent ``T/2 w`` is
    :func:`hybrid_twist_gains` with the gains scaled by ``T/2`` (and
    ``T |w| = 2 |T/2 w|``): ``al mu + e ga mu'`` with ``mu``, ``mu'`` the
    vector parts of the true state (the noise is on ``eta`` only), so the
    step ``dq_renormalize(x exp(T/2 w))`` is
    :func:`~dqhybrid.algebra._kernels.dq_step_along_parts` (equal up to
    round-off, ~30 % fewer operations) with the angle functions
    ``_series_fast``: :func:`exp_series` or, in the variant
    ``_advance_fast_short``, :func:`exp_series_short` (valid because the
    caller checked ``(T/2 k1)^2 |mu|^2 <= _EXP_FAST_BOUND``,
    ``EXP_SERIES_BOUND`` or ``EXP_SHORT_BOUND``; verified here, the count of
    violations is returned). Selects replace
    the ``if``s, counters are exact float64 integers, reductions are integer
    (a float reduction would need reassociation). ``V(x_k)`` (the *after*
    value of the previous step, same memory when it is used), ``|mu|^2`` and
    ``|mu'|^2`` are kept from the previous step in the packed state ``S``,
    which the caller keeps for the whole run and which is set up at
    ``k0 = 1`` only: no chunk boundary recomputes them, so results stay
    bit-identical across chunkings. The convergence test is done on the
    *new* state ``x_{k+1}`` (the caller checks ``x_1``) with squared
    comparisons against thresholds computed once, the translation as
    ``4 |d|^2`` (``= |2 d r*|^2`` for a unit ``x``); decisions within a
    relative 1e-9 of a threshold are deferred to the exact scalar
    :func:`_is_bad`. Subnormals are flushed after steps ``k`` with
    ``(k + 1) % FLUSH_EVERY == 0``.
    """
    _prefer_wide_vectors()
    nl = x.shape[1]
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    start = k0 == 1  # the run's first fast step (step 0 is the general path's)
    if start:
        S[:] = 0.0
        S[8 * LANES:9 * LANES] = 1.0
        for i in range(LANES):
            S[i] = 1.0  # padding lanes: identity pose
    for i in range(nl):
        for c in range(8):
            S[c * LANES + i] = x[c, i]
        S[8 * LANES + i] = m[i]
        S[9 * LANES + i] = n_sw[i]
        S[10 * LANES + i] = first_sw[i]
        S[11 * LANES + i] = last_sw[i]
        S[12 * LANES + i] = effort[i]
        S[13 * LANES + i] = rot[i]
        S[14 * LANES + i] = last_bad[i]
        S[15 * LANES + i] = v_inc[i]
    if start:  # later chunks find them in S, left there by the previous chunk
        for i in range(LANES):  # V of x_1 under m_1: the "before" of the first step; |mu|^2, |mu'|^2
            S[17 * LANES + i] = _lyapunov(S[i], S[4 * LANES + i], S[5 * LANES + i], S[6 * LANES + i],
                                          S[7 * LANES + i], S[8 * LANES + i])
            S[18 * LANES + i] = _sq3(S[LANES + i], S[2 * LANES + i], S[3 * LANES + i])
            S[19 * LANES + i] = _sq3(S[5 * LANES + i], S[6 * LANES + i], S[7 * LANES + i])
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
    hk1 = hp * prm[0]; hk2 = hp * prm[1]; delta = prm[2]
    hk1sq = hk1 * hk1  # = al^2 exactly (al = -hk1 m, m = +-1)
    # rotation: bad when |mu| > |eta| tan(tol/2); translation: 4 |d|^2 > tol^2 (dd > tol^2/4, exactly)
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
        zk = zf[zb:zb + LANES]  # a view: its index i >= 0 needs no wraparound (no gather)
        namb = 0
        for i in range(LANES):
            x0 = S[0*LANES+i]; x1 = S[1*LANES+i]; x2 = S[2*LANES+i]; x3 = S[3*LANES+i]
            x4 = S[4*LANES+i]; x5 = S[5*LANES+i]; x6 = S[6*LANES+i]; x7 = S[7*LANES+i]
            q = S[18*LANES+i]; ww = S[19*LANES+i]  # |mu|^2, |mu'|^2, kept from the previous step
            y0 = x0 + std * zk[i]
            mo = S[8*LANES+i]
            mn = _hysteresis_update_f(y0, mo, delta)
            al, ga = _hybrid_twist_gains_f(y0, mn, hk1, hk2)
            sw = mn != mo
            S[9*LANES+i] += 1.0 if sw else 0.0
            f = S[10*LANES+i]
            S[10*LANES+i] = tk if (sw & (f != f)) else f
            S[11*LANES+i] = tk if sw else S[11*LANES+i]
            S[8*LANES+i] = mn
            # T/2 w = al mu + e ga mu' (mu, mu' those of x: the noise is on eta only);
            # T |w| = 2 |T/2 w|
            ar = hk1sq * q
            S[12*LANES+i] += 2.0 * math.sqrt(ar + ga * ga * ww)
            S[13*LANES+i] += 2.0 * math.sqrt(ar)
            oob += 1 if ar > _EXP_FAST_BOUND else 0
            sinc, c2, cphi = _series_fast(ar)
            x0, x1, x2, x3, x4, x5, x6, x7 = _dq_step_along_parts_f(x0, x1, x2, x3, x4, x5, x6, x7, q, al, ga,
                                                                    sinc, c2, cphi)
            S[0*LANES+i] = x0; S[1*LANES+i] = x1; S[2*LANES+i] = x2; S[3*LANES+i] = x3
            S[4*LANES+i] = x4; S[5*LANES+i] = x5; S[6*LANES+i] = x6; S[7*LANES+i] = x7
            q = _sq3(x1, x2, x3)
            ww = _sq3(x5, x6, x7)
            S[18*LANES+i] = q; S[19*LANES+i] = ww
            dd = x4 * x4 + ww
            # V before the step is V(x_k, m_k), kept from the previous step;
            # it is only used when m_{k+1} = m_k.
            v_before = S[17*LANES+i]
            v_after = _lyapunov_dd(x0, dd, mn)
            S[17*LANES+i] = v_after
            S[15*LANES+i] += 1.0 if ((mn == mo) & (v_after - v_before > V_INCREASE_TOL)) else 0.0
            # Squared comparisons (no square roots), translation from |d|^2 =
            # |d r*|^2 (exact for a unit x; x is unit to round-off): a decision
            # that rounding could flip lies inside the relative band of width
            # 1e-9 and is settled exactly by the scalar pass below.
            e2 = x0 * x0
            sure = (q > e2 * rot_hi) | (dd > tr_hi)
            unsure = (~sure) & ((q >= e2 * rot_lo) | (dd >= tr_lo))
            S[14*LANES+i] = k + 1.0 if sure else S[14*LANES+i]
            S[16*LANES+i] = 1.0 if unsure else 0.0
            namb += 1 if unsure else 0
        if namb:
            for i in range(nl):
                if S[16 * LANES + i] != 0.0 and _is_bad(
                        S[i], S[LANES + i], S[2 * LANES + i], S[3 * LANES + i], S[4 * LANES + i],
                        S[5 * LANES + i], S[6 * LANES + i], S[7 * LANES + i], half_tan, angle_tol,
                        translation_tol):
                    S[14 * LANES + i] = k + 1.0
        if (k + 1) % FLUSH_EVERY == 0:
            for j in range(8 * LANES):
                S[j] = _flush(S[j])
    for i in range(nl):
        for c in range(8):
            x[c, i] = S[c * LANES + i]
        m[i] = S[8 * LANES + i]
        n_sw[i] = np.int64(S[9 * LANES + i])
        first_sw[i] = S[10 * LANES + i]
        last_sw[i] = S[11 * LANES + i]
        effort[i] = S[12 * LANES + i]
        rot[i] = S[13 * LANES + i]
        last_bad[i] = np.int64(S[14 * LANES + i])
        v_inc[i] = np.int64(S[15 * LANES + i])
    return oob


def _step_span_py(fast, law, meas, prm, mprm, period, k0, nsteps, z, zoff, nz, x, m, ms, h0,
                  n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, y, S, angle_tol, translation_tol):
    """Advance ``nsteps`` samples from ``k0``: the fast loop where allowed, else the general one.

    ``y`` (8, L) is scratch of the general loop, ``S`` (``_NF * LANES``) the
    packed state of the fast loop, kept by the caller for the whole run.
    """
    _prefer_wide_vectors()
    if not fast:
        _advance_py(law, meas, prm, mprm, period, k0, nsteps, z, zoff, nz, x, m, ms, h0, n_sw, first_sw,
                    last_sw, effort, rot, last_bad, v_inc, y, angle_tol, translation_tol)
        return 0
    first = 0
    if k0 == 0:  # the initial memory is chosen at step 0: general path
        _advance_py(law, meas, prm, mprm, period, 0, 1, z, zoff, nz, x, m, ms, h0, n_sw, first_sw,
                    last_sw, effort, rot, last_bad, v_inc, y, angle_tol, translation_tol)
        first = 1
    if first >= nsteps:
        return 0
    if k0 + first == 1:  # x_1 (the fast loop checks every later state itself)
        _final_bad_py(x, last_bad, 1, angle_tol, translation_tol)
    if fast == FAST_SHORT:
        return _advance_fast_short(prm, mprm[0], period, k0 + first, nsteps - first, z, zoff + first * nz, nz,
                                   x, m, n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, S, angle_tol,
                                   translation_tol)
    return _advance_fast_py(prm, mprm[0], period, k0 + first, nsteps - first, z, zoff + first * nz, nz, x, m,
                            n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, S, angle_tol,
                            translation_tol)


_MASK32 = np.uint64(0xFFFFFFFF)
_U32 = np.uint64(32)
_U0 = np.uint64(0)


def _fill_counter_py(k0s, k1s, n0, count, z):
    """Counter-stream normals ``n0 .. n0 + count - 1`` of every lane into ``z`` ``(count + 2, L)``.

    Normal ``n`` lands in row ``n - n0 + b`` with ``b = n0 & 1`` (returned):
    one Philox block gives the two normals ``2j, 2j + 1``
    (:func:`~dqhybrid.hybrid.counter_rng.pair_bits`, written out here
    because a nested inlined call stops LLVM's vectoriser). A vectorised pass
    makes every first ziggurat try, NaN marking the rejected ones (~0.4 %),
    counting them per pair of rows and keeping the first and last lane with a
    rejection (integer reductions, which keep the pass vectorised); a scalar
    pass over those lanes of the pairs of rows with rejections collects them
    and a last loop completes them with
    :func:`~dqhybrid.hybrid.counter_rng.standard_normal`.
    Measured on the 2-core AVX-512 Xeon (128 lanes): ~1.85 ns per normal, of
    which ~0.85 ns Philox (bound by the one port that does 512-bit integer
    products and shifts) and ~0.5 ns the ziggurat's first tries (256-layer
    ziggurat, every row scanned: ~3.1 ns).
    """
    _prefer_wide_vectors()
    nl = k0s.size
    b = n0 & 1
    j0 = n0 >> 1
    npairs = (b + count + 1) >> 1
    nrej = np.zeros(npairs, dtype=np.int64)
    span = np.empty((npairs, 2), dtype=np.int64)
    for p in range(npairs):
        j = np.uint64(j0 + p)
        c0 = j & _MASK32
        c1 = j >> _U32
        ze_row = z[2 * p]
        zo_row = z[2 * p + 1]
        r = 0
        lo = nl
        hi = -1
        for i in range(nl):
            o0, o1, o2, o3 = _crng.philox4x32_10(c0, c1, _U0, _U0, k0s[i], k1s[i])
            ze, _le, oke = _crng.ziggurat_first((o0 << _U32) | o1)
            zo, _lo, oko = _crng.ziggurat_first((o2 << _U32) | o3)
            ze_row[i] = ze if oke else np.nan
            zo_row[i] = zo if oko else np.nan
            r += (0 if oke else 1) + (0 if oko else 1)
            ok = oke & oko
            lo = min(lo, nl if ok else i)
            hi = max(hi, -1 if ok else i)
        nrej[p] = r
        span[p, 0] = lo
        span[p, 1] = hi
    # Collect the rejected entries first, then complete them in one loop:
    # independent completions overlap in the CPU (each is ~100 ns of latency).
    tot = 0
    for p in range(npairs):
        tot += nrej[p]
    rq = np.empty(tot, dtype=np.int64)
    ri = np.empty(tot, dtype=np.int64)
    c = 0
    for p in range(npairs):
        want = c + nrej[p]  # (a third of the pairs of rows have no rejection)
        if c == want:
            continue
        ze_row = z[2 * p]
        zo_row = z[2 * p + 1]
        for i in range(span[p, 0], span[p, 1] + 1):  # lane order, first to last rejected lane
            if ze_row[i] != ze_row[i]:
                rq[c] = 2 * p
                ri[c] = i
                c += 1
            if zo_row[i] != zo_row[i]:
                rq[c] = 2 * p + 1
                ri[c] = i
                c += 1
            if c == want:
                break
    for t in range(c):
        q = rq[t]
        i = ri[t]
        z[q, i] = _crng.standard_normal(k0s[i], k1s[i], np.uint64(n0 - b + q))
    return b


def _block_buffers_py(nl, zrows):
    """A block's arrays of the hot loops, in one allocation at chosen cache-line offsets.

    Returns ``(k0s, k1s, z, S)``: the lanes' key words (``uint64``, ``nl``
    each), the normals ``(zrows, nl)`` and the fast loop's packed state
    (``_NF * LANES``). Performance only: a load whose address equals that of
    a store still in flight in its low 12 bits ("4K aliasing") waits for it,
    and the hot loops store a row (1 KiB for 128 lanes) while loading another
    array's row at the next cache line; at unlucky relative offsets of
    separately allocated arrays that happened every iteration (measured on
    the 2-core AVX-512 Xeon: 4.6 to 7.4 ns per lane-step, by offset alone).
    Here the buffer starts on a cache line, and the keys and ``S`` lie half a
    1 KiB row (8 cache lines mod 16) away from ``z``, the farthest from it.
    Plain numpy: compiled inside the counter entry point, called from Python
    on the PCG64 path.
    """
    r = -(-nl // LANES) * LANES  # whole 1 KiB rows (of 128 lanes)
    zr = -(-(zrows * nl) // LANES) * LANES
    z_at = 2 * r + 64
    s_at = z_at + zr + 64
    raw = np.zeros(s_at + _NF * LANES + 8)
    a = (raw.ctypes.data // 8) % 8
    shift = (8 - a) % 8  # start on a 64-byte cache line
    keys = raw[shift:shift + 2 * r].view(np.uint64)
    z = raw[shift + z_at:shift + z_at + zrows * nl].reshape(zrows, nl)
    S = raw[shift + s_at:shift + s_at + _NF * LANES]
    return keys[:nl], keys[r:r + nl], z, S


def _run_block_counter_py(fast, law, meas, nz, prm, mprm, period, n, chunk, k0s, k1s, x, m, ms, h0,
                          n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, angle_tol, translation_tol):
    """A whole block over all ``n`` samples, normals generated in-kernel chunk by chunk."""
    _prefer_wide_vectors()
    nl = x.shape[1]
    y = np.empty((8, nl))
    kb0, kb1, z, S = _block_buffers(nl, max(chunk * nz, 1) + 2)
    kb0[:] = k0s
    kb1[:] = k1s
    oob = 0
    for k0 in range(0, n, chunk):
        steps = min(chunk, n - k0)
        zoff = 0
        if nz:
            zoff = _fill_counter_py(kb0, kb1, k0 * nz, steps * nz, z)
        oob += _step_span_py(fast, law, meas, prm, mprm, period, k0, steps, z, zoff, nz, x, m, ms, h0, n_sw,
                             first_sw, last_sw, effort, rot, last_bad, v_inc, y, S, angle_tol, translation_tol)
    _finish_py(x, last_bad, n, angle_tol, translation_tol)
    return oob


def _finish_py(x, last_bad, n, angle_tol, translation_tol):
    """End of a run: flush the subnormals of ``x_n`` (the fast loop flushes every
    :data:`FLUSH_EVERY` steps only) and check its convergence."""
    for c in range(8):
        for i in range(x.shape[1]):
            x[c, i] = _flush(x[c, i])
    _final_bad_py(x, last_bad, n, angle_tol, translation_tol)


def _final_bad_py(x, last_bad, k, angle_tol, translation_tol):
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    for i in range(x.shape[1]):
        if _is_bad(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i],
                   half_tan, angle_tol, translation_tol):
            last_bad[i] = k


def _jit_entry(fn, tag, globals_=None, fastmath=False):
    """A cached, ``nogil`` compiled entry point (called from Python) of ``fn``, named with ``tag``."""
    clone = types.FunctionType(fn.__code__, fn.__globals__ if globals_ is None else globals_, fn.__name__,
                               fn.__defaults__)
    clone.__qualname__ = f"{fn.__name__}_{tag}"
    return numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=fastmath)(clone)


_TAG = _source_hash()
_advance_py = numba.njit(_advance_py)
_final_bad_py = numba.njit(_final_bad_py)


def _fast_variant(series_fn, bound, name):
    """The fast loop with ``series_fn`` as its angle functions and ``bound`` as their bound.

    Returns the version called inside the counter-stream entry and the cached
    entry point of its own (the PCG64 path calls it from Python).
    """
    g = dict(_advance_fast_py.__globals__, _series_fast=series_fn, _EXP_FAST_BOUND=bound)
    clone = types.FunctionType(_advance_fast_py.__code__, g, name, _advance_fast_py.__defaults__)
    clone.__qualname__ = name
    return numba.njit(clone, error_model="numpy", fastmath=_FASTMATH), _jit_entry(clone, _TAG, g, _FASTMATH)


_advance_fast_short, _fast_short_entry = _fast_variant(_JF["exp_series_short"], _K.EXP_SHORT_BOUND,
                                                       "_advance_fast_short")
_advance_fast_py, _fast_long_entry = _fast_variant(_JF["exp_series"], _K.EXP_SERIES_BOUND, "_advance_fast_py")
_step_span_py = numba.njit(_step_span_py, error_model="numpy")
_fill_counter_py = numba.njit(_fill_counter_py, error_model="numpy")
# Entry points of the PCG64 path, one per loop, each compiled on its first use
# only (a cold run compiles what it needs; reproduce --quick never needs the
# long-series fast loop).
_general_entry = _jit_entry(_advance_py.py_func, _TAG)
_final_bad = _jit_entry(_final_bad_py.py_func, _TAG)
_finish_py = numba.njit(_finish_py)
_finish = _jit_entry(_finish_py.py_func, _TAG)
_block_buffers = numba.njit(_block_buffers_py)
_run_block_counter = _jit_entry(_run_block_counter_py, _TAG)


def _step_span_entries(fast, law, meas, prm, mprm, period, k0, nsteps, z, nz, x, sl, h0, y, S, angle_tol,
                       translation_tol):
    """:func:`_step_span_py` from Python, calling the entry point of each loop (PCG64 path)."""
    first = 0
    if not fast or k0 == 0:  # the initial memory is chosen at step 0: general path
        first = nsteps if not fast else 1
        _general_entry(law, meas, prm, mprm, period, k0, first, z, 0, nz, x, sl["m"], sl["ms"], h0, sl["n_sw"],
                       sl["first_sw"], sl["last_sw"], sl["effort"], sl["rot"], sl["last_bad"], sl["v_inc"], y,
                       angle_tol, translation_tol)
    if first >= nsteps:
        return 0
    if k0 + first == 1:  # x_1 (the fast loop checks every later state itself)
        _final_bad(x, sl["last_bad"], 1, angle_tol, translation_tol)
    entry = _fast_short_entry if fast == FAST_SHORT else _fast_long_entry
    return entry(prm, mprm[0], period, k0 + first, nsteps - first, z, first * nz, nz, x, sl["m"], sl["n_sw"],
                 sl["first_sw"], sl["last_sw"], sl["effort"], sl["rot"], sl["last_bad"], sl["v_inc"], S, angle_tol,
                 translation_tol)


# ---------------------------------------------------------------------------
# Public wrapper
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class KernelSummary(SampledSummary):
    """:class:`~dqhybrid.hybrid.sampled.SampledSummary` plus ``v_increases``.

    Subclassed (rather than composed) so that every consumer of a
    ``SampledSummary`` accepts the kernel's result unchanged.

    Attributes
    ----------
    v_increases : ndarray of int, shape (N,)
        Number of samples ``k`` with no memory jump at which the Lyapunov
        function of the *true* state, ``V = 2(1 - h eta) + eta'^2 + |mu'|^2``
        (``h`` the memory held over the step), increased from ``x_k`` to
        ``x_{k+1}`` by more than :data:`V_INCREASE_TOL`.
    """

    v_increases: np.ndarray = None


#: Measurement models the kernel implements.
KERNEL_MEASUREMENTS = (_noise.NoNoise, _noise.EtaGaussian, _noise.ManifoldGaussian, _noise.NormalizedRandom,
                       _noise.OrnsteinUhlenbeckEta, _noise.AdversarialTrap)


def measurement_code(measurement):
    """Kernel code, normals per sample and parameter vector of a measurement model.

    Raises
    ------
    TypeError
        For a model the kernel does not implement (e.g. ``EtaSinusoid``).
    """
    if measurement is None or isinstance(measurement, _noise.NoNoise):
        return MEAS_NONE, 0, np.zeros(2)
    if isinstance(measurement, _noise.EtaGaussian):
        code = MEAS_ETA_GAUSSIAN_RENORM if measurement.renormalize else MEAS_ETA_GAUSSIAN
        return code, 1, np.array([measurement.std, 0.0])
    if isinstance(measurement, _noise.ManifoldGaussian):
        return MEAS_MANIFOLD, 6, np.array([measurement.std_rotation, measurement.std_translation])
    if isinstance(measurement, _noise.NormalizedRandom):
        return MEAS_NORMALIZED_RANDOM, 8, np.array([measurement.magnitude, 0.0])
    if isinstance(measurement, _noise.OrnsteinUhlenbeckEta):
        return MEAS_OU_ETA, 1, np.array([measurement.std, measurement.tau])
    if isinstance(measurement, _noise.AdversarialTrap):
        return MEAS_ADVERSARIAL, 0, np.array([measurement.alpha, 0.0])
    raise TypeError(
        "Expected measurement to be one of NoNoise, EtaGaussian, ManifoldGaussian, NormalizedRandom, "
        f"OrnsteinUhlenbeckEta, AdversarialTrap (the kernel's models), got {type(measurement).__name__}"
    )


def _law_params(controller):
    law = getattr(controller, "law_id", None)
    if law == _L.LAW_HYBRID:
        return law, np.array([controller.k1, controller.k2, controller.delta])
    if law == _L.LAW_HYBRID_ATTITUDE:
        return law, np.array([controller.k, 0.0, controller.delta])
    if law == _L.LAW_CONTINUOUS:
        return law, np.array([controller.k1, controller.k2, 0.0])
    if law in (_L.LAW_DISCONTINUOUS, _L.LAW_CONTINUOUS_LOG):
        return law, np.array([controller.k, 0.0, 0.0])
    raise TypeError(
        "Expected controller to be a dqhybrid.control controller with a kernel law_id "
        f"(HybridHysteresis, Discontinuous, Continuous, ContinuousLog, HybridAttitude), got {type(controller).__name__}"
    )


def _default_threads():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def run_batch(
    controller,
    measurement,
    x0,
    horizon,
    period,
    *,
    seed,
    trial_ids=None,
    h0=None,
    threads=None,
    block=128,
    chunk_steps=None,
    angle_tol=1e-2,
    translation_tol=1e-2,
    noise_source="pcg64",
):
    r"""Simulate ``N`` sampled-data rigid-body trajectories with the compiled kernel.

    Same loop, noise streams and metrics as
    :func:`dqhybrid.hybrid.sampled.simulate_sampled_batch` with
    ``summaries_only=True``: trial ``trial_ids[i]`` draws its normals from
    ``trial_rng(seed, trial_ids[i])`` (``noise_source="pcg64"``) or from the
    counter stream of its key (``noise_source="counter"``, generated inside
    the kernel; the fast choice), so its result does not depend on the
    batch, ``threads``, ``block`` or ``chunk_steps``.

    Parameters
    ----------
    controller : Controller
        ``HybridHysteresis``, ``Discontinuous``, ``Continuous``, ``ContinuousLog``
        or ``HybridAttitude``.
    measurement : MeasurementModel or None
        ``NoNoise`` (or None), ``EtaGaussian``, ``ManifoldGaussian``,
        ``NormalizedRandom``, ``OrnsteinUhlenbeckEta`` or ``AdversarialTrap``.
    x0 : array_like, shape (N, 8) or (8,)
        Initial unit pose errors ``[w, x, y, z, w', x', y', z']``.
    horizon, period : float
        ``K = round(horizon / period)`` samples.
    seed : int or sequence of int
        Root seed of the per-trial streams.
    trial_ids : array_like of int, shape (N,), optional
        Default ``arange(N)``.
    h0 : float or array_like, shape (N,), optional
        Initial memory (``±1``) of the hysteresis laws; default ``sgn(eta)`` of
        the first measurement.
    threads : int, optional
        Worker threads (default: the CPUs available).
    block, chunk_steps : int
        Lanes per block and samples per noise chunk (performance only;
        ``chunk_steps`` defaults to 1024 for ``"pcg64"``, 512 for ``"counter"``:
        measured best on the 2-core AVX-512 Xeon, ~7 % above 128).
    angle_tol, translation_tol : float
        Thresholds of the convergence time.
    noise_source : {"pcg64", "counter"}
        Per-trial PCG64 generators drawn by numpy (default, the stream of
        ``simulate_sampled_batch``'s default) or the counter-based stream of
        :mod:`dqhybrid.hybrid.counter_rng` (``simulate_sampled_batch(...,
        noise_source="counter")``).

    Returns
    -------
    KernelSummary
        Arrays of shape ``(N,)`` (``final_x`` ``(N, 8)``).

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis, EtaGaussian
    >>> s = run_batch(HybridHysteresis(1.0, 1.0, 0.3), EtaGaussian(0.1), [1, 0, 0, 0, 0, 0, 0, 0],
    ...               1.0, 0.01, seed=0, trial_ids=range(4))
    >>> s.n_switches.shape
    (4,)
    """
    period, horizon, n = check_period_horizon(period, horizon)
    law, prm = _law_params(controller)
    meas, nz, mprm = measurement_code(measurement)
    x0 = as_dq(x0, "x0")
    if x0.ndim not in (1, 2):
        raise ValueError(f"Expected x0 to have shape (N, 8) or (8,), got {x0.shape}")
    check_unit_dq(x0, "x0")
    if trial_ids is None:
        trial_ids = np.arange(x0.shape[0] if x0.ndim == 2 else 1)
    trial_ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    ntr = trial_ids.size
    if x0.ndim == 2 and x0.shape[0] not in (1, ntr):
        raise ValueError(f"Expected x0 to have {ntr} rows (one per trial), got {x0.shape[0]}")
    x_all = np.array(np.broadcast_to(x0, (ntr, 8)).T, order="C")  # (8, N), writable copy
    if h0 is None:
        h0_all = np.full(ntr, np.nan)
    else:
        h0_all = np.array(np.broadcast_to(np.asarray(h0, dtype=np.float64), (ntr,)))
        if not np.all(np.abs(h0_all) == 1.0):
            raise ValueError(f"Expected h0 in {{-1, 1}}, got {h0!r}")
    threads = _default_threads() if threads is None else int(threads)
    if threads < 1:
        raise ValueError(f"Expected threads >= 1, got {threads}")
    _check_noise_source(noise_source)
    counter = noise_source == "counter"
    block = int(block)
    chunk_steps = (512 if counter else 1024) if chunk_steps is None else int(chunk_steps)
    if block < 1 or chunk_steps < 1:
        raise ValueError(f"Expected block >= 1 and chunk_steps >= 1, got {block}, {chunk_steps}")

    out = {
        "m": np.zeros(ntr), "ms": np.zeros(ntr), "n_sw": np.zeros(ntr, np.int64),
        "first_sw": np.full(ntr, np.nan), "last_sw": np.full(ntr, np.nan), "effort": np.zeros(ntr),
        "rot": np.zeros(ntr), "last_bad": np.full(ntr, -1, np.int64), "v_inc": np.zeros(ntr, np.int64),
    }
    starts = list(range(0, ntr, block))
    # The fast lane loop (hybrid twist, eta-Gaussian noise) is chosen from the
    # run's parameters only, so every trial takes the same path in any block.
    # |mu| <= |r| = 1 (renormalised every step) bounds the rotation angle.
    # The exp series: the short one when (T/2 k1)^2 (with margin) is within its bound.
    fast = FAST_NONE
    if law in (_L.LAW_HYBRID, _L.LAW_CONTINUOUS) and meas == MEAS_ETA_GAUSSIAN and block <= LANES:
        phi2 = (0.5 * period * prm[0]) ** 2 * 1.01
        if phi2 <= _K.EXP_SHORT_BOUND:
            fast = FAST_SHORT
        elif phi2 <= _K.EXP_SERIES_BOUND:
            fast = FAST_LONG
    if fast and law == _L.LAW_CONTINUOUS:
        prm = np.array([prm[0], prm[1], np.inf])  # never jumps: m stays 1
    keys = _crng.trial_keys(seed, trial_ids) if (counter and nz) else np.zeros((ntr, 2), np.uint64)

    def work(s):
        e = min(s + block, ntr)
        nl = e - s
        x = np.array(x_all[:, s:e], order="C")
        sl = {k: np.array(v[s:e]) for k, v in out.items()}
        h0b = np.array(h0_all[s:e])
        if counter:
            oob = _run_block_counter(fast, law, meas, nz, prm, mprm, period, n, chunk_steps,
                                     np.array(keys[s:e, 0]), np.array(keys[s:e, 1]), x, sl["m"], sl["ms"], h0b,
                                     sl["n_sw"], sl["first_sw"], sl["last_sw"], sl["effort"], sl["rot"],
                                     sl["last_bad"], sl["v_inc"], angle_tol, translation_tol)
        else:
            oob = 0
            y = np.empty((8, nl))
            rows = min(chunk_steps, n) * max(nz, 1)
            # S: the fast loop's packed state, kept over the chunks
            _, _, zt_all, S = _block_buffers_py(nl, rows)
            rngs = [trial_rng(seed, t) for t in trial_ids[s:e]] if nz else None
            zbuf = np.empty((nl, rows))
            for k0 in range(0, n, chunk_steps):
                steps = min(chunk_steps, n - k0)
                zc = zbuf[:, :steps * max(nz, 1)]
                if nz:
                    for i, g in enumerate(rngs):
                        g.standard_normal(out=zc[i])
                # One C-contiguous layout for every chunk (a sliced or
                # single-lane buffer would otherwise make numba compile the
                # kernel again for each array layout).
                zt = zt_all[:steps * max(nz, 1)]
                np.copyto(zt, zc.T)
                oob += _step_span_entries(fast, law, meas, prm, mprm, period, k0, steps, zt, nz, x, sl, h0b, y, S,
                                          angle_tol, translation_tol)
            _finish(x, sl["last_bad"], n, angle_tol, translation_tol)
        if oob:  # cannot happen (|mu| <= 1); a guard, not a fallback
            raise RuntimeError(f"internal error: {oob} steps beyond the series bound of the fast kernel path")
        x_all[:, s:e] = x
        for k, v in sl.items():
            out[k][s:e] = v

    if threads == 1 or len(starts) == 1:
        for s in starts:
            work(s)
    else:
        with concurrent.futures.ThreadPoolExecutor(max_workers=threads) as pool:
            list(pool.map(work, starts))

    last_bad = out["last_bad"]
    conv = np.where(last_bad >= n, np.nan, period * np.minimum(last_bad + 1, n).astype(np.float64))
    return KernelSummary(
        n_switches=out["n_sw"], first_switch_time=out["first_sw"], last_switch_time=out["last_sw"],
        final_x=np.ascontiguousarray(x_all.T), final_memory=out["m"], convergence_time=conv,
        effort=out["effort"], rotation_travelled=out["rot"], trial_ids=trial_ids,
        v_increases=out["v_inc"],
    )


def warmup(noise_source="pcg64"):
    """Compile (or load from the on-disk cache) the entry points of the common case.

    That is the hybrid law with eta-Gaussian noise at a small period (the
    general loop for step 0, the short-series fast loop after it) on the noise
    stream ``noise_source``.
    """
    from dqhybrid.control import HybridHysteresis

    run_batch(HybridHysteresis(1.0, 1.0, 0.3), _noise.EtaGaussian(0.1), np.eye(8)[0], 0.02, 0.01,
              seed=0, threads=1, noise_source=noise_source)
