# mypy: allow-untyped-defs
r"""Per-element kernels of the moving references, shared by their numpy ``sample`` and the compiled backend.

A reference kernel writes ``r = [x_d (8), xi_d (6), xi_d' (6)]`` at time ``t``
(:data:`dqhybrid.systems.reference.REFERENCE_SIZE`), ``x_d' = 1/2 x_d xi_d``.

**Piecewise references** (:class:`~dqhybrid.systems.Waypoints`,
:class:`~dqhybrid.systems.SampledTrajectory`): on segment ``k``, ``t`` in
``[t_k, t_{k+1}]``, ``tau = (t - t_k) / D``, ``D = t_{k+1} - t_k``::

    x_d = P_k exp(f1(tau) A_k) exp(f2(tau) W_k) exp(f3(tau) B_k)

with ``W_k = log(P_k^* P_{k+1})`` (the sign-preserving log: the samples' signs are
kept) and ``A_k``, ``B_k`` pure dual quaternions fixed per segment. Each factor
commutes with its own derivative, so with ``D_j = f_j' C_j``, ``F_j = f_j'' C_j``,
``G = E2 E3`` and ``Ad_g v = g^* v g``, the body velocity in ``tau`` and its rate are
closed forms (no differential of ``exp``)::

    V  = x_d^* dx_d/dtau = Ad_G D1 + Ad_E3 D2 + D3
    V' = Ad_G F1 + [Ad_G D1, Ad_E3 D2 + D3] + Ad_E3 F2 + [Ad_E3 D2, D3] + F3

(``[a, b] = a b - b a``), and ``xi_d = 2 V / D``, ``xi_d' = 2 V' / D^2``.

* Hermite timing (sampled trajectories): ``f1, f2, f3 = h10, h01, h11`` (the cubic Hermite
  basis), ``A_k = D V_k``, ``B_k = D V_{k+1}`` with ``V_k`` the body half-twist rate at sample
  ``k``: it interpolates every sample, ``xi_d`` is continuous, and a constant screw motion
  sampled exactly is reproduced exactly (``h10 + h01 + h11 = tau``).
* Quintic timing (waypoints): ``A = B = 0``, ``f2 = 10 tau^3 - 15 tau^4 + 6 tau^5``: ScLERP
  from rest to rest, ``xi_d`` and ``xi_d'`` continuous (zero at the waypoints).

Parameter vector (:func:`piecewise_parameters`):
``[mode, n, t_0 .. t_{n-1}, P_0 .. P_{n-1} (8 each), (A_k, W_k, B_k) per segment (18 each)]``.

Written by hand: no library we depend on interpolates on the unit dual quaternions with
analytic twist and twist rate. See ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable as _jitable  # callable from any numba.njit code too

from dqhybrid.algebra._kernels import dq_exp_pure, dqmul
from dqhybrid.jit import kernel_module

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)

__all__ = []

#: ``mode`` of a piecewise reference: cubic Hermite (sampled trajectory) or quintic rest-to-rest (waypoints).
PIECEWISE_HERMITE = 0.0
PIECEWISE_QUINTIC = 1.0
#: Offset of the sample times in the parameter vector.
PIECEWISE_HEADER = 2


@_jitable
def _rmul(a, b):
    return dqmul(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7])


@_jitable
def _rconj(a):
    return (a[0], -a[1], -a[2], -a[3], a[4], -a[5], -a[6], -a[7])


@_jitable
def _rpure(s, c):
    """``s c`` as a dual quaternion (8) from the vec6 ``c``."""
    return (0.0, s * c[0], s * c[1], s * c[2], 0.0, s * c[3], s * c[4], s * c[5])


@_jitable
def _rexp(s, c):
    return dq_exp_pure(s * c[0], s * c[1], s * c[2], s * c[3], s * c[4], s * c[5])


@_jitable
def _rad(g, v):
    """``g^* v g``."""
    return _rmul(_rconj(g), _rmul(v, g))


@_jitable
def _radd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5], a[6] + b[6], a[7] + b[7])


@_jitable
def _rcomm(a, b):
    p, q = _rmul(a, b), _rmul(b, a)
    return (p[0] - q[0], p[1] - q[1], p[2] - q[2], p[3] - q[3], p[4] - q[4], p[5] - q[5], p[6] - q[6], p[7] - q[7])


@_jitable
def _rtiming(mode, tau):
    """``(f1, f2, f3)`` and their first and second derivatives in ``tau``."""
    t2 = tau * tau
    t3 = t2 * tau
    if mode == PIECEWISE_QUINTIC:
        return (
            (0.0, 10.0 * t3 - 15.0 * t2 * t2 + 6.0 * t3 * t2, 0.0),
            (0.0, 30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2, 0.0),
            (0.0, 60.0 * tau - 180.0 * t2 + 120.0 * t3, 0.0),
        )
    return (
        (t3 - 2.0 * t2 + tau, 3.0 * t2 - 2.0 * t3, t3 - t2),
        (3.0 * t2 - 4.0 * tau + 1.0, 6.0 * tau - 6.0 * t2, 3.0 * t2 - 2.0 * tau),
        (6.0 * tau - 4.0, 6.0 - 12.0 * tau, 6.0 * tau - 2.0),
    )


def piecewise_kernel(t, prm, r):
    """A piecewise reference at ``t`` (clamped to its span): ``r = [x_d, xi_d, xi_d']``."""
    n = int(prm[1])
    ts = PIECEWISE_HEADER
    ps = PIECEWISE_HEADER + n
    cs = ps + 8 * n
    lo, hi = 0, n - 2  # the segment: t_k <= t (binary search), the last one past the end
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if prm[ts + mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    k = lo
    d = prm[ts + k + 1] - prm[ts + k]
    tau = min(max((t - prm[ts + k]) / d, 0.0), 1.0)
    f, f1, f2 = _rtiming(prm[0], tau)
    o = ps + 8 * k
    P = (prm[o], prm[o + 1], prm[o + 2], prm[o + 3], prm[o + 4], prm[o + 5], prm[o + 6], prm[o + 7])
    c = cs + 18 * k
    A = (prm[c], prm[c + 1], prm[c + 2], prm[c + 3], prm[c + 4], prm[c + 5])
    W = (prm[c + 6], prm[c + 7], prm[c + 8], prm[c + 9], prm[c + 10], prm[c + 11])
    B = (prm[c + 12], prm[c + 13], prm[c + 14], prm[c + 15], prm[c + 16], prm[c + 17])
    E1, E2, E3 = _rexp(f[0], A), _rexp(f[1], W), _rexp(f[2], B)
    G = _rmul(E2, E3)
    x = _rmul(P, _rmul(E1, G))
    g1 = _rad(G, _rpure(f1[0], A))
    g2 = _rad(E3, _rpure(f1[1], W))
    d3 = _rpure(f1[2], B)
    v = _radd(_radd(g1, g2), d3)
    dv = _radd(
        _radd(
            _radd(_rad(G, _rpure(f2[0], A)), _rcomm(g1, _radd(g2, d3))),
            _radd(_rad(E3, _rpure(f2[1], W)), _rcomm(g2, d3)),
        ),
        _rpure(f2[2], B),
    )
    a, b = 2.0 / d, 2.0 / (d * d)
    for i in range(8):
        r[i] = x[i]
    for i in range(3):
        r[8 + i] = a * v[1 + i]
        r[11 + i] = a * v[5 + i]
        r[14 + i] = b * dv[1 + i]
        r[17 + i] = b * dv[5 + i]


def screw_kernel(t, prm, r):
    """``x_d = x_0 exp(t xi / 2)``, ``xi_d = xi``, ``xi_d' = 0``; ``prm = [x_0 (8), xi (6)]``."""
    c = (prm[8], prm[9], prm[10], prm[11], prm[12], prm[13])
    e = _rexp(0.5 * t, c)
    x = _rmul((prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6], prm[7]), e)
    for i in range(8):
        r[i] = x[i]
    for i in range(6):
        r[8 + i] = c[i]
        r[14 + i] = 0.0


def piecewise_parameters(
    mode: float, times: np.ndarray, poses: np.ndarray, A: np.ndarray, W: np.ndarray, B: np.ndarray
) -> np.ndarray:
    """The parameter vector of :func:`piecewise_kernel` (``A, W, B`` vec6 per segment, ``(n - 1, 6)``)."""
    n = times.size
    seg = np.concatenate([A, W, B], axis=1).reshape(-1)
    return np.concatenate([[mode, float(n)], times, poses.reshape(-1), seg]).astype(np.float64)


def reference_vector(kernel, t, prm):
    """``[x_d, xi_d, xi_d']`` ``(20,)`` from a reference kernel, in plain Python (the numpy path)."""
    r = np.empty(20)
    kernel(float(t), prm, r)
    return r
