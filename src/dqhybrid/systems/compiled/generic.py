# mypy: allow-untyped-defs, check-untyped-defs=False
r"""The generic compiled loop: any plant, controller, measurement model and reference with kernels (numba).

One loop, compiled once (and cached on disk), runs every combination of
components: it takes the components' per-element kernels as *first-class
functions* (``numba`` function pointers, :data:`SIGNATURES`), so a new
component, even one defined in a user's file, runs compiled without a new
branch here and without recompiling the loop. Each step of a lane is the
step of :mod:`dqhybrid.systems._numpy` on one trajectory: reference sample,
plant output and convergence test, measurement, memory update, output,
metrics, plant step, subnormal flush.

A component declares its kernels as plain Python functions (``kernels =
{"output": fn, ...}``, the ABI in :data:`dqhybrid.kernels.SIGNATURES`);
:func:`dqhybrid.kernels.compile_kernel` compiles each with its explicit
signature: a kernel of a registered kernel module (the shipped ones, or a
user's that calls ``dqhybrid.kernels.kernel_module(__name__)``) in its
module's namespace for kernels, so it calls the same compiled laws and algebra
as every other compiled path, cached on disk; any other with plain
``numba.njit``. See ``docs/conventions.md`` and ``docs/architecture.md``.
"""

from __future__ import annotations

import math
import types as _pytypes
import warnings
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numba import types as nt
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.typed import List
from numpy.typing import NDArray

from dqhybrid.jit import borrowed, borrowed_row, source_tag
from dqhybrid.kernels import SIGNATURES, compile_kernel
from dqhybrid.systems.compiled import common
from dqhybrid.systems.compiled.common import V_INCREASE_TOL, _flush, _is_bad

__all__ = [
    "SIGNATURES",
    "compile_kernel",
    "chain_kernel",
    "as_arguments",
    "generic_entry",
    "finish_entry",
    "nan_lyapunov_kernel",
]

_A = nt.float64[::1]
_A2 = nt.float64[:, ::1]
_A3 = nt.float64[:, :, ::1]
_I = nt.int64[::1]

# SIGNATURES and compile_kernel: the kernel ABI, defined once in dqhybrid.kernels (re-exported here)


def nan_lyapunov_kernel(e: NDArray[np.float64], m: NDArray[np.float64], prm: NDArray[np.float64]) -> float:
    """The Lyapunov kernel of a controller without one: NaN (no increase is ever counted)."""
    return math.nan


_CHAINS: dict[tuple[Any, ...], Any] = {}


def chain_kernel(stages: tuple[Callable[..., Any], ...], sizes: tuple[tuple[int, int, int], ...]) -> Any:
    """One compiled ``measure`` kernel that applies the ``stages`` in turn (:class:`dqhybrid.control.Sensors`).

    ``sizes`` gives each stage's ``(n_normals, n_state, n_parameters)``: stage ``i`` reads its slices of
    ``z``, ``s`` and ``prm``. The first stage reads ``e`` and writes ``y``; every later one reads and
    writes ``y`` in place (the measure ABI allows ``e`` and ``y`` to be one array: a kernel reads
    component ``c`` of ``e`` before it writes component ``c`` of ``y``). Memoised per chain.
    """
    key = (tuple(stages), tuple(sizes))
    if key in _CHAINS:
        return _CHAINS[key]
    names = {f"stage{i}": compile_kernel(fn, "measurement", "measure") for i, fn in enumerate(stages)}
    lines = ["def chain(t, e, z, s, prm, dt, y):"]
    iz = js = kp = 0
    for i, (nz, ns, npar) in enumerate(sizes):
        src = "e" if i == 0 else "y"
        lines.append(f"    stage{i}(t, {src}, z[{iz}:{iz + nz}], s[{js}:{js + ns}], prm[{kp}:{kp + npar}], dt, y)")
        iz, js, kp = iz + nz, js + ns, kp + npar
    scope: dict[str, Any] = dict(names)
    exec(compile("\n".join(lines), f"<measurement chain {len(stages)}>", "exec"), scope)  # noqa: S102 - our own source
    compiled = numba.njit(SIGNATURES[("measurement", "measure")], nogil=True, error_model="numpy")(scope["chain"])
    _CHAINS[key] = compiled
    return compiled


def _advance_py(
    ref_l,
    out_l,
    step_l,
    meas_l,
    init_l,
    upd_l,
    ctrl_l,
    lyap_l,
    rprm,
    pprm,
    mprm,
    cprm,
    has_lyap,
    body_twist,
    save,
    period,
    k0,
    nsteps,
    z,
    nz,
    x,
    m,
    ms,
    m0,
    minit,
    n_sw,
    first_sw,
    last_sw,
    effort,
    rot,
    last_bad,
    v_inc,
    v_before,
    sw_prev,
    sx,
    se,
    sm,
    su,
    sy,
    r,
    e,
    y,
    zi,
    mn,
    u,
    xn,
    angle_tol,
    translation_tol,
):
    """Advance a block of lanes by ``nsteps`` samples from sample ``k0``.

    Lane-major arrays: ``x (L, n_x)`` states, ``m (L, n_m)`` memories,
    ``ms (L, n_s)`` measurement states, ``m0 (L, n_m)`` initial memories
    (NaN: the controller's), ``minit (L, n_m)`` receives the initial memory
    chosen at sample 0, ``z (L, rows)`` normals (normal ``c`` of step
    ``kk`` at ``[i, kk nz + c]``). Metrics per lane, updated in place;
    ``v_before``/``sw_prev`` carry the Lyapunov value and the switch flag of
    the previous step over chunk boundaries. With ``save`` the sample ``k``
    is written at index ``k`` of the block's ``sx, se, sm`` (``(n + 1, L, .)``;
    ``sm[0]`` the initial memory) and ``su, sy`` (``(n, L, .)``). The rest is
    scratch.
    """
    # the kernels: one-element typed lists of function pointers (a list unboxes in ~0.1 us, a
    # function-typed argument in ~30 us: the lists make a call of this entry cheap)
    ref_k, out_k, step_k, meas_k = ref_l[0], out_l[0], step_l[0], meas_l[0]
    init_k, upd_k, ctrl_k, lyap_k = init_l[0], upd_l[0], ctrl_l[0], lyap_l[0]
    nl = x.shape[0]
    nm = m.shape[1]
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    # arrays without reference counting for the kernel calls (see dqhybrid.jit.borrowed)
    rprm, pprm, mprm, cprm = borrowed(rprm), borrowed(pprm), borrowed(mprm), borrowed(cprm)
    r, e, y, zi, mn, u, xn = (
        borrowed(r),
        borrowed(e),
        borrowed(y),
        borrowed(zi),
        borrowed(mn),
        borrowed(u),
        borrowed(xn),
    )
    for kk in range(nsteps):
        k = k0 + kk
        tk = period * k
        ref_k(tk, rprm, r)
        for i in range(nl):
            xi = borrowed_row(x, i)
            out_k(xi, r, pprm, e)
            if _is_bad(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], half_tan, angle_tol, translation_tol):
                last_bad[i] = k
            mi = borrowed_row(m, i)
            if has_lyap and k > 0 and sw_prev[i] == 0 and lyap_k(e, mi, cprm) - v_before[i] > V_INCREASE_TOL:
                v_inc[i] += 1
            for c in range(nz):
                zi[c] = z[i, kk * nz + c]
            meas_k(tk, e, zi, borrowed_row(ms, i), mprm, period, y)
            if k == 0:
                if m0[i, 0] == m0[i, 0]:
                    for c in range(nm):
                        mi[c] = m0[i, c]
                else:
                    init_k(tk, y, r, cprm, mi)
                for c in range(nm):
                    minit[i, c] = mi[c]
                if save:
                    for c in range(nm):
                        sm[0, i, c] = mi[c]
            upd_k(tk, y, mi, r, cprm, mn)
            sw = False
            for c in range(nm):
                if mn[c] != mi[c]:
                    sw = True
            if sw:
                n_sw[i] += 1
                if first_sw[i] != first_sw[i]:
                    first_sw[i] = tk
                last_sw[i] = tk
            ctrl_k(tk, y, mn, r, cprm, u)
            uu = 0.0
            for c in range(u.shape[0]):
                uu += u[c] * u[c]
            effort[i] += period * math.sqrt(uu)
            if body_twist:
                rot[i] += period * math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
            if has_lyap:
                v_before[i] = lyap_k(e, mn, cprm)
                sw_prev[i] = 1 if sw else 0
            if save:
                for c in range(xi.shape[0]):
                    sx[k, i, c] = xi[c]
                for c in range(e.shape[0]):
                    se[k, i, c] = e[c]
                for c in range(nm):
                    sm[k + 1, i, c] = mn[c]
                for c in range(u.shape[0]):
                    su[k, i, c] = u[c]
                for c in range(y.shape[0]):
                    sy[k, i, c] = y[c]
            step_k(xi, u, period, pprm, xn)
            for c in range(xi.shape[0]):
                xi[c] = _flush(xn[c])
            for c in range(nm):
                mi[c] = mn[c]


def _finish_py(
    ref_l,
    out_l,
    lyap_l,
    rprm,
    pprm,
    cprm,
    has_lyap,
    save,
    period,
    k,
    x,
    m,
    last_bad,
    v_inc,
    v_before,
    sw_prev,
    sx,
    se,
    r,
    e,
    angle_tol,
    translation_tol,
):
    """The state of sample ``k`` (the end of a run, or the fast loop's first state): its convergence test,
    the Lyapunov increase of the step into it, and (``save``) its state and output at index ``k``."""
    ref_k, out_k, lyap_k = ref_l[0], out_l[0], lyap_l[0]
    half_tan = math.tan(0.5 * angle_tol) if angle_tol < math.pi else 1e300
    rprm, pprm, cprm, r, e = borrowed(rprm), borrowed(pprm), borrowed(cprm), borrowed(r), borrowed(e)
    ref_k(period * k, rprm, r)
    for i in range(x.shape[0]):
        xi = borrowed_row(x, i)
        out_k(xi, r, pprm, e)
        if _is_bad(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], half_tan, angle_tol, translation_tol):
            last_bad[i] = k
        if (
            has_lyap
            and k > 0
            and sw_prev[i] == 0
            and lyap_k(e, borrowed_row(m, i), cprm) - v_before[i] > V_INCREASE_TOL
        ):
            v_inc[i] += 1
            sw_prev[i] = 1  # counted: a later call at the same k must not count it again
        if save:
            for c in range(xi.shape[0]):
                sx[k, i, c] = xi[c]
            for c in range(e.shape[0]):
                se[k, i, c] = e[c]


def _fn(component: str, role: str) -> Any:
    """The argument type of a kernel: a typed list of (one) function pointer of its signature."""
    return nt.ListType(nt.FunctionType(SIGNATURES[(component, role)]))


_ROLES = (
    ("reference", "sample"),
    ("plant", "output"),
    ("plant", "step"),
    ("measurement", "measure"),
    ("controller", "init"),
    ("controller", "update"),
    ("controller", "output"),
    ("controller", "lyapunov"),
)


def _make_arguments_py(ref_k, out_k, step_k, meas_k, init_k, upd_k, ctrl_k, lyap_k):
    lists = (
        List.empty_list(_FT[0]),
        List.empty_list(_FT[1]),
        List.empty_list(_FT[2]),
        List.empty_list(_FT[3]),
        List.empty_list(_FT[4]),
        List.empty_list(_FT[5]),
        List.empty_list(_FT[6]),
        List.empty_list(_FT[7]),
    )
    lists[0].append(ref_k)
    lists[1].append(out_k)
    lists[2].append(step_k)
    lists[3].append(meas_k)
    lists[4].append(init_k)
    lists[5].append(upd_k)
    lists[6].append(ctrl_k)
    lists[7].append(lyap_k)
    return lists


_FT = tuple(nt.FunctionType(SIGNATURES[r]) for r in _ROLES)
_ARGUMENTS: dict[Any, Any] = {}


def as_arguments(kernels: tuple[Any, ...]) -> tuple[Any, ...]:
    """The eight compiled kernels (in the order of the generic loop's arguments) as it takes them:
    one-element ``numba.typed.List`` s of function pointers, made in compiled code (memoised).

    A typed list unboxes in ~0.1 us where a function-typed argument takes ~30 us, so a call of the
    loop costs ~1 us; making the lists in compiled code (one cached entry) avoids compiling the
    typed-list methods in every process (~0.15 s per list made from Python).
    """
    key = tuple(kernels)
    if key not in _ARGUMENTS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
            _ARGUMENTS[key] = _make_arguments(*kernels)
    return _ARGUMENTS[key]


_ADVANCE_SIG = nt.void(
    _fn("reference", "sample"),
    _fn("plant", "output"),
    _fn("plant", "step"),
    _fn("measurement", "measure"),
    _fn("controller", "init"),
    _fn("controller", "update"),
    _fn("controller", "output"),
    _fn("controller", "lyapunov"),
    _A,
    _A,
    _A,
    _A,  # rprm, pprm, mprm, cprm
    nt.boolean,
    nt.boolean,
    nt.boolean,  # has_lyap, body_twist, save
    nt.float64,
    nt.int64,
    nt.int64,  # period, k0, nsteps
    _A2,
    nt.int64,  # z, nz
    _A2,
    _A2,
    _A2,
    _A2,
    _A2,  # x, m, ms, m0, minit
    _I,
    _A,
    _A,
    _A,
    _A,
    _I,
    _I,
    _A,
    _I,  # n_sw, first_sw, last_sw, effort, rot, last_bad, v_inc, v_before, sw_prev
    _A3,
    _A3,
    _A3,
    _A3,
    _A3,  # sx, se, sm, su, sy
    _A,
    _A,
    _A,
    _A,
    _A,
    _A,
    _A,  # r, e, y, zi, mn, u, xn
    nt.float64,
    nt.float64,
)
_FINISH_SIG = nt.void(
    _fn("reference", "sample"),
    _fn("plant", "output"),
    _fn("controller", "lyapunov"),
    _A,
    _A,
    _A,
    nt.boolean,
    nt.boolean,
    nt.float64,
    nt.int64,
    _A2,
    _A2,
    _I,
    _I,
    _A,
    _I,
    _A3,
    _A3,
    _A,
    _A,
    nt.float64,
    nt.float64,
)

#: Every file whose code the entry points compile (with ``jit.py``): their cache-name tag.
_SOURCES = (*common.SHARED_MODULES, common, __file__)
_TAG = source_tag(*_SOURCES)


def _entry(fn: Callable[..., Any], sig: Any) -> Any:
    clone = _pytypes.FunctionType(fn.__code__, fn.__globals__, fn.__name__.strip("_"), fn.__defaults__)
    clone.__qualname__ = f"generic{fn.__name__}_{_TAG}"
    # numba calls its first-class functions experimental (they are, since numba 0.49; every backend
    # and combination here is tested against the numpy path): not a message for every user's first run
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
        return numba.njit(sig, cache=True, nogil=True, error_model="numpy")(clone)


_MAKE_SIG = nt.Tuple(tuple(nt.ListType(ft) for ft in _FT))(*_FT)
_make_arguments = _entry(_make_arguments_py, _MAKE_SIG)

#: The generic loop and the end of a run, compiled once for every combination of components.
generic_entry = _entry(_advance_py, _ADVANCE_SIG)
finish_entry = _entry(_finish_py, _FINISH_SIG)


def empty(shape: int | tuple[int, ...]) -> NDArray[np.float64]:
    """A float64 array of ``shape`` (C-contiguous), the dummy of an unused argument."""
    return np.zeros(shape)
