r"""Dual quaternions on float64 arrays ``(..., 8)``.

Layout (DQ Robotics' ``vec8``, the paper's eq. ``vec_map_def``)::

    x = [w, x, y, z, w', x', y', z']  =  r + e d,   e^2 = 0

Every function broadcasts over leading axes like numpy and returns new arrays.
Signs are preserved everywhere: ``x`` and ``-x`` are different values (the same
pose). Translation conventions, twists and the log/exp pairs are described in
``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import (
    UNIT_ATOL,
    as_components,
    as_dq,
    as_quat,
    as_vec3,
    check_frame,
    check_unit_dq,
    check_unit_quat,
)
from dqhybrid.algebra.quaternion import quat_as_matrix, quat_from_matrix

__all__ = [
    "IDENTITY",
    "mul",
    "conj",
    "norm",
    "squared_norm",
    "inv",
    "normalize",
    "is_unit",
    "exp",
    "log",
    "log_shortest",
    "pow",
    "sclerp",
    "log_decoupled",
    "exp_decoupled",
    "hamiplus8",
    "haminus8",
    "hamiplus4",
    "haminus4",
    "rotation",
    "translation",
    "from_rotation_translation",
    "primary",
    "dual",
    "vec6",
    "from_vec6",
    "as_matrix",
    "from_matrix",
    "geodesic_angle",
    "translation_norm",
]

#: The identity ``1 + e 0`` (read-only).
IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
IDENTITY.setflags(write=False)

_CONJ_SIGNS = np.array([1.0, -1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0])


def _split(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    return tuple(x[..., i] for i in range(x.shape[-1]))


def _pack(components: Iterable[RealArrayLike]) -> NDArray[np.float64]:
    return np.stack(np.broadcast_arrays(*components), axis=-1)


def mul(a: RealArrayLike, b: RealArrayLike) -> NDArray[np.float64]:
    r"""Dual-quaternion product ``a b``.

    .. math:: (r_a + \varepsilon d_a)(r_b + \varepsilon d_b)
              = r_a r_b + \varepsilon (r_a d_b + d_a r_b)

    Parameters
    ----------
    a, b : array_like, shape (..., 8)
        Dual quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 8)

    See Also
    --------
    hamiplus8, haminus8 : the same product as a matrix.

    Examples
    --------
    >>> eps = [0, 0, 0, 0, 1, 0, 0, 0]
    >>> mul(eps, eps)  # e^2 = 0
    array([0., 0., 0., 0., 0., 0., 0., 0.])
    """
    a = as_dq(a, "a")
    b = as_dq(b, "b")
    return _pack(K.dqmul(*_split(a), *_split(b)))


def conj(x: RealArrayLike) -> NDArray[np.float64]:
    """Conjugate ``x* = r* + e d*``, shape ``(..., 8)``; ``(a b)* = b* a*``."""
    return as_dq(x) * _CONJ_SIGNS


def primary(x: RealArrayLike) -> NDArray[np.float64]:
    """Primary part ``r``, shape ``(..., 4)``."""
    return as_dq(x)[..., :4].copy()


def dual(x: RealArrayLike) -> NDArray[np.float64]:
    """Dual part ``d``, shape ``(..., 4)``."""
    return as_dq(x)[..., 4:].copy()


def squared_norm(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Dual number ``x x* = |r|^2 + e 2 r.d`` as ``(..., 2)``."""
    x = as_dq(x)
    r, d = x[..., :4], x[..., 4:]
    return np.stack([np.sum(r * r, -1), 2.0 * np.sum(r * d, -1)], axis=-1)


def norm(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Dual-number norm ``|x| = sqrt(x x*) = |r| + e (r.d)/|r|``.

    Parameters
    ----------
    x : array_like, shape (..., 8)
        Must have a non-zero primary part.

    Returns
    -------
    ndarray, shape (..., 2)
        ``[primary, dual]`` parts of the dual number. Unit dual quaternions give
        ``[1, 0]``.
    """
    x = as_dq(x)
    r, d = x[..., :4], x[..., 4:]
    nr = np.sqrt(np.sum(r * r, -1))
    if np.any(nr == 0.0):
        raise ValueError("Expected x to have a non-zero primary part, got |r| = 0")
    return np.stack([nr, np.sum(r * d, -1) / nr], axis=-1)


def _check_nonzero_primary(x: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    n2 = np.sum(x[..., :4] ** 2, -1)
    if np.any(n2 == 0.0):
        raise ValueError(f"Expected {name} to have a non-zero primary part, got |r| = 0")
    return n2


def inv(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Inverse ``x^{-1} = x* (x x*)^{-1}`` (a dual-number division).

    Parameters
    ----------
    x : array_like, shape (..., 8)
        Non-zero primary part required (pure-dual elements such as ``e`` have
        no inverse).

    Returns
    -------
    ndarray, shape (..., 8)
        With ``mul(x, inv(x)) == IDENTITY``. For unit ``x`` this is ``conj(x)``.
    """
    x = as_dq(x)
    n0 = _check_nonzero_primary(x, "x")
    n1 = 2.0 * np.sum(x[..., :4] * x[..., 4:], -1)
    c = x * _CONJ_SIGNS
    out = np.empty_like(np.broadcast_to(c, c.shape))
    out[..., :4] = c[..., :4] / n0[..., None]
    out[..., 4:] = c[..., 4:] / n0[..., None] - c[..., :4] * (n1 / (n0 * n0))[..., None]
    return out


def normalize(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Project onto the unit dual quaternions: ``x / |x|`` (dual-number division).

    With ``|x| = n_0 + e n_1`` (see :func:`norm`)::

        r_u = r / n_0,    d_u = d / n_0 - r n_1 / n_0^2

    so that ``|r_u| = 1`` and ``r_u . d_u = 0``. This is DQ Robotics'
    ``normalize``; it keeps the rotation's direction and removes from ``d`` its
    component along ``r``. It is the projection used for the paper's rounded
    initial states.

    Parameters
    ----------
    x : array_like, shape (..., 8)

    Returns
    -------
    ndarray, shape (..., 8)
        Unit dual quaternions (``normalize`` of a unit input returns it).

    Raises
    ------
    ValueError
        If the primary part is zero.
    """
    x = as_dq(x)
    _check_nonzero_primary(x, "x")
    r, d = x[..., :4], x[..., 4:]
    n0 = np.sqrt(np.sum(r * r, -1))[..., None]
    n1 = np.sum(r * d, -1)[..., None] / n0
    return np.concatenate([r / n0, d / n0 - r * n1 / (n0 * n0)], axis=-1)


def is_unit(x: RealArrayLike, atol: float = 1e-9) -> NDArray[np.bool_]:
    """Boolean ``(...)``: ``| |r|^2 - 1 | <= atol`` and ``2 |r.d| <= atol``."""
    from dqhybrid.algebra._validation import unit_violation

    return unit_violation(as_dq(x)) <= atol


def exp(xi: RealArrayLike) -> NDArray[np.float64]:
    r"""Group exponential of a pure dual quaternion.

    ``exp(xi)`` solves ``q' = q xi`` from the identity over unit time, so the
    kinematics ``q' = 1/2 q w`` with a constant body twist ``w`` have the exact
    solution ``q(t) = q(0) exp(1/2 w t)``. With ``xi = a + e b``, ``phi = |a|``::

        exp(xi) = cos(phi) + a sinc(phi)
                  + e[-(a.b) sinc(phi) + b sinc(phi) + (a.b) a (cos(phi) - sinc(phi))/phi^2]

    Parameters
    ----------
    xi : array_like, shape (..., 8) or (..., 6)
        A pure dual quaternion (scalar parts zero) or its ``vec6``
        ``[a_x, a_y, a_z, b_x, b_y, b_z]``.

    Returns
    -------
    ndarray, shape (..., 8)
        A unit dual quaternion. NaN-free at and near ``phi = 0``.

    See Also
    --------
    log : the inverse. exp_decoupled : DQ Robotics' ``exp``, a different map.

    Examples
    --------
    >>> exp([0, 0, 0, 0, 0, 0.5, 0, 0])  # pure translation by 1 along x
    array([1. , 0. , 0. , 0. , 0. , 0.5, 0. , 0. ])
    """
    v = _as_twist6(xi, "xi")
    return _pack(K.dq_exp_pure(*_split(v)))


def _as_twist6(xi: RealArrayLike, name: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(xi, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"Expected {name} to be array-like of real numbers with shape (..., 8) or (..., 6), got {type(xi).__name__}"
        ) from exc
    if arr.ndim >= 1 and arr.shape[-1] == 6:
        return as_components(arr, name, 6)
    arr = as_dq(arr, name)
    scal = np.maximum(np.abs(arr[..., 0]), np.abs(arr[..., 4]))
    if scal.size and np.max(scal) > 1e-12 * max(1.0, float(np.max(np.abs(arr)))):
        raise ValueError(
            f"Expected {name} to be a pure dual quaternion (scalar parts 0), "
            f"got scalar parts up to {float(np.max(scal)):.3g}"
        )
    return arr[..., [1, 2, 3, 5, 6, 7]]


def log(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Sign-preserving group logarithm of a unit dual quaternion.

    The inverse of :func:`exp`: ``exp(log(x)) == x`` and
    ``exp(log(-x)) == -x``. The primary part is ``(theta/2) n`` with
    ``theta = 2 atan2(|r_v|, r_w) in [0, 2 pi]`` (as in DQ Robotics); the dual
    part is the one that makes ``exp`` return ``x`` exactly (it is *not*
    ``p/2`` unless the rotation is the identity; see :func:`log_decoupled`).

    Parameters
    ----------
    x : array_like, shape (..., 8)
        Unit dual quaternions.

    Returns
    -------
    ndarray, shape (..., 8)
        Pure dual quaternions (scalar parts exactly 0).

    Raises
    ------
    ValueError
        If ``x`` is not unit, or at the single singular point ``r = -1``
        (rotation by ``2 pi``), where the axis is undefined. Near it the
        result is finite but ill-conditioned (``1/sin(theta/2)``).

    See Also
    --------
    log_shortest : ``log`` of whichever of ``±x`` has ``r_w >= 0``.
    """
    x = as_dq(x)
    check_unit_dq(x)
    vn2 = np.sum(x[..., 1:4] ** 2, -1)
    if np.any((vn2 == 0.0) & (x[..., 0] < 0.0)):
        raise ValueError("log is undefined at a primary part of exactly -1 (rotation of 2 pi): its axis is not unique")
    a1, a2, a3, b1, b2, b3 = K.dq_log_unit(*_split(x))
    z = np.zeros_like(a1)
    return _pack((z, a1, a2, a3, z, b1, b2, b3))


def log_shortest(x: RealArrayLike) -> NDArray[np.float64]:
    """``log`` of whichever of ``x``, ``-x`` has ``r_w >= 0`` (rotation angle ``<= pi``).

    ``x`` : unit dual quaternions ``(..., 8)``; returns pure ``(..., 8)``. The result describes the same pose with the shortest rotation; ``exp`` of
    it returns ``x`` or ``-x``.
    """
    x = as_dq(x)
    return log(np.where(x[..., :1] < 0.0, -x, x))


def pow(x: RealArrayLike, t: RealArrayLike) -> NDArray[np.float64]:
    """``x^t = exp(t log(x))`` for unit ``x`` and real ``t`` (broadcast over ``(...)``)."""
    t = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ValueError("Expected t to contain only finite values, got NaN or inf")
    return exp(t[..., None] * log(x))


def sclerp(a: RealArrayLike, b: RealArrayLike, t: RealArrayLike, *, shortest: bool = False) -> NDArray[np.float64]:
    r"""Screw linear interpolation ``a (a* b)^t``.

    Parameters
    ----------
    a, b : array_like, shape (..., 8)
        Unit dual quaternions; ``t = 0`` gives ``a``, ``t = 1`` gives ``b``.
    t : array_like, shape (...)
        Interpolation parameter (any real number extrapolates).
    shortest : bool, keyword-only
        If True, interpolate towards whichever of ``±b`` is nearer (``t = 1``
        then gives ``b`` or ``-b``). The default keeps signs.
    """
    a = as_dq(a, "a")
    b = as_dq(b, "b")
    rel = mul(conj(a), b)
    if shortest:
        rel = np.where(rel[..., :1] < 0.0, -rel, rel)
    return mul(a, pow(rel, t))


def log_decoupled(x: RealArrayLike) -> NDArray[np.float64]:
    r"""DQ Robotics' ``log``: ``(theta/2) n + e p/2``, ``p`` the reference-frame translation.

    Not the group logarithm (its dual part is half the translation, decoupled
    from the rotation); its inverse is :func:`exp_decoupled`. Offered for
    interoperability with DQ Robotics controllers. ``x`` : unit dual quaternions
    ``(..., 8)``; returns pure dual quaternions ``(..., 8)``. Raises at ``r = -1``
    like :func:`log`.
    """
    x = as_dq(x)
    check_unit_dq(x)
    vn2 = np.sum(x[..., 1:4] ** 2, -1)
    if np.any((vn2 == 0.0) & (x[..., 0] < 0.0)):
        raise ValueError("log_decoupled is undefined at a primary part of exactly -1")
    r = x[..., :4]
    _, isinc = K.angle_and_inv_sinc(np.sqrt(vn2), r[..., 0])
    out = np.zeros(x.shape)
    out[..., 1:4] = r[..., 1:] * isinc[..., None]
    out[..., 5:8] = 0.5 * translation(x, frame="reference")
    return out


def exp_decoupled(xi: RealArrayLike) -> NDArray[np.float64]:
    r"""DQ Robotics' ``exp``: ``exp(a + e b) = r + e b r`` with ``r = exp(a)``.

    The inverse of :func:`log_decoupled`. Not the group exponential.
    ``xi`` : pure dual quaternions ``(..., 8)`` or their ``vec6`` ``(..., 6)``;
    returns unit dual quaternions ``(..., 8)``.
    """
    v = _as_twist6(xi, "xi")
    a = v[..., :3]
    phi_sq = np.sum(a * a, -1)
    sinc, _ = K.sinc_and_c2(phi_sq)
    r = np.concatenate([K.cos_of_sqrt(phi_sq)[..., None], a * sinc[..., None]], -1)
    z = np.zeros(v.shape[:-1] + (1,))
    bq = np.concatenate([z, v[..., 3:]], -1)
    from dqhybrid.algebra.quaternion import quat_mul

    return np.concatenate([r, quat_mul(bq, r)], -1)


def hamiplus4(q: RealArrayLike) -> NDArray[np.float64]:
    """Left Hamilton matrix ``(..., 4, 4)``: ``quat_mul(a, b) = H4+(a) b``."""
    q = as_quat(q)
    w, x, y, z = (q[..., i] for i in range(4))
    return np.stack(
        [
            np.stack([w, -x, -y, -z], -1),
            np.stack([x, w, -z, y], -1),
            np.stack([y, z, w, -x], -1),
            np.stack([z, -y, x, w], -1),
        ],
        -2,
    )


def haminus4(q: RealArrayLike) -> NDArray[np.float64]:
    """Right Hamilton matrix ``(..., 4, 4)``: ``quat_mul(a, b) = H4-(b) a``."""
    q = as_quat(q)
    w, x, y, z = (q[..., i] for i in range(4))
    return np.stack(
        [
            np.stack([w, -x, -y, -z], -1),
            np.stack([x, w, z, -y], -1),
            np.stack([y, -z, w, x], -1),
            np.stack([z, y, -x, w], -1),
        ],
        -2,
    )


def _block8(hr: NDArray[np.float64], hd: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(hr.shape[:-2] + (8, 8))
    out[..., :4, :4] = hr
    out[..., 4:, 4:] = hr
    out[..., 4:, :4] = hd
    return out


def hamiplus8(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Left Hamilton operator ``H+(x)``, shape ``(..., 8, 8)``.

    ``vec8(a b) = H+(a) vec8(b)`` (the paper's eq. ``hamilton_operator``)::

        H+(r + e d) = [[H4+(r), 0], [H4+(d), H4+(r)]]
    """
    x = as_dq(x)
    return _block8(hamiplus4(x[..., :4]), hamiplus4(x[..., 4:]))


def haminus8(x: RealArrayLike) -> NDArray[np.float64]:
    r"""Right Hamilton operator ``H-(x)``, shape ``(..., 8, 8)``: ``vec8(a b) = H-(b) vec8(a)``."""
    x = as_dq(x)
    return _block8(haminus4(x[..., :4]), haminus4(x[..., 4:]))


def rotation(x: RealArrayLike) -> NDArray[np.float64]:
    """Rotation quaternion ``r`` (the primary part) of a unit dual quaternion, ``(..., 4)``."""
    x = as_dq(x)
    check_unit_dq(x)
    return x[..., :4].copy()


def translation(x: RealArrayLike, frame: str = "reference") -> NDArray[np.float64]:
    r"""Translation of a unit dual quaternion, shape ``(..., 3)``.

    Parameters
    ----------
    x : array_like, shape (..., 8)
    frame : {"reference", "body"}
        ``"reference"``: ``x = r + e 1/2 p r``, ``p = 2 d r*`` (DQ Robotics, scipy,
        pytransform3d). ``"body"``: ``x = r + e 1/2 r p``, ``p = 2 r* d`` (the paper;
        ``p`` expressed in the rotated frame). The two are related by
        ``p_body = r* p_reference r``.
    """
    check_frame(frame)
    x = as_dq(x)
    check_unit_dq(x)
    r = x[..., :4]
    d = x[..., 4:]
    rc = (r[..., 0], -r[..., 1], -r[..., 2], -r[..., 3])
    dd = (d[..., 0], d[..., 1], d[..., 2], d[..., 3])
    p = K.qmul(*dd, *rc) if frame == "reference" else K.qmul(*rc, *dd)
    return 2.0 * np.stack(p[1:], -1)


def from_rotation_translation(r: RealArrayLike, p: RealArrayLike, frame: str = "reference") -> NDArray[np.float64]:
    """Unit dual quaternion from a unit quaternion ``r (..., 4)`` and a translation ``p (..., 3)``.

    ``frame="reference"`` builds ``r + e 1/2 p r``; ``frame="body"`` builds
    ``r + e 1/2 r p`` (see :func:`translation`).

    Examples
    --------
    >>> x = from_rotation_translation([0, 0, 0, 1], [1, 2, 3])
    >>> translation(x)
    array([1., 2., 3.])
    """
    check_frame(frame)
    r = as_quat(r, "r")
    check_unit_quat(r, "r")
    p = as_vec3(p, "p")
    batch = np.broadcast_shapes(r.shape[:-1], p.shape[:-1])
    r = np.broadcast_to(r, batch + (4,))
    p = np.broadcast_to(p, batch + (3,))
    pq = (np.zeros(p.shape[:-1]), p[..., 0], p[..., 1], p[..., 2])
    rq = (r[..., 0], r[..., 1], r[..., 2], r[..., 3])
    d = K.qmul(*pq, *rq) if frame == "reference" else K.qmul(*rq, *pq)
    return np.concatenate([r, 0.5 * np.stack(d, -1)], -1)


def vec6(xi: RealArrayLike) -> NDArray[np.float64]:
    """``[a_x, a_y, a_z, b_x, b_y, b_z]`` of a pure dual quaternion ``a + e b``, ``(..., 6)``."""
    return _as_twist6(xi, "xi").copy()


def from_vec6(v: RealArrayLike) -> NDArray[np.float64]:
    """Pure dual quaternion ``(..., 8)`` from ``[a_x, a_y, a_z, b_x, b_y, b_z]``."""
    v = as_components(v, "v", 6)
    out = np.zeros(v.shape[:-1] + (8,))
    out[..., 1:4] = v[..., :3]
    out[..., 5:8] = v[..., 3:]
    return out


def as_matrix(x: RealArrayLike) -> NDArray[np.float64]:
    """4x4 homogeneous transform ``(..., 4, 4)`` ``[[R, p], [0, 1]]``, ``p`` in the reference frame.

    ``x`` and ``-x`` give the same matrix: the sign is lost here.
    """
    x = as_dq(x)
    check_unit_dq(x)
    out = np.zeros(x.shape[:-1] + (4, 4))
    out[..., :3, :3] = quat_as_matrix(x[..., :4])
    out[..., :3, 3] = translation(x)
    out[..., 3, 3] = 1.0
    return out


def from_matrix(matrix: RealArrayLike) -> NDArray[np.float64]:
    """Unit dual quaternion from a 4x4 homogeneous transform ``(..., 4, 4)``; ``r_w >= 0``."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.ndim < 2 or m.shape[-2:] != (4, 4):
        raise ValueError(f"Expected matrix to have shape (..., 4, 4), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("Expected matrix to contain only finite values, got NaN or inf")
    bottom = m[..., 3, :]
    if not np.allclose(bottom, [0.0, 0.0, 0.0, 1.0], atol=1e-12):
        raise ValueError(f"Expected matrix's last row to be [0, 0, 0, 1], got {bottom.reshape(-1, 4)[0]}")
    # scipy's Rotation.from_matrix silently projects any matrix of positive
    # determinant onto SO(3); a scaled or sheared block is a caller's error here.
    rot = m[..., :3, :3]
    gram = np.swapaxes(rot, -1, -2) @ rot
    dev = np.max(np.abs(gram - np.eye(3)), axis=(-2, -1)) if rot.size else np.zeros(0)
    det = np.linalg.det(rot) if rot.size else np.ones(0)
    if np.any(dev > UNIT_ATOL) or np.any(det <= 0.0):
        raise ValueError(
            "Expected matrix's upper-left 3x3 block to be a rotation (R^T R = I within "
            f"{UNIT_ATOL:g}, det R = +1), got a deviation of {float(np.max(dev)):.3g} "
            f"and det R = {float(np.min(det)):.3g}"
        )
    return from_rotation_translation(quat_from_matrix(m[..., :3, :3]), m[..., :3, 3])


def geodesic_angle(x: RealArrayLike) -> NDArray[np.float64]:
    """Rotation angle ``(...)`` in ``[0, pi]`` of the shortest rotation that ``x`` represents.

    ``2 atan2(|r_v|, |r_w|)``: the same for ``x`` and ``-x``, so it is the
    angle between the pose and the identity in SO(3) (the distance of a pose
    error to the nearer of ``±1``). Accepts any ``(..., 8)`` array (only the
    primary part is used; it need not be normalised).
    """
    x = as_dq(x)
    return 2.0 * np.arctan2(np.linalg.norm(x[..., 1:4], axis=-1), np.abs(x[..., 0]))


def translation_norm(x: RealArrayLike) -> NDArray[np.float64]:
    """``|p|`` ``(...)`` of a unit dual quaternion: ``2 |d r*|`` (the same in either frame)."""
    x = as_dq(x)
    r, d = x[..., :4], x[..., 4:]
    p = K.qmul(d[..., 0], d[..., 1], d[..., 2], d[..., 3], r[..., 0], -r[..., 1], -r[..., 2], -r[..., 3])
    return 2.0 * np.sqrt(p[1] ** 2 + p[2] ** 2 + p[3] ** 2)
