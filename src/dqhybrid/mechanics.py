r"""Rigid-body facts shared by the layers (layer 0): what an inertia tensor must satisfy.

See ``docs/conventions.md`` and ``docs/dynamics.md``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike

__all__ = ["check_inertia", "check_radius_of_gyration", "ImplausibleInertiaWarning", "MAX_RADIUS_OF_GYRATION"]

#: The largest radius of gyration ``sqrt(I / m)`` (m) a body's principal moment may give without a
#: warning. No spacecraft, vehicle or robot link comes near it (the ISS's is about 30 m); an inertia
#: given in kg mm^2 (10^6 times too large) gives radii 1000 times too large and is caught.
MAX_RADIUS_OF_GYRATION = 100.0


class ImplausibleInertiaWarning(UserWarning):
    """A rigid body's mass and inertia give a radius of gyration above :data:`MAX_RADIUS_OF_GYRATION`.

    Almost always a mistake of unit (an inertia in kg mm^2 or g cm^2, a mass in tonnes); the
    simulation still runs. A warning, not an error: a user who means it can filter it
    (``warnings.filterwarnings("ignore", category=ImplausibleInertiaWarning)``).
    """


def check_radius_of_gyration(
    inertia: RealArrayLike, mass: float, name: str = "inertia", *, stacklevel: int = 2
) -> float:
    """The largest radius of gyration ``sqrt(I3 / m)`` (m); warn :class:`ImplausibleInertiaWarning` above
    :data:`MAX_RADIUS_OF_GYRATION`.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        The inertia tensor (kg m^2), already checked by :func:`check_inertia`.
    mass : float
        The mass (kg), > 0.
    name : str
        How the warning names the inertia.
    stacklevel : int
        Passed to :func:`warnings.warn` (so that it points at the user's line).

    Returns
    -------
    float
        ``sqrt(I3 / m)`` with ``I3`` the largest principal moment.

    Examples
    --------
    >>> round(check_radius_of_gyration(np.diag([1.0, 1.5, 2.0]), 2.0), 6)
    1.0
    """
    top = float(np.max(np.linalg.eigvalsh(np.asarray(inertia, dtype=np.float64))))
    radius = math.sqrt(top / float(mass))
    if radius > MAX_RADIUS_OF_GYRATION:
        warnings.warn(
            f"{name} with mass {float(mass):g} kg gives a radius of gyration sqrt(I/m) = {radius:.3g} m (above "
            f"{MAX_RADIUS_OF_GYRATION:g} m): is the inertia in kg m^2 (not kg mm^2 or g cm^2)?",
            ImplausibleInertiaWarning,
            stacklevel=stacklevel + 1,
        )
    return radius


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
