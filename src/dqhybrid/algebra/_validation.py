"""Input checks for the public boundary of :mod:`dqhybrid.algebra`.

Errors are ``ValueError``/``TypeError`` that name the argument, what was
expected and what arrived. Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike

#: Tolerance on ``| |r| - 1 |`` and ``|r . d|`` when a unit dual quaternion is
#: required. Values further from the manifold raise; use ``normalize`` first.
UNIT_ATOL = 1e-6


def as_components(value: RealArrayLike, name: str, size: int) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array with last axis ``size``, all finite."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"Expected {name} to be array-like of real numbers with shape (..., {size}), got {type(value).__name__}"
        ) from exc
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"Expected {name} to have shape (..., {size}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Expected {name} to contain only finite values, got NaN or inf")
    return arr


def as_dq(value: RealArrayLike, name: str = "x") -> NDArray[np.float64]:
    """A dual-quaternion array ``(..., 8)``."""
    return as_components(value, name, 8)


def as_quat(value: RealArrayLike, name: str = "q") -> NDArray[np.float64]:
    """A quaternion array ``(..., 4)``."""
    return as_components(value, name, 4)


def as_vec3(value: RealArrayLike, name: str = "v") -> NDArray[np.float64]:
    """A 3-vector array ``(..., 3)``."""
    return as_components(value, name, 3)


def unit_violation(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Largest of ``| |r|^2 - 1 |`` and ``2 |r . d|`` per dual quaternion."""
    r = x[..., :4]
    d = x[..., 4:]
    return np.maximum(np.abs(np.sum(r * r, axis=-1) - 1.0), 2.0 * np.abs(np.sum(r * d, axis=-1)))


def check_unit_dq(x: NDArray[np.float64], name: str = "x", atol: float = UNIT_ATOL) -> None:
    """Raise ``ValueError`` unless every entry of ``x`` is a unit dual quaternion."""
    viol = unit_violation(x)
    if viol.size and np.max(viol) > atol:
        worst = float(np.max(viol))
        raise ValueError(
            f"Expected {name} to be unit dual quaternion(s) (|r| = 1 and r.d = 0 within "
            f"{atol:g}), got a deviation of {worst:.3g}; project it with dqhybrid.algebra.normalize"
        )


def check_unit_quat(q: NDArray[np.float64], name: str = "q", atol: float = UNIT_ATOL) -> None:
    """Raise ``ValueError`` unless every entry of ``q`` is a unit quaternion."""
    viol = np.abs(np.sum(q * q, axis=-1) - 1.0)
    if viol.size and np.max(viol) > atol:
        raise ValueError(
            f"Expected {name} to be unit quaternion(s) (|q| = 1 within {atol:g}), "
            f"got a deviation of {float(np.max(viol)):.3g}"
        )


def check_frame(frame: str) -> str:
    """Validate the translation-convention keyword."""
    if frame not in ("reference", "body"):
        raise ValueError(f"Expected frame to be 'reference' or 'body', got {frame!r}")
    return frame
