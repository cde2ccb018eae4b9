# mypy: allow-untyped-defs
"""Per-element kernels of the measurement models for the compiled backend (dqhybrid.systems.compiled).

ABI: ``measure(t, e, z, s, prm, dt, y_out)``: the true output ``e``, this
sample's standard normals ``z`` (``n_normals``), the model's state ``s``
(``n_state``, updated in place), its parameters ``prm``
(:func:`dqhybrid.params.kernel_parameters`, declaration order), the sample
period ``dt``. Each is the formula of its model's numpy ``measure`` in
:mod:`dqhybrid.control.noise`, term by term. Compiled through
:mod:`dqhybrid.jit` (bare names below are the compiled algebra kernels).
See ``docs/conventions.md``.
"""

from __future__ import annotations

import math

from dqhybrid.algebra._kernels import dq_exp_pure, dq_normalize, dqmul, qmul
from dqhybrid.jit import kernel_module

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)

__all__ = []


def none_kernel(t, e, z, s, prm, dt, y):
    for c in range(y.shape[0]):
        y[c] = e[c]


def eta_gaussian_kernel(t, e, z, s, prm, dt, y):
    """prm = [std, renormalize]."""
    for c in range(y.shape[0]):
        y[c] = e[c]
    if prm[1] != 0.0:
        r = dq_normalize(e[0] + prm[0] * z[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7])
        for c in range(8):
            y[c] = r[c]
    else:
        y[0] = e[0] + prm[0] * z[0]


def manifold_gaussian_kernel(t, e, z, s, prm, dt, y):
    """prm = [std_rotation, std_translation]: y = e exp(1/2 (dtheta + eps dp))."""
    sr = 0.5 * prm[0]
    st = 0.5 * prm[1]
    ex = dq_exp_pure(z[0] * sr, z[1] * sr, z[2] * sr, z[3] * st, z[4] * st, z[5] * st)
    r = dqmul(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], ex[0], ex[1], ex[2], ex[3], ex[4], ex[5], ex[6], ex[7])
    for c in range(8):
        y[c] = r[c]
    for c in range(8, y.shape[0]):
        y[c] = e[c]


def normalized_random_kernel(t, e, z, s, prm, dt, y):
    """prm = [magnitude]: y = normalize(e + m z / |z|)."""
    zn = 0.0
    for c in range(8):
        zn += z[c] * z[c]
    zn = math.sqrt(zn)
    mag = prm[0]
    r = dq_normalize(
        e[0] + mag * (z[0] / zn),
        e[1] + mag * (z[1] / zn),
        e[2] + mag * (z[2] / zn),
        e[3] + mag * (z[3] / zn),
        e[4] + mag * (z[4] / zn),
        e[5] + mag * (z[5] / zn),
        e[6] + mag * (z[6] / zn),
        e[7] + mag * (z[7] / zn),
    )
    for c in range(8):
        y[c] = r[c]
    for c in range(8, y.shape[0]):
        y[c] = e[c]


def ou_eta_kernel(t, e, z, s, prm, dt, y):
    """prm = [std, tau]: n+ = a n + std sqrt(1 - a^2) z, a = exp(-dt / tau); y0 = eta + n."""
    a = math.exp(-dt / prm[1])
    s[0] = a * s[0] + prm[0] * math.sqrt(1.0 - a * a) * z[0]
    for c in range(y.shape[0]):
        y[c] = e[c]
    y[0] = e[0] + s[0]


def adversarial_trap_kernel(t, e, z, s, prm, dt, y):
    """prm = [alpha]: y0 = eta - alpha sgn(eta) (sgn(0) = 1)."""
    for c in range(y.shape[0]):
        y[c] = e[c]
    y[0] = y[0] - prm[0] * (1.0 if y[0] >= 0.0 else -1.0)


def eta_sinusoid_kernel(t, e, z, s, prm, dt, y):
    """prm = [amplitude, frequency_hz, phase]."""
    for c in range(y.shape[0]):
        y[c] = e[c]
    y[0] = e[0] + prm[0] * math.sin(2.0 * math.pi * prm[1] * t + prm[2])


def twist_gaussian_kernel(t, e, z, s, prm, dt, y):
    """prm = [std_omega, std_v, bias_omega (3), bias_v (3)]: y[8:11] = w + b_w + s_w z, y[11:14] = v + b_v + s_v z."""
    for c in range(y.shape[0]):
        y[c] = e[c]
    for c in range(3):
        y[8 + c] = e[8 + c] + prm[2 + c] + prm[0] * z[c]
        y[11 + c] = e[11 + c] + prm[5 + c] + prm[1] * z[3 + c]


def mst_quaternion_kernel(t, e, z, s, prm, dt, y):
    """prm = [m_max]: r_m = normalize(r + m e), e = z[:4] / |z[:4]|, m = m_max Phi(z[4]); 1/2 p = x' r* kept."""
    zn = math.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2] + z[3] * z[3])
    m = prm[0] * 0.5 * math.erfc(-z[4] / math.sqrt(2.0))
    r0 = e[0] + m * (z[0] / zn)
    r1 = e[1] + m * (z[1] / zn)
    r2 = e[2] + m * (z[2] / zn)
    r3 = e[3] + m * (z[3] / zn)
    rn = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
    r0, r1, r2, r3 = r0 / rn, r1 / rn, r2 / rn, r3 / rn
    hp = qmul(e[4], e[5], e[6], e[7], e[0], -e[1], -e[2], -e[3])
    d = qmul(hp[0], hp[1], hp[2], hp[3], r0, r1, r2, r3)
    for c in range(8, y.shape[0]):
        y[c] = e[c]
    y[0], y[1], y[2], y[3] = r0, r1, r2, r3
    y[4], y[5], y[6], y[7] = d[0], d[1], d[2], d[3]
