"""Equality of dual quaternions up to the double cover, and seeded samplers of unit (dual) quaternions.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import from_rotation_translation
from dqhybrid.algebra._typing import RealArrayLike

__all__ = ["assert_dq_close", "random_unit_quaternions", "random_unit_dual_quaternions"]


def assert_dq_close(
    actual: RealArrayLike,
    desired: RealArrayLike,
    *,
    up_to_sign: bool = False,
    atol: float = 1e-12,
    rtol: float = 0.0,
    err_msg: str = "",
) -> None:
    """Assert that dual quaternions ``(..., 8)`` are equal within ``atol + rtol |desired|``.

    With ``up_to_sign=True`` each entry may equal ``desired`` or ``-desired``
    (the same pose): the closer of the two is compared.

    Examples
    --------
    >>> import numpy as np
    >>> x = random_unit_dual_quaternions(np.random.default_rng(0), (3,))
    >>> assert_dq_close(-x, x, up_to_sign=True)  # -x is the same pose
    """
    a = np.asarray(actual, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    a, d = np.broadcast_arrays(a, d)
    if up_to_sign:
        flip = np.sum((a - d) ** 2, -1, keepdims=True) > np.sum((a + d) ** 2, -1, keepdims=True)
        d = np.where(flip, -d, d)
    np.testing.assert_allclose(a, d, atol=atol, rtol=rtol, err_msg=err_msg)


def random_unit_quaternions(rng: np.random.Generator, shape: int | tuple[int, ...] = ()) -> NDArray[np.float64]:
    """Uniformly distributed unit quaternions ``shape + (4,)`` (both signs) from ``rng``."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"Expected rng to be a numpy.random.Generator, got {type(rng).__name__}")
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    q = rng.standard_normal(shape + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def random_unit_dual_quaternions(
    rng: np.random.Generator, shape: int | tuple[int, ...] = (), *, translation_scale: float = 1.0
) -> NDArray[np.float64]:
    """Random unit dual quaternions ``shape + (8,)``: uniform rotation, Gaussian translation.

    The translation (reference frame) has independent ``N(0, translation_scale^2)``
    components.
    """
    r = random_unit_quaternions(rng, shape)
    p = translation_scale * rng.standard_normal(r.shape[:-1] + (3,))
    return from_rotation_translation(r, p)
