"""The noise sources by name, and a chunk of a counter stream in the layout the loops use.

``noise_source="pcg64"`` is :func:`dqhybrid.streams.pcg.trial_rng`, drawn in
time order; ``noise_source="counter"`` is the counter-based stream of
:mod:`dqhybrid.streams.counter`, whose normal ``k n_normals + c`` (sample
``k``, component ``c``) is computable in any order. See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.streams import counter as _counter

__all__ = ["NOISE_SOURCES", "check_noise_source", "check_seed", "counter_normals", "TrialNormals"]

#: Names of the noise sources (``noise_source=`` of the simulations).
NOISE_SOURCES = ("pcg64", "counter")


def check_noise_source(noise_source: str) -> None:
    """Raise ``ValueError`` unless ``noise_source`` is one of :data:`NOISE_SOURCES`.

    >>> check_noise_source("mt")
    Traceback (most recent call last):
    ...
    ValueError: Expected noise_source to be one of ('pcg64', 'counter'), got 'mt'
    """
    if noise_source not in NOISE_SOURCES:
        raise ValueError(f"Expected noise_source to be one of {NOISE_SOURCES}, got {noise_source!r}")


def check_seed(seed: object, name: str = "seed") -> Any:
    """``seed`` if it is a root seed of the noise streams, else a one-line ``TypeError``/``ValueError``.

    A root seed is ``None`` (fresh entropy), an integer ``>= 0`` or a non-empty sequence of them
    (what :class:`numpy.random.SeedSequence` takes). The API (``simulate``, ``run_batch``,
    ``map_trials``, ``run_sweep``) and the command line (``--seed``) use this one check, so they
    refuse a negative seed with the same words.

    Parameters
    ----------
    seed : object
        The value to check.
    name : str
        How the message names it (``"seed"``, ``"--seed"``).

    Returns
    -------
    int, sequence of int or None
        The seed (an integer as a Python ``int``, a sequence as given).

    Examples
    --------
    >>> check_seed(7)
    7
    >>> check_seed(-1)
    Traceback (most recent call last):
    ...
    ValueError: Expected seed to be an integer >= 0 (or a sequence of them), got -1
    """
    if seed is None:
        return None
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        if int(seed) < 0:
            raise ValueError(f"Expected {name} to be an integer >= 0 (or a sequence of them), got {int(seed)}")
        return int(seed)
    if isinstance(seed, (str, bytes, bool, np.bool_)) or not isinstance(seed, (Sequence, np.ndarray)):
        plain = isinstance(seed, (str, bytes, bool, float, np.bool_, np.floating)) and len(repr(seed)) <= 60
        raise TypeError(
            f"Expected {name} to be an integer >= 0 (or a sequence of them), got {type(seed).__name__}"
            + (f" {seed!r}" if plain else "")
        )
    items = list(np.asarray(seed).reshape(-1)) if isinstance(seed, np.ndarray) else list(seed)
    if not items or not all(
        isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and int(v) >= 0 for v in items
    ):
        shown = " ".join(repr(list(items)).split())
        raise ValueError(
            f"Expected {name} to be an integer >= 0 (or a sequence of them), got "
            + (shown if len(shown) <= 80 else shown[:77] + "...")
        )
    return seed  # a valid sequence, as given (SeedSequence takes it; Solution.seed records it)


def counter_normals(keys: NDArray[np.uint64], k: int, steps: int, nz: int) -> NDArray[np.float64]:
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
    n = (np.uint64(k) * np.uint64(nz) + np.arange(steps * nz, dtype=np.uint64)).reshape(
        steps, *(1,) * (keys.ndim - 1), nz
    )
    return _counter.standard_normals(keys[..., 0, None], keys[..., 1, None], n)


class TrialNormals:
    """The standard normals of a batch of trials, sample by sample, from either source.

    Trajectory ``b`` of a batch of shape ``B`` is trial ``trial_ids[b]``: its
    normals are those of its own stream (``"pcg64"``: the generator
    :func:`~dqhybrid.streams.pcg.trial_rng` ``(seed, trial)`` drawn in time
    order; ``"counter"``: normal ``k n + c`` of the trial's counter-stream key),
    whatever the batch, the chunks or the order they are asked for in.

    Parameters
    ----------
    seed : int or sequence of int
        Root seed.
    trial_ids : array_like of int, shape B
    n : int
        Normals per sample (``n_normals`` of the measurement model), ``>= 1``.
    source : {"pcg64", "counter"}

    Examples
    --------
    >>> a = TrialNormals(7, [[0, 1, 2]], 2, "counter").chunk(0, 4)
    >>> a.shape
    (4, 1, 3, 2)
    >>> bool((TrialNormals(7, [2], 2, "counter").chunk(0, 4)[:, 0] == a[:, 0, 2]).all())
    True
    """

    def __init__(self, seed: int | Sequence[int] | None, trial_ids: ArrayLike, n: int, source: str = "pcg64") -> None:
        from dqhybrid.streams.counter import trial_keys
        from dqhybrid.streams.pcg import trial_rng

        check_noise_source(source)
        seed = check_seed(seed)
        ids = np.asarray(trial_ids, dtype=np.int64)
        self.batch: tuple[int, ...] = ids.shape
        self.n = int(n)
        self.source = source
        self._next = 0  # pcg64: the next sample the generators will give (they only go forward)
        flat = ids.reshape(-1)
        if source == "counter":
            self._keys = trial_keys(seed, flat)
        else:
            self._rngs = [trial_rng(seed, int(i)) for i in flat]

    def chunk(self, k0: int, steps: int) -> NDArray[np.float64]:
        """Normals of samples ``k0 .. k0 + steps - 1``: shape ``(steps, *B, n)``.

        The PCG64 source is sequential: ``k0`` must be the sample after the last one drawn.
        """
        if self.source == "counter":
            z = counter_normals(self._keys, k0, steps, self.n)
        else:
            if k0 != self._next:
                raise ValueError(f"the pcg64 streams are sequential: expected k0 = {self._next}, got {k0}")
            z = np.stack([g.standard_normal((steps, self.n)) for g in self._rngs], axis=1)
            self._next = k0 + steps
        return z.reshape((steps,) + self.batch + (self.n,))
