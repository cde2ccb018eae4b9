r"""The per-element kernel toolkit: what a component's compiled kernels may use, and how they are compiled.

A component runs on the compiled backend (and in :class:`dqhybrid.control.Stepper`)
through its *kernels*: plain Python functions on one trajectory's arrays,
named in the class (``kernels = {"output": fn, ...}``) with the signatures of
:data:`SIGNATURES` (``docs/architecture.md``, "The kernel ABI"). This module is
the documented way to write them, in any module, a shipped one or a user's:

* **Registration.** A module of kernels calls ``kernel_module(__name__)`` at its
  top. Its kernels are then compiled as the shipped ones (:func:`compile_kernel`):
  in the module's own namespace with ``np`` bound to scalar functions
  (``np.where(c, a, b)`` is ``a if c else b``, ``np.sqrt`` is ``math.sqrt``, ...;
  :func:`dqhybrid.jit.scalar_numpy`), every function of a registered module
  (the algebra below, the shipped laws, the module's own) bound to its compiled
  version with the same flags (``nogil``, IEEE semantics, ``error_model="numpy"``),
  and cached on disk under a tag of every source file compiled in
  (:func:`dqhybrid.jit.kernel_sources`), so an edit of any of them is noticed.
  A kernel of a module that is not registered is compiled with plain
  ``numba.njit`` and the same flags, in memory (it may still call the algebra
  below: it is ``register_jitable``).
* **Dual-quaternion operations** on components (scalars in a kernel, arrays
  that broadcast in numpy code: the same functions): :func:`qmul`,
  :func:`dqmul`, :func:`dq_exp_pure`, :func:`dq_log_unit`,
  :func:`dq_normalize`, :func:`dq_renormalize`, :func:`sinc_c2_cos`.
  Quaternions are ``(w, x, y, z)``, dual quaternions
  ``(w, x, y, z, w', x', y', z')`` (``docs/conventions.md``).
* **Validation** for a component's numpy methods and constructor (not for
  kernels: they trust their arrays): :func:`as_dq`, :func:`as_quat`,
  :func:`as_vec3`, :func:`as_components`, :func:`check_unit_dq`,
  :func:`check_unit_quat`, :data:`UNIT_ATOL`; the array type
  :data:`RealArrayLike`.

Examples
--------
A measurement model's kernel in a user's file (``my_sensor.py``)::

    from dqhybrid.kernels import dqmul, kernel_module

    kernel_module(__name__)

    def rotated_measure(t, e, z, s, prm, dt, y):  # (t, e, z, s, prm, dt, y_out)
        c, q = prm[0], prm[1]  # y = (c + q k) e: a fixed rotation about z
        p = dqmul(c, 0.0, 0.0, q, 0.0, 0.0, 0.0, 0.0, e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7])
        for i in range(8):
            y[i] = p[i]

A kernel compiled for its role (here a Lyapunov function ``V = 1 - eta``):

>>> import numpy as np
>>> def one_minus_eta(e, m, prm):
...     return 1.0 - e[0]
>>> compile_kernel(one_minus_eta, "controller", "lyapunov")(np.full(8, 0.25), np.zeros(1), np.zeros(0))
0.75
"""

from __future__ import annotations

import types as _pytypes
from collections.abc import Callable
from typing import Any, cast

import numba
from numba import types as nt

from dqhybrid.algebra._kernels import (
    dq_exp_pure,
    dq_log_unit,
    dq_normalize,
    dq_renormalize,
    dqmul,
    qmul,
    sinc_c2_cos,
)
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import (
    UNIT_ATOL,
    as_components,
    as_dq,
    as_quat,
    as_vec3,
    check_unit_dq,
    check_unit_quat,
)
from dqhybrid.jit import is_kernel_function, is_kernel_module, kernel_module, kernel_modules, signature_kernel

__all__ = [
    # registration and compilation
    "kernel_module",
    "kernel_modules",
    "is_kernel_module",
    "SIGNATURES",
    "ROLES",
    "compile_kernel",
    # dual-quaternion operations on components
    "qmul",
    "dqmul",
    "dq_exp_pure",
    "dq_log_unit",
    "dq_normalize",
    "dq_renormalize",
    "sinc_c2_cos",
    # validation and types (for numpy methods and constructors)
    "UNIT_ATOL",
    "as_components",
    "as_dq",
    "as_quat",
    "as_vec3",
    "check_unit_dq",
    "check_unit_quat",
    "RealArrayLike",
]

kernel_module(__name__)  # a kernel may call these functions through this module too (``kernels.dqmul``)

_A = nt.float64[::1]

#: The kernel ABI: ``(component, role) -> numba signature`` (arrays float64, C-contiguous; ``prm`` the
#: component's numeric parameters in declaration order, :func:`dqhybrid.params.kernel_parameters`; ``r`` the
#: reference sample ``[x_d (8), xi_d (6), dxi_d (6)]``; every ``*_out`` is written, never read).
SIGNATURES: dict[tuple[str, str], Any] = {
    ("reference", "sample"): nt.void(nt.float64, _A, _A),  # (t, prm, r_out)
    ("plant", "output"): nt.void(_A, _A, _A, _A),  # (x, r, prm, e_out)
    ("plant", "step"): nt.void(_A, _A, nt.float64, _A, _A),  # (x, u, T, prm, x_out)
    ("measurement", "measure"): nt.void(nt.float64, _A, _A, _A, _A, nt.float64, _A),  # (t, e, z, s, prm, dt, y_out)
    ("controller", "init"): nt.void(nt.float64, _A, _A, _A, _A),  # (t, y, r, prm, m_out)
    ("controller", "update"): nt.void(nt.float64, _A, _A, _A, _A, _A),  # (t, y, m, r, prm, m_out)
    ("controller", "output"): nt.void(nt.float64, _A, _A, _A, _A, _A),  # (t, y, m, r, prm, u_out)
    ("controller", "lyapunov"): nt.float64(_A, _A, _A),  # (e, m, prm) -> V
}

#: The roles of each component, in the order of :data:`SIGNATURES`.
ROLES: dict[str, tuple[str, ...]] = {}
for _component, _role in SIGNATURES:
    ROLES.setdefault(_component, ())
    ROLES[_component] += (_role,)
del _component, _role

_COMPILED: dict[tuple[Any, str, str], Any] = {}


def compile_kernel(fn: Callable[..., Any], component: str, role: str) -> Any:
    """``fn`` compiled with the signature of ``(component, role)`` in :data:`SIGNATURES` (memoised).

    A kernel of a registered module (:func:`kernel_module`; defined in its
    file, :func:`dqhybrid.jit.is_kernel_function`) is compiled in its
    module's namespace for kernels and cached on disk
    (:func:`dqhybrid.jit.signature_kernel`); any other with plain
    ``numba.njit``, in memory. Both ``nogil=True, error_model="numpy"`` (IEEE
    division, as numpy). The compiled backend, the hosted backend and
    :class:`dqhybrid.control.Stepper` all compile kernels here, so they run
    the same machine code.

    Parameters
    ----------
    fn : function
        The kernel: a Python function (or a numba dispatcher) with the ABI of the role.
    component : {"reference", "plant", "measurement", "controller"}
    role : str
        One of :data:`ROLES` of the component.

    Returns
    -------
    numba dispatcher
        Compiled for the role's signature only (usable as a first-class function).

    Raises
    ------
    ValueError
        If ``(component, role)`` is not in the ABI (naming the roles there are).
    TypeError
        If ``fn`` does not compile with the signature (naming the kernel and numba's first line).
    """
    key = (fn, component, role)
    if key in _COMPILED:
        return _COMPILED[key]
    sig = SIGNATURES.get((component, role))
    if sig is None:
        if component not in ROLES:
            raise ValueError(f"Expected a component of the kernel ABI {sorted(ROLES)}, got {component!r}")
        raise ValueError(f"Expected a role of the {component} {list(ROLES[component])}, got {role!r}")
    module = getattr(fn, "__module__", None)
    try:
        if is_kernel_function(fn):
            compiled = signature_kernel(fn, sig)
        else:
            compiled = numba.njit(sig, nogil=True, error_model="numpy")(cast(_pytypes.FunctionType, fn))  # stubs: a def
    except Exception as exc:  # noqa: BLE001 - numba's many error types: name the kernel that failed
        first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
        hint = (
            ""
            if module is not None and is_kernel_module(module)
            else "; a kernel that calls functions of its own module needs kernel_module(__name__) there"
        )
        raise TypeError(
            f"the {component} kernel {role!r} ({getattr(fn, '__qualname__', fn)!r}) does not compile with "
            f"the signature {sig}: {type(exc).__name__}: {first}{hint}"
        ) from None
    _COMPILED[key] = compiled
    return compiled
