"""Conversions to and from other libraries' rigid-transform types.

- :class:`scipy.spatial.transform.RigidTransform` (scipy >= 1.16): its dual
  quaternions use the reference-frame translation ``x = r + e 1/2 p r`` like
  ours. scipy canonicalises the sign (``-x`` becomes ``x``) when it *stores* a
  transform, so ``to_rigid_transform`` loses the sign; ``from_rigid_transform``
  returns scipy's representative (``r_w >= 0``).
- ``dqrobotics.DQ`` (optional; never needed at run time): exact both ways, sign
  kept.

See ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq

if TYPE_CHECKING:
    from dqrobotics import DQ
    from scipy.spatial.transform import RigidTransform

__all__ = ["to_rigid_transform", "from_rigid_transform", "to_dqrobotics", "from_dqrobotics"]


def to_rigid_transform(x: RealArrayLike) -> RigidTransform:
    """A scipy ``RigidTransform`` (single or stacked) from unit dual quaternions ``(8,)`` or ``(N, 8)``.

    Only these two shapes (``(...)`` batches of more axes raise), as scipy's
    transforms are at most one-dimensional.

    The sign of ``x`` is lost: ``x`` and ``-x`` give the same transform.
    """
    from scipy.spatial.transform import RigidTransform

    x = as_dq(x)
    check_unit_dq(x)
    if x.ndim > 2:
        raise ValueError(f"Expected x to have shape (8,) or (N, 8) for RigidTransform, got {x.shape}")
    return RigidTransform.from_dual_quat(x, scalar_first=True)


def from_rigid_transform(transform: RigidTransform) -> NDArray[np.float64]:
    """Unit dual quaternions ``(8,)`` or ``(N, 8)`` from a scipy ``RigidTransform``, ``r_w >= 0``.

    The layout is ours, ``(..., 8)`` = ``[w, x, y, z, w', x', y', z']`` with the
    reference-frame translation (scipy's ``as_dual_quat(scalar_first=True)``).
    """
    x = np.asarray(transform.as_dual_quat(scalar_first=True), dtype=np.float64)
    return np.where(x[..., :1] < 0.0, -x, x)


def to_dqrobotics(x: RealArrayLike) -> DQ | list[Any]:
    """``dqrobotics.DQ`` for a single ``(8,)`` array, or a nested list of them for a batch ``(..., 8)``."""
    from dqrobotics import DQ

    x = as_dq(x)
    if x.ndim == 1:
        return DQ(x.tolist())
    return [to_dqrobotics(row) for row in x]


def from_dqrobotics(value: DQ | list[Any] | tuple[Any, ...]) -> NDArray[np.float64]:
    """Array ``(..., 8)`` from a ``dqrobotics.DQ`` or a (nested) sequence of them."""
    from dqrobotics import vec8

    if isinstance(value, (list, tuple)):
        return np.stack([from_dqrobotics(v) for v in value])
    return np.asarray(vec8(value), dtype=np.float64)
