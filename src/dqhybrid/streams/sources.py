"""The noise sources by name, and a chunk of a counter stream in the layout the loops use.

``noise_source="pcg64"`` is :func:`dqhybrid.streams.pcg.trial_rng`, drawn in
time order; ``noise_source="counter"`` is the counter-based stream of
:mod:`dqhybrid.streams.counter`, whose normal ``k n_normals + c`` (sample
``k``, component ``c``) is computable in any order. See ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np

from dqhybrid.streams import counter as _counter

__all__ = ["NOISE_SOURCES", "check_noise_source", "counter_normals"]

#: Names of the noise sources (``noise_source=`` of the simulations).
NOISE_SOURCES = ("pcg64", "counter")


def check_noise_source(noise_source):
    """Raise ``ValueError`` unless ``noise_source`` is one of :data:`NOISE_SOURCES`.

    >>> check_noise_source("mt")
    Traceback (most recent call last):
    ...
    ValueError: Expected noise_source to be one of ('pcg64', 'counter'), got 'mt'
    """
    if noise_source not in NOISE_SOURCES:
        raise ValueError(f"Expected noise_source to be one of {NOISE_SOURCES}, got {noise_source!r}")


def counter_normals(keys, k, steps, nz):
    """Counter-stream normals of samples ``k .. k + steps - 1`` of a batch of keys.

    Parameters
    ----------
    keys : ndarray of uint64, shape (..., 2)
        Key words of each trajectory (:func:`dqhybrid.streams.counter.trial_keys`).
    k, steps : int
        First sample and number of samples.
    nz : int
        Normals per sample (the measurement model's ``n_normals``).

    Returns
    -------
    ndarray, shape (steps,) + keys.shape[:-1] + (nz,)
        Entry ``[s, ..., c]`` is normal ``(k + s) nz + c`` of that key: time
        first, as the sampled-data loop consumes them.

    Examples
    --------
    >>> from dqhybrid.streams.counter import trial_keys
    >>> z = counter_normals(trial_keys(0, [3, 4]), 10, 5, 2)
    >>> z.shape
    (5, 2, 2)
    """
    n = (np.uint64(k) * np.uint64(nz) + np.arange(steps * nz, dtype=np.uint64)).reshape(steps, *(1,) * (keys.ndim - 1), nz)
    return _counter.standard_normals(keys[..., 0, None], keys[..., 1, None], n)
