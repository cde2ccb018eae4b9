r"""Uniformly random initial poses of Monte Carlo trials, keyed by ``(seed, trial)`` and drawn in compiled code.

Trial ``t`` under root seed ``seed`` starts from a pose that depends on
``(seed, t)`` alone (never on the batch, the chunk or the worker), drawn
from the counter-based stream of :mod:`dqhybrid.streams.counter` under
the key :func:`initial_key` ``(seed)``, the two words of
``SeedSequence(seed, spawn_key=(0x696E6974, 0))`` (``"init"``; the trials'
noise keys are ``spawn_key=(t,)``, another branch of the seed tree):

* rotation: normals ``8t .. 8t+3`` of that stream, normalised, a unit
  quaternion uniform on S^3 (the Haar measure);
* translation: ``translation_scale (2u - 1)`` per axis, ``u`` in (0, 1)
  from the first 64-bit draw of numbers ``8t+4, 8t+5, 8t+6``
  (:func:`~dqhybrid.streams.counter.uniform_open`).

The draws run in one compiled loop (:data:`_draw`, cached on disk; ~0.1 us
per trial, where a ``SeedSequence`` and a ``Generator`` per trial cost
~100 us). They are :func:`~dqhybrid.streams.counter.standard_normals`'s
numbers but for one ulp of ``exp``/``log`` in the ziggurat's rare
rejection branches (see :mod:`dqhybrid.streams.counter`).
See ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.jit import cached_entry, source_tag
from dqhybrid.streams import counter as _crng

__all__ = ["INITIAL_SPAWN_KEY", "initial_key", "random_poses"]

#: ``spawn_key`` of the initial poses' stream key under the root seed.
INITIAL_SPAWN_KEY = (0x696E6974, 0)


@functools.lru_cache(maxsize=64)
def initial_key(seed: int) -> tuple[np.uint64, np.uint64]:
    """The two key words (32-bit values as ``uint64``) of the initial poses of root seed ``seed``."""
    words = np.random.SeedSequence(seed, spawn_key=INITIAL_SPAWN_KEY).generate_state(2, np.uint32)
    return np.uint64(words[0]), np.uint64(words[1])


def _draw_py(k0, k1, ids, q, u):  # type: ignore[no-untyped-def]  # compiled by numba
    """Normals ``8t .. 8t+3`` into ``q[i]`` and uniforms of numbers ``8t+4 .. 8t+6`` into ``u[i]``, ``t = ids[i]``."""
    eight = np.uint64(8)
    zero = np.uint64(0)
    for i in range(ids.size):
        base = np.uint64(ids[i]) * eight
        for c in range(4):
            q[i, c] = _crng.standard_normal(k0, k1, base + np.uint64(c))
        for c in range(3):
            u[i, c] = _crng.uniform_open(_crng.random_bits(k0, k1, base + np.uint64(4 + c), zero))


#: The compiled entry point of :func:`_draw_py` (``nogil``, cached on disk; compiled on first use).
_draw: Callable[[np.uint64, np.uint64, NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]], None] = (
    cached_entry(_draw_py, source_tag(_crng, __file__))
)


def random_poses(seed: int, trial_ids: ArrayLike, translation_scale: float = 1.0) -> NDArray[np.float64]:
    """Initial unit dual quaternions of trials ``trial_ids`` (see the module docstring).

    Parameters
    ----------
    seed : int
        Root seed (>= 0).
    trial_ids : array_like of int, shape (N,)
        Trial ids (>= 0).
    translation_scale : float
        Half-width of the uniform translation on each axis.

    Returns
    -------
    ndarray, shape (N, 8)

    Examples
    --------
    >>> x = random_poses(7, [0, 1, 2, 3])
    >>> x.shape, bool((random_poses(7, [2, 3]) == x[2:]).all())
    ((4, 8), True)
    """
    from dqhybrid.algebra import from_rotation_translation

    ids = np.ascontiguousarray(trial_ids, dtype=np.int64).reshape(-1)
    if ids.size and ids.min() < 0:
        raise ValueError(f"Expected trial ids >= 0, got {int(ids.min())}")
    k0, k1 = initial_key(int(seed))
    q = np.empty((ids.size, 4))
    u = np.empty((ids.size, 3))
    _draw(k0, k1, ids, q, u)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.asarray(from_rotation_translation(q, translation_scale * (2.0 * u - 1.0)), dtype=np.float64)
