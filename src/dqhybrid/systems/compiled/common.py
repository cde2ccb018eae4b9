# mypy: allow-untyped-defs, check-untyped-defs=False
r"""Shared pieces of the compiled sampled-data loops: the compiled laws, per-lane helpers, the end of a run.

* **One definition of each law.** The per-component functions of
  :mod:`dqhybrid.control._laws` and :mod:`dqhybrid.algebra._kernels`
  (:data:`SHARED_MODULES`) are compiled *as they are* (the same code objects)
  by :func:`dqhybrid.jit.compile_functions`, which binds the name ``np`` of
  their code to scalar numba functions (``where(c, a, b) = a if c else b``,
  ``sqrt = math.sqrt``, ...): :data:`J` for the general loop, :data:`JF`
  with FMA contraction (:data:`FASTMATH`) for the fast loop. The arithmetic
  is the code the numpy path runs, so the two paths agree to round-off (a
  test checks ``<= 1e-12``).
* **Subnormals** are flushed to zero (components below
  :data:`SUBNORMAL_FLUSH` in magnitude, :func:`_flush`) after every step of
  the general loop, every :data:`FLUSH_EVERY` steps of the fast loop (a
  schedule of the absolute step index, so independent of chunks) and at the
  end of a run (:data:`finish`): converged states would otherwise decay into
  denormals and every step would run ~50x slower. The flush changes a state
  by at most 1e-200 absolute.
* **Convergence test** :func:`_is_bad`, the scalar test of both loops, and
  :data:`final_bad` / :data:`finish`, the entry points that apply it to a
  block's state (after step 0, at the end of a run).

See ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as _K
from dqhybrid.control import _laws as _L
from dqhybrid.jit import cached_entry, compile_functions, source_tag

__all__ = [
    "SUBNORMAL_FLUSH",
    "V_INCREASE_TOL",
    "LANES",
    "FLUSH_EVERY",
    "SHARED_MODULES",
    "FASTMATH",
    "J",
    "JF",
    "final_bad",
    "finish",
    "block_buffers",
]

#: Components smaller than this in magnitude are set to 0 after each step.
SUBNORMAL_FLUSH = 1e-200

#: V increases smaller than this are round-off, not counted.
V_INCREASE_TOL = 1e-12

#: Lanes of the fast loop: a compile-time constant, so that LLVM sees the
#: fields of the packed state ``S[f * LANES + i]`` as provably disjoint and
#: vectorises without runtime alias checks (with one array per field it gives
#: up: too many checks). Blocks with fewer lanes are padded.
LANES = 128

#: The fast loop flushes subnormals after the steps ``k`` with ``(k + 1) % FLUSH_EVERY == 0``
#: (a schedule of the absolute step, so independent of chunks).
FLUSH_EVERY = 16

#: The modules of per-component functions the loops compile: one definition of each law.
SHARED_MODULES = (_K, _L)
#: General-loop versions of the shared functions (IEEE semantics).
J = compile_functions(*SHARED_MODULES)
#: Fast-loop versions: the same code objects compiled with FMA contraction.
FASTMATH = {"contract"}
JF = compile_functions(*SHARED_MODULES, fastmath=FASTMATH)
_qmul = J["qmul"]
# x / |x| (dqhybrid.algebra._kernels.dq_normalize), inlined at numba's IR level
# into the general loop as when it was written out there: compiled with the
# loop's error model (no zero-division checks), the generated code is the same.
_normalize = compile_functions(*SHARED_MODULES, inline="always")["dq_normalize"]


@numba.njit(inline="always")
def _sq3(a, b, c):
    return a * a + b * b + c * c


@numba.njit(inline="always")
def _flush(v):
    # written so that a NaN stays NaN (``abs(nan) >= x`` is false: it would become 0, a silent "converged")
    return 0.0 if abs(v) < SUBNORMAL_FLUSH else v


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
    if angle_tol >= math.pi:  # no rotation angle (at most pi) exceeds it, not even at eta = 0
        bad = False
    elif m > thr * (1.0 + 1e-9) + 1e-300:
        bad = True
    elif m < thr * (1.0 - 1e-9):
        bad = False
    else:
        bad = 2.0 * math.atan2(m, ae) > angle_tol
    # p = d r*  (translation error = 2 |vec p|)
    p0, p1, p2, p3 = _qmul(x4, x5, x6, x7, x0, -x1, -x2, -x3)
    return bad or (2.0 * math.sqrt(p1 * p1 + p2 * p2 + p3 * p3) > translation_tol)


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
        if _is_bad(
            x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i], half_tan, angle_tol, translation_tol
        ):
            last_bad[i] = k


#: Every file whose code :data:`final_bad` and :data:`finish` compile (with ``jit.py``): their cache-name tag.
_SOURCES = (*SHARED_MODULES, __file__)
_TAG = source_tag(*_SOURCES)
_final_bad_py = numba.njit(_final_bad_py)

#: Entry points: the convergence test of a block's state ``x`` at sample ``k``
#: (``final_bad(x, last_bad, k, angle_tol, translation_tol)``) and the end of a
#: run (``finish(x, last_bad, n, angle_tol, translation_tol)``).
final_bad = cached_entry(_final_bad_py.py_func, _TAG)
finish = cached_entry(_finish_py, _TAG)


def block_buffers(
    nl: int, zrows: int, n_fields: int
) -> tuple[NDArray[np.uint64], NDArray[np.uint64], NDArray[np.float64], NDArray[np.float64]]:
    """A block's arrays of the hot loops, in one allocation at chosen cache-line offsets.

    Returns ``(k0s, k1s, z, S)``: the lanes' key words (``uint64``, ``nl``
    each), the normals ``(zrows, nl)`` and a fast loop's packed state
    (``n_fields * LANES``). Performance only: a load whose address equals that
    of a store still in flight in its low 12 bits ("4K aliasing") waits for it,
    and the hot loops store a row (1 KiB for 128 lanes) while loading another
    array's row at the next cache line; at unlucky relative offsets of
    separately allocated arrays that happened every iteration (measured on
    the 2-core AVX-512 Xeon: 4.6 to 7.4 ns per lane-step, by offset alone).
    Here the buffer starts on a cache line, and the keys and ``S`` lie half a
    1 KiB row (8 cache lines mod 16) away from ``z``, the farthest from it.
    """
    r = -(-nl // LANES) * LANES  # whole 1 KiB rows (of 128 lanes)
    zr = -(-(zrows * nl) // LANES) * LANES
    z_at = 2 * r + 64
    s_at = z_at + zr + 64
    raw = np.zeros(s_at + n_fields * LANES + 8)
    a = (raw.ctypes.data // 8) % 8
    shift = (8 - a) % 8  # start on a 64-byte cache line
    keys = raw[shift : shift + 2 * r].view(np.uint64)
    z = raw[shift + z_at : shift + z_at + zrows * nl].reshape(zrows, nl)
    S = raw[shift + s_at : shift + s_at + n_fields * LANES]
    return keys[:nl], keys[r : r + nl], z, S
