# mypy: allow-untyped-defs, check-untyped-defs=False
r"""Compiled, vectorised fill of a chunk of counter-stream normals for a block of lanes (numba).

:data:`fill_counter` ``(k0s, k1s, n0, count, z)`` writes the normals
``n0 .. n0 + count - 1`` of the counter stream (:mod:`dqhybrid.streams.counter`)
of every lane (key words ``k0s[i], k1s[i]``) into ``z`` ``(count + 2, L)``,
the numbers of :func:`~dqhybrid.streams.counter.standard_normals` (but for
one ulp of ``exp``/``log`` in the rare rejection branches, see
:mod:`~dqhybrid.streams.counter`); the compiled loops of
:mod:`dqhybrid.systems.compiled` read them there. It is a cached entry point of
:func:`dqhybrid.jit.cached_entry`, named with the hash of this file and of
``counter.py``, whose functions it compiles. See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from dqhybrid.jit import cached_entry, prefer_wide_vectors, source_tag
from dqhybrid.streams import counter as _crng

__all__ = ["fill_counter"]

_MASK32 = np.uint64(0xFFFFFFFF)
_U32 = np.uint64(32)
_U0 = np.uint64(0)


def _fill_counter_py(k0s, k1s, n0, count, z):
    """Counter-stream normals ``n0 .. n0 + count - 1`` of every lane into ``z`` ``(count + 2, L)``.

    Normal ``n`` lands in row ``n - n0 + b`` with ``b = n0 & 1`` (returned):
    one Philox block gives the two normals ``2j, 2j + 1``
    (:func:`~dqhybrid.streams.counter.pair_bits`, written out here
    because a nested inlined call stops LLVM's vectoriser). A vectorised pass
    makes every first ziggurat try, NaN marking the rejected ones (~0.4 %),
    counting them per pair of rows and keeping the first and last lane with a
    rejection (integer reductions, which keep the pass vectorised); a scalar
    pass over those lanes of the pairs of rows with rejections collects them
    and a last loop completes them with
    :func:`~dqhybrid.streams.counter.standard_normal`.
    Measured on the 2-core AVX-512 Xeon (128 lanes): ~1.85 ns per normal, of
    which ~0.85 ns Philox (bound by the one port that does 512-bit integer
    products and shifts) and ~0.5 ns the ziggurat's first tries (256-layer
    ziggurat, every row scanned: ~3.1 ns).
    """
    prefer_wide_vectors()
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


#: Every file whose code :data:`fill_counter` compiles (with ``jit.py``): its cache-name tag.
_SOURCES = (_crng, __file__)
_TAG = source_tag(*_SOURCES)

#: The compiled entry point of :func:`_fill_counter_py` (``nogil``, cached on disk; compiled on first use).
fill_counter: Callable[[NDArray[np.uint64], NDArray[np.uint64], int, int, NDArray[np.float64]], int] = cached_entry(
    _fill_counter_py, _TAG
)
