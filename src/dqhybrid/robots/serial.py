r"""Serial manipulators in unit dual quaternions: batched ``fkm`` and ``pose_jacobian``.

A chain of ``n`` one-degree-of-freedom joints (revolute or prismatic) given by
a Denavit–Hartenberg table, standard or modified (Craig), with a constant base
frame ``b`` and end effector ``e``:

.. math:: x(\theta) = b \, A_1(\theta_1) A_2(\theta_2) \cdots A_n(\theta_n) \, e

with, for joint ``i`` with parameters ``(\theta_{0,i}, d_i, a_i, \alpha_i)``::

    standard DH:  A_i = rot_z(theta_i) trans_z(d_i) trans_x(a_i) rot_x(alpha_i)
    modified DH:  A_i = rot_x(alpha_i) trans_x(a_i) rot_z(theta_i) trans_z(d_i)

where ``theta_i = theta_0,i + q_i`` for a revolute joint and ``d_i = d_0,i + q_i``
for a prismatic one (the DQ Robotics classes ``DQ_SerialManipulatorDH`` and
``DQ_SerialManipulatorMDH``). Poses use the reference-frame translation
``x = r + e 1/2 p r`` like the rest of :mod:`dqhybrid.algebra`; see
``docs/conventions.md``.

The pose Jacobian is DQ Robotics' ``vec8(x_dot) = J theta_dot``. Joint ``i``
moves along (or about) the line ``l_i = Ad(F_i) w`` with ``w = k`` (revolute)
or ``w = e k`` (prismatic), ``F_i`` the frame whose ``z`` axis is the joint's
axis (``F_i = b A_1 ... A_{i-1}`` for standard DH, ``b A_1 ... A_i`` for
modified DH), so that

.. math:: \frac{\partial x}{\partial \theta_i} = \tfrac12 \, l_i \, x,
          \qquad l_i = z_i + \varepsilon\, (p_i \times z_i)   \text{ (revolute)},
          \qquad l_i = \varepsilon\, z_i \text{ (prismatic)}

(``z_i`` the axis direction and ``p_i`` a point on it, both in the base's
reference frame: the Plücker coordinates of the axis).

Implementation note (why hand-written and compiled): no maintained Python
library offers batched dual-quaternion manipulator kinematics, and DQ
Robotics evaluates one configuration per call. Every joint transform is
affine in ``(cos(q/2), sin(q/2))`` (revolute) or ``(1, q)`` (prismatic) with
constant dual-quaternion coefficients, computed once with
:mod:`dqhybrid.algebra` (the base folded into the first joint). The per-row
kernel below then needs only those two numbers (computed for the whole
batch first by a vectorised half-angle sine/cosine), the products of
:func:`dqhybrid.algebra._kernels.qmul` and the axis lines; it is compiled
with numba and looped over the batch (in parallel threads for large
batches). Pure numpy over the batch was measured at ~2.9 us per 6-joint
configuration, slower than DQ Robotics' ~4 us per single call allows for
the 20x target; the compiled path takes ~0.18 us on one thread
(``benchmarks/bench_kinematics.py``). Numba compiles the kernels on first
use (a few seconds) and caches them on disk.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as _K
from dqhybrid.algebra import mul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.jit import cached_entry, compile_functions, source_tag

__all__ = ["SerialManipulator", "REVOLUTE", "PRISMATIC", "PARALLEL_MIN_BATCH"]

#: Joint-type names. DQ Robotics' table rows use 0 (revolute) and 1 (prismatic).
REVOLUTE = "revolute"
PRISMATIC = "prismatic"
_TYPE_CODES = {0: REVOLUTE, 1: PRISMATIC}

#: Batches with at least this many configurations run the compiled kernel on
#: numba's thread pool (``NUMBA_NUM_THREADS`` threads); smaller ones run on the
#: calling thread. Both give bit-identical results (each row is independent).
PARALLEL_MIN_BATCH = 4096

# Only one parallel launch at a time: numba's "workqueue" threading layer is
# not thread-safe, so concurrent callers (threads of a dask worker, say) fall
# back to the serial kernel instead of waiting or crashing.
_PARALLEL_LOCK = threading.Lock()


# ---------------------------------------------------------------------------
# Compiled per-row kernels
# ---------------------------------------------------------------------------

_JIT: dict[str, Any] = {"nogil": True, "cache": True, "error_model": "numpy", "fastmath": {"contract"}}
_F = NDArray[np.float64]
_Dq = tuple[float, float, float, float, float, float, float, float]

# The algebra's component kernels, compiled by the one compile helper (one
# definition of the product) and inlined into the row kernels at numba's IR
# level, so they are compiled with the kernels' flags (FMA contraction).
_J = compile_functions(_K, inline="always")
_qmul = _J["qmul"]
_dqmul = _J["dqmul"]


# Half-angle sine and cosine for every revolute joint of the batch at once.
# Hand-written because libm's sin/cos (numpy's float64 ufuncs too) run one
# value at a time at ~10 ns each and were 60 % of the kernel's time; this
# branch-free loop is vectorised by LLVM (~2 ns per pair) and is accurate to
# about 1 ulp. Range reduction: Cody–Waite with pi/2 split into 27-bit pieces
# (k * piece exact for |k| < 2**26), Taylor polynomials on |r| <= pi/4 (the
# first neglected terms are below 1e-19). |h| above _SINCOS_MAX goes to libm.
_PIO2_1 = 1.570796325802803  # 0x1.921fb54p+0
_PIO2_2 = 9.920935739593517e-10  # 0x1.10b461p-30
_PIO2_3 = 5.721188726109832e-18  # pi/2 - _PIO2_1 - _PIO2_2, to 4e-35
_TWO_OVER_PI = 0.6366197723675814
_SINCOS_MAX = 1e6
_INV_FACT = tuple(1.0 / math.factorial(k) for k in range(21))
_S3, _S5, _S7, _S9, _S11, _S13, _S15, _S17 = ((-1) ** j * _INV_FACT[2 * j + 1] for j in range(1, 9))
_C2, _C4, _C6, _C8, _C10, _C12, _C14, _C16, _C18 = ((-1) ** j * _INV_FACT[2 * j] for j in range(1, 10))


@numba.njit(**_JIT)
def _half_angle_cos_sin(theta: _F, c_out: _F, s_out: _F) -> None:
    """``c_out = cos(theta / 2)``, ``s_out = sin(theta / 2)`` elementwise on flat arrays."""
    for i in range(theta.shape[0]):
        x = 0.5 * theta[i]
        k = np.floor(x * _TWO_OVER_PI + 0.5)
        r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
        r2 = r * r
        s = r + r * r2 * (
            _S3 + r2 * (_S5 + r2 * (_S7 + r2 * (_S9 + r2 * (_S11 + r2 * (_S13 + r2 * (_S15 + r2 * _S17))))))
        )
        c_tail = _C10 + r2 * (_C12 + r2 * (_C14 + r2 * (_C16 + r2 * _C18)))
        c = 1.0 + r2 * (_C2 + r2 * (_C4 + r2 * (_C6 + r2 * (_C8 + r2 * c_tail))))
        q = k - 4.0 * np.floor(0.25 * k)  # quadrant 0..3
        odd = (q == 1.0) | (q == 3.0)
        cq = s if odd else c
        sq = c if odd else s
        c_out[i] = -cq if (q == 1.0) | (q == 2.0) else cq
        s_out[i] = -sq if q >= 2.0 else sq
    for i in range(theta.shape[0]):  # rare: huge angles, where the reduction above loses accuracy
        x = 0.5 * theta[i]
        if abs(x) > _SINCOS_MAX:
            c_out[i] = np.cos(x)
            s_out[i] = np.sin(x)


@numba.njit(inline="always")
def _joint(coef_c: _F, coef_s: _F, i: int, u: float, v: float) -> _Dq:
    """Joint ``i``'s dual quaternion ``coef_c u + coef_s v``."""
    return (
        coef_c[i, 0] * u + coef_s[i, 0] * v,
        coef_c[i, 1] * u + coef_s[i, 1] * v,
        coef_c[i, 2] * u + coef_s[i, 2] * v,
        coef_c[i, 3] * u + coef_s[i, 3] * v,
        coef_c[i, 4] * u + coef_s[i, 4] * v,
        coef_c[i, 5] * u + coef_s[i, 5] * v,
        coef_c[i, 6] * u + coef_s[i, 6] * v,
        coef_c[i, 7] * u + coef_s[i, 7] * v,
    )


@numba.njit(inline="always")
def _store(out: _F, p0: float, p1: float, p2: float, p3: float, p4: float, p5: float, p6: float, p7: float) -> None:
    out[0] = p0
    out[1] = p1
    out[2] = p2
    out[3] = p3
    out[4] = p4
    out[5] = p5
    out[6] = p6
    out[7] = p7


@numba.njit(inline="always")
def _chain_row(u: _F, v: _F, coef_c: _F, coef_s: _F, base: _F, eff: _F, out: _F) -> None:
    """Frames ``out[0] = b``, ``out[k] = b A_1 .. A_k``, ``out[n+1] = out[n] e``; ``out (n+2, 8)``."""
    n = u.shape[0]
    _store(out[0], base[0], base[1], base[2], base[3], base[4], base[5], base[6], base[7])
    p0, p1, p2, p3, p4, p5, p6, p7 = _joint(coef_c, coef_s, 0, u[0], v[0])
    _store(out[1], p0, p1, p2, p3, p4, p5, p6, p7)
    for i in range(1, n):
        a0, a1, a2, a3, a4, a5, a6, a7 = _joint(coef_c, coef_s, i, u[i], v[i])
        p0, p1, p2, p3, p4, p5, p6, p7 = _dqmul(p0, p1, p2, p3, p4, p5, p6, p7, a0, a1, a2, a3, a4, a5, a6, a7)
        _store(out[i + 1], p0, p1, p2, p3, p4, p5, p6, p7)
    p0, p1, p2, p3, p4, p5, p6, p7 = _dqmul(
        p0, p1, p2, p3, p4, p5, p6, p7, eff[0], eff[1], eff[2], eff[3], eff[4], eff[5], eff[6], eff[7]
    )
    _store(out[n + 1], p0, p1, p2, p3, p4, p5, p6, p7)


@numba.njit(inline="always")
def _fkm_row(u: _F, v: _F, coef_c: _F, coef_s: _F, eff: _F, upto: int, apply_eff: bool, out: _F) -> None:
    """``out = b A_1 .. A_upto [e]`` for ``upto >= 1``; ``out (8,)``."""
    p0, p1, p2, p3, p4, p5, p6, p7 = _joint(coef_c, coef_s, 0, u[0], v[0])
    for i in range(1, upto):
        a0, a1, a2, a3, a4, a5, a6, a7 = _joint(coef_c, coef_s, i, u[i], v[i])
        p0, p1, p2, p3, p4, p5, p6, p7 = _dqmul(p0, p1, p2, p3, p4, p5, p6, p7, a0, a1, a2, a3, a4, a5, a6, a7)
    if apply_eff:
        p0, p1, p2, p3, p4, p5, p6, p7 = _dqmul(
            p0, p1, p2, p3, p4, p5, p6, p7, eff[0], eff[1], eff[2], eff[3], eff[4], eff[5], eff[6], eff[7]
        )
    _store(out, p0, p1, p2, p3, p4, p5, p6, p7)


@numba.njit(inline="always")
def _fkm_jac_row(
    u: _F,
    v: _F,
    coef_c: _F,
    coef_s: _F,
    revolute: NDArray[np.bool_],
    base: _F,
    eff: _F,
    modified: bool,
    x_out: _F,
    jac: _F,
) -> None:
    """``x_out (8,) = fkm``; ``jac (8, n)`` its pose Jacobian. ``jac`` also holds scratch frames."""
    n = u.shape[0]
    # Pass 1: prefix products. Column i of ``jac`` temporarily holds the frame
    # F_i whose z axis is joint i's axis.
    f0, f1, f2, f3, f4, f5, f6, f7 = base[0], base[1], base[2], base[3], base[4], base[5], base[6], base[7]
    p0, p1, p2, p3, p4, p5, p6, p7 = _joint(coef_c, coef_s, 0, u[0], v[0])
    for i in range(n):
        if i > 0:
            f0, f1, f2, f3, f4, f5, f6, f7 = p0, p1, p2, p3, p4, p5, p6, p7
            a0, a1, a2, a3, a4, a5, a6, a7 = _joint(coef_c, coef_s, i, u[i], v[i])
            p0, p1, p2, p3, p4, p5, p6, p7 = _dqmul(p0, p1, p2, p3, p4, p5, p6, p7, a0, a1, a2, a3, a4, a5, a6, a7)
        if modified:
            f0, f1, f2, f3, f4, f5, f6, f7 = p0, p1, p2, p3, p4, p5, p6, p7
        jac[0, i] = f0
        jac[1, i] = f1
        jac[2, i] = f2
        jac[3, i] = f3
        jac[4, i] = f4
        jac[5, i] = f5
        jac[6, i] = f6
        jac[7, i] = f7
    x0, x1, x2, x3, x4, x5, x6, x7 = _dqmul(
        p0, p1, p2, p3, p4, p5, p6, p7, eff[0], eff[1], eff[2], eff[3], eff[4], eff[5], eff[6], eff[7]
    )
    _store(x_out, x0, x1, x2, x3, x4, x5, x6, x7)
    # Pass 2: column i = 1/2 vec8(l_i x), l_i the Plücker line of axis i.
    for i in range(n):
        w = jac[0, i]
        rx = jac[1, i]
        ry = jac[2, i]
        rz = jac[3, i]
        # Axis direction z_i = R(r) e_z, halved (the 1/2 of the column).
        zx = rx * rz + w * ry
        zy = ry * rz - w * rx
        zz = 0.5 - (rx * rx + ry * ry)
        if revolute[i]:
            # Point on the axis: p = 2 d r* (vector part).
            _, px, py, pz = _qmul(jac[4, i], jac[5, i], jac[6, i], jac[7, i], w, -rx, -ry, -rz)
            px = 2.0 * px
            py = 2.0 * py
            pz = 2.0 * pz
            mx = py * zz - pz * zy
            my = pz * zx - px * zz
            mz = px * zy - py * zx
            c0, c1, c2, c3 = _qmul(0.0, zx, zy, zz, x0, x1, x2, x3)
            d0, d1, d2, d3 = _qmul(0.0, zx, zy, zz, x4, x5, x6, x7)
            e0, e1, e2, e3 = _qmul(0.0, mx, my, mz, x0, x1, x2, x3)
            jac[0, i] = c0
            jac[1, i] = c1
            jac[2, i] = c2
            jac[3, i] = c3
            jac[4, i] = d0 + e0
            jac[5, i] = d1 + e1
            jac[6, i] = d2 + e2
            jac[7, i] = d3 + e3
        else:
            e0, e1, e2, e3 = _qmul(0.0, zx, zy, zz, x0, x1, x2, x3)
            jac[0, i] = 0.0
            jac[1, i] = 0.0
            jac[2, i] = 0.0
            jac[3, i] = 0.0
            jac[4, i] = e0
            jac[5, i] = e1
            jac[6, i] = e2
            jac[7, i] = e3


# One loop each, serial and parallel, around the same row kernels (kept as two
# functions rather than one compiled twice so that numba's on-disk cache never
# mixes the two). They compile the algebra's product into themselves, so their
# cache names carry the hash of both files (numba's cache notices edits of
# this file only).
def _chain_serial_py(u: _F, v: _F, coef_c: _F, coef_s: _F, base: _F, eff: _F, out: _F) -> None:
    for b in range(u.shape[0]):
        _chain_row(u[b], v[b], coef_c, coef_s, base, eff, out[b])


def _fkm_serial_py(u: _F, v: _F, coef_c: _F, coef_s: _F, eff: _F, upto: int, apply_eff: bool, out: _F) -> None:
    for b in range(u.shape[0]):
        _fkm_row(u[b], v[b], coef_c, coef_s, eff, upto, apply_eff, out[b])


def _fkm_parallel_py(u: _F, v: _F, coef_c: _F, coef_s: _F, eff: _F, upto: int, apply_eff: bool, out: _F) -> None:
    for b in numba.prange(u.shape[0]):
        _fkm_row(u[b], v[b], coef_c, coef_s, eff, upto, apply_eff, out[b])


def _fkm_jac_serial_py(
    u: _F,
    v: _F,
    coef_c: _F,
    coef_s: _F,
    revolute: NDArray[np.bool_],
    base: _F,
    eff: _F,
    modified: bool,
    x_out: _F,
    jac: _F,
) -> None:
    for b in range(u.shape[0]):
        _fkm_jac_row(u[b], v[b], coef_c, coef_s, revolute, base, eff, modified, x_out[b], jac[b])


def _fkm_jac_parallel_py(
    u: _F,
    v: _F,
    coef_c: _F,
    coef_s: _F,
    revolute: NDArray[np.bool_],
    base: _F,
    eff: _F,
    modified: bool,
    x_out: _F,
    jac: _F,
) -> None:
    for b in numba.prange(u.shape[0]):
        _fkm_jac_row(u[b], v[b], coef_c, coef_s, revolute, base, eff, modified, x_out[b], jac[b])


#: Every file whose code the loops compile (with ``jit.py``): their cache-name tag.
_SOURCES = (_K, __file__)
_TAG = source_tag(*_SOURCES)
_chain_serial = cached_entry(_chain_serial_py, _TAG, fastmath=_JIT["fastmath"], name="_chain_serial")
_fkm_serial = cached_entry(_fkm_serial_py, _TAG, fastmath=_JIT["fastmath"], name="_fkm_serial")
_fkm_parallel = cached_entry(_fkm_parallel_py, _TAG, fastmath=_JIT["fastmath"], name="_fkm_parallel", parallel=True)
_fkm_jac_serial = cached_entry(_fkm_jac_serial_py, _TAG, fastmath=_JIT["fastmath"], name="_fkm_jac_serial")
_fkm_jac_parallel = cached_entry(
    _fkm_jac_parallel_py, _TAG, fastmath=_JIT["fastmath"], name="_fkm_jac_parallel", parallel=True
)


def _run(serial: Callable[..., None], parallel: Callable[..., None], n_rows: int, *args: Any) -> None:
    if n_rows >= PARALLEL_MIN_BATCH and _PARALLEL_LOCK.acquire(blocking=False):
        try:
            parallel(*args)
        finally:
            _PARALLEL_LOCK.release()
    else:
        serial(*args)


# ---------------------------------------------------------------------------
# Constant coefficients of the joint transforms
# ---------------------------------------------------------------------------


def _dq_rot_z(angle: float) -> NDArray[np.float64]:
    return np.array([np.cos(angle / 2), 0, 0, np.sin(angle / 2), 0, 0, 0, 0])


def _dq_rot_x(angle: float) -> NDArray[np.float64]:
    return np.array([np.cos(angle / 2), np.sin(angle / 2), 0, 0, 0, 0, 0, 0])


def _dq_trans(x: float, y: float, z: float) -> NDArray[np.float64]:
    return np.array([1.0, 0, 0, 0, 0, x / 2, y / 2, z / 2])


def _joint_coefficients(
    theta0: float, d: float, a: float, alpha: float, joint_type: str, convention: str, left: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(coef_c, coef_s)`` with ``A(q) = coef_c u + coef_s v``.

    ``u, v = cos(q/2), sin(q/2)`` (revolute) or ``1, q`` (prismatic). The
    joint motion ``M(q) = rot_z(theta) trans_z(d)`` is itself affine in
    ``(u, v)``; ``left`` (the base, for the first joint) multiplies from the
    left.
    """
    c, s = np.cos(theta0 / 2), np.sin(theta0 / 2)
    if joint_type == REVOLUTE:
        # rot_z(t) trans_z(d) = cos(t/2) m_c + sin(t/2) m_s with t = theta0 + q.
        m_c = np.array([1.0, 0, 0, 0, 0, 0, 0, d / 2])
        m_s = np.array([0.0, 0, 0, 1, -d / 2, 0, 0, 0])
        motion_c = c * m_c + s * m_s
        motion_s = c * m_s - s * m_c
    else:
        motion_c = mul(_dq_rot_z(theta0), _dq_trans(0.0, 0.0, d))
        motion_s = np.array([0.0, 0, 0, 0, -s / 2, 0, 0, c / 2])
    link = mul(_dq_trans(a, 0.0, 0.0), _dq_rot_x(alpha))
    if convention == "standard":
        coef_c, coef_s = mul(motion_c, link), mul(motion_s, link)
    else:
        link = mul(_dq_rot_x(alpha), _dq_trans(a, 0.0, 0.0))
        coef_c, coef_s = mul(link, motion_c), mul(link, motion_s)
    return mul(left, coef_c), mul(left, coef_s)


def _read_only(arr: RealArrayLike) -> NDArray[np.float64]:
    arr = np.array(arr, dtype=np.float64)
    arr.setflags(write=False)
    return arr


def _as_row(value: RealArrayLike, name: str, n: int | None) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"Expected {name} to be array-like of real numbers, got {type(value).__name__}") from exc
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"Expected {name} to have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Expected {name} to contain only finite values, got NaN or inf")
    return arr


def _as_joint_types(joint_types: Sequence[str | int | float] | NDArray[Any] | None, n: int) -> tuple[str, ...]:
    if joint_types is None:
        return (REVOLUTE,) * n
    if isinstance(joint_types, str):
        raise TypeError(
            f"Expected joint_types to be a sequence of {n} of 'revolute'/'prismatic' (or 0/1), "
            f"got the string {joint_types!r}"
        )
    types = list(np.asarray(joint_types, dtype=object).ravel()) if np.ndim(joint_types) else None
    if types is None or len(types) != n:
        raise ValueError(f"Expected joint_types to have {n} entries, got {joint_types!r}")
    out = []
    for k, t in enumerate(types):
        if isinstance(t, str) and t.lower() in (REVOLUTE, PRISMATIC):
            out.append(t.lower())
        elif not isinstance(t, str) and float(t) in _TYPE_CODES:
            out.append(_TYPE_CODES[int(float(t))])
        else:
            raise ValueError(f"Expected joint_types[{k}] to be 'revolute', 'prismatic', 0 or 1, got {t!r}")
    return tuple(out)


def _as_pose(value: RealArrayLike | None, name: str) -> NDArray[np.float64]:
    if value is None:
        return np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    x = as_dq(value, name)
    if x.shape != (8,):
        raise ValueError(f"Expected {name} to have shape (8,), got {x.shape}")
    check_unit_dq(x, name)
    return x.copy()


# ---------------------------------------------------------------------------
# The public class
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SerialManipulator:
    r"""A serial chain of revolute/prismatic joints from a (modified) DH table.

    Build it with :meth:`from_dh` or :meth:`from_dh_table`; the fields are
    read-only arrays. It satisfies :class:`dqhybrid.robots.Manipulator`
    (``lower_joint_limits`` / ``upper_joint_limits`` are the rows of
    ``joint_limits``, ``∓inf`` without limits).

    Attributes
    ----------
    theta_offset, d, a, alpha : ndarray, shape (n,)
        DH parameters: joint-angle offset (rad), link offset ``d`` (m), link
        length ``a`` (m), link twist ``alpha`` (rad). A revolute joint's angle is
        ``theta_offset + q``; a prismatic joint's offset is ``d + q``.
    joint_types : tuple of str, length n
        ``"revolute"`` or ``"prismatic"`` per joint.
    convention : {"standard", "modified"}
        Standard DH ``rot_z trans_z trans_x rot_x`` or modified (Craig)
        DH ``rot_x trans_x rot_z trans_z``.
    base : ndarray, shape (8,)
        Unit dual quaternion of the first joint's frame in the world (DQ
        Robotics' ``reference_frame``).
    effector : ndarray, shape (8,)
        Unit dual quaternion of the end effector in the last link's frame.
    joint_limits : ndarray, shape (2, n), or None
        ``[lower, upper]`` per joint (rad or m; ``±inf`` allowed).
    name : str
        A label for plots and reports.

    Examples
    --------
    >>> import numpy as np
    >>> planar = SerialManipulator.from_dh([0, 0], [0, 0], [1.0, 1.0], [0, 0])
    >>> planar.fkm([0.0, np.pi / 2]).round(6)
    array([0.707107, 0.      , 0.      , 0.707107, 0.      , 0.707107,
           0.      , 0.      ])
    """

    theta_offset: NDArray[np.float64]
    d: NDArray[np.float64]
    a: NDArray[np.float64]
    alpha: NDArray[np.float64]
    joint_types: tuple[str, ...] = None  # type: ignore[assignment]  # None: set in __post_init__
    convention: str = "standard"
    base: NDArray[np.float64] = None  # type: ignore[assignment]  # None: set in __post_init__
    effector: NDArray[np.float64] = None  # type: ignore[assignment]  # None: set in __post_init__
    joint_limits: NDArray[np.float64] | None = None
    name: str = "serial manipulator"
    _coef_c: NDArray[np.float64] = field(init=False, repr=False)
    _coef_s: NDArray[np.float64] = field(init=False, repr=False)
    _revolute: NDArray[np.bool_] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.convention not in ("standard", "modified"):
            raise ValueError(f"Expected convention to be 'standard' or 'modified', got {self.convention!r}")
        theta_offset = _as_row(self.theta_offset, "theta_offset", None)
        n = theta_offset.shape[0]
        if n == 0:
            raise ValueError("Expected at least one joint, got theta_offset of shape (0,)")
        d = _as_row(self.d, "d", n)
        a = _as_row(self.a, "a", n)
        alpha = _as_row(self.alpha, "alpha", n)
        types = _as_joint_types(self.joint_types, n)
        base = _as_pose(self.base, "base")
        effector = _as_pose(self.effector, "effector")
        limits = self._check_limits(self.joint_limits, n)
        if not isinstance(self.name, str):
            raise TypeError(f"Expected name to be a str, got {type(self.name).__name__}")
        coef_c = np.empty((n, 8))
        coef_s = np.empty((n, 8))
        for i in range(n):
            left = base if i == 0 else np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
            coef_c[i], coef_s[i] = _joint_coefficients(
                theta_offset[i], d[i], a[i], alpha[i], types[i], self.convention, left
            )
        revolute = np.array([t == REVOLUTE for t in types])
        for key, value in (
            ("theta_offset", theta_offset),
            ("d", d),
            ("a", a),
            ("alpha", alpha),
            ("base", base),
            ("effector", effector),
            ("_coef_c", coef_c),
            ("_coef_s", coef_s),
        ):
            object.__setattr__(self, key, _read_only(value))
        revolute.setflags(write=False)
        object.__setattr__(self, "_revolute", revolute)
        object.__setattr__(self, "joint_types", types)
        object.__setattr__(self, "joint_limits", limits)

    @staticmethod
    def _check_limits(limits: RealArrayLike | None, n: int) -> NDArray[np.float64] | None:
        if limits is None:
            return None
        try:
            arr = np.array(limits, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"Expected joint_limits to be (lower, upper) arrays of shape ({n},), got {type(limits).__name__}"
            ) from exc
        if arr.shape != (2, n):
            raise ValueError(f"Expected joint_limits to have shape (2, {n}) as [lower, upper], got {arr.shape}")
        if np.any(np.isnan(arr)):
            raise ValueError("Expected joint_limits to contain no NaN")
        bad = np.flatnonzero(arr[0] > arr[1])
        if bad.size:
            k = int(bad[0])
            raise ValueError(
                f"Expected joint_limits lower <= upper, got lower {arr[0, k]} > upper {arr[1, k]} at joint {k}"
            )
        arr.setflags(write=False)
        return arr

    # -- construction -------------------------------------------------------

    @classmethod
    def from_dh(
        cls,
        theta_offset: RealArrayLike,
        d: RealArrayLike,
        a: RealArrayLike,
        alpha: RealArrayLike,
        joint_types: Sequence[str | int | float] | NDArray[Any] | None = None,
        *,
        convention: str = "standard",
        base: RealArrayLike | None = None,
        effector: RealArrayLike | None = None,
        joint_limits: RealArrayLike | None = None,
        name: str = "serial manipulator",
    ) -> SerialManipulator:
        """A manipulator from the columns of a DH table.

        Parameters
        ----------
        theta_offset, d, a, alpha : array_like, shape (n,)
            Joint-angle offsets (rad), link offsets (m), link lengths (m), link
            twists (rad).
        joint_types : sequence of n str or int, optional
            ``"revolute"``/``"prismatic"`` or DQ Robotics' codes ``0``/``1``.
            Default: all revolute.
        convention : {"standard", "modified"}, keyword-only
            Standard DH (``DQ_SerialManipulatorDH``) or modified, Craig's, DH
            (``DQ_SerialManipulatorMDH``).
        base, effector : array_like, shape (8,), optional
            Unit dual quaternions; identity by default.
        joint_limits : array_like, shape (2, n), optional
            ``[lower, upper]``.
        name : str
        """
        given: dict[str, Any] = dict(  # array-likes, which __post_init__ checks and converts
            theta_offset=theta_offset,
            d=d,
            a=a,
            alpha=alpha,
            joint_types=joint_types,
            convention=convention,
            base=base,
            effector=effector,
            joint_limits=joint_limits,
            name=name,
        )
        return cls(**given)

    @classmethod
    def from_dh_table(cls, table: RealArrayLike, *, convention: str = "standard", **kwargs: Any) -> SerialManipulator:
        """A manipulator from a DQ Robotics-style table of shape ``(4, n)`` or ``(5, n)``.

        Rows: ``theta_offset, d, a, alpha`` and optionally the joint types
        (``0`` revolute, ``1`` prismatic). Keyword arguments as in :meth:`from_dh`.
        """
        try:
            arr = np.asarray(table, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"Expected table to be a real array of shape (4, n) or (5, n), got {type(table).__name__}"
            ) from exc
        if arr.ndim != 2 or arr.shape[0] not in (4, 5):
            raise ValueError(f"Expected table to have shape (4, n) or (5, n), got {arr.shape}")
        types = arr[4] if arr.shape[0] == 5 else None
        return cls.from_dh(arr[0], arr[1], arr[2], arr[3], types, convention=convention, **kwargs)

    # -- properties -------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.theta_offset.shape[0])

    @property
    def dh_table(self) -> NDArray[np.float64]:
        """The table ``(5, n)``: rows ``theta_offset, d, a, alpha, type`` (0 revolute, 1 prismatic)."""
        types = np.array([0.0 if t == REVOLUTE else 1.0 for t in self.joint_types])
        return np.stack([self.theta_offset, self.d, self.a, self.alpha, types])

    @property
    def lower_joint_limits(self) -> NDArray[np.float64]:
        """Lower joint limits ``(n,)``, read-only: ``joint_limits[0]``, or ``-inf`` without limits."""
        return self._limit_row(0, -np.inf)

    @property
    def upper_joint_limits(self) -> NDArray[np.float64]:
        """Upper joint limits ``(n,)``, read-only: ``joint_limits[1]``, or ``+inf`` without limits."""
        return self._limit_row(1, np.inf)

    def _limit_row(self, row: int, unbounded: float) -> NDArray[np.float64]:
        if self.joint_limits is None:
            out = np.full(self.n_joints, unbounded)
            out.setflags(write=False)
            return out
        return self.joint_limits[row]  # a view of the read-only table: read-only too

    # -- validation -------------------------------------------------------

    def check_joints(self, theta: RealArrayLike, name: str = "theta") -> NDArray[np.float64]:
        """Return ``theta`` as a float64 array ``(..., n)``, or raise.

        Raises
        ------
        TypeError
            If ``theta`` is not array-like of real numbers.
        ValueError
            If its last axis is not ``n`` or it has NaN/inf.
        """
        n = self.n_joints
        try:
            arr = np.asarray(theta, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"Expected {name} to be array-like of real numbers with shape (..., {n}), got {type(theta).__name__}"
            ) from exc
        if arr.ndim == 0 or arr.shape[-1] != n:
            raise ValueError(f"Expected {name} to have shape (..., {n}) for {n} joints, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"Expected {name} to contain only finite values, got NaN or inf")
        return arr

    def within_joint_limits(self, theta: RealArrayLike, *, atol: float = 0.0) -> NDArray[np.bool_]:
        """Boolean ``(...)``: every joint within ``[lower - atol, upper + atol]`` (all True without limits)."""
        theta = self.check_joints(theta)
        if self.joint_limits is None:
            return np.ones(theta.shape[:-1], dtype=bool)
        lo, hi = self.joint_limits
        return np.all((theta >= lo - atol) & (theta <= hi + atol), axis=-1)

    def check_joint_limits(self, theta: RealArrayLike, name: str = "theta") -> NDArray[np.float64]:
        """Return validated ``theta (..., n)``; ``ValueError`` naming the first joint out of its limits."""
        theta = self.check_joints(theta, name)
        if self.joint_limits is None:
            return theta
        lo, hi = self.joint_limits
        bad = (theta < lo) | (theta > hi)
        if np.any(bad):
            idx = np.argwhere(bad)[0]
            k = int(idx[-1])
            raise ValueError(
                f"Expected {name} within the joint limits, got {name}{list(map(int, idx))} = "
                f"{theta[tuple(idx)]:.6g} outside [{lo[k]:.6g}, {hi[k]:.6g}] of joint {k}"
            )
        return theta

    def clip_to_joint_limits(self, theta: RealArrayLike) -> NDArray[np.float64]:
        """``theta (..., n)`` clipped into the joint limits (a copy; unchanged without limits)."""
        theta = self.check_joints(theta)
        if self.joint_limits is None:
            return theta.copy()
        return np.clip(theta, self.joint_limits[0], self.joint_limits[1])

    # -- kinematics -------------------------------------------------------

    def _rows(self, theta: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], tuple[int, ...]]:
        """``(u, v, batch)``: the joint transforms' weights ``(N, n)`` (see ``_joint_coefficients``)."""
        theta = self.check_joints(theta)
        batch = theta.shape[:-1]
        rows = np.ascontiguousarray(theta.reshape(-1, self.n_joints))
        u = np.empty(rows.shape)
        v = np.empty(rows.shape)
        _half_angle_cos_sin(rows.reshape(-1), u.reshape(-1), v.reshape(-1))
        if not self._revolute.all():
            prismatic = ~self._revolute
            u[:, prismatic] = 1.0
            v[:, prismatic] = rows[:, prismatic]
        return u, v, batch

    def fkm(self, theta: RealArrayLike, upto: int | None = None) -> NDArray[np.float64]:
        r"""Forward kinematics: end-effector poses ``x = b A_1 .. A_n e``.

        Parameters
        ----------
        theta : array_like, shape (..., n)
            Joint values (rad for revolute, m for prismatic joints).
        upto : int, optional
            ``0 <= upto <= n``: the pose ``b A_1 .. A_upto`` of link ``upto``'s
            frame, with the effector applied only when ``upto == n`` (as DQ
            Robotics' ``fkm(q, upto - 1)``). ``None`` (default) is ``n``.

        Returns
        -------
        ndarray, shape (..., 8)
            Unit dual quaternions ``[w, x, y, z, w', x', y', z']``, translation
            in the reference frame (``x = r + e 1/2 p r``).

        See Also
        --------
        chain_poses : every link frame at once.
        fkm_and_pose_jacobian : pose and Jacobian in one pass.
        """
        u, v, batch = self._rows(theta)
        n = self.n_joints
        if upto is None:
            upto = n
        if isinstance(upto, bool) or not isinstance(upto, (int, np.integer)) or not 0 <= upto <= n:
            raise ValueError(f"Expected upto to be an int in [0, {n}], got {upto!r}")
        if upto == 0:
            return np.broadcast_to(self.base, batch + (8,)).copy()
        out = np.empty((u.shape[0], 8))
        _run(
            _fkm_serial,
            _fkm_parallel,
            u.shape[0],
            u,
            v,
            self._coef_c,
            self._coef_s,
            self.effector,
            int(upto),
            bool(upto == n),
            out,
        )
        return out.reshape(batch + (8,))

    def fkm_into(self, theta: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """``out (8,) = fkm(theta)`` for one configuration ``theta (n,)`` (float64, contiguous), unchecked.

        The per-sample path of a loop that already checked its joints (the torque-level plant):
        the same compiled arithmetic as :meth:`fkm` without its checks and allocations.
        """
        u = np.empty((1, self.n_joints))
        v = np.empty((1, self.n_joints))
        _half_angle_cos_sin(theta, u[0], v[0])
        if not self._revolute.all():
            prismatic = ~self._revolute
            u[0, prismatic] = 1.0
            v[0, prismatic] = theta[prismatic]
        _fkm_serial(u, v, self._coef_c, self._coef_s, self.effector, self.n_joints, True, out.reshape(1, 8))

    def chain_poses(self, theta: RealArrayLike) -> NDArray[np.float64]:
        """Every frame along the chain, shape ``(..., n + 2, 8)``.

        Index ``0`` is the base ``b``, index ``k`` (``1..n``) the frame of link
        ``k``, ``b A_1 .. A_k``, and index ``n + 1`` the end effector
        (``fkm(theta)``). The translations are the polyline a plot draws.
        """
        u, v, batch = self._rows(theta)
        n = self.n_joints
        out = np.empty((u.shape[0], n + 2, 8))
        _chain_serial(u, v, self._coef_c, self._coef_s, self.base, self.effector, out)
        return out.reshape(batch + (n + 2, 8))

    def fkm_and_pose_jacobian(self, theta: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r"""``fkm(theta)`` and ``pose_jacobian(theta)`` from one pass over the chain.

        Returns
        -------
        x : ndarray, shape (..., 8)
        jacobian : ndarray, shape (..., 8, n)
        """
        u, v, batch = self._rows(theta)
        n = self.n_joints
        x = np.empty((u.shape[0], 8))
        jac = np.empty((u.shape[0], 8, n))
        _run(
            _fkm_jac_serial,
            _fkm_jac_parallel,
            u.shape[0],
            u,
            v,
            self._coef_c,
            self._coef_s,
            self._revolute,
            self.base,
            self.effector,
            self.convention == "modified",
            x,
            jac,
        )
        return x.reshape(batch + (8,)), jac.reshape(batch + (8, n))

    def pose_jacobian(self, theta: RealArrayLike) -> NDArray[np.float64]:
        r"""Analytic pose Jacobian ``J`` with ``vec8(x_dot) = J theta_dot`` (DQ Robotics' definition).

        Column ``i`` is ``1/2 vec8(l_i x)``, ``l_i`` the Plücker line of joint
        ``i``'s axis (``z_i + e p_i x z_i`` revolute, ``e z_i`` prismatic) in the
        base's reference frame; see the module docstring.

        Parameters
        ----------
        theta : array_like, shape (..., n)

        Returns
        -------
        ndarray, shape (..., 8, n)
            Rows in ``vec8`` order ``[w, x, y, z, w', x', y', z']``.

        Examples
        --------
        >>> robot = SerialManipulator.from_dh([0.0], [0.0], [1.0], [0.0])
        >>> robot.pose_jacobian([0.0])[:, 0]  # 1/2 k x at x = 1 + e 1/2 i
        array([0.  , 0.  , 0.  , 0.5 , 0.  , 0.  , 0.25, 0.  ])
        """
        return self.fkm_and_pose_jacobian(theta)[1]
