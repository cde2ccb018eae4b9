"""The noise sources of dqhybrid.streams: names, the per-trial PCG64 stream, chunks of the counter stream."""

import numpy as np
import pytest

import dqhybrid.hybrid
from dqhybrid import streams
from dqhybrid.streams import counter as C


def test_noise_sources_and_their_check():
    assert streams.NOISE_SOURCES == ("pcg64", "counter")
    for name in streams.NOISE_SOURCES:
        streams.check_noise_source(name)
    with pytest.raises(ValueError, match=r"Expected noise_source to be one of \('pcg64', 'counter'\), got 'mt'"):
        streams.check_noise_source("mt")


def test_trial_rng_is_the_seed_tree_of_the_trial():
    a = streams.trial_rng(7, 3).standard_normal(5)
    b = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3,))).standard_normal(5)
    np.testing.assert_array_equal(a, b)
    assert not hasattr(dqhybrid.hybrid, "trial_rng")  # hybrid is pure HyEQ: the streams live in streams


@pytest.mark.parametrize("batch", [(3,), (2, 2)])
def test_counter_normals_are_the_trial_normals_time_first(batch):
    ids = np.arange(int(np.prod(batch))) + 5
    keys = C.trial_keys(11, ids).reshape(batch + (2,))
    got = streams.counter_normals(keys, 4, 6, 3)
    assert got.shape == (6,) + batch + (3,)
    ref = C.trial_normals(11, ids, 4, 6, 3)  # (N, steps, nz)
    np.testing.assert_array_equal(got.reshape(6, -1, 3), ref.transpose(1, 0, 2))
    # any split into chunks gives the same normals
    np.testing.assert_array_equal(
        np.concatenate([streams.counter_normals(keys, 4, 2, 3), streams.counter_normals(keys, 6, 4, 3)]), got
    )
