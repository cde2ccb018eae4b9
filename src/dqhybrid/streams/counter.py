r"""Counter-based standard normals: Philox4x32-10 bits and a 1024-layer ziggurat.

A counter-based generator maps ``(key, counter)`` to random bits with no
state, so the ``n``-th normal of a trial is computed directly, in any order,
on any thread, vectorised over trials. Here

* **key** of trial ``t`` under root seed ``seed``: the two 32-bit words
  ``SeedSequence(seed, spawn_key=(t,)).generate_state(2, np.uint32)``
  (:func:`trial_keys`), the same seed tree as
  :func:`dqhybrid.streams.pcg.trial_rng`;
* **normal index** ``n = k * n_normals + c`` for sample ``k`` and component
  ``c`` of a measurement model drawing ``n_normals`` per sample;
* **draw** ``m = 0, 1, 2, ...`` of normal ``n``: the 64-bit word
  :func:`random_bits` ``(key, n, m)``, half of the Philox4x32-10 block
  with counter ``(lo32(n >> 1), hi32(n >> 1), m, 0)`` (``n & 1`` picks the
  half). Draw 0 is the ziggurat's first try; the rare rejections
  (about 0.43 %) use the draws ``m >= 1`` of the same ``n``, so the normal
  depends only on ``(key, n)``.

**Philox4x32-10** (Salmon, Moraes, Dror and Shaw, "Parallel random numbers:
as easy as 1, 2, 3", SC'11): ten rounds of two 32x32 -> 64-bit products with
a Weyl-sequence key schedule; it passes TestU01's BigCrush for every key. It
is written here (not taken from numpy: ``numpy.random.Philox`` is the
4x64 variant, stateful, and not callable from numba) because the compiled
kernel needs it per element, vectorised over lanes; a test checks
Random123's published known-answer vectors. Its products fit in 64 bits,
so the numpy and numba versions are the same code and never overflow.

**Ziggurat** (Marsaglia and Tsang, "The ziggurat method for generating random
variables", J. Stat. Softw. 5(8), 2000) with 1024 layers of equal area ``v``:
layer ``i = bits & 1023``, sign ``bit 10`` (bit 11 unused), a 52-bit uniform
``bits >> 12``; ``z = u x_i`` is accepted at once when ``u < x_{i+1}/x_i``
(99.57 %), else a wedge test against ``exp(-z^2/2)`` or, in the base layer,
Marsaglia's exact tail method beyond ``r``. 1024 rather than the usual 256
layers: the rejected first tries, which the compiled kernel completes one by
one outside its vectorised pass (~100 ns each), are 3.5x rarer (1.5 % -> 0.43 %),
for tables of 8 KiB each. The method is exact in distribution; the deviations
are the 52-bit resolution of ``u`` within a layer and rounding of the tables
(the equal-area closure of the top layer holds to ``3e-15`` absolute, i.e.
``~3e-12`` of that layer's probability ``1/1024``). The numpy and numba
versions share the tables and the per-element functions; they can differ only
by one ulp of ``exp``/``log`` in the rejection branches (numpy's and libm's
implementations), i.e. at round-off level in about 1 % of the normals.

Written by hand: no maintained library offers a counter-based normal generator
callable both from numpy (vectorised) and from inside numba kernels.
See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, TypeAlias

import numpy as np
from numba.extending import register_jitable as _register_jitable
from numpy.typing import ArrayLike, NDArray

# Inlined at numba's IR level: LLVM's own inliner gives up on the ten Philox
# rounds, and a call left inside a lane loop stops its vectorisation.
_jitable = _register_jitable(inline="always")

__all__ = [
    "philox4x32_10",
    "pair_bits",
    "random_bits",
    "trial_keys",
    "standard_normal",
    "standard_normals",
    "trial_normals",
    "ZIGGURAT_R",
    "ZIGGURAT_LAYERS",
]

#: ``uint64`` words (or float64 values) of the per-element functions: numpy scalars or arrays,
#: element by element; numba compiles the same functions on scalars.
_Words: TypeAlias = Any

_M0 = np.uint64(0xD2511F53)
_M1 = np.uint64(0xCD9E8D57)
_W0 = np.uint64(0x9E3779B9)
_W1 = np.uint64(0xBB67AE85)
_MASK32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S1 = np.uint64(1)
_S10 = np.uint64(10)
_S11 = np.uint64(11)
_S12 = np.uint64(12)
#: Layers of the ziggurat.
ZIGGURAT_LAYERS = 1024
_LAYER = np.uint64(ZIGGURAT_LAYERS - 1)
_ZERO = np.uint64(0)

#: Right edge ``r`` of the base layer: the root (in float64) of the
#: equal-area closure of :data:`ZIGGURAT_LAYERS` layers of ``exp(-x^2/2)``
#: (found by bisection; the float64 with the smallest closure residual).
ZIGGURAT_R = 4.038849846109504


def _ziggurat_tables() -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float, float
]:
    """Layer edges ``x_i`` (``x_0 = v/f(r)``, ``x_1 = r``, ``x_1024 = 0``) and derived tables."""
    r = ZIGGURAT_R
    f = lambda x: math.exp(-0.5 * x * x)  # noqa: E731
    v = r * f(r) + math.sqrt(0.5 * math.pi) * math.erfc(r / math.sqrt(2.0))
    edges = [v / f(r), r]
    nl = ZIGGURAT_LAYERS
    for _ in range(2, nl):
        edges.append(math.sqrt(-2.0 * math.log(v / edges[-1] + f(edges[-1]))))
    edges.append(0.0)
    x = np.array(edges)
    w = x[:nl] * 2.0**-52  # z = u * w_i for the 52-bit integer u
    k = np.floor(x[1:] / x[:nl] * 2.0**52)  # accept at once when u < k_i (then z < x_{i+1})
    fx = np.exp(-0.5 * x * x)
    for a in (x, w, k, fx):
        a.setflags(write=False)
    closure = x[nl - 1] * (1.0 - fx[nl - 1]) - v  # area of the top layer minus v
    return x, w, k, fx, v, closure


_ZX, _ZW, _ZK, _ZF, _ZV, _ZCLOSURE = _ziggurat_tables()


@_jitable
def philox4x32_10(
    c0: _Words, c1: _Words, c2: _Words, c3: _Words, k0: _Words, k1: _Words
) -> tuple[_Words, _Words, _Words, _Words]:
    """Philox4x32-10 block of the 128-bit counter ``(c0..c3)`` under key ``(k0, k1)``.

    Every argument and result is a ``uint64`` (scalar or array) holding a
    32-bit word (the masks before the products, no-ops on such words, let
    the compiler use 32x32 -> 64-bit multiplies). Round: ``(c0, c1, c2, c3) <- (hi(M1 c2) ^ c1 ^ k0, lo(M1 c2),
    hi(M0 c0) ^ c3 ^ k1, lo(M0 c0))``, then the key is bumped by the Weyl
    constants ``(0x9E3779B9, 0xBB67AE85)`` mod ``2^32``. The ten rounds are
    unrolled by hand: a loop inside the compiled lane loop would stop LLVM
    from vectorising over lanes.
    """
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    k0 = (k0 + _W0) & _MASK32
    k1 = (k1 + _W1) & _MASK32
    p0 = _M0 * (c0 & _MASK32)
    p1 = _M1 * (c2 & _MASK32)
    c0, c1, c2, c3 = (p1 >> _S32) ^ c1 ^ k0, p1 & _MASK32, (p0 >> _S32) ^ c3 ^ k1, p0 & _MASK32
    return c0, c1, c2, c3


@_jitable
def pair_bits(k0: _Words, k1: _Words, j: _Words, m: _Words) -> tuple[_Words, _Words]:
    """Draw ``m`` of normals ``2j`` and ``2j + 1``: Philox at counter ``(lo32(j), hi32(j), m, 0)``.

    Returns the two ``uint64`` words ``(o0 << 32 | o1, o2 << 32 | o3)``.
    """
    o0, o1, o2, o3 = philox4x32_10(j & _MASK32, j >> _S32, m, _ZERO, k0, k1)
    return (o0 << _S32) | o1, (o2 << _S32) | o3


@_jitable
def random_bits(k0: _Words, k1: _Words, n: _Words, m: _Words) -> _Words:
    """Draw ``m`` of normal ``n`` (``uint64``): half ``n & 1`` of :func:`pair_bits` ``(n >> 1, m)``."""
    even_bits, odd_bits = pair_bits(k0, k1, n >> _S1, m)
    odd = n & _S1
    return even_bits * (_S1 - odd) + odd_bits * odd


@_jitable
def uniform_open(bits: _Words) -> _Words:
    """Uniform in the open interval ``(0, 1)`` from the top 53 bits: ``((bits >> 11) + 1/2) 2^-53``."""
    return (np.float64(bits >> _S11) + 0.5) * 1.1102230246251565e-16


@_jitable
def ziggurat_first(bits: _Words) -> tuple[_Words, _Words, _Words]:
    """First ziggurat try from one 64-bit draw.

    Returns ``(z, layer, accepted)``: the signed candidate ``z = ±u w_layer``
    and whether it is accepted without further draws (``u < k_layer``).
    """
    layer = bits & _LAYER
    sign = 1.0 - 2.0 * np.float64((bits >> _S10) & _S1)
    u = np.float64(bits >> _S12)
    return sign * u * _ZW[layer], layer, u < _ZK[layer]


@_jitable
def ziggurat_wedge_accepts(z: _Words, layer: _Words, bits: _Words) -> _Words:
    """Wedge test of layer ``layer >= 1``: ``f(x_i) + U (f(x_{i+1}) - f(x_i)) < exp(-z^2/2)``."""
    f0 = _ZF[layer]
    f1 = _ZF[layer + _S1]
    return f0 + uniform_open(bits) * (f1 - f0) < np.exp(-0.5 * z * z)


@_jitable
def ziggurat_tail_try(bits_a: _Words, bits_b: _Words) -> tuple[_Words, _Words]:
    """One try of Marsaglia's tail method: ``x = -log(U1)/r``, accepted when ``-2 log(U2) > x^2``.

    Returns ``(r + x, accepted)``.
    """
    x = -np.log(uniform_open(bits_a)) / ZIGGURAT_R
    y = -np.log(uniform_open(bits_b))
    return ZIGGURAT_R + x, y + y > x * x


@_jitable
def standard_normal(k0: np.uint64, k1: np.uint64, n: np.uint64) -> float:
    """Normal ``n`` of the stream with key ``(k0, k1)`` (scalar version, compiled by numba).

    ``k0, k1, n`` are ``uint64``. The sequential ziggurat: draw ``m = 0``
    first, the following draws only after a rejection.
    """
    m = _ZERO
    while True:
        z, layer, ok = ziggurat_first(random_bits(k0, k1, n, m))
        m += _S1
        if ok:
            return z
        if layer == _ZERO:
            sign = 1.0 if z >= 0.0 else -1.0
            while True:
                t, ok = ziggurat_tail_try(random_bits(k0, k1, n, m), random_bits(k0, k1, n, m + _S1))
                m += np.uint64(2)
                if ok:
                    return sign * t
        ok = ziggurat_wedge_accepts(z, layer, random_bits(k0, k1, n, m))
        m += _S1
        if ok:
            return z


def standard_normals(k0: ArrayLike, k1: ArrayLike, n: ArrayLike) -> NDArray[np.float64]:
    """Vectorised :func:`standard_normal`: normals ``n`` of keys ``(k0, k1)`` (broadcast, numpy).

    Parameters
    ----------
    k0, k1, n : array_like of uint64
        Key words (32-bit values) and normal indices; broadcast together.

    Returns
    -------
    ndarray of float64
        The broadcast shape. Draw 0 is evaluated for every element, the
        rejection draws only for the rejected ones, exactly as the scalar
        sequential algorithm does.
    """
    k0, k1, n = (np.asarray(a, dtype=np.uint64) for a in (k0, k1, n))
    k0, k1, n = np.broadcast_arrays(k0, k1, n)
    shape = n.shape
    k0, k1, n = k0.ravel(), k1.ravel(), n.ravel()
    z, layer, ok = ziggurat_first(random_bits(k0, k1, n, _ZERO))
    out = np.array(z, dtype=np.float64)
    idx = np.nonzero(~ok)[0]
    zr, lr = z[idx], layer[idx]
    m = np.ones(idx.size, dtype=np.uint64)
    while idx.size:
        k0i, k1i, ni = k0[idx], k1[idx], n[idx]
        done = np.zeros(idx.size, dtype=bool)
        tail = lr == _ZERO
        if np.any(tail):  # tail tries until one is accepted
            ti = np.nonzero(tail)[0]
            sign = np.where(zr[ti] >= 0.0, 1.0, -1.0)
            mt = m[ti]
            val = np.empty(ti.size)
            pend = np.ones(ti.size, dtype=bool)
            while np.any(pend):
                p = np.nonzero(pend)[0]
                t, acc = ziggurat_tail_try(
                    random_bits(k0i[ti[p]], k1i[ti[p]], ni[ti[p]], mt[p]),
                    random_bits(k0i[ti[p]], k1i[ti[p]], ni[ti[p]], mt[p] + _S1),
                )
                mt[p] += np.uint64(2)
                val[p[acc]] = sign[p[acc]] * t[acc]
                pend[p[acc]] = False
            out[idx[ti]] = val
            done[ti] = True
        wi = np.nonzero(~tail)[0]
        acc = ziggurat_wedge_accepts(zr[wi], lr[wi], random_bits(k0i[wi], k1i[wi], ni[wi], m[wi]))
        m[wi] += _S1
        out[idx[wi[acc]]] = zr[wi[acc]]
        done[wi[acc]] = True
        # the rest start over with a new first try
        keep = np.nonzero(~done)[0]
        idx, m = idx[keep], m[keep]
        if idx.size:
            z2, l2, ok2 = ziggurat_first(random_bits(k0[idx], k1[idx], n[idx], m))
            m = m + _S1
            out[idx[ok2]] = z2[ok2]
            keep = np.nonzero(~ok2)[0]
            idx, m, zr, lr = idx[keep], m[keep], z2[keep], l2[keep]
    return out.reshape(shape)


def trial_keys(seed: int | Sequence[int] | None, trial_ids: ArrayLike) -> NDArray[np.uint64]:
    """Philox keys of trials: ``SeedSequence(seed, spawn_key=(t,)).generate_state(2, uint32)``.

    Parameters
    ----------
    seed : int or sequence of int
        Root seed (as for :func:`dqhybrid.streams.pcg.trial_rng`).
    trial_ids : array_like of int, shape (N,)

    Returns
    -------
    ndarray of uint64, shape (N, 2)
        The two 32-bit key words of each trial.
    """
    ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    out = np.empty((ids.size, 2), dtype=np.uint64)
    for i, t in enumerate(ids.tolist()):
        out[i] = np.random.SeedSequence(seed, spawn_key=(int(t),)).generate_state(2, np.uint32)
    return out


def trial_normals(
    seed: int | Sequence[int] | None, trial_ids: ArrayLike, start_step: int, steps: int, n_normals: int
) -> NDArray[np.float64]:
    """Normals of samples ``start_step .. start_step + steps - 1`` of the given trials.

    Returns
    -------
    ndarray, shape (N, steps, n_normals)
        Entry ``[i, s, c]`` is normal ``n = (start_step + s) n_normals + c`` of
        trial ``trial_ids[i]``: the counter stream of
        ``dqhybrid.systems.simulate(..., noise_source="counter")``.
    """
    keys = trial_keys(seed, trial_ids)
    n = (np.uint64(start_step) * np.uint64(n_normals) + np.arange(steps * n_normals, dtype=np.uint64)).reshape(
        1, steps, n_normals
    )
    return standard_normals(keys[:, 0, None, None], keys[:, 1, None, None], n)
