r"""The compiled kernels of the composable blocks (:mod:`dqhybrid.systems.blocks`), made per inner component.

Each factory returns plain Python functions of the kernel ABI
(:data:`dqhybrid.systems.compiled.generic.SIGNATURES`) that close over the inner
component's *compiled* kernels and its sizes (numba treats both as constants), so
:func:`~dqhybrid.systems.compiled.generic.compile_kernel` compiles a block's kernel
with plain ``numba.njit`` wherever the block is used: the generic loop, the hosted
loop, a :class:`~dqhybrid.control.Stepper`. :func:`kernel_table` memoises the
functions per inner kernel table and sizes, so each is compiled once per process.
A block's parameter vector is the inner component's followed by the block's own
numbers (``prm[:npar]`` is the inner one's). See ``docs/conventions.md`` and
``docs/architecture.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.params import kernel_parameters

__all__ = [
    "kernel_table",
    "compiled_kernel",
    "inner_vector",
    "lag_kernels",
    "delay_kernels",
    "saturation_kernels",
    "measurement_delay_kernels",
]

_TABLES: dict[tuple[Any, ...], dict[str, Callable[..., Any]]] = {}


def table_key(obj: Any) -> tuple[Any, ...] | None:
    """What identifies a component's compiled kernels: its kernel table (and a chain's stage sizes); None
    without kernels."""
    table = getattr(obj, "kernels", None)
    if not table:
        return None
    key: tuple[Any, ...] = tuple(sorted(table.items(), key=lambda kv: kv[0]))
    if "stages" in table:
        key += (tuple(obj.stage_sizes()),)
    return key


def compiled_kernel(obj: Any, component: str, role: str) -> Any:
    """The inner component's compiled kernel of ``role`` (None if it has none), as the compiled backend
    compiles it (a :class:`~dqhybrid.control.Sensors` chain included)."""
    from dqhybrid.systems.compiled import generic as G

    table = getattr(obj, "kernels", None) or {}
    if component == "measurement" and "stages" in table:
        return G.chain_kernel(tuple(table["stages"]), tuple(obj.stage_sizes()))
    fn = table.get(role)
    return None if fn is None else G.compile_kernel(fn, component, role)


def kernel_table(key: tuple[Any, ...], make: Callable[[], dict[str, Callable[..., Any]]]) -> dict[str, Any]:
    """The kernel table of ``key``, made once: the same functions each time, so that the compiled backend's
    own memo (per kernel function) compiles each only once."""
    if key not in _TABLES:
        _TABLES[key] = make()
    return _TABLES[key]


def lag_kernels(out_k: Any, step_k: Any, nx: int, nu: int, npar: int) -> dict[str, Callable[..., Any]]:
    def output(x, r, prm, e):  # type: ignore[no-untyped-def]  # (x, r, prm, e_out)
        out_k(x[:nx], r, prm[:npar], e)

    def step(x, u, T, prm, x_out):  # type: ignore[no-untyped-def]  # (x, u, T, prm, x_out)
        tau = prm[npar]
        decay = math.exp(-T / tau)
        mean = -math.expm1(-T / tau) * tau / T  # (1/T) int_0^T e^{-s/tau} ds
        held = np.empty(nu)
        for c in range(nu):
            a = x[nx + c]
            held[c] = u[c] + (a - u[c]) * mean
            x_out[nx + c] = u[c] + (a - u[c]) * decay
        step_k(x[:nx], held, T, prm[:npar], x_out[:nx])

    return {"output": output, "step": step}


def delay_kernels(
    init_k: Any, upd_k: Any, out_k: Any, n: int, nm: int, nu: int, npar: int
) -> dict[str, Callable[..., Any]]:
    def init(t, y, r, prm, m):  # type: ignore[no-untyped-def]  # (t, y, r, prm, m_out)
        init_k(t, y, r, prm[:npar], m[:nm])
        for j in range(n + 1):
            for c in range(nu):
                m[nm + j * nu + c] = prm[npar + c]

    def update(t, y, m, r, prm, mn):  # type: ignore[no-untyped-def]  # (t, y, m, r, prm, m_out)
        upd_k(t, y, m[:nm], r, prm[:npar], mn[:nm])
        u = np.empty(nu)
        out_k(t, y, mn[:nm], r, prm[:npar], u)
        for j in range(n):
            for c in range(nu):
                mn[nm + j * nu + c] = m[nm + (j + 1) * nu + c]
        for c in range(nu):
            mn[nm + n * nu + c] = u[c]

    def output(t, y, m, r, prm, u):  # type: ignore[no-untyped-def]  # (t, y, m, r, prm, u_out)
        for c in range(nu):
            u[c] = m[nm + c]

    return {"init": init, "update": update, "output": output}


def saturation_kernels(
    init_k: Any, upd_k: Any, out_k: Any, lyap_k: Any, norm: bool, nu: int, npar: int
) -> dict[str, Callable[..., Any]]:
    def init(t, y, r, prm, m):  # type: ignore[no-untyped-def]
        init_k(t, y, r, prm[:npar], m)

    def update(t, y, m, r, prm, mn):  # type: ignore[no-untyped-def]
        upd_k(t, y, m, r, prm[:npar], mn)

    def output(t, y, m, r, prm, u):  # type: ignore[no-untyped-def]
        out_k(t, y, m, r, prm[:npar], u)
        limit = prm[npar]
        if norm:
            s = 0.0
            for c in range(nu):
                s += u[c] * u[c]
            s = math.sqrt(s)
            if s > limit:
                f = limit / s
                for c in range(nu):
                    u[c] *= f
        else:
            for c in range(nu):  # a NaN stays NaN, as numpy's minimum/maximum keep it
                if u[c] > limit:
                    u[c] = limit
                elif u[c] < -limit:
                    u[c] = -limit

    out: dict[str, Callable[..., Any]] = {"init": init, "update": update, "output": output}
    if lyap_k is not None:

        def lyapunov(e, m, prm):  # type: ignore[no-untyped-def]  # (e, m, prm) -> V
            return lyap_k(e, m, prm[:npar])

        out["lyapunov"] = lyapunov
    return out


def measurement_delay_kernels(meas_k: Any, n: int, ns: int, width: int, npar: int) -> dict[str, Callable[..., Any]]:
    def measure(t, e, z, s, prm, dt, y):  # type: ignore[no-untyped-def]  # (t, e, z, s, prm, dt, y_out)
        meas_k(t, e, z, s[:ns], prm[:npar], dt, y)
        b = ns + 1
        if s[ns] == 0.0:  # the first sample: every slot holds y_0
            for j in range(n):
                for c in range(width):
                    s[b + j * width + c] = y[c]
            s[ns] = 1.0
        for c in range(width):
            now = y[c]
            y[c] = s[b + c]
            for j in range(n - 1):
                s[b + j * width + c] = s[b + (j + 1) * width + c]
            s[b + (n - 1) * width + c] = now

    return {"measure": measure}


def inner_vector(obj: Any) -> NDArray[np.float64]:
    """The inner component's kernel parameter vector (:func:`dqhybrid.params.kernel_parameters`)."""
    return np.asarray(kernel_parameters(obj), dtype=np.float64)
