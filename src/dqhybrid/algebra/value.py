"""A thin frozen value class over the array functions, for interactive use.

Arrays remain the source of truth: every method calls the function of the same
name in :mod:`dqhybrid.algebra.dualquat`. See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

from dqhybrid.algebra import dualquat as dq
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq

__all__ = ["DualQuaternion"]


@dataclass(frozen=True, eq=False)
class DualQuaternion:
    """One dual quaternion or a batch, stored as ``wxyz_wxyz`` with shape ``(..., 8)``.

    Examples
    --------
    >>> x = DualQuaternion.from_rotation_translation([1, 0, 0, 0], [1, 2, 3])
    >>> (x * x.inv()).wxyz_wxyz
    array([1., 0., 0., 0., 0., 0., 0., 0.])
    """

    wxyz_wxyz: NDArray[np.float64]

    def __post_init__(self) -> None:
        arr = as_dq(self.wxyz_wxyz, "wxyz_wxyz").copy()
        arr.setflags(write=False)
        object.__setattr__(self, "wxyz_wxyz", arr)

    @classmethod
    def identity(cls, batch_shape: tuple[int, ...] = ()) -> DualQuaternion:
        return cls(np.broadcast_to(dq.IDENTITY, tuple(batch_shape) + (8,)))

    @classmethod
    def from_rotation_translation(cls, r: RealArrayLike, p: RealArrayLike, frame: str = "reference") -> DualQuaternion:
        return cls(dq.from_rotation_translation(r, p, frame=frame))

    @classmethod
    def from_matrix(cls, matrix: RealArrayLike) -> DualQuaternion:
        return cls(dq.from_matrix(matrix))

    @classmethod
    def exp(cls, xi: RealArrayLike) -> DualQuaternion:
        return cls(dq.exp(xi))

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape (the array's shape without its last axis)."""
        return self.wxyz_wxyz.shape[:-1]

    def __mul__(self, other: DualQuaternion | RealArrayLike) -> DualQuaternion:
        if isinstance(other, DualQuaternion):
            return DualQuaternion(dq.mul(self.wxyz_wxyz, other.wxyz_wxyz))
        return DualQuaternion(self.wxyz_wxyz * np.asarray(other, dtype=np.float64)[..., None])

    def __rmul__(self, other: RealArrayLike) -> DualQuaternion:
        return DualQuaternion(self.wxyz_wxyz * np.asarray(other, dtype=np.float64)[..., None])

    def __add__(self, other: object) -> DualQuaternion:
        if not isinstance(other, DualQuaternion):
            return NotImplemented
        return DualQuaternion(self.wxyz_wxyz + other.wxyz_wxyz)

    def __sub__(self, other: object) -> DualQuaternion:
        if not isinstance(other, DualQuaternion):
            return NotImplemented
        return DualQuaternion(self.wxyz_wxyz - other.wxyz_wxyz)

    def __neg__(self) -> DualQuaternion:
        return DualQuaternion(-self.wxyz_wxyz)

    def __getitem__(self, index: Any) -> DualQuaternion:
        return DualQuaternion(self.wxyz_wxyz[index])

    def conj(self) -> DualQuaternion:
        return DualQuaternion(dq.conj(self.wxyz_wxyz))

    def inv(self) -> DualQuaternion:
        return DualQuaternion(dq.inv(self.wxyz_wxyz))

    def normalize(self) -> DualQuaternion:
        return DualQuaternion(dq.normalize(self.wxyz_wxyz))

    def log(self) -> DualQuaternion:
        return DualQuaternion(dq.log(self.wxyz_wxyz))

    def pow(self, t: RealArrayLike) -> DualQuaternion:
        return DualQuaternion(dq.pow(self.wxyz_wxyz, t))

    def norm(self) -> NDArray[np.float64]:
        return dq.norm(self.wxyz_wxyz)

    def rotation(self) -> NDArray[np.float64]:
        return dq.rotation(self.wxyz_wxyz)

    def translation(self, frame: str = "reference") -> NDArray[np.float64]:
        return dq.translation(self.wxyz_wxyz, frame=frame)

    def as_matrix(self) -> NDArray[np.float64]:
        return dq.as_matrix(self.wxyz_wxyz)

    def __array__(self, dtype: DTypeLike | None = None, copy: bool | None = None) -> NDArray[Any]:
        return np.asarray(self.wxyz_wxyz, dtype=dtype)

    def __repr__(self) -> str:
        if self.wxyz_wxyz.ndim == 1:
            w = self.wxyz_wxyz
            return (
                f"DualQuaternion({w[0]:.6g} + {w[1]:.6g}i + {w[2]:.6g}j + {w[3]:.6g}k"
                f" + e({w[4]:.6g} + {w[5]:.6g}i + {w[6]:.6g}j + {w[7]:.6g}k))"
            )
        return f"DualQuaternion(batch_shape={self.shape})"
