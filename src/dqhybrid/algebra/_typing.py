"""Type aliases of the public API's array arguments (for annotations only).

``numpy.typing.ArrayLike`` admits strings and bytes (``np.asarray("x")`` is a
valid array), so a checker would accept ``mul(1, "x")``. Our functions take
real numbers only: :data:`RealArrayLike` is ``ArrayLike`` narrowed to Python
bools, ints and floats and (nested) sequences of them, or any object with
``__array__`` (an ndarray, a numpy scalar, a ``DualQuaternion``; the dtype of
an array is not checked, as numpy's stubs often leave it ``Any``, and a
narrower one would make ``np.asarray(x, dtype=np.float64)`` lose its dtype).
It is modelled on numpy's private ``_ArrayLikeFloat_co``, restated here with
public names. Outputs are ``numpy.typing.NDArray[np.float64]``.
See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Protocol, TypeAlias, TypeVar

import numpy as np

__all__ = ["RealArrayLike"]

_T_co = TypeVar("_T_co", covariant=True)


class _NestedSequence(Protocol[_T_co]):
    """A (nested) sequence of ``_T_co``, not a ``str`` (its ``__contains__`` takes ``str`` only)."""

    def __len__(self, /) -> int: ...

    def __getitem__(self, index: int, /) -> _T_co | _NestedSequence[_T_co]: ...

    def __contains__(self, x: object, /) -> bool: ...

    def __iter__(self, /) -> Iterator[_T_co | _NestedSequence[_T_co]]: ...

    def __reversed__(self, /) -> Iterator[_T_co | _NestedSequence[_T_co]]: ...

    def count(self, value: Any, /) -> int: ...

    def index(self, value: Any, /) -> int: ...


class _SupportsRealArray(Protocol):
    """An object numpy converts to an array (an ndarray, a numpy scalar, a ``DualQuaternion``)."""

    def __array__(self) -> np.ndarray[Any, np.dtype[Any]]: ...


#: What ``np.asarray(value, dtype=np.float64)`` reads as real numbers: a float, an int or a bool,
#: an ndarray or numpy scalar, or (nested) sequences of them. Not a str, bytes, complex or None.
RealArrayLike: TypeAlias = _SupportsRealArray | _NestedSequence[_SupportsRealArray] | float | _NestedSequence[float]
