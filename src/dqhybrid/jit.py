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

Hand-written because numba offers none of this: no way to compile a module's
numpy-style functions on scalars under a chosen ``fastmath``, and a disk cache
keyed by the defining file alone. See ``docs/conventions.md``.
"""

from __future__ import annotations

import builtins
import hashlib
import math
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numba
import numba.extending

__all__ = [
    "scalar_numpy",
    "compile_functions",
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
        functions the per-component kernels use, on scalars.

    Examples
    --------
    >>> snp = scalar_numpy()
    >>> snp.arctan2(1.0, 1.0) == math.atan2(1.0, 1.0), snp.where(False, 1.0, 2.0)
    (True, 2.0)
    """
    mod = types.ModuleType("dqhybrid_scalar_np")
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
