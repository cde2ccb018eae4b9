"""A thin frozen value class over the array functions, for interactive use.

Arrays remain the source of truth: every method calls the function of the same
name in :mod:`dqhybrid.algebra.dualquat`. See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dqhybrid.algebra import dualquat as dq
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

    wxyz_wxyz: np.ndarray

    def __post_init__(self):
        arr = as_dq(self.wxyz_wxyz, "wxyz_wxyz").copy()
        arr.setflags(write=False)
        object.__setattr__(self, "wxyz_wxyz", arr)

    @classmethod
    def identity(cls, batch_shape=()):
        return cls(np.broadcast_to(dq.IDENTITY, tuple(batch_shape) + (8,)))

    @classmethod
    def from_rotation_translation(cls, r, p, frame="reference"):
        return cls(dq.from_rotation_translation(r, p, frame=frame))

    @classmethod
    def from_matrix(cls, matrix):
        return cls(dq.from_matrix(matrix))

    @classmethod
    def exp(cls, xi):
        return cls(dq.exp(xi))

    @property
    def shape(self):
        """Batch shape (the array's shape without its last axis)."""
        return self.wxyz_wxyz.shape[:-1]

    def __mul__(self, other):
        if isinstance(other, DualQuaternion):
            return DualQuaternion(dq.mul(self.wxyz_wxyz, other.wxyz_wxyz))
        return DualQuaternion(self.wxyz_wxyz * np.asarray(other, dtype=np.float64)[..., None])

    def __rmul__(self, other):
        return DualQuaternion(self.wxyz_wxyz * np.asarray(other, dtype=np.float64)[..., None])

    def __add__(self, other):
        if not isinstance(other, DualQuaternion):
            return NotImplemented
        return DualQuaternion(self.wxyz_wxyz + other.wxyz_wxyz)

    def __sub__(self, other):
        if not isinstance(other, DualQuaternion):
            return NotImplemented
        return DualQuaternion(self.wxyz_wxyz - other.wxyz_wxyz)

    def __neg__(self):
        return DualQuaternion(-self.wxyz_wxyz)

    def __getitem__(self, index):
        return DualQuaternion(self.wxyz_wxyz[index])

    def conj(self):
        return DualQuaternion(dq.conj(self.wxyz_wxyz))

    def inv(self):
        return DualQuaternion(dq.inv(self.wxyz_wxyz))

    def normalize(self):
        return DualQuaternion(dq.normalize(self.wxyz_wxyz))

    def log(self):
        return DualQuaternion(dq.log(self.wxyz_wxyz))

    def pow(self, t):
        return DualQuaternion(dq.pow(self.wxyz_wxyz, t))

    def norm(self):
        return dq.norm(self.wxyz_wxyz)

    def rotation(self):
        return dq.rotation(self.wxyz_wxyz)

    def translation(self, frame="reference"):
        return dq.translation(self.wxyz_wxyz, frame=frame)

    def as_matrix(self):
        return dq.as_matrix(self.wxyz_wxyz)

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.wxyz_wxyz, dtype=dtype)

    def __repr__(self):
        if self.wxyz_wxyz.ndim == 1:
            w = self.wxyz_wxyz
            return (
                f"DualQuaternion({w[0]:.6g} + {w[1]:.6g}i + {w[2]:.6g}j + {w[3]:.6g}k"
                f" + e({w[4]:.6g} + {w[5]:.6g}i + {w[6]:.6g}j + {w[7]:.6g}k))"
            )
        return f"DualQuaternion(batch_shape={self.shape})"
