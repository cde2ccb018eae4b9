r"""Rigid-body facts shared by the layers (layer 0): what an inertia tensor must satisfy.

See ``docs/conventions.md`` and ``docs/dynamics.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike

__all__ = ["check_inertia"]


def check_inertia(inertia: RealArrayLike, name: str = "inertia") -> NDArray[np.float64]:
    """``inertia`` as a float64 ``(3, 3)`` array if it is a rigid body's inertia tensor, else ``ValueError``.

    A rigid body's inertia about its centre of mass is symmetric (to
    ``1e-12`` relative), positive definite, and its principal moments
    ``I1 <= I2 <= I3`` satisfy the triangle inequality ``I1 + I2 >= I3``
    (to ``1e-12`` relative; equality is a flat plate).

    Examples
    --------
    >>> check_inertia(np.diag([1.0, 2.0, 4.0]))
    Traceback (most recent call last):
    ...
    ValueError: Expected inertia with principal moments satisfying I1 + I2 >= I3 (no rigid body has others), got principal moments (1, 2, 4)
    """
    J = np.asarray(inertia, dtype=np.float64)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise ValueError(f"Expected {name} to be a 3x3 matrix of finite numbers, got {inertia!r}")
    scale = float(np.max(np.abs(J)))
    if scale == 0.0 or float(np.max(np.abs(J - J.T))) > 1e-12 * scale:
        raise ValueError(f"Expected {name} to be a symmetric matrix, got {J.tolist()}")
    moments = np.linalg.eigvalsh(J)
    shown = ", ".join(f"{v:.6g}" for v in moments)
    if moments[0] <= 0.0:
        raise ValueError(f"Expected {name} to be a positive definite matrix, got principal moments ({shown})")
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-12):
        raise ValueError(
            f"Expected {name} with principal moments satisfying I1 + I2 >= I3 (no rigid body has "
            f"others), got principal moments ({shown})"
        )
    return J
