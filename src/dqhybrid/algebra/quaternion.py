"""Quaternions on float64 arrays ``(..., 4)`` stored scalar first, ``[w, x, y, z]``.

Hamilton convention (``ij = k``); rotations act as ``v' = q v q*`` (active, vector
in the reference frame). Every function broadcasts over leading axes like numpy.
See ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_quat, as_vec3, check_unit_quat

__all__ = [
    "quat_mul",
    "quat_conj",
    "quat_norm",
    "quat_squared_norm",
    "quat_inv",
    "quat_exp",
    "quat_log",
    "quat_rotate",
    "quat_from_axis_angle",
    "quat_as_axis_angle",
    "quat_as_matrix",
    "quat_from_matrix",
]


def _unpack(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    return q[..., 0], q[..., 1], q[..., 2], q[..., 3]


def quat_mul(a: RealArrayLike, b: RealArrayLike) -> NDArray[np.float64]:
    """Hamilton product ``a b``.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)

    Examples
    --------
    >>> quat_mul([0, 1, 0, 0], [0, 0, 1, 0])  # i j = k
    array([0., 0., 0., 1.])
    """
    a = as_quat(a, "a")
    b = as_quat(b, "b")
    return np.stack(K.qmul(*_unpack(a), *_unpack(b)), axis=-1)


def quat_conj(q: RealArrayLike) -> NDArray[np.float64]:
    """Conjugate ``q* = w - x i - y j - z k``, shape ``(..., 4)``."""
    q = as_quat(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_squared_norm(q: RealArrayLike) -> NDArray[np.float64]:
    """``|q|^2 = q q*``, shape ``(...)``."""
    q = as_quat(q)
    return np.sum(q * q, axis=-1)


def quat_norm(q: RealArrayLike) -> NDArray[np.float64]:
    """``|q|``, shape ``(...)``."""
    return np.sqrt(quat_squared_norm(q))


def quat_inv(q: RealArrayLike) -> NDArray[np.float64]:
    """Inverse ``q* / |q|^2`` of quaternions ``(..., 4)``, shape ``(..., 4)``; raises ``ValueError`` for a zero quaternion."""
    q = as_quat(q)
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    if np.any(n2 == 0.0):
        raise ValueError("Expected q to be non-zero, got a zero quaternion")
    return q * np.array([1.0, -1.0, -1.0, -1.0]) / n2


def quat_exp(v: RealArrayLike) -> NDArray[np.float64]:
    """Exponential of a pure quaternion ``v`` given as a 3-vector ``(..., 3)``.

    ``exp(phi n) = cos(phi) + n sin(phi)`` with ``phi = |v|``; NaN-free at 0.

    Returns
    -------
    ndarray, shape (..., 4)
        A unit quaternion.

    Examples
    --------
    >>> quat_exp([0, 0, np.pi / 4]).round(6)  # a rotation of pi/2 about z
    array([0.707107, 0.      , 0.      , 0.707107])
    """
    v = as_vec3(v, "v")
    phi_sq = np.sum(v * v, axis=-1)
    sinc, _ = K.sinc_and_c2(phi_sq)
    return np.concatenate([K.cos_of_sqrt(phi_sq)[..., None], v * sinc[..., None]], axis=-1)


def quat_log(q: RealArrayLike) -> NDArray[np.float64]:
    """Sign-preserving logarithm of a unit quaternion, as a 3-vector ``(..., 3)``.

    Returns ``phi n`` with ``phi = atan2(|q_v|, q_w) in [0, pi]``, so that
    ``quat_exp(quat_log(q)) == q`` and ``quat_log(-q) != quat_log(q)``.

    Raises
    ------
    ValueError
        If ``q`` is not unit, or at exactly ``q = -1``, where the axis of the
        logarithm (any ``pi n``) is not unique.
    """
    q = as_quat(q)
    check_unit_quat(q)
    v = q[..., 1:]
    vn = np.linalg.norm(v, axis=-1)
    if np.any((vn == 0.0) & (q[..., 0] < 0.0)):
        raise ValueError("quat_log is undefined at q = -1 exactly (rotation of 2 pi): its axis is not unique")
    _, isinc = K.angle_and_inv_sinc(vn, q[..., 0])
    return v * isinc[..., None]


def quat_rotate(q: RealArrayLike, v: RealArrayLike) -> NDArray[np.float64]:
    """Rotate vectors: ``v' = q v q*`` for a unit quaternion ``q``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> quat_rotate(quat_from_axis_angle([0, 0, 1], np.pi / 2), [1, 0, 0]).round(12)
    array([0., 1., 0.])
    """
    q = as_quat(q)
    check_unit_quat(q)
    v = as_vec3(v, "v")
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_axis_angle(axis: RealArrayLike, angle_radians: RealArrayLike) -> NDArray[np.float64]:
    """Unit quaternion ``cos(angle/2) + n sin(angle/2)``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axis; normalised here (must be non-zero).
    angle_radians : array_like, shape (...)
        Rotation angle in radians; any real value (``2 pi`` gives ``-1``).
    """
    axis = as_vec3(axis, "axis")
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n == 0.0):
        raise ValueError("Expected axis to be non-zero, got a zero vector")
    angle = np.asarray(angle_radians, dtype=np.float64)
    if not np.all(np.isfinite(angle)):
        raise ValueError("Expected angle_radians to contain only finite values, got NaN or inf")
    half = 0.5 * angle[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis / n], axis=-1)


def quat_as_axis_angle(q: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Axis and angle of a unit quaternion, sign preserved: angle in ``[0, 2 pi]``.

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axis; ``(1, 0, 0)`` where the angle is 0 or ``2 pi``.
    angle_radians : ndarray, shape (...)
        ``2 atan2(|q_v|, q_w)``.
    """
    q = as_quat(q)
    check_unit_quat(q)
    v = q[..., 1:]
    vn = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(vn[..., 0], q[..., 0])
    safe = np.where(vn > 0.0, vn, 1.0)
    axis = np.where(vn > 0.0, v / safe, np.array([1.0, 0.0, 0.0]))
    return axis, angle


def quat_as_matrix(q: RealArrayLike) -> NDArray[np.float64]:
    """Rotation matrix ``(..., 3, 3)`` of a unit quaternion (``R v = q v q*``)."""
    q = as_quat(q)
    check_unit_quat(q)
    w, x, y, z = _unpack(q)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def quat_from_matrix(matrix: RealArrayLike) -> NDArray[np.float64]:
    """Unit quaternion of a rotation matrix ``(..., 3, 3)``, returned with ``w >= 0``.

    A matrix carries no sign: of the two quaternions ``±q`` the one with
    non-negative scalar part is returned. Uses :class:`scipy.spatial.transform.Rotation`.
    """
    from scipy.spatial.transform import Rotation

    m = np.asarray(matrix, dtype=np.float64)
    if m.ndim < 2 or m.shape[-2:] != (3, 3):
        raise ValueError(f"Expected matrix to have shape (..., 3, 3), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("Expected matrix to contain only finite values, got NaN or inf")
    batch = m.shape[:-2]
    flat = m.reshape(-1, 3, 3)
    q = Rotation.from_matrix(flat).as_quat(scalar_first=True) if flat.shape[0] else np.zeros((0, 4))
    q = np.where(q[..., :1] < 0.0, -q, q)
    return q.reshape(batch + (4,))
