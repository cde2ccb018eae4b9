# mypy: allow-untyped-defs
"""Per-element kernels of the plants and references of this layer, for the compiled backend.

ABI (:mod:`dqhybrid.systems.compiled`): a plant's ``output(x, r, prm, e_out)``
and ``step(x, u, T, prm, x_out)``, a reference's ``sample(t, prm, r_out)``
writing ``[x_d (8), xi_d (6), dxi_d (6)]``. Each is its component's numpy
formula term by term, compiled through :mod:`dqhybrid.jit` (the bare names
below are the compiled algebra kernels). See ``docs/conventions.md``.
"""

from __future__ import annotations

from dqhybrid.algebra._kernels import dq_exp_pure, dq_renormalize, dqmul
from dqhybrid.jit import kernel_module
from dqhybrid.systems._dynamics import cf4_step, inertia_inverse, twist_error

kernel_module(__name__)  # its kernels compile in the kernels' namespace (dqhybrid.kernels)

__all__ = []


def rigid_body_output_kernel(x, r, prm, e):
    """e = x_d* x, exactly x for the identity reference (as :func:`dqhybrid.systems.pose_error`)."""
    if (
        r[0] == 1.0
        and r[1] == 0.0
        and r[2] == 0.0
        and r[3] == 0.0
        and r[4] == 0.0
        and r[5] == 0.0
        and r[6] == 0.0
        and r[7] == 0.0
    ):
        for c in range(8):
            e[c] = x[c]
        return
    o = dqmul(r[0], -r[1], -r[2], -r[3], r[4], -r[5], -r[6], -r[7], x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7])
    for c in range(8):
        e[c] = o[c]


def rigid_body_step_kernel(x, u, period, prm, xn):
    """xn = renormalize(x exp(T/2 w)) (:func:`dqhybrid.systems.rigid_body_step`)."""
    hp = 0.5 * period
    ex = dq_exp_pure(hp * u[0], hp * u[1], hp * u[2], hp * u[3], hp * u[4], hp * u[5])
    o = dqmul(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], ex[0], ex[1], ex[2], ex[3], ex[4], ex[5], ex[6], ex[7])
    o = dq_renormalize(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7])
    for c in range(8):
        xn[c] = o[c]


def constant_pose_kernel(t, prm, r):
    """x_d = prm (8), zero twist and twist rate."""
    for c in range(8):
        r[c] = prm[c]
    for c in range(8, 20):
        r[c] = 0.0


def rigid_body_dynamics_output_kernel(x, r, prm, e):
    """e = [x_d* x, xi - x_e* xi_d x_e] (:meth:`dqhybrid.systems.RigidBodyDynamics.output`)."""
    rigid_body_output_kernel(x, r, prm, e)
    if r[8] == 0.0 and r[9] == 0.0 and r[10] == 0.0 and r[11] == 0.0 and r[12] == 0.0 and r[13] == 0.0:
        for c in range(8, 14):
            e[c] = x[c]
        return
    o = twist_error(
        e[0],
        e[1],
        e[2],
        e[3],
        e[4],
        e[5],
        e[6],
        e[7],
        x[8],
        x[9],
        x[10],
        x[11],
        x[12],
        x[13],
        r[8],
        r[9],
        r[10],
        r[11],
        r[12],
        r[13],
    )
    for c in range(6):
        e[8 + c] = o[c]


def rigid_body_dynamics_step_kernel(x, u, period, prm, xn):
    """prm = [mass, inertia (9, row-major), substeps]: ``substeps`` CF4 steps with the wrench u = [f, tau] held."""
    J = (prm[1], prm[2], prm[3], prm[4], prm[5], prm[6], prm[7], prm[8], prm[9])
    Ji = inertia_inverse(prm[1], prm[2], prm[3], prm[4], prm[5], prm[6], prm[7], prm[8], prm[9])
    inv_m = 1.0 / prm[0]
    n = int(prm[10])
    h = period / n
    s = (x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12], x[13])
    for _ in range(n):
        s = cf4_step(
            s[0],
            s[1],
            s[2],
            s[3],
            s[4],
            s[5],
            s[6],
            s[7],
            s[8],
            s[9],
            s[10],
            s[11],
            s[12],
            s[13],
            u[0],
            u[1],
            u[2],
            u[3],
            u[4],
            u[5],
            h,
            inv_m,
            J,
            Ji,
        )
    for c in range(14):
        xn[c] = s[c]
