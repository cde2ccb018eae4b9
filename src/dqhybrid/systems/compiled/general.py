r"""The general compiled loop: every law and measurement model of the kernel, one lane at a time (numba).

:data:`general_entry` advances a block of lanes (component-major ``(8, L)``
state, the time loop outside the lane loops) by a span of samples with any of
the kernel's laws (the ``law_id`` of :mod:`dqhybrid.control._laws`) and
measurement models (the ``MEAS_*`` codes below, which
:func:`dqhybrid.montecarlo.kernel.measurement_code` hands out), exactly the
loop of :func:`dqhybrid.hybrid.sampled.simulate_sampled_batch`. The common
case runs the vectorised :mod:`~dqhybrid.systems.compiled.fast` loop after
step 0. See ``docs/conventions.md``.
"""

from __future__ import annotations

import math

from dqhybrid.jit import cached_entry, source_tag
from dqhybrid.systems.compiled import common
from dqhybrid.systems.compiled.common import (
    SHARED_MODULES,
    V_INCREASE_TOL,
    J,
    _flush,
    _is_bad,
    _lyapunov,
    _normalize,
)

__all__ = ["general_entry", "MEAS_NONE", "MEAS_ETA_GAUSSIAN", "MEAS_ETA_GAUSSIAN_RENORM", "MEAS_MANIFOLD",
           "MEAS_NORMALIZED_RANDOM", "MEAS_OU_ETA", "MEAS_ADVERSARIAL"]

# Measurement-model codes of the kernel.
MEAS_NONE = 0
MEAS_ETA_GAUSSIAN = 1
MEAS_ETA_GAUSSIAN_RENORM = 2
MEAS_MANIFOLD = 3
MEAS_NORMALIZED_RANDOM = 4
MEAS_OU_ETA = 5
MEAS_ADVERSARIAL = 6

_dqmul = J["dqmul"]
_dq_exp_pure = J["dq_exp_pure"]
_dq_renormalize = J["dq_renormalize"]
_sgn_bar = J["sgn_bar"]
_hysteresis_update = J["hysteresis_update"]
_branch_update = J["branch_update"]
_hybrid_twist = J["hybrid_twist"]
_attitude_twist = J["attitude_twist"]
_discontinuous_twist = J["discontinuous_twist"]
_log_twist = J["log_twist"]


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


#: Every file whose code :data:`general_entry` compiles (with ``jit.py``): its cache-name tag.
_SOURCES = (*SHARED_MODULES, common, __file__)
_TAG = source_tag(*_SOURCES)

#: The entry point of :func:`_advance_py` (``nogil``, cached on disk; compiled on first use).
general_entry = cached_entry(_advance_py, _TAG)
