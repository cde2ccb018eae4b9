r"""The one compile helper of the per-component kernels (numba), layer 0.

The per-component functions of :mod:`dqhybrid.algebra._kernels` and
:mod:`dqhybrid.control._laws` are written once, with ``np.where`` /
``np.sqrt`` / ..., so that the numpy API broadcasts them over arrays. The
compiled loops (:mod:`dqhybrid.systems.compiled`, :mod:`dqhybrid.streams.fill`,
:mod:`dqhybrid.robots.serial`) run the very same code objects on scalars:

* :func:`compile_functions` compiles every function of the given modules with
  ``numba.njit``, with the name ``np`` of their code bound to
  :func:`scalar_numpy` (numba compiles ``np.where`` on scalars as 0-d array
  allocations; the stand-in's ``where(c, a, b)`` is ``a if c else b``,
  ``sqrt`` is ``math.sqrt``, ...) and with their calls of each other bound to
  the compiled versions (a plain ``numba.njit`` of ``dqmul`` would call
  ``qmul`` through its ``register_jitable`` overload, compiled on its own with
  other flags). The arithmetic is the code the numpy path runs, so the two
  paths agree to round-off.
* :func:`cached_entry` makes a compiled entry point, called from Python,
  ``nogil`` and cached on disk under a name carrying :func:`source_tag`.
  Numba's on-disk cache notices edits of the file that defines the entry
  point only, not of the files whose functions it calls and compiles into it:
  the tag is a hash of all of them (and of this file, whose stand-in and
  intrinsic are compiled into every entry point), so an edit of any gives a
  new cache name instead of silently running stale code.
* :func:`prefer_wide_vectors`, called at the top of a compiled function, lets
  LLVM vectorise it with 512-bit registers.
* :func:`borrowed` and :func:`borrowed_row` give arrays without reference
  counting, so that a loop calling small compiled kernels with array
  arguments (the generic loop of :mod:`dqhybrid.systems.compiled`) does not
  spend most of its time in atomic reference counts.

* :func:`kernel_module` registers a module of per-element kernels (the
  shipped ones call it at their top, a user's file may too), and
  :func:`kernel_function` compiles a function of one, with its module's
  names bound as the kernels see them: ``np`` the scalar stand-in, every
  function of a registered module its compiled version (same flags), every
  registered module a view of compiled functions. So a kernel in any module
  calls the same compiled algebra and laws. :func:`kernel_sources` lists the
  files a kernel depends on (its tag for the disk cache).

Hand-written because numba offers none of this: no way to compile a module's
numpy-style functions on scalars under a chosen ``fastmath``, and a disk cache
keyed by the defining file alone. See ``docs/conventions.md``.
"""

from __future__ import annotations

import builtins
import hashlib
import math
import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numba
import numba.extending
import numpy

__all__ = [
    "scalar_numpy",
    "compile_functions",
    "kernel_module",
    "kernel_modules",
    "is_kernel_module",
    "is_kernel_function",
    "kernel_function",
    "kernel_sources",
    "signature_kernel",
    "source_tag",
    "cached_entry",
    "prefer_wide_vectors",
    "borrowed",
    "borrowed_row",
]


def _where(c: Any, a: Any, b: Any) -> Any:
    return a if c else b


def scalar_numpy() -> types.ModuleType:
    """A stand-in for ``numpy`` inside the per-component kernels: scalar numba functions.

    Returns
    -------
    module
        A new module with ``where`` (``a if c else b``, inlined), ``sqrt``,
        ``sin``, ``cos``, ``arctan2`` (``math.atan2``) and ``abs``: the numpy
        functions the per-component kernels use, on scalars. Every other name
        is numpy's own (``np.exp``, ``np.pi``, ...), as numba compiles it.

    Examples
    --------
    >>> snp = scalar_numpy()
    >>> snp.arctan2(1.0, 1.0) == math.atan2(1.0, 1.0), snp.where(False, 1.0, 2.0)
    (True, 2.0)
    """
    mod = types.ModuleType("dqhybrid_scalar_np")
    vars(mod).update((k, v) for k, v in vars(numpy).items() if not k.startswith("_"))
    setattr(mod, "where", numba.njit(inline="always")(_where))  # setattr: a module has no declared attributes
    setattr(mod, "sqrt", math.sqrt)
    setattr(mod, "sin", math.sin)
    setattr(mod, "cos", math.cos)
    setattr(mod, "arctan2", math.atan2)
    setattr(mod, "abs", abs)
    return mod


def compile_functions(
    *modules: types.ModuleType, fastmath: bool | set[str] = False, inline: Literal["never", "always"] = "never"
) -> dict[str, Any]:
    """``numba.njit`` of every function defined in ``modules``, as the same code objects.

    The functions share one global namespace: ``np`` is :func:`scalar_numpy`,
    ``math`` the standard module (scalar kernels may call it directly), the numeric (non-boolean) module constants of every module are there
    (numba freezes them as compile-time constants), and every function name
    refers to its compiled version, so that the functions call each other
    compiled with the same flags. Each dispatcher compiles on its first use
    (from Python or from a compiled caller).

    Parameters
    ----------
    *modules : module
        Modules of per-component functions (scalar or broadcast arithmetic and
        the numpy functions :func:`scalar_numpy` provides). Functions a module
        imports from another one are compiled only if that module is given too.
    fastmath : bool or set of str
        Passed to ``numba.njit`` (the vectorised fast loops use
        ``{"contract"}``: fused multiply-adds, IEEE semantics otherwise).
    inline : {"never", "always"}
        Passed to ``numba.njit``. ``"always"`` inlines the functions into
        their compiled callers at numba's IR level, where they are compiled
        with the caller's flags; LLVM alone may leave them as calls (it did
        in the robot kernels).

    Returns
    -------
    dict
        Function name -> ``numba`` dispatcher.

    Raises
    ------
    ValueError
        If two of the modules define a function of the same name, or a
        numeric constant of the same name with different values (they share
        one namespace).

    Examples
    --------
    >>> from dqhybrid.algebra import _kernels
    >>> J = compile_functions(_kernels)
    >>> J["qmul"](0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # i j = k
    (0.0, 0.0, 0.0, 1.0)
    """
    g: dict[str, Any] = {"np": scalar_numpy(), "math": math, "__builtins__": builtins}
    for mod in modules:
        for name, value in vars(mod).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                if name in g and g[name] != value:
                    raise ValueError(
                        f"Expected the modules' constants to agree, got {name!r} = {g[name]!r} and, "
                        f"in {mod.__name__}, {value!r}"
                    )
                g[name] = value
    jitted: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for mod in modules:
        for name, fn in vars(mod).items():
            if isinstance(fn, types.FunctionType) and fn.__module__ == mod.__name__:
                if name in owner:
                    raise ValueError(
                        f"Expected modules with distinct function names, got {name!r} in both "
                        f"{owner[name]} and {mod.__name__}"
                    )
                owner[name] = mod.__name__
                clone = types.FunctionType(fn.__code__, g, name, fn.__defaults__, fn.__closure__)
                clone.__qualname__ = fn.__qualname__
                options: dict[str, Any] = {} if inline == "never" else {"inline": inline}
                jitted[name] = numba.njit(clone, fastmath=fastmath, **options)
    g.update(jitted)
    return jitted


#: The registered modules of per-element kernels, by name, in registration order.
_KERNEL_MODULES: dict[str, None] = {}
#: Per (module name, flags): that module's names as its kernels see them (see :func:`kernel_function`).
_VIEWS: dict[tuple[str, Any, str], tuple[types.ModuleType, dict[str, Any], dict[str, Any]]] = {}
_MODULE_VIEWS: dict[tuple[str, Any, str], tuple[types.ModuleType, types.ModuleType]] = {}
_FUNCTIONS: dict[tuple[Any, Any, str], Any] = {}
_SCALAR_NUMPY: dict[tuple[Any, str], types.ModuleType] = {}


def kernel_module(name: str) -> None:
    """Register the module ``name`` as a module of per-element kernels (call it as ``kernel_module(__name__)``).

    A kernel of a registered module is compiled as the shipped ones are
    (:func:`dqhybrid.kernels.compile_kernel`): in its module's namespace with
    ``np`` bound to :func:`scalar_numpy` and every function of a registered
    module (its own, those it imports from ``dqhybrid.kernels`` or from another
    registered module) bound to its compiled version with the same flags, and
    cached on disk under a tag of every source it depends on
    (:func:`kernel_sources`). Functions of a registered module are then
    callable from any kernel. Registering twice is harmless; nothing is
    compiled until a kernel is used.

    Parameters
    ----------
    name : str
        The module's ``__name__`` (it must be in ``sys.modules``: call this from
        the module itself, at its top).

    Raises
    ------
    TypeError
        If ``name`` is not a string.
    ValueError
        If no module of that name is imported.

    Examples
    --------
    >>> kernel_module("dqhybrid.algebra._kernels")  # the shipped algebra registers itself so
    >>> is_kernel_module("dqhybrid.algebra._kernels")
    True
    """
    if not isinstance(name, str):
        raise TypeError(f"Expected a module name (a str, pass __name__), got {type(name).__name__}")
    if name not in sys.modules:
        raise ValueError(
            f"Expected the name of an imported module (call kernel_module(__name__) from the module itself), got {name!r}"
        )
    _KERNEL_MODULES[name] = None


def kernel_modules() -> tuple[str, ...]:
    """The names of the registered kernel modules (:func:`kernel_module`), in registration order."""
    return tuple(_KERNEL_MODULES)


def is_kernel_module(name: str) -> bool:
    """Whether ``name`` is a registered kernel module (:func:`kernel_module`)."""
    return name in _KERNEL_MODULES


def is_kernel_function(fn: Any) -> bool:
    """Whether ``fn`` is a function of a registered kernel module, defined in that module's source file.

    A function made elsewhere under a registered module's name (a doctest of it, an ``exec``) is not:
    its names are not the module's, and its code has no file to cache.
    """
    if not (isinstance(fn, types.FunctionType) and fn.__module__ in _KERNEL_MODULES):
        return False
    path = getattr(sys.modules.get(fn.__module__), "__file__", None)
    return path is not None and Path(fn.__code__.co_filename).resolve() == Path(path).resolve()


def _flags(fastmath: bool | set[str]) -> Any:
    return tuple(sorted(fastmath)) if isinstance(fastmath, (set, frozenset)) else bool(fastmath)


def _numba_fastmath(flags: Any) -> bool | set[str]:
    return set(flags) if isinstance(flags, tuple) else flags


def _registered_function(value: Any) -> bool:
    return isinstance(value, types.FunctionType) and getattr(value, "__module__", None) in _KERNEL_MODULES


def _bind(value: Any, flags: Any, inline: str) -> Any:
    """``value`` (a name of a kernel module) as a kernel sees it."""
    if value is numpy:
        key = (flags, inline)
        if key not in _SCALAR_NUMPY:
            _SCALAR_NUMPY[key] = scalar_numpy()
        return _SCALAR_NUMPY[key]
    if _registered_function(value):
        return _compiled(value, flags, inline)
    if isinstance(value, types.ModuleType) and value.__name__ in _KERNEL_MODULES:
        at = (value.__name__, flags, inline)
        held = _MODULE_VIEWS.get(at)
        if held is None or held[0] is not value:
            held = (value, types.ModuleType(value.__name__, getattr(value, "__doc__", None)))
            _MODULE_VIEWS[at] = held
        vars(held[1]).update(_view(value, flags, inline))
        return held[1]
    return value


def _view(module: types.ModuleType, flags: Any, inline: str) -> dict[str, Any]:
    """The globals of ``module``'s compiled functions: its names bound by :func:`_bind` (memoised).

    One dict per module and flags, made again for a new module object of the name (a module
    imported anew) and refreshed in place when the module's names changed (a reload): what a
    function compiled before saw stays frozen in its code, what compiles next sees the module now.
    """
    key = (module.__name__, flags, inline)
    current = vars(module)
    held = _VIEWS.get(key)
    if held is not None and held[0] is module:
        _, seen, g = held
        if len(seen) == len(current) and all(current.get(k, seen) is v for k, v in seen.items()):
            return g
    else:
        seen, g = {}, {}
        _VIEWS[key] = (module, seen, g)
    seen.clear()
    seen.update(current)  # first: modules that import from each other see this view as it is being filled
    for name, value in list(current.items()):
        g[name] = _bind(value, flags, inline)
    g.setdefault("__builtins__", builtins)
    return g


def _clone(fn: types.FunctionType, flags: Any, inline: str) -> types.FunctionType:
    module = sys.modules[fn.__module__]
    clone = types.FunctionType(fn.__code__, _view(module, flags, inline), fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = fn.__qualname__
    clone.__kwdefaults__ = fn.__kwdefaults__
    return clone


def _compiled(fn: types.FunctionType, flags: Any, inline: str) -> Any:
    key = (fn, flags, inline)
    if key not in _FUNCTIONS:
        options: dict[str, Any] = {} if inline == "never" else {"inline": inline}
        _FUNCTIONS[key] = numba.njit(_clone(fn, flags, inline), fastmath=_numba_fastmath(flags), **options)
    return _FUNCTIONS[key]


def _check_registered(fn: Any) -> types.FunctionType:
    if not isinstance(fn, types.FunctionType):
        raise TypeError(f"Expected a Python function (def), got {type(fn).__name__}")
    if fn.__module__ not in _KERNEL_MODULES:
        raise ValueError(
            f"Expected a function of a registered kernel module, got {fn.__qualname__!r} of {fn.__module__!r}: "
            "call dqhybrid.kernels.kernel_module(__name__) in that module"
        )
    return fn


def kernel_function(
    fn: Callable[..., Any], *, fastmath: bool | set[str] = False, inline: Literal["never", "always"] = "never"
) -> Any:
    """``fn``, a function of a registered kernel module, compiled with its module's names bound for kernels.

    The compiled function's globals are its module's, with ``np`` bound to
    :func:`scalar_numpy`, every function of a registered module (:func:`kernel_module`)
    bound to its compiled version with the same flags and every registered
    module to a module of those: so the functions call each other compiled, and
    each module keeps its own names (two modules may define a function of the
    same name). Memoised per function and flags; compiled on first use
    (``numba.njit`` without a signature; for the kernel ABI see
    :func:`dqhybrid.kernels.compile_kernel`).

    Parameters
    ----------
    fn : function
        A function defined in a registered module.
    fastmath : bool or set of str
        Passed to ``numba.njit``, for ``fn`` and every function it reaches.
    inline : {"never", "always"}
        Passed to ``numba.njit``, likewise.

    Returns
    -------
    numba dispatcher

    Raises
    ------
    TypeError, ValueError
        If ``fn`` is not a Python function, or its module is not registered.

    Examples
    --------
    >>> from dqhybrid.algebra import _kernels
    >>> kernel_function(_kernels.qmul)(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # i j = k
    (0.0, 0.0, 0.0, 1.0)
    """
    if inline not in ("never", "always"):
        raise ValueError(f"Expected inline 'never' or 'always', got {inline!r}")
    return _compiled(_check_registered(fn), _flags(fastmath), inline)


def kernel_sources(fn: Callable[..., Any]) -> tuple[Path, ...]:
    """The source files a kernel of a registered module compiles in: its module's and those it reaches.

    Its own module, then (breadth first, each once) every registered module whose
    functions or which itself is a name of a module already listed: the files
    whose edit may change the kernel's compiled code, this one (``jit.py``)
    aside. Their :func:`source_tag` names the kernel's disk cache.

    Raises
    ------
    TypeError, ValueError
        As :func:`kernel_function`; ``TypeError`` if a module has no source file.

    Examples
    --------
    >>> from dqhybrid.control import _laws
    >>> [p.name for p in kernel_sources(_laws.hybrid_twist)]
    ['_laws.py', '_kernels.py']
    """
    start = _check_registered(fn).__module__
    seen: dict[str, None] = {}
    todo = [start]
    while todo:
        name = todo.pop(0)
        if name in seen:
            continue
        seen[name] = None
        for value in vars(sys.modules[name]).values():
            if _registered_function(value):
                todo.append(value.__module__)
            elif isinstance(value, types.ModuleType) and value.__name__ in _KERNEL_MODULES:
                todo.append(value.__name__)
    return tuple(_source_path(sys.modules[name]) for name in seen)


def signature_kernel(fn: Callable[..., Any], signature: Any) -> Any:
    """``fn``, a function of a registered kernel module, compiled now with ``signature`` and cached on disk.

    As :func:`kernel_function` (its module's names bound for kernels, IEEE
    semantics, no inlining), with an explicit ``numba`` signature, ``nogil=True``
    and ``error_model="numpy"`` (division as numpy's), and cached on disk as
    ``{name}_{tag}`` with ``tag`` the :func:`source_tag` of
    :func:`kernel_sources`: an edit of any file it compiles in gives a new
    cache name. A closure (a function made by a factory: its cells are not in
    its code) is compiled in memory only, as its cached code would be another
    closure's.

    Raises
    ------
    TypeError, ValueError
        As :func:`kernel_function`; numba's own errors if ``fn`` does not compile.
    """
    fn = _check_registered(fn)
    clone = _clone(fn, False, "never")
    if fn.__closure__ is not None:
        return numba.njit(signature, nogil=True, error_model="numpy")(clone)
    clone.__qualname__ = f"{fn.__name__}_{source_tag(*kernel_sources(fn))}"
    return numba.njit(signature, cache=True, nogil=True, error_model="numpy")(clone)


def _source_path(source: types.ModuleType | str | Path) -> Path:
    if isinstance(source, types.ModuleType):
        path = getattr(source, "__file__", None)
        if path is None:
            raise TypeError(f"Expected a module with a source file, got {source.__name__} (no __file__)")
        return Path(path)
    if isinstance(source, (str, Path)):
        return Path(source)
    raise TypeError(f"Expected a module or a path, got {type(source).__name__}")


def source_tag(*sources: types.ModuleType | str | Path) -> str:
    """A hash of the source files whose code an entry point compiles, for its cache name.

    Parameters
    ----------
    *sources : module or str or path
        Every module (or file) defining a function that the entry point
        compiles, its own included. This file is always hashed as well: its
        :func:`scalar_numpy` and :func:`prefer_wide_vectors` end up in every
        entry point.

    Returns
    -------
    str
        12 hexadecimal digits of the SHA-256 of the files' bytes, in the
        order given (this file first). It changes when any of them changes.

    Examples
    --------
    >>> from dqhybrid.algebra import _kernels
    >>> len(source_tag(_kernels)), source_tag(_kernels) == source_tag(_kernels.__file__)
    (12, True)
    """
    h = hashlib.sha256()
    for path in (Path(__file__), *map(_source_path, sources)):
        data = path.read_bytes()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:12]


def cached_entry(
    fn: Callable[..., Any],
    tag: str,
    globals_: dict[str, Any] | None = None,
    fastmath: bool | set[str] = False,
    name: str | None = None,
    parallel: bool = False,
) -> Any:
    """A compiled entry point of ``fn`` (called from Python): ``nogil``, cached on disk as ``name_tag``.

    Parameters
    ----------
    fn : function
        The Python function; it is cloned (same code object), so ``fn`` itself
        stays uncompiled and may serve several entry points.
    tag : str
        :func:`source_tag` of every file whose code the entry point compiles:
        it is part of the cache name (``__qualname__ = f"{name}_{tag}"``).
    globals_ : dict, optional
        The clone's globals (default ``fn.__globals__``), e.g. to bind some
        of its names to other functions for a variant.
    fastmath : bool or set of str
        Passed to ``numba.njit``.
    name : str, optional
        Name of the entry point (default ``fn.__name__``); distinct variants of
        one ``fn`` need distinct names, or they would share a cache file.
    parallel : bool
        Passed to ``numba.njit`` (for ``numba.prange`` loops).

    Returns
    -------
    numba dispatcher
        Compiled with ``cache=True, nogil=True, error_model="numpy"`` on its
        first call (or loaded from the cache).
    """
    name = fn.__name__ if name is None else name
    clone = types.FunctionType(fn.__code__, fn.__globals__ if globals_ is None else globals_, name, fn.__defaults__)
    clone.__qualname__ = f"{name}_{tag}"
    options: dict[str, Any] = {"parallel": True} if parallel else {}  # the default flags otherwise, as before
    return numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=fastmath, **options)(clone)


@numba.extending.intrinsic
def prefer_wide_vectors(typingctx: Any) -> Any:
    """Let LLVM vectorise the calling function with 512-bit registers where the CPU has them.

    Call it (no arguments) at the top of a compiled function. It adds the LLVM
    function attribute ``"prefer-vector-width"="512"``: on AVX-512 CPUs LLVM
    otherwise keeps to 256 bits (a tuning choice against the clock throttling
    of early AVX-512 parts), and the fast loop runs ~1.5x slower.
    Performance only: the lanes are independent and no float reduction is
    vectorised, so the results are the same bit for bit (llvmlite's attribute
    set only knows a fixed list of names, hence the ``set.add``).
    """

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        try:
            set.add(builder.function.attributes, '"prefer-vector-width"="512"')
        except TypeError:  # pragma: no cover - a future llvmlite without a set of attributes: 256 bits
            pass
        return context.get_dummy_value()

    return numba.types.none(), codegen


def _borrowed_codegen(
    context: Any, builder: Any, arr_type: Any, out_type: Any, data: Any, shape: Any, strides: Any
) -> Any:
    from numba.np.arrayobj import make_array, populate_array

    out = make_array(out_type)(context, builder)
    populate_array(
        out,
        data=data,
        shape=shape,
        strides=strides,
        itemsize=context.get_constant(numba.types.intp, context.get_abi_sizeof(context.get_data_type(arr_type.dtype))),
        meminfo=None,
    )
    return out._getvalue()


@numba.extending.intrinsic
def borrowed(typingctx: Any, arr: Any) -> Any:
    """``arr`` as an array without a memory-info pointer: passing it to a compiled call costs no reference count.

    Numba counts references to an array's memory with atomic operations on
    every array argument of a call it does not inline (~20 ns per array
    argument, measured: most of a small kernel's time). A borrowed array
    carries no memory-info, so those operations do nothing. It must not outlive
    ``arr`` (use it only within the function that holds ``arr``).
    """
    if not isinstance(arr, numba.types.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        from numba.np.arrayobj import make_array

        a = make_array(arr)(context, builder, args[0])
        return _borrowed_codegen(context, builder, arr, arr, a.data, a.shape, a.strides)

    return arr(arr), codegen


@numba.extending.intrinsic
def borrowed_row(typingctx: Any, arr: Any, i: Any) -> Any:
    """Row ``i`` of a C-contiguous 2-D array as a 1-D C array without a memory-info (see :func:`borrowed`)."""
    if not (isinstance(arr, numba.types.Array) and arr.ndim == 2 and arr.layout == "C"):
        return None
    row_type = numba.types.Array(arr.dtype, 1, "C")

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        from numba.core import cgutils
        from numba.np.arrayobj import make_array

        a = make_array(arr)(context, builder, args[0])
        ncols = builder.extract_value(a.shape, 1)
        data = builder.gep(a.data, [builder.mul(args[1], ncols)])
        step = builder.extract_value(a.strides, 1)
        return _borrowed_codegen(
            context,
            builder,
            arr,
            row_type,
            data,
            cgutils.pack_array(builder, [ncols]),
            cgutils.pack_array(builder, [step]),
        )

    return row_type(arr, numba.types.intp), codegen
