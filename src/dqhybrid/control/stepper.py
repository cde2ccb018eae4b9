r"""A law a robot can call: :class:`Stepper`, one sample of a controller per call, compiled, allocation-free.

A law validated with :func:`dqhybrid.systems.simulate` runs on a robot by
calling it once a sample period from the robot's own loop (libfranka's
control callback, UR RTDE's ``speedL`` loop, ...): ``u = stepper(t, y)`` with
``y`` the measured output (the pose error ``x_d^* x``, and for a wrench-level
law the twist error). Each call does exactly what a sample of ``simulate``
does to the controller, in its order: the reference sample at ``t``, the
memory initialised by the law's ``init`` on the first call, ``update``, then
``output`` under the updated memory. So fed ``run.y[k]`` at ``run.t[k]`` it
returns ``run.u[k]``, bit for bit on the compiled path (``tests/control/
test_stepper.py`` checks it; ``docs/realtime.md`` shows the loop).

**Compiled.** The law's per-element kernels (``kernels = {"init", "update",
"output"}``, the ABI :data:`dqhybrid.kernels.SIGNATURES`) and the reference's
``sample`` kernel are compiled by :func:`dqhybrid.kernels.compile_kernel`, as
the compiled backend compiles them (the same dispatchers: a kernel of a
registered kernel module in its module's namespace for kernels, with the
flags ``nogil``, ``error_model="numpy"``, IEEE semantics, no FMA contraction):
the same code, so the same bits. One small entry point,
compiled per combination of kernels, checks ``y`` and ``t`` and calls them;
a call costs one dispatch of that entry from Python (``dqhybrid bench``'s
``stepper`` block measures it against a bare call of the kernels).

**Layers.** This module is in ``control`` (layer 2) and imports nothing of
``systems`` (2.5): a reference is duck-typed, as :func:`~dqhybrid.systems.simulate`
treats it: ``sample(t)`` (the numpy path), ``kernels["sample"]`` and its
parameter vector (:func:`dqhybrid.params.kernel_parameters`) for the compiled
path. A kernel's module registered itself when it was imported
(:func:`dqhybrid.kernels.kernel_module`): nothing is imported here.

**Nothing allocated per call** on the compiled path: the memory, the
reference sample and the output live in one array made at construction; the
returned ``u`` is a read-only view of it, overwritten by the next call (pass
``out=`` to have it copied into an array of yours). A law or a reference
without kernels runs on the numpy methods instead (``backend="numpy"``,
:attr:`Stepper.compiled` is False), which allocate and cost tens of
microseconds a call. See ``docs/conventions.md`` and ``docs/realtime.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal, NoReturn

import numba
import numpy as np
from numba import types as nt
from numpy.typing import NDArray

from dqhybrid.jit import borrowed
from dqhybrid.kernels import compile_kernel
from dqhybrid.params import kernel_parameters

__all__ = ["Stepper"]

_A = nt.float64[::1]

#: Components of a reference sample ``[x_d (8), xi_d (6), dxi_d (6)]`` (``systems.reference.REFERENCE_SIZE``).
REFERENCE_SIZE = 20
_IDENTITY_SAMPLE = np.zeros(REFERENCE_SIZE)
_IDENTITY_SAMPLE[0] = 1.0

_ENTRIES: dict[tuple[Any, ...], Any] = {}


def _identity_kernel(t: float, prm: NDArray[np.float64], r: NDArray[np.float64]) -> None:  # pragma: no cover
    """The reference kernel of no reference: ``r`` keeps the identity it was set to (regulation to ``1``)."""


# Layout of a stepper's work array: [fresh, t_last, samples, m (n_m), mn (n_m), r (20), u (n_u), y (n_y), cprm,
# rprm]. fresh: 1 before the first call (the memory is then set by the law's init), 0 after; t_last: the time of
# the last call (-inf before the first); samples: calls since the start or the last reset.
_FRESH, _T_LAST, _SAMPLES, _HEAD = 0, 1, 2, 3


def _entry(ref_k: Any, init_k: Any, upd_k: Any, out_k: Any, n_m: int, n_u: int, n_y: int, n_c: int, n_r: int) -> Any:
    """The compiled step of one combination of kernels and sizes (memoised): ``step(t, y, w) -> status``.

    ``status`` is 0 on success, ``c + 1`` when ``y[c]`` is not finite, ``-1`` when ``t`` is not and
    ``-2`` when ``t`` is before the last call's (nothing is changed then). The kernels are bound as compiled callees (no function pointers).
    """
    key = (ref_k, init_k, upd_k, out_k, n_m, n_u, n_y, n_c, n_r)
    if key in _ENTRIES:
        return _ENTRIES[key]
    im = _HEAD
    imn = im + n_m
    ir = imn + n_m
    iu = ir + REFERENCE_SIZE
    iy = iu + n_u
    ic = iy + n_y
    ip = ic + n_c
    end = ip + n_r

    def step(t: float, y: Any, w: Any) -> int:  # pragma: no cover - compiled
        if not math.isfinite(t):
            return -1
        if t < w[_T_LAST]:
            return -2
        for c in range(n_y):
            if not math.isfinite(y[c]):
                return c + 1
        w = borrowed(w)  # type: ignore[call-arg]  # an intrinsic: numba passes its typing context
        m, mn, r, u, yb = w[im:imn], w[imn:ir], w[ir:iu], w[iu:iy], w[iy:ic]
        cprm, rprm = w[ic:ip], w[ip:end]
        for c in range(n_y):
            yb[c] = y[c]
        ref_k(t, rprm, r)
        if w[_FRESH] != 0.0:
            init_k(t, yb, r, cprm, m)
            w[_FRESH] = 0.0
        upd_k(t, yb, m, r, cprm, mn)
        out_k(t, yb, mn, r, cprm, u)
        for c in range(n_m):
            m[c] = mn[c]
        w[_T_LAST] = t
        w[_SAMPLES] += 1.0
        return 0

    y_rw = nt.Array(nt.float64, 1, "C")
    y_ro = nt.Array(nt.float64, 1, "C", readonly=True)  # a saved run's y (Solution's arrays are read-only)
    sigs = [nt.int64(nt.float64, y, _A) for y in (y_rw, y_ro)]
    compiled = numba.njit(sigs, nogil=True, error_model="numpy")(step)
    _ENTRIES[key] = compiled
    return compiled


def _measured_size(law: Any) -> int:
    """The default length of ``y``: 14 (pose and twist errors) for a wrench-level law, else 8 (the pose error)."""
    return 14 if getattr(law, "output_kind", None) == "wrench" else 8


class Stepper:
    r"""One sample of a controller per call, for a robot's real-time loop: ``u = stepper(t, y)``.

    Each call does to the law what a sample of :func:`dqhybrid.systems.simulate`
    does, in its order (``docs/architecture.md``): the reference sample
    ``r = [x_d, xi_d, dxi_d]`` at ``t``; on the first call (and the first after
    :meth:`reset`) the memory from the law's ``init`` kernel
    (:meth:`~dqhybrid.control.Controller.initial_memory`); the memory update
    ``m+ = update(t, y, m, r)``; the output ``u = output(t, y, m+, r)``. Fed a
    run's measurements ``run.y[k]`` at ``run.t[k]``, it returns ``run.u[k]``.

    Parameters
    ----------
    law : Controller
        The controller (any :class:`~dqhybrid.control.Controller`). With
        ``kernels`` naming ``"init"``, ``"update"`` and ``"output"`` it runs
        compiled.
    period : float
        The sample period ``T`` in seconds the law was validated with
        (``simulate(period=T)``), ``> 0`` and finite. The stepper neither
        sleeps nor times: the robot's loop calls it every ``T`` (it is kept as
        :attr:`period` for the caller's loop and refused if absurd).
    reference : Reference, optional
        The desired pose ``x_d(t)`` and its twist (duck-typed: ``sample(t)``
        returning ``x_d``, ``xi_d``, ``dxi_d``, as a
        :class:`dqhybrid.systems.Reference`; for the compiled path also
        ``kernels = {"sample": fn}`` and its parameters). None: the identity,
        constant (regulation, as ``simulate``'s default ``ConstantPose()``).
    n_y : int, optional
        Components of the measured output ``y``: default 14 for a wrench-level
        law (pose error and twist error, :class:`dqhybrid.systems.RigidBodyDynamics`'s
        output), else 8 (the pose error ``x_d^* x``).
    backend : {"auto", "compiled", "numpy"}
        ``"auto"``: compiled where the law and the reference have kernels,
        else the numpy methods; ``"compiled"`` refuses a law or reference
        without kernels (``ValueError`` naming it); ``"numpy"``: the numpy
        methods (what ``simulate(backend="numpy")`` calls).

    Attributes
    ----------
    law, period, reference, backend, compiled, n_y, n_output, n_memory
        What it was built with and chose (``compiled``: the kernels run, else the numpy methods;
        ``n_*``: components of ``y``, ``u``, the memory). Read-only, as are :attr:`memory` and
        :attr:`samples`: another law or period is another stepper.

    Raises
    ------
    ValueError
        A period not ``> 0`` and finite, a bad ``n_y`` or ``backend``, or ``backend="compiled"``
        with a law or reference without the kernels.
    TypeError
        A kernel that does not compile with its signature.

    Notes
    -----
    **Allocation.** On the compiled path a call allocates no array: the memory,
    the reference sample and ``u`` live in one array made here, and the
    returned ``u`` (``(n_output,)``, read-only) is a view of it, overwritten by
    the next call; keep a value with ``u.copy()`` or pass ``out=``. Give ``y``
    as a float64 ndarray of shape ``(n_y,)``: anything else (a list, float32)
    is converted first, which allocates.

    **Checks.** A ``y`` of another shape, a non-finite ``y`` or ``t``, and a
    ``t`` before the previous call's are refused with a one-line
    ``ValueError``; the memory is then unchanged.

    **Cost.** On the compiled path one call is one dispatch of a small
    compiled function from Python (1 to 3 us on a shared 2-core EPYC, less
    than calling the law's ``update`` and ``output`` kernels directly, two
    dispatches; ``dqhybrid bench``'s ``stepper`` block measures both). Building
    one compiles: the kernels the first time (then loaded from numba's disk
    cache, ~0.5 s) and the entry once per process and combination of kernels
    (~1.5 s). Build it before the real-time loop starts.

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis
    >>> stepper = Stepper(HybridHysteresis(k1=1.0, k2=1.0, delta=0.3), period=1e-3)
    >>> y = np.array([-0.5, 0.866, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    >>> stepper(0.0, y)  # h = sgn(eta) = -1 at the first call: w = -k1 h mu
    array([0.866, 0.   , 0.   , 0.   , 0.   , 0.   ])
    >>> stepper.memory, stepper.compiled
    (array([-1.]), True)
    """

    def __init__(
        self,
        law: Any,
        *,
        period: float,
        reference: Any = None,
        n_y: int | None = None,
        backend: Literal["auto", "compiled", "numpy"] = "auto",
    ) -> None:
        period = float(period)
        if not (period > 0.0 and math.isfinite(period)):
            raise ValueError(f"Expected period > 0 and finite, got {period!r}")
        if backend not in ("auto", "compiled", "numpy"):
            raise ValueError(f"Expected backend 'auto', 'compiled' or 'numpy', got {backend!r}")
        n_y = _measured_size(law) if n_y is None else int(n_y)
        if n_y < 8:
            raise ValueError(f"Expected n_y >= 8 (the measured pose error first), got {n_y}")
        self._law = law
        self._period = period
        self._reference = reference
        self._n_y = n_y
        self._n_output = n_u = int(law.n_output)
        self._n_memory = n_m = int(law.n_memory)
        missing = self._missing_kernels(law, reference)
        if backend == "compiled" and missing:
            raise ValueError(f"backend='compiled' needs kernels: {missing}")
        self._backend = "numpy" if backend == "numpy" or missing else "compiled"
        self._y_shape = (n_y,)
        cprm = kernel_parameters(law) if self.compiled else np.zeros(0)
        rprm = kernel_parameters(reference) if self.compiled and reference is not None else np.zeros(0)
        self._w = np.zeros(_HEAD + 2 * n_m + REFERENCE_SIZE + n_u + n_y + cprm.size + rprm.size)
        ir = _HEAD + 2 * n_m
        ic = ir + REFERENCE_SIZE + n_u + n_y
        self._w[ir : ir + REFERENCE_SIZE] = _IDENTITY_SAMPLE
        self._w[ic : ic + cprm.size] = cprm
        self._w[ic + cprm.size :] = rprm
        self._m = self._w[_HEAD : _HEAD + n_m]
        self._u = self._w[ir + REFERENCE_SIZE : ir + REFERENCE_SIZE + n_u]
        self._memory_view = self._m.view()
        self._memory_view.flags.writeable = False
        self._u_view = self._u.view()
        self._u_view.flags.writeable = False
        self._step: Any = None
        if self.compiled:
            ref_k = (
                compile_kernel(_identity_kernel, "reference", "sample")
                if reference is None
                else compile_kernel(reference.kernels["sample"], "reference", "sample")
            )
            k = law.kernels
            self._step = _entry(
                ref_k,
                compile_kernel(k["init"], "controller", "init"),
                compile_kernel(k["update"], "controller", "update"),
                compile_kernel(k["output"], "controller", "output"),
                n_m,
                n_u,
                n_y,
                cprm.size,
                rprm.size,
            )
        self._sample = self._sampler(reference)
        self.reset()

    @staticmethod
    def _missing_kernels(law: Any, reference: Any) -> str:
        """What lacks a kernel for the compiled path ('' if nothing)."""
        out = []
        table = getattr(law, "kernels", None) or {}
        roles = [r for r in ("init", "update", "output") if r not in table]
        if roles:
            out.append(f"the controller {type(law).__name__} has no compiled {', '.join(map(repr, roles))} kernel")
        if reference is not None and "sample" not in (getattr(reference, "kernels", None) or {}):
            out.append(f"the reference {type(reference).__name__} has no compiled 'sample' kernel")
        return "; ".join(out)

    @staticmethod
    def _sampler(reference: Any) -> Callable[[float], Any]:
        """The numpy path's reference sample at ``t`` (once for a constant reference, as ``simulate``)."""
        if reference is None:
            return lambda t: None
        if getattr(reference, "constant", False):
            fixed = reference.sample(0.0)
            return lambda t: fixed
        return reference.sample  # duck-typed: a Reference's method

    def reset(self, memory: Any = None) -> None:
        """Start again: the next call initialises the memory, as the first did (or starts from ``memory``).

        Parameters
        ----------
        memory : array_like, optional
            ``(n_memory,)``: the memory to start from (as ``simulate(memory0=...)``); the law's
            ``init`` is then not called. None: the law's ``init`` at the next call.
        """
        if memory is None:
            m = None
        else:
            m = np.asarray(memory, dtype=np.float64)
            if m.shape != (self.n_memory,) or not np.all(np.isfinite(m)):
                raise ValueError(f"Expected a finite memory of shape ({self.n_memory},), got {np.asarray(memory)!r}")
        self._w[_T_LAST] = -math.inf
        self._w[_SAMPLES] = 0.0
        self._w[_FRESH] = 1.0 if m is None else 0.0
        self._m[:] = np.nan if m is None else m
        self._numpy_m: NDArray[np.float64] | None = None if m is None else m.copy()

    @property
    def law(self) -> Any:
        """The controller."""
        return self._law

    @property
    def period(self) -> float:
        """The sample period ``T`` in seconds."""
        return self._period

    @property
    def reference(self) -> Any:
        """The reference (None: the identity)."""
        return self._reference

    @property
    def backend(self) -> str:
        """``"compiled"`` (the kernels) or ``"numpy"`` (the law's numpy methods)."""
        return self._backend

    @property
    def compiled(self) -> bool:
        """Whether a call runs the compiled kernels."""
        return self._backend == "compiled"

    @property
    def n_y(self) -> int:
        """Components of the measured output ``y``."""
        return self._n_y

    @property
    def n_output(self) -> int:
        """Components of the command ``u``."""
        return self._n_output

    @property
    def n_memory(self) -> int:
        """Components of the memory."""
        return self._n_memory

    @property
    def samples(self) -> int:
        """Calls since construction or the last :meth:`reset` (refused ones not counted)."""
        return int(self._w[_SAMPLES])

    @property
    def memory(self) -> NDArray[np.float64]:
        """The memory ``(n_memory,)`` after the last call (read-only view, NaN before the first call)."""
        return self._memory_view

    @property
    def initialised(self) -> bool:
        """Whether the memory is set (a call was made since construction or :meth:`reset`, or a memory given)."""
        return bool(self._w[_FRESH] == 0.0)

    def __call__(self, t: float, y: Any, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The command ``u (n_output,)`` of the law for the measurement ``y (n_y,)`` at time ``t``.

        Parameters
        ----------
        t : float
            The sample's time in seconds (the reference is sampled there); not before the previous call's.
        y : ndarray, shape (n_y,)
            The measured output: the pose error ``x_d^* x`` (8), then for a wrench-level law the body
            twist error ``[w, v]`` (6). float64; any other type is converted (which allocates).
        out : ndarray, shape (n_output,), optional
            Where to copy ``u`` (then returned); default: the stepper's own buffer.

        Returns
        -------
        ndarray, shape (n_output,)
            The command, of kind ``law.output_kind``: a read-only view of the stepper's buffer,
            overwritten by the next call (unless ``out`` is given).

        Raises
        ------
        ValueError
            ``y`` of another shape, a non-finite ``y`` or ``t``, or ``t`` before the previous call's.
        """
        if y.__class__ is not np.ndarray or y.dtype is not _F64 or y.shape != self._y_shape:
            y = self._coerce(y)
        if self._step is not None:
            try:
                status = self._step(t, y, self._w)
            except TypeError:  # a strided y (a column of an array): the entry takes contiguous ones
                status = self._step(float(t), np.ascontiguousarray(y), self._w)
            if status:
                self._refuse(t, y, status)
        else:
            self._numpy_call(t, y)
        if out is not None:
            out[...] = self._u
            return out
        return self._u_view

    def _coerce(self, y: Any) -> NDArray[np.float64]:
        a = np.asarray(y, dtype=np.float64)
        if a.shape != self._y_shape:
            raise ValueError(f"Expected y of shape {self._y_shape}, got {a.shape}")
        return a

    def _refuse(self, t: float, y: NDArray[np.float64], status: int) -> NoReturn:
        if status == -2:
            raise ValueError(f"Expected t >= the previous call's {float(self._w[_T_LAST])!r}, got {float(t)!r}")
        if status < 0:
            raise ValueError(f"Expected a finite t, got {float(t)!r}")
        raise ValueError(f"Expected a finite measurement y, got y[{status - 1}] = {float(y[status - 1])!r}")

    def _numpy_call(self, t: float, y: NDArray[np.float64]) -> None:
        """The numpy path: the law's methods, as ``simulate(backend="numpy")`` calls them."""
        if not math.isfinite(t):
            raise ValueError(f"Expected a finite t, got {float(t)!r}")
        if t < self._w[_T_LAST]:
            self._refuse(t, y, -2)
        bad = np.flatnonzero(~np.isfinite(y))
        if bad.size:
            raise ValueError(f"Expected a finite measurement y, got y[{bad[0]}] = {float(y[bad[0]])!r}")
        ref = self._sample(t)
        m = self._numpy_m
        if m is None:
            m = np.asarray(self.law.initial_memory(t, y, ref), dtype=np.float64)
        m_new = np.asarray(self.law.update(t, y, m, ref), dtype=np.float64)
        u = np.asarray(self.law.output(t, y, m_new, ref), dtype=np.float64)
        self._numpy_m = m_new
        self._m[:] = m_new
        self._u[:] = u
        self._w[_FRESH] = 0.0
        self._w[_T_LAST] = t
        self._w[_SAMPLES] += 1.0

    def __repr__(self) -> str:
        return f"Stepper({self.law!r}, period={self.period!r}, reference={self.reference!r}, backend={self.backend!r})"


_F64 = np.dtype(np.float64)
